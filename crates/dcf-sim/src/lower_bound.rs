//! The least time any guidance could need on a field with this vehicle, to measure how far a
//! run is from the physical optimum: `t_reach / t_lower_bound`.
//!
//! - **The path:** the shortest path from the start through the way-points that keeps `margin`
//!   from every obstacle. Found on a grid of `cell` metres (16-connected Dijkstra over the cells
//!   whose centre is at least `margin - cell/√2` from every obstacle, so that no cell a path at
//!   `margin` crosses is blocked), then pulled straight: from each point, the farthest later
//!   point it sees with `margin - cell/√2` of clearance along the segment (checked every 5 cm
//!   on the exact distances). The corridor is wider than `margin` by at most `cell/√2`, which
//!   can only shorten the path; the pulled grid path is longer than the shortest path in that
//!   corridor by the any-angle error of the pulling (under 1 % on the generated fields, see the
//!   test at two cell sizes). It is the last way-point's capture radius shorter at the end.
//! - **The drive:** that length at the speed limit, accelerating from rest at the surge lag's
//!   acceleration limit: `L/v + v/(2a)` (or `√(2L/a)` when the speed limit is not reached).
//! - **The initial turn:** from the start heading to the first leg's bearing at the yaw limits
//!   (yaw acceleration, then yaw rate): `Δ/ω + ω/α` (or `2√(Δ/α)`), counted before the drive.
//!
//! The paper's dynamics decouple surge and yaw, so a vehicle may turn while it speeds up: with
//! a large initial turn a run can come under `time` (down to 0.94 of it on the generated
//! fields). `t_drive` alone is a strict bound. Turns after the first one are not counted.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use dcf::{Limits, Obstacle, Vec2};

use crate::sim::clearance;

/// The bound and its parts.
#[derive(Debug, Clone, PartialEq)]
pub struct LowerBound {
    /// The pulled shortest path, start to last way-point.
    pub path: Vec<Vec2>,
    /// Its length, less the last way-point's capture radius \[m\].
    pub length: f64,
    pub t_turn: f64,
    pub t_drive: f64,
    /// `t_turn + t_drive` \[s\].
    pub time: f64,
}

/// Time to cover `length` from rest at speed limit `v`, acceleration limit `a`.
pub fn drive_time(length: f64, v: f64, a: f64) -> f64 {
    let l = length.max(0.0);
    if l >= v * v / (2.0 * a) {
        l / v + v / (2.0 * a)
    } else {
        (2.0 * l / a).sqrt()
    }
}

/// Time to turn through `angle` (rad) from rest at yaw-rate limit `w`, yaw acceleration `alpha`
/// (accelerate, hold, stop: the turn ends at rest, as the drive needs a steady heading).
pub fn turn_time(angle: f64, w: f64, alpha: f64) -> f64 {
    let d = angle.abs();
    if d >= w * w / alpha {
        d / w + w / alpha
    } else {
        2.0 * (d / alpha).sqrt()
    }
}

/// The grid of the search: cells, and which are free.
struct Grid {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    free: Vec<bool>,
}

impl Grid {
    fn centre(&self, i: usize, j: usize) -> Vec2 {
        self.origin + Vec2::new((i as f64 + 0.5) * self.cell, (j as f64 + 0.5) * self.cell)
    }

    fn index(&self, p: Vec2) -> Option<(usize, usize)> {
        let q = (p - self.origin) / self.cell;
        (q.x >= 0.0 && q.y >= 0.0 && (q.x as usize) < self.nx && (q.y as usize) < self.ny)
            .then(|| (q.x as usize, q.y as usize))
    }
}

/// Whether the segment keeps `keep` from every obstacle (checked every 5 cm).
fn sees(a: Vec2, b: Vec2, keep: f64, obstacles: &[Obstacle]) -> bool {
    let n = ((b - a).norm() / 0.05).ceil().max(1.0) as usize;
    (0..=n).all(|k| clearance(a + (b - a) * (k as f64 / n as f64), obstacles) >= keep)
}

/// The 16 moves of the search: (di, dj) and the cells a knight move passes.
const MOVES: [(i32, i32); 16] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
    (2, 1),
    (2, -1),
    (-2, 1),
    (-2, -1),
    (1, 2),
    (1, -2),
    (-1, 2),
    (-1, -2),
];

/// The shortest grid path from `a` to `b` in the free cells, pulled straight; `None` when the
/// way is closed.
fn leg(g: &Grid, a: Vec2, b: Vec2, keep: f64, obstacles: &[Obstacle]) -> Option<Vec<Vec2>> {
    let (si, sj) = g.index(a)?;
    let (gi, gj) = g.index(b)?;
    let id = |i: usize, j: usize| j * g.nx + i;
    let (s, goal) = (id(si, sj), id(gi, gj));
    if !g.free[s] || !g.free[goal] {
        return None;
    }
    let mut dist = vec![f64::INFINITY; g.nx * g.ny];
    let mut prev = vec![usize::MAX; g.nx * g.ny];
    let mut heap = BinaryHeap::new();
    dist[s] = 0.0;
    // distances as whole micrometres, for the heap's order
    heap.push(Reverse((0u64, s)));
    while let Some(Reverse((_, c))) = heap.pop() {
        if c == goal {
            break;
        }
        let (ci, cj) = ((c % g.nx) as i32, (c / g.nx) as i32);
        for (di, dj) in MOVES {
            let (ni, nj) = (ci + di, cj + dj);
            if ni < 0 || nj < 0 || ni >= g.nx as i32 || nj >= g.ny as i32 {
                continue;
            }
            let n = id(ni as usize, nj as usize);
            if !g.free[n] {
                continue;
            }
            // no corner cutting: the cells the move passes must be free too
            let passed = match (di.abs(), dj.abs()) {
                (1, 1) => Some([(ci + di, cj), (ci, cj + dj)]),
                (2, 1) => Some([(ci + di / 2, cj), (ci + di / 2, cj + dj)]),
                (1, 2) => Some([(ci, cj + dj / 2), (ci + di, cj + dj / 2)]),
                _ => None,
            };
            if let Some(cells) = passed {
                if cells
                    .iter()
                    .any(|&(i, j)| !g.free[id(i as usize, j as usize)])
                {
                    continue;
                }
            }
            let step = g.cell * ((di * di + dj * dj) as f64).sqrt();
            let nd = dist[c] + step;
            if nd < dist[n] {
                dist[n] = nd;
                prev[n] = c;
                heap.push(Reverse(((nd * 1e6) as u64, n)));
            }
        }
    }
    if !dist[goal].is_finite() {
        return None;
    }
    let mut cells = vec![goal];
    while *cells.last().unwrap() != s {
        cells.push(prev[*cells.last().unwrap()]);
    }
    cells.reverse();
    let mut pts: Vec<Vec2> = cells
        .iter()
        .map(|&c| g.centre(c % g.nx, c / g.nx))
        .collect();
    pts[0] = a;
    *pts.last_mut().unwrap() = b;
    // pull straight: from each anchor, the farthest point still seen
    let mut out = vec![a];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = i + 1;
        while j + 1 < pts.len() && sees(pts[i], pts[j + 1], keep, obstacles) {
            j += 1;
        }
        out.push(pts[j]);
        i = j;
    }
    Some(out)
}

/// The lower bound for a vehicle starting at `start` with compass heading `heading_deg`
/// through `waypoints`, keeping `margin`; `None` when no path keeps it.
pub fn lower_bound(
    obstacles: &[Obstacle],
    start: Vec2,
    heading_deg: f64,
    waypoints: &[Vec2],
    margin: f64,
    capture_radius: f64,
    limits: &Limits,
    cell: f64,
) -> Option<LowerBound> {
    let keep = margin - cell * std::f64::consts::FRAC_1_SQRT_2;
    let mut lo = start;
    let mut hi = start;
    for p in waypoints
        .iter()
        .copied()
        .chain(obstacles.iter().map(|o| o.location()))
    {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    let pad = 10.0 + margin;
    let origin = lo - Vec2::new(pad, pad);
    let span = hi - lo + Vec2::new(2.0 * pad, 2.0 * pad);
    let (nx, ny) = (
        (span.x / cell).ceil() as usize,
        (span.y / cell).ceil() as usize,
    );
    let mut g = Grid {
        origin,
        cell,
        nx,
        ny,
        free: vec![true; nx * ny],
    };
    for o in obstacles {
        let (c, r) = (o.location(), o.bounding_radius() + margin + cell);
        let i0 = ((c.x - r - origin.x) / cell).floor().max(0.0) as usize;
        let j0 = ((c.y - r - origin.y) / cell).floor().max(0.0) as usize;
        let i1 = (((c.x + r - origin.x) / cell).ceil() as usize).min(nx - 1);
        let j1 = (((c.y + r - origin.y) / cell).ceil() as usize).min(ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                if g.free[j * nx + i] && o.signed_distance(g.centre(i, j)) < keep {
                    g.free[j * nx + i] = false;
                }
            }
        }
    }
    let mut path = vec![start];
    let mut from = start;
    for &w in waypoints {
        let l = leg(&g, from, w, keep, obstacles)?;
        path.extend_from_slice(&l[1..]);
        from = w;
    }
    let full: f64 = path.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
    let length = (full - capture_radius).max(0.0);
    let t_turn = match path.get(1) {
        Some(&p) => {
            let d = p - start;
            // compass bearing of the first leg against the start heading
            let bearing = d.x.atan2(d.y);
            let delta = dcf::frames::wrap(bearing - heading_deg.to_radians());
            turn_time(delta, limits.w_max, limits.alpha_max)
        }
        None => 0.0,
    };
    let t_drive = drive_time(length, limits.v_max, limits.a_max);
    Some(LowerBound {
        path,
        length,
        t_turn,
        t_drive,
        time: t_turn + t_drive,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcf::Circle;

    fn circle(x: f64, y: f64, r: f64) -> Obstacle {
        Obstacle::Circle(Circle::new(Vec2::new(x, y), r).unwrap())
    }

    #[test]
    fn open_water_is_the_straight_line() {
        let lim = Limits::default();
        let b = lower_bound(
            &[],
            Vec2::new(0.0, 0.0),
            90.0,
            &[Vec2::new(30.0, 0.0)],
            1.0,
            1.0,
            &lim,
            0.25,
        )
        .unwrap();
        assert!((b.length - 29.0).abs() < 1e-9, "{}", b.length);
        assert_eq!(b.path.len(), 2);
        assert_eq!(b.t_turn, 0.0);
        let (v, a) = (lim.v_max, lim.a_max);
        assert!((b.time - (29.0 / v + v / (2.0 * a))).abs() < 1e-9);
    }

    #[test]
    fn around_a_circle_the_path_is_near_the_tangent_arc() {
        // a circle of radius 5 centred on the straight line: the shortest path at margin 1 goes
        // along tangents and an arc of radius 6
        let lim = Limits::default();
        let obs = [circle(15.0, 0.0, 5.0)];
        let (a, b) = (Vec2::new(0.0, 0.0), Vec2::new(30.0, 0.0));
        let r: f64 = 6.0;
        let d: f64 = 15.0;
        let tangent = (d * d - r * r).sqrt();
        let exact = 2.0 * tangent + r * (std::f64::consts::PI - 2.0 * (r / d).acos());
        for cell in [0.25, 0.5] {
            let lb = lower_bound(&obs, a, 90.0, &[b], 1.0, 0.0, &lim, cell).unwrap();
            let err = (lb.length - exact) / exact;
            assert!(
                err < 0.01 && err > -0.02,
                "cell {cell}: {} vs {exact} ({err})",
                lb.length
            );
            for s in lb.path.windows(2) {
                assert!(sees(s[0], s[1], 1.0 - cell, &obs));
            }
        }
    }

    #[test]
    fn a_closed_way_has_no_bound_and_turns_count() {
        let lim = Limits::default();
        // a ring of circles around the way-point, 1 m gaps: closed at margin 1
        let r = 24.0 * 3.0 / std::f64::consts::TAU;
        let wall: Vec<Obstacle> = (0..24)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                circle(30.0 + r * a.cos(), r * a.sin(), 1.0)
            })
            .collect();
        assert!(
            lower_bound(
                &wall,
                Vec2::new(0.0, 0.0),
                90.0,
                &[Vec2::new(30.0, 0.0)],
                1.0,
                1.0,
                &lim,
                0.25
            )
            .is_none()
        );
        // heading north, way-point east: a 90 degree turn first
        let b = lower_bound(
            &[],
            Vec2::new(0.0, 0.0),
            0.0,
            &[Vec2::new(30.0, 0.0)],
            1.0,
            1.0,
            &lim,
            0.25,
        )
        .unwrap();
        let t = turn_time(std::f64::consts::FRAC_PI_2, lim.w_max, lim.alpha_max);
        assert!((b.t_turn - t).abs() < 1e-9 && t > 2.0, "{t}");
    }

    #[test]
    fn drive_and_turn_times() {
        assert!((drive_time(0.5, 1.0, 1.0) - 1.0).abs() < 1e-12);
        assert!((drive_time(10.0, 1.0, 1.0) - 10.5).abs() < 1e-12);
        assert!((turn_time(1.0, 1.0, 1.0) - 2.0).abs() < 1e-12);
        assert!((turn_time(3.0, 1.0, 1.0) - 4.0).abs() < 1e-12);
    }
}
