//! The ranging sensor of section V: finite range (to the boundary) and
//! occlusion ("an agent approaching an obstacle isn't able to sense through it").

use crate::Vec2;
use crate::features::Obstacle;
use crate::frames::{bearing, wrap};

/// Which candidates a nearer obstacle hides (CONVENTIONS.md, "Sensor").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Occlusion {
    /// F hidden when a nearer C's angular interval contains F's (default).
    #[default]
    Cover,
    /// F hidden when a nearer C's interval overlaps F's and is wider.
    Wider,
    /// Nothing hidden.
    None,
}

/// The angular interval an obstacle subtends from the vehicle: centre bearing
/// `b`, half-width `h` \[rad\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub b: f64,
    pub h: f64,
}

/// The interval of section V seen from `x`: circle — `b` the centre bearing,
/// `h = asin(R/D)`; polygon — vertex bearings relative to the centroid's
/// bearing `b0`, wrapped, `b = wrap(b0 + (lo+hi)/2)`, `h = (hi − lo)/2`.
/// `None` for a circle when `D ≤ R`, for a polygon when `d < 0` (`d` given).
pub fn interval(obstacle: &Obstacle, x: Vec2, d: f64) -> Option<Interval> {
    match obstacle {
        Obstacle::Circle(c) => {
            let delta = c.center - x;
            let dist = delta.norm();
            if dist <= c.radius {
                return None;
            }
            Some(Interval {
                b: bearing(delta),
                h: (c.radius / dist).asin(),
            })
        }
        Obstacle::Polygon(p) => {
            if d < 0.0 {
                return None;
            }
            let b0 = bearing(p.centroid() - x);
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for v in p.vertices() {
                let rel = wrap(bearing(v - x) - b0);
                lo = lo.min(rel);
                hi = hi.max(rel);
            }
            Some(Interval {
                b: wrap(b0 + (lo + hi) / 2.0),
                h: (hi - lo) / 2.0,
            })
        }
    }
}

/// Whether a nearer candidate C hides a farther F under `rule` (section V). A
/// nearer C without an interval hides everything behind it (tested first).
#[inline]
pub fn hides(rule: Occlusion, c: Option<Interval>, f: Option<Interval>) -> bool {
    match rule {
        Occlusion::None => false,
        _ => match (c, f) {
            (None, _) => true,
            (Some(_), None) => false,
            (Some(c), Some(f)) => {
                let sep = wrap(f.b - c.b).abs();
                match rule {
                    Occlusion::Cover => sep + f.h <= c.h,
                    _ => sep < f.h + c.h && c.h > f.h,
                }
            }
        },
    }
}

/// A sensor with a range \[m\] (to the boundary) and an occlusion rule. Keeps
/// scratch space so that sensing allocates nothing once it has grown.
#[derive(Debug, Clone, Default)]
pub struct Sensor {
    pub range: f64,
    pub occlusion: Occlusion,
    scratch: Vec<(usize, f64, Option<Interval>)>,
}

impl Sensor {
    pub fn new(range: f64, occlusion: Occlusion) -> Self {
        Sensor {
            range,
            occlusion,
            scratch: Vec::new(),
        }
    }

    /// Section V: the indices (ascending, i.e. in scenario order) of the
    /// obstacles sensed from `x`: candidates with `d_i ≤ range`, minus those a
    /// nearer candidate hides. Writes into `out` (cleared first).
    pub fn sense(&mut self, x: Vec2, obstacles: &[Obstacle], out: &mut Vec<usize>) {
        self.sense_where(x, obstacles, out, |_, _| true, |_| true);
    }

    /// [`Sensor::sense`] in the water column: a candidate within range is sensed only where
    /// `visible(i, d_i)` (the sonar's vertical beam reaches it at that distance), and only
    /// candidates that `occludes(i)` (they stand where the beam is, at the vehicle's depth)
    /// hide farther ones. With both always true it is [`Sensor::sense`].
    pub fn sense_where(
        &mut self,
        x: Vec2,
        obstacles: &[Obstacle],
        out: &mut Vec<usize>,
        visible: impl Fn(usize, f64) -> bool,
        occludes: impl Fn(usize) -> bool,
    ) {
        out.clear();
        self.scratch.clear();
        for (i, o) in obstacles.iter().enumerate() {
            let d = o.signed_distance(x);
            if d <= self.range && visible(i, d) {
                let iv = if self.occlusion == Occlusion::None {
                    None
                } else {
                    interval(o, x, d)
                };
                self.scratch.push((i, d, iv));
            }
        }
        for &(i, d_f, iv_f) in &self.scratch {
            let hidden = self.occlusion != Occlusion::None
                && self.scratch.iter().any(|&(c, d_c, iv_c)| {
                    d_c < d_f && occludes(c) && hides(self.occlusion, iv_c, iv_f)
                });
            if !hidden {
                out.push(i);
            }
        }
    }
}
