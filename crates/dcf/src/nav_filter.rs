//! A navigation filter for the robust law: the navigated position, dead-reckoned between samples
//! and corrected toward each fix by a fraction `K` (an α filter).
//!
//! Between samples the vehicle moves by `(v·h(φ) + ĉ)·T`: its velocity through the water (the
//! mean of the two samples') and the estimated current (crate::current). The estimate is
//!
//! `x̂(k) = p + K·(x(k) − p)`, with the prediction `p = x̂(k−1) + (v·h(φ) + ĉ)·T`,
//!
//! which passes the vehicle's own motion without lag and divides white position noise of σ to
//! `σ·√(K / (2 − K))` (0.08 m at σ = 0.3 m, K = 0.1). The robust law's rays start at the
//! vehicle: a position that jumps by σ every sample moves every ray with it, and the admissible
//! heading (the side of an obstacle) flips from sample to sample. The same fix again (a
//! navigation slower than the guidance's sample rate) is not news: the filter only predicts,
//! for at most [`MAX_REPEATS`] samples in a row.
//! `T` is the time since the previous sample, as measured, not as the tick rate promises: a
//! late tick predicted as a regular one would leave the estimate behind the vehicle. A fix
//! farther than [`RESET_JUMP`] from the prediction is a navigation reset (a GPS fix after a
//! dive, a new origin), and a fix after a gap longer than [`MAX_GAP`] finds the prediction
//! stale (the bus or the navigation was away): the filter takes either as it is. `K = 1`
//! passes the fixes through. Pure and allocation-free.
//!
//! How far the estimate may be from the truth: for white fix noise the innovation
//! `ν = x(k) − p` has a variance per axis of `σ² + σ_x̂²` = `2σ² / (2 − K)`, so the estimate's
//! own error is `σ_x̂ = √(K·E[ν²]/2)` ([`NavFilter::position_sigma`], the mean square of the
//! innovations smoothed over [`SIGMA_TIME`]). With `K = 1` that is σ itself. The robust law keeps
//! its margin that much farther (crate::robust::step's `uncertainty`), so that the margin holds
//! for the vehicle, not only for where it is believed to be.

use crate::Vec2;
use crate::frames::heading_vector;

/// A fix farther than this from the prediction is taken as it is \[m\].
pub const RESET_JUMP: f64 = 5.0;

/// Samples the same fix may repeat before it is news again: a navigation that stopped moving
/// is believed over dead reckoning after this many.
pub const MAX_REPEATS: u32 = 20;

/// A sample longer than this after the previous one takes the fix as it is \[s\].
pub const MAX_GAP: f64 = crate::current::MAX_GAP;

/// The time constant over which the innovations' mean square is smoothed \[s\].
pub const SIGMA_TIME: f64 = 10.0;

/// The filter's memory: the last estimate, none before the first fix.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NavFilter {
    estimate: Option<Vec2>,
    /// The velocity through the water at the previous sample.
    water_velocity: Vec2,
    /// The previous fix: the same fix again (navigation slower than the guidance) is no news.
    last_fix: Option<Vec2>,
    /// How many samples in a row brought `last_fix` again.
    repeats: u32,
    /// The innovations' mean square per axis \[m²\], smoothed over SIGMA_TIME.
    innovation_ms: f64,
    /// The gain of the last correction.
    gain: f64,
}

impl NavFilter {
    /// The estimated position after the fix `position`, for a vehicle on heading φ (`heading`,
    /// rad) at `speed` through the water in the current `current`, `dt` seconds after the
    /// previous sample, with the gain `gain` in (0, 1]. A fix that is not finite leaves the estimate as
    /// predicted.
    pub fn update(
        &mut self,
        position: Vec2,
        heading: f64,
        speed: f64,
        current: Vec2,
        dt: f64,
        gain: f64,
    ) -> Vec2 {
        let fix_ok = position.x.is_finite() && position.y.is_finite();
        let water = heading_vector(heading) * speed;
        let water = if water.x.is_finite() && water.y.is_finite() {
            water
        } else {
            self.water_velocity
        };
        // the interval's motion: the mean of the velocities at its two ends (trapezoidal)
        let motion = (water + self.water_velocity) * 0.5 + current;
        self.water_velocity = water;
        let next = match self.estimate {
            None => position,
            Some(prev) => {
                let dt = if dt > 0.0 { dt } else { 0.0 };
                let predicted = if motion.x.is_finite() && motion.y.is_finite() && dt.is_finite() {
                    prev + motion * dt
                } else {
                    prev
                };
                let repeated = self.last_fix == Some(position);
                self.repeats = if repeated { self.repeats + 1 } else { 0 };
                let stale = !(dt <= MAX_GAP);
                if !fix_ok || (repeated && self.repeats <= MAX_REPEATS && !stale) {
                    predicted
                } else {
                    let nu = position - predicted;
                    let jump = nu.norm() > RESET_JUMP;
                    if !stale && !jump {
                        let w = dt / (SIGMA_TIME + dt);
                        self.innovation_ms += w * (0.5 * nu.norm_squared() - self.innovation_ms);
                        self.gain = gain.min(1.0);
                    }
                    if stale || jump || gain >= 1.0 {
                        position
                    } else {
                        predicted + nu * gain
                    }
                }
            }
        };
        if fix_ok {
            self.last_fix = Some(position);
        }
        if next.x.is_finite() && next.y.is_finite() {
            self.estimate = Some(next);
        }
        self.estimate.unwrap_or(position)
    }

    /// How far the estimate may be from the true position, one standard deviation per axis
    /// \[m\]: `√(K·E[ν²]/2)` (0 before two fixes).
    pub fn position_sigma(&self) -> f64 {
        let s2 = self.gain * self.innovation_ms / 2.0;
        if s2 > 0.0 && s2.is_finite() {
            s2.sqrt()
        } else {
            0.0
        }
    }

    /// Forgets the estimate: the next fix is taken as it is.
    pub fn reset(&mut self) {
        *self = NavFilter::default();
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A standard normal draw (Box-Muller on a 64-bit LCG): enough for a test of a noise figure.
    pub(crate) fn normal(state: &mut u64) -> f64 {
        let mut u = || {
            *state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }

    #[test]
    fn follows_the_motion_without_lag() {
        // steady motion at 1.5 m/s north-east in a 0.2 m/s current east, exact fixes
        let (phi, v, c, dt) = (0.8, 1.5, Vec2::new(0.2, 0.0), 0.1);
        let mut f = NavFilter::default();
        let mut x = Vec2::new(3.0, -2.0);
        for _ in 0..200 {
            let e = f.update(x, phi, v, c, dt, 0.1);
            assert!((e - x).norm() < 1e-9, "{e} against {x}");
            x += (heading_vector(phi) * v + c) * dt;
        }
    }

    #[test]
    fn divides_white_noise_as_the_formula_says() {
        let (phi, v, dt, k, sigma) = (0.3, 1.0, 0.1, 0.1, 0.3);
        let mut f = NavFilter::default();
        let mut s = 7u64;
        let mut x = Vec2::zeros();
        let (mut sum2, mut n) = (0.0, 0);
        for i in 0..20_000 {
            let fix = x + Vec2::new(normal(&mut s), normal(&mut s)) * sigma;
            let e = f.update(fix, phi, v, Vec2::zeros(), dt, k);
            if i > 200 {
                sum2 += (e - x).norm_squared() / 2.0;
                n += 1;
            }
            x += heading_vector(phi) * v * dt;
        }
        let measured = (sum2 / n as f64).sqrt();
        let expected = sigma * (k / (2.0 - k)).sqrt();
        assert!(
            (measured / expected - 1.0).abs() < 0.05,
            "{measured} against {expected}"
        );
        // and the filter knows it from its innovations
        let told = f.position_sigma();
        assert!(
            (told / measured - 1.0).abs() < 0.15,
            "{told} against {measured}"
        );
    }

    #[test]
    fn exact_fixes_leave_no_uncertainty() {
        let mut f = NavFilter::default();
        let mut x = Vec2::new(1.0, 2.0);
        for _ in 0..300 {
            f.update(x, 0.3, 1.2, Vec2::zeros(), 0.1, 0.1);
            x += heading_vector(0.3) * 1.2 * 0.1;
        }
        assert!(f.position_sigma() < 1e-9, "{}", f.position_sigma());
    }

    /// Ticks 0.05 to 0.2 s apart: predicted over each interval's own length, the estimate
    /// keeps up with the vehicle; predicted over the nominal 0.1 s, it falls behind. After a
    /// gap of 3 s the fix is taken as it is.
    #[test]
    fn irregular_ticks_are_predicted_over_their_own_length() {
        let (phi, v, c) = (1.1, 1.5, Vec2::new(0.1, -0.2));
        let (mut f, mut nominal) = (NavFilter::default(), NavFilter::default());
        let mut x = Vec2::new(4.0, -3.0);
        let (mut dt, mut seed) = (0.1, 99u64);
        let mut lag = 0.0_f64;
        for k in 0..300 {
            let e = f.update(x, phi, v, c, dt, 0.1);
            assert!((e - x).norm() < 1e-9, "sample {k}: {e} against {x}");
            lag = lag.max((nominal.update(x, phi, v, c, 0.1, 0.1) - x).norm());
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            dt = 0.05 + 0.15 * ((seed >> 11) as f64 / (1u64 << 53) as f64);
            x += (heading_vector(phi) * v + c) * dt;
        }
        assert!(lag > 0.3, "nominal ticks lag {lag} m");
        // a 3 s gap, and a fix 1 m off the prediction: taken as it is
        let fix = x + (heading_vector(phi) * v + c) * 3.0 + Vec2::new(1.0, 0.0);
        assert_eq!(f.update(fix, phi, v, c, 3.0, 0.1), fix);
    }

    #[test]
    fn a_repeated_fix_is_not_news() {
        // the navigation updates at half the guidance's rate: every fix comes twice
        let (phi, v, dt) = (0.0, 1.0, 0.1);
        let mut f = NavFilter::default();
        let mut x = Vec2::zeros();
        let mut fix = x;
        for k in 0..100 {
            if k % 2 == 0 {
                fix = x;
            }
            let e = f.update(fix, phi, v, Vec2::zeros(), dt, 0.1);
            assert!((e - x).norm() < 1e-9, "sample {k}: {e} against {x}");
            x += heading_vector(phi) * v * dt;
        }
    }

    #[test]
    fn a_fix_that_stops_moving_is_believed_in_the_end() {
        // the navigation says the vehicle stopped; speed and heading say it goes on at 1 m/s
        let mut f = NavFilter::default();
        let fix = Vec2::new(2.0, 3.0);
        let mut e = f.update(fix, 0.0, 1.0, Vec2::zeros(), 0.1, 0.1);
        for _ in 0..MAX_REPEATS {
            e = f.update(fix, 0.0, 1.0, Vec2::zeros(), 0.1, 0.1);
        }
        assert!((e - fix - Vec2::new(2.0, 0.0)).norm() < 1e-9, "{e}");
        for _ in 0..200 {
            e = f.update(fix, 0.0, 1.0, Vec2::zeros(), 0.1, 0.1);
        }
        // held 0.9 m ahead of the fix: the prediction's 0.1 m per sample against the pull of 10 %
        assert!((e - fix).norm() < 1.0, "{e}");
    }

    #[test]
    fn a_jump_resets_and_bad_fixes_are_predicted_over() {
        let mut f = NavFilter::default();
        let z = Vec2::zeros();
        assert_eq!(
            f.update(Vec2::new(1.0, 1.0), 0.0, 0.0, z, 0.1, 0.1),
            Vec2::new(1.0, 1.0)
        );
        // a fix 10 m away is a reset
        assert_eq!(
            f.update(Vec2::new(11.0, 1.0), 0.0, 0.0, z, 0.1, 0.1),
            Vec2::new(11.0, 1.0)
        );
        // a NaN fix: the prediction (from rest to 1 m/s east: 0.5 m/s on average for 0.1 s)
        let e = f.update(Vec2::new(f64::NAN, 1.0), 0.0, 1.0, z, 0.1, 0.1);
        assert!((e - Vec2::new(11.05, 1.0)).norm() < 1e-12, "{e}");
        // gain 1 passes the fix through
        assert_eq!(
            f.update(Vec2::new(11.5, 1.2), 0.0, 1.0, z, 0.1, 1.0),
            Vec2::new(11.5, 1.2)
        );
        f.reset();
        assert_eq!(f.update(Vec2::new(0.0, 0.0), 0.0, 1.0, z, 0.1, 0.1), z);
    }
}
