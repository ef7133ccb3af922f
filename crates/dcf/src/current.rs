//! The water current seen by the vehicle: what the navigated positions moved over the ground
//! beyond what the vehicle's own velocity through the water explains.
//!
//! The paper's eq 19 integrates the measured acceleration into a velocity through the water; a
//! current adds a velocity over the ground that no term of the law knows, and the robust law's
//! rays (which assume the vehicle goes where it points) would lead it sideways onto the
//! obstacles it passes. Over a window of `N` samples, the intervals between them `T_i` long,
//!
//! `ĉ = (x(k) − x(k−N+1)) / ΣT_i − Σ(v·h)_i·T_i / ΣT_i`,
//!
//! each interval's `v·h` the mean of its two ends (the trapezoidal rule: exact for a vehicle
//! that integrates its motion so, and without a bias while it accelerates or turns). Each
//! interval counts for the time it lasted: an app's ticks are `1/AppTick` apart only on
//! average, and a late tick read as a regular one would read the vehicle's own motion as
//! current. A gap longer than [`MAX_GAP`] (the bus or the navigation was away) starts the
//! window again: what the vehicle did meanwhile is not known.
//!
//! The window's estimate is a difference over a long baseline, so that white position noise of
//! σ costs `√2·σ / ΣT_i` (0.07 m/s at σ = 0.3 m, 64 samples of 0.1 s). But consecutive windows
//! share no end: the noise is new at every sample, and the law crabs by `asin(ĉ⊥ / v)`, 2.7° of
//! heading jitter at 1.5 m/s. The estimate is therefore the windows' estimates smoothed over
//! [`SMOOTHING_TIME`] (each sample weighted `T / (τ + T)`, the first ones averaged), which divides that noise by about
//! `√(2τ / T)` (10 at τ = 5 s, T = 0.1 s: 0.007 m/s) and follows a current that changes over
//! minutes, as a tide's does, some seconds late. The first estimate comes once a quarter of the
//! window is held. A slow position drift reads
//! as a current too, which is what the rays need: it is where the navigation says the vehicle is
//! going. Pure and allocation-free.

use crate::Vec2;

/// Samples in the estimator's window.
pub const WINDOW: usize = 64;

/// Samples before the first estimate.
pub const MIN_SAMPLES: usize = WINDOW / 4;

/// A jump of the navigated position larger than this in one sample is a navigation reset (a GPS
/// fix after a dive, a new origin): the window starts again \[m\].
pub const RESET_JUMP: f64 = 5.0;

/// An interval between samples longer than this starts the window again \[s\].
pub const MAX_GAP: f64 = 2.0;

/// The time constant τ over which the windows' estimates are smoothed \[s\].
pub const SMOOTHING_TIME: f64 = 5.0;

/// The current estimator's memory.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentEstimator {
    positions: [Vec2; WINDOW],
    /// The velocity through the water at each sample.
    water: [Vec2; WINDOW],
    /// The length of the interval that ends at each sample (0 for the first one held) \[s\].
    interval: [f64; WINDOW],
    /// The water displacement over that interval, `(v·h)` at its two ends averaged, times its
    /// length \[m\].
    displacement: [Vec2; WINDOW],
    /// Samples held (≤ WINDOW).
    len: usize,
    /// Index of the newest sample.
    newest: usize,
    /// The sums of `interval` and `displacement` over the samples held, kept as samples come
    /// and go (and summed afresh once a window, so that rounding does not pile up).
    interval_sum: f64,
    displacement_sum: Vec2,
    /// The largest current believed \[m/s\]: the estimate is clamped to it.
    max_current: f64,
    /// The windows' estimates smoothed over SMOOTHING_TIME; none until the first estimate.
    smoothed: Option<Vec2>,
    /// The windows' estimates taken into `smoothed`.
    smoothed_n: u32,
}

impl CurrentEstimator {
    /// An empty estimator; estimates are clamped to `max_current` \[m/s\].
    pub fn new(max_current: f64) -> Self {
        CurrentEstimator {
            positions: [Vec2::zeros(); WINDOW],
            water: [Vec2::zeros(); WINDOW],
            interval: [0.0; WINDOW],
            displacement: [Vec2::zeros(); WINDOW],
            len: 0,
            newest: WINDOW - 1,
            interval_sum: 0.0,
            displacement_sum: Vec2::zeros(),
            max_current,
            smoothed: None,
            smoothed_n: 0,
        }
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        self.len = 0;
        self.interval_sum = 0.0;
        self.displacement_sum = Vec2::zeros();
        self.smoothed = None;
    }

    /// Takes the sample's navigated position and velocity through the water (`v·h`), `elapsed`
    /// seconds after the previous sample, and returns the estimate ([`Self::estimate`]). A
    /// sample whose input is not finite, or that is no later than the previous one, is
    /// skipped.
    pub fn update(&mut self, position: Vec2, water_velocity: Vec2, elapsed: f64) -> Vec2 {
        if !(position.iter().all(|v| v.is_finite())
            && water_velocity.iter().all(|v| v.is_finite())
            && elapsed > 0.0
            && elapsed.is_finite())
        {
            return self.estimate();
        }
        if self.len > 0
            && ((position - self.positions[self.newest]).norm() > RESET_JUMP || elapsed > MAX_GAP)
        {
            self.reset();
        }
        let (interval, displacement) = if self.len == 0 {
            (0.0, Vec2::zeros())
        } else {
            let w0 = self.water[self.newest];
            (elapsed, (w0 + water_velocity) * (0.5 * elapsed))
        };
        self.newest = (self.newest + 1) % WINDOW;
        if self.len == WINDOW {
            // the oldest sample leaves the window
            self.interval_sum -= self.interval[self.newest];
            self.displacement_sum -= self.displacement[self.newest];
        }
        self.positions[self.newest] = position;
        self.water[self.newest] = water_velocity;
        self.interval[self.newest] = interval;
        self.displacement[self.newest] = displacement;
        self.len = (self.len + 1).min(WINDOW);
        if self.newest == 0 {
            let oldest = (self.newest + WINDOW + 1 - self.len) % WINDOW;
            let held = (0..self.len).map(|k| (oldest + k) % WINDOW);
            self.interval_sum = held.clone().map(|i| self.interval[i]).sum();
            self.displacement_sum = held.map(|i| self.displacement[i]).sum();
        } else {
            self.interval_sum += interval;
            self.displacement_sum += displacement;
        }
        // the first estimates are averaged (weight 1/n) until the smoothing's own weight is the
        // larger: the shortest windows are the noisiest, and are not held for τ
        self.smoothed = match (self.window_estimate(), self.smoothed) {
            (None, _) => None,
            (Some(w), None) => {
                self.smoothed_n = 1;
                Some(w)
            }
            (Some(w), Some(s)) => {
                self.smoothed_n = self.smoothed_n.saturating_add(1);
                let weight =
                    (interval / (SMOOTHING_TIME + interval)).max(1.0 / self.smoothed_n as f64);
                Some(s + (w - s) * weight)
            }
        };
        self.estimate()
    }

    /// The current estimate \[m/s\]: the windows' estimates smoothed, zero until a quarter of
    /// the window is held.
    pub fn estimate(&self) -> Vec2 {
        self.smoothed.unwrap_or_else(Vec2::zeros)
    }

    /// The estimate over the samples held, `None` until a quarter of the window is (the
    /// baseline, and so the noise, of the first estimates is that of a shorter window).
    fn window_estimate(&self) -> Option<Vec2> {
        let n = self.len;
        if n < MIN_SAMPLES {
            return None;
        }
        let oldest = (self.newest + WINDOW + 1 - n) % WINDOW;
        // the oldest sample's own interval began before the window
        let span = self.interval_sum - self.interval[oldest];
        if !(span > 0.0) {
            return None;
        }
        let over_ground = self.positions[self.newest] - self.positions[oldest];
        let through_water = self.displacement_sum - self.displacement[oldest];
        let c = (over_ground - through_water) / span;
        let m = c.norm();
        if !m.is_finite() {
            None
        } else if m > self.max_current {
            Some(c * (self.max_current / m))
        } else {
            Some(c)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vehicle at 1.5 m/s, turning and speeding up, in a current of (0.1, −0.3), moving as
    /// the simulators integrate (the mean of the velocities at the interval's ends): the
    /// estimate is the current once a quarter of the window is full, zero before, and a
    /// navigation jump starts it again.
    #[test]
    fn finds_a_steady_current_and_restarts_after_a_jump() {
        let dt = 0.1;
        let c = Vec2::new(0.1, -0.3);
        let mut e = CurrentEstimator::new(2.0);
        let mut x = Vec2::new(3.0, 4.0);
        let water = |k: usize| {
            let phi = 0.05 * k as f64; // turning
            Vec2::new(phi.cos(), phi.sin()) * (1.0 + 0.005 * k as f64)
        };
        for k in 0..200 {
            let w = water(k);
            let got = e.update(x, w, dt);
            if k < MIN_SAMPLES - 1 {
                assert_eq!(got, Vec2::zeros(), "sample {k}");
            } else {
                assert!((got - c).norm() < 1e-9, "sample {k}: {got:?}");
            }
            x += ((w + water(k + 1)) * 0.5 + c) * dt;
        }
        // a jump of 10 m: the window starts again
        x += Vec2::new(10.0, 0.0);
        assert_eq!(e.update(x, Vec2::new(1.5, 0.0), dt), Vec2::zeros());
        // non-finite input is skipped
        assert_eq!(
            e.update(Vec2::new(f64::NAN, 0.0), Vec2::zeros(), dt),
            Vec2::zeros()
        );
    }

    /// Ticks that come irregularly (0.05 to 0.2 s apart, as an app's ticks do on a busy
    /// machine): each interval counts for its own length, and the estimate is still the
    /// current. Read as regular 0.1 s ticks, the same samples would make the vehicle's own
    /// motion a current. A gap over `MAX_GAP` starts the window again.
    #[test]
    fn irregular_ticks_count_for_their_own_length() {
        let c = Vec2::new(-0.2, 0.15);
        let mut e = CurrentEstimator::new(2.0);
        let mut regular = CurrentEstimator::new(2.0);
        let mut x = Vec2::new(-7.0, 2.0);
        let water = |t: f64| Vec2::new((0.3 * t).cos(), (0.3 * t).sin()) * 1.4;
        let (mut t, mut dt) = (0.0, 0.1);
        let mut seed = 12345u64;
        let mut naive = Vec2::zeros();
        for k in 0..300 {
            let got = e.update(x, water(t), dt);
            naive = regular.update(x, water(t), 0.1);
            if k >= MIN_SAMPLES {
                assert!((got - c).norm() < 1e-9, "sample {k}: {got:?}");
            }
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            dt = 0.05 + 0.15 * ((seed >> 11) as f64 / (1u64 << 53) as f64);
            x += ((water(t) + water(t + dt)) * 0.5 + c) * dt;
            t += dt;
        }
        assert!((naive - c).norm() > 0.1, "regular reading {naive:?}");
        // a gap of 3 s: the window starts again
        x += (water(t) + c) * 3.0;
        assert_eq!(e.update(x, water(t + 3.0), 3.0), Vec2::zeros());
        assert_eq!(e.estimate(), Vec2::zeros());
    }

    #[test]
    fn the_estimate_is_clamped() {
        let dt = 0.1;
        let mut e = CurrentEstimator::new(0.5);
        let mut x = Vec2::zeros();
        let mut got = Vec2::zeros();
        for _ in 0..WINDOW {
            got = e.update(x, Vec2::zeros(), dt);
            x += Vec2::new(0.0, 3.0) * dt; // 3 m/s over the ground at rest in the water
        }
        assert!((got - Vec2::new(0.0, 0.5)).norm() < 1e-12, "{got:?}");
    }

    /// White position noise of 0.3 m costs a window about √2·0.3/6.3 ≈ 0.067 m/s a component
    /// (0.095 m/s in all), new at every sample; smoothed over τ = 5 s, about an eighth of that
    /// (0.012 m/s here: each fix enters two windows, and the first, short windows are noisier).
    #[test]
    fn position_noise_costs_little() {
        let dt = 0.1;
        let mut e = CurrentEstimator::new(2.0);
        let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
        let mut gauss = || {
            // Box-Muller on SplitMix64
            let mut u = || {
                seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = seed;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
            };
            let (a, b) = (u().max(1e-300), u());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let mut x = Vec2::zeros();
        let mut sq = 0.0;
        let mut n = 0;
        for k in 0..5000 {
            let noisy = x + Vec2::new(gauss(), gauss()) * 0.3;
            let got = e.update(noisy, Vec2::new(1.5, 0.0), dt);
            if k >= WINDOW {
                sq += got.norm_squared();
                n += 1;
            }
            x += Vec2::new(1.5, 0.0) * dt;
        }
        let rms = (sq / n as f64).sqrt();
        assert!(rms > 0.006 && rms < 0.018, "rms {rms}");
    }
}
