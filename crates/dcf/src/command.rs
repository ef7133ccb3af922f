//! The command law of eqs 19-21: from a_Σ and the vehicle's (k−1) measured
//! state to a speed and a yaw-rate command.

use crate::Vec2;
use crate::frames::{bearing, heading_vector, wrap};

/// What the guidance asks of the vehicle at one sample time, in the paper's
/// frame (convert with [`crate::frames`] for MOOS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Surge speed command \[m/s\] (eq 20's `|v_c|`, or its projection).
    pub speed: f64,
    /// Yaw-rate command ω_c \[rad/s, counter-clockwise\] (eq 21).
    pub yaw_rate: f64,
    /// Commanded heading φ_c \[rad\] (eq 20).
    pub heading: f64,
    /// Commanded velocity v_c \[m/s\] (eq 19).
    pub velocity: Vec2,
    /// The total acceleration a_Σ \[m/s²\] (eq 16).
    pub a_sigma: Vec2,
    /// Index of the active way-point, `None` once all are reached.
    pub waypoint: Option<usize>,
    /// True while the robust law escapes a local minimum.
    pub escaping: bool,
}

impl Command {
    /// The command once the mission is done: stop, hold the heading.
    pub fn stop(heading: f64) -> Self {
        Command {
            speed: 0.0,
            yaw_rate: 0.0,
            heading,
            velocity: Vec2::zeros(),
            a_sigma: Vec2::zeros(),
            waypoint: None,
            escaping: false,
        }
    }
}

/// The heading command for a vehicle whose heading loop has gain `loop_gain` \[1/s\] (a
/// proportional autopilot `ω = k·wrap(φ_cmd − φ)`, as uSimAUV's `heading_control` and the Iver 2
/// front seat run): `φ + ω_c/k`, the feed-forward of the planned turn. Such a loop, seeing the
/// heading φ the guidance saw, then turns at exactly the commanded yaw rate ω_c (while
/// `|ω_c| < k·π`), so the heading interface keeps the yaw command's braking limit.
/// Wrapped to \[−π, π); a non-finite yaw rate or a gain ≤ 0 gives φ itself.
#[inline]
pub fn feedforward_heading(phi: f64, yaw_rate: f64, loop_gain: f64) -> f64 {
    let h = phi + yaw_rate / loop_gain;
    if loop_gain > 0.0 && h.is_finite() {
        wrap(h)
    } else {
        phi
    }
}

/// The measured velocity `v(k−1) = v·h`, `h = (cos φ, sin φ)` (inputs of eq 19).
#[inline]
pub fn measured_velocity(speed: f64, phi: f64) -> Vec2 {
    heading_vector(phi) * speed
}

/// The measured acceleration `a(k−1) = v̇·h + v·ω·n`, `n = (−h_y, h_x)`
/// (input of eq 19; `v̇` and `ω` are the lags' states, not difference quotients).
#[inline]
pub fn measured_acceleration(speed: f64, accel: f64, phi: f64, omega: f64) -> Vec2 {
    let h = heading_vector(phi);
    let n = Vec2::new(-h.y, h.x);
    h * accel + n * (speed * omega)
}

/// Eq 19: `v_c(k) = v(k−1) + T/2·(a_Σ(k) + a(k−1))`.
#[inline]
pub fn velocity_command(v_prev: Vec2, a_sigma: Vec2, a_prev: Vec2, dt: f64) -> Vec2 {
    v_prev + (a_sigma + a_prev) * (dt / 2.0)
}

/// Eq 20: `φ_c(k) = atan2(v_c)` (0 for a zero vector).
#[inline]
pub fn heading_command(v_c: Vec2) -> f64 {
    let b = bearing(v_c);
    if b.is_finite() { b } else { 0.0 }
}

/// Eq 20's speed: `|v_c|`.
#[inline]
pub fn speed_norm(v_c: Vec2) -> f64 {
    v_c.x.hypot(v_c.y)
}

/// Option `proj`: `max(0, v_c·h)` with the current heading φ.
#[inline]
pub fn speed_proj(v_c: Vec2, phi: f64) -> f64 {
    v_c.dot(&heading_vector(phi)).max(0.0)
}

/// Eq 21 read with heading feedback (yaw law `hfb`):
/// `ω_c = 2/T·wrap(φ_c(k) − φ(k−1)) − ω(k−1)`.
#[inline]
pub fn yaw_rate_hfb(phi_c: f64, phi_prev: f64, omega_prev: f64, dt: f64) -> f64 {
    2.0 / dt * wrap(phi_c - phi_prev) - omega_prev
}

/// Eq 21 as printed (yaw law `literal`):
/// `ω_c = 2/T·wrap(φ_c(k) − φ_c(k−1)) − ω(k−1)`.
#[inline]
pub fn yaw_rate_literal(phi_c: f64, phi_c_prev: f64, omega_prev: f64, dt: f64) -> f64 {
    2.0 / dt * wrap(phi_c - phi_c_prev) - omega_prev
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The proportional loop `k·wrap(φ_cmd − φ)` fed the feed-forward heading turns at ω_c.
    #[test]
    fn feedforward_heading_gives_the_yaw_rate_through_a_p_loop() {
        for &k in &[0.5, 1.0, 2.0] {
            for &phi in &[-3.1, -1.0, 0.0, 0.7, 3.1] {
                for &w in &[-0.66, -0.1, 0.0, 0.2, 0.66] {
                    let h = feedforward_heading(phi, w, k);
                    assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&h));
                    let turned = k * wrap(h - phi);
                    assert!(
                        (turned - w).abs() < 1e-12,
                        "k {k} phi {phi} w {w}: {turned}"
                    );
                }
            }
        }
        assert_eq!(feedforward_heading(0.3, f64::NAN, 1.0), 0.3);
        assert_eq!(feedforward_heading(0.3, 0.2, 0.0), 0.3);
        assert_eq!(feedforward_heading(0.3, f64::INFINITY, 1.0), 0.3);
    }
}
