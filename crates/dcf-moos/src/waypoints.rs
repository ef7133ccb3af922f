//! A way-point list as a MOOS-IvP user writes it: `pts={x,y:x,y:...}` (or the abbreviated
//! `x,y:x,y`), with a list-wide `depth=` or `altitude=` \[m\], or a depth per vertex as its z
//! (`pts={40,8,5:80,0,3}`: MOOS-IvP's seglists carry a z per vertex). pGuideDCF's `waypoints`
//! and `DCF_WAYPOINTS`, and the tools that read its block, read it here.

use dcf::{DepthGoal, Vec2};
use moos_lite::ivp::{parse_kv, parse_pts_z};

/// A way-point list: the points, and what the vertical channel holds on the way to each (None:
/// the guidance leaves the depth to the front seat, and posts no DESIRED_DEPTH).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Waypoints {
    pub points: Vec<Vec2>,
    pub goals: Vec<Option<DepthGoal>>,
}

impl Waypoints {
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Whether any leg has a depth or altitude: the guidance then commands the depth.
    pub fn has_depth(&self) -> bool {
        self.goals.iter().any(Option::is_some)
    }
}

/// Fields of a way-point string that only say how a viewer draws it: ignored.
const VIEW_FIELDS: &[&str] = &[
    "label",
    "active",
    "msg",
    "vertex_color",
    "vertex_size",
    "edge_color",
    "edge_size",
    "label_color",
];

/// Reads a way-point list: `pts={x,y:x,y:...}` (or the abbreviated `x,y:x,y`), with a
/// list-wide `depth=` or `altitude=` \[m\], or a depth per vertex as its z
/// (`pts={40,8,5:80,0,3}`; a vertex's z wins over the list's depth).
pub fn parse_waypoints(s: &str) -> Result<Waypoints, String> {
    let s = s.trim();
    let (pts_spec, depth, altitude) = if s.contains('=') {
        let (mut pts, mut depth, mut altitude) = (None, None, None);
        for (k, v) in parse_kv(s).map_err(|e| e.to_string())? {
            let metres = |key: &str| -> Result<f64, String> {
                v.parse::<f64>()
                    .ok()
                    .filter(|m| m.is_finite() && *m >= 0.0)
                    .ok_or_else(|| format!("`{key}={v}`: metres >= 0"))
            };
            match k.to_ascii_lowercase().as_str() {
                "pts" => pts = Some(v.clone()),
                "depth" => depth = Some(metres("depth")?),
                "altitude" => altitude = Some(metres("altitude")?),
                other if VIEW_FIELDS.contains(&other) => {}
                other => {
                    return Err(format!(
                        "unknown field `{other}` (a way-point list takes pts=, depth= or altitude=)"
                    ));
                }
            }
        }
        (pts.ok_or("no pts={x,y:...}")?, depth, altitude)
    } else {
        (s.to_string(), None, None)
    };
    if depth.is_some() && altitude.is_some() {
        return Err("a list holds a depth or an altitude, not both".into());
    }
    let pts = parse_pts_z(&pts_spec).map_err(|e| e.to_string())?;
    if pts.is_empty() {
        return Err("no way-points".into());
    }
    let list = altitude
        .map(DepthGoal::Altitude)
        .or(depth.map(DepthGoal::Depth));
    let mut w = Waypoints::default();
    for (x, y, z) in pts {
        let goal = match z {
            Some(z) if z.is_finite() && z >= 0.0 => Some(DepthGoal::Depth(z)),
            Some(z) => return Err(format!("a vertex's depth (its z) must be >= 0 m, not {z}")),
            None => list,
        };
        w.points.push(Vec2::new(x, y));
        w.goals.push(goal);
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoint_strings() {
        assert_eq!(parse_waypoints("pts={1,2:3,4}").unwrap().len(), 2);
        assert_eq!(
            parse_waypoints("{1,2}").unwrap().points,
            vec![Vec2::new(1.0, 2.0)]
        );
        assert!(parse_waypoints("pts={}").is_err());
        assert!(parse_waypoints("pts={1,inf}").is_err());
    }

    #[test]
    fn a_list_holds_a_depth_an_altitude_or_a_depth_per_vertex() {
        let w = parse_waypoints("pts={40,8:80,0}, depth=5").unwrap();
        assert_eq!(w.goals, vec![Some(DepthGoal::Depth(5.0)); 2]);
        let w = parse_waypoints("pts={40,8:80,0},altitude=3,label=survey").unwrap();
        assert_eq!(w.goals, vec![Some(DepthGoal::Altitude(3.0)); 2]);
        let w = parse_waypoints("pts={40,8,6:80,0}, depth=5").unwrap();
        assert_eq!(
            w.goals,
            vec![Some(DepthGoal::Depth(6.0)), Some(DepthGoal::Depth(5.0))]
        );
        assert_eq!(
            parse_waypoints("40,8,2:80,0").unwrap().goals[0],
            Some(DepthGoal::Depth(2.0))
        );
        for bad in [
            "pts={40,8}, depth=5, altitude=3",
            "pts={40,8}, depth=-1",
            "pts={40,8}, depth=nan",
            "pts={40,8,-2}",
            "pts={40,8}, speed=2",
            "depth=5",
        ] {
            assert!(parse_waypoints(bad).is_err(), "{bad}");
        }
    }
}
