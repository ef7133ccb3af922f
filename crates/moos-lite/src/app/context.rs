//! What an app sees during a callback: the time, its identity, and a place to post.

use std::collections::{BTreeSet, VecDeque};

use crate::wire::{Message, Value};

/// Something an app asked to send; the runtime passes it to the client after the callback.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    Notify {
        key: String,
        value: Value,
        src_aux: Option<String>,
    },
    Register {
        var: String,
        interval: f64,
    },
    Unregister {
        var: String,
    },
    RegisterWildcard {
        var_pattern: String,
        app_pattern: String,
        interval: f64,
    },
    /// A message posted as it is, keeping its source (libMOOS `Post(msg, true)`); see
    /// [`AppContext::post_keep_source`].
    KeepSource(Message),
}

/// The run warning raised when [`AppContext::post_keep_source`] drops a message.
pub const KEEP_SOURCE_DROPPED: &str =
    "messages to post under their own source came while disconnected from the MOOSDB: dropped";

/// Most recent events kept for the AppCast.
const MAX_EVENTS: usize = 20;
/// Distinct run warnings kept; later new ones are counted under [`OTHER_WARNINGS`].
pub const MAX_RUN_WARNINGS: usize = 64;
/// The run warning that counts warnings beyond [`MAX_RUN_WARNINGS`].
pub const OTHER_WARNINGS: &str = "more distinct run warnings than the AppCast holds (not logged)";
/// Longest warning or event text, in bytes: input quoted in a warning cannot grow the
/// AppCast or flood the log.
pub const MAX_TEXT: usize = 200;

/// `text` cut to `max` bytes at a character boundary, with an ellipsis when cut.
fn bounded_to(mut text: String, max: usize) -> String {
    if text.len() > max {
        let mut end = max;
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        text.truncate(end);
        text.push_str("...");
    }
    text
}

fn bounded(text: String) -> String {
    bounded_to(text, MAX_TEXT)
}

/// The app's side of the runtime during one callback.
#[derive(Debug)]
pub struct AppContext {
    run_name: String,
    app_name: String,
    community: String,
    time_warp: f64,
    now: f64,
    start_time: f64,
    iteration: u64,
    connected: bool,
    pub(crate) outbox: Vec<Outgoing>,
    pub(crate) published: BTreeSet<String>,
    pub(crate) subscribed: BTreeSet<String>,
    pub(crate) config_warnings: Vec<String>,
    pub(crate) run_warnings: Vec<(u64, String)>,
    pub(crate) events: VecDeque<String>,
    pub(crate) mail_dropped: u64,
    pub(crate) keep_source_dropped: u64,
    /// Asks the runtime for an iterate now (see [`AppContext::wake_handle`]).
    wake: std::sync::Arc<tokio::sync::Notify>,
}

impl AppContext {
    /// A context outside any runtime (for tests of an app's logic).
    pub fn new(app_name: &str, run_name: &str, now: f64) -> Self {
        AppContext {
            run_name: run_name.to_string(),
            app_name: app_name.to_string(),
            community: String::new(),
            time_warp: 1.0,
            now,
            start_time: now,
            iteration: 0,
            connected: false,
            outbox: Vec::new(),
            published: BTreeSet::new(),
            subscribed: BTreeSet::new(),
            config_warnings: Vec::new(),
            run_warnings: Vec::new(),
            events: VecDeque::new(),
            mail_dropped: 0,
            keep_source_dropped: 0,
            wake: Default::default(),
        }
    }

    /// A handle that asks the runtime for an iterate as soon as possible (within `MaxAppTick`),
    /// from any task or thread: an app with I/O of its own (a serial driver) calls
    /// `notify_one()` on it when its data arrives, instead of waiting for the next AppTick.
    pub fn wake_handle(&self) -> std::sync::Arc<tokio::sync::Notify> {
        self.wake.clone()
    }

    /// The name this process runs under (its alias, when given).
    pub fn run_name(&self) -> &str {
        &self.run_name
    }

    /// The executable's app name (`pGuideDCF`).
    pub fn app_name(&self) -> &str {
        &self.app_name
    }

    /// The DB's community, once connected.
    pub fn community(&self) -> &str {
        &self.community
    }

    pub fn time_warp(&self) -> f64 {
        self.time_warp
    }

    /// MOOS time at the start of this callback (seconds since the epoch, warped).
    pub fn moos_time(&self) -> f64 {
        self.now
    }

    /// MOOS seconds since the app started.
    pub fn uptime(&self) -> f64 {
        self.now - self.start_time
    }

    /// How many times `iterate` has run.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    pub fn is_connected(&self) -> bool {
        self.connected
    }

    /// Posts a value (f64, &str, String or [`Value`]) under `key`.
    pub fn notify(&mut self, key: &str, value: impl Into<Value>) {
        self.published.insert(key.to_string());
        self.outbox.push(Outgoing::Notify {
            key: key.to_string(),
            value: value.into(),
            src_aux: None,
        });
    }

    /// Posts with a `src_aux` string.
    pub fn notify_aux(&mut self, key: &str, value: impl Into<Value>, src_aux: &str) {
        self.published.insert(key.to_string());
        self.outbox.push(Outgoing::Notify {
            key: key.to_string(),
            value: value.into(),
            src_aux: Some(src_aux.to_string()),
        });
    }

    /// Posts `msg` as it is (type, key, value, time, community) keeping its source name, as
    /// libMOOS's `Post(msg, true)` does: what a bridge (a share app, a log player) uses to
    /// republish another process's message under that process's name. An empty source gets
    /// this app's name.
    ///
    /// While disconnected from the MOOSDB the message is **dropped**, not held: it came from
    /// outside (another community, a log) and its sender sends newer ones, so an old copy must
    /// not reach the bus at the reconnection as if it were news. Each drop is counted
    /// ([`AppContext::keep_source_dropped`]) under the run warning [`KEEP_SOURCE_DROPPED`].
    /// The key is not added to the publications of `<RUNNAME>_STATUS`: names that come from
    /// outside must not grow it.
    pub fn post_keep_source(&mut self, msg: Message) {
        if self.connected {
            self.outbox.push(Outgoing::KeepSource(msg));
        } else {
            self.drop_keep_source();
        }
    }

    pub(crate) fn drop_keep_source(&mut self) {
        self.keep_source_dropped += 1;
        self.run_warning(KEEP_SOURCE_DROPPED);
    }

    /// Messages [`AppContext::post_keep_source`] dropped while disconnected.
    pub fn keep_source_dropped(&self) -> u64 {
        self.keep_source_dropped
    }

    /// Subscribes to `var`; `interval` 0 means every write.
    pub fn register(&mut self, var: &str, interval: f64) {
        self.subscribed.insert(var.to_string());
        self.outbox.push(Outgoing::Register {
            var: var.to_string(),
            interval,
        });
    }

    pub fn unregister(&mut self, var: &str) {
        self.subscribed.remove(var);
        self.outbox.push(Outgoing::Unregister {
            var: var.to_string(),
        });
    }

    /// Subscribes to every variable whose name matches `var_pattern` and whose first writer
    /// matches `app_pattern` (globs with `*` and `?`).
    pub fn register_wildcard(&mut self, var_pattern: &str, app_pattern: &str, interval: f64) {
        self.subscribed
            .insert(format!("{var_pattern}@{app_pattern}"));
        self.outbox.push(Outgoing::RegisterWildcard {
            var_pattern: var_pattern.to_string(),
            app_pattern: app_pattern.to_string(),
            interval,
        });
    }

    /// A warning about the configuration (shown in the AppCast for the app's whole life).
    pub fn config_warning(&mut self, text: impl Into<String>) {
        // From the mission file, with its path: longer than a run warning, still bounded.
        let t = bounded_to(text.into(), 4 * MAX_TEXT);
        if !self.config_warnings.contains(&t) {
            tracing::warn!("config warning: {t}");
            self.config_warnings.push(t);
        }
    }

    /// A warning about something that happened while running; repeats are counted, and the
    /// first of each is logged. At most [`MAX_RUN_WARNINGS`] distinct texts are kept (of at
    /// most [`MAX_TEXT`] bytes); further new ones are only counted, so hostile input cannot
    /// grow the AppCast or flood the log.
    pub fn run_warning(&mut self, text: impl Into<String>) {
        let t = bounded(text.into());
        if let Some(w) = self.run_warnings.iter_mut().find(|(_, w)| *w == t) {
            w.0 += 1;
        } else if self.run_warnings.len() < MAX_RUN_WARNINGS {
            tracing::warn!("run warning: {t}");
            self.run_warnings.push((1, t));
        } else if let Some(w) = self
            .run_warnings
            .iter_mut()
            .find(|(_, w)| w == OTHER_WARNINGS)
        {
            w.0 += 1;
        } else {
            tracing::warn!("run warning: {OTHER_WARNINGS}");
            let last = self.run_warnings.len() - 1;
            let evicted = self.run_warnings[last].0;
            self.run_warnings[last] = (evicted + 1, OTHER_WARNINGS.to_string());
        }
    }

    /// Takes back a run warning that no longer holds.
    pub fn retract_run_warning(&mut self, text: &str) {
        self.run_warnings.retain(|(_, w)| w != text);
    }

    /// The run warnings with their counts.
    pub fn run_warnings(&self) -> &[(u64, String)] {
        &self.run_warnings
    }

    /// Mail lost before the app could read it: the client's bounded inbox overflowed, or more
    /// arrived in one tick than the runtime holds. Also raised as a run warning.
    pub fn mail_dropped(&self) -> u64 {
        self.mail_dropped
    }

    pub fn config_warnings(&self) -> &[String] {
        &self.config_warnings
    }

    /// An event for the AppCast, stamped with the app's uptime.
    pub fn event(&mut self, text: impl Into<String>) {
        let t = bounded(text.into());
        tracing::info!("{t}");
        self.events.push_back(format!("[{:.1}] {t}", self.uptime()));
        while self.events.len() > MAX_EVENTS {
            self.events.pop_front();
        }
    }

    /// Takes what callbacks posted since the last call.
    pub fn take_outbox(&mut self) -> Vec<Outgoing> {
        std::mem::take(&mut self.outbox)
    }

    /// Sets the MOOS time callbacks see (the runtime does it before each callback; tests and
    /// replays drive an app with it).
    pub fn set_now(&mut self, now: f64) {
        self.now = now;
    }

    pub(crate) fn set_start(&mut self, now: f64, time_warp: f64) {
        self.start_time = now;
        self.now = now;
        self.time_warp = time_warp;
    }

    pub(crate) fn set_connected(&mut self, connected: bool, community: Option<&str>) {
        self.connected = connected;
        if let Some(c) = community {
            self.community = c.to_string();
        }
    }

    pub(crate) fn bump_iteration(&mut self) {
        self.iteration += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn posts_collect_in_order() {
        let mut c = AppContext::new("pX", "pX_1", 100.0);
        c.register("NAV_X", 0.0);
        c.notify("DESIRED_SPEED", 1.5);
        c.notify("DCF_STATUS", "ok");
        let out = c.take_outbox();
        assert_eq!(out.len(), 3);
        assert_eq!(
            out[1],
            Outgoing::Notify {
                key: "DESIRED_SPEED".into(),
                value: Value::Double(1.5),
                src_aux: None
            }
        );
        assert!(c.take_outbox().is_empty());
        assert!(c.published.contains("DCF_STATUS"));
        assert!(c.subscribed.contains("NAV_X"));
    }

    #[test]
    fn keep_source_posts_while_connected_and_drops_while_not() {
        let mut c = AppContext::new("pShareLite", "pShare", 100.0);
        let mut m = Message::notify("NAV_X_A", 1.5, 99.0);
        m.src = bytes::Bytes::from_static(b"uSimAUV");
        c.post_keep_source(m.clone());
        assert!(c.take_outbox().is_empty());
        assert_eq!(c.keep_source_dropped(), 1);
        assert_eq!(c.run_warnings(), &[(1, KEEP_SOURCE_DROPPED.to_string())]);
        c.set_connected(true, Some("alpha"));
        c.post_keep_source(m.clone());
        assert_eq!(c.take_outbox(), vec![Outgoing::KeepSource(m)]);
        assert_eq!(c.keep_source_dropped(), 1);
        assert!(!c.published.contains("NAV_X_A"));
    }

    #[test]
    fn warnings_count_and_retract() {
        let mut c = AppContext::new("pX", "pX", 0.0);
        c.run_warning("stale nav");
        c.run_warning("stale nav");
        c.run_warning("NaN on NAV_X");
        assert_eq!(
            c.run_warnings(),
            &[
                (2, "stale nav".to_string()),
                (1, "NaN on NAV_X".to_string())
            ]
        );
        c.retract_run_warning("stale nav");
        assert_eq!(c.run_warnings().len(), 1);
        c.config_warning("unknown key foo");
        c.config_warning("unknown key foo");
        assert_eq!(c.config_warnings().len(), 1);
        for i in 0..30 {
            c.event(format!("e{i}"));
        }
        // Hostile input cannot grow the warnings.
        for i in 0..10 * MAX_RUN_WARNINGS {
            c.run_warning(format!("bad value {i}: {}", "\u{e9}".repeat(1000)));
        }
        assert_eq!(c.run_warnings().len(), MAX_RUN_WARNINGS);
        assert!(
            c.run_warnings()
                .iter()
                .all(|(_, w)| w.len() <= MAX_TEXT + 3)
        );
        let other = c.run_warnings().last().unwrap();
        assert_eq!(other.1, OTHER_WARNINGS);
        let total: u64 = c.run_warnings().iter().map(|(n, _)| n).sum();
        assert_eq!(total, 1 + 10 * MAX_RUN_WARNINGS as u64);
        assert_eq!(c.events.len(), MAX_EVENTS);
        assert!(c.events.back().unwrap().ends_with("e29"));
    }
}
