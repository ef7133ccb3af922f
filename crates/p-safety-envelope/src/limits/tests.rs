//! Every limit as data: a configuration, inputs over time, and what a check says at given
//! times.

use super::*;
use crate::region::parse_region;

use Input::{Complete, Deploy, Guidance, Nav};
use NavVar::{Altitude, Depth, Heading, Speed, X, Y};

/// One case: the limits, the inputs with their times, and the checks: (time, the reason
/// expected, the value expected within 1e-6 when given).
struct Case {
    what: &'static str,
    limits: Limits,
    inputs: Vec<(f64, Input)>,
    checks: Vec<(f64, Option<Reason>, Option<f64>)>,
}

fn region() -> Option<ConvexRegion> {
    Some(parse_region("pts={0,0:100,0:100,50:0,50}").unwrap())
}

fn at(x: f64, y: f64) -> Vec<Input> {
    vec![Nav(X, x), Nav(Y, y)]
}

/// Inputs at one time.
fn when(t: f64, inputs: Vec<Input>) -> Vec<(f64, Input)> {
    inputs.into_iter().map(|i| (t, i)).collect()
}

fn cases() -> Vec<Case> {
    let d = Limits::default;
    let deployed = |t: f64, mut rest: Vec<(f64, Input)>| {
        let mut v = vec![(t, Deploy(true))];
        v.append(&mut rest);
        v
    };
    vec![
        Case {
            what: "all off: nothing, whatever happens",
            limits: d(),
            inputs: deployed(
                0.0,
                [
                    when(1.0, at(-1e6, 1e6)),
                    when(1.0, vec![Nav(Depth, 5000.0), Nav(Altitude, 0.1)]),
                ]
                .concat(),
            ),
            checks: vec![(1.0, None, None), (1e6, None, None)],
        },
        Case {
            what: "region: outside for the exit time (0.5 s) is a breach; the boundary is inside",
            limits: Limits {
                region: region(),
                ..d()
            },
            inputs: deployed(
                0.0,
                [
                    when(0.0, at(50.0, 50.0)),
                    when(1.0, at(50.0, 52.0)),
                    when(1.2, at(50.0, 53.0)),
                ]
                .concat(),
            ),
            checks: vec![
                (0.5, None, None),
                (1.0, None, None),
                (1.49, None, None),
                (1.5, Some(Reason::Region), Some(3.0)),
            ],
        },
        Case {
            what: "region: back inside before the exit time is no breach",
            limits: Limits {
                region: region(),
                ..d()
            },
            inputs: deployed(
                0.0,
                [when(1.0, at(50.0, 52.0)), when(1.3, at(50.0, 49.0))].concat(),
            ),
            checks: vec![
                (1.0, None, None),
                (1.3, None, None),
                (1.6, None, None),
                (10.0, None, None),
            ],
        },
        Case {
            what: "region: an exit time of 0 breaches on the first sample outside",
            limits: Limits {
                region: region(),
                region_exit_time: 0.0,
                ..d()
            },
            inputs: deployed(0.0, when(1.0, at(-0.5, 10.0))),
            checks: vec![(1.0, Some(Reason::Region), Some(0.5))],
        },
        Case {
            what: "region: samples that stop coming outside still breach",
            limits: Limits {
                region: region(),
                ..d()
            },
            inputs: deployed(0.0, when(1.0, at(120.0, 60.0))),
            checks: vec![
                (1.0, None, None),
                (1.6, Some(Reason::Region), Some((400.0f64 + 100.0).sqrt())),
            ],
        },
        Case {
            what: "region: not checked before DEPLOY",
            limits: Limits {
                region: region(),
                ..d()
            },
            inputs: when(1.0, at(200.0, 200.0)),
            checks: vec![(1.0, None, None), (5.0, None, None)],
        },
        Case {
            what: "region_predicted: 6 m to stop at 1.5 m/s (1 s + 1.5²/0.5): 8 m inside is fine, 5 m is not",
            limits: Limits {
                region: region(),
                predict: true,
                ..d()
            },
            inputs: deployed(
                0.0,
                [
                    when(0.0, vec![Nav(Heading, 0.0), Nav(Speed, 1.5)]),
                    when(1.0, at(50.0, 42.0)),
                    when(2.0, at(50.0, 45.0)),
                ]
                .concat(),
            ),
            checks: vec![
                (1.0, None, None),
                (2.0, Some(Reason::RegionPredicted), Some(-1.0)),
            ],
        },
        Case {
            what: "region_predicted: a margin of 3 m breaches at 8 m inside",
            limits: Limits {
                region: region(),
                predict: true,
                region_margin: 3.0,
                ..d()
            },
            inputs: deployed(
                0.0,
                [
                    when(0.0, vec![Nav(Heading, 0.0), Nav(Speed, 1.5)]),
                    when(1.0, at(50.0, 35.0)),
                    when(2.0, at(50.0, 42.0)),
                ]
                .concat(),
            ),
            checks: vec![
                (1.0, None, None),
                (2.0, Some(Reason::RegionPredicted), Some(2.0)),
            ],
        },
        Case {
            what: "region_predicted: heading in, or stopped, within the margin is no breach",
            limits: Limits {
                region: region(),
                predict: true,
                region_margin: 10.0,
                ..d()
            },
            inputs: deployed(
                0.0,
                [
                    when(0.0, vec![Nav(Heading, 180.0), Nav(Speed, 1.5)]),
                    when(0.0, at(50.0, 45.0)),
                    when(2.0, vec![Nav(Heading, 0.0), Nav(Speed, 0.0)]),
                ]
                .concat(),
            ),
            checks: vec![(1.0, None, None), (2.0, None, None)],
        },
        Case {
            what: "region_predicted: off without predict",
            limits: Limits {
                region: region(),
                region_margin: 10.0,
                ..d()
            },
            inputs: deployed(
                0.0,
                [
                    when(0.0, vec![Nav(Heading, 0.0), Nav(Speed, 1.5)]),
                    when(0.0, at(50.0, 45.0)),
                ]
                .concat(),
            ),
            checks: vec![(1.0, None, None)],
        },
        Case {
            what: "max_depth: deeper than the limit, deployed or not; the limit itself is fine",
            limits: Limits {
                max_depth: 20.0,
                ..d()
            },
            inputs: vec![
                (1.0, Nav(Depth, 19.9)),
                (2.0, Nav(Depth, 20.0)),
                (3.0, Nav(Depth, 20.1)),
            ],
            checks: vec![
                (1.0, None, None),
                (2.0, None, None),
                (3.0, Some(Reason::MaxDepth), Some(20.1)),
            ],
        },
        Case {
            what: "min_altitude: closer to the seabed while deployed; no reading (0) is no breach",
            limits: Limits {
                min_altitude: 2.0,
                ..d()
            },
            inputs: vec![
                (0.0, Nav(Altitude, 1.0)),
                (1.0, Deploy(true)),
                (1.0, Nav(Altitude, 2.1)),
                (2.0, Nav(Altitude, 0.0)),
                (3.0, Nav(Altitude, 1.9)),
            ],
            checks: vec![
                (0.5, None, None),
                (1.0, None, None),
                (2.0, None, None),
                (3.0, Some(Reason::MinAltitude), Some(1.9)),
            ],
        },
        Case {
            what: "max_time: from DEPLOY; more than the limit",
            limits: Limits {
                max_time: 20.0,
                ..d()
            },
            inputs: vec![(10.0, Deploy(true)), (15.0, Deploy(true))],
            checks: vec![
                (5.0, None, None),
                (30.0, None, None),
                (30.5, Some(Reason::MaxTime), Some(20.5)),
            ],
        },
        Case {
            what: "max_time: paused by DCF_COMPLETE, again when the guidance drives",
            limits: Limits {
                max_time: 20.0,
                ..d()
            },
            inputs: vec![
                (0.0, Deploy(true)),
                (15.0, Complete),
                (25.0, Guidance("DESIRED_SPEED", 0.0)),
                (30.0, Guidance("DESIRED_SPEED", 1.0)),
            ],
            checks: vec![
                (21.0, None, None),
                (26.0, None, None),
                (30.0, Some(Reason::MaxTime), Some(30.0)),
            ],
        },
        Case {
            what: "max_time: a new DEPLOY after DEPLOY=false starts a new clock",
            limits: Limits {
                max_time: 20.0,
                ..d()
            },
            inputs: vec![
                (0.0, Deploy(true)),
                (10.0, Deploy(false)),
                (30.0, Deploy(true)),
            ],
            checks: vec![
                (25.0, None, None),
                (45.0, None, None),
                (51.0, Some(Reason::MaxTime), Some(21.0)),
            ],
        },
        Case {
            what: "nav_stale: NAV_X, NAV_Y and NAV_DEPTH each; from the deployment if never heard",
            limits: Limits {
                nav_timeout: 2.0,
                ..d()
            },
            inputs: vec![
                (0.0, Nav(X, 0.0)),
                (5.0, Deploy(true)),
                (6.0, Nav(X, 0.0)),
                (6.0, Nav(Y, 0.0)),
            ],
            checks: vec![
                (4.0, None, None),
                (7.0, None, None),
                (7.1, Some(Reason::NavStale), Some(2.1)),
            ],
        },
        Case {
            what: "nav_stale: the oldest counts",
            limits: Limits {
                nav_timeout: 2.0,
                ..d()
            },
            inputs: deployed(
                0.0,
                vec![
                    (0.0, Nav(Depth, 1.0)),
                    (0.0, Nav(X, 1.0)),
                    (0.0, Nav(Y, 1.0)),
                    (1.0, Nav(X, 1.0)),
                    (1.0, Nav(Y, 1.0)),
                    (2.5, Nav(X, 1.0)),
                    (2.5, Nav(Y, 1.0)),
                ],
            ),
            checks: vec![(2.0, None, None), (2.5, Some(Reason::NavStale), Some(2.5))],
        },
        Case {
            what: "nav_stale: NAV_ALTITUDE heard then silent counts with min_altitude; never heard, not",
            limits: Limits {
                nav_timeout: 2.0,
                min_altitude: 1.0,
                ..d()
            },
            inputs: deployed(
                0.0,
                [0.0, 1.0, 2.0, 3.0, 4.0]
                    .into_iter()
                    .flat_map(|t| when(t, vec![Nav(X, 1.0), Nav(Y, 1.0), Nav(Depth, 1.0)]))
                    .chain([(1.0, Nav(Altitude, 5.0))])
                    .collect(),
            ),
            checks: vec![(2.9, None, None), (3.5, Some(Reason::NavStale), Some(2.5))],
        },
        Case {
            what: "guidance_silent: any DESIRED_SPEED, DESIRED_HEADING or DESIRED_YAWRATE",
            limits: Limits {
                guidance_timeout: 3.0,
                ..d()
            },
            inputs: deployed(
                0.0,
                vec![
                    (1.0, Guidance("DESIRED_SPEED", 1.0)),
                    (3.0, Guidance("DESIRED_YAWRATE", 0.0)),
                    (5.0, Guidance("DESIRED_HEADING", 90.0)),
                    (6.0, Guidance("DESIRED_SPEED", f64::NAN)),
                ],
            ),
            checks: vec![
                (3.0, None, None),
                (8.0, None, None),
                (8.5, Some(Reason::GuidanceSilent), Some(3.5)),
            ],
        },
        Case {
            what: "guidance_silent: a guidance that has not started since the deployment is not silent",
            limits: Limits {
                guidance_timeout: 3.0,
                ..d()
            },
            inputs: vec![
                (0.0, Guidance("DESIRED_SPEED", 1.0)),
                (10.0, Deploy(true)),
                (30.0, Guidance("DESIRED_SPEED", 1.0)),
            ],
            checks: vec![
                (20.0, None, None),
                (33.0, None, None),
                (33.5, Some(Reason::GuidanceSilent), Some(3.5)),
            ],
        },
        Case {
            what: "guidance_silent: not before DEPLOY, and paused by DCF_COMPLETE",
            limits: Limits {
                guidance_timeout: 3.0,
                ..d()
            },
            inputs: vec![
                (10.0, Deploy(true)),
                (12.0, Guidance("DESIRED_SPEED", 0.0)),
                (12.0, Complete),
            ],
            checks: vec![(9.0, None, None), (11.0, None, None), (100.0, None, None)],
        },
        Case {
            what: "several at once: the first in the order of the checks",
            limits: Limits {
                max_depth: 10.0,
                nav_timeout: 1.0,
                guidance_timeout: 1.0,
                ..d()
            },
            inputs: deployed(0.0, vec![(0.0, Nav(Depth, 11.0))]),
            checks: vec![(5.0, Some(Reason::MaxDepth), Some(11.0))],
        },
    ]
}

#[test]
fn every_limit_as_data() {
    for c in cases() {
        let mut m = Monitor::new(c.limits.clone());
        let mut sorted = c.inputs.clone();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut inputs = sorted.iter().peekable();
        for (t, want, value) in &c.checks {
            while let Some((ti, i)) = inputs.peek() {
                if ti > t {
                    break;
                }
                m.input(*i, *ti);
                inputs.next();
            }
            let got = m.check(*t);
            assert_eq!(
                got.map(|b| b.reason),
                *want,
                "{}: at {t}: {got:?}\n{:#?}",
                c.what,
                m.margins(*t)
            );
            if let (Some(b), Some(v)) = (got, value) {
                assert!((b.value - v).abs() < 1e-6, "{}: at {t}: {b:?}", c.what);
            }
        }
    }
}

#[test]
fn a_reset_is_refused_while_a_limit_holds_and_restarts_the_clocks() {
    let mut m = Monitor::new(Limits {
        region: region(),
        max_depth: 10.0,
        guidance_timeout: 2.0,
        ..Limits::default()
    });
    m.input(Deploy(true), 0.0);
    m.input(Nav(Depth, 12.0), 0.0);
    m.input(Guidance("DESIRED_SPEED", 1.0), 0.5);
    for i in at(50.0, 60.0) {
        m.input(i, 0.0);
    }
    assert_eq!(m.holding(0.0).map(|b| b.reason), Some(Reason::MaxDepth));
    m.input(Nav(Depth, 8.0), 1.0);
    // outside the region, at once: the exit time is not waited for
    assert_eq!(m.holding(1.0).map(|b| b.reason), Some(Reason::Region));
    for i in at(50.0, 40.0) {
        m.input(i, 2.0);
    }
    // the guidance silent for 10 s does not refuse a reset: the reset restarts its clock
    assert_eq!(
        m.check(10.0).map(|b| b.reason),
        Some(Reason::GuidanceSilent)
    );
    assert_eq!(m.holding(10.0), None);
    m.restart(10.0);
    // from the reset, the guidance's clock starts at its first command
    assert_eq!(m.check(15.0), None);
    m.input(Guidance("DESIRED_HEADING", 90.0), 15.0);
    assert_eq!(m.check(16.9), None);
    assert_eq!(
        m.check(17.1).map(|b| b.reason),
        Some(Reason::GuidanceSilent)
    );
}

#[test]
fn the_margins_say_how_far_each_limit_is() {
    let mut m = Monitor::new(Limits {
        region: region(),
        predict: true,
        region_margin: 2.0,
        max_depth: 20.0,
        min_altitude: 2.0,
        max_time: 100.0,
        nav_timeout: 3.0,
        guidance_timeout: 3.0,
        ..Limits::default()
    });
    let off = Monitor::new(Limits::default()).margins(0.0);
    assert!(off.iter().all(|l| l.ends_with(": off")), "{off:?}");
    m.input(Deploy(true), 0.0);
    for i in [
        Nav(X, 50.0),
        Nav(Y, 30.0),
        Nav(Depth, 5.2),
        Nav(Altitude, 12.0),
        Nav(Heading, 0.0),
        Nav(Speed, 1.0),
        Guidance("DESIRED_SPEED", 1.0),
    ] {
        m.input(i, 1.0);
    }
    let lines = m.margins(1.1);
    let want = [
        "region: 20.0 m inside (predicted 17.0 m, margin 2 m, stopping 3.0 m)",
        "max_depth 20.0 m: 14.8 m to go (depth 5.2 m)",
        "min_altitude 2.0 m: 10.0 m to spare (altitude 12.0 m, 0.1 s ago)",
        "max_time 100 s: 98.9 s left",
        "nav: oldest NAV_X 0.1 s ago (limit 3 s)",
        "guidance: last DESIRED_SPEED 0.1 s ago (limit 3 s)",
    ];
    assert_eq!(lines, want);
}

#[test]
fn the_stopping_distance_is_the_latency_and_the_braking() {
    let l = Limits::default();
    assert_eq!(l.stopping_distance(0.0), 0.0);
    assert_eq!(l.stopping_distance(1.0), 1.0 + 2.0);
    assert_eq!(l.stopping_distance(1.5), 1.5 + 4.5);
    assert_eq!(l.stopping_distance(-1.0), 0.0);
}
