//! The heading autopilot of a vehicle whose helm commands a heading (the Iver 2's front seat,
//! uSimAUV's `heading_control`): a proportional loop from the heading error to the yaw-rate
//! command of the yaw lag.

use dcf::frames::wrap;

/// The yaw-rate command \[rad/s\] that turns heading φ toward `heading_cmd` (both in the
/// paper's frame, radians counter-clockwise from east): `gain · wrap(φ_c − φ)`, the error
/// wrapped to ±π so the vehicle turns the short way, clamped to `±w_max`. The yaw lag it feeds
/// adds its own rate limit (the maximum yaw acceleration). A non-finite error gives 0.
///
/// `gain` is in 1/s: with 1, an error of 10° asks for 10°/s.
pub fn heading_control(gain: f64, heading_cmd: f64, heading: f64, w_max: f64) -> f64 {
    let w = gain * wrap(heading_cmd - heading);
    if w.is_finite() {
        w.clamp(-w_max, w_max)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn proportional_short_way_and_clamped() {
        let w_max = 38f64.to_radians();
        // 10° to the left at gain 1: 10°/s counter-clockwise.
        let w = heading_control(1.0, 0.1745, 0.0, w_max);
        assert!((w - 0.1745).abs() < 1e-12);
        // Across ±π: from 170° to -170° is 20° to the left, not 340° to the right.
        let w = heading_control(1.0, -170f64.to_radians(), 170f64.to_radians(), w_max);
        assert!((w - 20f64.to_radians()).abs() < 1e-9, "{w}");
        // Headings that accumulated turns are the same headings.
        let w = heading_control(1.0, 4.0 * PI + 0.1, 0.0, w_max);
        assert!((w - 0.1).abs() < 1e-9);
        // A large error asks for no more than the limit.
        assert_eq!(heading_control(5.0, PI / 2.0, 0.0, w_max), w_max);
        assert_eq!(heading_control(5.0, -PI / 2.0, 0.0, w_max), -w_max);
        assert_eq!(heading_control(1.0, f64::NAN, 0.0, w_max), 0.0);
    }
}
