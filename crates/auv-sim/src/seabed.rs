//! The seabed: the water's depth under a point, in local metres (x east, y north), positive
//! down. A flat bottom, a plane with a slope, or a bathymetry grid read from an ESRI ASCII
//! file ([`crate::asc`]), bilinear between its cells.
//!
//! Off the grid, or where a cell is NODATA, the depth is unknown ([`None`]), never zero: a
//! simulator that met an unknown seabed would otherwise put a vehicle on a beach.

use dcf::Vec2;

/// A grid of water depths: `rows × cols` cells of `cell` metres, row 0 the northernmost, the
/// centre of the south-west cell at `sw_centre`. `NaN` marks a NODATA cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Bathymetry {
    pub cols: usize,
    pub rows: usize,
    pub cell: f64,
    pub sw_centre: Vec2,
    pub depths: Vec<f64>,
}

impl Bathymetry {
    /// The depth of cell (`row` from the north, `col` from the west), NaN for NODATA.
    #[inline]
    pub fn at_cell(&self, row: usize, col: usize) -> f64 {
        self.depths[row * self.cols + col]
    }

    /// The grid's extent: its south-west and north-east corners (the cells' outer edges).
    pub fn extent(&self) -> (Vec2, Vec2) {
        let half = Vec2::new(self.cell / 2.0, self.cell / 2.0);
        let lo = self.sw_centre - half;
        let hi = lo + Vec2::new(self.cols as f64 * self.cell, self.rows as f64 * self.cell);
        (lo, hi)
    }

    /// The depth at `p`: bilinear between the four nearest cell centres (between the outer
    /// centres and the grid's edge, the edge cells' values carry on); None off the grid or
    /// where one of the four cells is NODATA.
    pub fn depth_at(&self, p: Vec2) -> Option<f64> {
        let (lo, hi) = self.extent();
        if !(p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y) {
            return None;
        }
        // fractional column from the west centre, fractional row from the north centre
        let fc = ((p.x - self.sw_centre.x) / self.cell).clamp(0.0, (self.cols - 1) as f64);
        let north = self.sw_centre.y + (self.rows - 1) as f64 * self.cell;
        let fr = ((north - p.y) / self.cell).clamp(0.0, (self.rows - 1) as f64);
        let (c0, r0) = (fc.floor() as usize, fr.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(self.cols - 1), (r0 + 1).min(self.rows - 1));
        let (tc, tr) = (fc - c0 as f64, fr - r0 as f64);
        let (a, b) = (self.at_cell(r0, c0), self.at_cell(r0, c1));
        let (c, d) = (self.at_cell(r1, c0), self.at_cell(r1, c1));
        let z = (a * (1.0 - tc) + b * tc) * (1.0 - tr) + (c * (1.0 - tc) + d * tc) * tr;
        z.is_finite().then_some(z)
    }
}

/// The seabed of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub enum Seabed {
    /// One depth everywhere \[m\] (uSimMarineV22's `default_water_depth`).
    Flat(f64),
    /// `depth + slope·p`: `depth` at the origin, deeper by `slope.x` m per metre east and
    /// `slope.y` per metre north.
    Plane { depth: f64, slope: Vec2 },
    /// A bathymetry grid.
    Grid(Bathymetry),
}

impl Seabed {
    /// The water's depth at `p` \[m, positive down\], None where it is not known.
    #[inline]
    pub fn depth_at(&self, p: Vec2) -> Option<f64> {
        match self {
            Seabed::Flat(d) => Some(*d),
            Seabed::Plane { depth, slope } => Some(depth + slope.dot(&p)),
            Seabed::Grid(g) => g.depth_at(p),
        }
    }

    /// The first of `points` where the seabed is not known (off the grid, NODATA), if any:
    /// a mission whose area leaves the grid is refused at start-up.
    pub fn first_unknown<'a>(&self, points: impl IntoIterator<Item = &'a Vec2>) -> Option<Vec2> {
        points
            .into_iter()
            .copied()
            .find(|p| self.depth_at(*p).is_none())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 × 2 cells of 10 m, the south-west centre at (5, 5): centres x = 5, 15, 25 and
    /// y = 5 (south row), 15 (north row).
    fn grid() -> Bathymetry {
        Bathymetry {
            cols: 3,
            rows: 2,
            cell: 10.0,
            sw_centre: Vec2::new(5.0, 5.0),
            // north row, then south row
            depths: vec![10.0, 20.0, f64::NAN, 30.0, 40.0, 50.0],
        }
    }

    #[test]
    fn bilinear_between_centres_and_unknown_off_the_grid() {
        let g = grid();
        assert_eq!(g.extent(), (Vec2::new(0.0, 0.0), Vec2::new(30.0, 20.0)));
        assert_eq!(g.depth_at(Vec2::new(5.0, 15.0)), Some(10.0));
        assert_eq!(g.depth_at(Vec2::new(5.0, 5.0)), Some(30.0));
        // halfway between the four west centres
        assert_eq!(g.depth_at(Vec2::new(10.0, 10.0)), Some(25.0));
        // between a centre and the edge the edge cell carries on
        assert_eq!(g.depth_at(Vec2::new(0.0, 20.0)), Some(10.0));
        // NODATA among the four: unknown, not zero
        assert_eq!(g.depth_at(Vec2::new(22.0, 12.0)), None);
        assert_eq!(g.depth_at(Vec2::new(-0.1, 10.0)), None);
        assert_eq!(g.depth_at(Vec2::new(10.0, 20.5)), None);
        assert_eq!(g.depth_at(Vec2::new(f64::NAN, 10.0)), None);
        let s = Seabed::Grid(g);
        let pts = [Vec2::new(5.0, 5.0), Vec2::new(40.0, 5.0)];
        assert_eq!(s.first_unknown(&pts), Some(Vec2::new(40.0, 5.0)));
    }

    #[test]
    fn a_plane_slopes_and_a_flat_bottom_is_flat() {
        let s = Seabed::Plane {
            depth: 20.0,
            slope: Vec2::new(0.1, -0.05),
        };
        assert_eq!(s.depth_at(Vec2::new(10.0, 20.0)), Some(20.0));
        assert_eq!(s.depth_at(Vec2::new(30.0, 0.0)), Some(23.0));
        assert_eq!(
            Seabed::Flat(12.0).depth_at(Vec2::new(1e6, -1e6)),
            Some(12.0)
        );
    }
}
