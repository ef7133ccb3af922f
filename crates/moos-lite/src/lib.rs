//! moos-lite: the MOOS V10 protocol in Rust.
//!
//! - [`app`]: the MOOS app runtime (command line, AppTick, status, AppCast);
//! - [`ivp`]: MOOS-IvP string formats (polygons, node reports, AppCast);
//! - [`launch`]: the ANTLER block (which processes a mission runs);
//! - [`local_time`]: wall-clock dates as `ctime` prints them;
//! - [`mission`]: the `.moos` mission-file reader;
//! - [`wire`]: messages, packets, the banner (bytes <-> values, no I/O);
//! - [`db`]: the variable store and subscription rules of a MOOSDB (pure state);
//! - [`server`]: a MOOSDB-compatible TCP server;
//! - [`client`]: an async MOOS client with heart-beat, skew and reconnect.
//!
//! Latitude and longitude are not the bus's business: the `moos-geodesy` crate converts them
//! as MOOS's own MOOSGeodesy library does.

#![forbid(unsafe_code)]

pub mod app;
pub mod client;
pub mod db;
pub mod ivp;
pub mod launch;
pub mod local_time;
pub mod mission;
pub mod server;
pub mod wire;
