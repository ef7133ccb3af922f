//! The simulated water column: the obstacles with their tops and the seabed, and what they
//! mean for a vehicle at a position and depth: its altitude (what the altimeter reads), its
//! clearance, and whether it has hit something.

use dcf::column::column_clearance;
use dcf::{Obstacle, Vec2};

use crate::seabed::Seabed;

/// What a vehicle hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hit {
    /// The obstacle of this index.
    Obstacle(usize),
    /// The seabed (or a rock's top from above counts as the rock).
    Seabed,
}

/// The obstacles (each with its top depth, None: spanning the column) and the seabed (None:
/// the water's depth is not known, and no altitude is measured).
#[derive(Debug, Clone, Default)]
pub struct Water {
    pub obstacles: Vec<Obstacle>,
    pub tops: Vec<Option<f64>>,
    pub seabed: Option<Seabed>,
}

impl Water {
    /// Obstacles that span the column, and no seabed: the paper's water.
    pub fn surface(obstacles: Vec<Obstacle>) -> Water {
        let tops = vec![None; obstacles.len()];
        Water {
            obstacles,
            tops,
            seabed: None,
        }
    }

    /// Whether anything here has a depth: a seabed, or an obstacle with a top.
    pub fn has_depth(&self) -> bool {
        self.seabed.is_some() || self.tops.iter().any(Option::is_some)
    }

    /// The seabed's depth under `x`, if known.
    #[inline]
    pub fn seabed_at(&self, x: Vec2) -> Option<f64> {
        self.seabed.as_ref().and_then(|s| s.depth_at(x))
    }

    /// What the altimeter reads at `x` and `depth`: the height above whatever is right below,
    /// the seabed or the top of a rock under the vehicle; None where the seabed is not known
    /// and no rock is below.
    pub fn altitude(&self, x: Vec2, depth: f64) -> Option<f64> {
        let mut below = self.seabed_at(x);
        for (o, t) in self.obstacles.iter().zip(&self.tops) {
            if let Some(t) = *t
                && t >= depth
                && o.distance_lower_bound(x) <= 0.0
                && o.signed_distance(x) <= 0.0
            {
                below = Some(below.map_or(t, |b| b.min(t)));
            }
        }
        below.map(|b| b - depth)
    }

    /// The least clearance to an obstacle \[m\] ([`dcf::ColumnObstacle::clearance`]): negative
    /// inside one; infinite without obstacles. The seabed is apart: [`Water::altitude`].
    pub fn clearance(&self, x: Vec2, depth: f64) -> f64 {
        let mut c = f64::INFINITY;
        for (o, t) in self.obstacles.iter().zip(&self.tops) {
            if o.distance_lower_bound(x) < c {
                c = c.min(column_clearance(o.signed_distance(x), *t, depth));
            }
        }
        c
    }

    /// Whether a vehicle at `x` and `depth` is inside obstacle `i` (inside its shape and as
    /// deep as its top, or deeper).
    #[inline]
    pub fn hit_obstacle(&self, i: usize, x: Vec2, depth: f64) -> bool {
        column_clearance(self.obstacles[i].signed_distance(x), self.tops[i], depth) < 0.0
    }

    /// What a vehicle at `x` and `depth` is inside of: an obstacle (inside its shape and as
    /// deep as its top, or deeper), else the seabed (as deep as the seabed, or deeper).
    pub fn hit(&self, x: Vec2, depth: f64) -> Option<Hit> {
        for (i, (o, t)) in self.obstacles.iter().zip(&self.tops).enumerate() {
            if column_clearance(o.signed_distance(x), *t, depth) < 0.0 {
                return Some(Hit::Obstacle(i));
            }
        }
        match self.seabed_at(x) {
            Some(s) if depth >= s => Some(Hit::Seabed),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcf::Circle;

    fn water() -> Water {
        Water {
            obstacles: vec![
                Obstacle::Circle(Circle::new(Vec2::new(10.0, 0.0), 2.0).unwrap()),
                Obstacle::Circle(Circle::new(Vec2::new(30.0, 0.0), 2.0).unwrap()),
            ],
            tops: vec![Some(12.0), None],
            seabed: Some(Seabed::Flat(20.0)),
        }
    }

    #[test]
    fn the_altimeter_sees_the_rock_below_and_the_seabed_elsewhere() {
        let w = water();
        assert_eq!(w.altitude(Vec2::new(0.0, 0.0), 5.0), Some(15.0));
        assert_eq!(w.altitude(Vec2::new(10.0, 1.0), 5.0), Some(7.0));
        assert!(w.has_depth());
        assert_eq!(Water::surface(vec![]).altitude(Vec2::zeros(), 0.0), None);
    }

    #[test]
    fn over_a_low_rock_is_clear_and_into_it_is_a_hit() {
        let w = water();
        assert_eq!(w.hit(Vec2::new(10.0, 0.0), 11.0), None, "over the top");
        assert_eq!(w.hit(Vec2::new(10.0, 0.0), 12.5), Some(Hit::Obstacle(0)));
        assert_eq!(w.hit(Vec2::new(30.5, 0.0), 0.0), Some(Hit::Obstacle(1)));
        assert_eq!(w.hit(Vec2::new(0.0, 0.0), 20.0), Some(Hit::Seabed));
        assert!((w.clearance(Vec2::new(10.0, 0.0), 9.0) - 3.0).abs() < 1e-12);
        assert!((w.clearance(Vec2::new(20.0, 0.0), 15.0) - 8.0).abs() < 1e-12);
    }
}
