//! The water column: obstacles with a top, the depth band a vehicle works in, and the
//! clearance between them in three dimensions. This project's extension: the paper works at
//! "some constant depth or altitude off the bottom, or at the water surface", where every
//! obstacle spans the water column.
//!
//! Depths are metres, positive down (MOOS's `NAV_DEPTH`). A rock rises from the seabed to its
//! top depth; an obstacle without a top spans the whole column, from the seabed to the
//! surface, as every obstacle of the paper does.

use crate::{Obstacle, Vec2};

/// An obstacle in the water column: its horizontal shape (eq 2), standing from the seabed up
/// to `top` \[m, positive down\]; `None`: it reaches the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnObstacle {
    pub shape: Obstacle,
    pub top: Option<f64>,
}

impl ColumnObstacle {
    /// An obstacle that spans the column (the paper's).
    pub fn spanning(shape: Obstacle) -> ColumnObstacle {
        ColumnObstacle { shape, top: None }
    }

    /// Whether it reaches into `band`: its top is no deeper than the band's deepest edge (it
    /// stands on the seabed, which is below the band).
    #[inline]
    pub fn reaches(&self, band: DepthBand) -> bool {
        reaches(self.top, band)
    }

    /// The clearance from a vehicle at `x` and `depth`: the horizontal signed distance to the
    /// shape where the vehicle is as deep as the top or deeper; over the shape the height
    /// above the top; beside it and above the top the distance to the top's rim. Negative
    /// inside.
    pub fn clearance(&self, x: Vec2, depth: f64) -> f64 {
        let h = self.shape.signed_distance(x);
        column_clearance(h, self.top, depth)
    }
}

/// Whether an obstacle whose top is at `top` (None: the surface) reaches into `band`.
#[inline]
pub fn reaches(top: Option<f64>, band: DepthBand) -> bool {
    match top {
        None => true,
        Some(t) => !(t > band.deepest),
    }
}

/// [`ColumnObstacle::clearance`] from the horizontal signed distance `h` to the shape.
#[inline]
pub fn column_clearance(h: f64, top: Option<f64>, depth: f64) -> f64 {
    let Some(top) = top else { return h };
    let above = top - depth; // > 0: the vehicle is shallower than the top
    if !(above > 0.0) {
        h
    } else if h <= 0.0 {
        above
    } else {
        h.hypot(above)
    }
}

/// The depths a vehicle works in \[m, positive down\]: from its depth and the depth it is
/// going to, each widened by a vertical margin. The margin holds in both directions: a rock
/// counts when its top comes within the margin below the deeper of the two, and a vehicle
/// rising toward a shallower target keeps the band of where it is until it gets there. Below
/// the vehicle the margin is at least its minimum altitude ([`DepthBand::for_vehicle`]): a rock
/// passed over must leave that much water under the keel, as the seabed must.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthBand {
    pub shallowest: f64,
    pub deepest: f64,
}

impl DepthBand {
    /// The band about a vehicle at `depth` going to `target`, `margin` wide either way
    /// (a non-finite target is the depth itself; a negative margin is none).
    pub fn around(depth: f64, target: f64, margin: f64) -> DepthBand {
        let target = if target.is_finite() { target } else { depth };
        let m = if margin > 0.0 { margin } else { 0.0 };
        DepthBand {
            shallowest: (depth.min(target) - m).max(0.0),
            deepest: depth.max(target) + m,
        }
    }

    /// The band of a vehicle at `depth` going to `target`: `margin` above, and below the
    /// larger of `margin` and `min_altitude`.
    pub fn for_vehicle(depth: f64, target: f64, margin: f64, min_altitude: f64) -> DepthBand {
        let mut b = DepthBand::around(depth, target, margin);
        let below = margin.max(min_altitude).max(0.0);
        let target = if target.is_finite() { target } else { depth };
        b.deepest = depth.max(target) + below;
        b
    }

    /// The whole column: every obstacle reaches it (the 2D law's view, every rock full
    /// height).
    pub fn whole_column() -> DepthBand {
        DepthBand {
            shallowest: 0.0,
            deepest: f64::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Circle;

    fn rock(top: Option<f64>) -> ColumnObstacle {
        ColumnObstacle {
            shape: Obstacle::Circle(Circle::new(Vec2::new(0.0, 0.0), 2.0).unwrap()),
            top,
        }
    }

    #[test]
    fn a_rock_counts_when_its_top_reaches_the_band() {
        let band = DepthBand::around(5.0, 5.0, 1.0);
        assert_eq!((band.shallowest, band.deepest), (4.0, 6.0));
        assert!(
            rock(None).reaches(band),
            "a full-height obstacle always counts"
        );
        assert!(rock(Some(3.0)).reaches(band), "its top above the vehicle");
        assert!(
            rock(Some(6.0)).reaches(band),
            "its top within the margin below"
        );
        assert!(!rock(Some(6.01)).reaches(band), "passed over");
        // going deeper, the band reaches the target's margin; coming up, it keeps the depth's
        let down = DepthBand::around(5.0, 9.0, 1.0);
        assert!(rock(Some(9.5)).reaches(down));
        let up = DepthBand::around(9.0, 5.0, 1.0);
        assert!(rock(Some(9.5)).reaches(up));
        assert_eq!(DepthBand::around(0.5, 0.0, 1.0).shallowest, 0.0);
        assert!(rock(Some(1e9)).reaches(DepthBand::whole_column()));
        // below the vehicle the band keeps its minimum altitude
        let b = DepthBand::for_vehicle(5.0, 5.0, 1.0, 2.0);
        assert_eq!((b.shallowest, b.deepest), (4.0, 7.0));
        assert!(rock(Some(6.5)).reaches(b));
    }

    #[test]
    fn the_clearance_goes_over_the_top_or_round_the_side() {
        let r = rock(Some(10.0));
        // as deep as the top: the horizontal distance
        assert_eq!(r.clearance(Vec2::new(5.0, 0.0), 10.0), 3.0);
        assert_eq!(r.clearance(Vec2::new(5.0, 0.0), 12.0), 3.0);
        // over it: the height above the top
        assert_eq!(r.clearance(Vec2::new(0.5, 0.0), 7.0), 3.0);
        // beside and above: the distance to the rim
        assert!((r.clearance(Vec2::new(6.0, 0.0), 7.0) - 5.0).abs() < 1e-12);
        // inside, negative; a full-height obstacle is the 2D signed distance
        assert!(r.clearance(Vec2::new(0.5, 0.0), 10.5) < 0.0);
        assert_eq!(rock(None).clearance(Vec2::new(5.0, 0.0), 0.0), 3.0);
    }
}
