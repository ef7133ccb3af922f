//! The R³ profile: decentralized control functions in three dimensions, over a rock or round
//! it. This project's extension, not the paper's: the paper develops its law in R² and says
//! that it applies in R³. docs/guidance.md ("In three dimensions") gives the derivation.
//!
//! The field is the paper's, with the vertical as a third axis (depths positive down):
//! - **the way-point** is a point in R³: its horizontal position and the leg's depth (the
//!   depth command of crate::depth_command: a depth, or the seabed less an altitude);
//! - **the seabed and the surface** are features: eq 12's obstacle law on the altitude above
//!   `min_altitude` and on the depth below `surface_margin`;
//! - **a rock with a top** is a feature with a vertical extent, from the seabed to its top.
//!   Its clearance is crate::column's (over it the height above the top, beside it the
//!   distance to the top's rim, below the top the horizontal distance).
//!
//! **The rotor's plane** (eqs 13-15) is this profile's choice, made rock by rock
//! ([`pass_of`]):
//! - **over it**, in the vertical plane through the way-point, when the rock stands on the
//!   way to the goal, its top leaves room for the minimum altitude under the keel and the
//!   surface margin above it, the climb is no more than `max_climb` (a leg's depth is the
//!   operator's choice: a survey's altitude is its sensor's), and the vertical channel can
//!   make that depth before the rim at its rate and pitch limits. The rotor then turns the stator's direction upward, toward the
//!   way-point's side: a rock ahead lifts the vehicle. Passing over costs no horizontal path
//!   (the vehicle's surge speed is independent of its depth loop), so where it can be done in
//!   time it is never slower than going round;
//! - **round it**, in the horizontal plane, as the paper's rotor does, otherwise: full-height
//!   obstacles, rocks too near the surface, rocks seen too late to climb, rocks beside the way.
//!
//! **The commands.** The horizontal components are the 2D law's (crate::robust) over the
//! features gone round: a rock passed over has its stator and rotor in the vertical plane
//! only. The vertical component drives the depth set-point, integrated as eq 19 integrates
//! velocity: `z_c(k) = z_c(k−1) + w(k)·dt`, `w = w_max·sat(a_z / A⁻)`, with
//! - **the admissible depths** (as the 2D law's rays are the admissible headings): over each
//!   rock passed over a ceiling, its pass depth (`top − min_altitude − vertical_margin`), rising
//!   before the rim at the slope the vehicle can climb ([`R3Params::ceiling`]);
//! - **the limits:** never deeper than `max_depth`, never closer to the seabed than
//!   `min_altitude` (on the altitude measured now), never above the surface;
//! - **anti-windup** (the paper's future work 1, in the vertical): the set-point does not move
//!   farther than `lag_limit` from the vehicle's depth, and a clamp is stored as the
//!   set-point, so the integrator never runs past what the vehicle can follow.
//!
//! Every clamp is counted ([`R3Clamps`]); a depth, altitude or way-point depth that is not a
//! finite number is no measurement, and the set-point is always a finite depth in
//! `[0, max_depth]`.
//!
//! **What the paper left open:**
//! - **occlusion (eq 9)** stays a property of sensing: the sonar's vertical beam sees a rock
//!   when its top is within the beam, and the seabed and surface are always known (altimeter
//!   and depth sensor), never occluded;
//! - **the rotor cut-off past the midpoint** (future work 2) applies to the vertical rotor too:
//!   once past the rock's midpoint on the way to the way-point, the rotor stops lifting; the
//!   stator and the ceiling keep the altitude over the top, and beyond the rim the way-point
//!   term takes the vehicle back down to its leg's depth.
//!
//! **2D is the special case.** When every feature spans the water column, no rock can be
//! passed over, the features gone round are every feature in the order sensed, and the
//! horizontal commands are the 2D law's, bit for bit (dcf-sim's tests hold this on generated
//! fields).

use crate::Vec2;
use crate::column::{DepthBand, column_clearance, reaches};
use crate::control::{Guard, GuardLogs, a_obs, a_obs_pair, a_wp};
use crate::depth_command::{DepthGoal, DepthLimits};
use crate::features::Obstacle;
use crate::ray;
use crate::rotor::past_midpoint;

/// The R³ profile's parameters (the vertical channel's; the horizontal channel is the robust
/// law's own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct R3Params {
    /// A⁻ of the way-point's vertical term (eq 12).
    pub a_minus: f64,
    /// r of the way-point's vertical term (eq 12) \[m\]: the depth error where it saturates.
    pub r_z: f64,
    /// A_s⁺ of the seabed's, the surface's and a rock top's stator (eq 12, obstacle).
    pub a_s: f64,
    /// A_r⁺ of a rock's vertical rotor (eq 13).
    pub a_r: f64,
    /// \[m\]: the shallowest a pass over a rock may be (waves, the hull, the antenna mast).
    pub surface_margin: f64,
    /// \[m\]: kept over a rock's top beyond `min_altitude`.
    pub vertical_margin: f64,
    /// \[m/s\]: the vertical rate the law plans with (the depth loop's, with spare).
    pub max_rate: f64,
    /// \[rad\]: the pitch the law plans with.
    pub max_pitch: f64,
    /// \[m/s\]: the fastest surge speed (the climb before a rim is planned at it).
    pub v_max: f64,
    /// \[s\]: the depth loop's lag behind a moving set-point (the ceiling leads by it).
    pub lead_time: f64,
    /// \[m\]: anti-windup, the farthest the set-point moves from the vehicle's depth.
    pub lag_limit: f64,
    /// \[m\]: the horizontal margin of a rock passed over (the law's margin).
    pub margin: f64,
    /// \[m\]: how far ahead on the way to the goal a rock is passed over rather than round.
    pub look_ahead: f64,
    /// \[m\]: the most a pass over may climb, from the deeper of the vehicle and its leg; one that needs
    /// more is gone round, and the leg keeps its depth (a survey its altitude).
    pub max_climb: f64,
}

impl Default for R3Params {
    /// The Iver 2 in uSimAUV's depth loop (20° of pitch, 0.5 m/s: planned at 0.4 m/s and
    /// 16°), 1 m under the surface at least, 0.5 m over a rock's top beyond the minimum
    /// altitude, a 3 s lag (the loop's time constant).
    fn default() -> Self {
        R3Params {
            a_minus: 1.0,
            r_z: 1.0,
            a_s: 0.1,
            a_r: 0.25,
            surface_margin: 1.0,
            vertical_margin: 0.5,
            max_rate: 0.4,
            max_pitch: 16f64.to_radians(),
            v_max: 1.5,
            lead_time: 3.0,
            lag_limit: 1.5,
            margin: 1.0,
            look_ahead: 30.0,
            max_climb: 3.0,
        }
    }
}

impl R3Params {
    /// Every figure finite; the gains, rate, pitch (below 90°), speed and look-ahead positive;
    /// the margins, lead and lag not negative.
    pub fn validate(&self) -> Result<(), crate::ParamError> {
        let positive = [
            ("r3.a_minus", self.a_minus),
            ("r3.r_z", self.r_z),
            ("r3.max_rate", self.max_rate),
            ("r3.max_pitch", self.max_pitch),
            ("r3.v_max", self.v_max),
            ("r3.look_ahead", self.look_ahead),
            ("r3.lag_limit", self.lag_limit),
            ("r3.max_climb", self.max_climb),
        ];
        for (name, value) in positive {
            if !(value > 0.0 && value.is_finite()) {
                return Err(crate::ParamError::Invalid {
                    name,
                    value,
                    why: "must be a positive number",
                });
            }
        }
        if !(self.max_pitch < std::f64::consts::FRAC_PI_2) {
            return Err(crate::ParamError::Invalid {
                name: "r3.max_pitch",
                value: self.max_pitch,
                why: "must be below 90 degrees",
            });
        }
        let not_negative = [
            ("r3.a_s", self.a_s),
            ("r3.a_r", self.a_r),
            ("r3.surface_margin", self.surface_margin),
            ("r3.vertical_margin", self.vertical_margin),
            ("r3.lead_time", self.lead_time),
            ("r3.margin", self.margin),
        ];
        for (name, value) in not_negative {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(crate::ParamError::Invalid {
                    name,
                    value,
                    why: "must be a number, 0 or more",
                });
            }
        }
        Ok(())
    }

    /// The steepest climb the law plans \[m of depth per m along\]: the rate at full speed, or
    /// the pitch, whichever is less.
    #[inline]
    pub fn slope(&self) -> f64 {
        (self.max_rate / self.v_max).min(self.max_pitch.tan())
    }

    /// The depth a pass over a rock whose top is at `top` flies at \[m\].
    #[inline]
    pub fn pass_depth(&self, top: f64, min_altitude: f64) -> f64 {
        top - min_altitude - self.vertical_margin
    }

    /// Whether a rock whose top is at `top` leaves room to pass over it: its pass depth is
    /// no shallower than the surface margin.
    #[inline]
    pub fn room_over(&self, top: f64, min_altitude: f64) -> bool {
        self.pass_depth(top, min_altitude) >= self.surface_margin
    }

    /// The ceiling a rock passed over puts on the depth set-point \[m\], at horizontal distance
    /// `h` from it: its pass depth over it and within the margin and the loop's lead of it,
    /// and beyond that deeper by the slope the vehicle can climb, so that a set-point under
    /// the ceiling is one the vehicle can follow over the rim.
    #[inline]
    pub fn ceiling(&self, pass: f64, h: f64) -> f64 {
        pass + (h - self.margin - self.v_max * self.lead_time).max(0.0) * self.slope()
    }

    /// How far the vehicle's depth may lag behind the ceiling and still make the pass \[m\]:
    /// the loop's lag behind a set-point climbing at the planned slope and full speed.
    #[inline]
    pub fn lag_allowance(&self) -> f64 {
        self.slope() * self.v_max * self.lead_time
    }
}

/// The plane a rock's rotor turns in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// In the horizontal plane: the paper's rotor, the 2D law's feature.
    Round,
    /// In the vertical plane through the way-point.
    Over,
}

/// Which way a rock is passed (the module's rule): `shape` and `top` (None: it reaches the
/// surface) seen from a vehicle at `x` and `depth` going to `goal` on a leg at `leg` depth.
/// The climb is counted from the deeper of the two: a vehicle diving to its leg does not hold
/// itself above a rock it would have to climb over from the leg.
#[allow(clippy::too_many_arguments)]
pub fn pass_of(
    p: &R3Params,
    limits: &DepthLimits,
    shape: &Obstacle,
    top: Option<f64>,
    x: Vec2,
    goal: Vec2,
    depth: f64,
    leg: f64,
) -> Pass {
    let Some(top) = top.filter(|t| t.is_finite()) else {
        return Pass::Round;
    };
    let pass = p.pass_depth(top, limits.min_altitude);
    let from = if leg.is_finite() {
        depth.max(leg)
    } else {
        depth
    };
    if !p.room_over(top, limits.min_altitude) || !depth.is_finite() || from - pass > p.max_climb {
        return Pass::Round;
    }
    // (the cheap tests first: beyond the look-ahead by the bounding circle, then the climb in
    // time, then the ray)
    if shape.distance_lower_bound(x) > p.look_ahead {
        return Pass::Round;
    }
    let h = shape.signed_distance(x);
    if !(depth <= p.ceiling(pass, h) + p.lag_allowance()) {
        return Pass::Round;
    }
    // on the way: the line to the goal, within the look-ahead, enters the rock grown by the
    // margin
    let to_goal = goal - x;
    let dist = to_goal.norm();
    let on_the_way = if h <= p.margin {
        true
    } else if dist > 0.0 && dist.is_finite() {
        let len = dist.min(p.look_ahead);
        ray::entry_before(shape, p.margin, x, to_goal / dist, len) < len
    } else {
        false
    };
    if on_the_way { Pass::Over } else { Pass::Round }
}

/// Whether the rock `shape` with its `top` is passed over: below `band` (the leg's depth band:
/// crate::column), or over it by [`pass_of`]. The features gone round are the others.
#[allow(clippy::too_many_arguments)]
pub fn passes_over(
    p: &R3Params,
    limits: &DepthLimits,
    shape: &Obstacle,
    top: Option<f64>,
    band: DepthBand,
    x: Vec2,
    goal: Vec2,
    depth: f64,
    leg: f64,
) -> bool {
    !reaches(top, band) || pass_of(p, limits, shape, top, x, goal, depth, leg) == Pass::Over
}

/// The leg's depth the vertical channel flies to: the depth command `cmd` (its seabed filter
/// and its limits), and on a leg below the surface margin never above that margin: over a
/// rock's edge the depth command's lead on a rising seabed would lift it, and the ceiling, not
/// the lead, keeps the rock.
pub fn leg_depth(p: &R3Params, goal: DepthGoal, cmd: f64) -> f64 {
    match goal {
        DepthGoal::Depth(d) if d > p.surface_margin => cmd.max(p.surface_margin),
        _ => cmd,
    }
}

/// A rock passed over, as the vertical channel sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverRock {
    /// Horizontal signed distance from the vehicle \[m\] (negative: over it).
    pub h: f64,
    /// Its top \[m, positive down\].
    pub top: f64,
    /// Whether the vehicle is past its midpoint on the way to the way-point (the rotor's
    /// cut-off, future work 2).
    pub past_midpoint: bool,
}

impl OverRock {
    /// The rock `shape` with its `top`, from a vehicle at `x` going to `goal`.
    pub fn new(shape: &Obstacle, top: f64, x: Vec2, goal: Vec2) -> OverRock {
        OverRock {
            h: shape.signed_distance(x),
            top,
            past_midpoint: past_midpoint(x, shape.location(), goal),
        }
    }
}

/// The vertical component of the R³ field at depth `z` (positive down), toward the leg's depth
/// `z_wp`:
/// - the way-point: eq 12's way-point law on the depth error, `a_wp(|z_wp − z|)·sign`;
/// - the seabed: eq 12's obstacle law on `altitude − min_altitude`, upward;
/// - the surface: the same on `z − surface_margin`, downward, unless the leg is at the
///   surface (an ascent);
/// - each rock passed over: its stator (eq 11) along the vertical share of its clearance's
///   gradient, and its rotor (eq 13), the stator's direction turned up in the vertical plane
///   through the way-point (the horizontal share of the stator's direction), cut off past the
///   rock's midpoint; both on the clearance less `min_altitude`.
pub fn a_z(
    p: &R3Params,
    limits: &DepthLimits,
    z: f64,
    z_wp: f64,
    altitude: Option<f64>,
    rocks: impl IntoIterator<Item = OverRock>,
) -> f64 {
    let guard = Guard::default();
    let mut a = a_wp_z(p, z_wp - z);
    if let Some(alt) = altitude.filter(|a| a.is_finite()) {
        // a_obs is never positive: toward the surface
        a += a_obs(alt - limits.min_altitude, p.a_s, guard);
    }
    if z_wp > p.surface_margin {
        a -= a_obs(z - p.surface_margin, p.a_s, guard);
    }
    let logs = GuardLogs::new(p.a_s, p.a_r, guard);
    for r in rocks {
        a += rock_term(limits, z, &r, &logs);
    }
    if a.is_finite() { a } else { 0.0 }
}

/// A rock's clearance (less the minimum altitude) beyond which its terms are not computed
/// \[m\]: there they are below 0.5 % of A⁻ at the default gains.
pub const ROCK_RANGE: f64 = 10.0;

/// One rock's stator and rotor in the vertical (see [`a_z`]).
#[inline]
fn rock_term(limits: &DepthLimits, z: f64, r: &OverRock, logs: &GuardLogs) -> f64 {
    if !(r.h.is_finite() && r.top.is_finite()) {
        return 0.0;
    }
    let above = r.top - z;
    let c = column_clearance(r.h, Some(r.top), z) - limits.min_altitude;
    if !(c < ROCK_RANGE) {
        return 0.0;
    }
    // the unit direction of the clearance's gradient, (horizontal, up) shares
    let (h_share, v_share) = if !(above > 0.0) {
        (1.0, 0.0)
    } else if r.h <= 0.0 {
        (0.0, 1.0)
    } else {
        let n = r.h.hypot(above);
        (r.h / n, above / n)
    };
    let (s, rot) = a_obs_pair(c, logs);
    s * v_share + if r.past_midpoint { 0.0 } else { rot * h_share }
}

/// The way-point's vertical term (eq 12's way-point law) for a depth error `e` \[m\].
#[inline]
fn a_wp_z(p: &R3Params, e: f64) -> f64 {
    if e == 0.0 || !e.is_finite() {
        0.0
    } else {
        a_wp(e.abs(), p.a_minus, p.r_z).copysign(e)
    }
}

/// How often each limit of the vertical channel changed its set-point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct R3Clamps {
    /// Held under a rock's ceiling.
    pub ceiling: u64,
    /// Held within `lag_limit` of the vehicle (anti-windup).
    pub anti_windup: u64,
    /// Held at the surface.
    pub surface: u64,
    /// Held at `max_depth`.
    pub max_depth: u64,
    /// Held `min_altitude` above the seabed measured now.
    pub min_altitude: u64,
    /// A depth, altitude or way-point depth that was not a finite number.
    pub not_finite: u64,
}

impl R3Clamps {
    pub fn total(&self) -> u64 {
        self.ceiling
            + self.anti_windup
            + self.surface
            + self.max_depth
            + self.min_altitude
            + self.not_finite
    }
}

/// The vertical channel's state: the depth set-point it integrates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VerticalChannel {
    setpoint: Option<f64>,
    pub clamps: R3Clamps,
}

impl VerticalChannel {
    pub fn new() -> VerticalChannel {
        VerticalChannel::default()
    }

    /// Forget the set-point (the channel was not in use: an ascent, a stop); the next step
    /// starts from the vehicle's depth. The clamps are kept.
    pub fn reset(&mut self) {
        self.setpoint = None;
    }

    /// The last set-point \[m\], once there is one.
    pub fn setpoint(&self) -> Option<f64> {
        self.setpoint
    }

    /// One step of `dt` seconds: the vehicle at `depth` and `altitude` (None: not measured),
    /// the leg's depth `z_wp`, the rocks passed over; the depth set-point to command.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        p: &R3Params,
        limits: &DepthLimits,
        depth: Option<f64>,
        altitude: Option<f64>,
        z_wp: f64,
        rocks: impl IntoIterator<Item = OverRock>,
        dt: f64,
    ) -> f64 {
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let altitude = altitude.filter(|a| a.is_finite());
        let depth = match depth.filter(|d| d.is_finite()) {
            Some(d) => d,
            None => {
                // no depth: hold the set-point (or the surface)
                self.clamps.not_finite += 1;
                let held = self.setpoint.unwrap_or(0.0);
                self.setpoint = Some(held);
                return held;
            }
        };
        let from = self.setpoint.unwrap_or(depth);
        let z_wp = if z_wp.is_finite() {
            z_wp
        } else {
            self.clamps.not_finite += 1;
            from
        };
        // eq 19's integration, of the vertical velocity the field asks for: the obstacle terms
        // where the vehicle is, the way-point's on the set-point's own error (the set-point
        // converges on the leg's depth and does not overshoot it by the loop's lag); each
        // rock's terms and its ceiling in one pass
        let logs = GuardLogs::new(p.a_s, p.a_r, Guard::default());
        let mut a = a_z(p, limits, depth, z_wp, altitude, std::iter::empty())
            - a_wp_z(p, z_wp - depth)
            + a_wp_z(p, z_wp - from);
        let mut ceiling = f64::INFINITY;
        for r in rocks {
            if !(r.h.is_finite() && r.top.is_finite()) {
                continue;
            }
            a += rock_term(limits, depth, &r, &logs);
            ceiling = ceiling.min(p.ceiling(p.pass_depth(r.top, limits.min_altitude), r.h));
        }
        let a = if a.is_finite() { a } else { 0.0 };
        let mut w = p.max_rate * (a / p.a_minus).clamp(-1.0, 1.0);
        if (from - depth) * w > 0.0 && (from - depth).abs() >= p.lag_limit {
            self.clamps.anti_windup += 1;
            w = 0.0;
        }
        let mut sp = from + w * dt;
        // the admissible depths: under every rock's ceiling
        if sp > ceiling {
            self.clamps.ceiling += 1;
            sp = ceiling;
        }
        // under way below the surface, never shallower than the surface margin (the field's
        // lift over a rock is a preference; the ceiling, at or below the margin, is the
        // need), unless the ceiling asks for it (the seabed's limit comes after); at the
        // surface when the leg is
        let floor = if z_wp >= p.surface_margin {
            p.surface_margin.min(ceiling)
        } else {
            0.0
        };
        if sp < floor && (w < 0.0 || from >= floor) {
            self.clamps.surface += 1;
            sp = floor;
        }
        if let Some(alt) = altitude
            && sp > depth + alt - limits.min_altitude
        {
            self.clamps.min_altitude += 1;
            sp = depth + alt - limits.min_altitude;
        }
        if sp > limits.max_depth {
            self.clamps.max_depth += 1;
            sp = limits.max_depth;
        }
        if sp < 0.0 {
            // a set-point pushed above the surface (a ceiling over a rock near it, a shoal)
            if from > 0.0 || w < 0.0 {
                self.clamps.surface += 1;
            }
            sp = 0.0;
        }
        if !sp.is_finite() {
            self.clamps.not_finite += 1;
            sp = from.clamp(0.0, limits.max_depth);
        }
        self.setpoint = Some(sp);
        sp
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Circle;

    fn rock_at(x: f64, r: f64) -> Obstacle {
        Obstacle::Circle(Circle::new(Vec2::new(x, 0.0), r).unwrap())
    }

    #[test]
    fn a_rock_on_the_way_with_room_over_it_is_passed_over() {
        let p = R3Params::default();
        let lim = DepthLimits::default();
        let goal = Vec2::new(60.0, 0.0);
        let x = Vec2::new(0.0, 0.0);
        let rock = rock_at(20.0, 2.0);
        // top 5 m: pass at 2.5 m, 18 m away, the vehicle at 4 m: over
        assert_eq!(
            pass_of(&p, &lim, &rock, Some(5.0), x, goal, 4.0, 4.0),
            Pass::Over
        );
        // a full-height obstacle, or a top too near the surface: round
        assert_eq!(
            pass_of(&p, &lim, &rock, None, x, goal, 4.0, 4.0),
            Pass::Round
        );
        assert_eq!(
            pass_of(&p, &lim, &rock, Some(3.0), x, goal, 4.0, 4.0),
            Pass::Round
        );
        // beside the way: the horizontal law's
        let beside = Obstacle::Circle(Circle::new(Vec2::new(20.0, 8.0), 2.0).unwrap());
        assert_eq!(
            pass_of(&p, &lim, &beside, Some(5.0), x, goal, 4.0, 4.0),
            Pass::Round
        );
        // too tall to climb over from 7 m down (4.5 m of climb), or from a leg at 7 m
        assert_eq!(
            pass_of(&p, &lim, &rock, Some(5.0), x, goal, 2.0, 7.0),
            Pass::Round
        );
        assert_eq!(
            pass_of(&p, &lim, &rock, Some(5.0), x, goal, 7.0, 7.0),
            Pass::Round
        );
        // too deep to climb in time: 12 m down, 3 m from the rim
        let near = Vec2::new(15.0, 0.0);
        assert_eq!(
            pass_of(&p, &lim, &rock, Some(5.0), near, goal, 12.0, 12.0),
            Pass::Round
        );
    }

    #[test]
    fn the_ceiling_rises_before_the_rim_at_the_slope_the_vehicle_climbs() {
        let p = R3Params::default();
        let pass = p.pass_depth(5.0, 2.0);
        assert_eq!(pass, 2.5);
        // over and within the margin and the loop's lead: the pass depth
        assert_eq!(p.ceiling(pass, -1.0), 2.5);
        assert_eq!(p.ceiling(pass, 1.0 + 4.5), 2.5);
        // beyond, deeper by the slope (0.4 m/s at 1.5 m/s: 0.267 m a metre)
        let s = p.slope();
        assert!((s - 0.4 / 1.5).abs() < 1e-12);
        assert!((p.ceiling(pass, 15.5) - (2.5 + 10.0 * s)).abs() < 1e-12);
    }

    #[test]
    fn the_set_point_goes_over_the_rock_and_back_down() {
        // a vehicle at 4 m, 1.5 m/s toward a rock 2 m in radius whose top is at 5 m; the depth
        // loop a first-order lag of 3 s limited to 0.5 m/s
        let p = R3Params::default();
        let lim = DepthLimits::default();
        let rock = rock_at(30.0, 2.0);
        let goal = Vec2::new(80.0, 0.0);
        let mut ch = VerticalChannel::new();
        let (mut x, mut z) = (0.0f64, 4.0f64);
        let dt = 0.1;
        let mut least_over = f64::INFINITY;
        let mut shallowest: f64 = 4.0;
        for _ in 0..600 {
            let pos = Vec2::new(x, 0.0);
            let r = OverRock::new(&rock, 5.0, pos, goal);
            let sp = ch.step(&p, &lim, Some(z), Some(20.0 - z), 4.0, [r], dt);
            assert!(sp.is_finite() && (0.0..=lim.max_depth).contains(&sp));
            assert!(
                sp >= p.surface_margin,
                "{sp}: shallower than the surface margin"
            );
            z += ((sp - z) / 3.0).clamp(-0.5, 0.5) * dt;
            x += 1.5 * dt;
            shallowest = shallowest.min(z);
            if rock.signed_distance(Vec2::new(x, 0.0)) <= 0.0 {
                least_over = least_over.min(5.0 - z);
            }
        }
        // over the rock the vehicle kept its minimum altitude above the top
        assert!(least_over >= lim.min_altitude, "{least_over}");
        assert!(shallowest > 0.5, "never at the surface: {shallowest}");
        // and came back down to its leg's depth
        assert!((z - 4.0).abs() < 0.1, "{z}");
        assert!(ch.clamps.ceiling > 0);
    }

    #[test]
    fn nan_never_reaches_the_set_point_and_the_limits_hold() {
        let p = R3Params::default();
        let lim = DepthLimits {
            max_depth: 20.0,
            ..Default::default()
        };
        let mut ch = VerticalChannel::new();
        // a way-point depth that is no number: the set-point holds where it is (the surface's
        // stator alone moves it, by a fraction of a millimetre)
        let sp = ch.step(&p, &lim, Some(5.0), None, f64::NAN, [], 0.1);
        assert!((sp - 5.0).abs() < 1e-3, "{sp}");
        let held = sp;
        let sp = ch.step(&p, &lim, None, None, 10.0, [], 0.1);
        assert_eq!(sp, held);
        assert_eq!(ch.clamps.not_finite, 2);
        let rock = OverRock {
            h: f64::NAN,
            top: 3.0,
            past_midpoint: false,
        };
        let sp = ch.step(&p, &lim, Some(5.0), Some(f64::INFINITY), 10.0, [rock], 0.1);
        assert!(sp.is_finite() && sp > 5.0);
        // a shoal: 6.5 m of water under a vehicle at 5 m keeps 2 m off it at once
        let mut ch = VerticalChannel::new();
        let sp = ch.step(&p, &lim, Some(5.0), Some(1.5), 10.0, [], 0.1);
        assert_eq!(sp, 4.5);
        assert_eq!(ch.clamps.min_altitude, 1);
        // deeper than the rating: held there
        let mut ch = VerticalChannel::new();
        let sp = ch.step(&p, &lim, Some(20.0), None, 40.0, [], 0.1);
        assert_eq!(sp, 20.0);
        assert_eq!(ch.clamps.max_depth, 1);
        // anti-windup: the set-point waits for a vehicle that lags
        let mut ch = VerticalChannel::new();
        let mut sp = 0.0;
        for _ in 0..100 {
            sp = ch.step(&p, &lim, Some(0.0), None, 10.0, [], 0.1);
        }
        assert!(sp <= p.lag_limit + p.max_rate * 0.1 + 1e-9, "{sp}");
        assert!(ch.clamps.anti_windup > 0);
    }

    #[test]
    fn the_field_holds_the_leg_depth_and_pushes_off_the_seabed_and_the_surface() {
        let p = R3Params::default();
        let lim = DepthLimits::default();
        // at the leg's depth, far from everything: nearly nothing
        assert!(a_z(&p, &lim, 4.0, 4.0, Some(40.0), []).abs() < 0.02);
        // below it: up; above: down, saturating at A⁻
        assert!(a_z(&p, &lim, 8.0, 4.0, None, []) < -0.9);
        assert!(a_z(&p, &lim, 2.0, 4.0, None, []) > 0.9);
        // near the seabed: up; near the surface: down
        assert!(a_z(&p, &lim, 4.0, 4.0, Some(2.1), []) < -0.5);
        assert!(a_z(&p, &lim, 1.1, 1.1, None, []) > 0.5);
        // a rock ahead, below the vehicle's depth band: its rotor lifts
        let ahead = OverRock {
            h: 0.5,
            top: 6.5,
            past_midpoint: false,
        };
        assert!(a_z(&p, &lim, 6.0, 6.0, None, [ahead]) < -0.5);
        // past its midpoint no rotor
        let past = OverRock {
            past_midpoint: true,
            ..ahead
        };
        assert!(a_z(&p, &lim, 6.0, 6.0, None, [past]) > a_z(&p, &lim, 6.0, 6.0, None, [ahead]));
    }
}
