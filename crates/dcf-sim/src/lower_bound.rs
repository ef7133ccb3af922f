//! The least time any guidance could need on a field with this vehicle, to measure how far a
//! run is from the physical optimum: `t_reach / t_lower_bound`.
//!
//! - **The path:** the shortest path from the start through the way-points that keeps `margin`
//!   from every obstacle, by `dcf::route::shortest_path` (a grid search of `cell` metres pulled
//!   straight: the corridor is wider than `margin` by at most `cell/√2`, which can only shorten
//!   the path; the pulling's any-angle error is under 1 % on the generated fields, see the test
//!   at two cell sizes). It is the last way-point's capture radius shorter at the end.
//! - **The drive:** that length at the speed limit, accelerating from rest at the surge lag's
//!   acceleration limit: `L/v + v/(2a)` (or `√(2L/a)` when the speed limit is not reached).
//! - **The initial turn:** from the start heading to the first leg's bearing at the yaw limits
//!   (yaw acceleration, then yaw rate): `Δ/ω + ω/α` (or `2√(Δ/α)`), counted before the drive.
//!
//! The paper's dynamics decouple surge and yaw, so a vehicle may turn while it speeds up: with
//! a large initial turn a run can come under `time` (down to 0.94 of it on the generated
//! fields). `t_drive` alone is a strict bound. Turns after the first one are not counted.
//!
//! **In a steady current** `c` ([`current_bound`]) the vehicle's velocity over the ground is
//! `c` plus its velocity through the water, at most `v` long: along a unit direction `d` it can
//! make at best `g_v(d) = c·d + √(v² − (c×d)²)` (crabbing so that its track is `d`). Those speeds
//! make a norm of the plane (while `|c| < v`), in which straight lines are still the shortest
//! ways, so the same grid search with each move costing its time, pulled straight, gives `T*`,
//! the least time to the last way-point's capture circle at full speed from the start.
//!
//! Starting from rest in the water, the surge speed is at most `s(t) = min(v, a·t)`, so along its
//! track the vehicle makes at most `g_s(t)(d)`. A vehicle at full speed from the start could drive
//! the same track (it keeps the same clearance) in no more time anywhere, and in the first `v/a`
//! seconds in at most `∫ r(t) dt` for the `v/a` seconds the run took there, with
//! `r(t) = max_d g_s(t)(d) / g_v(d)` (the most any direction gains): so every run takes at least
//! `T* + ∫₀^min(v/a, T*) (1 − r(t)) dt`. Along the current `r` is `(c + s)/(c + v)` and the loss
//! is `v²/(2a(v + c))`; in still water `v/(2a)`, as [`drive_time`] has it. The initial turn is
//! not counted (surge and yaw are decoupled: a vehicle turns while it speeds up), so no run in
//! that current can beat the bound (but by the grid's error). A current that varies
//! (`--current-sigma`) can, and so can a vehicle the current has carried along its way before its
//! first motion (the runs on the bus: their time starts at the first motion).

use dcf::route::{euclidean, shortest_path};
use dcf::{Limits, Obstacle, Vec2};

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
pub use dcf::params::time_from_rest as drive_time;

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

/// The ground speed along the unit direction `d` of a vehicle at `v` through the water in the
/// current `c`, crabbing so that its track is `d`: `c·d + √(v² − (c×d)²)`; `None` where the
/// current across `d` is stronger than `v` or carries it back faster than it can go.
pub fn ground_speed(d: Vec2, v: f64, c: Vec2) -> Option<f64> {
    let across = c.x * d.y - c.y * d.x;
    let rest = v * v - across * across;
    let s = c.dot(&d) + rest.max(0.0).sqrt();
    (rest >= 0.0 && s > 1e-9).then_some(s)
}

/// The lower bound for a vehicle starting at `start` with compass heading `heading_deg`
/// through `waypoints`, keeping `margin`; `None` when no path keeps it.
#[allow(clippy::too_many_arguments)]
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
    let path = shortest_path(obstacles, start, waypoints, margin, cell, &euclidean)?;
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

/// The least time from rest at `start` through `waypoints` to the last one's capture circle,
/// at speed limit `v` and acceleration limit `a` through the water, in the steady current
/// `current` (x east, y north, m/s), keeping `margin` (see the module's text); `None` when no path
/// keeps it or the current is as fast as `v`.
#[allow(clippy::too_many_arguments)]
pub fn current_bound(
    obstacles: &[Obstacle],
    start: Vec2,
    waypoints: &[Vec2],
    margin: f64,
    capture_radius: f64,
    v: f64,
    a: f64,
    current: Vec2,
    cell: f64,
) -> Option<f64> {
    if !(current.norm() < v) {
        return None;
    }
    let time = |s: Vec2| {
        let n = s.norm();
        if n == 0.0 {
            return 0.0;
        }
        ground_speed(s / n, v, current).map_or(f64::INFINITY, |u| n / u)
    };
    let path = shortest_path(obstacles, start, waypoints, margin, cell, &time)?;
    let mut t: f64 = path.windows(2).map(|s| time(s[1] - s[0])).sum();
    // the capture circle is entered capture_radius before the way-point, on the last leg
    if let [.., a, b] = path[..] {
        let last = b - a;
        let n = last.norm();
        if n > 0.0 {
            t -= time(last * (capture_radius.min(n) / n));
        }
    }
    let t = t.max(0.0);
    t.is_finite()
        .then(|| t + speeding_up_loss(v, a, current, t))
}

/// The least time a vehicle from rest in the water loses against one at speed limit `v` from
/// the start, over its first `min(v/a, horizon)` seconds: `∫ (1 − r(t)) dt`, with `r(t)` the
/// best ratio over directions of the ground speed at `min(v, a·t)` to the one at `v` (see the
/// module's text), by the midpoint rule on 200 steps and 720 directions. `0` when `a` is not
/// finite and positive.
pub fn speeding_up_loss(v: f64, a: f64, current: Vec2, horizon: f64) -> f64 {
    if !(a > 0.0 && a.is_finite() && v > 0.0) {
        return 0.0;
    }
    let t1 = (v / a).min(horizon.max(0.0));
    const STEPS: usize = 200;
    const DIRECTIONS: usize = 720;
    let dirs: Vec<(Vec2, f64)> = (0..DIRECTIONS)
        .filter_map(|k| {
            let th = k as f64 * std::f64::consts::TAU / DIRECTIONS as f64;
            let d = Vec2::new(th.cos(), th.sin());
            ground_speed(d, v, current).map(|g| (d, g))
        })
        .collect();
    let dt = t1 / STEPS as f64;
    (0..STEPS)
        .map(|i| {
            let s = (a * (i as f64 + 0.5) * dt).min(v);
            let r = dirs
                .iter()
                .filter_map(|&(d, g)| ground_speed(d, s, current).map(|gs| gs / g))
                .fold(0.0, f64::max);
            (1.0 - r.min(1.0)) * dt
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound at the tests' usual margin (1 m), capture radius (1 m), default limits and
    /// 0.25 m cells.
    fn bound(obs: &[Obstacle], start: Vec2, heading_deg: f64, goal: Vec2) -> Option<LowerBound> {
        lower_bound(
            obs,
            start,
            heading_deg,
            &[goal],
            1.0,
            1.0,
            &Limits::default(),
            0.25,
        )
    }
    use dcf::Circle;
    use dcf::route::sees;

    fn circle(x: f64, y: f64, r: f64) -> Obstacle {
        Obstacle::Circle(Circle::new(Vec2::new(x, y), r).unwrap())
    }

    /// Open water, a current along the way and across it: the time at the crabbed ground
    /// speed, `29/(v + c)` and `29/√(v² − c²)`, and the loss of speeding up from rest (along
    /// the current `v²/(2a(v + c))`, in still water `v/(2a)`: the drive time of the still-water
    /// bound); the current at the vehicle's own speed across the way closes it.
    #[test]
    fn a_steady_current_speeds_or_slows_the_straight_line() {
        let (v, a, goal) = (1.5, 0.75, [Vec2::new(30.0, 0.0)]);
        let at =
            |c: Vec2, a: f64| current_bound(&[], Vec2::zeros(), &goal, 1.0, 1.0, v, a, c, 0.25);
        let along = at(Vec2::new(0.2, 0.0), f64::INFINITY).unwrap();
        assert!((along - 29.0 / 1.7).abs() < 1e-9, "{along}");
        let loss = at(Vec2::new(0.2, 0.0), a).unwrap() - along;
        assert!((loss - v * v / (2.0 * a * 1.7)).abs() < 1e-4, "{loss}");
        let across = at(Vec2::new(0.0, 0.4), f64::INFINITY).unwrap();
        assert!(
            (across - 29.0 / (v * v - 0.16f64).sqrt()).abs() < 1e-9,
            "{across}"
        );
        // across the way the best direction to gain in is still along the current's own
        let across_loss = at(Vec2::new(0.0, 0.4), a).unwrap() - across;
        assert!(
            (across_loss - v * v / (2.0 * a * 1.9)).abs() < 1e-3,
            "{across_loss}"
        );
        let still = at(Vec2::zeros(), a).unwrap();
        assert!((still - drive_time(29.0, v, a)).abs() < 1e-4, "{still}");
        assert_eq!(at(Vec2::new(0.0, 1.5), a), None);
    }

    /// The bound holds against the vehicle itself: auv-sim's dynamics (eqs 17-18, the robust
    /// profile's limits) driven at full speed command from rest in the water, straight along the
    /// current, across it and against it, reach the capture circle no sooner than the bound, and
    /// within a few tenths of a second of it (the surge lag's own shape).
    #[test]
    fn no_run_of_the_vehicle_from_rest_beats_the_bound() {
        let limits = dcf::GuidanceParams::robust().limits;
        let goal = Vec2::new(40.0, 0.0);
        for c in [
            Vec2::new(0.3, 0.0),
            Vec2::new(0.0, 0.3),
            Vec2::new(-0.3, 0.0),
            Vec2::zeros(),
        ] {
            let bound = current_bound(
                &[],
                Vec2::zeros(),
                &[goal],
                1.0,
                1.0,
                limits.v_max,
                limits.a_max,
                c,
                0.25,
            )
            .unwrap();
            // crab so that the track points at the goal (paper frame: radians from east,
            // counter-clockwise), for the speed the vehicle has or half its limit
            let p = auv_sim::DynamicsParams::default();
            let dt = 0.01;
            let sim = auv_sim::Vehicle::new(&p, dt).unwrap();
            let crab = |x: Vec2, u: f64| {
                let to = (goal - x).normalize();
                let across = (to.x * c.y - to.y * c.x) / u;
                to.y.atan2(to.x) - across.clamp(-1.0, 1.0).asin()
            };
            let mut st =
                auv_sim::VehicleState::at_rest(Vec2::zeros(), crab(Vec2::zeros(), limits.v_max));
            let mut t = 0.0;
            while (st.position - goal).norm() > 1.0 {
                let u = st.surge.y.max(0.5 * limits.v_max);
                let w = auv_sim::heading::heading_control(
                    2.0,
                    crab(st.position, u),
                    st.heading,
                    limits.w_max,
                );
                st = sim.step_in_current(&st, limits.v_max, w, c);
                t += dt;
                assert!(t < 2.0 * bound, "{c:?}: {t} s");
            }
            assert!(t >= bound - 0.02, "{c:?}: {t} s against the bound {bound}");
            assert!(t <= bound + 0.6, "{c:?}: {t} s against the bound {bound}");
        }
    }

    /// A wall across the way, open at both ends, in a current across and against the way: the
    /// bound goes round the wall (longer than the straight line's time in that current), and
    /// is no longer than the still-water shortest path driven in that current (the search
    /// weighs each way by its time, within the grid's error).
    #[test]
    fn round_a_wall_in_a_current_the_bound_is_the_quickest_way() {
        let wall: Vec<Obstacle> = (0..13)
            .map(|k| circle(15.0, -9.0 + 1.5 * k as f64, 0.9))
            .collect();
        let (start, goal) = (Vec2::new(0.0, 2.0), [Vec2::new(30.0, 2.0)]);
        let (v, c) = (1.5, Vec2::new(-0.3, -0.6));
        let still = lower_bound(
            &wall,
            start,
            90.0,
            &goal,
            1.0,
            1.0,
            &Limits::default(),
            0.25,
        )
        .unwrap();
        let t = current_bound(&wall, start, &goal, 1.0, 1.0, v, f64::INFINITY, c, 0.25).unwrap();
        let along = |pts: &[Vec2]| {
            let mut t = 0.0;
            for w in pts.windows(2) {
                let d = w[1] - w[0];
                t += d.norm() / ground_speed(d / d.norm(), v, c).unwrap();
            }
            t
        };
        let straight = along(&[start, goal[0]]) - 1.0 / ground_speed(Vec2::x(), v, c).unwrap();
        let last = *still.path.last().unwrap() - still.path[still.path.len() - 2];
        let still_in_current =
            along(&still.path) - 1.0 / ground_speed(last / last.norm(), v, c).unwrap();
        assert!(t > straight + 1.0, "{t} against {straight}");
        assert!(
            t <= still_in_current * 1.01,
            "{t} against {still_in_current}"
        );
    }

    #[test]
    fn open_water_is_the_straight_line() {
        let lim = Limits::default();
        let b = bound(&[], Vec2::new(0.0, 0.0), 90.0, Vec2::new(30.0, 0.0)).unwrap();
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
        assert!(bound(&wall, Vec2::new(0.0, 0.0), 90.0, Vec2::new(30.0, 0.0)).is_none());
        // heading north, way-point east: a 90 degree turn first
        let b = bound(&[], Vec2::new(0.0, 0.0), 0.0, Vec2::new(30.0, 0.0)).unwrap();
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
