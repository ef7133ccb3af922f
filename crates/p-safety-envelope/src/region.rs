//! The operating region: a convex polygon as MOOS-IvP writes one, read by MOOS-IvP's own
//! rules (moos_lite::ivp::string_to_polygon: `pts={x,y:x,y:...}` with or without other fields
//! such as `label=`, the abbreviated `x,y:x,y:...`, or a radial polygon `radial:: x=, y=,
//! radius=, pts=[, snap=]`, also `format=radial, ...` and the short `radial: x, y, radius, pts`).
//! A polygon that is not convex is refused, as MOOS-IvP refuses it: a self-crossing order, a
//! reflex vertex, two equal consecutive vertices, all vertices on one line. The boundary counts
//! as inside. A region is also bounded: at most [`MAX_VERTICES`] vertices within ±[`MAX_COORD`].
//!
//! [`parse_region`] is the one place a region is read from text.

use moos_lite::ivp::{ConvexPolygon, PatternError, format_pts, string_to_polygon};

/// Most vertices a region may have.
pub const MAX_VERTICES: usize = 1000;
/// Largest coordinate \[m\] a vertex may have.
pub const MAX_COORD: f64 = 1e7;

/// Why a region string is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegionError {
    /// MOOS-IvP's polygon reader refused it.
    #[error("{0}")]
    Polygon(#[from] PatternError),
    #[error("a region has at most {MAX_VERTICES} vertices, got {0}")]
    TooMany(usize),
    #[error("vertex {index} ({x}, {y}) is not finite or beyond ±1e7 m")]
    OutOfRange { index: usize, x: f64, y: f64 },
}

/// A convex polygon, as written (either orientation).
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexRegion {
    poly: ConvexPolygon,
    pts: Vec<(f64, f64)>,
}

impl ConvexRegion {
    /// The polygon of these vertices, if it is convex (MOOS-IvP's rule) and within the bounds.
    pub fn new(pts: Vec<(f64, f64)>) -> Result<ConvexRegion, RegionError> {
        Self::bounded(ConvexPolygon::from_points(&pts)?)
    }

    fn bounded(poly: ConvexPolygon) -> Result<ConvexRegion, RegionError> {
        let pts = poly.points();
        if pts.len() > MAX_VERTICES {
            return Err(RegionError::TooMany(pts.len()));
        }
        for (index, &(x, y)) in pts.iter().enumerate() {
            if !(x.is_finite() && y.is_finite() && x.abs() <= MAX_COORD && y.abs() <= MAX_COORD) {
                return Err(RegionError::OutOfRange { index, x, y });
            }
        }
        Ok(ConvexRegion { poly, pts })
    }

    pub fn vertices(&self) -> &[(f64, f64)] {
        &self.pts
    }

    /// Whether the point is inside or on the boundary.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.poly.contains(x, y)
    }

    /// \[m\]: the distance from the point to the boundary, positive inside (the point is inside
    /// the region shrunk by this much) and negative outside (minus the distance to the region).
    pub fn inside_distance(&self, x: f64, y: f64) -> f64 {
        -self.poly.signed_distance(x, y)
    }

    /// `pts={x,y:...}` (2 decimals), for VIEW_POLYGON.
    pub fn spec(&self) -> String {
        format!("pts={}", format_pts(&self.pts, 2))
    }
}

/// Reads a region with MOOS-IvP's polygon reader; the polygon must be convex and within the
/// bounds.
pub fn parse_region(spec: &str) -> Result<ConvexRegion, RegionError> {
    ConvexRegion::bounded(string_to_polygon(spec)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_formats_read() {
        let sq = parse_region("pts={0,0:10,0:10,10:0,10},label=ops").unwrap();
        assert_eq!(sq.vertices().len(), 4);
        assert_eq!(
            parse_region("0,0 : 10,0 : 10,10 : 0,10")
                .unwrap()
                .vertices(),
            sq.vertices()
        );
        assert_eq!(
            parse_region("label=ops, pts={0,0:10,0:10,10:0,10}")
                .unwrap()
                .vertices(),
            sq.vertices()
        );
        // MOOS-IvP's vectors: n=8, r=20 at (20,-80), snap=1; n=16, r=60 at (50,-50)
        let r =
            parse_region("radial:: x=20, y=-80, radius=20, pts=8, snap=1, label=DUDLEY").unwrap();
        assert_eq!(r.vertices()[0], (28.0, -62.0));
        assert_eq!(r.vertices().len(), 8);
        let r = parse_region("format=radial, x=50, y=-50, radius=60, pts=16").unwrap();
        let (x, y) = r.vertices()[0];
        assert!((x - 61.705419).abs() < 1e-6 && (y - 8.847117).abs() < 1e-6);
        let r = parse_region("radial: 0, 0, 150, 12").unwrap();
        let (x, y) = r.vertices()[0];
        assert!((x - 38.822857).abs() < 1e-6 && (y - 144.888874).abs() < 1e-6);
        // the order is clockwise on the map: still convex, still inside
        assert!(r.contains(0.0, 0.0) && !r.contains(0.0, 151.0));
    }

    #[test]
    fn what_is_not_a_convex_polygon_is_refused() {
        for bad in [
            "pts={0,0:100,-50:100,0:0,-50}", // the bowtie
            "pts={0,0:10,0:5,2:10,10:0,10}", // a reflex vertex
            "pts={0,0:10,0:10,0:10,10}",     // a repeated vertex
            "pts={0,0:5,5:10,10}",           // on one line
            "pts={0,0:10,0}",
            "pts={}",
            "",
            "pts={0,0:1e8,0:0,1}",
            "pts={0,0:nan,0:0,1}",
            "pts={0,0:x,0:0,1}",
            "radial:: x=0, y=0, radius=0, pts=8",
            "radial:: x=0, y=0, radius=5, pts=2",
            "radial:: x=0, y=0, radius=5",
            "radial:: x=0, y=0, radius=5, pts=8, colour=red",
            "radial:: x=0, y=0, radius=5, pts=8, snap=0",
            "format=ellipse, x=0, y=0, radius=5, pts=8, format=radial",
        ] {
            assert!(parse_region(bad).is_err(), "{bad} read");
        }
        let e = parse_region("pts={0,0:100,-50:100,0:0,-50}").unwrap_err();
        assert!(e.to_string().contains("not a convex polygon"), "{e}");
        // a vertex on an edge's line is tolerated, as MOOS-IvP tolerates it
        assert!(parse_region("pts={0,0:5,0:10,0:10,10:0,10}").is_ok());
    }

    proptest::proptest! {
        #[test]
        fn no_text_makes_the_reader_panic(s in "\\PC{0,80}") {
            let _ = parse_region(&s);
        }

        #[test]
        fn no_list_of_numbers_makes_it_panic(pts in proptest::collection::vec((-1e3f64..1e3, -1e3f64..1e3), 0..12)) {
            let spec = format!("pts={}", format_pts(&pts, 3));
            if let Ok(r) = parse_region(&spec) {
                for &(x, y) in r.vertices() {
                    proptest::prop_assert!(r.contains(x, y));
                }
            }
        }

        #[test]
        fn inside_is_a_distance_of_zero_or_more(
            cx in -100f64..100.0, cy in -100f64..100.0, r in 1f64..100.0, n in 3usize..40,
            px in -300f64..300.0, py in -300f64..300.0,
        ) {
            let region = parse_region(&format!("radial:: x={cx}, y={cy}, radius={r}, pts={n}")).unwrap();
            let d = region.inside_distance(px, py);
            proptest::prop_assert!(d.is_finite());
            proptest::prop_assert_eq!(region.contains(px, py), d >= 0.0);
            // no point of the region is farther inside than the circle's radius
            proptest::prop_assert!(d <= r + 1e-9);
        }
    }

    #[test]
    fn containment_and_distances() {
        for spec in [
            "pts={0,0:100,0:100,50:0,50}",
            "pts={0,50:100,50:100,0:0,0}", // clockwise
        ] {
            let r = parse_region(spec).unwrap();
            assert!(r.contains(0.0, 0.0) && r.contains(50.0, 0.0) && r.contains(50.0, 25.0));
            assert!(!r.contains(50.0, -0.001) && !r.contains(101.0, 25.0));
            assert_eq!(r.inside_distance(50.0, 25.0), 25.0);
            assert_eq!(r.inside_distance(10.0, 25.0), 10.0);
            assert_eq!(r.inside_distance(50.0, 0.0), 0.0);
            assert_eq!(r.inside_distance(50.0, -3.0), -3.0);
            assert_eq!(r.inside_distance(103.0, 54.0), -5.0);
        }
        let r = parse_region("pts={0,0:100,0:100,50:0,50}").unwrap();
        assert_eq!(r.spec(), "pts={0,0:100,0:100,50:0,50}");
    }
}
