//! The `robust` command law: the paper's control functions (eqs 11-16, with a
//! safety margin and the rotor cut-off) used as a direction field, followed by a
//! heading controller and a speed law that respect the vehicle's limits, plus an
//! escape from local minima. docs/guidance.md documents
//! the design and every parameter.

use crate::Vec2;
use crate::acceleration::{ObstacleTerms, waypoint_term};
use crate::command::Command;
use crate::features::{Contact, Obstacle, circle_contact};
use crate::frames::{bearing, heading_vector, wrap};
use crate::params::GuidanceParams;
use crate::ray;

/// Most obstacles near enough to stop a ray that the rays visit alone (more: they visit all).
pub const NEAR_MAX: usize = 128;

/// A turn larger than this \[rad\] is made slowly (the speed law's `cos(e)^turn_exponent` is half
/// the speed limit here): in a current, the vehicle drifts over the rest of it.
const TURN_IN_PLACE: f64 = std::f64::consts::FRAC_PI_4;

/// A current estimate below this \[m/s\] is still water: no crabbing and no drift in the rays.
const STILL_WATER: f64 = 1e-3;

/// The turning arc of a large turn is checked at every this much of the turn \[rad\].
const ARC_STEP: f64 = std::f64::consts::FRAC_PI_6;

/// Memory of the robust law between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustState {
    /// Best distance to the active way-point since the last progress \[m\].
    pub best: f64,
    /// Time since the last progress of `progress_min` \[s\].
    pub since_progress: f64,
    /// Escaping a local minimum: `Some(side)`, the side (+1 counter-clockwise,
    /// −1 clockwise) the heading search turns to first.
    pub escape_side: Option<f64>,
    /// Time spent in the current escape \[s\].
    pub escape_elapsed: f64,
    /// `best` when the escape started \[m\].
    pub escape_entry: f64,
    /// Previous yaw-rate command \[rad/s\].
    pub omega_cmd: f64,
    /// Side (+1 counter-clockwise) searched first for an admissible heading
    /// (hysteresis: the last side that worked).
    pub side: f64,
    /// The heading chosen at the previous sample \[rad\] (NaN before the first).
    pub chosen: f64,
    /// The heading the yaw command steers to \[rad\] (NaN before the first): the chosen one,
    /// with its steps of one or two search steps smoothed over a few samples.
    pub target: f64,
    /// Adaptive factor on the obstacle terms: halved at each local minimum,
    /// 1 again at the next way-point.
    pub gain: f64,
    /// A factor on the obstacle terms set by the caller (crate::guidance's weight while it
    /// follows a route), 1 by default.
    pub field_weight: f64,
}

impl Default for RobustState {
    fn default() -> Self {
        RobustState {
            best: f64::INFINITY,
            since_progress: 0.0,
            escape_side: None,
            escape_elapsed: 0.0,
            escape_entry: f64::INFINITY,
            omega_cmd: 0.0,
            side: 1.0,
            chosen: f64::NAN,
            target: f64::NAN,
            gain: 1.0,
            field_weight: 1.0,
        }
    }
}

impl RobustState {
    /// Forget progress and escape (a new way-point became active).
    pub fn reset_progress(&mut self) {
        let (omega_cmd, side) = (self.omega_cmd, self.side);
        *self = RobustState {
            omega_cmd,
            side,
            ..Default::default()
        };
    }
}

/// The time the vehicle's yaw needs to turn through `theta` \[rad\] from a steady heading: at
/// its yaw acceleration limit up to its yaw-rate limit, then at that rate.
fn turn_time(theta: f64, p: &GuidanceParams) -> f64 {
    crate::params::time_from_rest(theta, p.limits.w_max, p.limits.alpha_max)
}

/// Heading controller (replaces eq 21 in the robust law): `ω = sign(e)·min(k·|e|, sqrt(2·f·α_max·|e|), w_max)`
/// (proportional near the target heading, braking-limited so the yaw
/// acceleration limit can stop the turn in time). The command is not rate limited: the
/// vehicle's yaw lag saturates its own yaw acceleration, and limiting the command as well only
/// delays every turn.
#[inline]
pub fn yaw_command(e: f64, p: &GuidanceParams) -> f64 {
    let rp = &p.robust;
    let lim = &p.limits;
    let mag = (rp.k_heading * e.abs())
        .min((2.0 * rp.yaw_brake_frac * lim.alpha_max * e.abs()).sqrt())
        .min(lim.w_max);
    let want = mag.copysign(e);
    want.clamp(-lim.w_max, lim.w_max)
}

/// The clearance field (eq 3 minimised over the features): signed distance from `x` to the nearest sensed
/// obstacle or other vehicle, or `cap` if none is nearer (obstacles whose
/// bounding circle is beyond the cap are skipped).
#[inline]
pub fn clearance<'a>(
    x: Vec2,
    obstacles: impl Iterator<Item = &'a Obstacle>,
    others: impl Iterator<Item = Vec2>,
    agent_radius: f64,
    cap: f64,
) -> f64 {
    let mut d = cap;
    for o in obstacles {
        // each obstacle is visited only while its cheap lower bound is below the least found
        if o.distance_lower_bound(x) < d {
            d = d.min(o.signed_distance(x));
        }
    }
    for q in others {
        d = d.min(circle_contact(q, agent_radius, x).d);
    }
    d
}

/// How much nearer than `keep` a ray may come before it is stopped \[m\].
pub const RAY_TOLERANCE: f64 = 0.02;

/// Free distance (eq 3 along a ray) along the unit direction `u` from `x` before the clearance
/// drops to `keep` + [`RAY_TOLERANCE`], up to `max_len`: the least entry of the ray into any
/// obstacle grown by that much, in closed form (crate::ray).
///
/// With a `drift` (the displacement a current gives the vehicle over [`RobustParams::drift_time`]),
/// a point of the ray is also `keep` clear once drifted: obstacles down-current of the ray keep
/// `|drift|` more. A drifted point of the ray is a point of the same ray from `x + drift`, so
/// each obstacle is entered from both starts.
///
/// [`RobustParams::drift_time`]: crate::params::RobustParams::drift_time
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn free_distance<'a, I, J>(
    x: Vec2,
    u: Vec2,
    keep: f64,
    max_len: f64,
    drift: Vec2,
    obstacles: I,
    others: J,
    agent_radius: f64,
) -> f64
where
    I: Iterator<Item = &'a Obstacle> + Clone,
    J: Iterator<Item = Vec2> + Clone,
{
    let k = keep + RAY_TOLERANCE;
    let starts = [x, x + drift];
    let starts = if drift.norm_squared() > 0.0 {
        &starts[..]
    } else {
        &starts[..1]
    };
    let mut t = max_len;
    for o in obstacles {
        for &x0 in starts {
            // an obstacle farther than the ray reaches (by its cheap lower bound) cannot stop it
            if o.distance_lower_bound(x0) <= t + k {
                t = t.min(ray::entry_before(o, k, x0, u, t));
            }
        }
    }
    for q in others {
        for &x0 in starts {
            t = t.min(ray::grown_circle_entry(q, agent_radius + k, x0, u));
        }
    }
    if t > 0.0 { t.min(max_len) } else { 0.0 }
}

/// One sample of the robust law toward `x_wp`: (1) a_Σ of eq 16 with
/// `field_margin`, obstacle terms faded and limited (see the body), as the
/// preferred direction — or, while escaping a local minimum, the way-point's
/// bearing; (2) the admissible heading nearest to it whose ray stays
/// `margin` clear for `look_ahead`; (3) [`yaw_command`]; (4) a speed that can
/// brake within the free distance ahead and drops while turning (turn in place
/// when the wanted heading is behind). `elapsed` is the time since the previous sample \[s\],
/// which the progress monitor counts. `uncertainty` \[m\] is how far the vehicle may be from
/// `x` (crate::nav_filter's σ times `margin_sigmas`): the margin is kept that much farther.
#[allow(clippy::too_many_arguments)]
pub fn step<'a, I, J>(
    p: &GuidanceParams,
    st: &mut RobustState,
    elapsed: f64,
    x: Vec2,
    uncertainty: f64,
    phi: f64,
    speed: f64,
    x_wp: Vec2,
    current: Vec2,
    obstacles: I,
    others: J,
) -> Command
where
    I: IntoIterator<Item = &'a Obstacle>,
    I::IntoIter: Clone,
    J: IntoIterator<Item = Vec2>,
    J::IntoIter: Clone,
{
    let rp = &p.robust;
    let obstacles = obstacles.into_iter();
    let others = others.into_iter();
    let terms = ObstacleTerms {
        a_s: p.a_s,
        a_r: p.a_r,
        guard: p.guard,
        rotor_cutoff: p.rotor_cutoff,
        margin: rp.field_margin,
    }
    .prepare();
    let h = heading_vector(phi);
    let dist = (x_wp - x).norm();
    let mut a_sig = waypoint_term(x, x_wp, p.a_minus, p.r);
    let mut nearest: Option<Contact> = None;
    let gain = st.gain * st.field_weight;
    let mut visit = |x_i: Vec2, c: Contact, a_sig: &mut Vec2| {
        // An obstacle farther than the way-point cannot lie between them: its
        // terms fade out over ±1 m around that distance, so a way-point close
        // to an obstacle stays an attractor whatever A⁺.
        // Terms also fade in over the last 2 m of sensor range (no jump when an
        // obstacle comes into range), and are scaled by the adaptive gain.
        let w_wp = ((dist + 1.0 - (c.d - rp.field_margin)) / 2.0).clamp(0.0, 1.0);
        let w_range = ((p.sensor_range - c.d) / 2.0).clamp(0.0, 1.0);
        let w = w_wp * w_range * gain;
        if w > 0.0 {
            let (s, r) = terms.terms(x, x_i, c, x_wp);
            // Repulsion limited to A⁻·(l/d')²: never dominating the way-point
            // from afar whatever A⁺ (the heading filter, not the field, keeps
            // the margin).
            let dd = (c.d - rp.field_margin).max(p.guard.d_floor);
            let cap = p.a_minus.abs() * (rp.repulsion_length / dd).powi(2);
            let limit = |v: Vec2| {
                let n = v.norm();
                if n > cap { v * (cap / n) } else { v }
            };
            *a_sig += limit(s) * w;
            *a_sig += limit(r) * w;
        }
        if nearest.is_none_or(|n| c.d < n.d) {
            nearest = Some(c);
        }
    };
    for o in obstacles.clone() {
        visit(o.location(), o.contact(x), &mut a_sig);
    }
    for q in others.clone() {
        visit(q, circle_contact(q, p.agent_radius, x), &mut a_sig);
    }

    // Progress monitor and escape from local minima.
    match st.escape_side {
        None => {
            if dist < st.best - rp.progress_min || !st.best.is_finite() {
                st.best = dist;
                st.since_progress = 0.0;
            } else {
                st.since_progress += elapsed;
            }
            if st.since_progress > rp.stall_time {
                if let Some(c) = nearest {
                    let t = Vec2::new(c.a_hat.y, -c.a_hat.x);
                    st.escape_side = Some(if t.dot(&h) >= 0.0 { 1.0 } else { -1.0 });
                    // A local minimum: the repulsion was too strong for this
                    // water-space; halve it (down to 1/16) until the next way-point.
                    st.gain = (st.gain * 0.5).max(1.0 / 16.0);
                    st.escape_elapsed = 0.0;
                    st.escape_entry = st.best;
                } else {
                    st.since_progress = 0.0;
                }
            }
        }
        Some(side) => {
            st.escape_elapsed += elapsed;
            if dist < st.escape_entry - rp.progress_min {
                st.escape_side = None;
                st.best = dist;
                st.since_progress = 0.0;
            } else if st.escape_elapsed > rp.escape_time {
                st.escape_side = Some(-side);
                st.escape_elapsed = 0.0;
            }
        }
    }
    // Escaping, the field (whose local minimum this is) is set aside: the
    // preferred direction is the way-point itself, and the heading search
    // below slides along the obstacles on the escape side (a bug algorithm).
    let dir = match st.escape_side {
        Some(side) => {
            st.side = side;
            x_wp - x
        }
        None => a_sig,
    };
    let phi_p = if dir.norm_squared() > 0.0 {
        bearing(dir)
    } else {
        phi
    };
    // In a current ĉ (crate::current), heading a moves the vehicle over the ground along
    // v·h(a) + ĉ, with v at least half the speed limit (the speed it is about to have): the
    // preferred heading is crabbed so that the ground track, not the bow, points along the
    // preferred direction, and every ray below follows a ground track.
    let v_ref = speed.max(0.5 * p.limits.v_max);
    let drift = current.norm() > STILL_WATER;
    let phi_p = if drift {
        let u = heading_vector(phi_p);
        let across = (u.x * current.y - u.y * current.x) / v_ref;
        phi_p - across.clamp(-1.0, 1.0).asin()
    } else {
        phi_p
    };
    let track = |a: f64| {
        let h = heading_vector(a);
        if !drift {
            return h;
        }
        let g = h * v_ref + current;
        let n = g.norm();
        if n > 1e-3 * v_ref { g / n } else { h }
    };

    // Admissible heading nearest the preferred one. Inside the margin already,
    // a heading is admissible when it does not lose clearance.
    // Down-current obstacles keep the drift over `drift_time` more (see free_distance): where
    // the vehicle slows or turns in place, the current carries it toward them.
    let drift_ahead = if drift {
        current * rp.drift_time
    } else {
        Vec2::zeros()
    };
    let here = nearest.map_or(f64::INFINITY, |c| c.d);
    let here = if drift && rp.drift_time > 0.0 {
        here.min(clearance(
            x + drift_ahead,
            obstacles.clone(),
            others.clone(),
            p.agent_radius,
            here,
        ))
    } else {
        here
    };
    let uncertainty = if uncertainty > 0.0 && uncertainty.is_finite() {
        uncertainty
    } else {
        0.0
    };
    let margin = rp.margin + uncertainty;
    let keep = (margin + rp.clearance_buffer).min(here - 0.05);
    // Escaping, look twice as far: a pocket shorter than that is not entered.
    let look = if st.escape_side.is_some() {
        2.0 * rp.look_ahead
    } else {
        rp.look_ahead
    };
    let need = look.min(dist + p.capture_radius);
    // The rays reach `look` from x and care about `keep` around them: obstacles farther than
    // that (by their cheap lower bound) cannot stop one, so the rays visit only the near ones,
    // held on the stack (all of them when there are more than NEAR_MAX).
    let reach = look + keep + 1.0;
    let mut near: [Option<&'a Obstacle>; NEAR_MAX] = [None; NEAR_MAX];
    let mut n_near = 0;
    let mut crowded = false;
    for o in obstacles.clone() {
        if o.distance_lower_bound(x) <= reach {
            if n_near == NEAR_MAX {
                crowded = true;
                break;
            }
            near[n_near] = Some(o);
            n_near += 1;
        }
    }
    let near = &near[..n_near];
    // The obstacles the rays and arcs visit: the near ones, or all when there are too many to
    // hold (`take(0)` stops at once, so the list not used costs nothing).
    let visited = || {
        let (near_n, all_n) = if crowded {
            (0, usize::MAX)
        } else {
            (near.len(), 0)
        };
        near.iter()
            .take(near_n)
            .filter_map(|o| *o)
            .chain(obstacles.clone().take(all_n))
    };
    let ray = |x0: Vec2, u: Vec2, len: f64| {
        free_distance(
            x0,
            u,
            keep,
            len,
            drift_ahead,
            visited(),
            others.clone(),
            p.agent_radius,
        )
    };
    // A large turn swings the vehicle round an arc of radius v/w_max (at most its speed now,
    // since the speed law slows it while it turns, but not below the steerage speed, which it
    // keeps, or gathers from rest, to turn at all), carried by the current meanwhile: the
    // points of that arc every ARC_STEP of the turn must keep the margin (the buffer beyond
    // it is what the turn eats), or as much clearance as the vehicle has now less 5 cm.
    let arc_keep = margin.min(here - 0.05);
    // (`drift_time` = 0 sets the current aside here too, as in the drift checks below)
    let arc_current = if drift && rp.drift_time > 0.0 {
        current
    } else {
        Vec2::zeros()
    };
    let arc_clear = |turn: f64| {
        let w = p.limits.w_max;
        if !(w > 0.0) {
            return true;
        }
        let radius = speed.max(rp.steerage_speed) / w * turn.signum();
        let n = (turn.abs() / ARC_STEP).ceil().max(1.0);
        (1..=n as usize).all(|k| {
            let th = turn * k as f64 / n;
            let t = th.abs() / w;
            let swing = Vec2::new((phi + th).sin() - phi.sin(), phi.cos() - (phi + th).cos());
            let q = x + swing * radius + arc_current * t;
            clearance(q, visited(), others.clone(), p.agent_radius, arc_keep + 1.0) >= arc_keep
        })
    };
    // A heading that needs a large turn is reached slowly, while the current carries the
    // vehicle: its ray starts where the drift over the turn leaves the vehicle, and the drift
    // itself must stay clear (with `drift_time` > 0: 0 sets both drift checks aside).
    let free_with = |a: f64, arc: bool| {
        let turn = wrap(a - phi);
        if arc && turn.abs() > TURN_IN_PLACE && !arc_clear(turn) {
            return 0.0;
        }
        if drift && rp.drift_time > 0.0 {
            let slow_turn = turn_time((turn.abs() - TURN_IN_PLACE).max(0.0), p);
            if slow_turn > 0.0 {
                let d = current * slow_turn;
                let n = d.norm();
                // (the clearance here, less the drift, bounds it along the drift)
                if here - n < keep + 0.02 && ray(x, d / n, n) < n {
                    return 0.0;
                }
                return ray(x + d, track(a), look);
            }
        }
        ray(x, track(a), look)
    };
    // The choice among the headings whose turning arcs keep the margin. When none is free so,
    // a vehicle still clear of the margin and its buffer holds on as the speed law slows it
    // (the arcs shrink with the speed, and a turn becomes possible); one already within them
    // takes the choice without the arcs, as if it could turn on the spot.
    let prev_chosen = st.chosen;
    let choose = |arc: bool, side: &mut f64| -> (f64, bool) {
        let free = |a: f64| free_with(a, arc);
        let mut chosen = phi_p;
        let mut best_free = free(phi_p);
        let mut found = false;
        // Hysteresis: keep the previous admissible heading rather than jump to
        // another candidate of the search.
        if best_free < need && prev_chosen.is_finite() && free(prev_chosen) >= need {
            chosen = prev_chosen;
            best_free = need;
        }
        // Return to the preferred heading at most one search step per sample: a ray that grazes an
        // obstacle's edge is free at one sample and blocked at the next, and jumping back and forth
        // would make the yaw command chatter at the sample rate.
        if best_free >= need && prev_chosen.is_finite() {
            let back = wrap(chosen - prev_chosen);
            if back.abs() > rp.heading_step {
                let a = prev_chosen + rp.heading_step.copysign(back);
                if free(a) >= need {
                    chosen = a;
                }
            }
        }
        if best_free < need {
            let n = (std::f64::consts::PI / rp.heading_step).ceil() as usize;
            // Side hysteresis: the other side is searched `lag` steps behind the side that worked
            // last, so that with an obstacle dead ahead the heading does not flip from one side
            // to the other as their edges move.
            let lag = (rp.side_hysteresis / rp.heading_step).round() as usize;
            'search: for k in 1..=n + lag {
                for (s, j) in [(*side, k), (-*side, k.saturating_sub(lag))] {
                    if j == 0 || j > n {
                        continue;
                    }
                    let a = phi_p + s * j as f64 * rp.heading_step;
                    let f = free(a);
                    if f >= need {
                        chosen = a;
                        *side = s;
                        found = true;
                        break 'search;
                    }
                    if f > best_free {
                        best_free = f;
                        chosen = a;
                    }
                }
            }
            if !found && wrap(chosen - phi_p) != 0.0 {
                *side = wrap(chosen - phi_p).signum();
            }
        }
        (chosen, best_free >= need || found)
    };
    let mut side = st.side;
    let (mut chosen, admissible) = choose(true, &mut side);
    if !admissible && here < margin + rp.clearance_buffer {
        side = st.side;
        chosen = choose(false, &mut side).0;
    }
    st.side = side;
    st.chosen = chosen;
    // The search's headings are quantised: as an obstacle's edge sweeps by, the chosen heading
    // moves in steps of `heading_step` every few samples, and the yaw command would ripple at
    // the sample rate. Steps of up to two search steps are smoothed (half of what is left at
    // each sample); a larger change is a new decision, followed at once.
    let target = if st.target.is_finite() {
        let d = wrap(chosen - st.target);
        if d.abs() <= 2.0 * rp.heading_step {
            st.target + 0.5 * d
        } else {
            chosen
        }
    } else {
        chosen
    };
    st.target = target;
    let e = wrap(target - phi);
    let omega = yaw_command(e, p);
    st.omega_cmd = omega;

    // Speed: brake within the free distance ahead (after the lag's delay), and
    // slow while turning, but not below the speed the vehicle needs to turn at all.
    let ahead = free_with(phi, false);
    let c = (ahead - speed * rp.lag_time).max(0.0);
    let v_brake = (2.0 * rp.speed_brake_frac * p.limits.a_max * c).sqrt();
    let turn = e.cos().max(0.0).powf(rp.turn_exponent);
    let mut v_cmd = (p.limits.v_max * turn)
        .min(v_brake)
        .clamp(0.0, p.limits.v_max);
    // A vehicle that turns only while it makes way keeps the steerage speed through a turn
    // whose arc at that speed keeps the margin; where it does not, the brake stands, but not in
    // a current: stopped, the vehicle could not turn, and the water would carry it all the same.
    if v_cmd < rp.steerage_speed && (v_brake >= rp.steerage_speed || drift || arc_clear(e)) {
        v_cmd = rp.steerage_speed.min(p.limits.v_max);
    }
    // In a current ĉ the vehicle moves over the ground at v·h + ĉ: slowed to turn, or stopped
    // short of a rock, it loses ground down-current, onto whatever lies behind it. Thrust of at
    // least the current's component against the bow, −h·ĉ, holds it along its heading (never
    // forward over the ground, so the brake ahead still holds); only the current across the
    // bow is left to carry it.
    if drift {
        v_cmd = v_cmd.max((-h.dot(&current)).min(p.limits.v_max));
    }
    Command {
        speed: v_cmd,
        yaw_rate: omega,
        heading: chosen,
        velocity: heading_vector(chosen) * v_cmd,
        a_sigma: a_sig,
        waypoint: None,
        escaping: st.escape_side.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Circle;

    fn rock(x: f64, y: f64, r: f64) -> Obstacle {
        Obstacle::Circle(Circle {
            center: Vec2::new(x, y),
            radius: r,
        })
    }

    /// The law's first sample (a fresh state) at the origin, with no other vehicle.
    fn first_step(
        p: &GuidanceParams,
        phi: f64,
        speed: f64,
        x_wp: Vec2,
        current: Vec2,
        rocks: &[Obstacle],
    ) -> Command {
        let mut st = RobustState::default();
        let cmd = step(
            p,
            &mut st,
            p.dt,
            Vec2::zeros(),
            0.0,
            phi,
            speed,
            x_wp,
            current,
            rocks.iter(),
            std::iter::empty(),
        );
        assert!(cmd.speed.is_finite() && cmd.yaw_rate.is_finite());
        cmd
    }

    /// Sphere tracing of the clearance field (each step the clearance left, so no obstacle is
    /// jumped over): how the free distance was found before the closed form.
    fn sphere_traced(
        x: Vec2,
        u: Vec2,
        keep: f64,
        max_len: f64,
        drift: Vec2,
        obs: &[Obstacle],
    ) -> f64 {
        let mut t = 0.0;
        for _ in 0..20_000 {
            let p = x + u * t;
            let c =
                clearance(p, obs.iter(), std::iter::empty(), 0.0, f64::INFINITY).min(clearance(
                    p + drift,
                    obs.iter(),
                    std::iter::empty(),
                    0.0,
                    f64::INFINITY,
                )) - keep;
            if !(c > RAY_TOLERANCE) {
                return t;
            }
            t += c;
            if t >= max_len {
                return max_len;
            }
        }
        t
    }

    /// The closed-form free distance against sphere tracing run to convergence, on rays in
    /// every direction through a cluttered patch of circles and hexagons, with and without a
    /// drift, at keeps from inside an obstacle's edge to 2 m: never longer (the ray stops where
    /// the clearance reaches keep + RAY_TOLERANCE, which the tracing's last step may pass by
    /// up to the tolerance), and shorter only by what the tracing overshoots.
    #[test]
    fn the_free_distance_is_the_sphere_traced_one() {
        let mut obs = vec![];
        for i in 0..12 {
            let c = Vec2::new((i % 4) as f64 * 4.5 - 6.0, (i / 4) as f64 * 4.5 - 4.0);
            obs.push(if i % 3 == 1 {
                let vs = (0..6)
                    .map(|k| {
                        let a = 0.2 * i as f64 + k as f64 * std::f64::consts::FRAC_PI_3;
                        c + Vec2::new(a.cos(), a.sin()) * 1.4
                    })
                    .collect();
                Obstacle::Polygon(crate::features::Polygon::new(vs).unwrap())
            } else {
                rock(c.x, c.y, 0.6 + 0.1 * i as f64)
            });
        }
        let mut compared = 0;
        for (x, keep) in [
            (Vec2::new(-3.7, -1.8), Some(0.3)),
            (Vec2::new(0.8, 3.3), Some(1.0)),
            (Vec2::new(5.6, -6.5), Some(2.0)),
            // inside the hexagon at (-6, 0.5): do not go deeper, as the law asks there
            (Vec2::new(-5.3, 0.5), None),
        ] {
            let here = clearance(x, obs.iter(), std::iter::empty(), 0.0, f64::INFINITY);
            let keep = keep.unwrap_or(here - 0.05);
            assert!(here > keep + RAY_TOLERANCE, "{x}: {here}");
            assert!(keep > -1.0, "{x}: {here}");
            for drift in [Vec2::zeros(), Vec2::new(0.3, -0.2)] {
                for j in 0..72 {
                    let a = j as f64 * 5f64.to_radians() + 0.01;
                    let u = heading_vector(a);
                    let got =
                        free_distance(x, u, keep, 25.0, drift, obs.iter(), std::iter::empty(), 0.0);
                    let want = sphere_traced(x, u, keep, 25.0, drift, &obs);
                    assert!(
                        got <= want + 1e-9 && got > want - 0.05,
                        "from {x} at {a:.3} keep {keep} drift {drift}: {got} against {want}"
                    );
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 576);
    }

    /// A ray east past a rock 2 m to the side of it: free for its whole length at a keep of
    /// 1.5 m; drifted 1 m toward the rock (the current's displacement over `drift_time`), the
    /// ray stops where the drifted point comes within 1.5 m of it, and a drift away changes
    /// nothing.
    #[test]
    fn a_drift_toward_an_obstacle_shortens_the_ray() {
        let rocks = [rock(10.0, -3.0, 1.0)];
        let free = |drift: Vec2| {
            free_distance(
                Vec2::zeros(),
                Vec2::new(1.0, 0.0),
                1.5,
                20.0,
                drift,
                rocks.iter(),
                std::iter::empty(),
                1.0,
            )
        };
        assert_eq!(free(Vec2::zeros()), 20.0);
        assert_eq!(free(Vec2::new(0.0, 1.0)), 20.0);
        let toward = free(Vec2::new(0.0, -1.0));
        // the drifted point (t, −1) is 2.5 m from the rock's centre at t = 10 − √(2.5² − 2²)
        let expected = 10.0 - (2.5f64.powi(2) - 2.0f64.powi(2)).sqrt();
        assert!(
            (toward - expected).abs() < 0.05,
            "{toward} against {expected}"
        );
    }

    /// A vehicle at rest pointing north, a rock 2.2 m east of it, its way-point due south, in a
    /// current of 0.4 m/s east, toward the rock. Turning round to the south takes some 3.5 s at
    /// low speed, over which the current carries it 1.4 m east, within the margin of the rock:
    /// the law takes a heading it can reach with a shorter turn (west-south-west, up-current of
    /// the rock, 104°). With the drift checks set aside (`drift_time = 0`) it turns 143°, to the
    /// heading that crabs toward the way-point.
    #[test]
    fn a_turn_at_speed_is_checked_along_its_arc() {
        let p = GuidanceParams::robust();
        // heading north, the way-point east, a rock north-east: a right turn of 90° at 1.5 m/s
        // swings round an arc of 2.3 m radius whose points at 60° and 90° of the turn pass
        // 0.6-0.8 m from it, though the ray east from where the vehicle is stays 2.7 m clear
        let rocks = [rock(1.6, 3.2, 0.5)];
        let north = std::f64::consts::FRAC_PI_2;
        let chosen = |speed: f64| {
            let cmd = first_step(
                &p,
                north,
                speed,
                Vec2::new(30.0, 0.0),
                Vec2::zeros(),
                &rocks,
            );
            (cmd.heading, cmd.yaw_rate)
        };
        let (still, still_turn) = chosen(0.0);
        let (fast, fast_turn) = chosen(1.5);
        // at rest the turn is on the spot: straight to the way-point, to the right
        assert!(
            wrap(still).abs() < 10f64.to_radians(),
            "{}°",
            still.to_degrees()
        );
        assert!(still_turn < 0.0, "{still_turn}");
        // at speed no heading to the right of north is both free and reached along a clear arc:
        // the vehicle does not turn toward the rock
        assert!(wrap(fast - north) >= 0.0, "{}°", fast.to_degrees());
        assert!(fast_turn >= 0.0, "{fast_turn}");
    }

    /// From a steady heading, the yaw accelerates at `alpha_max` up to `w_max`: a small turn
    /// takes `sqrt(2θ/α)`, a large one `θ/w + w/(2α)`, and the two agree where they meet.
    #[test]
    fn the_turn_time_follows_the_yaw_limits() {
        let p = GuidanceParams::robust();
        let (w, a) = (p.limits.w_max, p.limits.alpha_max);
        assert_eq!(turn_time(0.0, &p), 0.0);
        let small = 0.1;
        assert!((turn_time(small, &p) - (2.0 * small / a).sqrt()).abs() < 1e-12);
        let joint = 0.5 * w * w / a;
        assert!((turn_time(joint, &p) - w / a).abs() < 1e-12);
        assert!((turn_time(joint * (1.0 + 1e-9), &p) - w / a).abs() < 1e-6);
        let large = 3.0;
        assert!((turn_time(large, &p) - (large / w + 0.5 * w / a)).abs() < 1e-12);
        // slower than the rate limit alone would say: 75° take 3.2 s, not 2.0 s
        let t75 = turn_time(75f64.to_radians(), &p);
        assert!(t75 > 75f64.to_radians() / w + 1.0, "{t75} s");
    }

    /// At rest with the bow up-current (west, in 0.4 m/s of current east) and the way-point to
    /// the south-east, over 90° off the bow, the law turns on the spot, but makes way at the
    /// current's speed against the bow, so the current does not carry the vehicle back east onto
    /// the rock behind it. In still water, or with the bow down-current (east), the same turn is
    /// made at rest.
    #[test]
    fn a_turn_on_the_spot_holds_its_ground_against_the_current() {
        use std::f64::consts::FRAC_PI_2;
        let p = GuidanceParams::robust();
        let rocks = [rock(4.0, 0.0, 1.0)];
        let (west, east) = (std::f64::consts::PI, 0.0);
        let south_east = Vec2::new(20.0, -30.0);
        let current = Vec2::new(0.4, 0.0);
        let up = first_step(&p, west, 0.0, south_east, current, &rocks);
        assert!(
            wrap(up.heading - west).abs() > FRAC_PI_2,
            "a turn of over 90°: {up:?}"
        );
        assert!(up.yaw_rate.abs() > 0.1, "turning: {up:?}");
        assert!(up.speed >= 0.4 - 1e-9, "holds its ground: {up:?}");
        let still = first_step(&p, west, 0.0, south_east, Vec2::zeros(), &rocks);
        assert!(still.speed < 0.1, "still water: {still:?}");
        let rocks_west = [rock(-4.0, 0.0, 1.0)];
        let down = first_step(&p, east, 0.0, Vec2::new(-20.0, -30.0), current, &rocks_west);
        assert!(down.speed < 0.1, "bow down-current: {down:?}");
        for c in [up, still, down] {
            assert!(c.speed <= p.limits.v_max);
        }
    }

    #[test]
    fn a_slow_turn_is_checked_from_where_the_drift_leaves_the_vehicle() {
        let mut p = GuidanceParams::robust();
        let rocks = [rock(3.2, 0.0, 1.0)];
        let north = std::f64::consts::FRAC_PI_2;
        let chosen = |p: &GuidanceParams| {
            first_step(
                p,
                north,
                0.0,
                Vec2::new(0.0, -30.0),
                Vec2::new(0.4, 0.0),
                &rocks,
            )
            .heading
        };
        let aware = chosen(&p);
        p.robust.drift_time = 0.0;
        let blind = chosen(&p);
        let turn = |a: f64| wrap(a - north).abs().to_degrees();
        assert!(turn(blind) > 130.0, "blind: {}°", blind.to_degrees());
        assert!(
            turn(aware) < turn(blind) - 20.0,
            "aware {}°, blind {}°",
            aware.to_degrees(),
            blind.to_degrees()
        );
    }

    /// The way-point behind: the paper's vehicle slows to turn on the spot; one with a
    /// steerage speed keeps it through the turn in open water, and brakes as before where the
    /// turn's arc at that speed would pass within the margin of a rock.
    #[test]
    fn a_vehicle_with_a_steerage_speed_turns_under_way_where_the_arc_is_clear() {
        let north = std::f64::consts::FRAC_PI_2;
        let speed_of = |steerage: f64, rocks: &[Obstacle]| {
            let mut p = GuidanceParams::robust();
            p.robust.steerage_speed = steerage;
            let cmd = first_step(&p, north, 0.1, Vec2::new(0.0, -30.0), Vec2::zeros(), rocks);
            assert!(cmd.yaw_rate.abs() > 0.1, "it turns: {}", cmd.yaw_rate);
            cmd.speed
        };
        assert_eq!(speed_of(0.0, &[]), 0.0, "on the spot");
        assert_eq!(speed_of(0.4, &[]), 0.4, "under way");
        // a rock right on the arc of either turn, 1.4 m ahead: both arcs (radius 0.6 m at
        // 0.4 m/s) come within the margin of it, and the ray ahead is short: the brake stands
        let ahead = [rock(0.0, 1.9, 0.5)];
        assert!(speed_of(0.4, &ahead) < 0.4, "{}", speed_of(0.4, &ahead));
    }
}
