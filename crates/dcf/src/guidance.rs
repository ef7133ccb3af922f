//! The stateful guidance: parameters, the way-point list with arrival logic,
//! and the (k−1) memory of eqs 19-21.

use crate::Vec2;
use crate::acceleration::{ObstacleTerms, a_sigma};
use crate::command::{
    Command, heading_command, measured_acceleration, measured_velocity, speed_norm, speed_proj,
    velocity_command, yaw_rate_hfb, yaw_rate_literal,
};
use crate::current::CurrentEstimator;
use crate::error::ParamError;
use crate::features::Obstacle;
use crate::frames::heading_vector;
use crate::heading_filter::HeadingFilter;
use crate::nav_filter::NavFilter;
use crate::params::{GuidanceParams, Law, SpeedCmd, YawLaw};
use crate::robust::{self, RobustState};

/// The vehicle's measured state at one sample time, paper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredState {
    /// Position x \[m\] (x east, y north).
    pub position: Vec2,
    /// Heading φ \[rad\], counter-clockwise from east (may be unwrapped).
    pub heading: f64,
    /// Surge speed v \[m/s\].
    pub speed: f64,
    /// Surge acceleration v̇ \[m/s²\].
    pub accel: f64,
    /// Yaw rate ω \[rad/s\], counter-clockwise.
    pub yaw_rate: f64,
}

/// The (k−1) quantities of eqs 19-21: the measured state that held at the start
/// of the previous step, and the previous φ_c.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Memory {
    phi: f64,
    speed: f64,
    accel: f64,
    omega: f64,
    phi_c: f64,
}

/// DCF guidance of one vehicle. Built once; [`Guidance::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct Guidance {
    params: GuidanceParams,
    waypoints: Vec<Vec2>,
    active: usize,
    memory: Memory,
    robust: RobustState,
    current: CurrentEstimator,
    nav: NavFilter,
    heading: HeadingFilter,
    /// The heading the last step steered from (the heading filter's estimate in the robust law).
    heading_used: Option<f64>,
}

impl Guidance {
    /// Guidance toward `waypoints` in order, starting at rest on heading
    /// `initial_heading` φ(0) \[rad\] (the (k−1) memory is zeros and φ(0)).
    pub fn new(
        params: GuidanceParams,
        waypoints: Vec<Vec2>,
        initial_heading: f64,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        if waypoints.is_empty() {
            return Err(ParamError::NoWaypoints);
        }
        if let Some(i) = waypoints
            .iter()
            .position(|w| !(w.x.is_finite() && w.y.is_finite()))
        {
            return Err(ParamError::NonFiniteWaypoint(i));
        }
        if !initial_heading.is_finite() {
            return Err(ParamError::Invalid {
                name: "initial_heading",
                value: initial_heading,
                why: "must be finite",
            });
        }
        Ok(Guidance {
            params,
            waypoints,
            active: 0,
            memory: Memory {
                phi: initial_heading,
                speed: 0.0,
                accel: 0.0,
                omega: 0.0,
                phi_c: initial_heading,
            },
            robust: RobustState::default(),
            current: CurrentEstimator::new(params.limits.v_max),
            nav: NavFilter::default(),
            heading: HeadingFilter::default(),
            heading_used: None,
        })
    }

    /// The parameters (eqs 12-21).
    pub fn params(&self) -> &GuidanceParams {
        &self.params
    }

    /// The way-point features (eq 1), in visiting order.
    pub fn waypoints(&self) -> &[Vec2] {
        &self.waypoints
    }

    /// Index of the active way-point, `None` when all are reached.
    pub fn active_index(&self) -> Option<usize> {
        (self.active < self.waypoints.len()).then_some(self.active)
    }

    /// The active way-point x_wp.
    pub fn active_waypoint(&self) -> Option<Vec2> {
        self.waypoints.get(self.active).copied()
    }

    /// True once the last way-point is reached.
    pub fn is_done(&self) -> bool {
        self.active >= self.waypoints.len()
    }

    /// The heading \[rad\] the last step steered from: the measured one, or in the robust law
    /// the heading filter's estimate (crate::heading_filter). A heading command with the turn's
    /// feed-forward (crate::command::feedforward_heading) starts from it. `None` before the
    /// first step.
    pub fn heading_used(&self) -> Option<f64> {
        self.heading_used
    }

    /// Whether the robust law is escaping a local minimum.
    pub fn is_escaping(&self) -> bool {
        self.robust.escape_side.is_some()
    }

    /// One sample of guidance: the total acceleration a_Σ (eq 16) from the
    /// active way-point, the sensed obstacles (in the order given) and the other
    /// vehicles (circles of `agent_radius`), then the command law — eqs 19-21
    /// (`Law::Paper`) or [`robust::step`] (`Law::Robust`). Records the (k−1)
    /// memory from `state`. Returns a stop command once all way-points are
    /// reached. Output is finite for finite input. The samples are taken to be the sample
    /// time `dt` apart; [`Guidance::step_after`] says how far apart they were.
    pub fn step<'a, I, J>(&mut self, state: &MeasuredState, obstacles: I, others: J) -> Command
    where
        I: IntoIterator<Item = &'a Obstacle>,
        I::IntoIter: Clone,
        J: IntoIterator<Item = Vec2>,
        J::IntoIter: Clone,
    {
        self.step_after(self.params.dt, state, obstacles, others)
    }

    /// [`Guidance::step`], `elapsed` seconds after the previous sample (an app's ticks are
    /// `dt` apart only on average). The robust law's navigation filter, current estimate and
    /// progress monitor count the time that passed; the paper's law (eqs 19-21) is a
    /// discrete-time law of sample time `dt` and is unchanged. An `elapsed` that is not a
    /// positive number is taken as `dt`; one longer than [`crate::current::MAX_GAP`] (the bus
    /// or the navigation was away) restarts the current estimate and the navigation filter.
    pub fn step_after<'a, I, J>(
        &mut self,
        elapsed: f64,
        state: &MeasuredState,
        obstacles: I,
        others: J,
    ) -> Command
    where
        I: IntoIterator<Item = &'a Obstacle>,
        I::IntoIter: Clone,
        J: IntoIterator<Item = Vec2>,
        J::IntoIter: Clone,
    {
        let elapsed = if elapsed > 0.0 && elapsed.is_finite() {
            elapsed
        } else {
            self.params.dt
        };
        let Some(x_wp) = self.active_waypoint() else {
            return Command::stop(state.heading);
        };
        let p = &self.params;
        let m = self.memory;
        let mut cmd = match p.law {
            Law::Paper => {
                self.heading_used = Some(state.heading);
                let terms = ObstacleTerms {
                    a_s: p.a_s,
                    a_r: p.a_r,
                    guard: p.guard,
                    rotor_cutoff: p.rotor_cutoff,
                    margin: 0.0,
                };
                let x = state.position;
                let a_sig = a_sigma(
                    x,
                    x_wp,
                    p.a_minus,
                    p.r,
                    &terms,
                    obstacles,
                    others,
                    p.agent_radius,
                );
                let v_prev = measured_velocity(m.speed, m.phi);
                let a_prev = measured_acceleration(m.speed, m.accel, m.phi, m.omega);
                let v_c = velocity_command(v_prev, a_sig, a_prev, p.dt);
                let phi_c = heading_command(v_c);
                let mut speed = match p.speed_cmd {
                    SpeedCmd::Norm => speed_norm(v_c),
                    SpeedCmd::Proj => speed_proj(v_c, state.heading),
                };
                if p.turn_in_place && v_c.dot(&heading_vector(state.heading)) < 0.0 {
                    speed = 0.0;
                }
                let mut yaw_rate = match p.yaw_law {
                    YawLaw::Hfb => yaw_rate_hfb(phi_c, m.phi, m.omega, p.dt),
                    YawLaw::Literal => yaw_rate_literal(phi_c, m.phi_c, m.omega, p.dt),
                };
                if p.anti_windup {
                    speed = speed.clamp(0.0, p.limits.v_max);
                    yaw_rate = yaw_rate.clamp(-p.limits.w_max, p.limits.w_max);
                }
                Command {
                    speed,
                    yaw_rate,
                    heading: phi_c,
                    velocity: v_c,
                    a_sigma: a_sig,
                    waypoint: None,
                    escaping: false,
                }
            }
            Law::Robust => {
                let phi = if p.robust.heading_filter_gain < 1.0 {
                    self.heading.update(
                        state.heading,
                        state.yaw_rate,
                        elapsed,
                        p.robust.heading_filter_gain,
                    )
                } else {
                    state.heading
                };
                self.heading_used = Some(phi);
                let current = if p.robust.estimate_current {
                    self.current
                        .update(state.position, heading_vector(phi) * state.speed, elapsed)
                } else {
                    Vec2::zeros()
                };
                // the margin is kept beyond how far the vehicle may be from its estimate
                let (position, uncertainty) = if p.robust.nav_filter_gain < 1.0 {
                    let x = self.nav.update(
                        state.position,
                        phi,
                        state.speed,
                        current,
                        elapsed,
                        p.robust.nav_filter_gain,
                    );
                    let sigma = self.nav.position_sigma();
                    (x, p.robust.margin_sigmas * sigma)
                } else {
                    (state.position, 0.0)
                };
                robust::step(
                    p,
                    &mut self.robust,
                    elapsed,
                    position,
                    uncertainty,
                    phi,
                    state.speed,
                    x_wp,
                    current,
                    obstacles,
                    others,
                )
            }
        };
        cmd.waypoint = Some(self.active);
        self.memory = Memory {
            phi: state.heading,
            speed: state.speed,
            accel: state.accel,
            omega: state.yaw_rate,
            phi_c: cmd.heading,
        };
        cmd
    }

    /// Arrival logic (CONVENTIONS.md "One step, in order"; the paper's way-point
    /// features, eq 1, are visited in order): if `|position − x_wp| ≤ capture_radius` the active
    /// way-point is reached and the next one becomes active (at most one per
    /// call). Returns the index reached.
    pub fn check_arrival(&mut self, position: Vec2) -> Option<usize> {
        let x_wp = self.active_waypoint()?;
        if (position - x_wp).norm() <= self.params.capture_radius {
            let reached = self.active;
            self.active += 1;
            self.robust.reset_progress();
            Some(reached)
        } else {
            None
        }
    }
}
