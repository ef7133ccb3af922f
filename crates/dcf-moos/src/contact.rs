//! Obstacles on the bus. A `SONAR_CONTACT` or `GIVEN_OBSTACLE` is either a circle
//! `x=,y=,radius=,label=` or a convex polygon `pts={x,y:x,y:...},label=` (MOOS-IvP XYPolygon),
//! with an optional `expires=` (MOOS time after which the contact no longer holds) and an
//! optional `top_depth=` (the depth of its top in metres, positive down: a rock rising from the
//! seabed to there; without it the obstacle spans the water column).

use dcf::{Circle, Obstacle, Polygon, Vec2};
use moos_lite::ivp::{KvError, XYCircle, XYPolygon, format_num, format_pts};

/// One obstacle as read from the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSpec {
    pub obstacle: Obstacle,
    pub label: Option<String>,
    pub expires: Option<f64>,
    /// The depth of its top \[m, positive down\]; None: it spans the water column.
    pub top_depth: Option<f64>,
}

/// `top_depth=`: a depth in `[0, MAX_EXTENT]` metres, or absent.
fn top_of(extras: &[(String, String)]) -> Result<Option<f64>, KvError> {
    match extras
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case("top_depth"))
    {
        None => Ok(None),
        Some((_, v)) => match v.parse::<f64>() {
            Ok(t) if t.is_finite() && (0.0..=MAX_EXTENT).contains(&t) => Ok(Some(t)),
            Ok(t) if t.is_finite() => Err(KvError::OutOfRange {
                what: "top_depth (m, positive down)".into(),
                value: t,
                max: MAX_EXTENT,
            }),
            _ => Err(KvError::BadNumber {
                key: "top_depth".into(),
                value: v.clone(),
            }),
        },
    }
}

fn expires_of(extras: &[(String, String)]) -> Result<Option<f64>, KvError> {
    match extras
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case("expires"))
    {
        None => Ok(None),
        Some((_, v)) => match v.parse::<f64>() {
            Ok(t) if t.is_finite() => Ok(Some(t)),
            _ => Err(KvError::BadNumber {
                key: "expires".into(),
                value: v.clone(),
            }),
        },
    }
}

/// The farthest an obstacle's coordinates or radius may reach \[m\]: 10 000 km, a quarter of
/// the Earth's circumference from the origin. Beyond it a contact is an error, not an obstacle:
/// no sonar sees that far, and squares of such values overflow to infinity in the geometry.
pub const MAX_EXTENT: f64 = 1.0e7;

fn within_extent(what: &str, values: impl IntoIterator<Item = f64>) -> Result<(), KvError> {
    match values.into_iter().find(|v| v.abs() > MAX_EXTENT) {
        Some(value) => Err(KvError::OutOfRange {
            what: format!("{what} (m)"),
            value,
            max: MAX_EXTENT,
        }),
        None => Ok(()),
    }
}

/// Reads a contact string. Polygons must be convex (either orientation); coordinates and radii
/// are at most [`MAX_EXTENT`] (beyond it, [`KvError::OutOfRange`]).
pub fn parse_contact(s: &str) -> Result<ContactSpec, KvError> {
    if s.to_ascii_lowercase().contains("pts=") {
        let p = XYPolygon::parse(s)?;
        within_extent("polygon", p.pts.iter().flat_map(|&(x, y)| [x, y]))?;
        let vertices: Vec<Vec2> = p.pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let poly = Polygon::new(vertices).map_err(|e| KvError::Invalid(format!("polygon: {e}")))?;
        Ok(ContactSpec {
            obstacle: Obstacle::Polygon(poly),
            label: p.label,
            expires: expires_of(&p.extras)?,
            top_depth: top_of(&p.extras)?,
        })
    } else {
        let c = XYCircle::parse(s)?;
        within_extent("circle", [c.x, c.y, c.radius])?;
        let circle = Circle::new(Vec2::new(c.x, c.y), c.radius)
            .map_err(|e| KvError::Invalid(format!("circle: {e}")))?;
        Ok(ContactSpec {
            obstacle: Obstacle::Circle(circle),
            label: c.label,
            expires: expires_of(&c.extras)?,
            top_depth: top_of(&c.extras)?,
        })
    }
}

/// The contact string of an obstacle spanning the water column.
pub fn format_contact(o: &Obstacle, label: &str, expires: Option<f64>) -> String {
    format_contact_in_column(o, label, None, expires)
}

/// The contact string of an obstacle whose top is at `top_depth` \[m\] (None: it spans the
/// water column, and the string has no `top_depth=`).
pub fn format_contact_in_column(
    o: &Obstacle,
    label: &str,
    top_depth: Option<f64>,
    expires: Option<f64>,
) -> String {
    let mut s = match o {
        Obstacle::Circle(c) => format!(
            "x={},y={},radius={},label={label}",
            format_num(c.center.x, 3),
            format_num(c.center.y, 3),
            format_num(c.radius, 3)
        ),
        Obstacle::Polygon(p) => {
            let pts: Vec<(f64, f64)> = p.vertices().iter().map(|v| (v.x, v.y)).collect();
            format!("pts={},label={label}", format_pts(&pts, 3))
        }
    };
    if let Some(t) = top_depth {
        s.push_str(&format!(",top_depth={}", format_num(t, 2)));
    }
    if let Some(t) = expires {
        s.push_str(&format!(",expires={}", format_num(t, 2)));
    }
    s
}

/// A `VIEW_POLYGON` for pMarineViewer (circles as 24-gons).
pub fn view_polygon(o: &Obstacle, label: &str, colour: &str) -> String {
    let pts: Vec<(f64, f64)> = match o {
        Obstacle::Circle(c) => {
            XYCircle {
                x: c.center.x,
                y: c.center.y,
                radius: c.radius,
                label: None,
                extras: vec![],
            }
            .to_polygon(24)
            .pts
        }
        Obstacle::Polygon(p) => p.vertices().iter().map(|v| (v.x, v.y)).collect(),
    };
    format!(
        "pts={},label={label},edge_color={colour},vertex_size=0",
        format_pts(&pts, 2)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_and_polygon_round_trip() {
        let c = parse_contact("x=5,y=-2,radius=1.5,label=rock,expires=1000").unwrap();
        assert_eq!(c.label.as_deref(), Some("rock"));
        assert_eq!(c.expires, Some(1000.0));
        let Obstacle::Circle(ci) = &c.obstacle else {
            panic!()
        };
        assert_eq!((ci.center.x, ci.center.y, ci.radius), (5.0, -2.0, 1.5));
        let again = parse_contact(&format_contact(&c.obstacle, "rock", Some(1000.0))).unwrap();
        assert_eq!(again, c);

        // Clockwise vertices are accepted (and stored counter-clockwise).
        let p = parse_contact("pts={0,0:0,4:4,4:4,0},label=box").unwrap();
        assert!(matches!(p.obstacle, Obstacle::Polygon(_)));
        assert!((p.obstacle.signed_distance(Vec2::new(2.0, 2.0)) + 2.0).abs() < 1e-12);
        let again = parse_contact(&format_contact(&p.obstacle, "box", None)).unwrap();
        assert!((again.obstacle.signed_distance(Vec2::new(7.0, 2.0)) - 3.0).abs() < 1e-9);
    }

    #[test]
    fn a_rock_with_a_top_carries_it_and_one_without_spans_the_column() {
        let c = parse_contact("x=5,y=-2,radius=1.5,label=rock,top_depth=7.5").unwrap();
        assert_eq!(c.top_depth, Some(7.5));
        let s = format_contact_in_column(&c.obstacle, "rock", c.top_depth, Some(10.0));
        assert_eq!(s, "x=5,y=-2,radius=1.5,label=rock,top_depth=7.5,expires=10");
        assert_eq!(parse_contact(&s).unwrap().top_depth, Some(7.5));
        assert_eq!(
            parse_contact("x=5,y=-2,radius=1.5").unwrap().top_depth,
            None
        );
        let p = parse_contact("pts={0,0:0,4:4,4:4,0},top_depth=3").unwrap();
        assert_eq!(p.top_depth, Some(3.0));
        for bad in [
            "x=1,y=1,radius=1,top_depth=-1",
            "x=1,y=1,radius=1,top_depth=deep",
            "x=1,y=1,radius=1,top_depth=nan",
            "x=1,y=1,radius=1,top_depth=1e9",
        ] {
            assert!(parse_contact(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn bad_contacts_are_errors() {
        for s in [
            "x=1,y=2",
            "x=1,y=2,radius=-1",
            "x=nan,y=2,radius=1",
            "pts={0,0:1,1}",
            "pts={0,0:4,0:1,1:4,4:0,4}", // not convex
            "x=1,y=1,radius=1,expires=soon",
            "garbage",
        ] {
            assert!(parse_contact(s).is_err(), "{s}");
        }
    }

    /// Coordinates out to the extent are obstacles; beyond it (the fuzz target's first find:
    /// `y=2.2e162`, whose square is infinite) they are errors that say so.
    #[test]
    fn coordinates_beyond_the_extent_are_errors() {
        assert!(parse_contact("x=-1e7,y=1e7,radius=5").is_ok());
        for s in [
            "x=1,y=2.2e162,radius=0.5",
            "x=1,y=2,radius=2e7",
            "pts={0,0:1e8,0:0,1},label=far",
        ] {
            let e = parse_contact(s).unwrap_err().to_string();
            assert!(e.contains("beyond"), "{s}: {e}");
        }
    }

    #[test]
    fn view_polygon_has_vertices() {
        let c = parse_contact("x=0,y=0,radius=2").unwrap();
        let v = view_polygon(&c.obstacle, "c", "red");
        assert!(v.starts_with("pts={2,0:") && v.contains("label=c"), "{v}");
    }
}
