//! The live view of a MOOS community: pFoxglove.
//!
//! - [`bridge`]: the app: the bus as Foxglove WebSocket channels (the SDK's server), the
//!   derived channels of [`moos_mcap::derive`], posts from viewers on an allow-list;
//! - [`publish`]: what a viewer's post means, or why it is refused (pure);
//! - [`http`]: the map page's small HTTP server (a pure request parser, a bounded server);
//! - [`config`]: the block.
//!
//! The map page (`assets/map.html`) is one self-contained file: it speaks the Foxglove
//! WebSocket protocol to the bridge, as any Foxglove client does, and draws with SVG.

#[cfg(feature = "bridge")]
pub mod bridge;
#[cfg(feature = "bridge")]
pub mod config;
pub mod http;
pub mod publish;

#[cfg(feature = "bridge")]
pub use bridge::Foxglove;

/// The map page, served at `/`.
pub const MAP_PAGE: &str = include_str!("../assets/map.html");
