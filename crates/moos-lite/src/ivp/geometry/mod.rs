//! `XYPolygon`, `XYPoint`, `XYSegList` and circle specs, as MOOS-IvP writes them; and MOOS-IvP's
//! seglist (pattern) and polygon strings read exactly as its `string2SegList` and `string2Poly`
//! read them ([`string_to_seglist`], [`string_to_polygon`]).

mod error;
mod mbutil;
mod object;
mod polygon;
mod seglist;

pub use error::{MAX_SPEC_BYTES, MAX_VERTICES, PatternError};
pub use object::Vertex;
pub use polygon::{ConvexPolygon, PolyFormat, is_convex, string_to_polygon};
pub use seglist::{SegFormat, SegList, string_to_seglist};

use super::kv::{KvError, format_num, num, parse_kv};

/// Reads `{x,y:x,y:...}` (braces optional). Extra fields per vertex (z) are ignored.
pub fn parse_pts(s: &str) -> Result<Vec<(f64, f64)>, KvError> {
    let inner = s.trim();
    let inner = inner
        .strip_prefix('{')
        .map(|r| r.strip_suffix('}'))
        .unwrap_or(Some(inner));
    let Some(inner) = inner else {
        return Err(KvError::BadPoints(s.to_string()));
    };
    let mut pts = Vec::new();
    for v in inner.split(':').map(str::trim).filter(|v| !v.is_empty()) {
        let mut it = v.split(',');
        let (Some(x), Some(y)) = (it.next(), it.next()) else {
            return Err(KvError::BadPoints(s.to_string()));
        };
        pts.push((num("x", x)?, num("y", y)?));
    }
    Ok(pts)
}

/// Writes `{x,y:x,y:...}` with at most `decimals` places.
pub fn format_pts(pts: &[(f64, f64)], decimals: usize) -> String {
    let body: Vec<String> = pts
        .iter()
        .map(|&(x, y)| format!("{},{}", format_num(x, decimals), format_num(y, decimals)))
        .collect();
    format!("{{{}}}", body.join(":"))
}

/// Fields other than the geometry, kept in order (label, colours, expires, ...).
pub type Extras = Vec<(String, String)>;

fn extras_string(extras: &Extras) -> String {
    extras.iter().map(|(k, v)| format!(",{k}={v}")).collect()
}

/// The points, the label and the other fields of a polygon or seglist.
type PointList = (Vec<(f64, f64)>, Option<String>, Extras);

/// The fields shared by polygons and seglists: `pts=` (required), `label=`, and the rest.
fn parse_point_list(s: &str) -> Result<PointList, KvError> {
    let mut pts = None;
    let mut label = None;
    let mut extras = Vec::new();
    for (k, v) in parse_kv(s)? {
        match k.to_ascii_lowercase().as_str() {
            "pts" => pts = Some(parse_pts(&v)?),
            "label" => label = Some(v),
            _ => extras.push((k, v)),
        }
    }
    Ok((pts.ok_or(KvError::Missing("pts"))?, label, extras))
}

/// A polygon: `pts={x,y:x,y:...},label=NAME,...`.
#[derive(Debug, Clone, PartialEq)]
pub struct XYPolygon {
    pub pts: Vec<(f64, f64)>,
    pub label: Option<String>,
    pub extras: Extras,
}

impl XYPolygon {
    pub fn parse(s: &str) -> Result<Self, KvError> {
        let (pts, label, extras) = parse_point_list(s)?;
        if pts.len() < 3 {
            return Err(KvError::Invalid(format!(
                "a polygon needs at least 3 points, got {}",
                pts.len()
            )));
        }
        Ok(XYPolygon { pts, label, extras })
    }

    pub fn spec(&self) -> String {
        let mut s = format!("pts={}", format_pts(&self.pts, 2));
        if let Some(l) = &self.label {
            s.push_str(&format!(",label={l}"));
        }
        s + &extras_string(&self.extras)
    }
}

/// A circle contact: `x=,y=,radius=,label=,...`.
#[derive(Debug, Clone, PartialEq)]
pub struct XYCircle {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    pub label: Option<String>,
    pub extras: Extras,
}

impl XYCircle {
    pub fn parse(s: &str) -> Result<Self, KvError> {
        let (mut x, mut y, mut radius, mut label) = (None, None, None, None);
        let mut extras = Vec::new();
        for (k, v) in parse_kv(s)? {
            match k.to_ascii_lowercase().as_str() {
                "x" => x = Some(num("x", &v)?),
                "y" => y = Some(num("y", &v)?),
                "radius" | "rad" => radius = Some(num("radius", &v)?),
                "label" => label = Some(v),
                _ => extras.push((k, v)),
            }
        }
        let radius = radius.ok_or(KvError::Missing("radius"))?;
        if radius <= 0.0 {
            return Err(KvError::Invalid(format!("radius {radius} is not positive")));
        }
        Ok(XYCircle {
            x: x.ok_or(KvError::Missing("x"))?,
            y: y.ok_or(KvError::Missing("y"))?,
            radius,
            label,
            extras,
        })
    }

    pub fn spec(&self) -> String {
        let mut s = format!(
            "x={},y={},radius={}",
            format_num(self.x, 2),
            format_num(self.y, 2),
            format_num(self.radius, 2)
        );
        if let Some(l) = &self.label {
            s.push_str(&format!(",label={l}"));
        }
        s + &extras_string(&self.extras)
    }

    /// The circle as a polygon of `n` vertices, for viewers that draw polygons.
    pub fn to_polygon(&self, n: usize) -> XYPolygon {
        let pts = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                (
                    self.x + self.radius * a.cos(),
                    self.y + self.radius * a.sin(),
                )
            })
            .collect();
        XYPolygon {
            pts,
            label: self.label.clone(),
            extras: self.extras.clone(),
        }
    }
}

/// A point marker: `x=,y=,label=,...` (VIEW_POINT).
#[derive(Debug, Clone, PartialEq)]
pub struct XYPoint {
    pub x: f64,
    pub y: f64,
    pub label: Option<String>,
    pub extras: Extras,
}

impl XYPoint {
    pub fn spec(&self) -> String {
        let mut s = format!("x={},y={}", format_num(self.x, 2), format_num(self.y, 2));
        if let Some(l) = &self.label {
            s.push_str(&format!(",label={l}"));
        }
        s + &extras_string(&self.extras)
    }
}

/// A polyline: `pts={x,y:x,y},label=,...` (VIEW_SEGLIST, way-point lists).
#[derive(Debug, Clone, PartialEq)]
pub struct XYSegList {
    pub pts: Vec<(f64, f64)>,
    pub label: Option<String>,
    pub extras: Extras,
}

impl XYSegList {
    pub fn parse(s: &str) -> Result<Self, KvError> {
        let (pts, label, extras) = parse_point_list(s)?;
        Ok(XYSegList { pts, label, extras })
    }

    pub fn spec(&self) -> String {
        let mut s = format!("pts={}", format_pts(&self.pts, 2));
        if let Some(l) = &self.label {
            s.push_str(&format!(",label={l}"));
        }
        s + &extras_string(&self.extras)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_round_trip() {
        let p = XYPolygon::parse("pts={0,0:10,0:10,5.5},label=rock,edge_color=red").unwrap();
        assert_eq!(p.pts, vec![(0.0, 0.0), (10.0, 0.0), (10.0, 5.5)]);
        assert_eq!(p.label.as_deref(), Some("rock"));
        assert_eq!(p.spec(), "pts={0,0:10,0:10,5.5},label=rock,edge_color=red");
        assert_eq!(XYPolygon::parse(&p.spec()).unwrap(), p);
    }

    #[test]
    fn bad_polygons_are_errors() {
        assert!(XYPolygon::parse("pts={0,0:1,1},label=a").is_err());
        assert!(XYPolygon::parse("label=a").is_err());
        assert!(XYPolygon::parse("pts={0,0:1,x:2,2}").is_err());
        assert!(XYPolygon::parse("pts={0,0:1,nan:2,2}").is_err());
        assert!(XYPolygon::parse("pts={0,0:1,1:2}").is_err());
    }

    #[test]
    fn circle_parse() {
        let c = XYCircle::parse("x=5,y=-3,radius=2,label=c1,expires=100").unwrap();
        assert_eq!((c.x, c.y, c.radius), (5.0, -3.0, 2.0));
        assert_eq!(c.extras, vec![("expires".to_string(), "100".to_string())]);
        assert_eq!(XYCircle::parse(&c.spec()).unwrap(), c);
        assert!(XYCircle::parse("x=5,y=1,radius=0").is_err());
        assert!(XYCircle::parse("x=5,radius=1").is_err());
        assert!(XYCircle::parse("x=inf,y=0,radius=1").is_err());
    }

    #[test]
    fn seglist_parse() {
        let s = XYSegList::parse("pts={10,0:20,5}").unwrap();
        assert_eq!(s.pts, vec![(10.0, 0.0), (20.0, 5.0)]);
        assert_eq!(s.spec(), "pts={10,0:20,5}");
    }
}
