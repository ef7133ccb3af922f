//! The derived viewing channels, computed from the MOOS messages as they pass: one code for the
//! log (pLogMCAP's file, [`crate::writer`]) and the live view (the Foxglove bridge).
//!
//! - `/nav/pose` (`foxglove.PoseInFrame`): one pose per NAV_X, NAV_Y pair;
//! - `/nav/path` (`foxglove.PosesInFrame`): the track, a pose per `path_period`;
//! - `/nav/fix` (`foxglove.LocationFix`): when NAV_LAT and NAV_LONG are on the bus;
//! - `/scene` (`foxglove.SceneUpdate`): the obstacles (the mission's obstacle file and
//!   `GIVEN_OBSTACLE`), the sonar contacts (`SONAR_CONTACT`, for as long as they hold), the
//!   way-points (`VIEW_SEGLIST` or `DCF_WAYPOINTS`), the active one (`VIEW_POINT`), pGuideDCF's
//!   route through the given obstacles (a `VIEW_SEGLIST` labelled `<name>_route`) and the other
//!   vehicles (`NODE_REPORT`). An update carries the entities that changed; every
//!   `scene_period` it carries them all, so a viewer that joins late has the whole scene soon.
//!   In the water column each obstacle is also a solid, from the seabed up to its top (a rock
//!   with `top_depth=`) or to the surface, and the seabed is a surface of triangles from the
//!   bathymetry (`z` is minus the depth, as the vehicle's pose has it);
//! - `/log` (`foxglove.Log`): written by the caller (run warnings, events).

use std::collections::BTreeMap;

use moos_lite::ivp::{NodeReport, XYCircle, XYPolygon, XYSegList, parse_kv};
use moos_lite::wire::{DataType, Message};
use serde_json::{Value as Json, json};

use crate::foxglove;

/// A derived channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    Pose,
    Path,
    Fix,
    Scene,
    Log,
}

impl Topic {
    pub const ALL: [Topic; 5] = [
        Topic::Pose,
        Topic::Path,
        Topic::Fix,
        Topic::Scene,
        Topic::Log,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Topic::Pose => foxglove::POSE_TOPIC,
            Topic::Path => foxglove::PATH_TOPIC,
            Topic::Fix => foxglove::FIX_TOPIC,
            Topic::Scene => foxglove::SCENE_TOPIC,
            Topic::Log => foxglove::LOG_TOPIC,
        }
    }

    /// `(schema name, JSON schema)`.
    pub fn schema(self) -> (&'static str, String) {
        match self {
            Topic::Pose => foxglove::pose_in_frame_schema(),
            Topic::Path => foxglove::poses_in_frame_schema(),
            Topic::Fix => foxglove::location_fix_schema(),
            Topic::Scene => foxglove::scene_update_schema(),
            Topic::Log => foxglove::log_schema(),
        }
    }
}

/// One message of a derived channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Derived {
    pub topic: Topic,
    /// Log time, Unix ns (the message's arrival).
    pub log_ns: u64,
    /// Publish time: the MOOS message's own time, ns.
    pub pub_ns: u64,
    pub json: String,
}

#[derive(Debug, Clone)]
pub struct DeriveOptions {
    /// Period of `/nav/path`, ns of log time.
    pub path_period_ns: u64,
    /// Most poses kept in `/nav/path` (older ones are thinned out by half when it is full).
    pub path_max_poses: usize,
    /// Period of the full `/scene`, ns of log time.
    pub scene_period_ns: u64,
    /// How long a `SONAR_CONTACT` without `expires=` is shown (pGuideDCF's `contact_timeout`).
    pub contact_lifetime_s: f64,
    /// How long another vehicle is shown after its last `NODE_REPORT`.
    pub node_lifetime_s: f64,
}

impl Default for DeriveOptions {
    fn default() -> Self {
        DeriveOptions {
            path_period_ns: 1_000_000_000,
            path_max_poses: 4096,
            scene_period_ns: 2_000_000_000,
            contact_lifetime_s: 5.0,
            node_lifetime_s: 10.0,
        }
    }
}

/// An obstacle outline from the mission's obstacle file.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    pub label: String,
    pub pts: Vec<(f64, f64)>,
    /// The depth of its top \[m\]; None: it reaches the surface.
    pub top: Option<f64>,
}

/// The most cells a side of the seabed's surface has in the scene (a finer grid is sampled).
pub const SEABED_CELLS: usize = 40;

/// The depth \[m\] a solid reaches down to where the seabed is not known.
const UNKNOWN_BOTTOM: f64 = 10.0;

#[derive(Default)]
struct Nav {
    x: Option<f64>,
    y: Option<f64>,
    heading: f64,
    depth: f64,
    lat: Option<f64>,
    lon: Option<f64>,
    dirty_pose: bool,
    dirty_fix: bool,
}

/// A scene entity as it was last built, and until when (log ns) it holds (`None`: forever).
struct Entity {
    /// The entity serialized once, when built: a scene update is these strings joined.
    json: String,
    until_ns: Option<u64>,
    /// The MOOS string it was built from, for an entity that holds until replaced: the same
    /// string again (pGuideDCF posts VIEW_POINT every tick) changes nothing.
    spec: Option<String>,
}

/// Foxglove's `SceneEntity` lists every kind of primitive, empty or not.
const PRIMITIVES: [&str; 8] = [
    "arrows",
    "cubes",
    "spheres",
    "cylinders",
    "lines",
    "triangles",
    "texts",
    "models",
];

fn complete(mut e: Json) -> Json {
    if let Some(o) = e.as_object_mut() {
        for k in PRIMITIVES {
            o.entry(k).or_insert_with(|| json!([]));
        }
    }
    e
}

/// A `foxglove.SceneUpdate` with no deletions of `entities`, each already serialized: the bytes
/// `json!({"deletions": [], "entities": [..]}).to_string()` gives, without building the tree again.
fn scene_update<'a>(entities: impl Iterator<Item = &'a str>) -> String {
    let mut s = String::from(r#"{"deletions":[],"entities":["#);
    for (i, e) in entities.enumerate() {
        if i > 0 {
            s.push(',');
        }
        s.push_str(e);
    }
    s.push_str("]}");
    s
}

/// The derived channels' state.
pub struct Deriver {
    opts: DeriveOptions,
    nav: Nav,
    /// The path's poses, each serialized once.
    poses: Vec<String>,
    last_path_ns: Option<u64>,
    /// Scene entities by id (sorted, so a full scene is written in one order).
    entities: BTreeMap<String, Entity>,
    last_full_scene_ns: Option<u64>,
    /// The latest MOOS time seen, to turn `expires=` into a lifetime.
    moos_now: f64,
    /// The seabed (from the mission), for the solids' bottoms; None: not known.
    seabed: Option<auv_sim::Seabed>,
    /// Whether the scene has a depth (a seabed, or an obstacle with a top): only then are the
    /// obstacles solids, so a surface mission's scene is as it was.
    column: bool,
}

/// A prism of `pts` (a closed outline) from depth `top` down to `bottom` \[m\], as a
/// triangle list: the walls, and the top cap as a fan.
/// The prism as a serde tree: what [`prism_json`] must write.
#[cfg(test)]
fn prism(pts: &[(f64, f64)], top: f64, bottom: f64) -> Vec<Json> {
    prism_vertices(pts, top, bottom)
        .map(|(x, y, z)| json!({"x": x, "y": y, "z": z}))
        .collect()
}

/// The prism's triangle vertices `(x, y, z)`, z up: each side as two triangles, then the top
/// as a fan from the first vertex.
fn prism_vertices(
    pts: &[(f64, f64)],
    top: f64,
    bottom: f64,
) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
    let n = pts.len();
    let v = |(x, y): (f64, f64), depth: f64| (x, y, -depth);
    let sides = (0..n).flat_map(move |k| {
        let (a, b) = (pts[k], pts[(k + 1) % n]);
        [
            v(a, top),
            v(b, top),
            v(b, bottom),
            v(a, top),
            v(b, bottom),
            v(a, bottom),
        ]
    });
    let cap = (1..n.saturating_sub(1))
        .flat_map(move |k| [v(pts[0], top), v(pts[k], top), v(pts[k + 1], top)]);
    sides.chain(cap)
}

/// [`prism`] serialized: the bytes serde_json writes for it, without a tree of hundreds of
/// points (a contact's prism is rebuilt on every sonar report).
fn prism_json(pts: &[(f64, f64)], top: f64, bottom: f64) -> String {
    let mut b: Vec<u8> = Vec::with_capacity(64 * 9 * pts.len().max(1));
    b.push(b'[');
    for (i, (x, y, z)) in prism_vertices(pts, top, bottom).enumerate() {
        if i > 0 {
            b.push(b',');
        }
        for (key, value) in [("{\"x\":", x), (",\"y\":", y), (",\"z\":", z)] {
            b.extend_from_slice(key.as_bytes());
            // as serde_json writes a number (shortest round trip; null if not finite)
            serde_json::to_writer(&mut b, &value).expect("a number writes to memory");
        }
        b.push(b'}');
    }
    b.push(b']');
    String::from_utf8(b).expect("JSON is UTF-8")
}

// Colours (RGBA 0..1), as pMarineViewer draws them.
const OBSTACLE: [f64; 4] = [0.55, 0.55, 0.55, 1.0];
const CONTACT: [f64; 4] = [1.0, 0.55, 0.0, 1.0];
const WAYPOINT: [f64; 4] = [0.2, 0.6, 1.0, 1.0];
const ROUTE: [f64; 4] = [0.1, 0.8, 0.4, 1.0];
const ACTIVE: [f64; 4] = [0.1, 0.8, 0.2, 1.0];
const NODE: [f64; 4] = [1.0, 0.9, 0.1, 1.0];
const ROCK: [f64; 4] = [0.45, 0.45, 0.5, 0.75];
const SEABED: [f64; 4] = [0.78, 0.7, 0.54, 0.85];

fn colour(c: [f64; 4]) -> Json {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
}

fn identity() -> Json {
    foxglove::pose(0.0, 0.0, 0.0, 90.0)
}

fn point(x: f64, y: f64) -> Json {
    json!({"x": x, "y": y, "z": 0.0})
}

fn duration(s: f64) -> Json {
    let s = s.max(0.0);
    let sec = s.floor();
    json!({"sec": sec as u64, "nsec": ((s - sec) * 1e9) as u64})
}

/// `kind/label` as an entity id.
pub fn entity_id(kind: &str, label: &str) -> String {
    format!("{kind}/{label}")
}

/// An obstacle's outline (its vertices, x and y in metres) and its label.
pub type LabelledOutline = (Vec<(f64, f64)>, Option<String>);

/// The outline of an obstacle string (circle or polygon, MOOS-IvP's spec), and its label.
pub fn outline_of(spec: &str) -> Option<LabelledOutline> {
    if spec.to_ascii_lowercase().contains("pts=") {
        let p = XYPolygon::parse(spec).ok()?;
        (p.pts.len() >= 2 && p.pts.iter().all(|(x, y)| x.is_finite() && y.is_finite()))
            .then_some((p.pts, p.label))
    } else {
        let c = XYCircle::parse(spec).ok()?;
        (c.x.is_finite() && c.y.is_finite() && c.radius.is_finite() && c.radius > 0.0)
            .then(|| (c.to_polygon(24).pts, c.label))
    }
}

impl Deriver {
    pub fn new(opts: DeriveOptions) -> Self {
        Deriver {
            opts,
            nav: Nav::default(),
            poses: Vec::new(),
            last_path_ns: None,
            entities: BTreeMap::new(),
            last_full_scene_ns: None,
            moos_now: 0.0,
            seabed: None,
            column: false,
        }
    }

    /// Adds the obstacles of the mission's obstacle file to the scene.
    pub fn with_outlines(self, outlines: &[Outline]) -> Self {
        self.with_water(outlines, None)
    }

    /// Adds the obstacles of the mission's obstacle file and the seabed to the scene: in the
    /// water column the obstacles as solids and the seabed as a surface.
    pub fn with_water(mut self, outlines: &[Outline], seabed: Option<auv_sim::Seabed>) -> Self {
        self.column = seabed.is_some() || outlines.iter().any(|o| o.top.is_some());
        self.seabed = seabed;
        for o in outlines {
            let id = entity_id("obstacle", &o.label);
            let e = self.outline_entity(&id, &o.label, &o.pts, o.top, OBSTACLE, None, 0);
            self.entities.insert(id, e);
        }
        if let Some(e) = self.seabed_entity(outlines) {
            self.entities.insert("seabed".into(), e);
        }
        self
    }

    /// The seabed as a surface of triangles over the bathymetry's extent (a plane or a flat
    /// bottom: over the obstacles and 20 m around), at most [`SEABED_CELLS`] a side; cells
    /// where the depth is not known are left out.
    fn seabed_entity(&self, outlines: &[Outline]) -> Option<Entity> {
        let s = self.seabed.as_ref()?;
        let (lo, hi) = match s {
            auv_sim::Seabed::Grid(g) => g.extent(),
            _ => {
                let pts = outlines.iter().flat_map(|o| o.pts.iter().copied());
                let (mut lo, mut hi) = ((-20.0f64, -20.0f64), (20.0f64, 20.0f64));
                for (x, y) in pts {
                    lo = (lo.0.min(x - 20.0), lo.1.min(y - 20.0));
                    hi = (hi.0.max(x + 20.0), hi.1.max(y + 20.0));
                }
                (dcf::Vec2::new(lo.0, lo.1), dcf::Vec2::new(hi.0, hi.1))
            }
        };
        let span = hi - lo;
        if !(span.x > 0.0 && span.y > 0.0) {
            return None;
        }
        let n = SEABED_CELLS;
        let (dx, dy) = (span.x / n as f64, span.y / n as f64);
        // the grid's vertices once, and the triangles as indices into them (a quarter of the
        // size of a list of corners)
        let depth: Vec<Option<f64>> = (0..=n)
            .flat_map(|j| (0..=n).map(move |i| (i, j)))
            .map(|(i, j)| s.depth_at(dcf::Vec2::new(lo.x + i as f64 * dx, lo.y + j as f64 * dy)))
            .collect();
        let at = |i: usize, j: usize| j * (n + 1) + i;
        let points: Vec<Json> = (0..=n)
            .flat_map(|j| (0..=n).map(move |i| (i, j)))
            .map(|(i, j)| {
                let z = depth[at(i, j)].unwrap_or(UNKNOWN_BOTTOM);
                json!({"x": lo.x + i as f64 * dx, "y": lo.y + j as f64 * dy, "z": -z})
            })
            .collect();
        let mut indices = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                if q.iter().all(|&k| depth[k].is_some()) {
                    indices.extend([q[0], q[1], q[2], q[0], q[2], q[3]]);
                }
            }
        }
        let json = json!({
            "timestamp": foxglove::timestamp(0), "frame_id": foxglove::FRAME, "id": "seabed",
            "lifetime": duration(0.0), "frame_locked": false,
            "metadata": [{"key": "label", "value": "seabed"}],
            "triangles": [{"pose": identity(), "points": points, "color": colour(SEABED),
                           "colors": [], "indices": indices}],
        });
        Some(Entity {
            json: complete(json).to_string(),
            until_ns: None,
            spec: None,
        })
    }

    /// An obstacle's outline at the surface, its label, and in the water column the solid
    /// from the seabed under it (or [`UNKNOWN_BOTTOM`]) up to its top (or the surface).
    #[allow(clippy::too_many_arguments)]
    fn outline_entity(
        &self,
        id: &str,
        label: &str,
        pts: &[(f64, f64)],
        top: Option<f64>,
        c: [f64; 4],
        lifetime_s: Option<f64>,
        ns: u64,
    ) -> Entity {
        let points: Vec<Json> = pts.iter().map(|&(x, y)| point(x, y)).collect();
        let (cx, cy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
        let n = pts.len().max(1) as f64;
        // the prism through the water column, serialized apart (see `prism_json`): a
        // `foxglove.TriangleListPrimitive` with its keys in serde_json's (sorted) order
        let solid = (self.column && pts.len() >= 3).then(|| {
            let centre = dcf::Vec2::new(cx / n, cy / n);
            let bottom = self
                .seabed
                .as_ref()
                .and_then(|s| s.depth_at(centre))
                .unwrap_or(UNKNOWN_BOTTOM);
            let top = top.unwrap_or(0.0).min(bottom);
            format!(
                r#"{{"color":{},"colors":[],"indices":[],"points":{},"pose":{}}}"#,
                colour(ROCK),
                prism_json(pts, top, bottom),
                identity()
            )
        });
        let label = match top {
            Some(t) => format!("{label} (top {t:.1} m)"),
            None => label.to_string(),
        };
        let json = json!({
            "timestamp": foxglove::timestamp(ns), "frame_id": foxglove::FRAME, "id": id,
            "lifetime": duration(lifetime_s.unwrap_or(0.0)), "frame_locked": false,
            "metadata": [{"key": "label", "value": label}],
            "lines": [{"type": 1, "pose": identity(), "thickness": 0.15, "scale_invariant": false,
                       "points": points, "color": colour(c), "colors": [], "indices": []}],
            "texts": [{"pose": foxglove::pose(cx / n, cy / n, 0.0, 90.0), "billboard": true,
                       "font_size": 12.0, "scale_invariant": true, "color": colour(c), "text": label}],
            "triangles": [],
        });
        let mut text = complete(json).to_string();
        // "triangles" sorts last among the entity's keys: the prism goes in at the end
        const NO_TRIANGLES: &str = r#""triangles":[]}"#;
        if let Some(tri) = solid
            && text.ends_with(NO_TRIANGLES)
        {
            text.truncate(text.len() - NO_TRIANGLES.len());
            text.push_str(r#""triangles":["#);
            text.push_str(&tri);
            text.push_str("]}");
        }
        Entity {
            json: text,
            until_ns: lifetime_s.map(|s| ns + (s * 1e9) as u64),
            spec: None,
        }
    }

    fn marker_entity(id: &str, label: &str, x: f64, y: f64, c: [f64; 4], ns: u64) -> Entity {
        let json = json!({
            "timestamp": foxglove::timestamp(ns), "frame_id": foxglove::FRAME, "id": id,
            "lifetime": duration(0.0), "frame_locked": false,
            "metadata": [{"key": "label", "value": label}],
            "spheres": [{"pose": foxglove::pose(x, y, 0.0, 90.0),
                         "size": {"x": 1.0, "y": 1.0, "z": 1.0}, "color": colour(c)}],
        });
        Entity {
            json: complete(json).to_string(),
            until_ns: None,
            spec: None,
        }
    }

    /// The messages that one MOOS message derives, received at `ns` (Unix ns).
    pub fn on_message(&mut self, m: &Message, ns: u64, out: &mut Vec<Derived>) {
        if m.time.is_finite() && m.time > self.moos_now {
            self.moos_now = m.time;
        }
        let pub_ns = crate::time::moos_time_ns(m.time);
        if m.data_type == DataType::DOUBLE {
            self.nav(m, ns, pub_ns, out);
        } else if m.data_type == DataType::STRING {
            let changed = self.scene(m, ns);
            if !changed.is_empty() {
                let entities = changed
                    .iter()
                    .filter_map(|id| self.entities.get(id).map(|e| e.json.as_str()));
                out.push(Derived {
                    topic: Topic::Scene,
                    log_ns: ns,
                    pub_ns,
                    json: scene_update(entities),
                });
            }
        }
        if self
            .last_full_scene_ns
            .is_none_or(|t| ns >= t + self.opts.scene_period_ns)
            && let Some(d) = self.full_scene(ns)
        {
            out.push(d);
        }
    }

    /// Every entity that holds at `ns`, as one `/scene` message (`None` when there is none).
    pub fn full_scene(&mut self, ns: u64) -> Option<Derived> {
        self.last_full_scene_ns = Some(ns);
        self.entities
            .retain(|_, e| e.until_ns.is_none_or(|t| t > ns));
        if self.entities.is_empty() {
            return None;
        }
        let entities = self.entities.values().map(|e| e.json.as_str());
        Some(Derived {
            topic: Topic::Scene,
            log_ns: ns,
            pub_ns: ns,
            json: scene_update(entities),
        })
    }

    /// How many scene entities hold now.
    pub fn entity_count(&self) -> usize {
        self.entities.len()
    }

    fn nav(&mut self, m: &Message, ns: u64, pub_ns: u64, out: &mut Vec<Derived>) {
        if !m.dval.is_finite() {
            return;
        }
        let v = m.dval;
        let n = &mut self.nav;
        match m.key.as_ref() {
            b"NAV_X" => {
                n.x = Some(v);
                n.dirty_pose = true;
            }
            b"NAV_Y" => {
                n.y = Some(v);
                n.dirty_pose = true;
            }
            b"NAV_HEADING" => n.heading = v,
            b"NAV_DEPTH" => n.depth = v,
            b"NAV_LAT" => {
                n.lat = Some(v);
                n.dirty_fix = true;
            }
            b"NAV_LONG" => {
                n.lon = Some(v);
                n.dirty_fix = true;
            }
            _ => return,
        }
        // One pose per (x, y) pair: written when NAV_Y arrives (uSimMarine and uSimAUV post
        // NAV_X first).
        if let (Some(x), Some(y), true, b"NAV_Y") = (n.x, n.y, n.dirty_pose, m.key.as_ref()) {
            n.dirty_pose = false;
            let p = foxglove::pose(x, y, n.depth, n.heading);
            out.push(Derived {
                topic: Topic::Pose,
                log_ns: ns,
                pub_ns,
                json: foxglove::pose_in_frame(ns, p.clone()).to_string(),
            });
            if self
                .last_path_ns
                .is_none_or(|t| ns >= t + self.opts.path_period_ns)
            {
                self.last_path_ns = Some(ns);
                if self.poses.len() >= self.opts.path_max_poses {
                    let mut i = 0;
                    self.poses.retain(|_| {
                        i += 1;
                        i % 2 == 0
                    });
                }
                self.poses.push(p.to_string());
                out.push(Derived {
                    topic: Topic::Path,
                    log_ns: ns,
                    pub_ns,
                    json: foxglove::poses_in_frame_json(ns, &self.poses),
                });
            }
        }
        if let (Some(lat), Some(lon), true, b"NAV_LONG") =
            (n.lat, n.lon, n.dirty_fix, m.key.as_ref())
        {
            n.dirty_fix = false;
            out.push(Derived {
                topic: Topic::Fix,
                log_ns: ns,
                pub_ns,
                json: foxglove::location_fix(ns, lat, lon, n.depth).to_string(),
            });
        }
    }

    /// Updates the scene from a string message; returns the ids of the entities it changed.
    fn scene(&mut self, m: &Message, ns: u64) -> Vec<String> {
        if !matches!(
            m.key.as_ref(),
            b"GIVEN_OBSTACLE"
                | b"SONAR_CONTACT"
                | b"VIEW_SEGLIST"
                | b"DCF_WAYPOINTS"
                | b"VIEW_POINT"
                | b"NODE_REPORT"
        ) {
            return Vec::new();
        }
        let lasting = matches!(
            m.key.as_ref(),
            b"GIVEN_OBSTACLE" | b"VIEW_SEGLIST" | b"DCF_WAYPOINTS" | b"VIEW_POINT"
        );
        // an entity that holds until replaced, built again from the same string, is unchanged
        let spec = lasting.then(|| m.sval_str().into_owned());
        if let Some(sp) = &spec
            && self
                .entities
                .values()
                .any(|e| e.spec.as_deref() == Some(sp.as_str()))
        {
            return Vec::new();
        }
        let changed = self.scene_entity(m, ns);
        if let Some(sp) = spec {
            for id in &changed {
                if let Some(e) = self.entities.get_mut(id) {
                    e.spec = Some(sp.clone());
                }
            }
        }
        changed
    }

    fn scene_entity(&mut self, m: &Message, ns: u64) -> Vec<String> {
        let key = m.key.as_ref();
        let s = m.sval_str();
        match key {
            b"GIVEN_OBSTACLE" | b"SONAR_CONTACT" => {
                let Some((pts, label)) = outline_of(&s) else {
                    return Vec::new();
                };
                let given = key == b"GIVEN_OBSTACLE";
                let label = label.unwrap_or_else(|| "unnamed".into());
                let id = entity_id(if given { "obstacle" } else { "contact" }, &label);
                let lifetime = if given {
                    None
                } else {
                    let expires = parse_kv(&s).ok().and_then(|kv| {
                        kv.into_iter()
                            .find(|(k, _)| k.eq_ignore_ascii_case("expires"))
                            .and_then(|(_, v)| v.parse::<f64>().ok())
                    });
                    Some(match expires {
                        Some(t) if t.is_finite() => (t - self.moos_now).clamp(0.0, 3600.0),
                        _ => self.opts.contact_lifetime_s,
                    })
                };
                let c = if given { OBSTACLE } else { CONTACT };
                let top = parse_kv(&s).ok().and_then(|kv| {
                    kv.into_iter()
                        .find(|(k, _)| k.eq_ignore_ascii_case("top_depth"))
                        .and_then(|(_, v)| v.parse::<f64>().ok())
                        .filter(|t| t.is_finite() && *t >= 0.0)
                });
                let e = self.outline_entity(&id, &label, &pts, top, c, lifetime, ns);
                self.entities.insert(id.clone(), e);
                vec![id]
            }
            b"VIEW_SEGLIST" | b"DCF_WAYPOINTS" => {
                let Ok(seg) = XYSegList::parse(&s) else {
                    return Vec::new();
                };
                if seg.pts.is_empty()
                    || seg.pts.len() > 10_000
                    || !seg.pts.iter().all(|(x, y)| x.is_finite() && y.is_finite())
                {
                    return Vec::new();
                }
                // pGuideDCF's route through the given obstacles (label `<name>_route`) is a line
                // of its own; any other list is the way-points
                let route = seg.label.as_deref().is_some_and(|l| l.ends_with("_route"));
                let (id, name, c) = if route {
                    ("route".to_string(), "route", ROUTE)
                } else {
                    ("waypoints".to_string(), "way-points", WAYPOINT)
                };
                let points: Vec<Json> = seg.pts.iter().map(|&(x, y)| point(x, y)).collect();
                let spheres: Vec<Json> = if route {
                    Vec::new()
                } else {
                    seg.pts
                        .iter()
                        .map(|&(x, y)| {
                            json!({"pose": foxglove::pose(x, y, 0.0, 90.0),
                                   "size": {"x": 0.6, "y": 0.6, "z": 0.6}, "color": colour(c)})
                        })
                        .collect()
                };
                let json = json!({
                    "timestamp": foxglove::timestamp(ns), "frame_id": foxglove::FRAME, "id": id,
                    "lifetime": duration(0.0), "frame_locked": false,
                    "metadata": [{"key": "label", "value": name}],
                    "lines": [{"type": 0, "pose": identity(), "thickness": 0.08,
                               "scale_invariant": false, "points": points,
                               "color": colour(c), "colors": [], "indices": []}],
                    "spheres": spheres,
                });
                self.entities.insert(
                    id.clone(),
                    Entity {
                        json: complete(json).to_string(),
                        until_ns: None,
                        spec: None,
                    },
                );
                vec![id]
            }
            b"VIEW_POINT" => {
                let Ok(kv) = parse_kv(&s) else {
                    return Vec::new();
                };
                let get = |k: &str| {
                    kv.iter()
                        .find(|(a, _)| a.eq_ignore_ascii_case(k))
                        .and_then(|(_, v)| v.parse::<f64>().ok())
                        .filter(|v| v.is_finite())
                };
                let (Some(x), Some(y)) = (get("x"), get("y")) else {
                    return Vec::new();
                };
                let id = "waypoint/active".to_string();
                let e = Self::marker_entity(&id, "active way-point", x, y, ACTIVE, ns);
                self.entities.insert(id.clone(), e);
                vec![id]
            }
            _ => {
                let Ok(r) = NodeReport::parse(&s) else {
                    return Vec::new();
                };
                if !(r.x.is_finite() && r.y.is_finite() && r.hdg.is_finite()) {
                    return Vec::new();
                }
                let id = entity_id("vehicle", &r.name);
                let life = self.opts.node_lifetime_s;
                let json = json!({
                    "timestamp": foxglove::timestamp(ns), "frame_id": foxglove::FRAME, "id": id,
                    "lifetime": duration(life), "frame_locked": false,
                    "metadata": [{"key": "name", "value": r.name},
                                 {"key": "speed", "value": format!("{:.2}", r.spd)}],
                    "arrows": [{"pose": foxglove::pose(r.x, r.y, r.dep, r.hdg),
                                "shaft_length": 1.5, "shaft_diameter": 0.4,
                                "head_length": 0.8, "head_diameter": 1.0, "color": colour(NODE)}],
                    "texts": [{"pose": foxglove::pose(r.x, r.y, 0.0, 90.0), "billboard": true,
                               "font_size": 12.0, "scale_invariant": true,
                               "color": colour(NODE), "text": r.name}],
                });
                self.entities.insert(
                    id.clone(),
                    Entity {
                        json: complete(json).to_string(),
                        until_ns: Some(ns + (life * 1e9) as u64),
                        spec: None,
                    },
                );
                vec![id]
            }
        }
    }
}

/// The obstacle outlines of an obstacle file (circles as 24-gons).
pub fn load_outlines(path: &std::path::Path) -> Result<Vec<Outline>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let obstacles =
        dcf_moos::obstacle_file::parse_obstacles(&text, path).map_err(|e| e.to_string())?;
    Ok(obstacles
        .into_iter()
        .map(|o| {
            let spec = dcf_moos::contact::format_contact(&o.obstacle, &o.label, None);
            Outline {
                pts: outline_of(&spec).map(|(p, _)| p).unwrap_or_default(),
                label: o.label,
                top: o.top_depth,
            }
        })
        .collect())
}

/// The seabed a mission names: the first block with `bathymetry`, `water_depth` or
/// `seabed_slope` (uSimAUV's or the front seat's keys), read as they read it.
pub fn mission_seabed(
    mission: &moos_lite::mission::Mission,
) -> Result<Option<auv_sim::Seabed>, String> {
    let block = mission.blocks.iter().find(|b| {
        ["bathymetry", "water_depth", "seabed_slope"]
            .iter()
            .any(|k| b.get(k).is_some())
    });
    match block {
        None => Ok(None),
        Some(b) => dcf_moos::vehicle_block::read_seabed(b, mission).map_err(|e| e.to_string()),
    }
}

/// The obstacle file a mission names: the first `obstacle_file` of any block, relative to the
/// mission file's folder.
pub fn mission_obstacle_file(mission: &moos_lite::mission::Mission) -> Option<std::path::PathBuf> {
    mission
        .blocks
        .iter()
        .find_map(|b| b.get_str("obstacle_file").map(|v| mission.relative_path(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prism_written_as_text_is_the_tree_serialized() {
        let pts = [(0.0, 0.0), (10.5, -2.25), (3.0, 1e-7), (-4.0, 7.0)];
        for (top, bottom) in [(0.0, 12.5), (3.3, 30.0), (0.0, f64::NAN)] {
            let tree = Json::from(prism(&pts, top, bottom)).to_string();
            assert_eq!(prism_json(&pts, top, bottom), tree);
        }
        assert_eq!(prism_json(&[], 0.0, 1.0), "[]");
    }

    #[test]
    fn a_scene_update_joined_from_serialized_entities_is_the_tree_serialized() {
        let entities: Vec<Json> = (0..3)
            .map(|i| {
                complete(
                    json!({"id": format!("e{i}"), "frame_id": "map", "lifetime": duration(1.5)}),
                )
            })
            .collect();
        for n in 0..=3 {
            let strings: Vec<String> = entities[..n].iter().map(Json::to_string).collect();
            assert_eq!(
                scene_update(strings.iter().map(String::as_str)),
                json!({"deletions": [], "entities": entities[..n]}).to_string()
            );
        }
    }
    use bytes::Bytes;
    use moos_lite::wire::Value;

    fn msg(key: &'static str, v: Value, t: f64) -> Message {
        Message::notify(key, v, t)
    }

    fn scene_ids(d: &Derived) -> Vec<String> {
        let j: Json = serde_json::from_str(&d.json).unwrap();
        j["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["id"].as_str().unwrap().to_string())
            .collect()
    }

    #[test]
    fn a_pose_per_xy_pair_and_a_path_per_period() {
        let mut d = Deriver::new(DeriveOptions::default());
        let mut out = Vec::new();
        d.on_message(&msg("NAV_HEADING", Value::Double(90.0), 1.0), 1, &mut out);
        d.on_message(&msg("NAV_X", Value::Double(1.0), 1.0), 2, &mut out);
        assert!(out.is_empty());
        d.on_message(&msg("NAV_Y", Value::Double(2.0), 1.0), 3, &mut out);
        let topics: Vec<Topic> = out.iter().map(|d| d.topic).collect();
        assert_eq!(topics, vec![Topic::Pose, Topic::Path]);
        out.clear();
        d.on_message(&msg("NAV_X", Value::Double(1.5), 1.1), 100, &mut out);
        d.on_message(&msg("NAV_Y", Value::Double(2.5), 1.1), 101, &mut out);
        assert_eq!(out.len(), 1, "no second path within the period");
        let p: Json = serde_json::from_str(&out[0].json).unwrap();
        assert_eq!(p["pose"]["position"]["x"], 1.5);
    }

    #[test]
    fn the_scene_holds_file_obstacles_contacts_waypoints_and_vehicles() {
        let file = [Outline {
            label: "rock".into(),
            pts: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)],
            top: None,
        }];
        let mut d = Deriver::new(DeriveOptions::default()).with_outlines(&file);
        let mut out = Vec::new();
        let s = |k: &'static str, v: &str| msg(k, Value::String(Bytes::from(v.to_string())), 10.0);
        d.on_message(
            &s("SONAR_CONTACT", "x=5,y=5,radius=1,label=c1"),
            1,
            &mut out,
        );
        // the first message also brings the first full scene
        assert_eq!(out.len(), 2);
        assert_eq!(scene_ids(&out[0]), vec!["contact/c1"]);
        assert_eq!(scene_ids(&out[1]), vec!["contact/c1", "obstacle/rock"]);
        out.clear();
        d.on_message(
            &s("VIEW_SEGLIST", "pts={40,8:80,0},label=wpts"),
            2,
            &mut out,
        );
        d.on_message(&s("VIEW_POINT", "x=40,y=8,label=next"), 3, &mut out);
        d.on_message(
            &s("NODE_REPORT", "NAME=bravo,X=3,Y=4,SPD=1,HDG=45,TIME=10"),
            4,
            &mut out,
        );
        d.on_message(
            &s("GIVEN_OBSTACLE", "pts={10,10:12,10:12,12},label=g1"),
            5,
            &mut out,
        );
        d.on_message(&s("SONAR_CONTACT", "not a contact"), 6, &mut out);
        d.on_message(
            &s("VIEW_SEGLIST", "pts={0,0:9,14:40,8},label=auv1_route"),
            7,
            &mut out,
        );
        let ids: Vec<Vec<String>> = out.iter().map(scene_ids).collect();
        assert_eq!(
            ids,
            vec![
                vec!["waypoints"],
                vec!["waypoint/active"],
                vec!["vehicle/bravo"],
                vec!["obstacle/g1"],
                vec!["route"]
            ]
        );
        // a contact lapses after its lifetime (5 s), the file's obstacles never do
        out.clear();
        let full = d.full_scene(6_000_000_000).unwrap();
        assert_eq!(
            scene_ids(&full),
            vec![
                "obstacle/g1",
                "obstacle/rock",
                "route",
                "vehicle/bravo",
                "waypoint/active",
                "waypoints"
            ]
        );
        let j: Json = serde_json::from_str(&full.json).unwrap();
        let rock = &j["entities"][1];
        assert_eq!(rock["lines"][0]["type"], 1, "a closed outline");
        assert_eq!(rock["lines"][0]["points"].as_array().unwrap().len(), 3);
        // the route is a line of its own, without the way-points' markers
        let route = &j["entities"][2];
        assert_eq!(route["lines"][0]["points"].as_array().unwrap().len(), 3);
        assert_eq!(route["spheres"].as_array().unwrap().len(), 0);
        assert_eq!(j["entities"][5]["spheres"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn in_the_water_column_rocks_are_solids_to_their_tops_over_a_seabed_surface() {
        let square = vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)];
        let rocks = [
            Outline {
                label: "low".into(),
                pts: square.clone(),
                top: Some(9.0),
            },
            Outline {
                label: "tall".into(),
                pts: square.iter().map(|(x, y)| (x + 10.0, *y)).collect(),
                top: None,
            },
        ];
        let mut d = Deriver::new(DeriveOptions::default())
            .with_water(&rocks, Some(auv_sim::Seabed::Flat(15.0)));
        let scene: Json = serde_json::from_str(&d.full_scene(0).unwrap().json).unwrap();
        let entity = |id: &str| {
            scene["entities"]
                .as_array()
                .unwrap()
                .iter()
                .find(|e| e["id"] == id)
                .cloned()
                .unwrap_or_else(|| panic!("no {id}"))
        };
        let zs = |e: &Json| -> (f64, f64) {
            e["triangles"][0]["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p["z"].as_f64().unwrap())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
                    (a.min(z), b.max(z))
                })
        };
        // the low rock from the seabed (-15) to its top (-9); the tall one to the surface
        assert_eq!(zs(&entity("obstacle/low")), (-15.0, -9.0));
        assert_eq!(zs(&entity("obstacle/tall")), (-15.0, 0.0));
        assert_eq!(
            entity("obstacle/low")["texts"][0]["text"],
            "low (top 9.0 m)"
        );
        // the seabed: a surface of SEABED_CELLS x SEABED_CELLS cells, two triangles each
        let bed = entity("seabed");
        let n = SEABED_CELLS;
        assert_eq!(
            bed["triangles"][0]["points"].as_array().unwrap().len(),
            (n + 1) * (n + 1)
        );
        assert_eq!(
            bed["triangles"][0]["indices"].as_array().unwrap().len(),
            n * n * 6
        );
        assert_eq!(zs(&bed), (-15.0, -15.0));
        // a surface mission's scene has no solids and no seabed
        let mut flat = Deriver::new(DeriveOptions::default()).with_outlines(&[Outline {
            label: "a".into(),
            pts: square,
            top: None,
        }]);
        let scene: Json = serde_json::from_str(&flat.full_scene(0).unwrap().json).unwrap();
        assert_eq!(scene["entities"].as_array().unwrap().len(), 1);
        assert_eq!(scene["entities"][0]["triangles"], json!([]));
    }

    #[test]
    fn a_full_scene_comes_every_period() {
        let mut d = Deriver::new(DeriveOptions::default()).with_outlines(&[Outline {
            label: "a".into(),
            pts: vec![(0.0, 0.0), (1.0, 1.0)],
            top: None,
        }]);
        let mut out = Vec::new();
        let nav = msg("NAV_DEPTH", Value::Double(0.0), 1.0);
        for i in 0..50u64 {
            d.on_message(&nav, i * 100_000_000, &mut out);
        }
        // 5 s of messages: full scenes at 0, 2 and 4 s
        assert_eq!(out.iter().filter(|d| d.topic == Topic::Scene).count(), 3);
    }

    #[test]
    fn contact_expiry_becomes_a_lifetime() {
        let mut d = Deriver::new(DeriveOptions::default());
        let mut out = Vec::new();
        d.on_message(
            &msg(
                "SONAR_CONTACT",
                Value::String(Bytes::from_static(b"x=1,y=1,radius=1,label=k,expires=12.5")),
                10.0,
            ),
            1,
            &mut out,
        );
        let j: Json = serde_json::from_str(&out[0].json).unwrap();
        assert_eq!(j["entities"][0]["lifetime"]["sec"], 2);
        assert_eq!(j["entities"][0]["lifetime"]["nsec"], 500_000_000);
    }
}
