//! A survey in a closed loop without the bus: lanes flown as lines, the phases in order, the
//! surfacings for a fix (by the period and by the dead reckoning's error), RETURN, the time
//! limit, MOOS_MANUAL_OVERRIDE, the safety envelope, and station keeping at the end.

mod common;

use auv_sim::{DisturbanceParams, Seabed, Water};
use common::{Dive, msg};
use dcf::Vec2;
use p_guide_dcf::GuideState;
use p_guide_dcf::phases::Phase;

/// Open water 20 m deep.
fn open_water() -> Water {
    Water {
        obstacles: vec![],
        tops: vec![],
        seabed: Some(Seabed::Flat(20.0)),
    }
}

/// Dead reckoning that drifts 0.05 m/√s per axis, GPS above 0.5 m after 3 s at the surface.
fn dead_reckoning() -> DisturbanceParams {
    DisturbanceParams {
        drift_rate: 0.05,
        gps_depth: 0.5,
        gps_fix_time: 3.0,
        seed: 7,
        ..DisturbanceParams::default()
    }
}

/// Three 60 m lanes north-south, 10 m apart, from (10, 0).
const LANES: &str = "pts={10,0:10,60:20,60:20,0:30,0:30,60}";

fn phase_names(d: &Dive) -> Vec<String> {
    d.phases
        .iter()
        .map(|(_, p)| p.clone())
        .collect::<Vec<String>>()
}

/// The index of the first phase post after `from` that starts with `what`.
fn find(names: &[String], from: usize, what: &str) -> Option<usize> {
    names[from..]
        .iter()
        .position(|p| p.starts_with(what))
        .map(|i| i + from)
}

#[test]
fn a_survey_dives_flies_its_lanes_surfaces_for_a_fix_returns_and_holds() {
    let mut d = Dive::disturbed(
        &format!(
            "waypoints = {LANES}, depth=4\nactive_at_start = true\nresume = false\nlead = 5\n\
             lead_damper = 1\nsurface_period = 60\nmax_time_at_surface = 30\nreturn_point = 0,0\n\
             capture_radius = 2"
        ),
        open_water(),
        Vec2::new(0.0, 0.0),
        dead_reckoning(),
    );
    d.run(600.0, &[]);
    let names = phase_names(&d);
    eprintln!(
        "phases: {:?}\nfixes (t, DR error before): {:?}",
        d.phases, d.fixes
    );
    assert!(d.complete_at.is_some(), "not complete: {names:?}");
    assert_eq!(d.core.phase(), Phase::Hold);
    // every phase, in order
    let mut at = 0;
    for want in [
        "dive, reason=deploy",
        "survey, reason=at_depth",
        "ascend, reason=period",
        "at_surface, reason=at_surface",
        "dive, reason=gps_fix",
        "survey, reason=at_depth",
        "return, reason=pattern_done",
        "surface, reason=at_return_point",
        "hold, reason=at_surface",
    ] {
        at = find(&names, at, want).unwrap_or_else(|| panic!("no `{want}` after {at}: {names:?}"));
    }
    // a fix at each surfacing, and the dead reckoning's error before it was real
    assert!(!d.fixes.is_empty());
    assert!(d.fixes.iter().all(|(_, e)| *e > 0.0), "{:?}", d.fixes);
    // the lanes flown as lines: most of each lane within a metre of it
    let on_lanes: Vec<f64> = d.xtrack.iter().map(|(_, e)| e.abs()).collect();
    assert!(on_lanes.len() > 500, "{}", on_lanes.len());
    let within = on_lanes.iter().filter(|e| **e < 1.0).count() as f64 / on_lanes.len() as f64;
    assert!(within > 0.8, "{within}");
    // after each fix it went back to where it left the lane: every metre of every lane was
    // flown within 1.5 m at the survey's depth (3.5 m or deeper)
    let lanes = [
        (Vec2::new(10.0, 0.0), Vec2::new(10.0, 60.0)),
        (Vec2::new(20.0, 60.0), Vec2::new(20.0, 0.0)),
        (Vec2::new(30.0, 0.0), Vec2::new(30.0, 60.0)),
    ];
    for (a, b) in lanes {
        // (the first lane from 8 m on: the dive from the surface takes its start)
        for k in 8..=60 {
            let p = a + (b - a) * (k as f64 / 60.0);
            let flown = d
                .track
                .iter()
                .any(|(_, q, z, _)| *z >= 3.5 && (q - p).norm() < 1.5);
            assert!(
                flown || a.x == 10.0 && k < 12,
                "lane {a:?}-{b:?}: {p:?} not flown at depth"
            );
        }
    }
    // held at the surface at the end, near the return point
    let (_, p, z, _) = *d.track.last().unwrap();
    assert!(z < 0.5 && p.norm() < 3.0, "{p:?} at {z} m");
    assert_eq!(d.core.state(), GuideState::Complete);
}

#[test]
fn the_dead_reckoning_bound_brings_it_up_before_the_period() {
    let mut d = Dive::disturbed(
        &format!(
            "waypoints = {LANES}, depth=4\nactive_at_start = true\nresume = false\n\
             surface_period = 10000\nmax_dr_error = 4\ndr_drift_rate = 0.05\n\
             dr_distance_fraction = 0.02\nmax_time_at_surface = 30"
        ),
        open_water(),
        Vec2::new(0.0, 0.0),
        dead_reckoning(),
    );
    d.run(400.0, &[]);
    let (t, _) = d
        .phases
        .iter()
        .find(|(_, p)| p.starts_with("ascend, reason=dr_error"))
        .unwrap_or_else(|| panic!("{:?}", d.phases));
    let (dive_t, _) = d
        .phases
        .iter()
        .find(|(_, p)| p.starts_with("dive"))
        .unwrap();
    // 4 m = 2.45 * 0.05 * sqrt(t) + 0.02 * 1.5 m/s * t at about t = 90 s under way
    let under = t - dive_t;
    assert!((60.0..130.0).contains(&under), "up after {under} s");
    assert!(
        d.phases
            .iter()
            .any(|(_, p)| p.starts_with("dive, reason=gps_fix"))
    );
}

#[test]
fn return_on_request_at_once_and_a_cancelled_return_goes_back_to_the_lane() {
    let mut d = Dive::new(
        &format!(
            "waypoints = {LANES}, depth=4\nactive_at_start = true\nresume = false\nreturn_point = 0,-20"
        ),
        open_water(),
        Vec2::new(0.0, 0.0),
    );
    d.run(40.0, &[]);
    let index = d.core.active_index();
    // pMarineViewer's RETURN button: MOOS_MANUAL_OVERRIDE=false, RETURN=false, RETURN=true
    d.tick(&[
        msg("MOOS_MANUAL_OVERRIDE", "false"),
        msg("RETURN", "false"),
        msg("RETURN", "true"),
    ]);
    assert_eq!(d.core.phase(), Phase::Return);
    assert!(
        d.phases
            .last()
            .unwrap()
            .1
            .starts_with("return, reason=return_requested")
    );
    d.run(5.0, &[]);
    d.tick(&[msg("RETURN", "false")]);
    assert_eq!(d.core.phase(), Phase::Survey);
    assert_eq!(d.core.active_index(), index, "back on the lane it left");
    d.tick(&[msg("RETURN", "true")]);
    d.run(200.0, &[]);
    assert!(d.complete_at.is_some(), "{:?}", d.phases);
    let (_, p, z, _) = *d.track.last().unwrap();
    assert!(
        (p - Vec2::new(0.0, -20.0)).norm() < 3.0 && z < 0.5,
        "{p:?} {z}"
    );
}

#[test]
fn the_time_limit_sends_it_home() {
    let mut d = Dive::new(
        &format!(
            "waypoints = {LANES}, depth=4\nactive_at_start = true\nresume = false\nreturn_point = start\ntime_limit = 60"
        ),
        open_water(),
        Vec2::new(-5.0, 3.0),
    );
    d.run(300.0, &[]);
    let (t, _) = d
        .phases
        .iter()
        .find(|(_, p)| p.starts_with("return, reason=time_limit"))
        .unwrap_or_else(|| panic!("{:?}", d.phases));
    let (t0, _) = d.phases.first().unwrap();
    assert!((t - t0 - 60.0).abs() < 0.15, "{}", t - t0);
    assert!(d.complete_at.is_some());
    // home: `start`, where the mission began
    let (_, p, _, _) = *d.track.last().unwrap();
    assert!((p - Vec2::new(-5.0, 3.0)).norm() < 3.0, "{p:?}");
}

#[test]
fn manual_override_and_the_envelope_stop_the_commands() {
    let mut d = Dive::new(
        &format!("waypoints = {LANES}, depth=4\nactive_at_start = true\nresume = false"),
        open_water(),
        Vec2::new(0.0, 0.0),
    );
    d.run(30.0, &[]);
    assert_eq!(d.core.phase(), Phase::Survey);
    d.tick(&[msg("MOOS_MANUAL_OVERRIDE", "true")]);
    assert_eq!(d.core.state(), GuideState::Manual);
    let n = d.speed_cmds.len();
    assert_eq!(d.speed_cmds.last().unwrap().1, 0.0, "one stop");
    d.run(5.0, &[]);
    assert_eq!(d.speed_cmds.len(), n, "nothing more while manual");
    d.tick(&[msg("MOOS_MANUAL_OVERRIDE", "false")]);
    d.run(3.0, &[]);
    assert!(d.speed_cmds.len() > n + 20 && d.speed_cmds.last().unwrap().1 > 0.5);
    assert!(
        d.phases
            .iter()
            .any(|(_, p)| p.starts_with("survey, reason=manual_release"))
    );
    // the envelope: one stop, nothing after, until it is reset and DEPLOY comes again
    d.tick(&[msg("ENVELOPE_STATE", "breach,reason=max_depth")]);
    assert_eq!(d.core.state(), GuideState::Halted);
    let n = d.speed_cmds.len();
    d.run(5.0, &[msg("ENVELOPE_STATE", "breach,reason=max_depth")]);
    assert_eq!(d.speed_cmds.len(), n);
    d.run(2.0, &[msg("ENVELOPE_STATE", "ok")]);
    assert_eq!(d.core.phase(), Phase::Idle);
    assert_eq!(d.speed_cmds.len(), n, "a reset alone does not start it");
    d.tick(&[msg("DEPLOY", "true")]);
    d.run(2.0, &[]);
    assert!(d.speed_cmds.len() > n + 10);
    assert!(matches!(d.core.phase(), Phase::Dive | Phase::Survey));
}

#[test]
fn at_the_end_it_keeps_station_in_a_current() {
    let mut d = Dive::disturbed(
        "waypoints = pts={20,0}\nactive_at_start = true\nresume = false\nhold_radius = 3\nhold_outer_radius = 10\n",
        open_water(),
        Vec2::new(0.0, 0.0),
        DisturbanceParams {
            current: Vec2::new(0.0, 0.3),
            ..DisturbanceParams::default()
        },
    );
    d.run(60.0, &[]);
    let t_done = d.complete_at.expect("the way-point reached");
    // it goes on commanding: back toward the station whenever the current takes it out
    for _ in 0..1200 {
        d.tick(&[]);
    }
    let after: Vec<f64> = d
        .track
        .iter()
        .filter(|(t, ..)| *t > t_done + 30.0)
        .map(|(_, p, _, _)| (p - Vec2::new(20.0, 0.0)).norm())
        .collect();
    let most = after.iter().cloned().fold(0.0, f64::max);
    assert!(most < 10.0, "drifted {most} m from the station");
    assert_eq!(d.core.phase(), Phase::Hold);
}
