//! One run of a scenario: every vehicle sensed, guided and stepped in the
//! order of CONVENTIONS.md "One step, in order", with the outcome measures.

use crate::scenario::{RunConfig, VehicleSpec};
use auv_sim::{ContactSource, NoisySonar, Sonar, Vehicle, VehicleState};
use dcf::frames::rad_to_deg;
use dcf::{Guidance, Obstacle, Vec2};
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
}

/// One trajectory sample (a row of the trajectory CSV), paper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub vehicle: usize,
    pub step: usize,
    pub t: f64,
    pub state: VehicleState,
}

/// How long the guidance holds a contact of the noisy sonar after its last sighting \[s\]:
/// uSimAUV's `contact_lifetime`, the `expires=` pGuideDCF keeps each SONAR_CONTACT by.
pub const CONTACT_LIFETIME: f64 = 1.0;

/// The contacts the guidance holds from a noisy sonar, as pGuideDCF holds SONAR_CONTACTs: each
/// source's latest report, until [`CONTACT_LIFETIME`] after it came.
#[derive(Debug, Default)]
struct ContactHold {
    held: Vec<(ContactSource, Obstacle, f64)>,
}

impl ContactHold {
    fn update(&mut self, sonar: &NoisySonar, t: f64) {
        self.held.retain(|h| h.2 >= t);
        for c in sonar.last() {
            let expires = t + CONTACT_LIFETIME;
            match self.held.iter_mut().find(|h| h.0 == c.source) {
                Some(h) => {
                    h.1 = c.obstacle.clone();
                    h.2 = expires;
                }
                None => self.held.push((c.source, c.obstacle.clone(), expires)),
            }
        }
    }

    fn obstacles(&self) -> impl Iterator<Item = &Obstacle> + Clone {
        self.held.iter().map(|h| &h.1)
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
}

/// Runs one configuration; `on_sample` sees every sample (t = 0 and after each
/// step of each vehicle not yet done).
pub fn run(
    cfg: &RunConfig,
    obstacles: &[Obstacle],
    vehicles: &[VehicleSpec],
    mut on_sample: impl FnMut(&Sample),
) -> anyhow::Result<(Vec<VehicleOutcome>, RunStats)> {
    let n = vehicles.len();
    let model = Vehicle::new(&cfg.dynamics, cfg.dt)?;
    let mut states = Vec::with_capacity(n);
    let mut guides = Vec::with_capacity(n);
    let mut sonars = Vec::with_capacity(n);
    let mut water: Vec<auv_sim::Disturbance> = (0..n)
        .map(|i| auv_sim::Disturbance::new(cfg.disturbance, i as u64))
        .collect();
    let disturbed = cfg.disturbance.is_active();
    // The noisy sonar, when it is on: the guidance then holds its contacts as pGuideDCF does.
    let noisy_sonar = cfg.disturbance.sonar.is_active();
    let mut noisy: Vec<(NoisySonar, ContactHold)> = Vec::new();
    for v in vehicles {
        let phi0 = v.initial_heading();
        states.push(VehicleState::at_rest(v.start, phi0));
        let mut g = Guidance::new(cfg.guidance, v.waypoints.clone(), phi0)?;
        if cfg.given_map {
            g.set_map(obstacles.to_vec());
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
    let mut min_clear: Vec<f64> = states
        .iter()
        .map(|s| clearance(s.position, obstacles))
        .collect();
    let mut path = vec![0.0; n];
    let mut max_w = vec![0.0f64; n];
    let mut t_reach: Vec<Option<f64>> = vec![None; n];
    let mut done = vec![false; n];
    let mut w_hist = vec![[0.0f64; 3]; n];
    let mut run_len = vec![0usize; n];
    let mut err_sign = vec![0.0f64; n];
    let mut stats = RunStats::default();
    for (i, s) in states.iter().enumerate() {
        on_sample(&Sample {
            vehicle: i,
            step: 0,
            t: 0.0,
            state: *s,
        });
    }
    let steps = (cfg.t_max / cfg.dt).round() as usize;
    let mut snapshot: Vec<Vec2> = states.iter().map(|s| s.position).collect();
    let mut stepped = vec![false; n];
    for k in 0..steps {
        if done.iter().all(|&d| d) {
            break;
        }
        stats.steps = k + 1;
        for (p, s) in snapshot.iter_mut().zip(&states) {
            *p = s.position;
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
            // the guidance is told the navigated position and heading; the obstacles stay
            // where the map has them
            let mut seen = states[i].measured();
            if disturbed {
                let (p, h) = water[i].navigate(seen.position, seen.heading);
                seen.position = p;
                seen.heading = h;
            }
            let cmd = if noisy_sonar {
                let (sonar, hold) = &mut noisy[i];
                sonar.sweep(snapshot[i], obstacles, cfg.dt);
                hold.update(sonar, k as f64 * cfg.dt);
                guides[i].step(&seen, hold.obstacles(), others)
            } else {
                let sensed = sonars[i].sense(snapshot[i], obstacles);
                guides[i].step(&seen, sensed.iter().map(|&j| &obstacles[j]), others)
            };
            max_w[i] = max_w[i].max(cmd.yaw_rate.abs());
            let h = &mut w_hist[i];
            *h = [h[1], h[2], cmd.yaw_rate];
            if k >= 1 {
                stats.yaw_cmd_change_deg_s += rad_to_deg((h[2] - h[1]).abs());
            }
            let e = dcf::frames::wrap(cmd.heading - states[i].heading);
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
                        states[i].heading,
                        cfg.guidance.limits.w_max,
                    )
                }
                None => cmd.yaw_rate,
            };
            let next = if disturbed {
                water[i].step(&model, &states[i], cmd.speed, yaw_rate)
            } else {
                model.step(&states[i], cmd.speed, yaw_rate)
            };
            path[i] += (next.position - states[i].position).norm();
            states[i] = next;
        }
        for i in 0..n {
            if !stepped[i] {
                continue;
            }
            let p = states[i].position;
            min_clear[i] = min_clear[i].min(clearance(p, obstacles));
            if guides[i].check_arrival(p).is_some() && guides[i].is_done() {
                done[i] = true;
                t_reach[i] = Some(((k + 1) as f64 * cfg.dt * 1e10).round() / 1e10);
            }
            on_sample(&Sample {
                vehicle: i,
                step: k + 1,
                t: (k + 1) as f64 * cfg.dt,
                state: states[i],
            });
        }
    }
    let outcomes = (0..n)
        .map(|i| VehicleOutcome {
            name: vehicles[i].display_name(i),
            reached: done[i],
            t_reach: t_reach[i],
            collided: min_clear[i] < 0.0,
            min_clearance: min_clear[i].is_finite().then_some(min_clear[i]),
            path_length: path[i],
            max_abs_yaw_rate_cmd_deg_s: rad_to_deg(max_w[i]),
        })
        .collect();
    Ok((outcomes, stats))
}
