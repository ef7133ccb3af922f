//! Which log lines a program prints: `RUST_LOG` as a list of `level` and `target=level`
//! directives (`warn`, `info,moos_lite::server=debug`), read by tracing-subscriber's
//! [`Targets`]. Span and field filters (`[span{field=x}]`) are not taken: they need a regular
//! expression engine in every program, a quarter of a small app's code, for a feature a
//! vehicle's logs do not use. A value that does not read is said on stderr, naming it, and the
//! program's default is used.

use std::str::FromStr;

use tracing_subscriber::filter::Targets;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

/// Logs on stderr for a tool or the DB, as [`log_filter`] says, with colour if `ansi` (an app's
/// runtime sets up its own, which also counts warnings). A second call keeps the first set-up.
pub fn init_stderr_logging(program: &str, default: &str, ansi: bool) {
    let _ = tracing_subscriber::registry()
        .with(log_filter(program, default))
        .with(
            tracing_subscriber::fmt::layer()
                .with_ansi(ansi)
                .with_writer(std::io::stderr),
        )
        .try_init();
}

/// The filter `RUST_LOG` asks for, or `default` (a directive list such as `"info"`) when it
/// is unset, empty or unreadable; an unreadable one is reported on stderr as `program: ...`.
pub fn log_filter(program: &str, default: &str) -> Targets {
    let given = std::env::var("RUST_LOG").ok();
    let (filter, complaint) = filter_from(given.as_deref(), default);
    if let Some(c) = complaint {
        eprintln!("{program}: {c}");
    }
    filter
}

/// [`log_filter`] without the environment and stderr: the filter, and what to say if the
/// given value was not used.
fn filter_from(given: Option<&str>, default: &str) -> (Targets, Option<String>) {
    let fallback = || Targets::from_str(default).unwrap_or_else(|_| Targets::new());
    match given.map(str::trim) {
        None | Some("") => (fallback(), None),
        Some(v) => match Targets::from_str(v) {
            Ok(t) => (t, None),
            Err(e) => (
                fallback(),
                Some(format!(
                    "RUST_LOG={v:?} not understood ({e}): logging at {default:?} (use level or target=level, comma-separated)"
                )),
            ),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing::Level;

    #[test]
    fn unset_or_empty_uses_the_default_quietly() {
        for given in [None, Some(""), Some("  ")] {
            let (f, said) = filter_from(given, "warn");
            assert!(said.is_none());
            assert!(f.would_enable("moos_lite", &Level::WARN));
            assert!(!f.would_enable("moos_lite", &Level::INFO));
        }
    }

    #[test]
    fn levels_and_targets_are_read() {
        let (f, said) = filter_from(Some("info,moos_lite::server=debug"), "warn");
        assert!(said.is_none());
        assert!(f.would_enable("p_guide_dcf", &Level::INFO));
        assert!(!f.would_enable("p_guide_dcf", &Level::DEBUG));
        assert!(f.would_enable("moos_lite::server::connection", &Level::DEBUG));
        assert!(!f.would_enable("moos_lite::server", &Level::TRACE));
        let (f, _) = filter_from(Some("off"), "info");
        assert!(!f.would_enable("moos_lite", &Level::ERROR));
    }

    #[test]
    fn a_value_that_does_not_read_is_named_and_the_default_used() {
        let (f, said) = filter_from(Some("moos_lite=loud"), "info");
        let said = said.expect("a complaint");
        assert!(said.contains("RUST_LOG=\"moos_lite=loud\""), "{said}");
        assert!(f.would_enable("moos_lite", &Level::INFO));
        assert!(!f.would_enable("moos_lite", &Level::DEBUG));
    }
}
