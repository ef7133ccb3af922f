//! The shortest way through known obstacles: a grid search pulled straight. `dcf-sim` measures
//! the least time a field needs with it (its lower bound), and the robust law follows it
//! through obstacles given in advance (a map), as MOOS-IvP's helm is given them.
//!
//! The search runs on a grid of `cell` metres (16-connected Dijkstra over the cells whose centre
//! is at least `margin - cell/√2` from every obstacle, so that no cell a path at `margin` crosses
//! is blocked), then pulls the cell path straight: from each point, the farthest later point it
//! sees with `margin - cell/√2` of clearance along the segment (checked every 5 cm on the exact
//! distances). The corridor is wider than `margin` by at most `cell/√2`, which can only shorten
//! the path; the pulled grid path is longer than the shortest path in that corridor by the
//! any-angle error of the pulling (under 1 % on dcf-sim's generated fields).
//!
//! Planning allocates (the grid, the search's heap): it is not for every sample.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::Vec2;
use crate::features::Obstacle;

/// In [`preferred_path`], a move into the slack band costs up to `1 + SLACK_COST` times its
/// length (at `margin`; its length at `margin + slack`). dcf-sim's dense fields with a current
/// and noise, every obstacle given: 0.978 of the lower bound at 1, 0.966 at 3, 0.979 at 8, and
/// 0.987 with the slack as a hard clearance (falling back to `margin` where it closes the way).
pub const SLACK_COST: f64 = 3.0;

/// The largest grid searched \[cells\]: a wider field is searched on coarser cells.
pub const MAX_CELLS: usize = 1_000_000;

/// Minimum signed distance from `x` to any obstacle (+∞ without any).
#[inline]
pub fn clearance(x: Vec2, obstacles: &[Obstacle]) -> f64 {
    let mut d = f64::INFINITY;
    for o in obstacles {
        if o.distance_lower_bound(x) < d {
            d = d.min(o.signed_distance(x));
        }
    }
    d
}

/// The cost of a move by its length.
pub fn euclidean(step: Vec2) -> f64 {
    step.norm()
}

/// Whether the segment keeps `keep` from every obstacle (checked every 5 cm).
pub fn sees(a: Vec2, b: Vec2, keep: f64, obstacles: &[Obstacle]) -> bool {
    let n = ((b - a).norm() / 0.05).ceil().max(1.0) as usize;
    (0..=n).all(|k| clearance(a + (b - a) * (k as f64 / n as f64), obstacles) >= keep)
}

/// The grid of the search: cells, and which are free.
struct Grid {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    free: Vec<bool>,
    /// The clearance of each cell's centre, where it is under `keep + slack` (else +∞).
    clear: Vec<f32>,
    /// The band beyond `keep` the search prefers to keep clear of \[m\] (0: none).
    slack: f64,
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

/// The shortest grid path from `a` to `b` in the free cells, each move costing `cost(step)`,
/// pulled straight; `None` when the way is closed.
fn leg(
    g: &Grid,
    a: Vec2,
    b: Vec2,
    keep: f64,
    obstacles: &[Obstacle],
    cost: &dyn Fn(Vec2) -> f64,
) -> Option<Vec<Vec2>> {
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
            if let Some(cells) = passed
                && cells
                    .iter()
                    .any(|&(i, j)| !g.free[id(i as usize, j as usize)])
            {
                continue;
            }
            let mut step = cost(Vec2::new(di as f64, dj as f64) * g.cell);
            if g.slack > 0.0 {
                // a move into the slack band costs more, the nearer it goes
                let c = g.clear[n] as f64;
                step *= 1.0 + SLACK_COST * ((keep + g.slack - c) / g.slack).clamp(0.0, 1.0);
            }
            if !step.is_finite() {
                continue;
            }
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
    // pull straight: from each anchor, the farthest point still seen (with the slack where
    // that passes the next point, else without it)
    let mut out = vec![a];
    let mut i = 0;
    while i + 1 < pts.len() {
        let pull = |k: f64| {
            let mut j = i + 1;
            while j + 1 < pts.len() && sees(pts[i], pts[j + 1], k, obstacles) {
                j += 1;
            }
            j
        };
        let mut j = i + 1;
        if g.slack > 0.0 {
            j = pull(keep + g.slack);
        }
        if j == i + 1 {
            j = pull(keep);
        }
        out.push(pts[j]);
        i = j;
    }
    Some(out)
}

/// The shortest path from `start` through `waypoints` that keeps `margin` from every obstacle
/// (within the grid's error, see the module's text), each move of the search costing
/// `cost(step)` (the move in metres: [`euclidean`] for length), every leg pulled
/// straight; `None` when a leg is closed.
pub fn shortest_path(
    obstacles: &[Obstacle],
    start: Vec2,
    waypoints: &[Vec2],
    margin: f64,
    cell: f64,
    cost: &dyn Fn(Vec2) -> f64,
) -> Option<Vec<Vec2>> {
    route_through(obstacles, start, waypoints, margin, 0.0, cell, cost)
}

/// The way from `start` through `waypoints` that keeps `margin` and, where it costs little,
/// `slack` more: the search's moves within `margin + slack` of an obstacle cost up to
/// `1 + SLACK_COST` times their length (the nearer, the more), so a narrow gap is taken only
/// where it saves more than that, and the path is pulled straight keeping `margin + slack`
/// where it can and `margin` where it cannot. By length; `None` when a leg is closed.
pub fn preferred_path(
    obstacles: &[Obstacle],
    start: Vec2,
    waypoints: &[Vec2],
    margin: f64,
    slack: f64,
    cell: f64,
) -> Option<Vec<Vec2>> {
    route_through(
        obstacles,
        start,
        waypoints,
        margin,
        slack.max(0.0),
        cell,
        &euclidean,
    )
}

fn route_through(
    obstacles: &[Obstacle],
    start: Vec2,
    waypoints: &[Vec2],
    margin: f64,
    slack: f64,
    cell: f64,
    cost: &dyn Fn(Vec2) -> f64,
) -> Option<Vec<Vec2>> {
    let (g, keep) = grid(obstacles, start, waypoints, margin, slack, cell);
    let mut path = vec![start];
    let mut from = start;
    for &w in waypoints {
        let l = leg(&g, from, w, keep, obstacles, cost)?;
        path.extend_from_slice(&l[1..]);
        from = w;
    }
    Some(path)
}

/// The search grid over the field, its free cells at least `keep` = `margin − cell/√2` from
/// every obstacle (coarser cells than `cell` when the field would need more than [`MAX_CELLS`]).
fn grid(
    obstacles: &[Obstacle],
    start: Vec2,
    waypoints: &[Vec2],
    margin: f64,
    slack: f64,
    cell: f64,
) -> (Grid, f64) {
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
    let cell = cell.max((span.x * span.y / MAX_CELLS as f64).sqrt());
    let keep = margin - cell * std::f64::consts::FRAC_1_SQRT_2;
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
        clear: if slack > 0.0 {
            vec![f32::INFINITY; nx * ny]
        } else {
            Vec::new()
        },
        slack,
    };
    for o in obstacles {
        let (c, r) = (o.location(), o.bounding_radius() + margin + slack + cell);
        let i0 = ((c.x - r - origin.x) / cell).floor().max(0.0) as usize;
        let j0 = ((c.y - r - origin.y) / cell).floor().max(0.0) as usize;
        let i1 = (((c.x + r - origin.x) / cell).ceil() as usize).min(nx - 1);
        let j1 = (((c.y + r - origin.y) / cell).ceil() as usize).min(ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = j * nx + i;
                // (a closed cell needs no more distances, unless the slack band wants its least)
                if slack > 0.0 || g.free[k] {
                    let d = o.signed_distance(g.centre(i, j));
                    if slack > 0.0 {
                        g.clear[k] = g.clear[k].min(d as f32);
                    }
                    if d < keep {
                        g.free[k] = false;
                    }
                }
            }
        }
    }
    (g, keep)
}

/// The point of the segment `a`–`b` nearest `p`.
pub fn segment_foot(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let d = b - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + d * t
}

/// Where a vehicle is along a planned path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Along {
    /// Distance from the vehicle to the path \[m\].
    pub off: f64,
    /// Length of the path left from the vehicle's foot on it to its end \[m\].
    pub to_go: f64,
    /// The point of the path `look` ahead of the foot (its end when nearer).
    pub ahead: Vec2,
}

/// A vehicle's way along a planned path: the segment it is on only moves forward, so a path
/// that doubles back is followed in order.
#[derive(Debug, Clone, PartialEq)]
pub struct PathFollower {
    path: Vec<Vec2>,
    segment: usize,
}

/// Segments past the current one that the foot is looked for on at each sample.
const SEARCH_AHEAD: usize = 4;

impl PathFollower {
    /// Follow `path` (at least one point) from its start.
    pub fn new(path: Vec<Vec2>) -> Self {
        assert!(!path.is_empty(), "a path has at least one point");
        PathFollower { path, segment: 0 }
    }

    /// The path.
    pub fn path(&self) -> &[Vec2] {
        &self.path
    }

    /// The vehicle at `x`: its foot on the path (the nearest point of the current segment or the
    /// next few), and the point `look` farther along.
    pub fn follow(&mut self, x: Vec2, look: f64) -> Along {
        let n = self.path.len();
        if n == 1 {
            return Along {
                off: (x - self.path[0]).norm(),
                to_go: 0.0,
                ahead: self.path[0],
            };
        }
        let foot_on = |k: usize| segment_foot(x, self.path[k], self.path[k + 1]);
        let last = (self.segment + SEARCH_AHEAD).min(n - 2);
        let (mut best, mut foot) = (self.segment, foot_on(self.segment));
        for k in self.segment + 1..=last {
            let f = foot_on(k);
            if (x - f).norm() < (x - foot).norm() {
                best = k;
                foot = f;
            }
        }
        self.segment = best;
        let rest: f64 = self.path[best + 1..]
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum();
        let to_go = (self.path[best + 1] - foot).norm() + rest;
        // the point `look` along from the foot
        let mut left = look.max(0.0);
        let mut from = foot;
        let mut ahead = self.path[n - 1];
        for &p in &self.path[best + 1..] {
            let l = (p - from).norm();
            if l >= left {
                ahead = from + (p - from) * (left / l.max(f64::MIN_POSITIVE));
                break;
            }
            left -= l;
            from = p;
        }
        Along {
            off: (x - foot).norm(),
            to_go,
            ahead,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Circle;

    fn circle(x: f64, y: f64, r: f64) -> Obstacle {
        Obstacle::Circle(Circle::new(Vec2::new(x, y), r).unwrap())
    }

    #[test]
    fn a_follower_finds_its_foot_and_the_point_ahead() {
        let mut f = PathFollower::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
        ]);
        let a = f.follow(Vec2::new(4.0, 1.0), 3.0);
        assert!((a.off - 1.0).abs() < 1e-12);
        assert!((a.to_go - 16.0).abs() < 1e-12);
        assert!((a.ahead - Vec2::new(7.0, 0.0)).norm() < 1e-12);
        // round the corner
        let a = f.follow(Vec2::new(9.0, 0.0), 3.0);
        assert!(
            (a.ahead - Vec2::new(10.0, 2.0)).norm() < 1e-12,
            "{:?}",
            a.ahead
        );
        let a = f.follow(Vec2::new(11.0, 5.0), 20.0);
        assert!((a.to_go - 5.0).abs() < 1e-12 && (a.ahead - Vec2::new(10.0, 10.0)).norm() < 1e-12);
        // the segment only moves forward: back near the start, the foot stays on the second
        let a = f.follow(Vec2::new(1.0, 0.0), 1.0);
        assert!((a.off - 9.0).abs() < 1e-12, "{a:?}");
    }

    /// Where the path crosses x = 15.
    fn crossing(p: &[Vec2]) -> f64 {
        p.windows(2)
            .find(|w| (w[0].x - 15.0) * (w[1].x - 15.0) <= 0.0 && w[0].x != w[1].x)
            .map(|w| w[0].y + (w[1].y - w[0].y) * (15.0 - w[0].x) / (w[1].x - w[0].x))
            .unwrap()
    }

    /// A gap of 2.1 m on the way, open at a margin of 1 m and not at 1.75: in a long wall it
    /// is taken (the way round is far), between two rocks alone it is not (the way round is
    /// short), and the path keeps the margin either way.
    #[test]
    fn the_preferred_path_takes_a_narrow_gap_only_where_it_saves_much() {
        let (a, b) = (Vec2::new(0.0, 0.0), Vec2::new(30.0, 0.0));
        let rocks = [circle(15.0, 3.05, 2.0), circle(15.0, -3.05, 2.0)];
        let mut wall = rocks.to_vec();
        for k in 1..12 {
            let y = 3.05 + 3.9 * k as f64;
            wall.push(circle(15.0, y, 2.0));
            wall.push(circle(15.0, -y, 2.0));
        }
        let keep = 1.0 - 0.5 * std::f64::consts::FRAC_1_SQRT_2;
        let through = preferred_path(&wall, a, &[b], 1.0, 0.75, 0.5).unwrap();
        assert!(crossing(&through).abs() < 0.5, "{through:?}");
        let round = preferred_path(&rocks, a, &[b], 1.0, 0.75, 0.5).unwrap();
        assert!(crossing(&round).abs() > 5.0, "{round:?}");
        // the hard margin alone takes the gap between the rocks too
        let short = shortest_path(&rocks, a, &[b], 1.0, 0.5, &euclidean).unwrap();
        assert!(crossing(&short).abs() < 0.5, "{short:?}");
        for p in [&through, &round] {
            for s in p.windows(2) {
                assert!(sees(
                    s[0],
                    s[1],
                    keep,
                    if p == &through { &wall } else { &rocks }
                ));
            }
        }
    }

    /// Round a circle the path keeps the margin (less the cell's half-diagonal); a field too
    /// wide for MAX_CELLS at the cell asked for (a rock 4 km away) is searched on coarser cells.
    #[test]
    fn the_shortest_path_keeps_the_margin_and_goes_round() {
        let rock = circle(15.0, 0.0, 5.0);
        let (a, b) = (Vec2::new(0.0, 0.0), [Vec2::new(30.0, 0.0)]);
        // (the cell asked for, the cell searched: about 4 km / √MAX_CELLS in the wide field)
        for (obs, cell, searched) in [
            (vec![rock.clone()], 0.5, 0.5),
            (vec![rock.clone(), circle(4000.0, 4000.0, 1.0)], 0.05, 4.1),
        ] {
            let p = shortest_path(&obs, a, &b, 1.5, cell, &euclidean).unwrap();
            assert!(p.len() > 2, "{p:?}");
            let keep = 1.5 - searched * std::f64::consts::FRAC_1_SQRT_2;
            for s in p.windows(2) {
                assert!(sees(s[0], s[1], keep, &obs));
            }
        }
    }
}
