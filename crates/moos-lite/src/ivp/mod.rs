//! The string formats of MOOS-IvP that apps exchange over the bus: comma-separated
//! `key=value` lists, `XYPolygon`/`XYPoint`/`XYSegList` specs, MOOS-IvP's seglist (pattern)
//! and polygon strings, `NODE_REPORT`, and AppCast.
//! Parsing is strict: a malformed string is an error that says what is wrong, never a
//! half-read value.

mod appcast;
mod geometry;
mod kv;
mod node_report;

pub use appcast::{AppCast, AppCastRequest};
pub use geometry::{
    ConvexPolygon, MAX_SPEC_BYTES, MAX_VERTICES, PatternError, PolyFormat, SegFormat, SegList,
    Vertex, XYCircle, XYPoint, XYPolygon, XYSegList, format_pts, is_convex, parse_pts,
    string_to_polygon, string_to_seglist,
};
pub use kv::{KvError, format_num, parse_kv};
pub use node_report::NodeReport;
