//! uSimAUV: closes the loop on the bench. It integrates the paper's second-order surge-speed
//! and yaw-rate dynamics (eqs 17–18, Tables I and III, with level and rate saturation) at a
//! fixed sample time of MOOS time, whatever the time warp, and simulates the sonar of the
//! paper's section V. Names and units are uSimMarine's, so it drops in for it.
//!
//! With `mode = sonar_only` (hardware in the loop, where the front seat moves the vehicle and
//! iIver2 publishes its navigation) it runs no dynamics: it simulates the sonar alone, from
//! the NAV_X/NAV_Y/NAV_HEADING it reads.

// Config errors are moos-lite's `MissionError`, large because it carries the file, line, key
// and texts; it is built once, at startup, so its size costs nothing.
#![allow(clippy::result_large_err)]

mod config;

use auv_sim::{ContactSource, Disturbance, NoisySonar, Vehicle, VehicleState, heading_control};
use dcf::Vec2;
use dcf_moos::nav::{
    compass_deg_to_paper, compass_rate_deg_s_to_paper, paper_rate_to_compass_deg_s,
    paper_to_compass_deg, wrap,
};
use dcf_moos::{LabeledObstacle, format_contact, view_polygon};
use moos_geodesy::Geodesy;
use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::ivp::NodeReport;
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::Message;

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
    vehicle: Vehicle,
    state: VehicleState,
    sim_time: Option<f64>,
    speed_cmd: f64,
    yaw_rate_cmd: f64,
    heading_cmd: Option<f64>,
    /// MOOS time of the last accepted DESIRED_* command.
    last_cmd_time: Option<f64>,
    commands_timed_out: bool,
    obstacles: Vec<LabeledObstacle>,
    obstacle_geom: Vec<dcf::Obstacle>,
    inside: Vec<bool>,
    sonar: NoisySonar,
    last_sonar: f64,
    /// The water and the navigation's errors.
    water: Disturbance,
    last_views: f64,
    path_length: f64,
    min_clearance: f64,
    hits: u64,
    trajectory: Option<TrajectoryWriter>,
    /// `sonar_only`: the navigation read, when the app started, and whether it is stale.
    nav_in: NavIn,
    started: f64,
    nav_stale: bool,
    /// MOOS's geodesy about the mission's LatOrigin/LongOrigin, when it has both: NAV_LAT and
    /// NAV_LONG from NAV_X/NAV_Y by its UTM pair, as uSimMarine computes them.
    geodesy: Option<Geodesy>,
}

impl USimAuv {
    fn clearance(&self, x: Vec2) -> f64 {
        dcf::route::clearance(x, &self.obstacle_geom)
    }

    fn sonar_only(&self) -> bool {
        self.cfg.mode == SimMode::SonarOnly
    }

    fn step_once(&mut self, ctx: &mut AppContext) {
        let omega_cmd = match (self.cfg.heading_control, self.heading_cmd) {
            // A proportional heading loop, so the sim also closes the loop for heading helms.
            (true, Some(phi_c)) => heading_control(
                self.cfg.heading_gain,
                phi_c,
                self.state.heading,
                self.cfg.dynamics.limits().w_max,
            ),
            (true, None) => 0.0,
            (false, _) => self.yaw_rate_cmd,
        };
        let next = if self.cfg.disturbance.is_active() {
            self.water
                .step(&self.vehicle, &self.state, self.speed_cmd, omega_cmd)
        } else {
            self.vehicle.step(&self.state, self.speed_cmd, omega_cmd)
        };
        self.path_length += (next.position - self.state.position).norm();
        self.state = next;
        let x = self.state.position;
        for i in 0..self.obstacle_geom.len() {
            let now_inside = self.obstacle_geom[i].signed_distance(x) < 0.0;
            if now_inside && !self.inside[i] {
                self.hits += 1;
                let label = self.obstacles[i].label.clone();
                ctx.notify("OBSTACLE_HIT", label.as_str());
                ctx.event(format!("vehicle entered obstacle {label}"));
                ctx.run_warning(format!("collision with {label}"));
            }
            self.inside[i] = now_inside;
        }
        self.min_clearance = self.min_clearance.min(self.clearance(x));
    }

    fn publish_nav(&mut self, ctx: &mut AppContext) {
        let s = &self.state;
        let t = self.sim_time.unwrap_or(ctx.moos_time());
        // What the navigation says: the truth, or the truth with its errors.
        let (position, heading) = if self.cfg.disturbance.is_active() {
            self.water.navigate(s.position, s.heading)
        } else {
            (s.position, s.heading)
        };
        let hdg = paper_to_compass_deg(heading);
        ctx.notify("NAV_X", position.x);
        ctx.notify("NAV_Y", position.y);
        ctx.notify("NAV_HEADING", hdg);
        ctx.notify("NAV_SPEED", s.surge.y);
        ctx.notify("NAV_YAW_RATE", paper_rate_to_compass_deg_s(s.yaw.y));
        ctx.notify("NAV_DEPTH", 0.0);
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
                dep: 0.0,
                lat: latlon.map(|l| l.0),
                lon: latlon.map(|l| l.1),
                vtype: self.cfg.vehicle_type.clone(),
                time: t,
            };
            ctx.notify("NODE_REPORT_LOCAL", r.spec());
        }
        let clearance = self.clearance(self.state.position);
        let s = &self.state;
        if let Some(w) = self.trajectory.as_mut() {
            let _ = w.row(t, s, clearance);
        }
    }

    fn publish_sonar(&mut self, ctx: &mut AppContext) {
        self.sonar.sweep(
            self.state.position,
            &self.obstacle_geom,
            self.cfg.sonar_period,
        );
        let expires = ctx.moos_time() + self.cfg.contact_lifetime;
        if let Some(w) = self.trajectory.as_mut() {
            // At every sweep, so a killed simulator loses well under a second of its log.
            let _ = w.flush();
        }
        for c in self.sonar.last() {
            let spec = match c.source {
                ContactSource::Obstacle(i) => {
                    format_contact(&c.obstacle, &self.obstacles[i].label, Some(expires))
                }
                ContactSource::False(n) => {
                    format_contact(&c.obstacle, &format!("false_contact_{n}"), Some(expires))
                }
            };
            ctx.notify("SONAR_CONTACT", spec);
        }
    }

    fn publish_views(&mut self, ctx: &mut AppContext) {
        for o in &self.obstacles {
            ctx.notify("VIEW_POLYGON", view_polygon(&o.obstacle, &o.label, "gray"));
        }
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
                self.state.position = position;
                self.state.heading = compass_deg_to_paper(heading_deg);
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
        let (cfg, vehicle, obstacles, geodesy) = read_config(block, mission)?;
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
        let obstacle_geom: Vec<dcf::Obstacle> =
            obstacles.iter().map(|o| o.obstacle.clone()).collect();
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
                "{} obstacles, sample time {} s",
                obstacles.len(),
                cfg.sample_time
            )),
            SimMode::SonarOnly => ctx.event(format!(
                "sonar only: {} obstacles, position from NAV_X/NAV_Y/NAV_HEADING",
                obstacles.len()
            )),
        }
        let mut sim = USimAuv {
            vehicle,
            state,
            sim_time: None,
            speed_cmd: 0.0,
            yaw_rate_cmd: 0.0,
            heading_cmd: None,
            last_cmd_time: None,
            commands_timed_out: false,
            inside: vec![false; obstacles.len()],
            sonar: NoisySonar::new(
                cfg.sonar_range,
                cfg.occlusion,
                cfg.disturbance.sonar,
                cfg.disturbance.seed,
                0,
            ),
            water: Disturbance::new(cfg.disturbance, 0),
            obstacle_geom,
            obstacles,
            last_sonar: f64::NEG_INFINITY,
            last_views: f64::NEG_INFINITY,
            path_length: 0.0,
            min_clearance: f64::INFINITY,
            hits: 0,
            trajectory,
            nav_in: NavIn::default(),
            started: ctx.moos_time(),
            nav_stale: false,
            geodesy,
            cfg,
        };
        sim.min_clearance = sim.clearance(sim.state.position);
        Ok(sim)
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        self.last_views = f64::NEG_INFINITY;
        if self.sonar_only() {
            for key in ["NAV_X", "NAV_Y", "NAV_HEADING"] {
                ctx.register(key, 0.0);
            }
            return;
        }
        ctx.register("DESIRED_SPEED", 0.0);
        ctx.register("DESIRED_YAWRATE", 0.0);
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
                        self.heading_cmd = Some(
                            self.state.heading + wrap(compass_deg_to_paper(v) - self.state.heading),
                        )
                    })
                    .is_some(),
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
        self.check_command_timeout(ctx, now);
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
        let s = &self.state;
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
                "obstacles {}, sonar contacts {}, collisions {}",
                self.obstacles.len(),
                self.sonar.last().len(),
                self.hits
            ),
            format!(
                "path length {:.1} m, min clearance {:.2} m",
                self.path_length, self.min_clearance
            ),
        ];
        if self.cfg.disturbance.is_active() {
            let c = self.water.current();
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
                self.path_length, self.min_clearance, self.hits
            ));
        }
    }
}

/// The block, the vehicle it describes, the obstacle file and the geodesy about the mission's
/// origin, read (nothing written).
fn read_config(
    block: &Block,
    mission: &Mission,
) -> Result<(SimConfig, Vehicle, Vec<LabeledObstacle>, Option<Geodesy>), MissionError> {
    let cfg = SimConfig::from_block(block, mission)?;
    let geodesy = geodesy_about(cfg.origin, block, mission)?;
    let vehicle = Vehicle::new(&cfg.dynamics, cfg.sample_time)
        .map_err(|e| vehicle_block::dynamics_error(block, e))?;
    let obstacles = load_obstacle_file(cfg.obstacle_file.as_ref())?;
    Ok((cfg, vehicle, obstacles, geodesy))
}
