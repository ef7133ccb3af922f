//! A heading filter for the robust law: the navigated heading, predicted between samples by the
//! measured yaw rate and corrected toward each heading fix by a fraction `K` (a complementary
//! filter, as a gyro-aided compass).
//!
//! `φ̂(k) = p + K·wrap(φ(k) − p)`, with the prediction `p = φ̂(k−1) + ω̄·T`,
//!
//! where `ω̄` is the mean of the yaw rates measured at the interval's two ends and `T` the time
//! between the samples, as measured. The vehicle's own turning passes without lag (it is in the
//! prediction), and white heading noise of σ is divided to `σ·√(K / (2 − K))` (0.33° at σ = 1°,
//! K = 0.2). The robust law turns toward the admissible heading with `ω = k·e`: a heading that
//! jumps by σ every sample makes the yaw command jump by `k·σ`, and its sign flip on a straight
//! leg. A steady error in the yaw rate (a gyro's bias b) leaves `b·T/K` of heading error.
//! Without a measured yaw rate (it is differenced from the headings), the prediction is the
//! fix itself, and the filter passes it through.
//!
//! As the navigation filter (crate::nav_filter): the same fix again is no news for at most
//! [`MAX_REPEATS`] samples; a fix farther than [`RESET_TURN`] from the prediction (a compass
//! reset) or after a gap longer than [`MAX_GAP`] is taken as it is; `K = 1` passes the fixes
//! through; a fix that is not finite leaves the estimate as predicted. Pure and
//! allocation-free.

use crate::frames::wrap;

/// A fix farther than this from the prediction is taken as it is \[rad\] (30°).
pub const RESET_TURN: f64 = std::f64::consts::FRAC_PI_6;

/// Samples the same fix may repeat before it is news again.
pub const MAX_REPEATS: u32 = crate::nav_filter::MAX_REPEATS;

/// A sample longer than this after the previous one takes the fix as it is \[s\].
pub const MAX_GAP: f64 = crate::current::MAX_GAP;

/// The filter's memory: the last estimate, none before the first fix.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeadingFilter {
    estimate: Option<f64>,
    /// The yaw rate measured at the previous sample.
    yaw_rate: f64,
    last_fix: Option<f64>,
    repeats: u32,
}

impl HeadingFilter {
    /// The estimated heading (rad, on the branch of `heading`) after the fix `heading` with the
    /// measured `yaw_rate` (rad/s), `dt` seconds after the previous sample, with the gain `gain`
    /// in (0, 1].
    pub fn update(&mut self, heading: f64, yaw_rate: f64, dt: f64, gain: f64) -> f64 {
        let fix_ok = heading.is_finite();
        let rate = if yaw_rate.is_finite() {
            yaw_rate
        } else {
            self.yaw_rate
        };
        // the interval's turn: the mean of the rates at its two ends (trapezoidal)
        let turn_rate = 0.5 * (rate + self.yaw_rate);
        self.yaw_rate = rate;
        let next = match self.estimate {
            None => heading,
            Some(prev) => {
                let dt = if dt > 0.0 { dt } else { 0.0 };
                let predicted = if dt.is_finite() {
                    prev + turn_rate * dt
                } else {
                    prev
                };
                let repeated = self.last_fix == Some(heading);
                self.repeats = if repeated { self.repeats + 1 } else { 0 };
                let stale = !(dt <= MAX_GAP);
                if !fix_ok || (repeated && self.repeats <= MAX_REPEATS && !stale) {
                    predicted
                } else {
                    let innovation = wrap(heading - predicted);
                    if stale || innovation.abs() > RESET_TURN || gain >= 1.0 {
                        heading
                    } else {
                        predicted + gain * innovation
                    }
                }
            }
        };
        if fix_ok {
            self.last_fix = Some(heading);
        }
        if next.is_finite() {
            self.estimate = Some(next);
        }
        match self.estimate {
            // on the fix's branch: the law compares it with headings it has unwrapped
            Some(e) if fix_ok => heading + wrap(e - heading),
            Some(e) => e,
            None => heading,
        }
    }

    /// Forgets the estimate: the next fix is taken as it is.
    pub fn reset(&mut self) {
        *self = HeadingFilter::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav_filter::tests::normal;

    #[test]
    fn a_turn_passes_without_lag() {
        // a turn whose rate ramps from 0 to 20 deg/s and back, exact fixes and rates, across
        // the ±π seam
        let mut f = HeadingFilter::default();
        let (mut phi, dt) = (3.0, 0.1);
        for k in 0..400 {
            let w = 20f64.to_radians() * (k as f64 * 0.01 * std::f64::consts::PI).sin().abs();
            let fix = wrap(phi);
            let e = f.update(fix, w, dt, 0.2);
            assert!(wrap(e - fix).abs() < 1e-3, "sample {k}: {e} against {fix}");
            assert!(
                (e - fix).abs() < std::f64::consts::PI,
                "on the fix's branch"
            );
            let w_next =
                20f64.to_radians() * ((k + 1) as f64 * 0.01 * std::f64::consts::PI).sin().abs();
            phi += 0.5 * (w + w_next) * dt;
        }
    }

    #[test]
    fn divides_white_noise_as_the_formula_says() {
        let (w, dt, k, sigma) = (0.1, 0.1, 0.2, 1f64.to_radians());
        let mut f = HeadingFilter::default();
        let mut s = 11u64;
        let mut phi = 0.5;
        let (mut sum2, mut n) = (0.0, 0);
        for i in 0..20_000 {
            let e = f.update(phi + normal(&mut s) * sigma, w, dt, k);
            if i > 200 {
                sum2 += wrap(e - phi).powi(2);
                n += 1;
            }
            phi += w * dt;
        }
        let measured = (sum2 / n as f64).sqrt();
        let expected = sigma * (k / (2.0 - k)).sqrt();
        assert!(
            (measured / expected - 1.0).abs() < 0.05,
            "{measured} against {expected}"
        );
    }

    #[test]
    fn resets_gaps_repeats_and_bad_fixes() {
        let mut f = HeadingFilter::default();
        assert_eq!(f.update(1.0, 0.0, 0.1, 0.2), 1.0);
        // 10 degrees off: pulled a fifth of the way
        let e = f.update(1.0 + 10f64.to_radians(), 0.0, 0.1, 0.2);
        assert!((e - (1.0 + 2f64.to_radians())).abs() < 1e-12, "{e}");
        // 40 degrees off the prediction: a reset
        assert_eq!(f.update(2.0, 0.0, 0.1, 0.2), 2.0);
        // the same fix again while turning at 0.5 rad/s: predicted (the mean rate over the
        // interval, 0.25 rad/s), not pulled back
        let e = f.update(2.0, 0.5, 0.1, 0.2);
        assert!((e - 2.025).abs() < 1e-12, "{e}");
        // NaN: predicted
        let e = f.update(f64::NAN, 0.5, 0.1, 0.2);
        assert!((e - 2.075).abs() < 1e-12, "{e}");
        // after a 3 s gap the fix is taken as it is
        assert_eq!(f.update(2.05, 0.0, 3.0, 0.2), 2.05);
        // gain 1 passes it through
        assert_eq!(f.update(2.1, 0.0, 0.1, 1.0), 2.1);
        f.reset();
        assert_eq!(f.update(-1.0, 0.0, 0.1, 0.2), -1.0);
    }
}
