//! pGuideDCF in a closed loop with auv-sim's simulated vehicle (the one uSimAUV and the
//! simulated front seat run), without the bus: the tests' shared harness.
#![allow(dead_code)]

use auv_sim::{
    DepthChannel, DepthParams, DisturbanceParams, DynamicsParams, SimVehicle, Vehicle,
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
use p_guide_dcf::{GuideConfig, GuideCore};

pub fn msg(key: &str, v: impl Into<Value>) -> Message {
    Message::notify(Bytes::copy_from_slice(key.as_bytes()), v, 0.0)
}

pub fn circle(x: f64, y: f64, r: f64) -> Obstacle {
    Obstacle::Circle(Circle::new(Vec2::new(x, y), r).unwrap())
}

/// The guidance and the simulated vehicle, ticking at 10 Hz.
pub struct Dive {
    pub ctx: AppContext,
    pub core: GuideCore,
    pub sim: SimVehicle,
    pub water: Water,
    pub t: f64,
    pub speed_cmd: f64,
    pub yaw_cmd: f64,
    pub depth_cmd: f64,
    /// Every DESIRED_DEPTH posted.
    pub depth_cmds: Vec<f64>,
    /// (t, position, depth, altitude) after each tick.
    pub track: Vec<(f64, Vec2, f64, Option<f64>)>,
    pub complete_at: Option<f64>,
    /// Every DCF_PHASE posted, with its time.
    pub phases: Vec<(f64, String)>,
    /// Every DCF_XTRACK posted, with its time.
    pub xtrack: Vec<(f64, f64)>,
    /// The times of the GPS fixes, and the dead reckoning's error just before each \[m\].
    pub fixes: Vec<(f64, f64)>,
    /// Every DESIRED_SPEED posted, with its time.
    pub speed_cmds: Vec<(f64, f64)>,
    /// Mail for the next tick.
    pending: Vec<Message>,
}

impl Dive {
    pub fn new(body: &str, water: Water, start: Vec2) -> Dive {
        Dive::disturbed(body, water, start, DisturbanceParams::default())
    }

    /// The same in `disturbance` (a current, the dead reckoning's drift, GPS at the surface).
    pub fn disturbed(
        body: &str,
        water: Water,
        start: Vec2,
        disturbance: DisturbanceParams,
    ) -> Dive {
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
            disturbance,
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
            phases: Vec::new(),
            xtrack: Vec::new(),
            fixes: Vec::new(),
            speed_cmds: Vec::new(),
            pending: Vec::new(),
        }
    }

    /// One tick: the navigation (and `extra`) in, the guidance, then the vehicle.
    pub fn tick(&mut self, extra: &[Message]) {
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
        mail.append(&mut self.pending);
        for m in mail.iter().chain(extra) {
            self.core.handle_mail(&mut self.ctx, m);
        }
        self.core.tick(&mut self.ctx);
        for o in self.ctx.take_outbox() {
            let Outgoing::Notify { key, value, .. } = o else {
                continue;
            };
            match (key.as_str(), &value) {
                ("DESIRED_SPEED", Value::Double(v)) => {
                    self.speed_cmd = *v;
                    self.speed_cmds.push((self.t, *v));
                }
                ("DESIRED_YAWRATE", Value::Double(v)) => {
                    self.yaw_cmd = compass_rate_deg_s_to_paper(*v)
                }
                ("DESIRED_DEPTH", Value::Double(v)) => {
                    self.depth_cmd = *v;
                    self.depth_cmds.push(*v);
                }
                ("DCF_COMPLETE", _) => self.complete_at = Some(self.t),
                ("DCF_PHASE", Value::String(s)) => self
                    .phases
                    .push((self.t, String::from_utf8_lossy(s).into_owned())),
                ("DCF_XTRACK", Value::Double(v)) => self.xtrack.push((self.t, *v)),
                _ => {}
            }
            if let Value::Double(d) = value {
                assert!(d.is_finite(), "{key} = {d} published");
            }
        }
        let error = (self.sim.navigate(&self.water).position - self.sim.state.position).norm();
        let stepped = self.sim.step(
            &self.water,
            self.speed_cmd,
            self.yaw_cmd,
            self.depth_cmd,
            45.0,
        );
        if stepped.fix {
            // as uSimAUV posts it
            self.fixes.push((self.t, error));
            self.pending.push(msg("GPS_UPDATE_RECEIVED", self.t));
        }
        let hits = stepped.hits;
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

    pub fn run(&mut self, seconds: f64, extra: &[Message]) {
        for _ in 0..(seconds * 10.0) as usize {
            self.tick(extra);
            if self.complete_at.is_some() {
                break;
            }
        }
    }

    /// The least horizontal distance of the track to `c`.
    pub fn nearest(&self, c: Vec2) -> f64 {
        self.track
            .iter()
            .map(|(_, p, _, _)| (p - c).norm())
            .fold(f64::INFINITY, f64::min)
    }
}
