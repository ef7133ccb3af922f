//! The MOOS app runtime: what CMOOSApp and AppCastingMOOSApp give a C++ app.
//!
//! An app implements [`MoosApp`]; [`run`] does the rest: the command line every MOOS app
//! takes (`AppName mission.moos [--alias=NAME | NAME]`, `--moos_host`, `--moos_port`,
//! `--moos_time_warp`, `-e`, `-i`, `-h`, `-v`), the mission block looked up by run name,
//! config warnings for unknown keys, the connection (with reconnect), `on_connect` at every
//! connection, mail batched per tick, `iterate` at `AppTick` Hz of MOOS time (so
//! MOOSTimeWarp speeds it up), `<RUNNAME>_STATUS` every 2 s, and AppCast reports on
//! `APPCAST_REQ`.
//!
//! App callbacks are plain synchronous functions: they read mail and post through an
//! [`AppContext`], and the runtime sends what they posted when they return.

mod cli;
mod context;
mod error_text;
mod held;
pub mod log_count;
mod log_filter;
mod runtime;
mod status;
mod ticker;

pub use cli::AppArgs;
pub use context::{AppContext, Outgoing};
pub use error_text::error_text;
pub use log_filter::{init_stderr_logging, log_filter};
pub use runtime::{AppInfo, MoosApp, STANDARD_KEYS, run, run_with_args};
pub use status::ProcessStats;

/// Whether log lines on stderr may carry ANSI colour: only on a terminal, and never with
/// `NO_COLOR` set (no-color.org). A launcher's or a script's output is plain text.
pub fn stderr_colour() -> bool {
    std::env::var_os("NO_COLOR").is_none() && std::io::IsTerminal::is_terminal(&std::io::stderr())
}
