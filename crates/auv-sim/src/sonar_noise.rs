//! A sonar that is wrong the ways a real one is: range noise, missed pings and false contacts,
//! over the sonar of section V. Seeded, so a noisy run repeats sweep for sweep.
//!
//! Per sweep, from the true position:
//! - **Missed pings:** each obstacle the sonar of section V senses is missed with probability
//!   `miss_prob`, independently.
//! - **Range noise:** each contact returned is moved along its line of sight by `N(0, σ_r)`
//!   (`range_sigma`): nearer or farther, its bearing right.
//! - **False contacts:** a Poisson number of them, `false_rate` a second on average, each a
//!   circle of `false_radius` whose boundary lies uniformly between 0.5 m and the range, on a
//!   uniform bearing (the sonar looks all round).

use dcf::sensor::Occlusion;
use dcf::{Circle, Obstacle, Vec2};

use crate::disturbance::Rng;
use crate::sonar::Sonar;

/// The nearest a false contact's boundary comes to the vehicle \[m\].
pub const FALSE_CONTACT_MIN_RANGE: f64 = 0.5;

/// The radius of a false contact when `false_radius` is 0 \[m\].
pub const DEFAULT_FALSE_RADIUS: f64 = 0.5;

/// More false contacts than this in one sweep are not drawn (a bound on the sweep's work).
pub const MAX_FALSE_PER_SWEEP: usize = 16;

/// What the sonar gets wrong; all zero: the sonar of section V.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SonarNoise {
    /// Range noise along each contact's line of sight, standard deviation \[m\].
    pub range_sigma: f64,
    /// The probability that a sweep misses an obstacle it would have sensed, in \[0, 1\].
    pub miss_prob: f64,
    /// False contacts per second, on average (Poisson; a sweep of period T has
    /// `false_rate·T` on average, so the rate does not depend on how often the sonar sweeps).
    pub false_rate: f64,
    /// A false contact's radius \[m\] (0: [`DEFAULT_FALSE_RADIUS`]).
    pub false_radius: f64,
}

impl SonarNoise {
    /// Whether the sonar gets anything wrong.
    pub fn is_active(&self) -> bool {
        self.range_sigma > 0.0 || self.miss_prob > 0.0 || self.false_rate > 0.0
    }

    fn false_radius(&self) -> f64 {
        if self.false_radius > 0.0 {
            self.false_radius
        } else {
            DEFAULT_FALSE_RADIUS
        }
    }
}

/// Where a contact came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ContactSource {
    /// The obstacle of this index (scenario order).
    Obstacle(usize),
    /// The n-th false contact of this sonar's life.
    False(u64),
}

/// One contact of a sweep: the obstacle as the sonar reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct SonarContact {
    pub source: ContactSource,
    pub obstacle: Obstacle,
    /// The depth of its top \[m\], when the top is within the sonar's vertical beam; None:
    /// the obstacle rises out of the beam (or spans the column), so it is full height as far
    /// as the sonar can tell.
    pub top: Option<f64>,
}

/// Where the sonar is in the water column: the vehicle's depth, the beam's half-angle and its
/// tilt below the horizontal (an obstacle-avoidance sonar is often tilted down a little to see
/// the bottom ahead), and each obstacle's top depth (None: it spans the column).
#[derive(Debug, Clone, Copy)]
pub struct BeamView<'a> {
    pub depth: f64,
    /// \[rad\], in (0, π/2).
    pub half_angle: f64,
    /// \[rad\], positive down; `tilt + half_angle` below π/2.
    pub tilt: f64,
    /// One per obstacle, in the obstacles' order.
    pub tops: &'a [Option<f64>],
}

impl BeamView<'_> {
    /// The depths the beam covers at horizontal distance `d` \[m\]: from its upper edge to
    /// its lower edge.
    #[inline]
    pub fn covers(&self, d: f64) -> (f64, f64) {
        let d = d.max(0.0);
        (
            self.depth + d * (self.tilt - self.half_angle).tan(),
            self.depth + d * (self.tilt + self.half_angle).tan(),
        )
    }

    /// The beam reaches obstacle `i` at distance `d`: its top is no deeper than the beam's
    /// lower edge there (it stands on the seabed, below the beam).
    #[inline]
    pub fn sees(&self, i: usize, d: f64) -> bool {
        match self.tops.get(i).copied().flatten() {
            None => true,
            Some(t) => t <= self.covers(d).1,
        }
    }

    /// Obstacle `i` stands at the vehicle's depth (it can hide what is behind it).
    #[inline]
    pub fn blocks(&self, i: usize) -> bool {
        self.tops
            .get(i)
            .copied()
            .flatten()
            .is_none_or(|t| t <= self.depth)
    }

    /// The top the sonar reports: the true one where it is within the beam at distance `d`.
    #[inline]
    pub fn reported_top(&self, i: usize, d: f64) -> Option<f64> {
        self.tops
            .get(i)
            .copied()
            .flatten()
            .filter(|t| *t >= self.covers(d).0)
    }
}

/// The sonar of section V with [`SonarNoise`].
#[derive(Debug, Clone)]
pub struct NoisySonar {
    sonar: Sonar,
    noise: SonarNoise,
    rng: Rng,
    false_count: u64,
    contacts: Vec<SonarContact>,
}

impl NoisySonar {
    /// `stream` tells vehicles of one run apart (the same seed, other draws).
    pub fn new(
        range: f64,
        occlusion: Occlusion,
        noise: SonarNoise,
        seed: u64,
        stream: u64,
    ) -> Self {
        // Its own stream, apart from the current's and the navigation's: turning the sonar's
        // noise on leaves the water's draws as they were.
        let rng =
            Rng::new(seed ^ 0x5EA5_0FA1_5E5E_0A11 ^ stream.wrapping_mul(0x9E6C_63D0_676A_9A99));
        NoisySonar {
            sonar: Sonar::new(range, occlusion),
            noise,
            rng,
            false_count: 0,
            contacts: Vec::new(),
        }
    }

    pub fn noise(&self) -> &SonarNoise {
        &self.noise
    }

    /// One sweep from the true position `x`, `period` seconds after the last: the contacts as
    /// the sonar reports them. Every obstacle spans the water column.
    pub fn sweep(&mut self, x: Vec2, obstacles: &[Obstacle], period: f64) -> &[SonarContact] {
        self.sweep_in(x, obstacles, None, period)
    }

    /// [`NoisySonar::sweep`] in the water column: an obstacle is sensed only when part of it
    /// is within the vertical beam at the vehicle's depth, only obstacles at that depth hide
    /// others, and a contact carries its top when the beam sees it. Without a `view` every
    /// obstacle spans the column.
    pub fn sweep_in(
        &mut self,
        x: Vec2,
        obstacles: &[Obstacle],
        view: Option<BeamView>,
        period: f64,
    ) -> &[SonarContact] {
        self.contacts.clear();
        let range = self.sonar_range();
        let sensed = match view {
            None => self.sonar.sense(x, obstacles),
            Some(v) => self
                .sonar
                .sense_where(x, obstacles, |i, d| v.sees(i, d), |i| v.blocks(i)),
        };
        for &i in sensed {
            if self.noise.miss_prob > 0.0 && self.rng.uniform(0.0, 1.0) < self.noise.miss_prob {
                continue;
            }
            let o = &obstacles[i];
            let obstacle = if self.noise.range_sigma > 0.0 {
                let line = o.location() - x;
                let n = line.norm();
                let along = if n > 1e-9 {
                    line / n
                } else {
                    Vec2::new(1.0, 0.0)
                };
                o.translated(along * (self.rng.normal() * self.noise.range_sigma))
            } else {
                o.clone()
            };
            let top = view.and_then(|v| v.reported_top(i, o.signed_distance(x)));
            self.contacts.push(SonarContact {
                source: ContactSource::Obstacle(i),
                obstacle,
                top,
            });
        }
        if self.noise.false_rate > 0.0 {
            let k = self.poisson(self.noise.false_rate * period.max(0.0));
            let r = self.noise.false_radius();
            for _ in 0..k {
                let d = self
                    .rng
                    .uniform(FALSE_CONTACT_MIN_RANGE, range.max(FALSE_CONTACT_MIN_RANGE));
                let b = self.rng.uniform(0.0, std::f64::consts::TAU);
                let center = x + Vec2::new(b.cos(), b.sin()) * (d + r);
                let Ok(c) = Circle::new(center, r) else {
                    continue;
                };
                self.contacts.push(SonarContact {
                    source: ContactSource::False(self.false_count),
                    obstacle: Obstacle::Circle(c),
                    top: None,
                });
                self.false_count += 1;
            }
        }
        &self.contacts
    }

    /// The last sweep's contacts.
    pub fn last(&self) -> &[SonarContact] {
        &self.contacts
    }

    fn sonar_range(&self) -> f64 {
        self.sonar.range()
    }

    /// A Poisson draw of mean `lambda` (Knuth's product of uniforms), at most
    /// [`MAX_FALSE_PER_SWEEP`].
    fn poisson(&mut self, lambda: f64) -> usize {
        let limit = (-lambda).exp();
        let mut k = 0;
        let mut p = self.rng.uniform(0.0, 1.0);
        while p > limit && k < MAX_FALSE_PER_SWEEP {
            k += 1;
            p *= self.rng.uniform(0.0, 1.0);
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field() -> Vec<Obstacle> {
        // four circles round the origin, 5 m off, none hiding another
        [(5.0, 0.0), (0.0, 5.0), (-5.0, 0.0), (0.0, -5.0)]
            .iter()
            .map(|&(x, y)| Obstacle::Circle(Circle::new(Vec2::new(x, y), 1.0).unwrap()))
            .collect()
    }

    #[test]
    fn without_noise_it_is_the_sonar_of_section_v() {
        let obs = field();
        let mut s = NoisySonar::new(10.0, Occlusion::Cover, SonarNoise::default(), 1, 0);
        let c = s.sweep(Vec2::zeros(), &obs, 1.0);
        assert_eq!(c.len(), 4);
        for (k, c) in c.iter().enumerate() {
            assert_eq!(c.source, ContactSource::Obstacle(k));
            assert_eq!(c.obstacle, obs[k]);
        }
        assert!(!SonarNoise::default().is_active());
    }

    #[test]
    fn range_noise_moves_a_contact_along_its_line_of_sight() {
        let obs = field();
        let noise = SonarNoise {
            range_sigma: 0.3,
            ..Default::default()
        };
        let mut s = NoisySonar::new(10.0, Occlusion::Cover, noise, 2, 0);
        let (mut along, mut across) = (Vec::new(), Vec::new());
        for _ in 0..20_000 {
            let c = &s.sweep(Vec2::zeros(), &obs, 1.0)[0];
            let p = c.obstacle.location();
            along.push(p.x - 5.0);
            across.push(p.y);
            assert_eq!(c.obstacle.bounding_radius(), 1.0);
        }
        let n = along.len() as f64;
        let m = along.iter().sum::<f64>() / n;
        let sd = (along.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / n).sqrt();
        assert!(m.abs() < 0.01 && (sd - 0.3).abs() < 0.01, "{m} {sd}");
        assert!(across.iter().all(|&y| y.abs() < 1e-12));
    }

    #[test]
    fn missed_pings_drop_contacts_at_their_rate() {
        let obs = field();
        let noise = SonarNoise {
            miss_prob: 0.25,
            ..Default::default()
        };
        let mut s = NoisySonar::new(10.0, Occlusion::Cover, noise, 3, 0);
        let sweeps = 10_000;
        let seen: usize = (0..sweeps)
            .map(|_| s.sweep(Vec2::zeros(), &obs, 1.0).len())
            .sum();
        let rate = seen as f64 / (4 * sweeps) as f64;
        assert!((rate - 0.75).abs() < 0.01, "{rate}");
    }

    #[test]
    fn false_contacts_come_at_their_rate_within_range_and_are_new_each_time() {
        let noise = SonarNoise {
            false_rate: 0.5,
            false_radius: 0.4,
            ..Default::default()
        };
        let mut s = NoisySonar::new(10.0, Occlusion::Cover, noise, 4, 0);
        let x = Vec2::new(3.0, -2.0);
        let sweeps = 20_000;
        let mut total = 0;
        let mut last_id = None;
        for _ in 0..sweeps {
            for c in s.sweep(x, &[], 1.0) {
                total += 1;
                let ContactSource::False(id) = c.source else {
                    panic!("{c:?}")
                };
                assert!(last_id.is_none_or(|l| id > l), "ids grow");
                last_id = Some(id);
                let d = c.obstacle.signed_distance(x);
                assert!(
                    (FALSE_CONTACT_MIN_RANGE - 1e-9..=10.0 + 1e-9).contains(&d),
                    "{d}"
                );
                assert!((c.obstacle.bounding_radius() - 0.4).abs() < 1e-12);
            }
        }
        let rate = total as f64 / sweeps as f64;
        assert!((rate - 0.5).abs() < 0.02, "{rate}");
    }

    #[test]
    fn seeded_and_apart_per_stream() {
        let obs = field();
        let noise = SonarNoise {
            range_sigma: 0.2,
            miss_prob: 0.1,
            false_rate: 0.3,
            false_radius: 0.0,
        };
        let run = |seed, stream| {
            let mut s = NoisySonar::new(10.0, Occlusion::Cover, noise, seed, stream);
            (0..50)
                .map(|_| s.sweep(Vec2::zeros(), &obs, 1.0).to_vec())
                .collect::<Vec<_>>()
        };
        assert_eq!(run(5, 0), run(5, 0));
        assert_ne!(run(5, 0), run(5, 1));
        assert_ne!(run(5, 0), run(6, 0));
    }

    #[test]
    fn in_the_water_column_the_beam_sees_what_reaches_it_and_reports_the_tops_it_sees() {
        let c = |x: f64, y: f64| Obstacle::Circle(Circle::new(Vec2::new(x, y), 1.0).unwrap());
        // east: a low rock at 6 m, 4 m off its boundary; north: a tall rock behind a low one;
        // west: one that rises above the beam
        let obs = [c(5.0, 0.0), c(0.0, 4.0), c(0.0, 8.0), c(-5.0, 0.0)];
        let tops = [Some(6.0), Some(9.0), None, Some(0.5)];
        let half = 10f64.to_radians();
        let mut s = NoisySonar::new(10.0, Occlusion::Cover, SonarNoise::default(), 1, 0);
        let view = |depth| BeamView {
            depth,
            half_angle: half,
            tilt: 0.0,
            tops: &tops,
        };
        // at 2 m the beam's lower edge 4 m away is 2.7 m deep: the low rock is not seen; the
        // tall one behind the low northern rock is, which does not hide it
        let got: Vec<_> = s
            .sweep_in(Vec2::zeros(), &obs, Some(view(2.0)), 1.0)
            .iter()
            .map(|c| (c.source, c.top))
            .collect();
        assert_eq!(
            got,
            vec![
                (ContactSource::Obstacle(2), None),
                (ContactSource::Obstacle(3), None)
            ],
            "the western rock rises above the beam: no top reported"
        );
        // at 5.5 m the low eastern rock's top is inside the beam and reported
        let got: Vec<_> = s
            .sweep_in(Vec2::zeros(), &obs, Some(view(5.5)), 1.0)
            .iter()
            .map(|c| (c.source, c.top))
            .collect();
        assert!(
            got.contains(&(ContactSource::Obstacle(0), Some(6.0))),
            "{got:?}"
        );
        // without a view it is the 2D sonar
        assert_eq!(s.sweep_in(Vec2::zeros(), &obs, None, 1.0).len(), 3);
        // tilted down 10 degrees the beam's lower edge 4 m away is at 2 + 4 tan 20: the low
        // rock east of a vehicle at 4.8 m is seen (untilted its edge would be at 5.5 m)
        let tilted = BeamView {
            depth: 4.8,
            half_angle: half,
            tilt: 10f64.to_radians(),
            tops: &tops,
        };
        assert!(tilted.sees(0, 4.0) && !view(4.8).sees(0, 4.0));
    }
}
