//! The mission's plan against the safety envelope: every way-point and the return point inside
//! the operating region, every leg's depth within the maximum depth, and the planned duration
//! within the time limit. Pure: the numbers in, the checks out.

use dcf::{DepthGoal, Vec2};
use p_safety_envelope::region::ConvexRegion;

use crate::Check;

/// What the guidance will fly.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The way-points in order (the pattern's points), and each one's depth goal.
    pub points: Vec<Vec2>,
    pub goals: Vec<Option<DepthGoal>>,
    /// Home at the end, if the mission returns.
    pub home: Option<Vec2>,
    /// \[m/s\]: the cruise speed.
    pub speed: f64,
    /// \[s\]: a surfacing for a fix this often while submerged (0: never), how long at most at
    /// the surface, and the speed of the ascent \[m/s\].
    pub surface_period: f64,
    pub max_time_at_surface: f64,
    pub ascent_speed: f64,
}

/// What the envelope allows.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    pub region: Option<ConvexRegion>,
    /// \[m\], 0: off.
    pub max_depth: f64,
    /// \[s\], 0: off.
    pub max_time: f64,
}

/// How long the plan takes, and how it was reckoned.
#[derive(Debug, Clone, PartialEq)]
pub struct Duration {
    pub seconds: f64,
    pub path_m: f64,
    pub surfacings: usize,
}

/// \[m\]: the depth a leg at an altitude is reckoned at for the time of a surfacing (the
/// seabed under it is not known here).
pub const ALTITUDE_DEPTH: f64 = 10.0;

/// The deepest a goal asks for (an altitude asks for no depth of its own).
fn depth_of(goal: &Option<DepthGoal>) -> f64 {
    match goal {
        Some(DepthGoal::Depth(d)) => *d,
        _ => 0.0,
    }
}

impl Plan {
    /// The path from the first way-point through the rest (and home), the time to fly it at
    /// the cruise speed, and the surfacings its period asks for on the way: each an ascent
    /// and a dive from the deepest leg at `ascent_speed`, and the most time at the surface.
    pub fn duration(&self) -> Duration {
        let mut pts = self.points.clone();
        pts.extend(self.home);
        let path_m: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let fly = path_m / self.speed.max(0.01);
        // a leg at an altitude dives to wherever the seabed puts it: taken at ALTITUDE_DEPTH
        let submerged = self
            .goals
            .iter()
            .any(|g| matches!(g, Some(DepthGoal::Altitude(_))) || depth_of(g) > 0.0);
        let deepest = self
            .goals
            .iter()
            .map(|g| match g {
                Some(DepthGoal::Altitude(_)) => ALTITUDE_DEPTH,
                g => depth_of(g),
            })
            .fold(0.0, f64::max);
        let surfacings = if self.surface_period > 0.0 && submerged {
            (fly / self.surface_period).floor() as usize
        } else {
            0
        };
        let up_down = 2.0 * deepest / self.ascent_speed.max(0.05);
        Duration {
            seconds: fly + surfacings as f64 * (up_down + self.max_time_at_surface),
            path_m,
            surfacings,
        }
    }
}

/// The checks of the plan against the envelope: `region`, `depth` and `duration`.
pub fn check(plan: &Plan, env: &Envelope) -> Vec<Check> {
    let mut out = Vec::new();
    match &env.region {
        None => out.push(Check::pass(
            "region",
            "no operating region in pSafetyEnvelope's block: not checked",
        )),
        Some(r) => {
            let mut outside: Vec<String> = Vec::new();
            let named = plan
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("way-point {i}"), *p))
                .chain(plan.home.map(|h| ("the return point".to_string(), h)));
            for (name, p) in named {
                if !r.contains(p.x, p.y) {
                    outside.push(format!(
                        "{name} ({:.1},{:.1}) is {:.1} m outside",
                        p.x,
                        p.y,
                        -r.inside_distance(p.x, p.y)
                    ));
                }
            }
            if outside.is_empty() {
                let least = plan
                    .points
                    .iter()
                    .chain(plan.home.iter())
                    .map(|p| r.inside_distance(p.x, p.y))
                    .fold(f64::INFINITY, f64::min);
                out.push(Check::pass(
                    "region",
                    format!(
                        "{} way-points{} inside the operating region (the nearest {least:.1} m from its edge)",
                        plan.points.len(),
                        if plan.home.is_some() { " and home" } else { "" }
                    ),
                ));
            } else {
                let n = outside.len();
                let mut shown: Vec<String> = outside.into_iter().take(3).collect();
                if n > 3 {
                    shown.push(format!("{} more", n - 3));
                }
                out.push(Check::fail(
                    "region",
                    format!("the mission leaves the operating region: {}", shown.join("; ")),
                    "move the pattern inside OP_REGION, or widen the region (pSafetyEnvelope's region)",
                ));
            }
        }
    }
    let deepest = plan.goals.iter().map(depth_of).fold(0.0, f64::max);
    let altitudes: Vec<f64> = plan
        .goals
        .iter()
        .filter_map(|g| match g {
            Some(DepthGoal::Altitude(a)) => Some(*a),
            _ => None,
        })
        .collect();
    let deepest_text = if altitudes.is_empty() {
        format!("the deepest leg {deepest:.1} m")
    } else {
        format!(
            "legs at {:.1} m above the seabed (the seabed sets their depth; the envelope and the guidance's max_depth bound it), the deepest depth leg {deepest:.1} m",
            altitudes.iter().copied().fold(f64::INFINITY, f64::min)
        )
    };
    if env.max_depth > 0.0 && deepest > env.max_depth {
        out.push(Check::fail(
            "depth",
            format!(
                "a leg at {deepest:.1} m, deeper than the envelope's max_depth {:.1} m",
                env.max_depth
            ),
            "raise the leg's depth= or the envelope's max_depth (ENVELOPE_MAX_DEPTH)",
        ));
    } else {
        out.push(Check::pass(
            "depth",
            if env.max_depth > 0.0 {
                format!("{deepest_text}, within max_depth {:.1} m", env.max_depth)
            } else {
                format!("{deepest_text} (no max_depth)")
            },
        ));
    }
    let d = plan.duration();
    let how = format!(
        "{:.0} s planned ({:.0} m at {:.2} m/s, {} surfacings)",
        d.seconds, d.path_m, plan.speed, d.surfacings
    );
    if env.max_time > 0.0 && d.seconds > env.max_time {
        out.push(Check::fail(
            "duration",
            format!("{how}, over the envelope's max_time {:.0} s", env.max_time),
            "shorten the pattern, or raise max_time (MAX_MISSION_TIME)",
        ));
    } else {
        out.push(Check::pass(
            "duration",
            if env.max_time > 0.0 {
                format!("{how}, within max_time {:.0} s", env.max_time)
            } else {
                format!("{how} (no max_time)")
            },
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan {
            points: vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 100.0)],
            goals: vec![Some(DepthGoal::Depth(5.0)); 2],
            home: Some(Vec2::new(0.0, 0.0)),
            speed: 1.0,
            surface_period: 60.0,
            max_time_at_surface: 30.0,
            ascent_speed: 1.0,
        }
    }

    fn envelope(max_y: f64) -> Envelope {
        Envelope {
            region: Some(
                ConvexRegion::new(vec![
                    (-10.0, -10.0),
                    (10.0, -10.0),
                    (10.0, max_y),
                    (-10.0, max_y),
                ])
                .unwrap(),
            ),
            max_depth: 10.0,
            max_time: 400.0,
        }
    }

    #[test]
    fn the_duration_counts_the_path_and_the_surfacings() {
        let d = plan().duration();
        // 200 m at 1 m/s, 3 surfacings of 2 x 5 m at 1 m/s and 30 s at the surface
        assert_eq!((d.path_m, d.surfacings), (200.0, 3));
        assert!((d.seconds - (200.0 + 3.0 * 40.0)).abs() < 1e-9);
    }

    #[test]
    fn a_plan_inside_passes_and_one_that_leaves_fails_with_the_point() {
        let ok = check(&plan(), &envelope(110.0));
        assert!(ok.iter().all(|c| c.ok), "{ok:?}");
        let out = check(&plan(), &envelope(90.0));
        let region = out.iter().find(|c| c.name == "region").unwrap();
        assert!(!region.ok);
        assert!(
            region
                .detail
                .contains("way-point 1 (0.0,100.0) is 10.0 m outside"),
            "{}",
            region.detail
        );
        let mut deep = plan();
        deep.goals[1] = Some(DepthGoal::Depth(12.0));
        let mut long = envelope(110.0);
        long.max_time = 300.0;
        let out = check(&deep, &long);
        assert!(!out.iter().find(|c| c.name == "depth").unwrap().ok);
        assert!(!out.iter().find(|c| c.name == "duration").unwrap().ok);
    }
}
