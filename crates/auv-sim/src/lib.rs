//! Iver 2 AUV simulation for DCF guidance: the decoupled second-order surge
//! speed and yaw-rate closed loops of eqs 17-18 with exact zero-order hold and
//! level/rate saturation, the kinematics, the sonar model of section V, and real water:
//! a current, navigation noise and a noisy sonar; and the water column: the depth the front
//! seat holds ([`depth`]), the seabed ([`seabed`], from an ESRI ASCII grid: [`asc`]), obstacles
//! with a top and what they mean for a vehicle at a depth ([`water`]), and a GPS that works
//! only at the surface ([`disturbance`]).
//! Pure and deterministic: time is the sample index you step.
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod asc;
pub mod depth;
pub mod disturbance;
pub mod error;
pub mod heading;
pub mod lag;
pub mod seabed;
pub mod sim_vehicle;
pub mod sonar;
pub mod sonar_noise;
pub mod trajectory;
pub mod vehicle;
pub mod water;

pub use asc::{AscError, parse_asc};
pub use depth::{DepthChannel, DepthParams, DepthState};
pub use disturbance::{Disturbance, DisturbanceParams, Rng};
pub use error::SimError;
pub use heading::heading_control;
pub use lag::{LagState, SecondOrderLag};
pub use seabed::{Bathymetry, Seabed};
pub use sim_vehicle::{Nav, SimVehicle, StepEvents};
pub use sonar::Sonar;
pub use sonar_noise::{BeamView, ContactSource, NoisySonar, SonarContact, SonarNoise};
pub use trajectory::TrajectoryWriter;
pub use vehicle::{DynamicsParams, Vehicle, VehicleState};
pub use water::{Hit, Water};
