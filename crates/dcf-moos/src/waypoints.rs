//! A way-point list as a MOOS-IvP user writes it: `pts={x,y:x,y:...}` (or the abbreviated
//! `x,y:x,y`), with a list-wide `depth=` or `altitude=` \[m\], or a depth per vertex as its z
//! (`pts={40,8,5:80,0,3}`: MOOS-IvP's seglists carry a z per vertex). pGuideDCF's `waypoints`
//! and `DCF_WAYPOINTS`, and the tools that read its block, read it here.

use dcf::{DepthGoal, Vec2};
use moos_lite::ivp::string_to_seglist;

/// A way-point list: the points, and what the vertical channel holds on the way to each (None:
/// the guidance leaves the depth to the front seat, and posts no DESIRED_DEPTH).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Waypoints {
    pub points: Vec<Vec2>,
    pub goals: Vec<Option<DepthGoal>>,
    /// Where the string said something that MOOS-IvP reads otherwise than it looks (a pattern's
    /// `degs` below 1 taken as 0, a width of 0 taken as the default, ...): said as warnings.
    pub notes: Vec<String>,
    /// A pattern of lanes (MOOS-IvP's lawnmower): way-points 0-1, 2-3, ... are its lanes, the
    /// legs between them turns.
    pub lanes: bool,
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

/// Splits `s` at its top-level commas (not those inside `{...}` or quotes), as MOOS-IvP's
/// `parseStringQ` does.
fn top_level_fields(s: &str) -> Vec<&str> {
    let (mut out, mut depth, mut quoted, mut start) = (Vec::new(), 0usize, false, 0);
    for (i, c) in s.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '{' if !quoted => depth += 1,
            '}' if !quoted => depth = depth.saturating_sub(1),
            ',' if !quoted && depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// Reads a way-point list: any of MOOS-IvP's seglist strings (`pts={x,y:x,y:...}`, the
/// abbreviated `x,y:x,y`, `format=lawnmower, ...`, `format=bowtie, ...`: the points MOOS-IvP's
/// `string2SegList` gives, moos_lite::ivp::string_to_seglist), with a list-wide `depth=` or
/// `altitude=` \[m\] of its own, or a depth per vertex as its z (`pts={40,8,5:80,0,3}`; a
/// vertex's z wins over the list's depth). Where MOOS-IvP silently drops a field, this refuses
/// it (a misspelt key must not fly a survey at the wrong place); where it silently reads a value
/// otherwise than written, [`Waypoints::notes`] says so.
pub fn parse_waypoints(s: &str) -> Result<Waypoints, String> {
    let s = s.trim();
    // `{x,y:...}` alone: the points of pts={...}
    let owned;
    let s = if s.starts_with('{') {
        owned = format!("pts={s}");
        owned.as_str()
    } else {
        s
    };
    let (mut depth, mut altitude) = (None, None);
    let mut rest: Vec<&str> = Vec::new();
    for field in top_level_fields(s) {
        let (k, v) = field.split_once('=').unwrap_or((field, ""));
        let metres = |key: &str| -> Result<f64, String> {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|m| m.is_finite() && *m >= 0.0)
                .ok_or_else(|| format!("`{key}={}`: metres >= 0", v.trim()))
        };
        match k.trim().to_ascii_lowercase().as_str() {
            "depth" => depth = Some(metres("depth")?),
            "altitude" => altitude = Some(metres("altitude")?),
            _ => rest.push(field),
        }
    }
    if depth.is_some() && altitude.is_some() {
        return Err("a list holds a depth or an altitude, not both".into());
    }
    let spec = rest.join(",");
    let seg = string_to_seglist(&spec).map_err(|e| e.to_string())?;
    if let Some(f) = seg.ignored.first() {
        return Err(format!(
            "unknown field `{f}` (a way-point list is a MOOS-IvP seglist: pts={{...}} or format=lawnmower|bowtie, ..., with depth= or altitude=)"
        ));
    }
    if !seg.active || seg.vertices.is_empty() {
        return Err("no way-points".into());
    }
    let list = altitude
        .map(DepthGoal::Altitude)
        .or(depth.map(DepthGoal::Depth));
    let mut w = Waypoints {
        notes: seg.notes.clone(),
        lanes: seg.lanes,
        ..Waypoints::default()
    };
    for v in &seg.vertices {
        let goal = match v.z {
            Some(z) if z.is_finite() && z >= 0.0 => Some(DepthGoal::Depth(z)),
            Some(z) => return Err(format!("a vertex's depth (its z) must be >= 0 m, not {z}")),
            None => list,
        };
        w.points.push(Vec2::new(v.x, v.y));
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

    #[test]
    fn a_pattern_is_a_list_as_moos_ivp_reads_it() {
        let w = parse_waypoints(
            "format=lawnmower, x=0, y=-40, width=100, height=60, lane_width=10, rows=north-south, degs=0, altitude=4",
        )
        .unwrap();
        // MOOS-IvP's own points (shared/dive/seglist-vectors.jsonl)
        assert_eq!(w.len(), 22);
        for (i, (x, y)) in [(-50.0, -10.0), (-50.0, -70.0), (-40.0, -70.0)]
            .iter()
            .enumerate()
        {
            assert!(
                (w.points[i] - Vec2::new(*x, *y)).norm() < 1e-9,
                "{}",
                w.points[i]
            );
        }
        assert!(w.lanes);
        assert_eq!(w.goals, vec![Some(DepthGoal::Altitude(4.0)); 22]);
        // what MOOS-IvP reads otherwise than written is said
        let w = parse_waypoints(
            "format=lawnmower, x=0, y=0, width=40, height=20, lane_width=10, rows=ns, degs=-30",
        )
        .unwrap();
        assert!(!w.notes.is_empty(), "degs -30 is taken as 0");
        let w = parse_waypoints(
            "format=bowtie, x=0, y=0, wid1=5, wid2=20, wid3=40, height=30, depth=3",
        )
        .unwrap();
        assert_eq!(w.len(), 10);
        assert!(!w.lanes);
        // drawing fields are fine; a misspelt key is refused, where MOOS-IvP would drop it
        assert!(parse_waypoints("pts={1,2:3,4},label=a,edge_color=white").is_ok());
        assert!(
            parse_waypoints("format=lawnmower, x=0, y=0, width=40, height=20, lane_widht=10")
                .is_err()
        );
        assert!(
            parse_waypoints(
                "format=lawnmower, x=0, y=0, width=40, height=20, lane_width=10, colour=red"
            )
            .is_err()
        );
    }
}
