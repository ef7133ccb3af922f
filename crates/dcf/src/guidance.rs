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
use crate::lane::{LaneFollowing, OnLane, lane_goal};
use crate::nav_filter::NavFilter;
use crate::params::{GuidanceParams, Law, SpeedCmd, YawLaw};
use crate::robust::{self, RobustState};
use crate::route::{PathFollower, preferred_path, segment_foot};

/// The point of a planned route the robust law steers toward, this far along it ahead of the
/// vehicle \[m\].
pub const ROUTE_LOOK_AHEAD: f64 = 8.0;
/// A route is planned again when the vehicle is this far off it \[m\].
pub const REPLAN_OFF: f64 = 1.5;
/// A route keeps this much more than the law's rays keep (`margin` + `clearance_buffer`) where
/// that costs little (crate::route::preferred_path), so that the rays along it are clear \[m\].
pub const ROUTE_SLACK: f64 = 0.75;
/// While a route is followed, the control functions' obstacle terms (eqs 11-16) weigh this
/// much: the route already keeps clear of the obstacles, and the terms at full weight push the
/// vehicle wide of it (dcf-sim, dense fields with a current and noise, the route's slack then a
/// hard clearance: 1.009 of the lower bound at 1, 0.987 at this weight, 0.993 at 0 with 20 %
/// more runs under the margin).
pub const ROUTE_FIELD_WEIGHT: f64 = 0.5;
/// The route's grid \[m\].
pub const ROUTE_CELL: f64 = 0.5;
/// After a plan that found no way, the next is tried this much later \[s\].
pub const ROUTE_RETRY: f64 = 1.0;
/// Each local minimum met on a route (the law escaping) plans the way again this much wider
/// \[m\], up to [`ROUTE_WIDEN_MAX`]: a gap the route took that the law will not pass is closed.
pub const ROUTE_WIDEN: f64 = 0.5;
/// The most a route is widened \[m\].
pub const ROUTE_WIDEN_MAX: f64 = 2.0;

/// A route is planned through the map's obstacles within this distance of the straight way to
/// the way-point, or half that way's length if more \[m\] (the law still reacts to every
/// obstacle it senses).
pub const ROUTE_REACH: f64 = 30.0;

/// The route through the map to one way-point.
#[derive(Debug, Clone)]
struct Route {
    waypoint: usize,
    follower: PathFollower,
}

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

/// DCF guidance of one vehicle. Built once; [`Guidance::step`] allocates nothing, but when it
/// plans a route through a map ([`Guidance::set_map`]).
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
    /// Obstacles known in advance (the robust law plans its way through them).
    map: Vec<Obstacle>,
    route: Option<Route>,
    /// Time left before a plan that found no way is tried again \[s\].
    route_wait: f64,
    /// How much wider than at first the route to the active way-point is planned (local minima
    /// met on it) \[m\], and for which way-point.
    route_widened: (usize, f64),
    /// Whether the law was escaping at the previous sample.
    was_escaping: bool,
    /// Legs flown as lines (crate::lane); None: straight at each way-point.
    lane: Option<LaneFollowing>,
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
            map: Vec::new(),
            route: None,
            route_wait: 0.0,
            route_widened: (0, 0.0),
            was_escaping: false,
            lane: None,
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

    /// Flies every leg after the first as a line from the way-point before (crate::lane), or
    /// with None straight at each way-point (the paper's eq 7). The first leg, from wherever the
    /// vehicle is, is always flown straight. A planned route through the map
    /// ([`Guidance::set_map`]) takes precedence over the lane while there is one.
    pub fn set_lane(&mut self, lane: Option<LaneFollowing>) {
        self.lane = lane;
    }

    /// Where `position` is relative to the active leg, when it is flown as a line.
    pub fn on_lane(&self, position: Vec2) -> Option<OnLane> {
        let lane = self.lane?;
        let to = self.active_waypoint()?;
        let from = *self.waypoints.get(self.active.checked_sub(1)?)?;
        Some(lane.on_lane(from, to, position))
    }

    /// The goal of the way-point term for a vehicle at `x`: the lane's (crate::lane::lane_goal)
    /// or the way-point.
    fn lane_target(&self, x: Vec2, x_wp: Vec2) -> Vec2 {
        match self.on_lane(x) {
            Some(on) => lane_goal(x, x_wp, &on),
            None => x_wp,
        }
    }

    /// Obstacles known in advance, in the paper's frame (MOOS's GIVEN_OBSTACLE): the robust law
    /// plans the shortest way to each way-point that keeps `margin` + `clearance_buffer` (and the
    /// navigation's uncertainty) from them and prefers [`ROUTE_SLACK`] more
    /// (crate::route::preferred_path), and steers
    /// toward the point [`ROUTE_LOOK_AHEAD`] along it; it plans again when it is [`REPLAN_OFF`]
    /// off the route, at a new way-point, with a new map, or wider at a local minimum. The obstacles the law reacts to are
    /// still the ones passed to each step (what is sensed). An empty map: no route.
    pub fn set_map(&mut self, obstacles: Vec<Obstacle>) {
        self.map = obstacles;
        self.route = None;
        self.route_wait = 0.0;
    }

    /// The route being followed to the active way-point (start, turning points, way-point).
    pub fn route(&self) -> Option<&[Vec2]> {
        self.route
            .as_ref()
            .filter(|r| r.waypoint == self.active)
            .map(|r| r.follower.path())
    }

    /// The point the robust law steers toward from `x`: the way-point, or with a map a point
    /// as far as the route still goes in the direction of its point [`ROUTE_LOOK_AHEAD`] ahead.
    fn route_goal(&mut self, x: Vec2, uncertainty: f64, x_wp: Vec2, elapsed: f64) -> Vec2 {
        if self.map.is_empty() {
            return x_wp;
        }
        if self.route_widened.0 != self.active {
            self.route_widened = (self.active, 0.0);
        }
        let escaping = self.robust.escape_side.is_some();
        if escaping && !self.was_escaping && self.route.is_some() {
            // a local minimum on the route: plan a wider one now
            self.route_widened.1 = (self.route_widened.1 + ROUTE_WIDEN).min(ROUTE_WIDEN_MAX);
            self.route = None;
            self.route_wait = 0.0;
        }
        self.was_escaping = escaping;
        let toward = |ahead: Vec2, to_go: f64| {
            let u = ahead - x;
            let n = u.norm();
            if n > 1e-9 {
                x + u * (to_go.max(n) / n)
            } else {
                x_wp
            }
        };
        if let Some(r) = self.route.as_mut().filter(|r| r.waypoint == self.active) {
            let along = r.follower.follow(x, ROUTE_LOOK_AHEAD);
            if along.off <= REPLAN_OFF {
                return toward(along.ahead, along.to_go);
            }
        }
        self.route = None;
        if self.route_wait > 0.0 {
            self.route_wait -= elapsed;
            return x_wp;
        }
        let rp = &self.params.robust;
        let keep = rp.margin + uncertainty + rp.clearance_buffer + self.route_widened.1;
        let cell = ROUTE_CELL;
        // the obstacles near the way: within ROUTE_REACH, or half the way, of the straight line
        let reach = ROUTE_REACH.max(0.5 * (x_wp - x).norm());
        let near: Vec<Obstacle> = self
            .map
            .iter()
            .filter(|o| {
                let c = o.location();
                (c - segment_foot(c, x, x_wp)).norm() - o.bounding_radius() <= reach
            })
            .cloned()
            .collect();
        let planned = preferred_path(
            &near,
            x,
            &[x_wp],
            keep + cell * std::f64::consts::FRAC_1_SQRT_2,
            ROUTE_SLACK,
            cell,
        );
        match planned {
            Some(path) => {
                let mut follower = PathFollower::new(path);
                let along = follower.follow(x, ROUTE_LOOK_AHEAD);
                self.route = Some(Route {
                    waypoint: self.active,
                    follower,
                });
                toward(along.ahead, along.to_go)
            }
            None => {
                self.route_wait = ROUTE_RETRY;
                x_wp
            }
        }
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
                let goal = self.lane_target(x, x_wp);
                let a_sig = a_sigma(
                    x,
                    goal,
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
                let goal = self.route_goal(position, uncertainty, x_wp, elapsed);
                let on_route = self.route().is_some();
                let goal = if on_route {
                    goal
                } else {
                    self.lane_target(position, x_wp)
                };
                self.robust.field_weight = if on_route { ROUTE_FIELD_WEIGHT } else { 1.0 };
                let p = &self.params;
                robust::step(
                    p,
                    &mut self.robust,
                    elapsed,
                    position,
                    uncertainty,
                    phi,
                    state.speed,
                    goal,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::heading_vector;

    /// Flies the leg (0,0) → (0,80) from (0,0) heading east at 1.5 m/s with a current of 0.3 m/s
    /// east, on a unicycle that follows the commands within the limits: the mean and largest
    /// cross-track error over the leg, and whether it arrived.
    fn fly(lane: Option<LaneFollowing>) -> (f64, f64, bool) {
        let params = GuidanceParams::robust();
        let wps = vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 80.0)];
        let mut g = Guidance::new(params, wps, 0.0).unwrap();
        g.set_lane(lane);
        let (mut x, mut phi, mut v) = (Vec2::zeros(), 0.0_f64, 1.5_f64);
        let current = Vec2::new(0.3, 0.0);
        let dt = params.dt;
        let (mut sum, mut n, mut worst) = (0.0, 0, 0.0_f64);
        for _ in 0..3000 {
            g.check_arrival(x);
            if g.is_done() {
                return (sum / n.max(1) as f64, worst, true);
            }
            let state = MeasuredState {
                position: x,
                heading: phi,
                speed: v,
                accel: 0.0,
                yaw_rate: 0.0,
            };
            let cmd = g.step(&state, std::iter::empty(), std::iter::empty());
            if g.active_index() == Some(1) {
                sum += x.x.abs();
                n += 1;
                worst = worst.max(x.x.abs());
            }
            let w = cmd
                .yaw_rate
                .clamp(-params.limits.w_max, params.limits.w_max);
            phi += w * dt;
            v += (cmd.speed - v).clamp(-params.limits.a_max * dt, params.limits.a_max * dt);
            x += (heading_vector(phi) * v + current) * dt;
        }
        (sum / n.max(1) as f64, worst, false)
    }

    #[test]
    fn a_leg_flown_as_a_line_stays_nearer_it_than_one_flown_at_its_end() {
        let (mean_point, worst_point, arrived_point) = fly(None);
        let (mean_lane, worst_lane, arrived_lane) = fly(Some(LaneFollowing {
            lead: 5.0,
            damper: 1.0,
        }));
        assert!(arrived_point && arrived_lane);
        eprintln!(
            "cross-track mean/most: straight at the end {mean_point:.2}/{worst_point:.2} m, as a line {mean_lane:.2}/{worst_lane:.2} m"
        );
        assert!(mean_lane < 0.6 * mean_point, "{mean_lane} vs {mean_point}");
        assert!(worst_lane <= worst_point + 1e-9);
    }

    #[test]
    fn the_first_leg_and_a_list_without_a_lane_have_no_cross_track() {
        let wps = vec![Vec2::new(0.0, 10.0), Vec2::new(0.0, 80.0)];
        let mut g = Guidance::new(GuidanceParams::robust(), wps, 0.0).unwrap();
        assert!(g.on_lane(Vec2::new(3.0, 0.0)).is_none());
        g.set_lane(Some(LaneFollowing {
            lead: 5.0,
            damper: 0.0,
        }));
        assert!(g.on_lane(Vec2::new(3.0, 0.0)).is_none(), "first leg");
        g.check_arrival(Vec2::new(0.0, 10.0));
        let on = g.on_lane(Vec2::new(3.0, 20.0)).unwrap();
        assert_eq!(on.cross_track, 3.0);
    }
}
