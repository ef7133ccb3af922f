//! Decentralized control functions (DCF) guidance for a non-holonomic AUV.
//!
//! Pure maths after "Decentralized Control Functions In Trajectory Guidance Of A
//! Non-Holonomic AUV": no I/O, no clocks, no allocation per step once a
//! [`Guidance`] is built. Everything works in the paper's frame (x east, y north,
//! angles counter-clockwise from east, eq 20); [`frames`] converts to and from
//! MOOS's compass convention.
//!
//! Module map (one idea each):
//! - [`frames`]: paper frame <-> compass, angle wrapping;
//! - [`features`]: way-points, circles, convex polygons, signed distance and
//!   incident normal (eqs 2-3, 9);
//! - [`control`]: potentials and control functions (eqs 6, 7, 12) with the
//!   log-domain overflow guard;
//! - [`rotor`]: rotor direction (eqs 13-15) and the rotor cut-off;
//! - [`acceleration`]: the total acceleration a_Σ (eqs 11, 16);
//! - [`sensor`]: sensor range and occlusion (section V);
//! - [`command`]: the command law (eqs 19-21);
//! - [`robust`]: the `robust` profile's command law;
//! - [`column`]: the water column: obstacles with a top, the depth band, 3D clearance;
//! - [`depth_command`]: a leg's depth or altitude as the depth command, within the limits;
//! - [`r3`]: the R³ profile: the vertical channel, over a rock or round it;
//! - [`route`]: the shortest way through known obstacles, and following it;
//! - [`lane`]: a leg flown as a line (the track point a lead ahead, the cross-track error);
//! - [`current`]: the water current estimated from the navigated track;
//! - [`nav_filter`]: the navigated position, dead-reckoned and corrected toward each fix;
//! - [`params`]: parameters and their profile defaults;
//! - [`guidance`]: the stateful [`Guidance`] (way-points, the (k-1) memory).
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod acceleration;
pub mod column;
pub mod command;
pub mod control;
pub mod current;
pub mod depth_command;
pub mod error;
pub mod features;
pub mod frames;
pub mod guidance;
pub mod heading_filter;
pub mod lane;
pub mod nav_filter;
pub mod params;
pub mod r3;
pub mod ray;
pub mod robust;
pub mod rotor;
pub mod route;
pub mod sensor;

/// A vector in the paper's frame (x east, y north), metres or m/s or m/s².
pub type Vec2 = nalgebra::Vector2<f64>;

pub use column::{ColumnObstacle, DepthBand};
pub use command::Command;
pub use depth_command::{DepthCommander, DepthGoal, DepthLimits};
pub use error::{GeometryError, ParamError};
pub use features::{Circle, Contact, Obstacle, Polygon};
pub use guidance::{Guidance, MeasuredState};
pub use lane::{LaneFollowing, OnLane};
pub use params::{GuidanceParams, Law, Limits, Occlusion, Profile, RobustParams, SpeedCmd, YawLaw};
pub use sensor::Sensor;
