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

/// Most obstacles near enough to stop a ray that the rays visit alone (more: they visit all).
pub const NEAR_MAX: usize = 128;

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
        if o.distance_lower_bound(x) < d {
            d = d.min(o.signed_distance(x));
        }
    }
    for q in others {
        d = d.min(circle_contact(q, agent_radius, x).d);
    }
    d
}

/// Free distance (eq 3 along a ray) along the unit direction `u` from `x` before the clearance
/// drops below `keep`, up to `max_len` (sphere tracing of the clearance field:
/// each step advances by the clearance left, so no obstacle is jumped over).
#[inline]
pub fn free_distance<'a, I, J>(
    x: Vec2,
    u: Vec2,
    keep: f64,
    max_len: f64,
    obstacles: I,
    others: J,
    agent_radius: f64,
) -> f64
where
    I: Iterator<Item = &'a Obstacle> + Clone,
    J: Iterator<Item = Vec2> + Clone,
{
    let mut t = 0.0;
    for _ in 0..48 {
        let cap = max_len - t + keep + 1.0;
        let c = clearance(
            x + u * t,
            obstacles.clone(),
            others.clone(),
            agent_radius,
            cap,
        ) - keep;
        if !(c > 0.02) {
            return t;
        }
        t += c;
        if t >= max_len {
            return max_len;
        }
    }
    t.min(max_len)
}

/// One sample of the robust law toward `x_wp`: (1) a_Σ of eq 16 with
/// `field_margin`, obstacle terms faded and limited (see the body), as the
/// preferred direction — or, while escaping a local minimum, the way-point's
/// bearing; (2) the admissible heading nearest to it whose ray stays
/// `margin` clear for `look_ahead`; (3) [`yaw_command`]; (4) a speed that can
/// brake within the free distance ahead and drops while turning (turn in place
/// when the wanted heading is behind).
#[allow(clippy::too_many_arguments)]
pub fn step<'a, I, J>(
    p: &GuidanceParams,
    st: &mut RobustState,
    x: Vec2,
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
    let gain = st.gain;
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
                st.since_progress += p.dt;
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
            st.escape_elapsed += p.dt;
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
    let drift = current.norm_squared() > 0.0;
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
    let here = nearest.map_or(f64::INFINITY, |c| c.d);
    let keep = (rp.margin + rp.clearance_buffer).min(here - 0.05);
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
    let free = |a: f64| {
        if crowded {
            free_distance(
                x,
                track(a),
                keep,
                look,
                obstacles.clone(),
                others.clone(),
                p.agent_radius,
            )
        } else {
            free_distance(
                x,
                track(a),
                keep,
                look,
                near.iter().filter_map(|o| *o),
                others.clone(),
                p.agent_radius,
            )
        }
    };
    let mut chosen = phi_p;
    let mut best_free = free(phi_p);
    // Hysteresis: keep the previous admissible heading rather than jump to
    // another candidate of the search.
    if best_free < need && st.chosen.is_finite() && free(st.chosen) >= need {
        chosen = st.chosen;
        best_free = need;
    }
    // Return to the preferred heading at most one search step per sample: a ray that grazes an
    // obstacle's edge is free at one sample and blocked at the next, and jumping back and forth
    // would make the yaw command chatter at the sample rate.
    if best_free >= need && st.chosen.is_finite() {
        let back = wrap(chosen - st.chosen);
        if back.abs() > rp.heading_step {
            let a = st.chosen + rp.heading_step.copysign(back);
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
        let mut found = false;
        'search: for k in 1..=n + lag {
            for (s, j) in [(st.side, k), (-st.side, k.saturating_sub(lag))] {
                if j == 0 || j > n {
                    continue;
                }
                let a = phi_p + s * j as f64 * rp.heading_step;
                let f = free(a);
                if f >= need {
                    chosen = a;
                    st.side = s;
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
            st.side = wrap(chosen - phi_p).signum();
        }
    }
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
    // slow while turning.
    let ahead = free(phi);
    let c = (ahead - speed * rp.lag_time).max(0.0);
    let v_brake = (2.0 * rp.speed_brake_frac * p.limits.a_max * c).sqrt();
    let turn = e.cos().max(0.0).powf(rp.turn_exponent);
    let v_cmd = (p.limits.v_max * turn)
        .min(v_brake)
        .clamp(0.0, p.limits.v_max);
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
