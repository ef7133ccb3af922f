//! MOOS-IvP's seglist strings, read as its `string2SegList` reads them: `pts={x,y:...}`, the
//! abbreviated `x,y:x,y`, and the patterns `format=lawnmower` (its `XYPatternBlock`),
//! `format=bowtie` and `zigzag:`. The same spec gives the same points, and what MOOS-IvP refuses
//! is refused, with the reason.

use super::error::{MAX_SPEC_BYTES, MAX_VERTICES, PatternError};
use super::mbutil::{
    angle360, bite, bite_x, is_boolean, is_number, parse_string, parse_string_q, project,
    project_exact, rel_ang, remove_white, snap_to_step, strip,
};
use super::object::{Obj, Vertex, get_spec, push_abbreviated, read_num, read_pts_block};

/// Which of MOOS-IvP's seglist forms a spec was read as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegFormat {
    /// `pts={x,y:x,y:...}` with `key=value` fields.
    Points,
    /// `x,y:x,y:...` (with `label,NAME` style fields).
    Abbreviated,
    /// `format=lawnmower, x=, y=, width=, height=, lane_width=, ...`.
    Lawnmower,
    /// `format=bowtie, x=, y=, wid1=, wid2=, wid3=, height=, ...`.
    Bowtie,
    /// `zigzag: x, y, angle, length, period, amplitude[, snap]`.
    Zigzag,
}

/// A seglist as MOOS-IvP reads it: the vertices in order, and what the spec said besides.
#[derive(Debug, Clone, PartialEq)]
pub struct SegList {
    pub vertices: Vec<Vertex>,
    pub label: Option<String>,
    /// `false` for `active=false`: a request to erase the drawing with this label (then the
    /// seglist may have no vertex).
    pub active: bool,
    pub format: SegFormat,
    /// A lawnmower's: vertices 0-1, 2-3, ... are the lanes, the others the turns between them.
    pub lanes: bool,
    /// The drawing fields MOOS-IvP's objects keep (`msg`, `source`, colours, sizes, ...), as
    /// written.
    pub params: Vec<(String, String)>,
    /// The fields MOOS-IvP drops without a word (unknown keys, unusable values), as written.
    pub ignored: Vec<String>,
    /// Where MOOS-IvP silently changed what was written (a lawnmower's `degs` below 1 taken as
    /// 0, `rows=xx` taken as `ew`, a width of 0 taken as the default 40, ...), one sentence each.
    pub notes: Vec<String>,
}

impl SegList {
    /// The vertices' `(x, y)`.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.vertices.iter().map(|v| (v.x, v.y)).collect()
    }

    /// The spec as MOOS's `XYSegList::get_spec(decimals)` prints it (at most 6 places), for a
    /// `VIEW_SEGLIST`: `pts={x,y[,z]:...}[,tags={0:1:lane#...}][,active=false][,label=...]` and
    /// the drawing fields.
    pub fn spec(&self, decimals: usize) -> String {
        get_spec(
            &self.vertices,
            self.lanes,
            self.active,
            self.label.as_deref(),
            &self.params,
            decimals,
        )
    }
}

/// Reads a seglist spec as MOOS-IvP's `string2SegList` does. The readers are tried in its
/// order: standard `pts={...}`; then, when the spec names a format, `format=zigzag` (always
/// refused), `format=lawnmower` or `format=bowtie`; then a `zigzag:` or `lawnmower:` prefix;
/// last, the abbreviated `x,y:x,y`. A spec is refused when no reader gives a vertex (unless it
/// says `active=false`), and always when it is longer than 64 KiB, would have more than 10 000
/// vertices, or holds a number beyond a double.
pub fn string_to_seglist(spec: &str) -> Result<SegList, PatternError> {
    if spec.len() > MAX_SPEC_BYTES {
        return Err(PatternError::TooLong {
            len: spec.len(),
            max: MAX_SPEC_BYTES,
        });
    }
    if spec.contains('\0') {
        return Err(PatternError::Nul);
    }
    if strip(spec).is_empty() {
        return Err(PatternError::Empty);
    }
    let (obj, format) = dispatch(spec)?;
    obj.check_finite()?;
    Ok(SegList {
        vertices: obj.vertices,
        label: obj.label,
        active: obj.active,
        format,
        lanes: format == SegFormat::Lawnmower,
        params: obj.params,
        ignored: obj.ignored,
        notes: obj.notes,
    })
}

/// A reader's answer: an object (maybe empty), or why it refused.
type Read = Result<Obj, PatternError>;

/// The first valid reading in MOOS-IvP's order; else the refusal that best says why.
fn dispatch(spec: &str) -> Result<(Obj, SegFormat), PatternError> {
    // the refusal to report: the named format's, else the pts={} block's, else the last reader's
    let mut named: Option<PatternError> = None;
    let mut standard_error: Option<PatternError> = None;
    match standard(spec) {
        Ok((o, _)) if o.valid() => return Ok((o, SegFormat::Points)),
        Ok((_, true)) => {
            standard_error = Some(PatternError::BadPoints("no vertex in pts={}".into()));
        }
        Ok((_, false)) => {}
        Err(e) if e.is_final() => return Err(e),
        Err(e) => standard_error = Some(e),
    }

    if spec.contains("format") {
        let no_white = remove_white(spec);
        let tried = if no_white.contains("format=zigzag") {
            Some((zigzag_format(spec), SegFormat::Zigzag))
        } else if no_white.contains("format=lawnmower") {
            Some((lawnmower(spec), SegFormat::Lawnmower))
        } else if no_white.contains("format=bowtie") {
            Some((bowtie(spec), SegFormat::Bowtie))
        } else {
            None
        };
        if let Some((r, format)) = tried {
            match take(r, format) {
                Ok(Some(found)) => return Ok(found),
                Ok(None) => named = Some(no_vertex(format)),
                Err(e) if e.is_final() => return Err(e),
                Err(e) => named = Some(e),
            }
        }
    }

    let prefixed = if let Some(rest) = spec.strip_prefix("zigzag:") {
        Some((zigzag(rest), SegFormat::Zigzag))
    } else {
        spec.strip_prefix("lawnmower:")
            .map(|rest| (lawnmower(rest), SegFormat::Lawnmower))
    };
    let (last, format) = prefixed.unwrap_or_else(|| (abbreviated(spec), SegFormat::Abbreviated));
    let last_error = match take(last, format) {
        Ok(Some(found)) => return Ok(found),
        Ok(None) => no_vertex(format),
        Err(e) if e.is_final() => return Err(e),
        Err(e) => e,
    };
    Err(named.or(standard_error).unwrap_or(last_error))
}

/// A reader's answer as the dispatch needs it: the object when it is valid, `None` when it is
/// not (refused without a reason), or the reader's refusal.
fn take(r: Read, format: SegFormat) -> Result<Option<(Obj, SegFormat)>, PatternError> {
    match r {
        Ok(o) if o.valid() => Ok(Some((o, format))),
        Ok(_) => Ok(None),
        Err(e) => Err(e),
    }
}

fn no_vertex(format: SegFormat) -> PatternError {
    PatternError::Invalid {
        format: format_name(format),
        reason: "no vertex".into(),
    }
}

fn format_name(format: SegFormat) -> &'static str {
    match format {
        SegFormat::Points => "pts",
        SegFormat::Abbreviated => "x,y:x,y",
        SegFormat::Lawnmower => "lawnmower",
        SegFormat::Bowtie => "bowtie",
        SegFormat::Zigzag => "zigzag",
    }
}

/// The standard reader (`stringStandard2SegList`): `key=value` fields in any order (keys
/// case-sensitive, unknown ones ignored), `pts={...}` blocks appended. Also says whether a
/// `pts` key was seen.
pub(super) fn standard_fields(
    spec: &str,
    xyz_prefix: bool,
    obj: &mut Obj,
) -> Result<bool, PatternError> {
    let mut saw_pts = false;
    let mut rest = spec;
    while !rest.is_empty() {
        let (left, r) = bite_x(rest, '=');
        rest = r;
        if left == "pts" {
            saw_pts = true;
            let (block, r) = bite_x(rest, '}');
            rest = r;
            let Some(inside) = block.strip_prefix('{') else {
                return Err(PatternError::BadPoints(if block.is_empty() {
                    "empty".into()
                } else {
                    format!("`{block}` does not begin with {{")
                }));
            };
            if !rest.is_empty() {
                match rest.strip_prefix(',') {
                    Some(r) => rest = r,
                    None => {
                        return Err(PatternError::BadPoints(format!(
                            "`{rest}` after the }} is not after a comma"
                        )));
                    }
                }
            }
            read_pts_block(inside, xyz_prefix, obj)?;
        } else {
            let (right, r) = bite_x(rest, ',');
            rest = r;
            obj.set_or_ignore(left, right);
        }
    }
    Ok(saw_pts)
}

fn standard(spec: &str) -> Result<(Obj, bool), PatternError> {
    let mut obj = Obj::new();
    let saw_pts = standard_fields(spec, true, &mut obj)?;
    Ok((obj, saw_pts))
}

/// The abbreviated reader (`stringAbbreviated2SegList`): `x,y[,z]` fields split on `:`, or an
/// object field as `key,value`; no vertex property. A leading `pts:` or `points:` is dropped.
fn abbreviated(spec: &str) -> Read {
    let spec = spec.strip_prefix("pts:").unwrap_or(spec);
    let spec = spec.strip_prefix("points:").unwrap_or(spec);
    let mut obj = Obj::new();
    for field in parse_string(spec, ':') {
        let field = strip(field);
        let (left, rest) = bite(field, ',');
        let left = strip(left).to_ascii_lowercase();
        let rest = strip(rest);
        if obj.set_param(&left, rest) {
            continue;
        }
        let (ys, zs) = bite(rest, ',');
        let (ys, zs) = (strip(ys), strip(zs));
        push_abbreviated(&mut obj, field, &left, ys, zs)?;
    }
    Ok(obj)
}

/// `format=zigzag, ...`: MOOS-IvP hands the whole spec to its positional zigzag reader, which
/// wants every field a number, so it is always refused.
fn zigzag_format(spec: &str) -> Read {
    match zigzag(spec) {
        Ok(o) => Ok(o),
        Err(PatternError::NotANumber { .. } | PatternError::Invalid { .. }) => {
            Err(PatternError::Invalid {
                format: "zigzag",
                reason: "MOOS-IvP refuses `format=zigzag`: write `zigzag: x, y, angle, length, \
                         period, amplitude[, snap]`"
                    .into(),
            })
        }
        Err(e) => Err(e),
    }
}

/// The zigzag reader (`stringZigZag2SegList`): `x, y, angle, length, period, amplitude[,
/// snap]`, every field a number; period, amplitude and length positive, snap not negative
/// (default 0.0001). Vertex 0 is the start; then one vertex a quarter period along the axis and
/// `amplitude` to its left, then half a period on and to the right, and so on while under
/// `length`.
fn zigzag(spec: &str) -> Read {
    let spec = spec.strip_prefix("zigzag:").unwrap_or(spec);
    let fields = parse_string(spec, ',');
    if !(6..=7).contains(&fields.len()) {
        return Err(PatternError::Invalid {
            format: "zigzag",
            reason: format!(
                "{} fields, not x, y, angle, length, period, amplitude[, snap]",
                fields.len()
            ),
        });
    }
    const NAMES: [&str; 7] = ["x", "y", "angle", "length", "period", "amplitude", "snap"];
    let mut obj = Obj::new();
    let mut v = [0.0; 7];
    v[6] = 0.0001;
    if let Some(i) = fields.iter().position(|f| !is_number(f)) {
        return Err(PatternError::NotANumber {
            format: "zigzag",
            key: NAMES[i].into(),
            value: strip(fields[i]).into(),
        });
    }
    for (i, f) in fields.iter().enumerate() {
        v[i] = read_num(f, &mut obj.notes)?;
    }
    let [sx, sy, angle, length, period, amplitude, snap] = v;
    for (name, value) in [
        ("period", period),
        ("amplitude", amplitude),
        ("length", length),
    ] {
        if value <= 0.0 {
            return Err(PatternError::Invalid {
                format: "zigzag",
                reason: format!("{name} {value} is not positive"),
            });
        }
    }
    if snap < 0.0 {
        return Err(PatternError::Invalid {
            format: "zigzag",
            reason: format!("snap {snap} is negative"),
        });
    }
    obj.push(Vertex::xy(sx, sy))?;
    let (mut side, mut along) = (-90.0, period / 4.0);
    while along < length {
        let (ax, ay) = project_exact(angle, along, sx, sy);
        let (x, y) = project_exact(angle + side, amplitude, ax, ay);
        obj.push(Vertex::xy(x, y))?;
        side = -side;
        along += period / 2.0;
    }
    if snap > 0.0 {
        snap_all(&mut obj, snap)?;
    }
    Ok(obj)
}

/// Snaps every vertex's x and y to `step` (MOOS's `apply_snap`).
pub(super) fn snap_all(obj: &mut Obj, step: f64) -> Result<(), PatternError> {
    for v in &mut obj.vertices {
        match (snap_to_step(v.x, step), snap_to_step(v.y, step)) {
            (Some(x), Some(y)) => (v.x, v.y) = (x, y),
            _ => {
                return Err(PatternError::Overflow(format!(
                    "({}, {}) snapped to steps of {step}",
                    v.x, v.y
                )));
            }
        }
    }
    Ok(())
}

/// A required key of a pattern: its value when it was a number; else why it is missing.
fn required(
    format: &'static str,
    key: &'static str,
    value: Option<f64>,
    bad: &Option<(String, String)>,
) -> Result<f64, PatternError> {
    match (value, bad) {
        (Some(v), _) => Ok(v),
        (None, Some((k, value))) => Err(PatternError::NotANumber {
            format,
            key: k.clone(),
            value: value.clone(),
        }),
        (None, None) => Err(PatternError::Missing { format, key }),
    }
}

/// The lawnmower reader (`stringLawnmower2SegList`) and MOOS-IvP's `XYPatternBlock`: lanes
/// `lane_width` apart across a block `width` by `height` centred on `(x, y)` and turned `degs`
/// clockwise, entered at the end of an outer lane nearest `(startx, starty)` (default the
/// origin) and flown back and forth. `rows=north-south` lanes run along y; `east-west` (the
/// default) along x.
fn lawnmower(spec: &str) -> Read {
    const F: &str = "lawnmower";
    // the drawing fields the lawnmower reader copies onto its seglist
    const DRAWING: [&str; 7] = [
        "active",
        "label",
        "msg",
        "edge_color",
        "vertex_color",
        "edge_size",
        "vertex_size",
    ];
    let mut obj = Obj::new();
    let (mut x, mut y, mut width, mut height, mut swath) = (None, None, None, None, None);
    let mut bad_x = None;
    let mut bad_y = None;
    let mut bad_w = None;
    let mut bad_h = None;
    let mut bad_s = None;
    let (mut degs, mut startx, mut starty, mut snap) = (0.0, 0.0, 0.0, 0.00001);
    let mut rows = "ew".to_string();
    let mut swath_key = "lane_width";
    // the fields applied after the block is built, the last of each kept (as MOOS-IvP does)
    let mut drawing: Vec<(&'static str, String)> = Vec::new();
    for field in parse_string_q(spec, ',') {
        let (key, value) = bite_x(field, '=');
        let key = key.to_ascii_lowercase();
        let number = is_number(value);
        let num = |notes: &mut Vec<String>| read_num(value, notes);
        let bad = || Some((key.clone(), value.to_string()));
        match key.as_str() {
            "x" if number => x = Some(num(&mut obj.notes)?),
            "y" if number => y = Some(num(&mut obj.notes)?),
            "height" if number => height = Some(num(&mut obj.notes)?),
            "width" if number => width = Some(num(&mut obj.notes)?),
            "swath" | "lane_width" if number => {
                swath = Some(num(&mut obj.notes)?);
                swath_key = if key == "swath" {
                    "swath"
                } else {
                    "lane_width"
                };
            }
            "x" => bad_x = bad(),
            "y" => bad_y = bad(),
            "height" => bad_h = bad(),
            "width" => bad_w = bad(),
            "swath" | "lane_width" => bad_s = bad(),
            "degs" if number => degs = num(&mut obj.notes)?,
            "startx" if number => startx = num(&mut obj.notes)?,
            "starty" if number => starty = num(&mut obj.notes)?,
            "snap" if number => match num(&mut obj.notes)? {
                v if v >= 0.0 => snap = v,
                v => {
                    obj.notes
                        .push(format!("snap={v} is negative: the default 0.00001 is kept"));
                    obj.ignore(&key, value);
                }
            },
            "rows" => rows = value.to_ascii_lowercase(),
            "format" => {}
            k => match DRAWING.into_iter().find(|d| *d == k) {
                Some(d) => {
                    drawing.retain(|(k, _)| *k != d);
                    drawing.push((d, value.to_string()));
                }
                None => obj.ignore(&key, value),
            },
        }
    }
    let x = required(F, "x", x, &bad_x)?;
    let y = required(F, "y", y, &bad_y)?;
    let width = required(F, "width", width, &bad_w)?;
    let height = required(F, "height", height, &bad_h)?;
    let swath = required(F, "lane_width", swath, &bad_s)?;
    for (key, value) in drawing {
        let usable = match key {
            "active" => is_boolean(&value),
            "edge_size" | "vertex_size" => {
                is_number(&value) && read_num(&value, &mut Vec::new())? >= 0.0
            }
            _ => true,
        };
        if !usable {
            obj.ignore(key, &value);
        } else if key == "active" {
            obj.active = value.eq_ignore_ascii_case("true");
        } else if !value.is_empty() {
            obj.set_param(key, &value);
        }
    }

    let rows = match rows.as_str() {
        "ns" | "north-south" => "ns",
        "ew" | "east-west" => "ew",
        other => {
            obj.notes.push(format!(
                "rows={other} is none of ns, ew, north-south, east-west: taken as ew"
            ));
            "ew"
        }
    };
    // east-west rows are north-south ones turned 90 degrees: width and height swap
    let (width, height, angle, width_key, length_key, ew) = if rows == "ew" {
        (
            height,
            width,
            degs + 90.0,
            "height",
            "width",
            " (+90 for rows=ew)",
        )
    } else {
        (width, height, degs, "width", "height", "")
    };

    // XYPatternBlock keeps its default for a value it does not accept
    let mut block = |value: f64, key: &str, what: &str, default: f64| {
        if value > 0.0 {
            value
        } else {
            obj.notes.push(format!(
                "{key}={value} is not positive: taken as the default {what} {default} m"
            ));
            default
        }
    };
    let w = block(width, width_key, "block width", 40.0);
    let l = block(height, length_key, "block length", 80.0);
    let s = block(swath, swath_key, "lane width", 10.0);
    let a = if angle >= 1.0 {
        angle
    } else {
        if angle != 0.0 {
            obj.notes.push(format!(
                "degs={degs}{ew} gives an angle of {angle}, below 1: taken as 0"
            ));
        }
        0.0
    };

    // the lanes' centres, from the A-90 edge of the block towards the A+90 side
    let count = (w / s + 1.0 + 0.99999).trunc();
    if count.is_nan() || count * 2.0 > MAX_VERTICES as f64 {
        return Err(PatternError::TooManyVertices { max: MAX_VERTICES });
    }
    let n = count as usize;
    let (cx, cy) = (0.0 + x, 0.0 + y);
    let (side1, side2) = (angle360(a - 90.0), angle360(a + 90.0));
    let outside = s * (n as f64 - 1.0) - w;
    if outside > 1e-9 * w.max(1.0) {
        obj.notes.push(format!(
            "{width_key}={w} is not a multiple of {swath_key}={s}: the last lane lies {outside} m \
             outside the block"
        ));
    }
    let (along, back) = (angle360(a), angle360(a - 180.0));
    let mut lanes: Vec<((f64, f64), (f64, f64))> = (0..n)
        .map(|i| {
            let d = w / 2.0 - i as f64 * s;
            let mid = if d == 0.0 {
                (cx, cy)
            } else if d < 0.0 {
                project_exact(side2, -d, cx, cy)
            } else {
                project_exact(side1, d, cx, cy)
            };
            (
                project(along, l / 2.0, mid.0, mid.1),
                project(back, l / 2.0, mid.0, mid.1),
            )
        })
        .collect();

    // the entry: the nearest end of an outer lane to (startx, starty), ties to the earlier
    let (first, last) = (lanes[0], lanes[n - 1]);
    let dist = |p: (f64, f64)| (startx - p.0).hypot(starty - p.1);
    let mut best = (dist(first.0), true, true);
    for (p, lane0, end0) in [
        (first.1, true, false),
        (last.0, false, true),
        (last.1, false, false),
    ] {
        let d = dist(p);
        if d < best.0 {
            best = (d, lane0, end0);
        }
    }
    let (_, lane0, mut end0) = best;
    if !lane0 {
        lanes.reverse();
    }
    for (p0, p1) in lanes {
        let (from, to) = if end0 { (p0, p1) } else { (p1, p0) };
        obj.push(Vertex::xy(from.0, from.1))?;
        obj.push(Vertex::xy(to.0, to.1))?;
        end0 = !end0;
    }
    if snap > 0.0 {
        snap_all(&mut obj, snap)?;
    }
    Ok(obj)
}

/// The bowtie reader (`stringBowTie2SegList`): ten vertices in three rows around `(x, y)`, the
/// upper and lower rows `height/2` off with inner points `wid1` and outer `wid2` either side, the
/// middle row `wid3` either side. `startx` and `starty` together pick the order by the bearing
/// of the start from the centre; no check on the values, no snap.
fn bowtie(spec: &str) -> Read {
    const F: &str = "bowtie";
    const KEYS: [&str; 8] = [
        "x", "y", "height", "wid1", "wid2", "wid3", "startx", "starty",
    ];
    let mut obj = Obj::new();
    let mut vals: [Option<f64>; 8] = [None; 8];
    let mut bad: [Option<(String, String)>; 8] = Default::default();
    for field in parse_string_q(spec, ',') {
        let (key, value) = bite_x(field, '=');
        let key = key.to_ascii_lowercase();
        match KEYS.iter().position(|k| *k == key) {
            Some(i) if is_number(value) => vals[i] = Some(read_num(value, &mut obj.notes)?),
            Some(i) => {
                bad[i] = Some((key.clone(), value.to_string()));
                obj.set_or_ignore(&key, value);
            }
            None if key == "format" => {}
            None => obj.set_or_ignore(&key, value),
        }
    }
    let get = |i: usize| required(F, KEYS[i], vals[i], &bad[i]);
    let (x, y, h) = (get(0)?, get(1)?, get(2)? / 2.0);
    let (w1, w2, w3) = (get(3)?, get(4)?, get(5)?);
    let p = [
        (x - w2, y + h),
        (x - w1, y + h),
        (x + w1, y + h),
        (x + w2, y + h),
        (x - w3, y),
        (x + w3, y),
        (x - w2, y - h),
        (x - w1, y - h),
        (x + w1, y - h),
        (x + w2, y - h),
    ];
    let order: [usize; 10] = match (vals[6], vals[7]) {
        (Some(sx), Some(sy)) => match rel_ang(x, y, sx, sy) {
            r if (0.0..90.0).contains(&r) => [8, 7, 5, 1, 2, 9, 10, 6, 4, 3],
            r if (90.0..180.0).contains(&r) => [2, 1, 5, 7, 8, 3, 4, 6, 10, 9],
            r if (180.0..270.0).contains(&r) => [3, 4, 6, 10, 9, 2, 1, 5, 7, 8],
            _ => [9, 10, 6, 4, 3, 8, 7, 5, 1, 2],
        },
        (sx, sy) => {
            if sx.is_some() != sy.is_some() {
                obj.notes.push(
                    "startx and starty are not both given: the start is ignored (the ne order)"
                        .into(),
                );
            }
            [8, 7, 5, 1, 2, 9, 10, 6, 4, 3]
        }
    };
    for i in order {
        obj.push(Vertex::xy(p[i - 1].0, p[i - 1].1))?;
    }
    Ok(obj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn pts(spec: &str) -> Vec<(f64, f64)> {
        string_to_seglist(spec)
            .unwrap_or_else(|e| panic!("{spec}: {e}"))
            .points()
    }

    fn close(a: &[(f64, f64)], b: &[(f64, f64)]) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| (p.0 - q.0).abs() <= 1e-6 && (p.1 - q.1).abs() <= 1e-6)
    }

    #[test]
    fn standard_form() {
        let s =
            string_to_seglist("pts={0,0:40,8:80,0}, label=survey, edge_color=red, foo=1").unwrap();
        assert_eq!(s.points(), [(0.0, 0.0), (40.0, 8.0), (80.0, 0.0)]);
        assert_eq!(s.format, SegFormat::Points);
        assert_eq!(s.label.as_deref(), Some("survey"));
        assert_eq!(s.params, [("edge_color".to_string(), "red".to_string())]);
        assert_eq!(s.ignored, ["foo=1"]);
        assert!(s.active && !s.lanes);
        assert_eq!(
            pts("label=a, pts={1,2}, pts={3,4:}"),
            [(1.0, 2.0), (3.0, 4.0)]
        );
        assert_eq!(pts("pts={x=1,y=2:x=3,y=4}"), [(1.0, 2.0), (3.0, 4.0)]);
        assert_eq!(pts("pts={1,2,3,4,5}").len(), 1);
    }

    #[test]
    fn standard_refusals() {
        for spec in [
            "pts={0,0:1,x}",
            "pts={0,0::1,1}",
            "pts=0,0:1,1",
            "pts={0,0}junk",
            "pts={}",
            "pts={1e3,0}",
            "PTS={0,0}",
            "",
            "   ",
        ] {
            assert!(string_to_seglist(spec).is_err(), "{spec}");
        }
        assert!(matches!(
            string_to_seglist("pts={0,0:1,x}"),
            Err(PatternError::BadPoints(_))
        ));
    }

    #[test]
    fn inactive_without_points_is_an_erase() {
        let s = string_to_seglist("label=survey,active=false").unwrap();
        assert!(s.vertices.is_empty() && !s.active);
        assert_eq!(s.spec(1), "active=false,label=survey");
    }

    #[test]
    fn abbreviated_form() {
        let s = string_to_seglist("label,foo : 0,0 : 10,5,2").unwrap();
        assert_eq!(s.format, SegFormat::Abbreviated);
        assert_eq!(s.label.as_deref(), Some("foo"));
        assert_eq!(s.vertices[1].z, Some(2.0));
        assert_eq!(pts("pts:1,2:3,4"), [(1.0, 2.0), (3.0, 4.0)]);
        assert_eq!(pts("5,6"), [(5.0, 6.0)]);
        for spec in [
            "1,2,a:4,5",
            "1,2,3,4",
            "0,0::1,1",
            ":0,0",
            "a,b",
            "label,foo",
        ] {
            assert!(string_to_seglist(spec).is_err(), "{spec}");
        }
    }

    #[test]
    fn odd_numbers_read_as_atof_and_are_noted() {
        let s = string_to_seglist("pts={--5,2}").unwrap();
        assert_eq!(s.points(), [(0.0, 2.0)]);
        assert_eq!(s.notes, ["`--5` reads as 0"]);
    }

    #[test]
    fn zigzag_positional() {
        assert_eq!(
            pts("zigzag: 0,0,90,50,20,10"),
            [
                (0.0, 0.0),
                (5.0, 10.0),
                (15.0, -10.0),
                (25.0, 10.0),
                (35.0, -10.0),
                (45.0, 10.0)
            ]
        );
        assert_eq!(
            string_to_seglist("zigzag:0,0,0,10,20,1").unwrap().format,
            SegFormat::Zigzag
        );
        for spec in [
            "format=zigzag, 0,0,90,50,20,10",
            "zigzag: 0,0,90,50,0,10",
            "zigzag: 0,0,90,50,20,-1",
            "zigzag: 0,0,90,0,20,10",
            "zigzag: 0,0,90,50,20,10,-1",
            "zigzag: 0,0,90,50,20",
            "zigzag: 0,0,90,50,20,10,1,1",
            "zigzag: 0,0,a,50,20,10",
        ] {
            assert!(string_to_seglist(spec).is_err(), "{spec}");
        }
        assert!(matches!(
            string_to_seglist("zigzag: 0,0,90,1000000,1,1"),
            Err(PatternError::TooManyVertices { .. })
        ));
        // on MOOS-IvP the step of half a period vanishes against the distance: it would not end
        assert!(matches!(
            string_to_seglist("zigzag: 0,0,90,100000000000000000000,1,1"),
            Err(PatternError::TooManyVertices { .. })
        ));
    }

    #[test]
    fn lawnmower_lanes_and_tags() {
        let s = string_to_seglist(
            "format=lawnmower, x=0, y=-40, width=100, height=60, lane_width=10, rows=ns, label=l",
        )
        .unwrap();
        assert_eq!(s.format, SegFormat::Lawnmower);
        assert!(s.lanes);
        assert_eq!(s.vertices.len(), 22);
        // the snap to 1e-5 leaves MOOS-IvP's residues (-5000000 * 1e-5 is -50.00000000000001)
        assert!(close(
            &s.points()[..3],
            &[(-50.0, -10.0), (-50.0, -70.0), (-40.0, -70.0)]
        ));
        assert!(s.notes.is_empty(), "{:?}", s.notes);
        assert!(s.spec(1).starts_with("pts={-50,-10:-50,-70:-40,-70:"));
        assert!(s.spec(1).ends_with(",tags={0:1:lane#2:3:lane#4:5:lane#6:7:lane#8:9:lane#10:11:lane#12:13:lane#14:15:lane#16:17:lane#18:19:lane#20:21:lane},label=l"));
        let prefixed = string_to_seglist(
            "lawnmower: x=0, y=-40, width=100, height=60, lane_width=10, rows=ns",
        )
        .unwrap();
        assert_eq!(prefixed.points(), s.points());
    }

    #[test]
    fn lawnmower_defaults_are_noted() {
        let s = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=40, height=20, lane_width=10, rows=ns, degs=-30",
        )
        .unwrap();
        let plain = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=40, height=20, lane_width=10, rows=ns",
        )
        .unwrap();
        assert_eq!(s.points(), plain.points());
        assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
        assert!(s.notes[0].contains("taken as 0"));

        let s = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=0, height=-5, lane_width=-1, rows=ns, degs=0.5",
        )
        .unwrap();
        let default = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=40, height=80, lane_width=10, rows=ns",
        )
        .unwrap();
        assert_eq!(s.points(), default.points());
        assert_eq!(s.notes.len(), 4, "{:?}", s.notes);

        let s = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=100, height=60, lane_width=10, rows=diagonal",
        )
        .unwrap();
        let ew = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=100, height=60, lane_width=10, rows=ew",
        )
        .unwrap();
        assert_eq!(s.points(), ew.points());
        assert!(s.notes[0].contains("rows=diagonal"));

        let s = string_to_seglist(
            "format=lawnmower, x=0, y=0, width=95, height=60, lane_width=10, rows=ns, snap=-1, \
             degs=abc, color=red, label_color=white",
        )
        .unwrap();
        assert!(close(&s.points()[20..21], &[(52.5, -30.0)]));
        assert!(
            s.notes.iter().any(|n| n.contains("outside the block")),
            "{:?}",
            s.notes
        );
        assert_eq!(
            s.ignored,
            ["snap=-1", "degs=abc", "color=red", "label_color=white"]
        );
    }

    #[test]
    fn lawnmower_refusals() {
        for (spec, missing) in [
            (
                "format=lawnmower, x=0, y=-40, width=100, height=60, rows=ns",
                "lane_width",
            ),
            (
                "format=lawnmower, x=0, y=-40, height=60, lane_width=10",
                "width",
            ),
            (
                "format=lawnmower, y=-40, width=1, height=60, lane_width=10",
                "x",
            ),
        ] {
            assert_eq!(
                string_to_seglist(spec),
                Err(PatternError::Missing {
                    format: "lawnmower",
                    key: missing
                }),
                "{spec}"
            );
        }
        assert!(matches!(
            string_to_seglist("format=lawnmower, x=0, y=0, width=abc, height=60, lane_width=10"),
            Err(PatternError::NotANumber { .. })
        ));
        assert_eq!(
            string_to_seglist(
                "format=lawnmower, x=0, y=0, width=100000, height=60, lane_width=0.001"
            ),
            Err(PatternError::TooManyVertices { max: MAX_VERTICES })
        );
        assert!(matches!(
            string_to_seglist(&format!(
                "format=lawnmower, x=0, y=0, width=1, height=1, lane_width=1, degs={}",
                "9".repeat(400)
            )),
            Err(PatternError::Overflow(_))
        ));
    }

    #[test]
    fn bowtie_orders() {
        let base = "format=bowtie, x=0, y=0, wid1=5, wid2=20, wid3=40, height=30";
        assert_eq!(pts(base)[0], (-5.0, -15.0));
        assert_eq!(
            pts(&format!("{base}, startx=10, starty=-10"))[0],
            (-5.0, 15.0)
        );
        assert_eq!(
            pts(&format!("{base}, startx=-10, starty=-10"))[0],
            (5.0, 15.0)
        );
        assert_eq!(
            pts(&format!("{base}, startx=-10, starty=10"))[0],
            (5.0, -15.0)
        );
        let s = string_to_seglist(&format!("{base}, startx=-10, label=b")).unwrap();
        assert_eq!(s.points(), pts(base));
        assert_eq!(s.label.as_deref(), Some("b"));
        assert_eq!(s.notes.len(), 1);
        assert!(string_to_seglist("format=bowtie, x=0, y=0, wid1=5, wid2=20, height=30").is_err());
    }

    #[test]
    fn bounds() {
        let long = format!("pts={{{}}}", "0,0:".repeat(20_000));
        assert!(matches!(
            string_to_seglist(&long),
            Err(PatternError::TooLong { .. })
        ));
        let many = format!("pts={{{}}}", "0,0:".repeat(10_001));
        assert_eq!(
            string_to_seglist(&many),
            Err(PatternError::TooManyVertices { max: MAX_VERTICES })
        );
        assert!(string_to_seglist(&format!("pts={{{}}}", "0,0:".repeat(10_000))).is_ok());
        assert_eq!(string_to_seglist("pts={0,0}\0"), Err(PatternError::Nul));
        for spec in ["pts={inf,0}", "pts={nan,0}", "pts={1e999,0}", "inf,0"] {
            assert!(string_to_seglist(spec).is_err(), "{spec}");
        }
        let bowtie = format!(
            "format=bowtie, x=1{}, y=0, wid1=1{}, wid2=0, wid3=0, height=0",
            "0".repeat(308),
            "0".repeat(308)
        );
        assert!(matches!(
            string_to_seglist(&bowtie),
            Err(PatternError::Overflow(_))
        ));
    }

    fn lawnmower_spec() -> impl Strategy<Value = (f64, f64, f64, f64, f64, f64, bool, f64, f64)> {
        (
            -500.0..500.0f64,
            -500.0..500.0f64,
            1.0..300.0f64,
            1.0..300.0f64,
            2.0..50.0f64,
            -400.0..400.0f64,
            any::<bool>(),
            -800.0..800.0f64,
            -800.0..800.0f64,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn lawnmowers_fly_whole_lanes_inside_the_block(
            (x, y, w, h, s, degs, ns, sx, sy) in lawnmower_spec()
        ) {
            let rows = if ns { "ns" } else { "ew" };
            let spec = format!(
                "format=lawnmower, x={x:.3}, y={y:.3}, width={w:.3}, height={h:.3}, \
                 lane_width={s:.3}, degs={degs:.3}, rows={rows}, startx={sx:.3}, starty={sy:.3}"
            );
            let got = string_to_seglist(&spec).unwrap();
            let (x, y, w, h, s, degs) = [x, y, w, h, s, degs].map(|v| format!("{v:.3}").parse::<f64>().unwrap()).into();
            // the block as XYPatternBlock sees it
            let (bw, bl, a) = if ns { (w, h, degs) } else { (h, w, degs + 90.0) };
            let a = if a >= 1.0 { a } else { 0.0 };
            let n = (bw / s + 1.0 + 0.99999).trunc() as usize;
            prop_assert_eq!(got.vertices.len(), 2 * n);
            let r = a.to_radians();
            let (along, across) = ((r.sin(), r.cos()), (r.cos(), -r.sin()));
            for (i, pair) in got.points().chunks(2).enumerate() {
                let (p, q) = (pair[0], pair[1]);
                let len = (p.0 - q.0).hypot(p.1 - q.1);
                prop_assert!((len - bl).abs() < 1e-4, "lane {} is {} long, not {}", i, len, bl);
                for (px, py) in [p, q] {
                    let (dx, dy) = (px - x, py - y);
                    let u = dx * along.0 + dy * along.1;
                    let v = dx * across.0 + dy * across.1;
                    prop_assert!(u.abs() <= bl / 2.0 + 1e-4, "{} along", u);
                    prop_assert!(v.abs() <= bw / 2.0 + s + 1e-4, "{} across", v);
                }
            }
            // consecutive lanes are one lane width apart, joined by a turn
            for k in 1..n {
                let (a0, b0) = (got.points()[2 * k - 1], got.points()[2 * k]);
                let turn = (a0.0 - b0.0).hypot(a0.1 - b0.1);
                prop_assert!((turn - s).abs() < 1e-4, "turn {} not {}", turn, s);
            }
        }

        #[test]
        fn random_strings_never_panic(s in ".{0,200}") {
            if let Ok(sl) = string_to_seglist(&s) {
                prop_assert!(sl.vertices.len() <= MAX_VERTICES);
                prop_assert!(sl.vertices.iter().all(|v| v.x.is_finite() && v.y.is_finite()));
            }
        }

        #[test]
        fn pattern_like_strings_never_panic(
            parts in proptest::collection::vec(
                prop_oneof![
                    Just("format=lawnmower".to_string()), Just("format=bowtie".to_string()),
                    Just("zigzag:".to_string()), Just("pts={".to_string()), Just("}".to_string()),
                    "(x|y|width|height|lane_width|swath|degs|rows|snap|startx|starty|wid1|wid2|wid3|label|active)=-?[0-9.]{0,6}",
                    "-?[0-9]{1,4}(\\.[0-9]{1,3})?", Just(",".to_string()), Just(":".to_string()),
                ],
                0..30,
            )
        ) {
            let spec = parts.concat();
            if let Ok(sl) = string_to_seglist(&spec) {
                prop_assert!(sl.vertices.len() <= MAX_VERTICES);
                prop_assert!(sl.vertices.iter().all(|v| v.x.is_finite() && v.y.is_finite()));
            }
        }

        #[test]
        fn pts_lists_round_trip_through_spec(
            points in proptest::collection::vec((-1_000_000i64..1_000_000, -1_000_000i64..1_000_000), 1..50),
            decimals in 3usize..7,
        ) {
            let pts: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x as f64 / 1000.0, y as f64 / 1000.0)).collect();
            let s = SegList {
                vertices: pts.iter().map(|&(x, y)| Vertex::xy(x, y)).collect(),
                label: Some("rt".into()),
                active: true,
                format: SegFormat::Points,
                lanes: false,
                params: vec![],
                ignored: vec![],
                notes: vec![],
            };
            let back = string_to_seglist(&s.spec(decimals)).unwrap();
            prop_assert!(close(&back.points(), &pts));
            prop_assert_eq!(back.label.as_deref(), Some("rt"));
        }
    }
}
