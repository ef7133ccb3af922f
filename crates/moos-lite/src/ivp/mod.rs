//! The string formats of MOOS-IvP that apps exchange over the bus: comma-separated
//! `key=value` lists, `XYPolygon`/`XYPoint`/`XYSegList` specs, `NODE_REPORT`, and AppCast.
//! Parsing is strict: a malformed string is an error that says what is wrong, never a
//! half-read value.

mod appcast;
mod geometry;
mod kv;
mod node_report;

pub use appcast::{AppCast, AppCastRequest};
pub use geometry::{XYCircle, XYPoint, XYPolygon, XYSegList, format_pts, parse_pts, parse_pts_z};
pub use kv::{KvError, format_num, parse_kv};
pub use node_report::NodeReport;
