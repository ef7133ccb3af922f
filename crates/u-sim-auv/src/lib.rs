//! uSimAUV: closes the loop on the bench. It integrates the paper's second-order surge-speed
//! and yaw-rate dynamics (eqs 17–18, Tables I and III, with level and rate saturation) at a
//! fixed sample time of MOOS time, whatever the time warp, and simulates the sonar of the
//! paper's section V. Names and units are uSimMarine's, so it drops in for it. Under water
//! it runs auv-sim's water column: the depth the front seat holds for DESIRED_DEPTH, the
//! seabed and the altimeter, rocks with a top, a sonar with a vertical beam and a GPS that
//! works only at the surface.
//!
//! With `mode = sonar_only` (hardware in the loop, where the front seat moves the vehicle and
//! iIver2 publishes its navigation) it runs no dynamics: it simulates the sonar alone, from
//! the NAV_X/NAV_Y/NAV_HEADING it reads.
//!
//! The simulated vehicle obeys the safety envelope (pSafetyEnvelope) as iIver2 does: from an
//! `ENVELOPE_STATE` that starts with `breach` (or, with `envelope_timeout`, from the
//! envelope's silence) until `ENVELOPE_STATE = ok`, every DESIRED_* is ignored (counted) and
//! it flies the envelope's safe state (`p_safety_envelope::gate`).

// Config errors are moos-lite's `MissionError`, large because it carries the file, line, key
// and texts; it is built once, at startup, so its size costs nothing.
#![allow(clippy::result_large_err)]

mod config;

use auv_sim::trajectory::Vertical;
use auv_sim::{
    BeamView, ContactSource, DepthChannel, Hit, NoisySonar, SimVehicle, Vehicle, VehicleState,
    Water, heading_control,
};
use dcf::Vec2;
use dcf_moos::nav::{
    compass_deg_to_paper, compass_rate_deg_s_to_paper, paper_rate_to_compass_deg_s,
    paper_to_compass_deg, wrap,
};
use dcf_moos::{LabeledObstacle, format_contact_in_column, view_polygon};
use moos_geodesy::Geodesy;
use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::ivp::NodeReport;
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::Message;
use p_safety_envelope::gate::{Change, Gate};

use auv_sim::TrajectoryWriter;
pub use config::{SimConfig, SimMode};
use dcf_moos::vehicle_block::{self, create_trajectory, geodesy_about, load_obstacle_file};

/// Steps taken in one iterate at most: past this the simulation is too far behind MOOS time
/// (a stopped process, a jump of the clock) and jumps ahead with a run warning instead.
const MAX_CATCH_UP_STEPS: usize = 10_000;

/// Commands beyond these are absurd for an Iver 2 and are rejected.
const MAX_ABS_SPEED_CMD: f64 = 20.0; // m/s
const MAX_ABS_YAW_RATE_CMD: f64 = 360.0; // deg/s
const MAX_ABS_HEADING_CMD: f64 = 36_000.0; // deg
const MAX_DEPTH_CMD: f64 = 11_000.0; // m: deeper than any sea

/// In `sonar_only`: navigation beyond these is rejected (pGuideDCF's bounds).
const MAX_ABS_NAV_XY: f64 = 1e7; // m
const MAX_ABS_NAV_HEADING: f64 = 36_000.0; // deg

/// In `sonar_only`: NAV_X, NAV_Y or NAV_HEADING older than this (s of MOOS time) makes the
/// navigation stale, and the sonar silent.
pub const NAV_STALE_AFTER: f64 = 2.0;

const NAV_STALE_WARNING: &str =
    "navigation stale (no NAV_X/NAV_Y/NAV_HEADING for 2 s): no SONAR_CONTACT";

/// The navigation read from the bus in `sonar_only`: each value with the MOOS time it came.
#[derive(Debug, Clone, Copy, Default)]
struct NavIn {
    x: Option<(f64, f64)>,
    y: Option<(f64, f64)>,
    heading: Option<(f64, f64)>,
    depth: Option<(f64, f64)>,
}

impl NavIn {
    /// The position and compass heading, when all three came within
    /// [`NAV_STALE_AFTER`] of `now`.
    fn fresh(&self, now: f64) -> Option<(Vec2, f64)> {
        let (x, tx) = self.x?;
        let (y, ty) = self.y?;
        let (h, th) = self.heading?;
        let oldest = tx.min(ty).min(th);
        (now - oldest <= NAV_STALE_AFTER).then_some((Vec2::new(x, y), h))
    }
}

pub struct USimAuv {
    cfg: SimConfig,
    /// The vehicle in its water (dynamics, depth, disturbance, collisions).
    sim: SimVehicle,
    /// The obstacles with their tops, and the seabed.
    water: Water,
    sim_time: Option<f64>,
    speed_cmd: f64,
    yaw_rate_cmd: f64,
    heading_cmd: Option<f64>,
    /// DESIRED_DEPTH \[m\] (0 until one comes).
    depth_cmd: f64,
    /// MOOS time of the last accepted DESIRED_* command.
    last_cmd_time: Option<f64>,
    commands_timed_out: bool,
    obstacles: Vec<LabeledObstacle>,
    sonar: NoisySonar,
    last_sonar: f64,
    last_views: f64,
    trajectory: Option<TrajectoryWriter>,
    /// Node reports posted, for INDEX; DEPLOY, DCF_PHASE and IVPHELM_ALLSTOP as heard, for
    /// MODE and ALLSTOP.
    reports: u64,
    deployed: Option<bool>,
    phase: Option<String>,
    allstop: Option<String>,
    /// `sonar_only`: the navigation read, when the app started, and whether it is stale.
    nav_in: NavIn,
    started: f64,
    nav_stale: bool,
    /// MOOS's geodesy about the mission's LatOrigin/LongOrigin, when it has both: NAV_LAT and
    /// NAV_LONG from NAV_X/NAV_Y by its UTM pair, as uSimMarine computes them.
    geodesy: Option<Geodesy>,
    /// The safety envelope's state, obeyed.
    gate: Gate,
    /// While the gate is closed: the safe state's heading (paper frame, unwrapped near the
    /// vehicle's), or None to hold the heading (yaw rate 0).
    safe_heading: Option<f64>,
}

impl USimAuv {
    fn sonar_only(&self) -> bool {
        self.cfg.mode == SimMode::SonarOnly
    }

    fn step_once(&mut self, ctx: &mut AppContext) {
        let state = &self.sim.state;
        // The envelope's safe state steers to its heading (or holds the heading), whichever
        // command the helm uses.
        let (by_heading, target) = if self.gate.is_safe() {
            (true, self.safe_heading)
        } else {
            (self.cfg.heading_control, self.heading_cmd)
        };
        let omega_cmd = match (by_heading, target) {
            // A proportional heading loop, so the sim also closes the loop for heading helms.
            (true, Some(phi_c)) => heading_control(
                self.cfg.heading_gain,
                phi_c,
                state.heading,
                self.cfg.dynamics.limits().w_max,
            ),
            (true, None) => 0.0,
            (false, _) => self.yaw_rate_cmd,
        };
        let events = self.sim.step(
            &self.water,
            self.speed_cmd,
            omega_cmd,
            self.depth_cmd,
            self.cfg.depth.max_pitch_deg,
        );
        if events.fix {
            ctx.notify("GPS_UPDATE_RECEIVED", ctx.moos_time());
        }
        for hit in events.hits {
            let label = match hit {
                Hit::Obstacle(i) => self.obstacles[i].label.clone(),
                Hit::Seabed => "seabed".to_string(),
            };
            ctx.notify("OBSTACLE_HIT", label.as_str());
            match hit {
                Hit::Obstacle(_) => ctx.event(format!("vehicle entered obstacle {label}")),
                Hit::Seabed => ctx.event(format!(
                    "vehicle touched the seabed at {:.1} m",
                    self.sim.vertical.depth
                )),
            }
            ctx.run_warning(format!("collision with {label}"));
        }
    }

    fn publish_nav(&mut self, ctx: &mut AppContext) {
        let t = self.sim_time.unwrap_or(ctx.moos_time());
        // What the navigation says: the truth, or the truth with its errors.
        let nav = self.sim.navigate(&self.water);
        let (position, heading) = (nav.position, nav.heading);
        let s = self.sim.state;
        let hdg = paper_to_compass_deg(heading);
        ctx.notify("NAV_X", position.x);
        ctx.notify("NAV_Y", position.y);
        ctx.notify("NAV_HEADING", hdg);
        ctx.notify("NAV_SPEED", s.surge.y);
        ctx.notify("NAV_YAW_RATE", paper_rate_to_compass_deg_s(s.yaw.y));
        ctx.notify("NAV_DEPTH", nav.depth);
        ctx.notify("NAV_Z", -nav.depth);
        ctx.notify("NAV_PITCH", self.sim.vertical.pitch);
        if let Some(a) = nav.altitude {
            ctx.notify("NAV_ALTITUDE", a);
        }
        let latlon = match self
            .geodesy
            .map(|g| g.utm_to_latlon(position.x, position.y))
        {
            Some(Ok(latlon)) => Some(latlon),
            Some(Err(_)) => {
                // Only far from the origin or across a UTM zone boundary (MOOS would not
                // return at all there); one counted warning text, not one per position.
                ctx.run_warning(
                    "no latitude/longitude for this position: NAV_LAT/NAV_LONG not published",
                );
                None
            }
            None => None,
        };
        if let Some((lat, lon)) = latlon {
            ctx.notify("NAV_LAT", lat);
            ctx.notify("NAV_LONG", lon);
        }
        if self.cfg.node_report {
            let r = NodeReport {
                name: self
                    .cfg
                    .vehicle_name
                    .clone()
                    .unwrap_or_else(|| ctx.community().to_string()),
                x: position.x,
                y: position.y,
                spd: s.surge.y,
                hdg,
                dep: nav.depth,
                lat: latlon.map(|l| l.0),
                lon: latlon.map(|l| l.1),
                vtype: self.cfg.vehicle_type.clone(),
                mode: Some(self.node_mode()),
                allstop: Some(self.allstop.clone().unwrap_or_else(|| "clear".into())),
                altitude: nav.altitude,
                index: self.reports,
                yaw: Some(NodeReport::yaw_of_heading(hdg)),
                time: t,
                length: Some(self.cfg.vehicle_length),
            };
            self.reports += 1;
            ctx.notify("NODE_REPORT_LOCAL", r.spec());
        }
        let clearance = self.sim.clearance(&self.water);
        let vertical = Vertical {
            depth: self.sim.vertical.depth,
            altitude: self.sim.altitude(&self.water),
            depth_cmd: self.depth_cmd,
            pitch: self.sim.vertical.pitch,
        };
        if let Some(w) = self.trajectory.as_mut() {
            let _ = w.row(t, &s, clearance, &vertical);
        }
    }

    /// The node report's MODE, as pNodeReporter makes it of a helm's state: DRIVE while the
    /// guidance is deployed (with its phase, `MODE@ACTIVE:SURVEY`, when it posts one), PARK
    /// otherwise.
    fn node_mode(&self) -> String {
        match (self.deployed, &self.phase) {
            (Some(false), _) => "PARK".into(),
            (_, Some(p)) => format!("MODE@ACTIVE:{}", p.to_ascii_uppercase()),
            (Some(true), None) => "DRIVE".into(),
            (None, None) => "PARK".into(),
        }
    }

    fn publish_sonar(&mut self, ctx: &mut AppContext) {
        let view = self.water.has_depth().then(|| BeamView {
            depth: self.sim.vertical.depth,
            half_angle: (self.cfg.sonar_vertical_beam / 2.0).to_radians(),
            tilt: self.cfg.sonar_tilt.to_radians(),
            tops: &self.water.tops,
        });
        self.sonar.sweep_in(
            self.sim.state.position,
            &self.water.obstacles,
            view,
            self.cfg.sonar_period,
        );
        let expires = ctx.moos_time() + self.cfg.contact_lifetime;
        if let Some(w) = self.trajectory.as_mut() {
            // At every sweep, so a killed simulator loses well under a second of its log.
            let _ = w.flush();
        }
        // A sonar measures where a contact is from the vehicle: placed from the navigated
        // position, a contact carries the dead reckoning's drift too.
        let drift = self.sim.disturbance.drift();
        for c in self.sonar.last() {
            let label = match c.source {
                ContactSource::Obstacle(i) => self.obstacles[i].label.clone(),
                ContactSource::False(n) => format!("false_contact_{n}"),
            };
            let seen = c.obstacle.translated(drift);
            let spec = format_contact_in_column(&seen, &label, c.top, Some(expires));
            ctx.notify("SONAR_CONTACT", spec);
        }
    }

    fn publish_views(&mut self, ctx: &mut AppContext) {
        for o in &self.obstacles {
            let mut v = view_polygon(&o.obstacle, &o.label, "gray");
            if let Some(t) = o.top_depth {
                // the top, for viewers that read it (pMarineViewer ignores the field)
                v.push_str(&format!(",top_depth={}", moos_lite::ivp::format_num(t, 2)));
            }
            ctx.notify("VIEW_POLYGON", v);
        }
    }

    /// The gate changed: closed or opened, the guidance's commands are dropped (after a
    /// breach, the vehicle waits for new ones).
    fn gate_changed(&mut self, ctx: &mut AppContext, change: Change) {
        ctx.event(change.event());
        const WARNING: &str =
            "the safety envelope is breached: DESIRED_* ignored, its safe state flown";
        match change {
            Change::Closed(_) | Change::Silent(_) => ctx.run_warning(WARNING),
            Change::Opened => ctx.retract_run_warning(WARNING),
        }
        self.speed_cmd = 0.0;
        self.yaw_rate_cmd = 0.0;
        self.heading_cmd = None;
        self.depth_cmd = 0.0;
        self.last_cmd_time = None;
        self.safe_heading = None;
    }

    /// While the gate is closed: the envelope's safe state as the commands.
    fn fly_safe_state(&mut self, now: f64) {
        let fresh_for = if self.cfg.command_timeout > 0.0 {
            self.cfg.command_timeout
        } else {
            2.0
        };
        let h = self.sim.state.heading;
        let c = self.gate.command(now, fresh_for, None);
        self.speed_cmd = c.speed;
        self.depth_cmd = c.depth;
        self.yaw_rate_cmd = 0.0;
        self.heading_cmd = None;
        self.safe_heading = c.heading.map(|v| h + wrap(compass_deg_to_paper(v) - h));
    }

    /// The front seat's watchdog: commands that stop coming stop the vehicle.
    fn check_command_timeout(&mut self, ctx: &mut AppContext, now: f64) {
        let limit = self.cfg.command_timeout;
        let Some(t) = self.last_cmd_time else { return };
        if limit > 0.0 && now - t > limit {
            if !self.commands_timed_out {
                ctx.event(format!("no command for {:.1} s: stopping", now - t));
                ctx.run_warning("commands timed out: speed and yaw rate set to 0");
                self.commands_timed_out = true;
            }
            self.speed_cmd = 0.0;
            self.yaw_rate_cmd = 0.0;
            self.heading_cmd = None;
        } else if self.commands_timed_out {
            self.commands_timed_out = false;
            ctx.retract_run_warning("commands timed out: speed and yaw rate set to 0");
        }
    }

    /// `sonar_only`: takes the latest NAV_X/NAV_Y/NAV_HEADING as the vehicle's position.
    fn on_nav_mail(&mut self, ctx: &mut AppContext, m: &Message, now: f64) {
        let (slot, max_abs) = match m.key.as_ref() {
            b"NAV_X" => (&mut self.nav_in.x, MAX_ABS_NAV_XY),
            b"NAV_Y" => (&mut self.nav_in.y, MAX_ABS_NAV_XY),
            b"NAV_HEADING" => (&mut self.nav_in.heading, MAX_ABS_NAV_HEADING),
            b"NAV_DEPTH" => (&mut self.nav_in.depth, MAX_DEPTH_CMD),
            _ => return,
        };
        if let Some(v) = Self::accept(ctx, m, max_abs) {
            *slot = Some((v, now));
        }
    }

    /// `sonar_only`, each iterate: the sonar from the latest navigation, or nothing (and one
    /// run warning) once it is stale.
    fn iterate_sonar_only(&mut self, ctx: &mut AppContext, now: f64) {
        match self.nav_in.fresh(now) {
            Some((position, heading_deg)) => {
                self.sim.state.position = position;
                self.sim.state.heading = compass_deg_to_paper(heading_deg);
                if let Some((d, _)) = self.nav_in.depth {
                    self.sim.vertical.depth = d.max(0.0);
                }
                if self.nav_stale {
                    self.nav_stale = false;
                    ctx.event("navigation fresh again: sonar on");
                    ctx.retract_run_warning(NAV_STALE_WARNING);
                }
                if now - self.last_sonar >= self.cfg.sonar_period {
                    self.last_sonar = now;
                    self.publish_sonar(ctx);
                }
            }
            None => {
                let oldest = [self.nav_in.x, self.nav_in.y, self.nav_in.heading]
                    .iter()
                    .map(|v| v.map_or(self.started, |(_, t)| t))
                    .fold(f64::INFINITY, f64::min);
                if !self.nav_stale && now - oldest > NAV_STALE_AFTER {
                    self.nav_stale = true;
                    ctx.event("navigation stale: sonar off");
                    ctx.run_warning(NAV_STALE_WARNING);
                }
            }
        }
        if now - self.last_views >= 5.0 {
            self.last_views = now;
            self.publish_views(ctx);
        }
    }

    fn accept(ctx: &mut AppContext, m: &Message, max_abs: f64) -> Option<f64> {
        let key = m.key_str();
        if !m.is_double() {
            ctx.run_warning(format!("{key} is not a number: ignored"));
            return None;
        }
        let v = m.dval;
        if !v.is_finite() || v.abs() > max_abs {
            // The rule, not the value: different bad values make one counted warning.
            ctx.run_warning(format!("{key} rejected: not finite or beyond ±{max_abs}"));
            return None;
        }
        Some(v)
    }
}

impl MoosApp for USimAuv {
    fn info() -> AppInfo {
        AppInfo {
            name: "uSimAUV",
            about: "Simulates the Iver 2's second-order surge-speed and yaw-rate dynamics and a sonar (bench loop closure)",
            version: env!("CARGO_PKG_VERSION"),
            example: config::EXAMPLE,
            interface: config::INTERFACE,
            keys: &config::KEYS,
            default_app_tick: 20.0,
        }
    }

    fn check_config(block: &Block, mission: &Mission) -> Result<(), MissionError> {
        read_config(block, mission).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError> {
        let (cfg, vehicle, depth_channel, obstacles, geodesy) = read_config(block, mission)?;
        let trajectory = match (&cfg.trajectory_file, cfg.mode) {
            (Some(p), SimMode::SonarOnly) => {
                // Named so that mission-report finds the front seat's trajectory of the same
                // path: not an error, not written here.
                ctx.event(format!(
                    "sonar only: {} is left to the front seat (not written)",
                    p.display()
                ));
                None
            }
            (Some(p), SimMode::Dynamics) => Some(create_trajectory(p, block)?),
            (None, _) => None,
        };
        let mut state = VehicleState::at_rest(cfg.start_position, cfg.start_heading);
        state.surge.y = cfg.start_speed;
        let water = Water {
            obstacles: obstacles.iter().map(|o| o.obstacle.clone()).collect(),
            tops: obstacles.iter().map(|o| o.top_depth).collect(),
            seabed: cfg.seabed.clone(),
        };
        let d = &cfg.disturbance;
        if cfg.mode == SimMode::SonarOnly && d.is_active() {
            // The front seat moves the vehicle and reports its navigation: its block takes them.
            ctx.config_warning(
                "mode = sonar_only: the current and navigation-noise keys are ignored here \
                 (give them to the front seat); the sonar's noise keys apply",
            );
        }
        if d.is_active() || d.sonar.is_active() {
            ctx.event(format!(
                "disturbed: current ({}, {}) m/s ± {} m/s, navigation noise {} m and {} deg, \
                 drift {} m/√s, sonar range noise {} m, miss {}, false contacts {} per second, seed {}",
                d.current.x,
                d.current.y,
                d.current_sigma,
                d.position_sigma,
                d.heading_sigma_deg,
                d.drift_rate,
                d.sonar.range_sigma,
                d.sonar.miss_prob,
                d.sonar.false_rate,
                d.seed
            ));
        }
        match cfg.mode {
            SimMode::Dynamics => ctx.event(format!(
                "{} obstacles ({} with a top), sample time {} s, {}",
                obstacles.len(),
                water.tops.iter().filter(|t| t.is_some()).count(),
                cfg.sample_time,
                match &cfg.seabed {
                    None => "the water's depth unknown".to_string(),
                    Some(auv_sim::Seabed::Flat(d)) => format!("a flat seabed at {d} m"),
                    Some(auv_sim::Seabed::Plane { depth, slope }) => format!(
                        "a seabed at {depth} m at the origin, sloping {:.3} m/m east and {:.3} north",
                        slope.x, slope.y
                    ),
                    Some(auv_sim::Seabed::Grid(g)) => {
                        format!("a bathymetry of {} x {} cells of {} m", g.cols, g.rows, g.cell)
                    }
                }
            )),
            SimMode::SonarOnly => ctx.event(format!(
                "sonar only: {} obstacles, position from NAV_X/NAV_Y/NAV_HEADING",
                obstacles.len()
            )),
        }
        let sim = SimVehicle::new(
            vehicle,
            depth_channel,
            state,
            cfg.start_depth,
            cfg.disturbance,
            0,
            &water,
        );
        Ok(USimAuv {
            sim,
            water,
            sim_time: None,
            speed_cmd: 0.0,
            yaw_rate_cmd: 0.0,
            heading_cmd: None,
            depth_cmd: 0.0,
            last_cmd_time: None,
            commands_timed_out: false,
            sonar: NoisySonar::new(
                cfg.sonar_range,
                cfg.occlusion,
                cfg.disturbance.sonar,
                cfg.disturbance.seed,
                0,
            ),
            obstacles,
            last_sonar: f64::NEG_INFINITY,
            last_views: f64::NEG_INFINITY,
            trajectory,
            reports: 0,
            deployed: None,
            phase: None,
            allstop: None,
            nav_in: NavIn::default(),
            started: ctx.moos_time(),
            nav_stale: false,
            geodesy,
            gate: Gate::new(cfg.envelope_timeout),
            safe_heading: None,
            cfg,
        })
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        self.last_views = f64::NEG_INFINITY;
        if self.sonar_only() {
            for key in ["NAV_X", "NAV_Y", "NAV_HEADING", "NAV_DEPTH"] {
                ctx.register(key, 0.0);
            }
            return;
        }
        ctx.register("DESIRED_SPEED", 0.0);
        ctx.register("DESIRED_YAWRATE", 0.0);
        ctx.register("DESIRED_DEPTH", 0.0);
        for key in p_safety_envelope::gate::SUBSCRIPTIONS {
            ctx.register(key, 0.0);
        }
        if self.cfg.node_report {
            for key in ["DEPLOY", "DCF_PHASE", "IVPHELM_ALLSTOP"] {
                ctx.register(key, 0.0);
            }
        }
        if self.cfg.heading_control {
            ctx.register("DESIRED_HEADING", 0.0);
        }
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        let now = ctx.moos_time();
        if self.sonar_only() {
            for m in mail {
                self.on_nav_mail(ctx, m, now);
            }
            return;
        }
        for m in mail {
            match m.key.as_ref() {
                b"ENVELOPE_STATE" => {
                    let r = if m.is_double() {
                        Err("ENVELOPE_STATE is not a string: ignored".to_string())
                    } else {
                        self.gate.on_state(&m.sval_str(), now)
                    };
                    match r {
                        Ok(Some(c)) => self.gate_changed(ctx, c),
                        Ok(None) => {}
                        Err(w) => ctx.run_warning(w),
                    }
                    continue;
                }
                b"ENVELOPE_SPEED" | b"ENVELOPE_DEPTH" | b"ENVELOPE_HEADING" => {
                    let v = m.is_double().then_some(m.dval);
                    if let Err(w) = self.gate.on_value(&m.key_str(), v, now) {
                        ctx.run_warning(w);
                    }
                    continue;
                }
                b"DESIRED_SPEED" | b"DESIRED_YAWRATE" | b"DESIRED_HEADING" | b"DESIRED_DEPTH"
                    if self.gate.is_safe() =>
                {
                    self.gate.ignore();
                    continue;
                }
                _ => {}
            }
            // Only a command that is taken feeds the watchdog: a stream of rejected values
            // must not keep the vehicle going on its last good command.
            let taken = match m.key.as_ref() {
                b"DESIRED_SPEED" => Self::accept(ctx, m, MAX_ABS_SPEED_CMD)
                    .map(|v| self.speed_cmd = v)
                    .is_some(),
                b"DESIRED_YAWRATE" => Self::accept(ctx, m, MAX_ABS_YAW_RATE_CMD)
                    .map(|v| self.yaw_rate_cmd = compass_rate_deg_s_to_paper(v))
                    .is_some(),
                b"DESIRED_HEADING" => Self::accept(ctx, m, MAX_ABS_HEADING_CMD)
                    .map(|v| {
                        let h = self.sim.state.heading;
                        self.heading_cmd = Some(h + wrap(compass_deg_to_paper(v) - h));
                    })
                    .is_some(),
                b"DESIRED_DEPTH" => Self::accept(ctx, m, MAX_DEPTH_CMD)
                    .map(|v| self.depth_cmd = v.max(0.0))
                    .is_some(),
                b"DEPLOY" => {
                    // a string or a double, as MOOS apps post it
                    self.deployed = Some(if m.is_double() {
                        m.dval != 0.0
                    } else {
                        let v = m.sval_str();
                        v.eq_ignore_ascii_case("true") || v.trim() == "1"
                    });
                    false
                }
                b"DCF_PHASE" => {
                    // `survey, reason=...`: the phase is the first field
                    let p = m.sval_str();
                    self.phase = Some(p.split(',').next().unwrap_or_default().trim().to_string());
                    false
                }
                b"IVPHELM_ALLSTOP" => {
                    self.allstop = Some(m.sval_str().into_owned());
                    false
                }
                _ => false,
            };
            if taken {
                self.last_cmd_time = Some(now);
            }
        }
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        let now = ctx.moos_time();
        if self.sonar_only() {
            self.iterate_sonar_only(ctx, now);
            return;
        }
        if let Some(c) = self.gate.poll(now) {
            self.gate_changed(ctx, c);
        }
        if self.gate.is_safe() {
            self.fly_safe_state(now);
        } else {
            self.check_command_timeout(ctx, now);
        }
        let dt = self.cfg.sample_time;
        let t0 = *self.sim_time.get_or_insert(now);
        let behind = ((now - t0) / dt).floor();
        let steps = if behind.is_finite() && behind > 0.0 {
            behind as usize
        } else {
            0
        };
        if steps > MAX_CATCH_UP_STEPS {
            ctx.run_warning(format!(
                "simulation {:.1} s behind MOOS time: jumped ahead",
                now - t0
            ));
            self.sim_time = Some(now);
        } else {
            for k in 0..steps {
                self.step_once(ctx);
                self.sim_time = Some(t0 + (k + 1) as f64 * dt);
            }
        }
        self.publish_nav(ctx);
        if now - self.last_sonar >= self.cfg.sonar_period {
            self.last_sonar = now;
            self.publish_sonar(ctx);
        }
        if now - self.last_views >= 5.0 {
            self.last_views = now;
            self.publish_views(ctx);
        }
    }

    fn build_report(&self, ctx: &AppContext) -> Vec<String> {
        let s = &self.sim.state;
        if self.sonar_only() {
            let age = [self.nav_in.x, self.nav_in.y, self.nav_in.heading]
                .iter()
                .map(|v| v.map_or(f64::INFINITY, |(_, t)| ctx.moos_time() - t))
                .fold(0.0, f64::max);
            return vec![
                format!(
                    "sonar only: position x={:.2} y={:.2} m from NAV_*, oldest {age:.1} s ago{}",
                    s.position.x,
                    s.position.y,
                    if self.nav_stale { " (stale)" } else { "" }
                ),
                format!(
                    "obstacles {}, sonar contacts {}",
                    self.obstacles.len(),
                    self.sonar.last().len()
                ),
            ];
        }
        let mut lines = vec![
            format!(
                "position: x={:.2} y={:.2} m, heading {:.1} deg (true)",
                s.position.x,
                s.position.y,
                paper_to_compass_deg(s.heading)
            ),
            format!(
                "speed {:.2} m/s (cmd {:.2}), yaw rate {:.1} deg/s (cmd {:.1})",
                s.surge.y,
                self.speed_cmd,
                paper_rate_to_compass_deg_s(s.yaw.y),
                paper_rate_to_compass_deg_s(self.yaw_rate_cmd)
            ),
            format!(
                "depth {:.2} m (cmd {:.2}), pitch {:.1} deg, altitude {}",
                self.sim.vertical.depth,
                self.depth_cmd,
                self.sim.vertical.pitch.to_degrees(),
                self.sim
                    .altitude(&self.water)
                    .map_or("unknown".into(), |a| format!("{a:.2} m"))
            ),
            format!(
                "obstacles {}, sonar contacts {}, collisions {}",
                self.obstacles.len(),
                self.sonar.last().len(),
                self.sim.hits
            ),
            self.gate.describe(ctx.moos_time()),
            format!(
                "path length {:.1} m, min clearance {:.2} m, min altitude {}",
                self.sim.path_length,
                self.sim.min_clearance,
                if self.sim.min_altitude.is_finite() {
                    format!("{:.2} m", self.sim.min_altitude)
                } else {
                    "unknown".into()
                }
            ),
            format!(
                "GPS {} ({} fixes); dead-reckoning error now {:.2} m",
                if self.sim.disturbance.has_fix() {
                    "fix"
                } else {
                    "lost (under water)"
                },
                self.sim.disturbance.fixes(),
                self.sim.disturbance.drift().norm()
            ),
        ];
        if self.cfg.disturbance.is_active() {
            let c = self.sim.disturbance.current();
            lines.push(format!(
                "current now x={:.2} y={:.2} m/s; navigation noise {} m, {} deg",
                c.x,
                c.y,
                self.cfg.disturbance.position_sigma,
                self.cfg.disturbance.heading_sigma_deg
            ));
        }
        lines
    }

    fn on_shutdown(&mut self, ctx: &mut AppContext) {
        if let Some(w) = self.trajectory.as_mut() {
            let _ = w.flush();
        }
        if self.sonar_only() {
            // the front seat moved the vehicle: its path and clearance are in its own trajectory
            ctx.event("stopped (sonar only)");
        } else {
            ctx.event(format!(
                "stopped: path {:.1} m, min clearance {:.2} m, {} collisions",
                self.sim.path_length, self.sim.min_clearance, self.sim.hits
            ));
        }
    }
}

/// What a block describes: the configuration, the vehicle's dynamics and depth loop, the
/// obstacles and the geodesy about the mission's origin.
type ReadConfig = (
    SimConfig,
    Vehicle,
    DepthChannel,
    Vec<LabeledObstacle>,
    Option<Geodesy>,
);

/// The block, the vehicle it describes, the obstacle file and the geodesy about the mission's
/// origin, read (nothing written); the seabed must be known at the start and at every
/// obstacle.
fn read_config(block: &Block, mission: &Mission) -> Result<ReadConfig, MissionError> {
    let cfg = SimConfig::from_block(block, mission)?;
    let geodesy = geodesy_about(cfg.origin, block, mission)?;
    let vehicle = Vehicle::new(&cfg.dynamics, cfg.sample_time)
        .map_err(|e| vehicle_block::dynamics_error(block, e))?;
    let depth_channel = DepthChannel::new(cfg.depth, cfg.sample_time)
        .map_err(|e| vehicle_block::dynamics_error(block, e))?;
    let obstacles = load_obstacle_file(cfg.obstacle_file.as_ref())?;
    if cfg.mode == SimMode::Dynamics {
        vehicle_block::check_seabed_covers(
            cfg.seabed.as_ref(),
            &[cfg.start_position],
            block,
            "the start",
        )?;
        let centres: Vec<Vec2> = obstacles.iter().map(|o| o.obstacle.location()).collect();
        vehicle_block::check_seabed_covers(cfg.seabed.as_ref(), &centres, block, "an obstacle")?;
    }
    Ok((cfg, vehicle, depth_channel, obstacles, geodesy))
}
