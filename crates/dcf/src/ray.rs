//! Where a ray first comes within a distance of a feature: the free distance of eq 3 along a
//! heading, in closed form.
//!
//! The set of points within `k` of a feature (eq 2) is the feature grown by `k`: a circle of
//! radius `r + k`, or a convex polygon with its edges moved out by `k` and its corners rounded
//! by circles of radius `k`. A ray `x + u·t` (`|u| = 1`, `t ≥ 0`) that starts outside that set
//! enters it first through one of those pieces, so the entry is the least `t` over the grown
//! circle, or over the moved edges and the corner circles (every piece lies in the set, and
//! together they cover its boundary). No iteration: an obstacle costs the same whether the ray
//! grazes it or misses it by far. Pure and allocation-free.

use crate::Vec2;
use crate::features::{Obstacle, Polygon, cross};

/// The least `t ≥ 0` at which `x + u·t` is within `r` of the point `c` (`|u| = 1`); 0 when `x`
/// already is, infinity when the ray never comes so near.
#[inline]
pub fn circle_entry(c: Vec2, r: f64, x: Vec2, u: Vec2) -> f64 {
    let m = x - c;
    let outside = m.norm_squared() - r * r;
    if !(outside > 0.0) {
        return 0.0;
    }
    let b = m.dot(&u);
    if b >= 0.0 {
        return f64::INFINITY; // outside and not closing
    }
    let disc = b * b - outside;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // the nearer root, in the form that loses no digits (b < 0)
    outside / (-b + disc.sqrt())
}

/// [`circle_entry`] for a circle grown (or shrunk) to radius `r`: one of radius 0 or less has
/// no points to enter.
#[inline]
pub fn grown_circle_entry(c: Vec2, r: f64, x: Vec2, u: Vec2) -> f64 {
    if r > 0.0 {
        circle_entry(c, r, x, u)
    } else {
        f64::INFINITY
    }
}

/// The least `t ≥ 0` at which `x + u·t` is within `k` of the convex polygon (its signed
/// distance at most `k`; a negative `k` asks how deep inside); 0 when `x` already is, infinity
/// when the ray never comes so near.
pub fn polygon_entry(p: &Polygon, k: f64, x: Vec2, u: Vec2) -> f64 {
    if p.contact(x).d <= k {
        return 0.0;
    }
    let vs = p.vertices();
    let n = vs.len();
    if k < 0.0 {
        // Inside a convex polygon the distance to the boundary is the least distance to its
        // edges' lines, so the points `−k` deep are the polygon with every edge moved in by
        // `−k`: a ray clipped by half-planes (Cyrus-Beck).
        let (mut enter, mut exit) = (0.0_f64, f64::INFINITY);
        for j in 0..n {
            let a = vs[j];
            let e = vs[if j + 1 == n { 0 } else { j + 1 }] - a;
            let out = Vec2::new(e.y, -e.x) / e.norm();
            let room = k - (x - a).dot(&out);
            let closing = u.dot(&out);
            if closing < 0.0 {
                enter = enter.max(room / closing);
            } else if closing > 0.0 {
                exit = exit.min(room / closing);
            } else if room < 0.0 {
                return f64::INFINITY;
            }
        }
        return if enter <= exit { enter } else { f64::INFINITY };
    }
    let mut t = f64::INFINITY;
    for j in 0..n {
        let a = vs[j];
        let b = vs[if j + 1 == n { 0 } else { j + 1 }];
        let e = b - a;
        let len = e.norm();
        // counter-clockwise vertices: the outward normal is on the right
        let out = Vec2::new(e.y, -e.x) / len;
        let a_out = a + out * k;
        let denom = cross(u, e);
        if denom.abs() > 1e-12 * len {
            let w = a_out - x;
            let s = cross(w, u) / denom;
            let te = cross(w, e) / denom;
            if (0.0..=1.0).contains(&s) && te >= 0.0 {
                t = t.min(te);
            }
        }
        if k > 0.0 {
            t = t.min(circle_entry(a, k, x, u));
        }
    }
    t
}

/// The least `t ≥ 0` at which `x + u·t` is within `k` of the obstacle (its signed distance,
/// eq 3, at most `k`; a negative `k` asks how deep inside): 0 when `x` already is, infinity
/// when the ray never comes so near.
#[inline]
pub fn entry(o: &Obstacle, k: f64, x: Vec2, u: Vec2) -> f64 {
    entry_before(o, k, x, u, f64::INFINITY)
}

/// [`entry`] where it comes before `t_max`; otherwise some value of at least `t_max` (the
/// entry itself or `t_max`). A polygon grown by `k` lies within its bounding circle grown by
/// `k`, so a ray that enters that circle at `t_max` or later is not followed further: a ray
/// that passes a polygon wide costs one quadratic, not an edge test per side.
#[inline]
pub fn entry_before(o: &Obstacle, k: f64, x: Vec2, u: Vec2, t_max: f64) -> f64 {
    match o {
        Obstacle::Circle(c) => grown_circle_entry(c.center, c.radius + k, x, u),
        Obstacle::Polygon(p) => {
            let (c, r) = (p.centroid(), p.bounding_radius());
            if grown_circle_entry(c, r + k.max(0.0), x, u) >= t_max {
                t_max
            } else {
                polygon_entry(p, k, x, u)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Circle;

    /// The entry by marching: the first sample of a march of 5 mm steps that is within `k`,
    /// refined by bisection over the step before it.
    fn marched(o: &Obstacle, k: f64, x: Vec2, u: Vec2, len: f64) -> f64 {
        let within = |t: f64| o.signed_distance(x + u * t) <= k;
        let step = 5e-3;
        let mut t = 0.0;
        while t <= len {
            if within(t) {
                let (mut lo, mut hi) = ((t - step).max(0.0), t);
                if t == 0.0 {
                    return 0.0;
                }
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    if within(mid) { hi = mid } else { lo = mid }
                }
                return hi;
            }
            t += step;
        }
        f64::INFINITY
    }

    fn hexagon(c: Vec2, r: f64) -> Obstacle {
        let vs = (0..6)
            .map(|k| {
                let a = 0.3 + k as f64 * std::f64::consts::FRAC_PI_3;
                c + Vec2::new(a.cos(), a.sin()) * r
            })
            .collect();
        Obstacle::Polygon(Polygon::new(vs).unwrap())
    }

    #[test]
    fn a_ray_at_a_circle() {
        let o = Obstacle::Circle(Circle::new(Vec2::new(5.0, 0.0), 1.0).unwrap());
        let x = Vec2::zeros();
        // head on: the grown circle (radius 1.5) is met at 3.5
        assert!((entry(&o, 0.5, x, Vec2::new(1.0, 0.0)) - 3.5).abs() < 1e-12);
        // away, and wide of it
        assert_eq!(entry(&o, 0.5, x, Vec2::new(-1.0, 0.0)), f64::INFINITY);
        assert_eq!(entry(&o, 0.5, x, Vec2::new(0.0, 1.0)), f64::INFINITY);
        // already within
        assert_eq!(entry(&o, 4.5, x, Vec2::new(0.0, 1.0)), 0.0);
    }

    /// Rays from many points in many directions at a circle and a hexagon, grown by 0 to
    /// 1.5 m and shrunk by 0.3 m: the closed form is the march's entry.
    #[test]
    fn the_closed_form_is_where_a_fine_march_enters() {
        let obstacles = [
            Obstacle::Circle(Circle::new(Vec2::new(2.0, 1.0), 1.3).unwrap()),
            hexagon(Vec2::new(2.0, 1.0), 1.6),
        ];
        let mut hits = 0;
        for o in &obstacles {
            for i in 0..12 {
                let a = i as f64 * std::f64::consts::FRAC_PI_6 + 0.1;
                let x = Vec2::new(2.0, 1.0) + Vec2::new(a.cos(), a.sin()) * 5.0;
                for j in 0..18 {
                    let b = j as f64 * 0.349 + 0.05;
                    let u = Vec2::new(b.cos(), b.sin());
                    for k in [-0.3, 0.0, 0.4, 1.5] {
                        let got = entry(o, k, x, u);
                        let want = marched(o, k, x, u, 9.0);
                        for t_max in [0.5, 3.0, 6.0] {
                            let before = entry_before(o, k, x, u, t_max);
                            if got < t_max {
                                assert_eq!(before, got, "{o:?} k {k} from {x} along {u}");
                            } else {
                                assert!(before >= t_max, "{o:?} k {k} from {x} along {u}");
                            }
                        }
                        if want.is_finite() {
                            hits += 1;
                            assert!(
                                (got - want).abs() < 1e-9,
                                "{o:?} k {k} from {x} along {u}: {got} against {want}"
                            );
                        } else {
                            assert!(got > 9.0, "{o:?} k {k} from {x} along {u}: {got}");
                        }
                    }
                }
            }
        }
        assert!(hits > 120, "{hits} rays hit");
    }
}
