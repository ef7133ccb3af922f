//! What every MOOS-IvP drawing carries besides its points (its `XYObject`): label, active, and
//! the drawing fields; the vertex; and the printer of `XYSegList::get_spec`.

use super::error::{MAX_VERTICES, PatternError};
use super::mbutil::{atof, bite_x, is_boolean, is_number, parse_string, strip};
use crate::ivp::kv::format_num;

/// One vertex of a seglist or polygon.
#[derive(Debug, Clone, PartialEq)]
pub struct Vertex {
    pub x: f64,
    pub y: f64,
    /// `Some` when the spec gave a numeric z (MOOS-IvP takes a missing z as 0).
    pub z: Option<f64>,
    /// The vertex property (`x,y,z,prop`), empty when none.
    pub property: String,
}

impl Vertex {
    pub fn xy(x: f64, y: f64) -> Self {
        Vertex {
            x,
            y,
            z: None,
            property: String::new(),
        }
    }
}

/// The drawing fields MOOS-IvP's objects keep (besides `label` and `active`), in the order its
/// `XYObject::get_spec` prints them. `type` is kept but never printed; `dur` is `duration`.
const PRINTED_PARAMS: [&str; 13] = [
    "msg",
    "source",
    "vsource",
    "id",
    "label_color",
    "edge_color",
    "vertex_color",
    "fill_color",
    "time",
    "duration",
    "vertex_size",
    "edge_size",
    "fill_transparency",
];

/// The object being read: vertices and the common fields, and what the reader noticed.
#[derive(Debug, Clone)]
pub(super) struct Obj {
    pub vertices: Vec<Vertex>,
    pub label: Option<String>,
    pub active: bool,
    pub params: Vec<(String, String)>,
    pub ignored: Vec<String>,
    pub notes: Vec<String>,
}

impl Obj {
    pub fn new() -> Self {
        Obj {
            vertices: Vec::new(),
            label: None,
            active: true,
            params: Vec::new(),
            ignored: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// MOOS's `XYSegList::valid`: refused only when it has no vertex and is active.
    pub fn valid(&self) -> bool {
        !(self.vertices.is_empty() && self.active)
    }

    /// MOOS's `XYObject::set_param` (keys are case-sensitive): `true` when the key is one of
    /// the object's. Colours and sizes are kept as written.
    pub fn set_param(&mut self, key: &str, value: &str) -> bool {
        match key {
            "label" => self.label = (!value.is_empty()).then(|| value.to_string()),
            "active" if is_boolean(value) => self.active = value.eq_ignore_ascii_case("true"),
            "dur" => self.set_kept("duration", value),
            "type" | "msg" | "id" | "source" | "vsource" | "time" | "duration" | "vertex_size"
            | "edge_size" | "vertex_color" | "edge_color" | "label_color" | "fill_color"
            | "fill_transparency" => self.set_kept(key, value),
            _ => return false,
        }
        true
    }

    /// Keeps a drawing field; a later one replaces an earlier one.
    pub fn set_kept(&mut self, key: &str, value: &str) {
        match self.params.iter_mut().find(|(k, _)| k == key) {
            Some(kv) => kv.1 = value.to_string(),
            None => self.params.push((key.to_string(), value.to_string())),
        }
    }

    /// Records a field MOOS-IvP drops without a word.
    pub fn ignore(&mut self, key: &str, value: &str) {
        if key.is_empty() && value.is_empty() {
            return;
        }
        self.ignored.push(if value.is_empty() {
            key.to_string()
        } else {
            format!("{key}={value}")
        });
    }

    /// [`Obj::set_param`], or [`Obj::ignore`] when it is none of the object's keys.
    pub fn set_or_ignore(&mut self, key: &str, value: &str) {
        if !self.set_param(key, value) {
            self.ignore(key, value);
        }
    }

    /// Adds a vertex, within the bound.
    pub fn push(&mut self, v: Vertex) -> Result<(), PatternError> {
        if self.vertices.len() >= MAX_VERTICES {
            return Err(PatternError::TooManyVertices { max: MAX_VERTICES });
        }
        self.vertices.push(v);
        Ok(())
    }

    /// Refuses a result with a vertex that is not finite.
    pub fn check_finite(&self) -> Result<(), PatternError> {
        match self
            .vertices
            .iter()
            .position(|v| !(v.x.is_finite() && v.y.is_finite()))
        {
            Some(i) => Err(PatternError::Overflow(format!("vertex {i}"))),
            None => Ok(()),
        }
    }
}

/// One `x,y[,z]` field of an abbreviated seglist or polygon (`field` whole, for the error), read
/// as MOOS-IvP's abbreviated readers read it: z (when given), x and y must each be a number
/// (`isNumber`, z checked first), then the vertex joins `obj` without a property.
pub(super) fn push_abbreviated(
    obj: &mut Obj,
    field: &str,
    xs: &str,
    ys: &str,
    zs: &str,
) -> Result<(), PatternError> {
    let bad = |key: &str, value: &str| PatternError::NotANumber {
        format: "x,y:x,y",
        key: format!("{key} of `{field}`"),
        value: value.to_string(),
    };
    if !zs.is_empty() && !is_number(zs) {
        return Err(bad("z", zs));
    }
    if !is_number(xs) {
        return Err(bad("x", xs));
    }
    if !is_number(ys) {
        return Err(bad("y", ys));
    }
    let x = read_num(xs, &mut obj.notes)?;
    let y = read_num(ys, &mut obj.notes)?;
    let z = if zs.is_empty() {
        None
    } else {
        Some(read_num(zs, &mut obj.notes)?)
    };
    obj.push(Vertex {
        x,
        y,
        z,
        property: String::new(),
    })
}

/// `atof` of a value, refused when it is not finite, with a note when MOOS-IvP's reading
/// differs from what was written (`--5` reads as 0).
pub(super) fn read_num(value: &str, notes: &mut Vec<String>) -> Result<f64, PatternError> {
    let v = atof(value);
    if !v.is_finite() {
        return Err(PatternError::Overflow(format!("`{}`", strip(value))));
    }
    if v == 0.0 && value.bytes().any(|b| (b'1'..=b'9').contains(&b)) {
        notes.push(format!("`{}` reads as 0", strip(value)));
    }
    Ok(v)
}

/// Reads the inside of a `pts={...}` block, MOOS-IvP's standard form: vertices `x,y[,z][,prop]`
/// split on `:` (an empty vertex refused, a trailing `:` harmless). With `xyz_prefix` (seglists
/// only) a leading `x=`, `y=`, `z=` on a field is dropped.
pub(super) fn read_pts_block(
    inside: &str,
    xyz_prefix: bool,
    obj: &mut Obj,
) -> Result<(), PatternError> {
    for field in parse_string(inside, ':') {
        let vertex = strip(field);
        let (xs, rest) = bite_x(vertex, ',');
        let (ys, rest) = bite_x(rest, ',');
        let (zs, rest) = bite_x(rest, ',');
        let (ps, dropped) = bite_x(rest, ',');
        let (mut xs, mut ys, mut zs) = (xs, ys, zs);
        if xyz_prefix {
            for (s, p) in [(&mut xs, "x="), (&mut ys, "y="), (&mut zs, "z=")] {
                if s.starts_with(p) {
                    *s = bite_x(s, '=').1;
                }
            }
        }
        if vertex.is_empty() {
            return Err(PatternError::BadPoints("an empty vertex (`::`)".into()));
        }
        for (what, s) in [("x", xs), ("y", ys)] {
            if !is_number(s) {
                return Err(PatternError::BadPoints(format!(
                    "{what} of vertex `{vertex}` is not a number"
                )));
            }
        }
        let x = read_num(xs, &mut obj.notes)?;
        let y = read_num(ys, &mut obj.notes)?;
        let (z, mut property) = if is_number(zs) {
            (Some(read_num(zs, &mut obj.notes)?), String::new())
        } else {
            (None, zs.to_string())
        };
        if !ps.is_empty() {
            if !property.is_empty() {
                property.push(',');
            }
            property.push_str(ps);
        }
        if !dropped.is_empty() {
            obj.notes.push(format!(
                "vertex `{vertex}`: `{dropped}` after its fourth field is dropped"
            ));
        }
        obj.push(Vertex { x, y, z, property })?;
    }
    Ok(())
}

/// Prints as MOOS's `XYSegList::get_spec(decimals)`: `pts={x,y[,z[,prop]]:...}`, then the
/// lanes' edge tags, `active=false`, `label=` and the drawing fields, comma-separated.
/// Coordinates have at most `decimals` places (at most 6), trailing zeros dropped, `-0` as 0;
/// z is printed when it is not 0 or the vertex has a property.
pub(super) fn get_spec(
    vertices: &[Vertex],
    lanes: bool,
    active: bool,
    label: Option<&str>,
    params: &[(String, String)],
    decimals: usize,
) -> String {
    let d = decimals.min(6);
    let mut parts = Vec::new();
    if !vertices.is_empty() {
        let pts: Vec<String> = vertices
            .iter()
            .map(|v| {
                let mut s = format!("{},{}", format_num(v.x, d), format_num(v.y, d));
                let z = v.z.unwrap_or(0.0);
                if z != 0.0 || !v.property.is_empty() {
                    s.push(',');
                    s.push_str(&format_num(z, d));
                }
                if !v.property.is_empty() {
                    s.push(',');
                    s.push_str(&v.property);
                }
                s
            })
            .collect();
        parts.push(format!("pts={{{}}}", pts.join(":")));
    }
    if lanes && vertices.len() >= 2 {
        let tags: Vec<String> = (0..vertices.len() / 2)
            .map(|i| format!("{}:{}:lane", 2 * i, 2 * i + 1))
            .collect();
        parts.push(format!("tags={{{}}}", tags.join("#")));
    }
    if !active {
        parts.push("active=false".into());
    }
    if let Some(l) = label {
        parts.push(format!("label={l}"));
    }
    for key in PRINTED_PARAMS {
        if let Some((_, v)) = params.iter().find(|(k, _)| k == key) {
            parts.push(format!("{key}={v}"));
        }
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_params_as_moos() {
        let mut o = Obj::new();
        assert!(o.set_param("label", "a"));
        assert!(o.set_param("active", "FALSE"));
        assert!(!o.active);
        assert!(!o.set_param("active", "maybe"));
        assert!(o.set_param("dur", "5"));
        assert!(o.set_param("edge_color", "red"));
        assert!(o.set_param("edge_color", "blue"));
        assert!(!o.set_param("Label", "b"));
        assert!(!o.set_param("colour", "red"));
        assert_eq!(o.label.as_deref(), Some("a"));
        assert_eq!(
            o.params,
            [
                ("duration".to_string(), "5".to_string()),
                ("edge_color".to_string(), "blue".to_string())
            ]
        );
        // an inactive object without vertices is valid: an erase
        assert!(o.valid());
        o.active = true;
        assert!(!o.valid());
        o.push(Vertex::xy(0.0, 0.0)).unwrap();
        assert!(o.valid());
    }

    #[test]
    fn pts_block_forms() {
        let mut o = Obj::new();
        read_pts_block("1,2:3,4,5:6,7,buoy:8,9,10,a,b:x=1,y=2,z=3:", true, &mut o).unwrap();
        let got: Vec<_> = o
            .vertices
            .iter()
            .map(|v| (v.x, v.y, v.z, v.property.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (1.0, 2.0, None, ""),
                (3.0, 4.0, Some(5.0), ""),
                (6.0, 7.0, None, "buoy"),
                (8.0, 9.0, Some(10.0), "a"),
                (1.0, 2.0, Some(3.0), "")
            ]
        );
        assert_eq!(o.notes.len(), 1, "{:?}", o.notes);
        let mut o = Obj::new();
        read_pts_block("1,2,a,b", true, &mut o).unwrap();
        assert_eq!(o.vertices[0].property, "a,b");
        assert!(read_pts_block("x=1,y=2", false, &mut Obj::new()).is_err());
        assert!(read_pts_block("1,2::3,4", true, &mut Obj::new()).is_err());
        assert!(read_pts_block("1,x", true, &mut Obj::new()).is_err());
        assert!(read_pts_block("1", true, &mut Obj::new()).is_err());
        assert!(matches!(
            read_pts_block(&format!("{},0", "9".repeat(400)), true, &mut Obj::new()),
            Err(PatternError::Overflow(_))
        ));
    }

    #[test]
    fn spec_prints_as_get_spec() {
        let v = vec![
            Vertex::xy(0.0, -0.0001),
            Vertex {
                x: 1.25,
                y: 2.0,
                z: Some(3.0),
                property: String::new(),
            },
            Vertex {
                x: 1.0,
                y: 2.0,
                z: None,
                property: "p".into(),
            },
        ];
        let params = vec![
            ("edge_color".to_string(), "red".to_string()),
            ("msg".to_string(), "hi".to_string()),
            ("type".to_string(), "x".to_string()),
        ];
        assert_eq!(
            get_spec(&v, false, false, Some("a"), &params, 1),
            "pts={0,0:1.2,2,3:1,2,0,p},active=false,label=a,msg=hi,edge_color=red"
        );
        assert_eq!(
            get_spec(&v[..2], true, true, None, &[], 9),
            "pts={0,-0.0001:1.25,2,3},tags={0:1:lane}"
        );
        assert_eq!(
            get_spec(&[], false, false, Some("a"), &[], 1),
            "active=false,label=a"
        );
    }
}
