//! pGuideDCF in the water column, in a closed loop with auv-sim's simulated vehicle (the one
//! uSimAUV and the simulated front seat run), without the bus: DESIRED_DEPTH for a leg's depth
//! or altitude, rocks passed over or gone round by their tops, the limits, and the surfacing
//! that ends a dive.

use auv_sim::{
    DepthChannel, DepthParams, DisturbanceParams, DynamicsParams, Seabed, SimVehicle, Vehicle,
    VehicleState, Water,
};
use bytes::Bytes;
use dcf::{Circle, Obstacle, Vec2};
use dcf_moos::nav::{
    compass_rate_deg_s_to_paper, paper_rate_to_compass_deg_s, paper_to_compass_deg,
};
use moos_lite::app::{AppContext, Outgoing};
use moos_lite::mission::Mission;
use moos_lite::wire::{Message, Value};
use p_guide_dcf::{GuideConfig, GuideCore, GuideState};

fn msg(key: &str, v: impl Into<Value>) -> Message {
    Message::notify(Bytes::copy_from_slice(key.as_bytes()), v, 0.0)
}

fn circle(x: f64, y: f64, r: f64) -> Obstacle {
    Obstacle::Circle(Circle::new(Vec2::new(x, y), r).unwrap())
}

/// The guidance and the simulated vehicle, ticking at 10 Hz.
struct Dive {
    ctx: AppContext,
    core: GuideCore,
    sim: SimVehicle,
    water: Water,
    t: f64,
    speed_cmd: f64,
    yaw_cmd: f64,
    depth_cmd: f64,
    /// Every DESIRED_DEPTH posted.
    depth_cmds: Vec<f64>,
    /// (t, position, depth, altitude) after each tick.
    track: Vec<(f64, Vec2, f64, Option<f64>)>,
    complete_at: Option<f64>,
}

impl Dive {
    fn new(body: &str, water: Water, start: Vec2) -> Dive {
        let t = 1000.0;
        let m = Mission::parse(
            &format!("ProcessConfig = pGuideDCF\n{{\n{body}\n}}\n"),
            "d.moos",
        )
        .unwrap();
        let cfg = GuideConfig::from_block(m.block("pGuideDCF").unwrap(), 10.0).unwrap();
        let mut ctx = AppContext::new("pGuideDCF", "pGuideDCF", t);
        let mut core = GuideCore::new(cfg, "auv1".into(), t);
        core.register(&mut ctx);
        ctx.take_outbox();
        let sim = SimVehicle::new(
            Vehicle::new(&DynamicsParams::default(), 0.1).unwrap(),
            DepthChannel::new(DepthParams::default(), 0.1).unwrap(),
            VehicleState::at_rest(start, 0.0),
            0.0,
            DisturbanceParams::default(),
            0,
            &water,
        );
        Dive {
            ctx,
            core,
            sim,
            water,
            t,
            speed_cmd: 0.0,
            yaw_cmd: 0.0,
            depth_cmd: 0.0,
            depth_cmds: Vec::new(),
            track: Vec::new(),
            complete_at: None,
        }
    }

    /// One tick: the navigation (and `extra`) in, the guidance, then the vehicle.
    fn tick(&mut self, extra: &[Message]) {
        self.ctx.set_now(self.t);
        let nav = self.sim.navigate(&self.water);
        let s = self.sim.state;
        let mut mail = vec![
            msg("NAV_X", nav.position.x),
            msg("NAV_Y", nav.position.y),
            msg("NAV_HEADING", paper_to_compass_deg(nav.heading)),
            msg("NAV_SPEED", s.surge.y),
            msg("NAV_YAW_RATE", paper_rate_to_compass_deg_s(s.yaw.y)),
            msg("NAV_DEPTH", nav.depth),
        ];
        if let Some(a) = nav.altitude {
            mail.push(msg("NAV_ALTITUDE", a));
        }
        for m in mail.iter().chain(extra) {
            self.core.handle_mail(&mut self.ctx, m);
        }
        self.core.tick(&mut self.ctx);
        for o in self.ctx.take_outbox() {
            let Outgoing::Notify { key, value, .. } = o else {
                continue;
            };
            match (key.as_str(), &value) {
                ("DESIRED_SPEED", Value::Double(v)) => self.speed_cmd = *v,
                ("DESIRED_YAWRATE", Value::Double(v)) => {
                    self.yaw_cmd = compass_rate_deg_s_to_paper(*v)
                }
                ("DESIRED_DEPTH", Value::Double(v)) => {
                    self.depth_cmd = *v;
                    self.depth_cmds.push(*v);
                }
                ("DCF_COMPLETE", _) => self.complete_at = Some(self.t),
                _ => {}
            }
            if let Value::Double(d) = value {
                assert!(d.is_finite(), "{key} = {d} published");
            }
        }
        let hits = self
            .sim
            .step(
                &self.water,
                self.speed_cmd,
                self.yaw_cmd,
                self.depth_cmd,
                45.0,
            )
            .hits;
        assert!(
            hits.is_empty(),
            "hit {hits:?} at {:?}",
            self.sim.state.position
        );
        self.t += 0.1;
        let p = self.sim.state.position;
        self.track.push((
            self.t,
            p,
            self.sim.vertical.depth,
            self.sim.altitude(&self.water),
        ));
    }

    fn run(&mut self, seconds: f64, extra: &[Message]) {
        for _ in 0..(seconds * 10.0) as usize {
            self.tick(extra);
            if self.complete_at.is_some() {
                break;
            }
        }
    }

    /// The least horizontal distance of the track to `c`.
    fn nearest(&self, c: Vec2) -> f64 {
        self.track
            .iter()
            .map(|(_, p, _, _)| (p - c).norm())
            .fold(f64::INFINITY, f64::min)
    }
}

/// A low rock (top 9 m) across the way at (20, 0), a tall one at (40, 0.5), the seabed at 15 m.
fn field() -> (Water, Vec<Message>) {
    let water = Water {
        obstacles: vec![circle(20.0, 0.0, 3.0), circle(40.0, 0.5, 2.0)],
        tops: vec![Some(9.0), None],
        seabed: Some(Seabed::Flat(15.0)),
    };
    let given = vec![
        msg("GIVEN_OBSTACLE", "x=20,y=0,radius=3,label=low,top_depth=9"),
        msg("GIVEN_OBSTACLE", "x=40,y=0.5,radius=2,label=tall"),
    ];
    (water, given)
}

#[test]
fn it_dives_passes_over_a_low_rock_goes_round_a_tall_one_and_surfaces_at_the_end() {
    let (water, given) = field();
    let mut d = Dive::new(
        "waypoints = pts={60,0}, depth=5\nactive_at_start = true\nresume = false",
        water,
        Vec2::new(0.0, 0.0),
    );
    d.run(200.0, &given);
    assert_eq!(d.core.state(), GuideState::Complete, "at {:?}", d.sim.state);
    // over the low rock's footprint at 5 m (its top at 9 m is below the band, 4 to 6 m)
    assert!(
        d.nearest(Vec2::new(20.0, 0.0)) < 3.0,
        "went round the low rock"
    );
    let over: Vec<_> = d
        .track
        .iter()
        .filter(|(_, p, _, _)| (p - Vec2::new(20.0, 0.0)).norm() < 3.0)
        .collect();
    assert!(
        over.iter()
            .all(|(_, _, z, a)| *z < 9.0 && a.is_some_and(|a| a > 2.0))
    );
    // round the tall one
    assert!(d.nearest(Vec2::new(40.0, 0.5)) > 2.0 + 0.5);
    // the depth it held between the rocks, and the end at the surface
    let mid: Vec<f64> = d
        .track
        .iter()
        .filter(|(_, p, _, _)| p.x > 25.0 && p.x < 35.0)
        .map(|(_, _, z, _)| *z)
        .collect();
    assert!(
        !mid.is_empty() && mid.iter().all(|z| (z - 5.0).abs() < 0.3),
        "{mid:?}"
    );
    let (_, _, z_end, _) = *d.track.last().unwrap();
    assert!(z_end < 0.5, "DCF_COMPLETE at {z_end} m");
    assert!(d.depth_cmds.iter().all(|c| (0.0..=100.0).contains(c)));
    assert_eq!(
        d.depth_cmds.last(),
        Some(&0.0),
        "surfacing: DESIRED_DEPTH 0"
    );
}

#[test]
fn with_every_rock_full_height_it_goes_round_the_low_one_too() {
    let (water, given) = field();
    let mut d = Dive::new(
        "waypoints = pts={60,0}, depth=5\nactive_at_start = true\nresume = false\ndepth_band = false",
        water,
        Vec2::new(0.0, 0.0),
    );
    d.run(200.0, &given);
    assert_eq!(d.core.state(), GuideState::Complete);
    assert!(
        d.nearest(Vec2::new(20.0, 0.0)) > 3.0 + 0.5,
        "over the low rock"
    );
}

#[test]
fn at_an_altitude_it_follows_a_sloping_seabed_and_never_comes_closer_than_its_limit() {
    // 8 m at the start, shoaling 0.1 m per metre east: 4 m deep at x = 40
    let water = Water {
        obstacles: vec![],
        tops: vec![],
        seabed: Some(Seabed::Plane {
            depth: 8.0,
            slope: Vec2::new(-0.1, 0.0),
        }),
    };
    let mut d = Dive::new(
        "waypoints = pts={40,0}, altitude=3\nactive_at_start = true\nresume = false\nmin_altitude = 2",
        water,
        Vec2::new(0.0, 0.0),
    );
    d.run(200.0, &[]);
    assert_eq!(d.core.state(), GuideState::Complete);
    let least = d
        .track
        .iter()
        .filter_map(|(_, _, _, a)| *a)
        .fold(f64::INFINITY, f64::min);
    assert!(least >= 2.0 - 0.05, "least altitude {least}");
    // once down, within 0.5 m of 3 m above the bottom along the slope
    let along: Vec<f64> = d
        .track
        .iter()
        .filter(|(_, p, _, _)| p.x > 15.0 && p.x < 35.0)
        .filter_map(|(_, _, _, a)| *a)
        .collect();
    assert!(!along.is_empty());
    assert!(along.iter().all(|a| (a - 3.0).abs() < 0.5), "{along:?}");
}

#[test]
fn the_limits_hold_and_are_counted_and_nonsense_never_reaches_the_depth_command() {
    let water = Water {
        obstacles: vec![],
        tops: vec![],
        seabed: Some(Seabed::Flat(40.0)),
    };
    let mut d = Dive::new(
        "waypoints = pts={200,0}, depth=150\nactive_at_start = true\nresume = false\nmax_depth = 20",
        water,
        Vec2::new(0.0, 0.0),
    );
    let junk = [
        msg("NAV_DEPTH", f64::NAN),
        msg("NAV_ALTITUDE", f64::INFINITY),
        msg("NAV_DEPTH", 1e9),
    ];
    for _ in 0..300 {
        d.tick(&junk);
    }
    assert!(d.depth_cmds.iter().all(|c| (0.0..=20.0).contains(c)));
    assert_eq!(d.depth_cmds.last(), Some(&20.0));
    let (_, _, clamps) = d.core.depth_command();
    assert!(clamps.max_depth >= 299, "{clamps:?}");
    // DCF_WAYPOINTS with a depth per vertex (z)
    d.core
        .handle_mail(&mut d.ctx, &msg("DCF_WAYPOINTS", "pts={50,0,3:100,0,12}"));
    for _ in 0..20 {
        d.tick(&[]);
    }
    assert_eq!(d.depth_cmds.last(), Some(&3.0));
}
