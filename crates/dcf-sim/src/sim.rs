//! One run of a scenario: every vehicle sensed, guided and stepped in the
//! order of CONVENTIONS.md "One step, in order", with the outcome measures.
//!
//! In the water column (this project's extension) each vehicle also holds its leg's depth or
//! altitude through the front seat's depth loop, its sonar sees through a vertical beam, and
//! (with `guidance.depth_band`) only obstacles that reach its depth band count in the
//! horizontal field; a scenario without depth runs as the paper's, sample for sample.

use crate::scenario::{RunConfig, VehicleSpec};
use auv_sim::{
    BeamView, ContactSource, DepthChannel, Hit, NoisySonar, SimVehicle, Sonar, Vehicle,
    VehicleState, Water,
};
use dcf::frames::rad_to_deg;
use dcf::{DepthBand, DepthCommander, DepthGoal, Guidance, Obstacle, Vec2};
use serde::Serialize;

/// Outcome measures of one vehicle in one run (CONVENTIONS.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleOutcome {
    pub name: String,
    pub reached: bool,
    pub t_reach: Option<f64>,
    pub collided: bool,
    pub min_clearance: Option<f64>,
    pub path_length: f64,
    pub max_abs_yaw_rate_cmd_deg_s: f64,
    /// \[m\]: the least altitude above the seabed or a rock's top (with a seabed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_altitude: Option<f64>,
    /// Obstacles entered (a rock's side, or its top from above).
    #[serde(skip_serializing_if = "is_zero")]
    pub rock_hits: u64,
    /// Times the vehicle touched the seabed.
    #[serde(skip_serializing_if = "is_zero")]
    pub seabed_hits: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// One trajectory sample (a row of the trajectory CSV), paper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub vehicle: usize,
    pub step: usize,
    pub t: f64,
    pub state: VehicleState,
    /// \[m, positive down\].
    pub depth: f64,
    /// \[m\], where known.
    pub altitude: Option<f64>,
    /// \[m\]: the depth commanded in this step.
    pub depth_cmd: f64,
    /// The horizontal command of this step (speed \[m/s\], yaw rate \[rad/s\], heading
    /// \[rad\]); zeros at step 0 and after arrival.
    pub command: (f64, f64, f64),
}

/// How long the guidance holds a contact of the noisy sonar after its last sighting \[s\]:
/// uSimAUV's `contact_lifetime`, the `expires=` pGuideDCF keeps each SONAR_CONTACT by.
pub const CONTACT_LIFETIME: f64 = 1.0;

/// How long the guidance holds a contact with a top after its last sighting \[s\]
/// (pGuideDCF's `column_contact_hold`), and longer while it is within sensor range: a rock
/// below the vehicle leaves the sonar's vertical beam as the vehicle closes on it, and must
/// not be forgotten before it is passed.
pub const COLUMN_CONTACT_HOLD: f64 = 5.0;

/// The contacts the guidance holds from a noisy sonar, as pGuideDCF holds SONAR_CONTACTs: each
/// source's latest report, until [`CONTACT_LIFETIME`] after it came.
#[derive(Debug, Default)]
struct ContactHold {
    /// (source, obstacle, its reported top, expires)
    held: Vec<(ContactSource, Obstacle, Option<f64>, f64)>,
}

impl ContactHold {
    /// The latest sweep of `sonar` at `t`, from `x`: a contact with a top within `range` of
    /// the vehicle is kept until it is out of range (and held as long after).
    fn update(&mut self, sonar: &NoisySonar, t: f64, x: Vec2, range: f64) {
        for h in &mut self.held {
            if h.2.is_some() && h.1.signed_distance(x) <= range {
                h.3 = h.3.max(t + COLUMN_CONTACT_HOLD);
            }
        }
        self.held.retain(|h| h.3 >= t);
        for c in sonar.last() {
            let hold = if c.top.is_some() {
                COLUMN_CONTACT_HOLD
            } else {
                CONTACT_LIFETIME
            };
            let expires = t + hold;
            match self.held.iter_mut().find(|h| h.0 == c.source) {
                Some(h) => {
                    h.1 = c.obstacle.clone();
                    h.2 = c.top;
                    h.3 = expires;
                }
                None => self
                    .held
                    .push((c.source, c.obstacle.clone(), c.top, expires)),
            }
        }
    }

    /// The held rocks with a top that do not reach `band` (passed over): their horizontal
    /// signed distance from `x` and their top.
    fn passed_over(&self, x: Vec2, band: DepthBand) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.held.iter().filter_map(move |h| match h.2 {
            Some(t) if !dcf::column::reaches(Some(t), band) => Some((h.1.signed_distance(x), t)),
            _ => None,
        })
    }

    /// The held contacts that reach `band`.
    fn obstacles(&self, band: DepthBand) -> impl Iterator<Item = &Obstacle> + Clone {
        self.held
            .iter()
            .filter(move |h| dcf::column::reaches(h.2, band))
            .map(|h| &h.1)
    }
}

/// Minimum signed distance from `x` to any static obstacle (+∞ without any).
pub use dcf::route::clearance;

/// Extra per-run figures beyond the summary.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunStats {
    /// Steps simulated.
    pub steps: usize,
    /// Samples where the yaw-rate command reversed its change twice in a row
    /// by more than 1 °/s (period-2 chatter), summed over vehicles.
    pub chatter_steps: usize,
    /// Longest run of consecutive such reversals (a sustained oscillation at
    /// the sample rate shows as a long run).
    pub max_chatter_run: usize,
    /// Samples spent escaping a local minimum (robust law), over vehicles.
    pub escape_steps: usize,
    /// Smoothness: the total |change of the yaw-rate command| from one sample to the next
    /// \[°/s\], summed over vehicles (divide by the path length for a figure per metre).
    pub yaw_cmd_change_deg_s: f64,
    /// Smoothness: how often the heading error (commanded heading less the heading) changed
    /// sign, counting only errors over 1° (a dead band against noise), summed over vehicles.
    pub heading_error_sign_changes: usize,
    /// Depth-command activity: the total |change of the depth command| from one sample to
    /// the next \[m\], summed over vehicles (the dive to the first depth included).
    pub depth_cmd_travel: f64,
    /// Depth tracking: |depth − depth command| at every sample, summed \[m\], and the most.
    pub depth_error_sum: f64,
    pub depth_error_max: f64,
    /// The limits' clamps of the depth command (max depth, min altitude, surface, NaN).
    pub depth_clamps: u64,
}

/// Runs one configuration in `water` (its obstacles, their tops, the seabed); `on_sample`
/// sees every sample (t = 0 and after each step of each vehicle not yet done).
pub fn run(
    cfg: &RunConfig,
    water: &Water,
    vehicles: &[VehicleSpec],
    mut on_sample: impl FnMut(&Sample),
) -> anyhow::Result<(Vec<VehicleOutcome>, RunStats)> {
    let obstacles = &water.obstacles;
    let n = vehicles.len();
    let model = Vehicle::new(&cfg.dynamics, cfg.dt)?;
    let depth_channel = DepthChannel::new(cfg.column.depth, cfg.dt)?;
    let in_column = water.has_depth() || vehicles.iter().any(|v| v.depth_goal.is_some());
    let mut sims: Vec<SimVehicle> = Vec::with_capacity(n);
    let mut guides = Vec::with_capacity(n);
    let mut sonars = Vec::with_capacity(n);
    let mut depth_cmds: Vec<DepthCommander> = Vec::with_capacity(n);
    let mut goals: Vec<DepthGoal> = Vec::with_capacity(n);
    // The noisy sonar, when it is on: the guidance then holds its contacts as pGuideDCF does.
    // In the water column with the depth band the contacts come through the hold too: a rock
    // below the vehicle drops out of the beam as the vehicle closes on it.
    let in_beam = water.has_depth() && cfg.column.depth_band;
    let noisy_sonar = cfg.disturbance.sonar.is_active() || in_beam;
    let mut noisy: Vec<(NoisySonar, ContactHold)> = Vec::new();
    let half_beam = (cfg.column.beam_deg / 2.0).to_radians();
    for (i, v) in vehicles.iter().enumerate() {
        let phi0 = v.initial_heading();
        sims.push(SimVehicle::new(
            model,
            depth_channel,
            VehicleState::at_rest(v.start, phi0),
            v.start_depth,
            cfg.disturbance,
            i as u64,
            water,
        ));
        let goal = v.depth_goal.unwrap_or(DepthGoal::SURFACE);
        goals.push(goal);
        depth_cmds.push(DepthCommander::new(cfg.column.limits));
        let mut g = Guidance::new(cfg.guidance, v.waypoints.clone(), phi0)?;
        if cfg.given_map {
            // the map of what reaches the leg's depth (every obstacle at an altitude, where
            // the depth changes along the way)
            let band = match goal {
                DepthGoal::Depth(d) if cfg.column.depth_band => DepthBand::for_vehicle(
                    d,
                    d,
                    cfg.column.depth_margin,
                    cfg.column.limits.min_altitude,
                ),
                _ => DepthBand::whole_column(),
            };
            g.set_map(
                obstacles
                    .iter()
                    .zip(&water.tops)
                    .filter(|(_, t)| dcf::column::reaches(**t, band))
                    .map(|(o, _)| o.clone())
                    .collect(),
            );
        }
        guides.push(g);
        sonars.push(Sonar::new(
            cfg.guidance.sensor_range,
            cfg.guidance.occlusion,
        ));
        if noisy_sonar {
            noisy.push((
                NoisySonar::new(
                    cfg.guidance.sensor_range,
                    cfg.guidance.occlusion,
                    cfg.disturbance.sonar,
                    cfg.disturbance.seed,
                    noisy.len() as u64,
                ),
                ContactHold::default(),
            ));
        }
    }
    let mut max_w = vec![0.0f64; n];
    let mut t_reach: Vec<Option<f64>> = vec![None; n];
    let mut done = vec![false; n];
    let mut w_hist = vec![[0.0f64; 3]; n];
    let mut run_len = vec![0usize; n];
    let mut err_sign = vec![0.0f64; n];
    let mut last_depth_cmd: Vec<f64> = sims.iter().map(|s| s.vertical.depth).collect();
    let mut rock_hits = vec![0u64; n];
    let mut seabed_hits = vec![0u64; n];
    let mut stats = RunStats::default();
    for (i, s) in sims.iter().enumerate() {
        on_sample(&Sample {
            vehicle: i,
            step: 0,
            t: 0.0,
            state: s.state,
            depth: s.vertical.depth,
            altitude: s.altitude(water),
            depth_cmd: s.vertical.depth,
            command: (0.0, 0.0, 0.0),
        });
    }
    let steps = (cfg.t_max / cfg.dt).round() as usize;
    let mut snapshot: Vec<Vec2> = sims.iter().map(|s| s.state.position).collect();
    let mut stepped = vec![false; n];
    let mut cmds_this_step = vec![0.0f64; n];
    let mut cmd_this_step = vec![(0.0f64, 0.0f64, 0.0f64); n];
    // the R³ profile (dcf::r3): its vertical channel and its parameters, from the depth loop
    // (planned at 0.8 of its rate and pitch) and the law's margin, speed and sensor range
    let r3 = cfg.column.r3 && in_beam;
    let r3_params = dcf::r3::R3Params {
        max_rate: 0.8 * cfg.column.depth.max_depth_rate,
        max_pitch: (0.8 * cfg.column.depth.max_pitch_deg).to_radians(),
        v_max: cfg.guidance.limits.v_max,
        lead_time: cfg.column.depth.time_constant,
        margin: cfg.guidance.robust.margin,
        look_ahead: cfg
            .guidance
            .sensor_range
            .max(dcf::r3::R3Params::default().look_ahead),
        ..Default::default()
    };
    r3_params.validate()?;
    let mut verticals = vec![dcf::r3::VerticalChannel::new(); n];
    let mut over: Vec<bool> = Vec::new();
    for k in 0..steps {
        if done.iter().all(|&d| d) {
            break;
        }
        stats.steps = k + 1;
        for (p, s) in snapshot.iter_mut().zip(&sims) {
            *p = s.state.position;
        }
        for i in 0..n {
            stepped[i] = !done[i];
            if done[i] {
                continue;
            }
            let others = snapshot
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, &p)| p);
            // the guidance is told the navigated position and heading (and depth and
            // altitude); the obstacles stay where the map has them
            let nav = sims[i].navigate(water);
            let mut seen = sims[i].state.measured();
            seen.position = nav.position;
            seen.heading = nav.heading;
            // the sonar's vertical beam with the depth band; without it every rock is full
            // height to the guidance, sensed as the 2D sonar senses it (the stack without depth)
            let view = in_beam.then(|| BeamView {
                depth: sims[i].vertical.depth,
                half_angle: half_beam,
                tilt: cfg.column.tilt_deg.to_radians(),
                tops: &water.tops,
            });
            if noisy_sonar {
                let (sonar, hold) = &mut noisy[i];
                sonar.sweep_in(snapshot[i], obstacles, view, cfg.dt);
                hold.update(
                    sonar,
                    k as f64 * cfg.dt,
                    snapshot[i],
                    cfg.guidance.sensor_range,
                );
            }
            // the vertical channel: the leg's depth or altitude, within the limits
            let mut depth_cmd = if in_column {
                depth_cmds[i].step(goals[i], Some(nav.depth), nav.altitude, cfg.dt)
            } else {
                0.0
            };
            let band_of = |cmd: f64| {
                if cfg.column.depth_band {
                    DepthBand::for_vehicle(
                        nav.depth,
                        cmd,
                        cfg.column.depth_margin,
                        cfg.column.limits.min_altitude,
                    )
                } else {
                    DepthBand::whole_column()
                }
            };
            let mut band = band_of(depth_cmd);
            if r3 {
                // the way-point in R³: its horizontal position and the leg's depth; each held
                // rock passed over (below the band, or over it by dcf::r3::pass_of) or round
                let hold = &noisy[i].1;
                let goal = guides[i].active_waypoint().unwrap_or(nav.position);
                let z_wp = dcf::r3::leg_depth(&r3_params, goals[i], depth_cmd);
                let b = band_of(z_wp);
                over.clear();
                over.extend(hold.held.iter().map(|h| {
                    dcf::r3::passes_over(
                        &r3_params,
                        &cfg.column.limits,
                        &h.1,
                        h.2,
                        b,
                        nav.position,
                        goal,
                        nav.depth,
                        z_wp,
                    )
                }));
                let rocks = hold.held.iter().zip(&over).filter_map(|(h, &o)| match h.2 {
                    Some(t) if o => Some(dcf::r3::OverRock::new(&h.1, t, nav.position, goal)),
                    _ => None,
                });
                depth_cmd = verticals[i].step(
                    &r3_params,
                    &cfg.column.limits,
                    Some(nav.depth),
                    nav.altitude,
                    z_wp,
                    rocks,
                    cfg.dt,
                );
            } else if in_beam {
                // the rocks it passes over keep the minimum altitude under it
                let reach = cfg.column.depth_margin
                    + seen.speed.max(0.0) * cfg.column.limits.lead_time
                    + 1.0;
                let hold = &noisy[i].1;
                depth_cmd =
                    depth_cmds[i].keep_over(depth_cmd, hold.passed_over(nav.position, band), reach);
                band = band_of(depth_cmd);
            }
            cmds_this_step[i] = depth_cmd;
            let cmd = if r3 {
                // the horizontal channel: the 2D law over the features gone round, in the
                // order held
                let gone_round = noisy[i]
                    .1
                    .held
                    .iter()
                    .zip(&over)
                    .filter(|(_, o)| !**o)
                    .map(|(h, _)| &h.1);
                guides[i].step(&seen, gone_round, others)
            } else if noisy_sonar {
                guides[i].step(&seen, noisy[i].1.obstacles(band), others)
            } else {
                let sensed = sonars[i].sense(snapshot[i], obstacles);
                guides[i].step(&seen, sensed.iter().map(|&j| &obstacles[j]), others)
            };
            cmd_this_step[i] = (cmd.speed, cmd.yaw_rate, cmd.heading);
            max_w[i] = max_w[i].max(cmd.yaw_rate.abs());
            let h = &mut w_hist[i];
            *h = [h[1], h[2], cmd.yaw_rate];
            if k >= 1 {
                stats.yaw_cmd_change_deg_s += rad_to_deg((h[2] - h[1]).abs());
            }
            let e = dcf::frames::wrap(cmd.heading - sims[i].state.heading);
            if e.abs() > dcf::frames::deg_to_rad(1.0) {
                let sign = e.signum();
                if err_sign[i] != 0.0 && sign != err_sign[i] {
                    stats.heading_error_sign_changes += 1;
                }
                err_sign[i] = sign;
            }
            if k >= 2 {
                let d1 = h[1] - h[0];
                let d2 = h[2] - h[1];
                let thr = dcf::frames::deg_to_rad(1.0);
                if d1 * d2 < 0.0 && d1.abs() > thr && d2.abs() > thr {
                    stats.chatter_steps += 1;
                    run_len[i] += 1;
                    stats.max_chatter_run = stats.max_chatter_run.max(run_len[i]);
                } else {
                    run_len[i] = 0;
                }
            }
            if cmd.escaping {
                stats.escape_steps += 1;
            }
            // The heading interface: the vehicle's own heading loop, on its true heading, follows
            // the heading command (with the planned turn's feed-forward, from the heading the
            // guidance steered from: its heading filter's estimate).
            let yaw_rate = match cfg.heading_gain {
                Some(k) => {
                    let target = if cfg.heading_feedforward {
                        dcf::command::feedforward_heading(
                            guides[i].heading_used().unwrap_or(seen.heading),
                            cmd.yaw_rate,
                            k,
                        )
                    } else {
                        cmd.heading
                    };
                    auv_sim::heading_control(
                        k,
                        target,
                        sims[i].state.heading,
                        cfg.guidance.limits.w_max,
                    )
                }
                None => cmd.yaw_rate,
            };
            stats.depth_cmd_travel += (depth_cmd - last_depth_cmd[i]).abs();
            last_depth_cmd[i] = depth_cmd;
            let events = sims[i].step(water, cmd.speed, yaw_rate, depth_cmd, 90.0);
            for hit in events.hits {
                match hit {
                    Hit::Obstacle(_) => rock_hits[i] += 1,
                    Hit::Seabed => seabed_hits[i] += 1,
                }
            }
            let err = (sims[i].vertical.depth - depth_cmd).abs();
            stats.depth_error_sum += err;
            stats.depth_error_max = stats.depth_error_max.max(err);
        }
        for i in 0..n {
            if !stepped[i] {
                continue;
            }
            let p = sims[i].state.position;
            if guides[i].check_arrival(p).is_some() && guides[i].is_done() {
                done[i] = true;
                t_reach[i] = Some(((k + 1) as f64 * cfg.dt * 1e10).round() / 1e10);
            }
            on_sample(&Sample {
                vehicle: i,
                step: k + 1,
                t: (k + 1) as f64 * cfg.dt,
                state: sims[i].state,
                depth: sims[i].vertical.depth,
                altitude: sims[i].altitude(water),
                depth_cmd: cmds_this_step[i],
                command: cmd_this_step[i],
            });
        }
    }
    stats.depth_clamps = depth_cmds.iter().map(|c| c.clamps.total()).sum::<u64>()
        + verticals.iter().map(|v| v.clamps.total()).sum::<u64>();
    let outcomes = (0..n)
        .map(|i| {
            let s = &sims[i];
            VehicleOutcome {
                name: vehicles[i].display_name(i),
                reached: done[i],
                t_reach: t_reach[i],
                collided: s.min_clearance < 0.0 || seabed_hits[i] > 0,
                min_clearance: s.min_clearance.is_finite().then_some(s.min_clearance),
                path_length: s.path_length,
                max_abs_yaw_rate_cmd_deg_s: rad_to_deg(max_w[i]),
                min_altitude: s.min_altitude.is_finite().then_some(s.min_altitude),
                rock_hits: rock_hits[i],
                seabed_hits: seabed_hits[i],
            }
        })
        .collect();
    Ok((outcomes, stats))
}
