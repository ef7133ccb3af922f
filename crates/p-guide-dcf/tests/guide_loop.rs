//! pGuideDCF's logic in a closed loop with the vehicle model, without the bus: the same
//! messages the app would get, the same publications it would make.

use auv_sim::{DynamicsParams, Vehicle, VehicleState};
use bytes::Bytes;
use dcf::Vec2;
use dcf_moos::nav::{
    compass_rate_deg_s_to_paper, paper_rate_to_compass_deg_s, paper_to_compass_deg,
};
use moos_lite::app::{AppContext, Outgoing};
use moos_lite::mission::Mission;
use moos_lite::wire::{Message, Value};
use p_guide_dcf::{GuideConfig, GuideCore, GuideState};

fn core(body: &str, now: f64) -> GuideCore {
    let m = Mission::parse(
        &format!("ProcessConfig = pGuideDCF\n{{\n{body}\n}}\n"),
        "t.moos",
    )
    .unwrap();
    let cfg = GuideConfig::from_block(m.block("pGuideDCF").unwrap(), 10.0).unwrap();
    GuideCore::new(cfg, "auv1".into(), now)
}

fn msg(key: &str, v: impl Into<Value>) -> Message {
    Message::notify(Bytes::copy_from_slice(key.as_bytes()), v, 0.0)
}

fn nav_mail(s: &VehicleState) -> Vec<Message> {
    vec![
        msg("NAV_X", s.position.x),
        msg("NAV_Y", s.position.y),
        msg("NAV_HEADING", paper_to_compass_deg(s.heading)),
        msg("NAV_SPEED", s.surge.y),
        msg("NAV_YAW_RATE", paper_rate_to_compass_deg_s(s.yaw.y)),
    ]
}

fn take(ctx: &mut AppContext) -> Vec<(String, Value)> {
    ctx.take_outbox()
        .into_iter()
        .filter_map(|o| match o {
            Outgoing::Notify { key, value, .. } => Some((key, value)),
            _ => None,
        })
        .collect()
}

fn double(out: &[(String, Value)], key: &str) -> Option<f64> {
    out.iter()
        .rev()
        .find(|(k, _)| k == key)
        .and_then(|(_, v)| match v {
            Value::Double(d) => Some(*d),
            _ => None,
        })
}

struct Loop {
    ctx: AppContext,
    core: GuideCore,
    vehicle: Vehicle,
    state: VehicleState,
    speed_cmd: f64,
    yaw_cmd: f64,
    t: f64,
    published: Vec<(String, Value)>,
    /// Follow DESIRED_HEADING with a heading loop of this gain (uSimAUV's heading_control)
    /// instead of DESIRED_YAWRATE.
    heading_loop: Option<f64>,
    heading_cmd: f64,
}

impl Loop {
    fn new(body: &str, start: Vec2, heading: f64) -> Loop {
        let t = 1000.0;
        let mut ctx = AppContext::new("pGuideDCF", "pGuideDCF", t);
        let mut core = core(body, t);
        core.register(&mut ctx);
        ctx.take_outbox();
        Loop {
            ctx,
            core,
            vehicle: Vehicle::new(&DynamicsParams::default(), 0.1).unwrap(),
            state: VehicleState::at_rest(start, heading),
            speed_cmd: 0.0,
            yaw_cmd: 0.0,
            t,
            published: Vec::new(),
            heading_loop: None,
            heading_cmd: f64::NAN,
        }
    }

    /// Fails with the vehicle's position unless the guidance has completed.
    fn assert_complete(&self) {
        assert_eq!(
            self.core.state(),
            GuideState::Complete,
            "at {:?}",
            self.state.position
        );
    }

    /// One 0.1 s tick: nav in (unless `nav` is false), guidance, vehicle step.
    fn tick(&mut self, nav: bool, extra: &[Message]) {
        self.ctx.set_now(self.t);
        if nav {
            for m in nav_mail(&self.state) {
                self.core.handle_mail(&mut self.ctx, &m);
            }
        }
        for m in extra {
            self.core.handle_mail(&mut self.ctx, m);
        }
        self.core.tick(&mut self.ctx);
        let out = take(&mut self.ctx);
        if let Some(v) = double(&out, "DESIRED_SPEED") {
            self.speed_cmd = v;
        }
        if let Some(v) = double(&out, "DESIRED_YAWRATE") {
            self.yaw_cmd = compass_rate_deg_s_to_paper(v);
        }
        if let Some(v) = double(&out, "DESIRED_HEADING") {
            self.heading_cmd = v;
        }
        for (k, v) in &out {
            if let Value::Double(d) = v {
                assert!(d.is_finite(), "{k} = {d} published");
            }
        }
        self.published.extend(out);
        let yaw = match self.heading_loop {
            Some(k) if self.heading_cmd.is_finite() => auv_sim::heading_control(
                k,
                dcf_moos::nav::compass_deg_to_paper(self.heading_cmd),
                self.state.heading,
                38f64.to_radians(),
            ),
            _ => self.yaw_cmd,
        };
        self.state = self.vehicle.step(&self.state, self.speed_cmd, yaw);
        self.t += 0.1;
    }
}

#[test]
fn reaches_its_waypoints_around_a_contact() {
    let mut l = Loop::new(
        "waypoints = pts={30,0:30,20}\nactive_at_start = true\nresume = false",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    let rock = msg("SONAR_CONTACT", "x=15,y=0.5,radius=2,label=rock");
    let mut min_clear = f64::INFINITY;
    for _ in 0..3000 {
        l.tick(true, std::slice::from_ref(&rock));
        min_clear = min_clear.min((l.state.position - Vec2::new(15.0, 0.5)).norm() - 2.0);
        if l.core.state() == GuideState::Complete {
            break;
        }
    }
    l.assert_complete();
    assert!(min_clear > 0.0, "min clearance {min_clear}");
    assert!(
        l.published
            .iter()
            .any(|(k, v)| k == "DCF_COMPLETE" && *v == Value::from("true"))
    );
    assert_eq!(double(&l.published, "DESIRED_SPEED"), Some(0.0));
    assert_eq!(double(&l.published, "DCF_WPT_INDEX"), Some(2.0));
}

#[test]
fn stale_nav_commands_speed_zero_and_recovers() {
    let mut l = Loop::new(
        "waypoints = pts={100,0}\nactive_at_start = true\nresume = false\nstale_nav_timeout = 1.0",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..50 {
        l.tick(true, &[]);
    }
    assert!(l.speed_cmd > 0.5);
    for _ in 0..20 {
        l.tick(false, &[]);
    }
    assert_eq!(l.core.state(), GuideState::StaleNav);
    assert_eq!(l.speed_cmd, 0.0);
    assert!(
        l.ctx
            .run_warnings()
            .iter()
            .any(|(_, w)| w.contains("stale navigation"))
    );
    for _ in 0..5 {
        l.tick(true, &[]);
    }
    assert_eq!(l.core.state(), GuideState::Running);
    assert!(l.speed_cmd > 0.0);
    assert!(
        !l.ctx
            .run_warnings()
            .iter()
            .any(|(_, w)| w.contains("stale navigation"))
    );
}

#[test]
fn absurd_input_never_reaches_a_publication() {
    let mut l = Loop::new(
        "waypoints = pts={50,0}\nactive_at_start = true\nresume = false",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..20 {
        l.tick(true, &[]);
    }
    let bad = [
        msg("NAV_X", f64::NAN),
        msg("NAV_Y", f64::INFINITY),
        msg("NAV_HEADING", f64::NEG_INFINITY),
        msg("NAV_SPEED", 1e9),
        msg("NAV_YAW_RATE", f64::NAN),
        msg("NAV_X", "12"),
        msg("SONAR_CONTACT", "x=nan,y=1,radius=1"),
        msg("SONAR_CONTACT", "pts={0,0:1,1}"),
        msg("NODE_REPORT", "NAME=b,X=inf,Y=0"),
        msg("DCF_WAYPOINTS", "pts={1,nan}"),
        msg("DEPLOY", "perhaps"),
    ];
    for _ in 0..10 {
        l.tick(true, &bad);
    }
    assert!(
        l.ctx.run_warnings().len() >= 8,
        "{:?}",
        l.ctx.run_warnings()
    );
    assert_eq!(l.core.state(), GuideState::Running);
    // Bad values after the good nav of the same tick: the last good values stand.
    assert!(l.state.position.x.is_finite());
}

#[test]
fn deploy_starts_and_stops() {
    let mut l = Loop::new(
        "waypoints = pts={50,0}\nresume = false",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..10 {
        l.tick(true, &[]);
    }
    assert_eq!(l.core.state(), GuideState::Idle);
    assert_eq!(l.speed_cmd, 0.0);
    l.tick(true, &[msg("DEPLOY", "true")]);
    for _ in 0..20 {
        l.tick(true, &[]);
    }
    assert!(l.speed_cmd > 0.0);
    l.tick(true, &[msg("DCF_ACTIVE", 0.0)]);
    assert_eq!(l.core.state(), GuideState::Idle);
    assert_eq!(l.speed_cmd, 0.0);
}

#[test]
fn resumes_from_the_index_on_the_bus() {
    let mut l = Loop::new(
        "waypoints = pts={10,0:20,0:30,0}\nactive_at_start = true",
        Vec2::new(19.0, 0.0),
        0.0,
    );
    let mut idx = msg("DCF_WPT_INDEX", 2.0);
    idx.src = Bytes::from_static(b"pGuideDCF");
    l.tick(true, &[idx]);
    for _ in 0..20 {
        l.tick(true, &[]);
    }
    assert_eq!(l.core.active_index(), 2);
    // Heads for x = 30, not back to x = 10.
    assert!(l.state.position.x > 19.5, "{:?}", l.state.position);
}

#[test]
fn new_waypoints_replace_the_list() {
    let mut l = Loop::new(
        "waypoints = pts={50,0}\nactive_at_start = true\nresume = false",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..10 {
        l.tick(true, &[]);
    }
    l.tick(true, &[msg("DCF_WAYPOINTS", "pts={0,-40}")]);
    assert_eq!(l.core.waypoints(), &[Vec2::new(0.0, -40.0)]);
    for _ in 0..600 {
        l.tick(true, &[]);
        if l.core.state() == GuideState::Complete {
            break;
        }
    }
    assert_eq!(l.core.state(), GuideState::Complete);
    assert!((l.state.position - Vec2::new(0.0, -40.0)).norm() <= 1.5);
}

#[test]
fn out_of_range_obstacles_waypoints_and_floods_are_bounded() {
    let mut l = Loop::new(
        "waypoints = pts={50,0}\nactive_at_start = true\nresume = false",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..10 {
        l.tick(true, &[]);
    }
    // A circle that would cover the whole field, a far route: refused, the route stands.
    l.tick(
        true,
        &[
            msg("GIVEN_OBSTACLE", "x=1e300,y=0,radius=1e300,label=g"),
            msg("DCF_WAYPOINTS", "pts={1e8,0}"),
            msg("SONAR_CONTACT", 5.0),
        ],
    );
    assert_eq!(l.core.contact_count(), 0);
    assert_eq!(l.core.waypoints(), &[Vec2::new(50.0, 0.0)]);
    // A flood of distinct obstacles is held up to the cap.
    let flood: Vec<Message> = (0..1500)
        .map(|i| {
            msg(
                "GIVEN_OBSTACLE",
                format!("x={},y=900,radius=1,label=f{i}", 900 + i),
            )
        })
        .collect();
    l.tick(true, &flood);
    assert_eq!(l.core.contact_count(), p_guide_dcf::guide::MAX_OBSTACLES);
    let w = l.ctx.run_warnings();
    for needle in [
        "GIVEN_OBSTACLE rejected",
        "DCF_WAYPOINTS rejected",
        "SONAR_CONTACT is a number",
        "more than 1000 given obstacles",
    ] {
        assert!(w.iter().any(|(_, t)| t.contains(needle)), "{needle}: {w:?}");
    }
    // A heading far beyond a turn is wrapped: a stop command is a compass heading.
    let mut l = Loop::new(
        "waypoints = pts={50,0}\nactive_at_start = true\nresume = false\nstale_nav_timeout = 0.5",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    l.tick(true, &[msg("NAV_HEADING", 36_000.0 - 10.0)]);
    for _ in 0..10 {
        l.tick(false, &[]);
    }
    assert_eq!(l.core.state(), GuideState::StaleNav);
    let h = double(&l.published, "DESIRED_HEADING").unwrap();
    assert!((0.0..360.0).contains(&h) && (h - 350.0).abs() < 1e-6, "{h}");
}

#[test]
fn a_bad_index_on_the_bus_restarts_from_the_first_waypoint_with_a_warning() {
    for bad in [
        Value::from(-1.0),
        0.5.into(),
        3.0.into(),
        f64::NAN.into(),
        "one".into(),
    ] {
        let mut l = Loop::new(
            "waypoints = pts={10,0:20,0:30,0}\nactive_at_start = true",
            Vec2::new(0.0, 0.0),
            0.0,
        );
        l.tick(true, &[msg("DCF_WPT_INDEX", bad.clone())]);
        assert_eq!(l.core.active_index(), 0, "{bad:?}");
        assert!(
            l.ctx
                .run_warnings()
                .iter()
                .any(|(_, w)| w.contains("DCF_WPT_INDEX on the bus is not")),
            "{bad:?}: {:?}",
            l.ctx.run_warnings()
        );
    }
}

#[test]
fn every_tick_is_marked_before_its_commands() {
    use p_guide_dcf::guide::TickMark;
    let mut l = Loop::new(
        "waypoints = pts={30,0}\nactive_at_start = true",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    let mut marks = Vec::new();
    for i in 0..30 {
        let extra = if i == 3 {
            vec![
                msg("DCF_WPT_INDEX", 0.0),
                msg("NODE_REPORT", "NAME=b,X=50,Y=50"),
            ]
        } else {
            vec![]
        };
        let (before, t) = (l.published.len(), l.t);
        l.tick(i % 5 != 4, &extra);
        let out = &l.published[before..];
        // One marker per tick, first, whether or not the tick commanded anything.
        assert_eq!(out.iter().filter(|(k, _)| k == "DCF_TICK").count(), 1);
        assert_eq!(out[0].0, "DCF_TICK");
        let Value::String(s) = &out[0].1 else {
            panic!("DCF_TICK is a string")
        };
        let m: TickMark = std::str::from_utf8(s).unwrap().parse().unwrap();
        assert_eq!(m.time.to_bits(), t.to_bits());
        marks.push((m, out.iter().any(|(k, _)| k == "DESIRED_SPEED")));
    }
    // The first second waits for the bus's DCF_WPT_INDEX (and says until when), commanding
    // nothing; then the guidance commands every tick.
    assert_eq!(marks[0].0.resume_until, Some(1001.0));
    assert!(!marks[0].1 && marks[29].1);
    assert_eq!(marks[29].0.resume_until, None);
    // Counted: the inputs (the subscriptions) handed to the core since the previous tick, and
    // the last of them; DCF_WPT_INDEX, read once at start, is not one of them.
    assert_eq!(marks[0].0.mails, 5);
    assert_eq!(marks[0].0.last, Some(("NAV_YAW_RATE".into(), 0.0)));
    assert_eq!(marks[3].0.mails, 6);
    assert_eq!(marks[3].0.last, Some(("NODE_REPORT".into(), 0.0)));
    assert_eq!((marks[4].0.mails, marks[4].0.last.clone()), (0, None));
}

#[test]
fn tick_marks_false_posts_no_marker() {
    let mut l = Loop::new(
        "waypoints = pts={30,0}\nactive_at_start = true\nresume = false\ntick_marks = false",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..5 {
        l.tick(true, &[]);
    }
    assert!(l.published.iter().all(|(k, _)| k != "DCF_TICK"));
    assert!(l.published.iter().any(|(k, _)| k == "DESIRED_SPEED"));
}

/// `comms_timeout`: a fleet vehicle that hears no other vehicle does not move, stops when the
/// reports stop, and goes on when they come back.
#[test]
fn a_fleet_vehicle_that_hears_no_one_stops() {
    let mut l = Loop::new(
        "waypoints = pts={100,0}\nactive_at_start = true\nresume = false\ncomms_timeout = 2",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    let far = msg("NODE_REPORT", "NAME=b,X=-50,Y=-50,HDG=0,SPD=0");
    for _ in 0..20 {
        l.tick(true, &[]);
    }
    assert_eq!(l.core.state(), GuideState::NoComms);
    assert_eq!(l.speed_cmd, 0.0);
    assert!((l.state.position - Vec2::new(0.0, 0.0)).norm() < 1e-9);
    assert!(
        l.ctx
            .run_warnings()
            .iter()
            .any(|(_, w)| w.contains("no other vehicle heard"))
    );
    for _ in 0..50 {
        l.tick(true, std::slice::from_ref(&far));
    }
    assert_eq!(l.core.state(), GuideState::Running);
    assert!(l.speed_cmd > 0.5, "{}", l.speed_cmd);
    assert!(
        !l.ctx
            .run_warnings()
            .iter()
            .any(|(_, w)| w.contains("no other vehicle heard"))
    );
    // silence: still running for comms_timeout, then speed 0
    for _ in 0..19 {
        l.tick(true, &[]);
    }
    assert_eq!(l.core.state(), GuideState::Running);
    for _ in 0..3 {
        l.tick(true, &[]);
    }
    assert_eq!(l.core.state(), GuideState::NoComms);
    assert_eq!(l.speed_cmd, 0.0);
    for _ in 0..5 {
        l.tick(true, std::slice::from_ref(&far));
    }
    assert_eq!(l.core.state(), GuideState::Running);
    assert!(l.speed_cmd > 0.0);
}

/// A report that is not renewed is a circle growing by peer_max_speed x its age: without the
/// fleet rule until node_report_timeout forgets it, with it up to (comms_timeout + 1 s) x top
/// speed + the braking distance, and then kept.
#[test]
fn a_stale_report_grows_by_top_speed_times_its_age() {
    let v = 3.0 * dcf::frames::KNOT;
    let a = 1.5 * dcf::frames::KNOT;
    for (body, forgotten) in [
        ("agent_radius = 2\nnode_report_timeout = 5", true),
        (
            "agent_radius = 2\nnode_report_timeout = 5\ncomms_timeout = 2",
            false,
        ),
    ] {
        let mut l = Loop::new(
            &format!("waypoints = pts={{100,0}}\nactive_at_start = true\nresume = false\n{body}"),
            Vec2::new(0.0, 0.0),
            0.0,
        );
        let b = msg("NODE_REPORT", "NAME=b,X=60,Y=40");
        let c = msg("NODE_REPORT", "NAME=c,X=-60,Y=-40");
        l.tick(true, &[b, c.clone()]);
        let t0 = l.t - 0.1;
        for _ in 0..25 {
            l.tick(true, std::slice::from_ref(&c));
        }
        let regions = l.core.peer_regions(l.t);
        let (_, p, age, r) = regions.iter().find(|r| r.0 == "b").unwrap();
        assert_eq!(*p, Vec2::new(60.0, 40.0));
        assert!((age - (l.t - t0)).abs() < 1e-9);
        assert!((r - (2.0 + v * age)).abs() < 1e-9, "{r} at {age}");
        for _ in 0..75 {
            l.tick(true, std::slice::from_ref(&c));
        }
        let b = l.core.peer_regions(l.t).into_iter().find(|r| r.0 == "b");
        if forgotten {
            assert!(b.is_none(), "{b:?}");
        } else {
            let (_, _, age, r) = b.unwrap();
            assert!(age > 9.9);
            let cap = 2.0 + v * (2.0 + 1.0) + v * v / (2.0 * a);
            assert!((r - cap).abs() < 1e-9, "{r} vs {cap}");
        }
    }
}

/// The grown region is an obstacle like any other: the vehicle keeps its margin from it.
#[test]
fn the_vehicle_keeps_clear_of_a_silent_vehicle_region() {
    let mut l = Loop::new(
        "waypoints = pts={50,0}\nactive_at_start = true\nresume = false\nagent_radius = 2\n\
         comms_timeout = 2\nsensor_range = 10",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    let b = msg("NODE_REPORT", "NAME=b,X=25,Y=0.5");
    let c = msg("NODE_REPORT", "NAME=c,X=-60,Y=-40");
    l.tick(true, &[b, c.clone()]);
    let v = 3.0 * dcf::frames::KNOT;
    let a = 1.5 * dcf::frames::KNOT;
    let cap = 2.0 + v * (2.0 + 1.0) + v * v / (2.0 * a);
    let mut min_clear = f64::INFINITY;
    for _ in 0..3000 {
        l.tick(true, std::slice::from_ref(&c));
        min_clear = min_clear.min((l.state.position - Vec2::new(25.0, 0.5)).norm() - cap);
        if l.core.state() == GuideState::Complete {
            break;
        }
    }
    l.assert_complete();
    assert!(min_clear > 0.9, "{min_clear} m from the grown region");
}

/// DESIRED_HEADING carries the turn's feed-forward (NAV_HEADING + DESIRED_YAWRATE / k), so a
/// vehicle whose heading loop of gain k follows it gets around the contact as the yaw-rate
/// commands would take it.
#[test]
fn a_heading_loop_follows_desired_heading_around_a_contact() {
    let body = "waypoints = pts={30,0:30,20}\nactive_at_start = true\nresume = false\nheading_loop_gain = 2";
    let mut l = Loop::new(body, Vec2::new(0.0, 0.0), 0.0);
    l.heading_loop = Some(2.0);
    let rock = msg("SONAR_CONTACT", "x=15,y=0.5,radius=2,label=rock");
    let mut min_clear = f64::INFINITY;
    let mut checked = 0;
    for _ in 0..3000 {
        let nav_heading = paper_to_compass_deg(l.state.heading);
        l.published.clear();
        l.tick(true, std::slice::from_ref(&rock));
        if let (Some(h), Some(r)) = (
            double(&l.published, "DESIRED_HEADING"),
            double(&l.published, "DESIRED_YAWRATE"),
        ) {
            let want = (nav_heading + r / 2.0).rem_euclid(360.0);
            let diff = (h - want + 540.0).rem_euclid(360.0) - 180.0;
            assert!(diff.abs() < 1e-6, "DESIRED_HEADING {h}, want {want}");
            checked += 1;
        }
        min_clear = min_clear.min((l.state.position - Vec2::new(15.0, 0.5)).norm() - 2.0);
        if l.core.state() == GuideState::Complete {
            break;
        }
    }
    l.assert_complete();
    assert!(checked > 100, "{checked}");
    assert!(min_clear >= 1.0, "clearance {min_clear}");
    // heading_loop_gain = 0: DESIRED_HEADING is phi_c, not the feed-forward
    let mut l = Loop::new(
        "waypoints = pts={0,30}\nactive_at_start = true\nresume = false\nheading_loop_gain = 0",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..3 {
        l.tick(true, &[]);
    }
    let h = double(&l.published, "DESIRED_HEADING").unwrap();
    assert!(
        (h - 0.0).abs() < 1e-6 || (h - 360.0).abs() < 1e-6,
        "phi_c north: {h}"
    );
}

/// A wall of given obstacles across the way, open only at its south end: with `plan_route` the
/// vehicle plans through the GIVEN_OBSTACLEs, posts the route for the viewer and heads for the
/// end of the wall at once; with it off it finds the wall with its 10 m sensor range, and takes
/// longer. Neither touches the wall. Four of the wall's obstacles are also reported by the sonar
/// under their given labels (as uSimAUV labels its contacts from the obstacle file): the contact
/// takes the given obstacle's place among what is sensed, and the map keeps it.
#[test]
fn given_obstacles_are_planned_through() {
    let wall: Vec<Message> = (0..21)
        .map(|k| {
            msg(
                "GIVEN_OBSTACLE",
                format!("x=20,y={},radius=1.2,label=w{k}", -10 + 2 * k).as_str(),
            )
        })
        .collect();
    let run = |plan: bool| {
        let mut l = Loop::new(
            &format!(
                "waypoints = pts={{40,0}}\nactive_at_start = true\nresume = false\nplan_route = {plan}"
            ),
            Vec2::new(0.0, 0.0),
            std::f64::consts::FRAC_PI_2,
        );
        let sonar: Vec<Message> = [9, 10, 11, 12]
            .iter()
            .map(|k| {
                msg(
                    "SONAR_CONTACT",
                    format!("x=20,y={},radius=1.2,label=w{k}", -10 + 2 * k).as_str(),
                )
            })
            .collect();
        let mut min_clear = f64::INFINITY;
        for step in 0..3000 {
            l.tick(true, if step == 0 { &wall } else { &sonar });
            for k in 0..21 {
                let c = Vec2::new(20.0, (-10 + 2 * k) as f64);
                min_clear = min_clear.min((l.state.position - c).norm() - 1.2);
            }
            if l.core.state() == GuideState::Complete {
                return (l.t - 1000.0, min_clear, l.published);
            }
        }
        panic!(
            "not reached (plan_route = {plan}) at {:?}",
            l.state.position
        );
    };
    let (t_plan, clear_plan, published) = run(true);
    let (t_sensed, clear_sensed, _) = run(false);
    assert!(
        clear_plan > 1.0 && clear_sensed > 0.9,
        "{clear_plan} {clear_sensed}"
    );
    eprintln!("planned {t_plan:.1} s, sensed {t_sensed:.1} s");
    assert!(t_plan < 0.9 * t_sensed, "{t_plan} s against {t_sensed} s");
    let routes: Vec<moos_lite::ivp::XYSegList> = published
        .iter()
        .filter_map(|(k, v)| match v {
            Value::String(s) if k == "VIEW_SEGLIST" => {
                let seg = moos_lite::ivp::XYSegList::parse(&String::from_utf8_lossy(s)).ok()?;
                (seg.label.as_deref() == Some("auv1_route") && !seg.pts.is_empty()).then_some(seg)
            }
            _ => None,
        })
        .collect();
    assert!(!routes.is_empty() && routes[0].pts.len() >= 3, "{routes:?}");
    // every route goes round the south end of the wall: none crosses x = 20 along it
    for seg in &routes {
        for w in seg.pts.windows(2) {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            if (x0 - 20.0) * (x1 - 20.0) < 0.0 {
                let y = y0 + (y1 - y0) * (20.0 - x0) / (x1 - x0);
                assert!(y < -11.0, "crosses the wall at y = {y}: {seg:?}");
            }
        }
    }
}

/// Two vehicles, each the other's region, as in the fleet: `NODE_REPORT`s every `period` ticks
/// (one in `lose` of them lost), each vehicle on its own tick. Returns the least distance
/// between them and whether both arrived.
fn encounter(starts: [(Vec2, f64, Vec2); 2], period: usize, lose: usize) -> (f64, bool) {
    let body = |w: Vec2| {
        format!(
            "waypoints = pts={{{},{}}}\nactive_at_start = true\nresume = false\nagent_radius = 2\n\
             comms_timeout = 1.5\nsensor_range = 10\ncapture_radius = 1",
            w.x, w.y
        )
    };
    let mut v: Vec<Loop> = starts
        .iter()
        .map(|&(p, h, w)| Loop::new(&body(w), p, h))
        .collect();
    let names = ["charlie", "delta"];
    let mut least = f64::INFINITY;
    let mut sent = 0usize;
    for k in 0..2000usize {
        let mut mail: [Vec<Message>; 2] = [Vec::new(), Vec::new()];
        if k.is_multiple_of(period) {
            for i in 0..2 {
                sent += 1;
                if lose > 0 && sent.is_multiple_of(lose) {
                    continue;
                }
                let s = &v[i].state;
                mail[1 - i].push(msg(
                    "NODE_REPORT",
                    format!(
                        "NAME={},X={:.2},Y={:.2},SPD={:.2},HDG={:.2}",
                        names[i],
                        s.position.x,
                        s.position.y,
                        s.surge.y,
                        paper_to_compass_deg(s.heading)
                    ),
                ));
            }
        }
        for i in 0..2 {
            v[i].tick(true, &mail[i]);
        }
        least = least.min((v[0].state.position - v[1].state.position).norm());
        if v.iter().all(|l| l.core.state() == GuideState::Complete) {
            return (least, true);
        }
    }
    (least, false)
}

/// Another vehicle moves: two vehicles that met nearly head on, stopped side by side 2.07 m apart
/// and set off together (the fleet's charlie and delta, each wanting the other's side) must not
/// close in on each other as they go. Each one's region covers where the other goes relative to
/// it over peer_lead_time; with peer_lead_time = 0 (a circle where it was reported) they came
/// within 1.82 m.
#[test]
fn two_vehicles_side_by_side_do_not_close_in_on_each_other() {
    let compass = dcf_moos::nav::compass_deg_to_paper;
    let charlie = (
        Vec2::new(3.56, 31.05),
        compass(283.7),
        Vec2::new(29.0, 58.0),
    );
    let delta = (Vec2::new(3.58, 33.12), compass(259.2), Vec2::new(33.0, 2.0));
    for (period, lose) in [(1, 0), (2, 5), (2, 3)] {
        let (least, arrived) = encounter([charlie, delta], period, lose);
        assert!(arrived, "reports every {period} ticks, 1 in {lose} lost");
        assert!(
            least >= 2.0,
            "reports every {period} ticks, 1 in {lose} lost: {least:.2} m apart"
        );
    }
}

/// The sweep's geometry: another vehicle's reported velocity (SPD along HDG, SPD at most
/// peer_max_speed) less this vehicle's, times peer_lead_time; none with peer_lead_time = 0.
#[test]
fn another_vehicle_region_is_swept_where_it_goes_relative_to_this_one() {
    let v_max = 3.0 * dcf::frames::KNOT;
    for (lead_time, spd, hdg, expect) in [
        // coming west at 1.5 m/s toward a vehicle at rest: 1.5 m west in 1 s
        (1.0, 1.5, 270.0, Vec2::new(-1.5, 0.0)),
        // north at 1 m/s for 2 s
        (2.0, 1.0, 0.0, Vec2::new(0.0, 2.0)),
        // a report faster than a vehicle can go is taken at peer_max_speed
        (1.0, 10.0, 90.0, Vec2::new(v_max, 0.0)),
        (0.0, 1.5, 270.0, Vec2::zeros()),
    ] {
        let mut l = Loop::new(
            &format!(
                "waypoints = pts={{100,0}}\nactive_at_start = true\nresume = false\n\
                 agent_radius = 2\npeer_lead_time = {lead_time}"
            ),
            Vec2::new(0.0, 0.0),
            0.0,
        );
        let b = msg(
            "NODE_REPORT",
            format!("NAME=b,X=20,Y=30,SPD={spd},HDG={hdg}"),
        );
        l.tick(true, std::slice::from_ref(&b));
        let lead = l.core.peer_lead("b").unwrap();
        assert!(
            (lead - expect).norm() < 1e-9,
            "{lead_time} s, SPD={spd} HDG={hdg}: {lead:?}"
        );
    }
    // and relative to a vehicle under way: keeping pace, a circle where it is
    let mut l = Loop::new(
        "waypoints = pts={100,0}\nactive_at_start = true\nresume = false\nagent_radius = 2",
        Vec2::new(0.0, 0.0),
        0.0,
    );
    for _ in 0..100 {
        l.tick(true, &[]);
    }
    let (spd, hdg) = (l.state.surge.y, paper_to_compass_deg(l.state.heading));
    assert!(spd > 1.0, "{spd}");
    let b = msg(
        "NODE_REPORT",
        format!("NAME=b,X=20,Y=30,SPD={spd},HDG={hdg}"),
    );
    l.tick(true, std::slice::from_ref(&b));
    let lead = l.core.peer_lead("b").unwrap();
    assert!(lead.norm() < 0.2, "{lead:?} at {spd} m/s");
}
