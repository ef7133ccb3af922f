//! Sharing MOOS variables between communities over UDP, as MOOS's `pShare` does
//! (`shared/pshare/PSHARE.md`).
//!
//! - [`datagram`]: one datagram = one MOOS message in the wire layout, bounded and checked;
//! - [`route`]: the route, output and input directives (long-hand, `-o=`/`-i=` shorthand,
//!   `PSHARE_CMD`), parsed into values with typed errors;
//! - [`router`]: which (destination name, address) pairs a message goes to now, honouring each
//!   route's frequency, and the `PSHARE_OUTPUT_SUMMARY` / `PSHARE_INPUT_SUMMARY` strings;
//! - [`config`]: the `ProcessConfig` block, errors at file:line:key;
//! - [`share`]: the app's logic without sockets: mail to queued datagrams, datagrams to posts,
//!   run-time commands, summaries and the AppCast.
//!
//! Those are pure: no sockets, no clock (time is a number passed in). Around them, the
//! `pShareLite` app:
//!
//! - [`sockets`]: the UDP sockets (one to send, one per input) and their tasks;
//! - [`app`]: [`share::Share`] wired to the app runtime and the sockets.

pub mod app;
pub mod config;
pub mod datagram;
pub mod route;
pub mod router;
pub mod share;
pub mod sockets;

pub use datagram::{DatagramError, MAX_DATAGRAM_IN, MAX_DATAGRAM_OUT, ShareError};
pub use route::{Command, Endpoint, InputSpec, Multicast, OutputSpec, RouteError, Source, Target};
pub use router::{Delivery, Registration, RouteId, Router};
