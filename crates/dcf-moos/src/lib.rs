//! The boundary between the DCF libraries and MOOS, in one place:
//!
//! - [`contact`]: obstacles as MOOS-IvP strings (`SONAR_CONTACT`, `GIVEN_OBSTACLE`,
//!   `VIEW_POLYGON`) <-> [`dcf::Obstacle`];
//! - [`obstacle_file`]: the bench's obstacle files;
//! - [`nav`]: MOOS navigation units and the compass frame <-> the paper's frame;
//! - [`waypoints`]: way-point lists with their depths or altitudes;
//! - [`vehicle_block`]: the simulated vehicle's keys in a simulator's block (uSimAUV, the
//!   simulated front seat), read once for both.
#![forbid(unsafe_code)]

pub mod contact;
pub mod nav;
pub mod obstacle_file;
pub mod vehicle_block;
pub mod waypoints;

pub use contact::{
    ContactSpec, format_contact, format_contact_in_column, parse_contact, view_polygon,
};
pub use obstacle_file::{LabeledObstacle, ObstacleFileError, load_obstacles, parse_obstacles};
