//! Iver 2 AUV simulation for DCF guidance: the decoupled second-order surge
//! speed and yaw-rate closed loops of eqs 17-18 with exact zero-order hold and
//! level/rate saturation, the kinematics, the sonar model of section V, and real water:
//! a current, navigation noise and a noisy sonar.
//! Pure and deterministic: time is the sample index you step.
#![forbid(unsafe_code)]

pub mod disturbance;
pub mod error;
pub mod heading;
pub mod lag;
pub mod sonar;
pub mod sonar_noise;
pub mod trajectory;
pub mod vehicle;

pub use disturbance::{Disturbance, DisturbanceParams, Rng};
pub use error::SimError;
pub use heading::heading_control;
pub use lag::{LagState, SecondOrderLag};
pub use sonar::Sonar;
pub use sonar_noise::{ContactSource, NoisySonar, SonarContact, SonarNoise};
pub use trajectory::TrajectoryWriter;
pub use vehicle::{DynamicsParams, Vehicle, VehicleState};
