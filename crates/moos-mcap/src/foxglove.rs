//! The derived viewing channels' records and schemas, in Foxglove's well-known JSON schemas
//! (`foxglove.PoseInFrame`, `foxglove.PosesInFrame`, `foxglove.LocationFix`, `foxglove.Log`,
//! `foxglove.SceneUpdate`), field for field as the Foxglove schemas define them
//! ([`crate::derive`] computes them). They are for viewing only: replay and conversion skip
//! them.

use serde_json::{Value as Json, json};

pub const POSE_TOPIC: &str = "/nav/pose";
pub const PATH_TOPIC: &str = "/nav/path";
pub const FIX_TOPIC: &str = "/nav/fix";
pub const LOG_TOPIC: &str = "/log";
pub const SCENE_TOPIC: &str = "/scene";

/// The frame of `/nav/pose` and `/nav/path`: MOOS's local grid (x east, y north, metres).
pub const FRAME: &str = "moos_local";

/// Whether a topic is a derived one (everything that is not a MOOS variable).
pub fn is_derived(topic: &str) -> bool {
    matches!(
        topic,
        POSE_TOPIC | PATH_TOPIC | FIX_TOPIC | LOG_TOPIC | SCENE_TOPIC
    )
}

fn time_schema() -> Json {
    json!({"type":"object","title":"time","properties":{
        "sec":{"type":"integer","minimum":0},
        "nsec":{"type":"integer","minimum":0,"maximum":999_999_999}}})
}

fn pose_schema() -> Json {
    json!({"title":"foxglove.Pose","type":"object","properties":{
        "position":{"title":"foxglove.Vector3","type":"object","properties":{
            "x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},
        "orientation":{"title":"foxglove.Quaternion","type":"object","properties":{
            "x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}})
}

/// `(schema name, JSON schema)` of each derived channel.
pub fn pose_in_frame_schema() -> (&'static str, String) {
    let s = json!({"title":"foxglove.PoseInFrame","description":"A timestamped pose for an object or reference frame in 3D space","type":"object","properties":{
        "timestamp":time_schema(),"frame_id":{"type":"string"},"pose":pose_schema()}});
    ("foxglove.PoseInFrame", s.to_string())
}

pub fn poses_in_frame_schema() -> (&'static str, String) {
    let s = json!({"title":"foxglove.PosesInFrame","description":"An array of timestamped poses for an object or reference frame in 3D space","type":"object","properties":{
        "timestamp":time_schema(),"frame_id":{"type":"string"},
        "poses":{"type":"array","items":pose_schema()}}});
    ("foxglove.PosesInFrame", s.to_string())
}

pub fn location_fix_schema() -> (&'static str, String) {
    let s = json!({"title":"foxglove.LocationFix","description":"A navigation satellite fix for any Global Navigation Satellite System","type":"object","properties":{
        "timestamp":time_schema(),"frame_id":{"type":"string"},
        "latitude":{"type":"number"},"longitude":{"type":"number"},"altitude":{"type":"number"},
        "position_covariance":{"type":"array","items":{"type":"number"},"minItems":9,"maxItems":9},
        "position_covariance_type":{"title":"foxglove.PositionCovarianceType","oneOf":[
            {"title":"UNKNOWN","const":0},{"title":"APPROXIMATED","const":1},
            {"title":"DIAGONAL_KNOWN","const":2},{"title":"KNOWN","const":3}]}}});
    ("foxglove.LocationFix", s.to_string())
}

pub fn log_schema() -> (&'static str, String) {
    let s = json!({"title":"foxglove.Log","description":"A log message","type":"object","properties":{
        "timestamp":time_schema(),
        "level":{"title":"foxglove.LogLevel","oneOf":[
            {"title":"UNKNOWN","const":0},{"title":"DEBUG","const":1},{"title":"INFO","const":2},
            {"title":"WARNING","const":3},{"title":"ERROR","const":4},{"title":"FATAL","const":5}]},
        "message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},
        "line":{"type":"integer","minimum":0}}});
    ("foxglove.Log", s.to_string())
}

fn colour_schema() -> Json {
    json!({"title":"foxglove.Color","type":"object","properties":{
        "r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}})
}

fn vector3_schema() -> Json {
    json!({"title":"foxglove.Vector3","type":"object","properties":{
        "x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}})
}

/// `foxglove.SceneUpdate`, with the entity primitives the scene uses (lines, spheres, arrows,
/// texts); the others are listed as arrays so a client knows the fields.
pub fn scene_update_schema() -> (&'static str, String) {
    let point3 = json!({"title":"foxglove.Point3","type":"object","properties":{
        "x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}});
    let line = json!({"title":"foxglove.LinePrimitive","type":"object","properties":{
        "type":{"title":"foxglove.LineType","oneOf":[{"title":"LINE_STRIP","const":0},
            {"title":"LINE_LOOP","const":1},{"title":"LINE_LIST","const":2}]},
        "pose":pose_schema(),"thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},
        "points":{"type":"array","items":point3},"color":colour_schema(),
        "colors":{"type":"array","items":colour_schema()},
        "indices":{"type":"array","items":{"type":"integer","minimum":0}}}});
    let sphere = json!({"title":"foxglove.SpherePrimitive","type":"object","properties":{
        "pose":pose_schema(),"size":vector3_schema(),"color":colour_schema()}});
    let arrow = json!({"title":"foxglove.ArrowPrimitive","type":"object","properties":{
        "pose":pose_schema(),"shaft_length":{"type":"number"},"shaft_diameter":{"type":"number"},
        "head_length":{"type":"number"},"head_diameter":{"type":"number"},"color":colour_schema()}});
    let text = json!({"title":"foxglove.TextPrimitive","type":"object","properties":{
        "pose":pose_schema(),"billboard":{"type":"boolean"},"font_size":{"type":"number"},
        "scale_invariant":{"type":"boolean"},"color":colour_schema(),"text":{"type":"string"}}});
    let entity = json!({"title":"foxglove.SceneEntity","type":"object","properties":{
        "timestamp":time_schema(),"frame_id":{"type":"string"},"id":{"type":"string"},
        "lifetime":{"type":"object","title":"duration","properties":{
            "sec":{"type":"integer"},"nsec":{"type":"integer","minimum":0,"maximum":999_999_999}}},
        "frame_locked":{"type":"boolean"},
        "metadata":{"type":"array","items":{"title":"foxglove.KeyValuePair","type":"object",
            "properties":{"key":{"type":"string"},"value":{"type":"string"}}}},
        "arrows":{"type":"array","items":arrow},
        "cubes":{"type":"array","items":{"type":"object"}},
        "spheres":{"type":"array","items":sphere},
        "cylinders":{"type":"array","items":{"type":"object"}},
        "lines":{"type":"array","items":line},
        "triangles":{"type":"array","items":{"type":"object"}},
        "texts":{"type":"array","items":text},
        "models":{"type":"array","items":{"type":"object"}}}});
    let s = json!({"title":"foxglove.SceneUpdate","description":"An update to the entities displayed in a 3D scene","type":"object","properties":{
        "deletions":{"type":"array","items":{"title":"foxglove.SceneEntityDeletion","type":"object","properties":{
            "timestamp":time_schema(),
            "type":{"title":"foxglove.SceneEntityDeletionType","oneOf":[{"title":"MATCHING_ID","const":0},{"title":"ALL","const":1}]},
            "id":{"type":"string"}}}},
        "entities":{"type":"array","items":entity}}});
    ("foxglove.SceneUpdate", s.to_string())
}

/// Foxglove's `time` from Unix nanoseconds.
pub fn timestamp(ns: u64) -> Json {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// A pose on the local grid from MOOS's x, y, depth and compass heading (degrees clockwise
/// from north): Foxglove's z is up, yaw counter-clockwise from x (east).
pub fn pose(x: f64, y: f64, depth: f64, heading_deg: f64) -> Json {
    let yaw = (90.0 - heading_deg).to_radians();
    json!({"position":{"x":x,"y":y,"z":-depth},
           "orientation":{"x":0.0,"y":0.0,"z":(yaw / 2.0).sin(),"w":(yaw / 2.0).cos()}})
}

pub fn pose_in_frame(ns: u64, pose: Json) -> Json {
    json!({"timestamp": timestamp(ns), "frame_id": FRAME, "pose": pose})
}

pub fn poses_in_frame(ns: u64, poses: &[Json]) -> Json {
    json!({"timestamp": timestamp(ns), "frame_id": FRAME, "poses": poses})
}

/// [`poses_in_frame`] serialized, from poses already serialized: the same bytes, without
/// building the tree of every pose again (a path holds thousands).
pub fn poses_in_frame_json(ns: u64, poses: &[String]) -> String {
    // serde_json writes an object's keys in order: frame_id, poses, timestamp
    let mut s = format!(r#"{{"frame_id":{},"poses":["#, Json::from(FRAME));
    for (i, p) in poses.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        s.push_str(p);
    }
    s.push_str(&format!(r#"],"timestamp":{}}}"#, timestamp(ns)));
    s
}

pub fn location_fix(ns: u64, lat: f64, lon: f64, depth: f64) -> Json {
    json!({"timestamp": timestamp(ns), "frame_id": FRAME, "latitude": lat, "longitude": lon,
           "altitude": -depth, "position_covariance": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "position_covariance_type": 0})
}

/// Foxglove's log levels used here.
pub const LEVEL_INFO: u8 = 2;
pub const LEVEL_WARNING: u8 = 3;

pub fn log(ns: u64, level: u8, name: &str, message: &str) -> Json {
    json!({"timestamp": timestamp(ns), "level": level, "message": message, "name": name,
           "file": "", "line": 0})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_joined_from_serialized_poses_is_the_tree_serialized() {
        for n in [0, 1, 3] {
            let poses: Vec<Json> = (0..n)
                .map(|i| pose(i as f64, -2.5 * i as f64, 3.0, 45.0 * i as f64))
                .collect();
            let strings: Vec<String> = poses.iter().map(Json::to_string).collect();
            let ns = 1_798_154_413_950_442_123;
            assert_eq!(
                poses_in_frame_json(ns, &strings),
                poses_in_frame(ns, &poses).to_string()
            );
        }
    }

    #[test]
    fn heading_north_is_yaw_90_degrees() {
        let p = pose(1.0, 2.0, 3.0, 0.0);
        let z = p["orientation"]["z"].as_f64().unwrap();
        let w = p["orientation"]["w"].as_f64().unwrap();
        assert!((2.0 * z.atan2(w) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(p["position"]["z"], -3.0);
    }

    #[test]
    fn schemas_parse_and_carry_foxglove_names() {
        for (name, s) in [
            pose_in_frame_schema(),
            poses_in_frame_schema(),
            location_fix_schema(),
            log_schema(),
        ] {
            let j: Json = serde_json::from_str(&s).unwrap();
            assert_eq!(j["title"], name);
            assert!(j["properties"]["timestamp"].is_object());
        }
        let (name, s) = scene_update_schema();
        let j: Json = serde_json::from_str(&s).unwrap();
        assert_eq!(j["title"], name);
        assert!(j["properties"]["entities"]["items"]["properties"]["lines"].is_object());
        {}
    }
}
