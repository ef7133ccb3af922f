//! Features of the water-space (eqs 1-3): obstacles as circles and convex
//! polygons, their location `x_i`, signed distance `d_i` and unit incident
//! normal `â_i` (eq 9, CONVENTIONS.md "Features and distances").

use crate::Vec2;
use crate::error::GeometryError;

/// Distances below this are treated as "on the boundary" / "at the centre".
pub const EPS_BOUNDARY: f64 = 1e-12;

/// Distance and direction from the vehicle to an obstacle (eq 9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// `d_i`: signed distance to the boundary, negative inside (eq 3).
    pub d: f64,
    /// `â_i`: unit vector from the vehicle toward the closest boundary point
    /// when outside, the opposite when inside (eq 9 / 12).
    pub a_hat: Vec2,
}

/// A circular obstacle (also how other vehicles are seen, section V.C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    pub center: Vec2,
    pub radius: f64,
}

impl Circle {
    /// A circle of radius > 0 (eq 2 with `S_i = (R)`).
    pub fn new(center: Vec2, radius: f64) -> Result<Self, GeometryError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(GeometryError::BadRadius(radius));
        }
        if !(center.x.is_finite() && center.y.is_finite()) {
            return Err(GeometryError::NonFiniteCentre);
        }
        Ok(Circle { center, radius })
    }

    /// Eq 9 for a circle: `D = |x_i − x|`, `d = D − R`, `â = (x_i − x)/D`;
    /// at the centre (`D < 1e-12`) `â = (1, 0)`, `d = −R`.
    #[inline]
    pub fn contact(&self, x: Vec2) -> Contact {
        circle_contact(self.center, self.radius, x)
    }
}

/// Eq 9 for a circle of centre `c` and radius `r` seen from `x` (also used for
/// other vehicles, which are circles of `agent_radius`).
#[inline]
pub fn circle_contact(c: Vec2, r: f64, x: Vec2) -> Contact {
    let (dx, dy) = (c.x - x.x, c.y - x.y);
    let dist = dx.hypot(dy);
    if dist < EPS_BOUNDARY || !dist.is_finite() {
        return Contact {
            d: -r,
            a_hat: Vec2::new(1.0, 0.0),
        };
    }
    Contact {
        d: dist - r,
        a_hat: Vec2::new(dx / dist, dy / dist),
    }
}

/// A convex polygon, vertices stored counter-clockwise (eq 2 with the hull's
/// vertices as `S_i`).
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    vertices: Vec<Vec2>,
    centroid: Vec2,
    /// Radius of the bounding circle about the centroid.
    radius: f64,
}

impl Polygon {
    /// Builds a convex polygon from vertices in either orientation: a list whose
    /// signed area is not positive is reversed; `x_i` is the area centroid
    /// `Σ (v_j + v_j+1)·c_j / (6A)`, `c_j = x_j·y_j+1 − x_j+1·y_j`, `A = Σ c_j / 2`.
    pub fn new(mut vertices: Vec<Vec2>) -> Result<Self, GeometryError> {
        let n = vertices.len();
        if n < 3 {
            return Err(GeometryError::TooFewVertices(n));
        }
        if let Some(i) = vertices
            .iter()
            .position(|v| !(v.x.is_finite() && v.y.is_finite()))
        {
            return Err(GeometryError::NonFiniteVertex(i));
        }
        if signed_area(&vertices) <= 0.0 {
            vertices.reverse();
        }
        let area = signed_area(&vertices);
        if !(area > 0.0) {
            return Err(GeometryError::ZeroArea);
        }
        // Convexity: no edge pair turns clockwise (beyond round-off).
        let scale = vertices.iter().map(|v| v.norm()).fold(1.0, f64::max);
        for j in 0..n {
            let a = vertices[j];
            let b = vertices[(j + 1) % n];
            let c = vertices[(j + 2) % n];
            if cross(b - a, c - b) < -1e-9 * scale * scale {
                return Err(GeometryError::NotConvex((j + 1) % n));
            }
        }
        let mut sum = Vec2::zeros();
        let mut twice_a = 0.0;
        for j in 0..n {
            let a = vertices[j];
            let b = vertices[(j + 1) % n];
            let c = a.x * b.y - b.x * a.y;
            twice_a += c;
            sum += (a + b) * c;
        }
        let area = twice_a / 2.0;
        let centroid = sum / (6.0 * area);
        let radius = vertices
            .iter()
            .map(|v| (v - centroid).norm())
            .fold(0.0, f64::max);
        Ok(Polygon {
            vertices,
            centroid,
            radius,
        })
    }

    /// Vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// `x_i`: the area centroid.
    pub fn centroid(&self) -> Vec2 {
        self.centroid
    }

    /// Eq 9 for a convex polygon: closest boundary point `q` = nearest clamped
    /// edge projection (first edge wins a tie); inside when strictly left of every
    /// edge; `d = ±|q − x|`, `â = ±(q − x)/|q − x|` (minus inside); within 1e-12
    /// of the boundary `d = 0` and `â` = that edge's inward unit normal.
    pub fn contact(&self, x: Vec2) -> Contact {
        // Scalar arithmetic: the same operations as the vector form, fewer
        // layers for an unoptimised build.
        let vs = &self.vertices;
        let n = vs.len();
        let (px, py) = (x.x, x.y);
        let mut inside = true;
        let mut best = f64::INFINITY;
        let (mut qx, mut qy) = (vs[0].x, vs[0].y);
        let mut edge = 0;
        for j in 0..n {
            let a = vs[j];
            let b = vs[if j + 1 == n { 0 } else { j + 1 }];
            let (ex, ey) = (b.x - a.x, b.y - a.y);
            let (dx, dy) = (px - a.x, py - a.y);
            if !(ex * dy - ey * dx > 0.0) {
                inside = false;
            }
            let t = ((dx * ex + dy * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
            let (cx, cy) = (a.x + ex * t, a.y + ey * t);
            let (rx, ry) = (cx - px, cy - py);
            // Squared distances compared; one square root at the end.
            let dist2 = rx * rx + ry * ry;
            if dist2 < best {
                best = dist2;
                qx = cx;
                qy = cy;
                edge = j;
            }
        }
        let best = best.sqrt();
        if !(best >= EPS_BOUNDARY) {
            let a = vs[edge];
            let b = vs[if edge + 1 == n { 0 } else { edge + 1 }];
            let e = b - a;
            return Contact {
                d: 0.0,
                a_hat: Vec2::new(-e.y, e.x) / e.norm(),
            };
        }
        let dir = Vec2::new((qx - px) / best, (qy - py) / best);
        if inside {
            Contact {
                d: -best,
                a_hat: -dir,
            }
        } else {
            Contact {
                d: best,
                a_hat: dir,
            }
        }
    }

    /// Radius of the bounding circle about the centroid.
    pub fn bounding_radius(&self) -> f64 {
        self.radius
    }
}

/// 2-D cross product `u × v` (z component; the `×` of eq 14).
#[inline]
pub fn cross(u: Vec2, v: Vec2) -> f64 {
    u.x * v.y - u.y * v.x
}

/// Signed area of a vertex list (positive when counter-clockwise), for the
/// polygon features of eq 2.
pub fn signed_area(vertices: &[Vec2]) -> f64 {
    let n = vertices.len();
    let mut s = 0.0;
    for j in 0..n {
        let a = vertices[j];
        let b = vertices[(j + 1) % n];
        s += a.x * b.y - b.x * a.y;
    }
    s / 2.0
}

/// An obstacle feature (eq 2): a circle or a convex polygon.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    Circle(Circle),
    Polygon(Polygon),
}

impl Obstacle {
    /// `x_i`, the feature location (circle centre, polygon centroid), used by
    /// the rotor direction of eq 15.
    #[inline]
    pub fn location(&self) -> Vec2 {
        match self {
            Obstacle::Circle(c) => c.center,
            Obstacle::Polygon(p) => p.centroid,
        }
    }

    /// `d_i` and `â_i` of eq 9.
    #[inline]
    pub fn contact(&self, x: Vec2) -> Contact {
        match self {
            Obstacle::Circle(c) => c.contact(x),
            Obstacle::Polygon(p) => p.contact(x),
        }
    }

    /// Signed distance `d_i` to the boundary (eq 3, negative inside).
    #[inline]
    pub fn signed_distance(&self, x: Vec2) -> f64 {
        self.contact(x).d
    }

    /// Radius of a bounding circle about [`Obstacle::location`].
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Obstacle::Circle(c) => c.radius,
            Obstacle::Polygon(p) => p.radius,
        }
    }

    /// The same obstacle moved by `by` (a sonar's range error, a map offset).
    pub fn translated(&self, by: Vec2) -> Obstacle {
        match self {
            Obstacle::Circle(c) => Obstacle::Circle(Circle {
                center: c.center + by,
                radius: c.radius,
            }),
            Obstacle::Polygon(p) => Obstacle::Polygon(Polygon {
                vertices: p.vertices.iter().map(|v| v + by).collect(),
                centroid: p.centroid + by,
                radius: p.radius,
            }),
        }
    }

    /// A lower bound of the signed distance from `x`, cheap: the distance to
    /// the bounding circle (exact for a circle).
    #[inline]
    pub fn distance_lower_bound(&self, x: Vec2) -> f64 {
        let (c, r) = match self {
            Obstacle::Circle(c) => (c.center, c.radius),
            Obstacle::Polygon(p) => (p.centroid, p.radius),
        };
        let (dx, dy) = (c.x - x.x, c.y - x.y);
        (dx * dx + dy * dy).sqrt() - r
    }
}

impl From<Circle> for Obstacle {
    fn from(c: Circle) -> Self {
        Obstacle::Circle(c)
    }
}

impl From<Polygon> for Obstacle {
    fn from(p: Polygon) -> Self {
        Obstacle::Polygon(p)
    }
}
