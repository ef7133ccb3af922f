//! MOOS-IvP's polygon strings, read as its `string2Poly` reads them (`pts={...}`, `x,y:x,y`,
//! `radial::`/`format=radial` and the short `radial:`), and the convex polygon they must make by
//! MOOS-IvP's own rule, with the tests a region needs: `contains` (the boundary inside), the
//! distance to the boundary, a signed distance.

use super::error::{MAX_SPEC_BYTES, MAX_VERTICES, PatternError};
use super::mbutil::{
    atof, atoi, bite_x, is_number, parse_string, parse_string_q, project_exact, remove_white, strip,
};
use super::object::{Obj, Vertex, get_spec, push_abbreviated, read_num};
use super::seglist::{snap_all, standard_fields};

/// Which of MOOS-IvP's polygon forms a spec was read as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolyFormat {
    /// `pts={x,y:x,y:...}` with `key=value` fields.
    Points,
    /// `x,y:x,y:...` (with `label,NAME` style fields).
    Abbreviated,
    /// `radial:: x=, y=, radius=, pts=, ...` or `format=radial, ...`.
    Radial,
    /// `radial: x, y, radius, n[, snap[, label]]`.
    ShortRadial,
}

/// A polygon that is convex by MOOS-IvP's rule (`XYPolygon::determine_convexity`): at least
/// three vertices and, for every edge, every other vertex on one side of its line or on it, at
/// least one off it. The vertices are in the written order, either orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<Vertex>,
    /// The side of each edge (from vertex i to i+1) the polygon lies on, in MOOS's `side` terms.
    sides: Vec<Side>,
    pub label: Option<String>,
    /// `false` for `active=false` (a polygon to erase from a viewer).
    pub active: bool,
    pub format: PolyFormat,
    /// The drawing fields MOOS-IvP's objects keep (`msg`, `source`, colours, sizes, ...), as
    /// written.
    pub params: Vec<(String, String)>,
    /// The fields MOOS-IvP drops without a word, as written.
    pub ignored: Vec<String>,
    /// Where MOOS-IvP silently changed what was written (`pts=8.7` taken as 8, a snap undone
    /// because it would have made the polygon concave, ...), one sentence each.
    pub notes: Vec<String>,
}

/// Where a point lies from the line through an edge, as MOOS's `XYPolygon::side` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Zero,
    One,
    On,
}

/// MOOS's `XYPolygon::side`: which side of the line through (x1, y1)-(x2, y2) the point
/// (x3, y3) is on, from the line's equation y = m·x + b rather than a cross product (so the
/// answers near the line are MOOS-IvP's).
fn side(x1: f64, y1: f64, x2: f64, y2: f64, x3: f64, y3: f64) -> Side {
    if x1 == x2 {
        if y1 == y2 {
            return Side::On;
        }
        if x3 > x1 {
            return Side::Zero;
        }
        if x3 < x1 {
            return Side::One;
        }
        if x3 == x1 {
            return Side::On;
        }
    }
    let m = (y2 - y1) / (x2 - x1);
    let b = y2 - m * x2;
    let y = m * x3 + b;
    if y > y3 {
        Side::Zero
    } else if y < y3 {
        Side::One
    } else {
        Side::On
    }
}

/// The side of every edge, or `None` when the points are not convex by MOOS-IvP's rule.
fn edge_sides(pts: &[(f64, f64)]) -> Option<Vec<Side>> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    (0..n)
        .map(|i| {
            let j = (i + 1) % n;
            let ((x1, y1), (x2, y2)) = (pts[i], pts[j]);
            let mut found = None;
            for (k, &(x3, y3)) in pts.iter().enumerate() {
                if k == i || k == j {
                    continue;
                }
                match (side(x1, y1, x2, y2, x3, y3), found) {
                    (Side::On, _) => {}
                    (s, None) => found = Some(s),
                    (s, Some(f)) if s != f => return None,
                    _ => {}
                }
            }
            found
        })
        .collect()
}

/// Whether the points make a convex polygon by MOOS-IvP's rule (`XYPolygon::is_convex`): a
/// crossing order, a reflex vertex, a repeated vertex or all points on a line are not; extra
/// points on an edge's line are.
pub fn is_convex(points: &[(f64, f64)]) -> bool {
    edge_sides(points).is_some()
}

/// Why the points are not convex, for the error.
fn why_not_convex(pts: &[(f64, f64)]) -> String {
    if pts.len() < 3 {
        return format!("{} vertices, fewer than 3", pts.len());
    }
    let n = pts.len();
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i] == pts[j] {
            return format!("vertices {i} and {j} are the same point");
        }
    }
    if pts
        .iter()
        .all(|&(x, y)| side(pts[0].0, pts[0].1, pts[1].0, pts[1].1, x, y) == Side::On)
    {
        return "every vertex is on one line".into();
    }
    "the edges cross, or a vertex is reflex (concave)".into()
}

/// The distance from (px, py) to the segment (ax, ay)-(bx, by).
fn dist_to_segment(px: f64, py: f64, (ax, ay): (f64, f64), (bx, by): (f64, f64)) -> f64 {
    let (dx, dy) = (bx - ax, by - ay);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((px - ax) * dx + (py - ay) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - (ax + t * dx)).hypot(py - (ay + t * dy))
}

impl ConvexPolygon {
    /// A polygon from its vertices, refused when they are not convex by MOOS-IvP's rule or not
    /// finite.
    pub fn from_points(points: &[(f64, f64)]) -> Result<Self, PatternError> {
        let mut obj = Obj::new();
        for &(x, y) in points {
            obj.push(Vertex::xy(x, y))?;
        }
        let sides = edge_sides(points);
        finish(obj, PolyFormat::Points, sides)
    }

    /// The vertices in order.
    pub fn vertices(&self) -> &[Vertex] {
        &self.vertices
    }

    /// The vertices' `(x, y)`.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.vertices.iter().map(|v| (v.x, v.y)).collect()
    }

    /// Whether (x, y) is inside, as MOOS's `XYPolygon::contains`: for every edge, on the
    /// polygon's side of its line or on the line, so the boundary counts as inside. A vertex is
    /// inside (MOOS-IvP compares a vertex only after the edges before it, where the line test
    /// can miss it by a rounding); a point that is not finite is outside (MOOS-IvP's test would
    /// say inside).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        if !(x.is_finite() && y.is_finite()) {
            return false;
        }
        if self.vertices.iter().any(|v| v.x == x && v.y == y) {
            return true;
        }
        let n = self.vertices.len();
        for i in 0..n {
            let (a, b) = (&self.vertices[i], &self.vertices[(i + 1) % n]);
            let s = side(a.x, a.y, b.x, b.y, x, y);
            if s != Side::On && s != self.sides[i] {
                return false;
            }
        }
        true
    }

    /// The distance from (x, y) to the nearest edge, inside or out (NaN for a point that is not
    /// finite).
    pub fn dist_to_boundary(&self, x: f64, y: f64) -> f64 {
        if !(x.is_finite() && y.is_finite()) {
            return f64::NAN;
        }
        let n = self.vertices.len();
        (0..n)
            .map(|i| {
                let (a, b) = (&self.vertices[i], &self.vertices[(i + 1) % n]);
                dist_to_segment(x, y, (a.x, a.y), (b.x, b.y))
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// [`dist_to_boundary`](Self::dist_to_boundary), negative inside (by
    /// [`contains`](Self::contains)): how far (x, y) is outside.
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        let d = self.dist_to_boundary(x, y);
        if self.contains(x, y) { -d } else { d }
    }

    /// The spec as MOOS-IvP prints a polygon (`XYSegList::get_spec(decimals)`, at most 6
    /// places), for a `VIEW_POLYGON`: `pts={x,y:...}[,active=false][,label=...]` and the drawing
    /// fields.
    pub fn spec(&self, decimals: usize) -> String {
        get_spec(
            &self.vertices,
            false,
            self.active,
            self.label.as_deref(),
            &self.params,
            decimals,
        )
    }
}

/// A reader's object, and the sides of its edges (`None`: not convex).
type Shape = (Obj, Option<Vec<Side>>);

/// A reader's object with the sides of its edges worked out.
fn shape(obj: Obj) -> Shape {
    let sides = edge_sides(&xy(&obj.vertices));
    (obj, sides)
}

/// The polygon a reader's object makes (`sides` from [`edge_sides`] on its vertices), or why it
/// makes none.
fn finish(
    obj: Obj,
    format: PolyFormat,
    sides: Option<Vec<Side>>,
) -> Result<ConvexPolygon, PatternError> {
    if obj.vertices.is_empty() && !obj.active {
        return Err(PatternError::Inactive { label: obj.label });
    }
    obj.check_finite()?;
    let Some(sides) = sides else {
        return Err(PatternError::NotConvex(why_not_convex(&xy(&obj.vertices))));
    };
    Ok(ConvexPolygon {
        vertices: obj.vertices,
        sides,
        label: obj.label,
        active: obj.active,
        format,
        params: obj.params,
        ignored: obj.ignored,
        notes: obj.notes,
    })
}

/// Reads a polygon spec as MOOS-IvP's `string2Poly` does, in its order: standard `pts={...}`
/// (which must be convex); then, when the spec names a format, `format=radial`; then the
/// prefixes `radial::` and `radial:`; last, the abbreviated `x,y:x,y`. Whatever the form, the
/// polygon must be convex (MOOS-IvP's abbreviated reader does not check, but every user of a
/// polygon does). The ellipse, wedge, range-wedge, pylon and oval formats are refused as not
/// supported; so is a spec longer than 64 KiB, of more than 10 000 vertices, or with a number
/// beyond a double. `active=false` without points is [`PatternError::Inactive`].
pub fn string_to_polygon(spec: &str) -> Result<ConvexPolygon, PatternError> {
    if spec.len() > MAX_SPEC_BYTES {
        return Err(PatternError::TooLong {
            len: spec.len(),
            max: MAX_SPEC_BYTES,
        });
    }
    if spec.contains('\0') {
        return Err(PatternError::Nul);
    }
    let s = strip(spec);
    if s.is_empty() {
        return Err(PatternError::Empty);
    }

    // the refusal to report: the named format's, else the pts={} block's, else the last reader's
    let mut standard_error = None;
    let mut obj = Obj::new();
    match standard_fields(s, false, &mut obj) {
        Err(e) if e.is_final() => return Err(e),
        Err(e) => standard_error = Some(e),
        Ok(saw_pts) => {
            let (obj, sides) = shape(obj);
            if sides.is_some() {
                return finish(obj, PolyFormat::Points, sides);
            }
            if !obj.active {
                return Err(PatternError::Inactive { label: obj.label });
            }
            if saw_pts {
                let why = why_not_convex(&xy(&obj.vertices));
                standard_error = Some(PatternError::NotConvex(why));
            }
        }
    }

    let mut named = None;
    if s.contains("format") {
        let no_white = remove_white(s);
        let named_one = |formats: &[&'static str]| {
            formats
                .iter()
                .find(|f| no_white.contains(&format!("format={f}")))
                .map(|f| Err(PatternError::Unsupported(format!("format={f}"))))
        };
        // MOOS-IvP tries these after the others, and their result replaces any other's
        if let Some(refused) = named_one(&["rangewedge", "pylon", "oval"]) {
            return refused;
        }
        let radial_named = no_white.contains("format=radial");
        if !radial_named && let Some(refused) = named_one(&["ellipse", "wedge", "piewedge"]) {
            return refused;
        }
        if radial_named {
            match valid(radial(s), PolyFormat::Radial) {
                Ok(Some(found)) => return found,
                Ok(None) => {}
                Err(e) if e.is_final() => return Err(e),
                Err(e) => named = Some(e),
            }
        }
    }

    if let Some(rest) = s.strip_prefix("radial::") {
        let (obj, sides) = radial(rest)?;
        return finish(obj, PolyFormat::Radial, sides);
    }
    if let Some(rest) = s.strip_prefix("radial:") {
        let (obj, sides) = short_radial(rest)?;
        return finish(obj, PolyFormat::ShortRadial, sides);
    }
    for prefix in [
        "ellipse::",
        "ellipse:",
        "wedge:",
        "piewedge:",
        "rangewedge:",
        "pylon:",
        "oval:",
    ] {
        if s.starts_with(prefix) {
            return Err(PatternError::Unsupported(
                prefix.trim_end_matches(':').into(),
            ));
        }
    }
    match abbreviated(s) {
        Ok(o) if o.valid() => {
            let (obj, sides) = shape(o);
            finish(obj, PolyFormat::Abbreviated, sides)
        }
        Ok(_) => Err(named.or(standard_error).unwrap_or(PatternError::Invalid {
            format: "x,y:x,y",
            reason: "no vertex".into(),
        })),
        Err(e) if e.is_final() => Err(e),
        Err(e) => Err(named.or(standard_error).unwrap_or(e)),
    }
}

/// A reader's answer as the dispatch needs it: the polygon when MOOS-IvP's `valid()` holds
/// (an inactive empty one is valid: an erase), `None` when it does not.
#[allow(clippy::type_complexity)]
fn valid(
    r: Result<Shape, PatternError>,
    format: PolyFormat,
) -> Result<Option<Result<ConvexPolygon, PatternError>>, PatternError> {
    match r {
        Ok((o, sides)) if o.valid() => Ok(Some(finish(o, format, sides))),
        Ok(_) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The abbreviated reader (`stringAbbreviated2Poly`): `x,y[,z]` fields split on `:`, or an
/// object field as `key,value`.
fn abbreviated(s: &str) -> Result<Obj, PatternError> {
    let mut obj = Obj::new();
    for field in parse_string(s, ':') {
        let field = strip(field);
        let (left, rest) = bite_x(field, ',');
        let left = left.to_ascii_lowercase();
        if obj.set_param(&left, rest) {
            continue;
        }
        let (ys, zs) = bite_x(rest, ',');
        push_abbreviated(&mut obj, field, &left, ys, zs)?;
    }
    Ok(obj)
}

/// The vertices of a radial polygon as MOOS-IvP builds them: `n` points `radius` from the
/// centre, the first half a step clockwise of north, clockwise on (the bearing is accumulated
/// step by step while under 360, as MOOS-IvP does); then the snap, undone when it would make the
/// polygon concave.
fn radial_vertices(
    obj: &mut Obj,
    (cx, cy, z): (f64, f64, Option<f64>),
    radius: f64,
    n: f64,
    snap: f64,
) -> Result<Option<Vec<Side>>, PatternError> {
    let delta = 360.0 / n;
    let mut deg = delta / 2.0;
    while deg < 360.0 {
        let (x, y) = project_exact(deg, radius, cx, cy);
        obj.push(Vertex {
            x,
            y,
            z,
            property: String::new(),
        })?;
        deg += delta;
    }
    let sides = edge_sides(&xy(&obj.vertices));
    if snap <= 0.0 {
        return Ok(sides);
    }
    let before = obj.vertices.clone();
    snap_all(obj, snap)?;
    let snapped = edge_sides(&xy(&obj.vertices));
    if sides.is_some() && snapped.is_none() {
        obj.vertices = before;
        obj.notes.push(format!(
            "snap={snap} would make the polygon concave: the snap is undone"
        ));
        return Ok(sides);
    }
    Ok(snapped)
}

fn xy(v: &[Vertex]) -> Vec<(f64, f64)> {
    v.iter().map(|v| (v.x, v.y)).collect()
}

/// The radial reader (`stringRadial2Poly`): `x`, `y`, `radius` (> 0) and `pts` (an integer ≥ 3,
/// `8.7` read as 8) required; `snap` (> 0), `z`, `shiftx`, `shifty` (moving the centre) and the
/// object fields optional. A key it does not know, or a value it does not accept, refuses the
/// spec. Its refusal is an erase when `active=false` came before the refused field.
fn radial(s: &str) -> Result<Shape, PatternError> {
    const F: &str = "radial";
    let mut obj = Obj::new();
    let s = strip(s);
    let (mut x, mut y, mut z, mut radius, mut n) = (None, None, None, None, None);
    let (mut shiftx, mut shifty, mut snap) = (0.0, 0.0, 0.0);
    let (mut bad_radius, mut bad_pts) = (None, None);
    // what MOOS-IvP returns on a refusal: an erase once active=false has been read
    let mut inactive = false;
    let refuse = |e: PatternError, inactive: bool| {
        if inactive && !e.is_final() {
            let mut erase = Obj::new();
            erase.active = false;
            Ok((erase, None))
        } else {
            Err(e)
        }
    };
    for field in parse_string_q(s, ',') {
        let (key, value) = bite_x(field, '=');
        let key = key.to_ascii_lowercase();
        let number = is_number(value);
        let notes = &mut obj.notes;
        match key.as_str() {
            "format" if value != "radial" => {
                return refuse(
                    PatternError::Invalid {
                        format: F,
                        reason: format!("format={value} is not radial"),
                    },
                    inactive,
                );
            }
            "format" => {}
            "x" if number => x = Some(read_num(value, notes)?),
            "y" if number => y = Some(read_num(value, notes)?),
            "z" if number => z = Some(read_num(value, notes)?),
            "shiftx" if number => shiftx = read_num(value, notes)?,
            "shifty" if number => shifty = read_num(value, notes)?,
            "active" if value.eq_ignore_ascii_case("false") => {
                inactive = true;
                obj.active = false;
            }
            "radius" if number => {
                let r = read_num(value, notes)?;
                if r > 0.0 {
                    radius = Some(r);
                } else {
                    bad_radius = Some(format!("radius={value} is not positive"));
                }
            }
            "pts" if number => {
                let count = atoi(value);
                if count > MAX_VERTICES as i64 {
                    return Err(PatternError::TooManyVertices { max: MAX_VERTICES });
                }
                if count >= 3 {
                    if atof(value) != count as f64 {
                        notes.push(format!("pts={value} is taken as {count}"));
                    }
                    n = Some(count);
                } else {
                    bad_pts = Some(format!("pts={value}: fewer than 3 vertices"));
                }
            }
            "snap" if number && read_num(value, &mut Vec::new())? > 0.0 => {
                snap = read_num(value, notes)?;
            }
            _ => {
                if !obj.set_param(&key, value) {
                    let e = if [
                        "x", "y", "z", "shiftx", "shifty", "snap", "active", "radius", "pts",
                    ]
                    .contains(&key.as_str())
                    {
                        PatternError::Invalid {
                            format: F,
                            reason: format!("`{key}={value}` is not accepted"),
                        }
                    } else {
                        PatternError::UnknownKey { format: F, key }
                    };
                    return refuse(e, inactive);
                }
            }
        }
    }
    let missing = |key: &'static str, bad: Option<String>| match bad {
        Some(reason) => PatternError::Invalid { format: F, reason },
        None => PatternError::Missing { format: F, key },
    };
    let (x, y) = match (x, y) {
        (Some(x), Some(y)) => (x, y),
        (None, _) => return refuse(missing("x", None), inactive),
        _ => return refuse(missing("y", None), inactive),
    };
    let Some(radius) = radius else {
        return refuse(missing("radius", bad_radius), inactive);
    };
    let Some(n) = n else {
        return refuse(missing("pts", bad_pts), inactive);
    };
    let centre = (x + shiftx, y + shifty, z);
    let sides = radial_vertices(&mut obj, centre, radius, n as f64, snap)?;
    if sides.is_none() {
        let e = PatternError::NotConvex(why_not_convex(&xy(&obj.vertices)));
        return refuse(e, inactive);
    }
    Ok((obj, sides))
}

/// The short radial reader (`stringShortRadial2Poly`): `x, y, radius, n[, snap[, label]]`,
/// positional and read with `atof` (no number check: `abc` reads as 0, noted); refused when the
/// radius is not positive; a negative snap is 0.
fn short_radial(s: &str) -> Result<Shape, PatternError> {
    const F: &str = "radial:";
    let s = s.strip_prefix("radial:").unwrap_or(s);
    let fields: Vec<&str> = parse_string(s, ',').into_iter().map(strip).collect();
    if !(4..=6).contains(&fields.len()) {
        return Err(PatternError::Invalid {
            format: F,
            reason: format!(
                "{} fields, not x, y, radius, n[, snap[, label]]",
                fields.len()
            ),
        });
    }
    let mut obj = Obj::new();
    let read = |f: &str, obj: &mut Obj| -> Result<f64, PatternError> {
        if is_number(f) {
            return read_num(f, &mut obj.notes);
        }
        let v = atof(f);
        if !v.is_finite() {
            return Err(PatternError::Overflow(format!("`{f}`")));
        }
        obj.notes
            .push(format!("`{f}` is not a number: read as {v}"));
        Ok(v)
    };
    let (x, y) = (read(fields[0], &mut obj)?, read(fields[1], &mut obj)?);
    let (radius, n) = (read(fields[2], &mut obj)?, read(fields[3], &mut obj)?);
    if radius <= 0.0 {
        return Err(PatternError::Invalid {
            format: F,
            reason: format!("radius {radius} is not positive"),
        });
    }
    let mut snap = 0.0;
    if let Some(f) = fields.get(4) {
        snap = read(f, &mut obj)?;
        if snap < 0.0 {
            obj.notes
                .push(format!("snap {snap} is negative: taken as 0"));
            snap = 0.0;
        }
    }
    if let Some(label) = fields.get(5) {
        obj.label = (!label.is_empty()).then(|| label.to_string());
    }
    if n < 0.0 || n > MAX_VERTICES as f64 {
        // a negative count steps the bearing down for ever on MOOS-IvP
        return Err(PatternError::TooManyVertices { max: MAX_VERTICES });
    }
    if n.fract() != 0.0 {
        obj.notes.push(format!(
            "n={n} is not an integer: the bearing steps by 360/{n}"
        ));
    }
    let sides = radial_vertices(&mut obj, (x, y, None), radius, n, snap)?;
    Ok((obj, sides))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn poly(spec: &str) -> ConvexPolygon {
        string_to_polygon(spec).unwrap_or_else(|e| panic!("{spec}: {e}"))
    }

    #[test]
    fn moos_side_test() {
        assert_eq!(side(0.0, 0.0, 0.0, 0.0, 1.0, 1.0), Side::On);
        assert_eq!(side(0.0, 0.0, 0.0, 1.0, 1.0, 0.0), Side::Zero);
        assert_eq!(side(0.0, 0.0, 0.0, 1.0, -1.0, 0.0), Side::One);
        assert_eq!(side(0.0, 0.0, 0.0, 1.0, 0.0, 7.0), Side::On);
        assert_eq!(side(0.0, 0.0, 1.0, 0.0, 5.0, -1.0), Side::Zero);
        assert_eq!(side(0.0, 0.0, 1.0, 0.0, 5.0, 1.0), Side::One);
        assert_eq!(side(0.0, 0.0, 1.0, 1.0, 3.0, 3.0), Side::On);
    }

    #[test]
    fn convexity_by_moos_rule() {
        let square = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)];
        assert!(is_convex(&square));
        let mut ccw = square;
        ccw.reverse();
        assert!(is_convex(&ccw));
        // a mid-edge point on the line is tolerated
        assert!(is_convex(&[
            (0.0, 0.0),
            (5.0, 0.0),
            (10.0, 0.0),
            (10.0, 10.0),
            (0.0, 10.0)
        ]));
        // crossing, reflex, repeated, collinear, too few
        assert!(!is_convex(&[
            (0.0, 0.0),
            (100.0, -50.0),
            (100.0, 0.0),
            (0.0, -50.0)
        ]));
        assert!(!is_convex(&[
            (0.0, 0.0),
            (10.0, 0.0),
            (5.0, 2.0),
            (10.0, 10.0),
            (0.0, 10.0)
        ]));
        assert!(!is_convex(&[
            (0.0, 0.0),
            (10.0, 0.0),
            (10.0, 0.0),
            (0.0, 10.0)
        ]));
        assert!(!is_convex(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]));
        assert!(!is_convex(&[(0.0, 0.0), (1.0, 1.0)]));
        assert!(why_not_convex(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]).contains("line"));
        assert!(why_not_convex(&[(0.0, 0.0), (0.0, 0.0), (2.0, 2.0)]).contains("same point"));
    }

    #[test]
    fn contains_counts_the_boundary() {
        let p = poly("pts={0,0:10,0:10,10:0,10}");
        assert!(p.contains(5.0, 5.0));
        assert!(p.contains(0.0, 0.0));
        assert!(p.contains(10.0, 5.0));
        assert!(p.contains(5.0, 0.0));
        assert!(!p.contains(10.001, 5.0));
        assert!(!p.contains(-1.0, -1.0));
        assert!(!p.contains(f64::NAN, 5.0));
        assert_eq!(p.dist_to_boundary(5.0, 5.0), 5.0);
        assert_eq!(p.dist_to_boundary(13.0, 14.0), 5.0);
        assert_eq!(p.signed_distance(5.0, 2.0), -2.0);
        assert_eq!(p.signed_distance(5.0, -2.0), 2.0);
        assert_eq!(p.signed_distance(5.0, 0.0), 0.0);
        assert!(p.dist_to_boundary(f64::INFINITY, 0.0).is_nan());
    }

    #[test]
    fn standard_and_abbreviated() {
        let p = poly("pts={0,0:100,0:100,-50:0,-50}, label=opregion, edge_color=red");
        assert_eq!(p.format, PolyFormat::Points);
        assert_eq!(p.label.as_deref(), Some("opregion"));
        assert_eq!(
            p.spec(1),
            "pts={0,0:100,0:100,-50:0,-50},label=opregion,edge_color=red"
        );
        let a = poly("label,rock:0,0:10,0:10,10");
        assert_eq!(a.format, PolyFormat::Abbreviated);
        assert_eq!(a.label.as_deref(), Some("rock"));
        // the polygon reader does not take x= prefixes
        assert!(string_to_polygon("pts={x=0,y=0:x=1,y=0:x=0,y=1}").is_err());
        assert!(matches!(
            string_to_polygon("pts={0,0:100,-50:100,0:0,-50}"),
            Err(PatternError::NotConvex(_))
        ));
        assert!(matches!(
            string_to_polygon("0,0:100,-50:100,0:0,-50"),
            Err(PatternError::NotConvex(_))
        ));
        assert!(matches!(
            string_to_polygon("pts={0,0:1,x:1,1}"),
            Err(PatternError::BadPoints(_))
        ));
        assert!(string_to_polygon("").is_err());
    }

    #[test]
    fn inactive_polygons_are_erases() {
        assert_eq!(
            string_to_polygon("label=rock,active=false"),
            Err(PatternError::Inactive {
                label: Some("rock".into())
            })
        );
        assert_eq!(
            string_to_polygon("pts={0,0:1,1},active=false,label=rock"),
            Err(PatternError::Inactive {
                label: Some("rock".into())
            })
        );
        let p = poly("pts={0,0:9,0:0,9},active=false,label=rock");
        assert!(!p.active);
        assert_eq!(p.spec(1), "pts={0,0:9,0:0,9},active=false,label=rock");
        assert_eq!(
            string_to_polygon("format=radial, active=false, x=1"),
            Err(PatternError::Inactive { label: None })
        );
    }

    #[test]
    fn radial_forms() {
        let p = poly("radial:: x=20, y=-80, radius=20, pts=8, snap=1, label=loiter");
        assert_eq!(p.format, PolyFormat::Radial);
        assert_eq!(p.points()[0], (28.0, -62.0));
        assert_eq!(p.vertices().len(), 8);
        assert!(p.contains(20.0, -80.0));
        let q = poly("format=radial, x=0, y=0, radius=10, pts=8.7, z=3, shiftx=5, shifty=-5");
        assert_eq!(q.vertices().len(), 8);
        assert_eq!(q.vertices()[0].z, Some(3.0));
        assert!(q.contains(5.0, -5.0));
        assert_eq!(q.notes, ["pts=8.7 is taken as 8"]);
        for spec in [
            "format=radial, x=0, y=0, radius=10, pts=4, colour=red",
            "format=radial, x=0, y=0, radius=0, pts=4",
            "format=radial, x=0, y=0, radius=10, pts=2",
            "format=radial, x=0, y=0, radius=10, pts=4, snap=0",
            "format=radial, x=0, y=0, radius=10, pts=4, snap=-1",
            "format=radial, x=0, radius=10, pts=4",
            "format=radial, x=a, y=0, radius=10, pts=4",
            "radial:: format=circle, x=0, y=0, radius=10, pts=4",
        ] {
            assert!(string_to_polygon(spec).is_err(), "{spec}");
        }
        assert!(matches!(
            string_to_polygon("format=radial, x=0, y=0, radius=10, pts=4, colour=red"),
            Err(PatternError::UnknownKey { .. })
        ));
        assert_eq!(
            string_to_polygon("format=radial, x=0, y=0, radius=10, pts=20000"),
            Err(PatternError::TooManyVertices { max: MAX_VERTICES })
        );
    }

    #[test]
    fn radial_snap_undone_when_it_would_make_a_concave_polygon() {
        let p = poly("radial:: x=0, y=0, radius=1, pts=16, snap=1");
        assert_eq!(p.vertices().len(), 16);
        assert!(p.points()[0].0.fract() != 0.0);
        assert!(p.notes[0].contains("undone"), "{:?}", p.notes);
    }

    #[test]
    fn short_radial() {
        let p = poly("radial: 20, -80, 20, 8, 1, loiter");
        assert_eq!(p.format, PolyFormat::ShortRadial);
        assert_eq!(
            p.points(),
            poly("radial:: x=20, y=-80, radius=20, pts=8, snap=1").points()
        );
        assert_eq!(p.label.as_deref(), Some("loiter"));
        let q = poly("radial: abc, 0, 10, 6");
        assert_eq!(q.notes.len(), 1, "{:?}", q.notes);
        assert!(poly("radial: 0, 0, 10, 6, -2").notes[0].contains("taken as 0"));
        for spec in [
            "radial: 0, 0, 0, 8",
            "radial: 0, 0, 10",
            "radial: 0, 0, 10, 2",
            "radial: 0, 0, 10, 0",
            "radial: 0, 0, 10, 8, 1, a, b",
        ] {
            assert!(string_to_polygon(spec).is_err(), "{spec}");
        }
        for spec in ["radial: 0, 0, 10, -4", "radial: 0, 0, 10, 1e9"] {
            assert_eq!(
                string_to_polygon(spec),
                Err(PatternError::TooManyVertices { max: MAX_VERTICES }),
                "{spec}"
            );
        }
        assert!(matches!(
            string_to_polygon("radial: inf, 0, 10, 8"),
            Err(PatternError::Overflow(_))
        ));
    }

    #[test]
    fn other_formats_are_not_supported() {
        for spec in [
            "format=ellipse, x=0, y=0, major=10, minor=5, degs=0, pts=12",
            "format=wedge, x=0, y=0, lang=0, rang=90, range=10, pts=8",
            "format=piewedge, x=0, y=0, lang=0, rang=90, range=10, pts=8",
            "format=rangewedge, x=0, y=0, lang=0, rang=90, range_min=1, range_max=2",
            "format=pylon, x1=0, y1=0, x2=10, y2=0, axis_pad=1, perp_pad=1",
            "format=oval, x=0, y=0",
            "format=radial, format=oval, x=0, y=0, radius=10, pts=8",
            "ellipse: 0,0,10,5",
            "wedge: 0,0",
            "pylon: 0,0",
            "oval: 0,0",
        ] {
            assert!(
                matches!(string_to_polygon(spec), Err(PatternError::Unsupported(_))),
                "{spec}"
            );
        }
        // radial wins over a later ellipse in MOOS-IvP's first chain
        assert!(
            string_to_polygon("format=radial, x=0, y=0, radius=10, pts=8, msg=format=ellipse")
                .is_ok()
        );
    }

    #[test]
    fn from_points_and_bounds() {
        let p = ConvexPolygon::from_points(&[(0.0, 0.0), (4.0, 0.0), (0.0, 3.0)]).unwrap();
        assert!(p.contains(1.0, 1.0));
        assert!(ConvexPolygon::from_points(&[(0.0, 0.0), (4.0, 0.0)]).is_err());
        assert!(matches!(
            ConvexPolygon::from_points(&[(0.0, 0.0), (f64::INFINITY, 0.0), (0.0, 3.0)]),
            Err(PatternError::Overflow(_))
        ));
        assert!(matches!(
            string_to_polygon(&"0".repeat(MAX_SPEC_BYTES + 1)),
            Err(PatternError::TooLong { .. })
        ));
        assert_eq!(
            string_to_polygon("pts={0,0:1,0:0,1}\0"),
            Err(PatternError::Nul)
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn radials_are_convex_and_contain_their_centre(
            x in -1e4..1e4f64, y in -1e4..1e4f64, r in 1.0..1e3f64, n in 3usize..200,
            snap in prop_oneof![Just(None), (0.001..0.25f64).prop_map(Some)],
        ) {
            let text = |v: f64| format!("{v:.4}");
            let mut spec = format!("radial:: x={}, y={}, radius={}, pts={n}", text(x), text(y), text(r));
            // a snap of at most a quarter of the radius keeps the centre inside
            if let Some(frac) = snap {
                spec.push_str(&format!(", snap={}", text(frac * r)));
            }
            let p = string_to_polygon(&spec).map_err(|e| TestCaseError::fail(format!("{spec}: {e}")))?;
            let [x, y, r] = [x, y, r].map(|v| text(v).parse::<f64>().unwrap());
            prop_assert!(is_convex(&p.points()));
            prop_assert!(p.contains(x, y), "{} does not contain its centre", spec);
            prop_assert!(p.signed_distance(x, y) <= 0.0);
            prop_assert!(p.vertices().len() == n || p.vertices().len() == n + 1);
            if snap.is_none() {
                for q in p.points() {
                    prop_assert!(((q.0 - x).hypot(q.1 - y) - r).abs() < 1e-6);
                }
            }
        }

        #[test]
        fn random_strings_never_panic(s in ".{0,200}") {
            if let Ok(p) = string_to_polygon(&s) {
                prop_assert!(is_convex(&p.points()));
                prop_assert!(p.vertices().len() <= MAX_VERTICES);
            }
        }

        #[test]
        fn polygon_like_strings_never_panic(
            parts in proptest::collection::vec(
                prop_oneof![
                    Just("format=radial".to_string()), Just("radial::".to_string()),
                    Just("radial:".to_string()), Just("pts={".to_string()), Just("}".to_string()),
                    "(x|y|z|radius|pts|snap|shiftx|shifty|label|active)=-?[0-9.]{0,6}",
                    "-?[0-9]{1,4}(\\.[0-9]{1,3})?", Just(",".to_string()), Just(":".to_string()),
                ],
                0..30,
            ),
            probe in (-100.0..100.0f64, -100.0..100.0f64),
        ) {
            let spec = parts.concat();
            if let Ok(p) = string_to_polygon(&spec) {
                prop_assert!(is_convex(&p.points()));
                let d = p.signed_distance(probe.0, probe.1);
                prop_assert!(d.is_finite());
                prop_assert_eq!(d <= 0.0, p.contains(probe.0, probe.1) || d == 0.0);
            }
        }

        #[test]
        fn polygons_round_trip_through_spec(
            x in -1e5..1e5f64, y in -1e5..1e5f64, r in 1.0..1e3f64, n in 3usize..40,
        ) {
            let p = poly(&format!("radial:: x={x:.3}, y={y:.3}, radius={r:.3}, pts={n}, snap=0.001"));
            let back = poly(&p.spec(6));
            prop_assert_eq!(back.vertices().len(), p.vertices().len());
            for (a, b) in back.points().iter().zip(p.points()) {
                prop_assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9);
            }
        }
    }
}
