//! Real water: a current that moves the vehicle over the ground, and navigation that is not
//! the truth. Seeded, so a disturbed run can be repeated sample for sample.
//!
//! - **Current:** a constant vector plus a slow random variation, a first-order Gauss-Markov
//!   process per axis (`σ` its standard deviation, `τ` its correlation time):
//!   `c⁺ = c·e^(−T/τ) + σ·√(1 − e^(−2T/τ))·n`, `n ~ N(0, 1)`. The vehicle's over-ground motion is
//!   its motion through the water plus the current.
//! - **Navigation:** the position the guidance is told is the truth plus white noise of
//!   `position_sigma` per axis plus a drift that walks `drift_rate` m per √s per axis: dead
//!   reckoning, whose error grows while the vehicle has no GPS. The GPS works only with the
//!   antenna above water: deeper than `gps_depth` the drift walks, and once the vehicle has
//!   been back above it for `gps_fix_time` a fix resets the drift to zero. With `gps_depth`
//!   0 (the default) the vehicle never has a fix and the drift walks all the time. The
//!   heading is the truth plus white noise of `heading_sigma_deg`.
//! - **Sonar:** range noise, missed pings and false contacts, in [`crate::sonar_noise`].

use crate::vehicle::{Vehicle, VehicleState};
use dcf::Vec2;

/// SplitMix64: a tiny, well-mixed, seeded generator.
#[derive(Debug, Clone, PartialEq)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// A standard normal draw (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform(f64::MIN_POSITIVE, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// What the water and the navigation do; all zero: a perfect simulator.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DisturbanceParams {
    /// The current's constant part, x east and y north \[m/s\].
    pub current: Vec2,
    /// The standard deviation of its slow variation, per axis \[m/s\].
    pub current_sigma: f64,
    /// The variation's correlation time \[s\] (0: 60 s).
    pub current_tau: f64,
    /// White noise on the navigated position, per axis \[m\].
    pub position_sigma: f64,
    /// Dead-reckoning drift, per axis \[m/√s\].
    pub drift_rate: f64,
    /// White noise on the navigated heading \[deg\].
    pub heading_sigma_deg: f64,
    /// \[m\]: shallower than this the GPS antenna is above water (0: never, so the drift
    /// always walks).
    pub gps_depth: f64,
    /// \[s\]: how long the vehicle is back at the surface before the GPS gives its fix.
    pub gps_fix_time: f64,
    /// White noise on the measured altitude \[m\] (the altimeter).
    pub altitude_sigma: f64,
    /// What the sonar gets wrong ([`crate::NoisySonar`], drawn from its own stream of `seed`).
    pub sonar: crate::SonarNoise,
    pub seed: u64,
}

impl DisturbanceParams {
    /// Whether the water or the navigation is disturbed (the sonar's noise is
    /// [`crate::SonarNoise::is_active`]).
    pub fn is_active(&self) -> bool {
        self.current != Vec2::zeros()
            || self.current_sigma > 0.0
            || self.position_sigma > 0.0
            || self.drift_rate > 0.0
            || self.heading_sigma_deg > 0.0
            || self.altitude_sigma > 0.0
    }

    fn tau(&self) -> f64 {
        if self.current_tau > 0.0 {
            self.current_tau
        } else {
            60.0
        }
    }
}

/// One vehicle's disturbances as they evolve.
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbance {
    p: DisturbanceParams,
    rng: Rng,
    /// The current's variation now \[m/s\].
    variation: Vec2,
    /// The navigation's drift now \[m\].
    drift: Vec2,
    /// Deeper than `gps_depth`: no GPS.
    submerged: bool,
    /// A fix taken since the vehicle last came up (the drift held at zero).
    fixed: bool,
    /// \[s\] back above `gps_depth` without a fix yet, and \[s\] below it since the last fix.
    surfaced_for: f64,
    submerged_for: f64,
    /// Fixes taken.
    fixes: u64,
}

impl Disturbance {
    /// `stream` tells vehicles of one run apart (the same seed, other draws).
    pub fn new(p: DisturbanceParams, stream: u64) -> Disturbance {
        let mut rng = Rng::new(p.seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let variation = Vec2::new(rng.normal(), rng.normal()) * p.current_sigma;
        // the vehicle starts at the surface: with a fix, unless the GPS never works
        let submerged = !(0.0 < p.gps_depth);
        Disturbance {
            p,
            rng,
            variation,
            drift: Vec2::zeros(),
            submerged,
            fixed: !submerged,
            surfaced_for: 0.0,
            submerged_for: 0.0,
            fixes: 0,
        }
    }

    /// The vehicle is at `depth` \[m\] for the next `dt` seconds: below `gps_depth` the GPS is
    /// lost; above it for `gps_fix_time` a fix resets the drift. True when this call took a
    /// fix (once each time the vehicle comes up).
    pub fn set_depth(&mut self, depth: f64, dt: f64) -> bool {
        let dt = dt.max(0.0);
        if depth < self.p.gps_depth {
            if self.submerged {
                self.submerged = false;
                self.surfaced_for = 0.0;
            }
            self.surfaced_for += dt;
            if !self.fixed && self.surfaced_for >= self.p.gps_fix_time - 1e-9 {
                self.fixed = true;
                self.drift = Vec2::zeros();
                self.submerged_for = 0.0;
                self.fixes += 1;
                return true;
            }
        } else {
            self.submerged = true;
            self.fixed = false;
            self.submerged_for += dt;
        }
        false
    }

    /// What the altimeter reads for the true `altitude`: with its noise, never below 0.
    pub fn altimeter(&mut self, altitude: f64) -> f64 {
        if self.p.altitude_sigma > 0.0 {
            (altitude + self.rng.normal() * self.p.altitude_sigma).max(0.0)
        } else {
            altitude
        }
    }

    /// Whether the GPS holds a fix (the drift is zero and stays so).
    pub fn has_fix(&self) -> bool {
        self.fixed && !self.submerged
    }

    /// The dead-reckoning error now \[m\]: what a fix would take away.
    pub fn drift(&self) -> Vec2 {
        self.drift
    }

    /// \[s\] since the vehicle went below `gps_depth` after its last fix.
    pub fn submerged_for(&self) -> f64 {
        self.submerged_for
    }

    /// Fixes taken so far.
    pub fn fixes(&self) -> u64 {
        self.fixes
    }

    /// The current now \[m/s\].
    pub fn current(&self) -> Vec2 {
        self.p.current + self.variation
    }

    /// Advances the current's variation and the drift by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        if self.p.current_sigma > 0.0 {
            let a = (-dt / self.p.tau()).exp();
            let s = self.p.current_sigma * (1.0 - a * a).sqrt();
            let n = Vec2::new(self.rng.normal(), self.rng.normal());
            self.variation = self.variation * a + n * s;
        }
        if self.p.drift_rate > 0.0 && !self.has_fix() {
            let n = Vec2::new(self.rng.normal(), self.rng.normal());
            self.drift += n * (self.p.drift_rate * dt.sqrt());
        }
    }

    /// One sample of `vehicle` in this water: the current now carries it
    /// ([`Vehicle::step_in_current`]), then the current's variation and the drift advance by the
    /// vehicle's sample time.
    pub fn step(
        &mut self,
        vehicle: &Vehicle,
        s: &VehicleState,
        speed_cmd: f64,
        yaw_rate_cmd: f64,
    ) -> VehicleState {
        let c = self.current();
        self.advance(vehicle.dt);
        vehicle.step_in_current(s, speed_cmd, yaw_rate_cmd, c)
    }

    /// The navigated position and heading (rad) for the true ones.
    pub fn navigate(&mut self, position: Vec2, heading: f64) -> (Vec2, f64) {
        let mut p = position + self.drift;
        if self.p.position_sigma > 0.0 {
            p += Vec2::new(self.rng.normal(), self.rng.normal()) * self.p.position_sigma;
        }
        let mut h = heading;
        if self.p.heading_sigma_deg > 0.0 {
            h += self.rng.normal() * self.p.heading_sigma_deg.to_radians();
        }
        (p, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f64]) -> (f64, f64) {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
        (m, var.sqrt())
    }

    #[test]
    fn normal_draws_have_mean_0_and_deviation_1() {
        let mut r = Rng::new(7);
        let v: Vec<f64> = (0..100_000).map(|_| r.normal()).collect();
        let (m, s) = stats(&v);
        assert!(m.abs() < 0.01 && (s - 1.0).abs() < 0.01, "{m} {s}");
    }

    #[test]
    fn the_current_varies_about_its_mean_with_its_deviation() {
        let p = DisturbanceParams {
            current: Vec2::new(0.2, 0.0),
            current_sigma: 0.05,
            current_tau: 20.0,
            seed: 3,
            ..Default::default()
        };
        let mut d = Disturbance::new(p, 0);
        let mut xs = Vec::new();
        for _ in 0..200_000 {
            d.advance(0.1);
            xs.push(d.current().x);
        }
        let (m, s) = stats(&xs);
        assert!((m - 0.2).abs() < 0.01, "{m}");
        assert!((s - 0.05).abs() < 0.01, "{s}");
        // slow: from one sample to the next it changes by a tenth of its deviation
        // (sigma * sqrt(1 - e^(-2T/tau)) = 0.05 * 0.1)
        let steps: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
        let (_, s_step) = stats(&steps);
        assert!((s_step - 0.005).abs() < 0.0005, "{s_step}");
        // seeded: the same seed, the same current; another stream, another
        let mut a = Disturbance::new(p, 0);
        let mut b = Disturbance::new(p, 0);
        let mut c = Disturbance::new(p, 1);
        for _ in 0..10 {
            a.advance(0.1);
            b.advance(0.1);
            c.advance(0.1);
        }
        assert_eq!(a.current(), b.current());
        assert_ne!(a.current(), c.current());
    }

    #[test]
    fn navigation_noise_and_drift() {
        let p = DisturbanceParams {
            position_sigma: 0.3,
            heading_sigma_deg: 1.0,
            seed: 1,
            ..Default::default()
        };
        let mut d = Disturbance::new(p, 0);
        let (mut ex, mut eh) = (Vec::new(), Vec::new());
        for _ in 0..50_000 {
            let (q, h) = d.navigate(Vec2::new(10.0, 20.0), 1.0);
            ex.push(q.x - 10.0);
            eh.push((h - 1.0).to_degrees());
        }
        let (m, s) = stats(&ex);
        assert!(m.abs() < 0.01 && (s - 0.3).abs() < 0.01, "{m} {s}");
        let (m, s) = stats(&eh);
        assert!(m.abs() < 0.02 && (s - 1.0).abs() < 0.02, "{m} {s}");
        // drift: a random walk, its spread after t seconds drift_rate * sqrt(t)
        let p = DisturbanceParams {
            drift_rate: 0.1,
            seed: 2,
            ..Default::default()
        };
        let ends: Vec<f64> = (0..2000)
            .map(|k| {
                let mut d = Disturbance::new(p, k);
                for _ in 0..1000 {
                    d.advance(0.1);
                }
                d.navigate(Vec2::zeros(), 0.0).0.x
            })
            .collect();
        let (_, s) = stats(&ends);
        assert!((s - 0.1 * 100f64.sqrt()).abs() < 0.08, "{s}");
        assert!(!DisturbanceParams::default().is_active() && p.is_active());
    }

    #[test]
    fn the_drift_walks_under_water_and_a_surface_fix_resets_it() {
        let p = DisturbanceParams {
            drift_rate: 0.1,
            gps_depth: 0.5,
            gps_fix_time: 1.0,
            seed: 4,
            ..Default::default()
        };
        let mut d = Disturbance::new(p, 0);
        // at the surface with a fix: no drift
        for _ in 0..100 {
            assert!(!d.set_depth(0.0, 0.1));
            d.advance(0.1);
        }
        assert_eq!(d.drift(), Vec2::zeros());
        assert!(d.has_fix());
        // ten minutes at 5 m: the drift walks
        for _ in 0..6000 {
            d.set_depth(5.0, 0.1);
            d.advance(0.1);
        }
        assert!(!d.has_fix());
        assert!((d.submerged_for() - 600.0).abs() < 1e-6);
        let down = d.drift();
        assert!(down.norm() > 0.1, "{down:?}");
        // back up: the drift holds until the fix comes, gps_fix_time later
        let mut fixed_at = None;
        for k in 0..30 {
            if d.set_depth(0.2, 0.1) {
                fixed_at = Some(k);
            }
            d.advance(0.1);
        }
        assert_eq!(fixed_at, Some(9), "1 s at the surface, in 0.1 s steps");
        assert_eq!(d.drift(), Vec2::zeros());
        assert_eq!(d.fixes(), 1);
        // gps_depth 0: never a fix, the drift always walks (the model without a depth)
        let mut always = Disturbance::new(
            DisturbanceParams {
                gps_depth: 0.0,
                ..p
            },
            0,
        );
        for _ in 0..100 {
            assert!(!always.set_depth(0.0, 0.1));
            always.advance(0.1);
        }
        assert!(always.drift().norm() > 0.0);
    }
}
