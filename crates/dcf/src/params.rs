//! Guidance parameters and their defaults per profile (CONVENTIONS.md table
//! "Scenario keys"; docs/guidance.md for the robust profile).

use crate::control::Guard;
use crate::error::ParamError;
use crate::frames::{KNOT, deg_to_rad};
pub use crate::sensor::Occlusion;

/// A parameter set: `paper` (CONVENTIONS.md exactly) or `robust`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Profile {
    #[default]
    Paper,
    Robust,
}

/// Reading of eq 21.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum YawLaw {
    /// `ω_c = 2/T·wrap(φ_c(k) − φ(k−1)) − ω(k−1)` (heading feedback).
    #[default]
    Hfb,
    /// As printed: `ω_c = 2/T·wrap(φ_c(k) − φ_c(k−1)) − ω(k−1)`.
    Literal,
}

/// Speed command taken from `v_c` of eq 19.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SpeedCmd {
    /// `|v_c|`.
    #[default]
    Norm,
    /// `max(0, v_c·h)`, `h` the current heading's unit vector.
    Proj,
}

/// Which command law turns the control functions into commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Law {
    /// Eqs 19-21 (with the options `yaw_law`, `speed_cmd`, `anti_windup`,
    /// `turn_in_place`).
    #[default]
    Paper,
    /// The robust law of [`crate::robust`].
    Robust,
}
/// Time to cover `length` from rest under a rate limit `v` and an acceleration limit `a` (not
/// stopping at the end): a surge from rest at the speed limits, or a turn from a steady heading
/// at the yaw limits.
pub fn time_from_rest(length: f64, v: f64, a: f64) -> f64 {
    let l = length.max(0.0);
    if l >= v * v / (2.0 * a) {
        l / v + v / (2.0 * a)
    } else {
        (2.0 * l / a).sqrt()
    }
}

/// The vehicle's dynamic limits (Table III), in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Maximum surge speed \[m/s\] (3.0 kt).
    pub v_max: f64,
    /// Maximum surge acceleration \[m/s²\] (1.5 kt/s).
    pub a_max: f64,
    /// Maximum yaw rate \[rad/s\] (38 °/s).
    pub w_max: f64,
    /// Maximum yaw acceleration \[rad/s²\] (16 °/s²).
    pub alpha_max: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            v_max: 3.0 * KNOT,
            a_max: 1.5 * KNOT,
            w_max: deg_to_rad(38.0),
            alpha_max: deg_to_rad(16.0),
        }
    }
}

/// Parameters of the robust law (docs/guidance.md describes each).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustParams {
    /// Safety margin added to every obstacle \[m\]: the vehicle's half-length
    /// plus a clearance; the control functions see `d − margin`.
    pub margin: f64,
    /// Heading gain \[1/s\]: `ω = k_heading·e` for small heading errors `e`.
    pub k_heading: f64,
    /// Fraction of `alpha_max` the yaw command plans to brake with
    /// (`|ω| ≤ sqrt(2·frac·α_max·|e|)`).
    pub yaw_brake_frac: f64,
    /// Fraction of `a_max` the speed law plans to brake with before an obstacle.
    pub speed_brake_frac: f64,
    /// Look-ahead time covering the speed lag's delay \[s\].
    pub lag_time: f64,
    /// Speed is scaled by `max(0, cos e)^turn_exponent` (turn in place when the
    /// wanted direction is behind).
    pub turn_exponent: f64,
    /// Stall detection: no gain of `progress_min` \[m\] toward the way-point in
    /// `stall_time` \[s\] starts an escape.
    pub stall_time: f64,
    pub progress_min: f64,
    /// Longest escape \[s\] before trying the other side.
    pub escape_time: f64,
    /// Margin used inside the control functions (`d − field_margin`) \[m\]; the
    /// hard `margin` is enforced by the heading filter and the speed law.
    pub field_margin: f64,
    /// Free distance a heading needs to be admissible \[m\].
    pub look_ahead: f64,
    /// Angular step of the admissible-heading search \[rad\].
    pub heading_step: f64,
    /// Length l of the repulsion limit `A⁻·(l/d')²` \[m\]: an obstacle's term
    /// equals the way-point's pull at `d' = l`.
    pub repulsion_length: f64,
    /// Clearance the heading filter keeps beyond `margin` \[m\]: the turn's overshoot eats into it,
    /// so that the vehicle itself stays `margin` clear.
    pub clearance_buffer: f64,
    /// How much nearer the preferred heading (\[rad\]) an admissible heading on the other side of
    /// an obstacle must be before the search switches to that side.
    pub side_hysteresis: f64,
    /// Estimate the water current from the navigated track (crate::current) and steer and check
    /// rays along the ground track it gives.
    pub estimate_current: bool,
    /// In a current ĉ, the rays keep obstacles down-current `ĉ·drift_time` farther \[s\] (the
    /// drift while the vehicle slows and turns), and a heading reached by a slow turn is
    /// checked from where the drift over that turn leaves the vehicle. 0: neither.
    pub drift_time: f64,
    /// The navigation filter's gain in (0, 1] (crate::nav_filter): 1 takes every fix as it is.
    pub nav_filter_gain: f64,
    /// Standard deviations of the navigation filter's own error (crate::nav_filter, estimated
    /// from its innovations) the margin is kept beyond: the margin holds for the vehicle, not
    /// only for where it is believed to be, at this many σ. 0: the margin from the estimate.
    pub margin_sigmas: f64,
    /// The heading filter's gain in (0, 1] (crate::heading_filter): 1 takes every heading as
    /// it is.
    pub heading_filter_gain: f64,
    /// The least speed \[m/s\] the vehicle turns at: one steered by fins or a rudder turns only
    /// while it makes way, so the speed law does not slow below this to turn (the brake before
    /// an obstacle ahead still does). 0: the paper's vehicle, which turns on the spot.
    pub steerage_speed: f64,
}

impl Default for RobustParams {
    fn default() -> Self {
        RobustParams {
            margin: 1.0,
            k_heading: 1.0,
            yaw_brake_frac: 0.8,
            speed_brake_frac: 0.5,
            lag_time: 0.6,
            turn_exponent: 2.0,
            stall_time: 15.0,
            progress_min: 1.0,
            escape_time: 60.0,
            field_margin: 0.5,
            look_ahead: 8.0,
            heading_step: 3f64.to_radians(),
            repulsion_length: 2.0,
            clearance_buffer: 0.15,
            side_hysteresis: 15f64.to_radians(),
            estimate_current: true,
            drift_time: 1.0,
            nav_filter_gain: 0.1,
            margin_sigmas: 1.0,
            heading_filter_gain: 0.2,
            steerage_speed: 0.0,
        }
    }
}

/// Every guidance parameter; field names follow the scenario keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceParams {
    /// Sample time T \[s\].
    pub dt: f64,
    /// A_s⁺ \[m\], stator repulsive factor (eq 12 in eq 11).
    pub a_s: f64,
    /// A_r⁺ \[m\], rotor repulsive factor (eq 12 in eq 13).
    pub a_r: f64,
    /// A⁻ \[m/s²\], way-point attraction (eq 7).
    pub a_minus: f64,
    /// r \[m\], way-point quadratic zone (eq 7).
    pub r: f64,
    /// d0 \[m\], way-point potential offset (eq 7; does not change the motion).
    pub d0: f64,
    /// Way-point arrival radius \[m\].
    pub capture_radius: f64,
    /// Sensor range \[m\] to the boundary (section V).
    pub sensor_range: f64,
    pub occlusion: Occlusion,
    pub yaw_law: YawLaw,
    pub speed_cmd: SpeedCmd,
    /// No rotor term past the obstacle's midpoint (future work 2).
    pub rotor_cutoff: bool,
    /// `d_floor`, `a_cap` of the eq 12 guard.
    pub guard: Guard,
    /// Other vehicles are circles of this radius \[m\] (section V.C).
    pub agent_radius: f64,
    /// Future work 1: commands clamped to the dynamics' level limits before
    /// they leave the paper law.
    pub anti_windup: bool,
    /// Future work 3: speed 0 (turn in place) when `v_c` points behind.
    pub turn_in_place: bool,
    pub limits: Limits,
    pub law: Law,
    pub robust: RobustParams,
}

impl GuidanceParams {
    /// The paper profile: CONVENTIONS.md defaults.
    pub fn paper() -> Self {
        GuidanceParams {
            dt: 0.1,
            a_s: 2.1389,
            a_r: 2.1389,
            a_minus: 1.0,
            r: 3.0,
            d0: 1.5,
            capture_radius: 1.0,
            sensor_range: 10.0,
            occlusion: Occlusion::Cover,
            yaw_law: YawLaw::Hfb,
            speed_cmd: SpeedCmd::Norm,
            rotor_cutoff: false,
            guard: Guard::default(),
            agent_radius: 1.0,
            anti_windup: false,
            turn_in_place: false,
            limits: Limits::default(),
            law: Law::Paper,
            robust: RobustParams::default(),
        }
    }

    /// The robust profile (docs/guidance.md).
    pub fn robust() -> Self {
        GuidanceParams {
            a_s: 0.25,
            a_r: 0.25,
            rotor_cutoff: true,
            law: Law::Robust,
            ..Self::paper()
        }
    }

    pub fn for_profile(profile: Profile) -> Self {
        match profile {
            Profile::Paper => Self::paper(),
            Profile::Robust => Self::robust(),
        }
    }

    /// Checks every numeric parameter's domain.
    pub fn validate(&self) -> Result<(), ParamError> {
        fn pos(name: &'static str, value: f64) -> Result<(), ParamError> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ParamError::Invalid {
                    name,
                    value,
                    why: "must be finite and > 0",
                })
            }
        }
        fn nonneg(name: &'static str, value: f64) -> Result<(), ParamError> {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(ParamError::Invalid {
                    name,
                    value,
                    why: "must be finite and >= 0",
                })
            }
        }
        fn finite(name: &'static str, value: f64) -> Result<(), ParamError> {
            if value.is_finite() {
                Ok(())
            } else {
                Err(ParamError::Invalid {
                    name,
                    value,
                    why: "must be finite",
                })
            }
        }
        pos("dt", self.dt)?;
        finite("a_s", self.a_s)?;
        finite("a_r", self.a_r)?;
        finite("a_minus", self.a_minus)?;
        pos("r", self.r)?;
        finite("d0", self.d0)?;
        nonneg("capture_radius", self.capture_radius)?;
        nonneg("sensor_range", self.sensor_range)?;
        pos("d_floor", self.guard.d_floor)?;
        pos("a_cap", self.guard.a_cap)?;
        nonneg("agent_radius", self.agent_radius)?;
        pos("v_max", self.limits.v_max)?;
        pos("a_max", self.limits.a_max)?;
        pos("w_max", self.limits.w_max)?;
        pos("alpha_max", self.limits.alpha_max)?;
        let rp = &self.robust;
        nonneg("robust.margin", rp.margin)?;
        pos("robust.k_heading", rp.k_heading)?;
        pos("robust.yaw_brake_frac", rp.yaw_brake_frac)?;
        pos("robust.speed_brake_frac", rp.speed_brake_frac)?;
        nonneg("robust.lag_time", rp.lag_time)?;
        nonneg("robust.turn_exponent", rp.turn_exponent)?;
        pos("robust.stall_time", rp.stall_time)?;
        nonneg("robust.progress_min", rp.progress_min)?;
        pos("robust.escape_time", rp.escape_time)?;
        nonneg("robust.field_margin", rp.field_margin)?;
        pos("robust.look_ahead", rp.look_ahead)?;
        pos("robust.heading_step", rp.heading_step)?;
        pos("robust.repulsion_length", rp.repulsion_length)?;
        nonneg("robust.clearance_buffer", rp.clearance_buffer)?;
        nonneg("robust.side_hysteresis", rp.side_hysteresis)?;
        nonneg("robust.drift_time", rp.drift_time)?;
        nonneg("robust.margin_sigmas", rp.margin_sigmas)?;
        nonneg("robust.steerage_speed", rp.steerage_speed)?;
        if !(rp.nav_filter_gain > 0.0 && rp.nav_filter_gain <= 1.0) {
            return Err(ParamError::Invalid {
                name: "robust.nav_filter_gain",
                value: rp.nav_filter_gain,
                why: "must be in (0, 1]",
            });
        }
        if !(rp.heading_filter_gain > 0.0 && rp.heading_filter_gain <= 1.0) {
            return Err(ParamError::Invalid {
                name: "robust.heading_filter_gain",
                value: rp.heading_filter_gain,
                why: "must be in (0, 1]",
            });
        }
        Ok(())
    }
}
