//! Flying a leg as a line: the track point a `lead` ahead along the leg, and the cross-track
//! error, as MOOS-IvP's BHV_Waypoint computes them with `lead` and `lead_damper`.
//!
//! The paper's way-point term (eq 7) pulls the vehicle straight at the way-point, so a vehicle
//! pushed off a survey lane (by an obstacle, a current, a surfacing) cuts the corner back to its
//! end. A lane is flown as a line instead: the way-point term pulls toward the *track point*,
//! the foot of the vehicle on the leg moved `lead` metres along it (never past the way-point's
//! end of the leg). Far off the lane the pull is mostly across it, on it mostly along it.
//! Obstacles keep their terms (eqs 11-16): avoidance still comes first.

use crate::Vec2;
use crate::route::segment_foot;

/// How a leg is followed as a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneFollowing {
    /// How far ahead of the vehicle's foot on the leg the track point is \[m\] (BHV_Waypoint's
    /// `lead`), > 0.
    pub lead: f64,
    /// Within this distance of the leg the lead grows, to three times `lead` on the line
    /// (BHV_Waypoint's `lead_damper`): the vehicle settles on the lane instead of weaving
    /// across it \[m\]; 0: off.
    pub damper: f64,
}

/// Where the vehicle is relative to a leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnLane {
    /// The point the way-point term pulls toward.
    pub track_point: Vec2,
    /// Distance from the vehicle to the leg (to its nearest point, the ends included) \[m\].
    pub cross_track: f64,
    /// The same, signed: positive when the vehicle is to the right of the leg as it is flown
    /// (starboard, looking from its start to its end) \[m\].
    pub cross_track_signed: f64,
    /// The leg still to go from the vehicle's foot on it \[m\].
    pub to_go: f64,
}

impl LaneFollowing {
    /// The track point for a vehicle at `x` on the leg from `from` to `to` (BHV_Waypoint: the
    /// foot Q of `x` on the segment, then `min(|Q − to|, lead·f)` along the leg, with the damper
    /// factor `f = 1 + 2(1 − e/damper)` for a cross-track error `e` below `damper`, else 1).
    pub fn on_lane(&self, from: Vec2, to: Vec2, x: Vec2) -> OnLane {
        let q = segment_foot(x, from, to);
        let e = (x - q).norm();
        let leg = to - from;
        let len = leg.norm();
        let to_go = (to - q).norm();
        let side = if len > 0.0 {
            // paper frame (y north, counter-clockwise): right of the leg is the negative cross
            -(leg.x * (x - from).y - leg.y * (x - from).x) / len
        } else {
            0.0
        };
        let f = if self.damper > 0.0 && e < self.damper {
            1.0 + 2.0 * (1.0 - e / self.damper)
        } else {
            1.0
        };
        let ahead = to_go.min(self.lead * f);
        let track_point = if len > 0.0 {
            q + leg * (ahead / len)
        } else {
            to
        };
        OnLane {
            track_point,
            cross_track: e,
            cross_track_signed: if side < 0.0 { -e } else { e },
            to_go,
        }
    }
}

/// The goal handed to the law for a vehicle at `x` following a lane: in the direction of the
/// track point, as far away as the way-point (so that the law's progress toward its goal, and
/// the fading of obstacles beyond it, are measured as toward the way-point itself).
pub fn lane_goal(x: Vec2, to: Vec2, on: &OnLane) -> Vec2 {
    let u = on.track_point - x;
    let n = u.norm();
    if n > 1e-9 {
        x + u * ((to - x).norm().max(n) / n)
    } else {
        to
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn the_track_point_is_lead_ahead_of_the_foot_and_never_past_the_end() {
        let lane = LaneFollowing {
            lead: 8.0,
            damper: 0.0,
        };
        // a lane north along x = 0, the vehicle 5 m east of it at y = 10
        let on = lane.on_lane(v(0.0, 0.0), v(0.0, 60.0), v(5.0, 10.0));
        assert!((on.track_point - v(0.0, 18.0)).norm() < 1e-12);
        assert_eq!(on.cross_track, 5.0);
        // east of a lane flown north is its right
        assert_eq!(on.cross_track_signed, 5.0);
        assert_eq!(on.to_go, 50.0);
        let west = lane.on_lane(v(0.0, 0.0), v(0.0, 60.0), v(-2.0, 10.0));
        assert_eq!(west.cross_track_signed, -2.0);
        // 3 m from the end: the track point is the end
        let near = lane.on_lane(v(0.0, 0.0), v(0.0, 60.0), v(1.0, 57.0));
        assert!((near.track_point - v(0.0, 60.0)).norm() < 1e-12);
        // before the start: the foot is the start
        let before = lane.on_lane(v(0.0, 0.0), v(0.0, 60.0), v(0.0, -4.0));
        assert!((before.track_point - v(0.0, 8.0)).norm() < 1e-12);
        assert_eq!(before.cross_track, 4.0);
    }

    #[test]
    fn the_damper_lengthens_the_lead_near_the_line() {
        let lane = LaneFollowing {
            lead: 5.0,
            damper: 2.0,
        };
        let on = |e: f64| lane.on_lane(v(0.0, 0.0), v(100.0, 0.0), v(10.0, e));
        // on the line: three times the lead; at the damper's edge and beyond: the lead
        assert!((on(0.0).track_point - v(25.0, 0.0)).norm() < 1e-12);
        assert!((on(1.0).track_point - v(20.0, 0.0)).norm() < 1e-12);
        assert!((on(2.0).track_point - v(15.0, 0.0)).norm() < 1e-12);
        assert!((on(7.0).track_point - v(15.0, 0.0)).norm() < 1e-12);
        // north of a lane flown east is its left
        assert_eq!(on(1.0).cross_track_signed, -1.0);
    }

    #[test]
    fn the_goal_points_at_the_track_point_from_the_way_points_distance() {
        let lane = LaneFollowing {
            lead: 8.0,
            damper: 0.0,
        };
        let (from, to, x) = (v(0.0, 0.0), v(0.0, 60.0), v(6.0, 10.0));
        let on = lane.on_lane(from, to, x);
        let g = lane_goal(x, to, &on);
        assert!(((g - x).norm() - (to - x).norm()).abs() < 1e-9);
        let u = (g - x).normalize();
        let w = (on.track_point - x).normalize();
        assert!((u - w).norm() < 1e-12);
        // a degenerate leg: the way-point itself
        let on = lane.on_lane(to, to, x);
        assert_eq!(on.track_point, to);
    }
}
