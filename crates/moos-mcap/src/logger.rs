//! pLogMCAP: pLogger's job, writing MCAP. Registers for every variable (`*` from `*`), keeps
//! what the include and omit patterns let through, and hands each message to the writer thread
//! ([`crate::sink`]) without ever waiting for it.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::client::ClientConfig;
use moos_lite::db::filter::wild_cmp;
use moos_lite::ivp::AppCast;
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::Message;

use crate::disk::{DiskBudget, fresh_path};
use crate::foxglove::{LEVEL_INFO, LEVEL_WARNING};
use crate::sink::{NextPath, Sink, SinkOptions};
use crate::writer::{LayoutOptions, RunInfo};

/// How long the logger's connection waits after draining its read buffer before reading again.
pub const READ_PAUSE: Duration = Duration::from_millis(2);

pub const KEYS: &[&str] = &[
    "log_dir",
    "file_pattern",
    "WildCardPattern",
    "WildCardOmitPattern",
    "queue_size",
    "flush_period",
    "derived_channels",
    "appcast_request",
    "rotate_size",
    "max_log_space",
    "min_free_space",
];

pub const EXAMPLE: &str = r#"ProcessConfig = pLogMCAP
{
  AppTick      = 50               // Hz of MOOS time: mail is taken (and time-stamped) per tick
  log_dir      = ../out/logs      // folder of the log files, relative to the mission file
  file_pattern = {community}_{date}_{time}.mcap   // {community}, {date} = YYYYMMDD, {time} = HHMMSS (UTC)
  WildCardPattern     = *         // variables logged (globs, comma separated; repeatable)
  WildCardOmitPattern = *_STATUS  // variables never logged (globs, comma separated; repeatable)
  queue_size   = 65536            // messages waiting for the writer thread before drops
  flush_period = 0.5              // wall seconds between flushes (at most 1)
  derived_channels = true         // /nav/pose, /nav/path, /nav/fix, /scene, /log for Foxglove
  appcast_request  = true         // ask every app for AppCasts, so run warnings reach /log
  rotate_size      = 0            // MB: a new file once the current one is this big (0: never)
  max_log_space    = 0            // GB: the logs of log_dir kept at most, the oldest closed ones
                                  //     deleted first, never the current one (0: no limit)
  min_free_space   = 0            // MB: free space kept on log_dir's file system, the same way;
                                  //     with nothing left to delete the log stops (0: no floor)
}"#;

pub const INTERFACE: &str = r#"pLogMCAP — interface

Subscribes:
  *  (from *)       any     every variable (wildcard registration), minus the omit patterns

Publishes:
  LOGGER_DIRECTORY  string  the folder of the log file (as pLogger)
  MCAP_FILE         string  the log file's path
  PLOGMCAP_DROPS    double  messages dropped because the writer thread fell behind (posted when it changes)
  PLOGMCAP_UNWRITTEN double messages that could not be written (a full disk, or under min_free_space; posted when it changes)
  APPCAST_REQ       string  node=all,app=all,duration=3,key=pLogMCAP,thresh=run_warning (every 2 s, appcast_request = true)
"#;

/// Metadata key: the wall-clock Unix time (s) the log was opened.
pub const OPENED_UNIX_KEY: &str = "opened_unix";
/// Metadata key: the logger's start in MOOS time (pLogger's LOGSTART), as pLogger writes it.
pub const APP_START_KEY: &str = "app_start_moos_time";

/// The logger's configuration.
#[derive(Debug, Clone)]
pub struct LoggerConfig {
    pub dir: PathBuf,
    pub pattern: String,
    pub include: Vec<String>,
    pub omit: Vec<String>,
    pub queue: usize,
    pub flush_period: f64,
    pub derived: bool,
    pub appcast_request: bool,
    /// Bytes of a file before the next one (0: never).
    pub rotate_bytes: u64,
    /// Bytes of logs kept at most (0: no limit), and free bytes kept at least (0: no floor).
    pub max_log_space: u64,
    pub min_free_space: u64,
}

/// A size key in `unit` (bytes per unit): a number 0 or above, 0 meaning off.
#[allow(clippy::result_large_err)]
fn size_key(block: &Block, key: &str, unit: f64, hint: &str) -> Result<u64, MissionError> {
    match block.get(key) {
        None => Ok(0),
        Some(e) => match e.as_f64()? {
            v if v.is_finite() && v >= 0.0 && v * unit < 1e18 => Ok((v * unit) as u64),
            _ => Err(e.bad_value("a size, 0 or more (0: off)", hint)),
        },
    }
}

/// The comma-separated globs of every `key` entry of a block.
pub fn patterns(block: &Block, key: &str) -> Vec<String> {
    block
        .all(key)
        .flat_map(|e| {
            e.value
                .split(',')
                .map(|s| s.trim().to_string())
                .collect::<Vec<_>>()
        })
        .filter(|s| !s.is_empty())
        .collect()
}

/// Whether a variable passes the include globs and none of the omit globs.
pub fn wanted(include: &[String], omit: &[String], key: &[u8]) -> bool {
    if omit.is_empty() && include.iter().any(|p| p == "*") {
        return true;
    }
    include.iter().any(|p| wild_cmp(p.as_bytes(), key))
        && !omit.iter().any(|p| wild_cmp(p.as_bytes(), key))
}

impl LoggerConfig {
    /// The framework's error type (as every app's config reader returns it).
    #[allow(clippy::result_large_err)]
    pub fn from_block(block: &Block, mission: &Mission) -> Result<LoggerConfig, MissionError> {
        let mut include = patterns(block, "WildCardPattern");
        if include.is_empty() {
            include.push("*".into());
        }
        let queue = match block.get("queue_size") {
            None => 65_536,
            Some(e) => match e.as_i64()? {
                n if (1..=10_000_000).contains(&n) => n as usize,
                _ => {
                    return Err(e.bad_value(
                        "a count between 1 and 10000000",
                        "65536 holds about a second of a very busy bus",
                    ));
                }
            },
        };
        let flush_period = match block.get("flush_period") {
            None => 0.5,
            Some(e) => match e.as_f64()? {
                v if v > 0.0 && v <= 1.0 => v,
                _ => {
                    return Err(e.bad_value(
                        "seconds in (0, 1]",
                        "a crash loses at most this much of the log",
                    ));
                }
            },
        };
        let pattern = block
            .get_str("file_pattern")
            .unwrap_or("{community}_{date}_{time}.mcap")
            .to_string();
        if pattern.contains('/') {
            let e = block.get("file_pattern").expect("present");
            return Err(e.bad_value("a file name (no folder)", "put the folder in log_dir"));
        }
        Ok(LoggerConfig {
            dir: mission.relative_path(block.get_str("log_dir").unwrap_or(".")),
            pattern,
            include,
            omit: patterns(block, "WildCardOmitPattern"),
            queue,
            flush_period,
            derived: block.get_bool("derived_channels")?.unwrap_or(true),
            appcast_request: block.get_bool("appcast_request")?.unwrap_or(true),
            rotate_bytes: size_key(block, "rotate_size", 1e6, "in MB, e.g. 100")?,
            max_log_space: size_key(block, "max_log_space", 1e9, "in GB, e.g. 20")?,
            min_free_space: size_key(block, "min_free_space", 1e6, "in MB, e.g. 500")?,
        })
    }

    /// Whether a variable is logged.
    pub fn wants(&self, key: &[u8]) -> bool {
        wanted(&self.include, &self.omit, key)
    }

    /// The file name for a run starting at `unix_secs`.
    pub fn file_name(&self, community: &str, unix_secs: i64) -> String {
        let ((y, mo, d), (h, mi, s)) = crate::utc_parts(unix_secs);
        self.pattern
            .replace("{community}", crate::disk::community_in_name(community))
            .replace("{date}", &format!("{y:04}{mo:02}{d:02}"))
            .replace("{time}", &format!("{h:02}{mi:02}{s:02}"))
    }
}

pub struct LogMcap {
    cfg: LoggerConfig,
    sink: Option<Sink>,
    last_ns: u64,
    omitted: u64,
    reported_drops: u64,
    reported_unwritten: u64,
    /// The file MCAP_FILE last named.
    posted_file: PathBuf,
    appcast_poll: AppCastPoll,
    /// Run warnings already sent to `/log`.
    warnings: RunWarnings,
}

impl LogMcap {
    fn log_ns(&mut self, now: u64) -> u64 {
        // Strictly increasing, so log-time order is arrival order.
        let ns = now.max(self.last_ns + 1);
        self.last_ns = ns;
        ns
    }

    fn appcast_to_log(&mut self, m: &Message, ns: u64) {
        let Some(sink) = &self.sink else { return };
        for (app, text) in self.warnings.new_warnings(m) {
            sink.log(ns, LEVEL_WARNING, &app, &text);
        }
    }
}

/// Asks every app of the community for AppCasts with their run warnings (`APPCAST_REQ`
/// every 2 s of MOOS time, each good for 3 s), so the warnings reach `/log`.
#[derive(Debug)]
pub struct AppCastPoll {
    last: f64,
}

impl Default for AppCastPoll {
    fn default() -> Self {
        AppCastPoll {
            last: f64::NEG_INFINITY,
        }
    }
}

impl AppCastPoll {
    pub fn poll(&mut self, ctx: &mut AppContext) {
        let now = ctx.moos_time();
        if now - self.last >= 2.0 {
            self.last = now;
            ctx.notify(
                "APPCAST_REQ",
                format!(
                    "node=all,app=all,duration=3,key={},thresh=run_warning",
                    ctx.run_name()
                ),
            );
        }
    }
}

/// The run warnings of the AppCasts seen so far, to pass each new one on once (and again,
/// with its count, when it comes back).
#[derive(Debug, Default)]
pub struct RunWarnings(std::collections::HashMap<(String, String), u64>);

impl RunWarnings {
    /// The `(app, text)` of the run warnings in this APPCAST that are new or came again.
    pub fn new_warnings(&mut self, m: &Message) -> Vec<(String, String)> {
        let Some(cast) = AppCast::parse(&m.sval_str()) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (n, text) in &cast.run_warnings {
            let k = (cast.proc.clone(), text.clone());
            let seen = self.0.get(&k).copied().unwrap_or(0);
            if *n > seen {
                out.push((
                    cast.proc.clone(),
                    if seen == 0 {
                        text.clone()
                    } else {
                        format!("{text} ({n} times)")
                    },
                ));
                self.0.insert(k, *n);
            }
        }
        out
    }
}

impl LogMcap {
    /// LOGGER_DIRECTORY and MCAP_FILE, at the connection and whenever the file changes.
    fn post_file(&mut self, ctx: &mut AppContext) {
        let Some(s) = &self.sink else { return };
        let path = s.path();
        if path == self.posted_file {
            return;
        }
        let p = std::path::absolute(&path).unwrap_or_else(|_| path.clone());
        let dir = p
            .parent()
            .map(|d| d.display().to_string())
            .unwrap_or_default();
        ctx.notify("LOGGER_DIRECTORY", dir);
        ctx.notify("MCAP_FILE", p.display().to_string());
        if !self.posted_file.as_os_str().is_empty() {
            ctx.event(format!("logging to {}", p.display()));
        }
        self.posted_file = path;
    }
}

impl MoosApp for LogMcap {
    fn info() -> AppInfo {
        AppInfo {
            name: "pLogMCAP",
            about: "Logs every MOOS message, losslessly typed, to one MCAP file per run (Foxglove-ready)",
            version: env!("CARGO_PKG_VERSION"),
            example: EXAMPLE,
            interface: INTERFACE,
            keys: KEYS,
            default_app_tick: 50.0,
        }
    }

    fn check_config(block: &Block, mission: &Mission) -> Result<(), MissionError> {
        LoggerConfig::from_block(block, mission).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError> {
        let cfg = LoggerConfig::from_block(block, mission)?;
        let start_ns = crate::unix_ns();
        let io_err = |what: String| MissionError::BadValue {
            at: block
                .get("log_dir")
                .map(|e| e.at.clone())
                .unwrap_or_else(|| block.at.clone()),
            key: "log_dir".into(),
            value: cfg.dir.display().to_string(),
            expected: "a folder the logger can write".into(),
            hint: what,
        };
        std::fs::create_dir_all(&cfg.dir).map_err(|e| io_err(format!("cannot create it: {e}")))?;
        let path = fresh_path(
            &cfg.dir,
            &cfg.file_name(mission.community(), (start_ns / 1_000_000_000) as i64),
        );
        let run = RunInfo {
            community: mission.community().to_string(),
            time_warp: mission.time_warp().unwrap_or(1.0),
            lat_origin: mission.global_f64("LatOrigin").ok().flatten(),
            long_origin: mission.global_f64("LongOrigin").ok().flatten(),
            mission_path: mission.path.display().to_string(),
            mission_text: std::fs::read_to_string(&mission.path).ok(),
            writer: format!("pLogMCAP {}", env!("CARGO_PKG_VERSION")),
            start_ns,
            extra: [
                ("run_name".to_string(), ctx.run_name().to_string()),
                // what an alog written from this file puts in its header (`moos-mcap to-alog`):
                // the wall-clock time the log opened, and the logger's start in MOOS time
                (
                    OPENED_UNIX_KEY.to_string(),
                    format!("{:.6}", start_ns as f64 / 1e9),
                ),
                (
                    APP_START_KEY.to_string(),
                    crate::alog::logstart_text(ctx.moos_time()),
                ),
            ]
            .into(),
        };
        let opts = SinkOptions {
            queue: cfg.queue,
            flush_period: Duration::from_secs_f64(cfg.flush_period),
            layout: LayoutOptions {
                derived: cfg.derived,
                outlines: match crate::derive::mission_obstacle_file(mission) {
                    Some(p) if cfg.derived => match crate::derive::load_outlines(&p) {
                        Ok(o) => o,
                        Err(e) => {
                            ctx.run_warning(format!("/scene without the obstacle file: {e}"));
                            Vec::new()
                        }
                    },
                    _ => Vec::new(),
                },
                seabed: match crate::derive::mission_seabed(mission) {
                    Ok(s) if cfg.derived => s,
                    Ok(_) => None,
                    Err(e) => {
                        ctx.run_warning(format!("/scene without the seabed: {e}"));
                        None
                    }
                },
                ..Default::default()
            },
            ..Default::default()
        };
        let (dir, pattern, community) = (
            cfg.dir.clone(),
            cfg.clone(),
            mission.community().to_string(),
        );
        let opts = SinkOptions {
            rotate_bytes: cfg.rotate_bytes,
            budget: (cfg.max_log_space > 0 || cfg.min_free_space > 0).then(|| DiskBudget {
                dir: cfg.dir.clone(),
                glob: DiskBudget::glob_of(&cfg.pattern, mission.community()),
                max_total: cfg.max_log_space,
                min_free: cfg.min_free_space,
            }),
            next_path: Some(NextPath(std::sync::Arc::new(move || {
                fresh_path(
                    &dir,
                    &pattern.file_name(&community, (crate::unix_ns() / 1_000_000_000) as i64),
                )
            }))),
            ..opts
        };
        let sink = Sink::create(path.clone(), &run, opts)
            .map_err(|e| io_err(format!("cannot create {}: {e}", path.display())))?;
        sink.log(
            start_ns,
            LEVEL_INFO,
            ctx.run_name(),
            &format!("logging to {}", path.display()),
        );
        ctx.event(format!("logging to {}", path.display()));
        Ok(LogMcap {
            cfg,
            sink: Some(sink),
            last_ns: start_ns,
            omitted: 0,
            reported_drops: 0,
            reported_unwritten: 0,
            posted_file: PathBuf::new(),
            appcast_poll: AppCastPoll::default(),
            warnings: Default::default(),
        })
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        ctx.register_wildcard("*", "*", 0.0);
        self.posted_file = PathBuf::new();
        self.post_file(ctx);
    }

    fn client_config(&self, mut cfg: ClientConfig) -> ClientConfig {
        // Take the bus's mail in gulps: reading every packet as it comes costs the logger a
        // wake-up per packet, more than writing the message. A logger needs no low latency;
        // the inbox holds what one pause brings at a few million messages/s.
        cfg.read_pause = READ_PAUSE;
        cfg.inbox_limit = cfg.inbox_limit.max(32_768);
        cfg
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        self.take_new_mail(ctx, mail.to_vec());
    }

    fn take_new_mail(&mut self, _ctx: &mut AppContext, mail: Vec<Message>) {
        // one clock reading per delivery: the mail of one tick is stamped together
        let now = crate::unix_ns();
        let mut batch = Vec::with_capacity(mail.len());
        for m in mail {
            if !self.cfg.wants(&m.key) {
                self.omitted += 1;
                continue;
            }
            let ns = self.log_ns(now);
            let appcast = m.key.as_ref() == b"APPCAST" && self.cfg.derived;
            if appcast {
                // the APPCAST goes into the file before the warnings derived from it
                let cast = m.clone();
                batch.push((m, ns));
                if let Some(s) = &self.sink {
                    s.push_batch(std::mem::take(&mut batch));
                }
                self.appcast_to_log(&cast, ns);
            } else {
                batch.push((m, ns));
            }
        }
        if let Some(s) = &self.sink {
            s.push_batch(batch);
        }
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        let Some(s) = &self.sink else { return };
        // Lost in the writer's queue, or before the logger could read it (the client's inbox).
        let dropped = s.counters().dropped.load(Ordering::Relaxed) + ctx.mail_dropped();
        if dropped > self.reported_drops {
            self.reported_drops = dropped;
            ctx.run_warning("messages dropped before they reached the file (the writer fell behind or the bus outran the logger)");
            ctx.notify("PLOGMCAP_DROPS", dropped as f64);
        }
        let unwritten = s.counters().unwritten.load(Ordering::Relaxed);
        if unwritten > self.reported_unwritten {
            self.reported_unwritten = unwritten;
            ctx.run_warning(format!(
                "messages not written: {} ({unwritten} so far)",
                s.counters().reason()
            ));
            ctx.notify("PLOGMCAP_UNWRITTEN", unwritten as f64);
        }
        self.post_file(ctx);
        if self.cfg.appcast_request {
            self.appcast_poll.poll(ctx);
        }
    }

    fn build_report(&self, _ctx: &AppContext) -> Vec<String> {
        let Some(s) = &self.sink else {
            return vec!["closed".into()];
        };
        let c = s.counters();
        let free = match c.free.load(Ordering::Relaxed) {
            u64::MAX => "not read".to_string(),
            f => format!("{:.1} MB", f as f64 / 1e6),
        };
        let state = match c.reason() {
            r if r.is_empty() => "writing".to_string(),
            r => format!("NOT WRITING: {r}"),
        };
        vec![
            format!("file: {}", s.path().display()),
            format!("state: {state}"),
            format!(
                "disk: {} files opened, {} old logs deleted, {free} free; {} messages not written",
                c.files.load(Ordering::Relaxed),
                c.deleted.load(Ordering::Relaxed),
                c.unwritten.load(Ordering::Relaxed)
            ),
            format!(
                "messages: {} queued, {} written, {} dropped, {} omitted",
                c.queued.load(Ordering::Relaxed),
                c.written.load(Ordering::Relaxed),
                c.dropped.load(Ordering::Relaxed),
                self.omitted
            ),
            format!(
                "file: {} bytes after {} flushes",
                c.bytes.load(Ordering::Relaxed),
                c.flushes.load(Ordering::Relaxed)
            ),
        ]
    }

    fn on_shutdown(&mut self, _ctx: &mut AppContext) {
        if let Some(s) = self.sink.take() {
            let path = s.path();
            let dropped = s.counters().dropped.load(Ordering::Relaxed);
            let files = s.counters().files.load(Ordering::Relaxed);
            let unwritten = s.counters().unwritten.load(Ordering::Relaxed);
            match s.finish() {
                Ok(st) => tracing::info!(
                    "{}: {} messages in {} channels, {} derived, {dropped} dropped, {unwritten} not written, {files} files",
                    path.display(),
                    st.messages,
                    st.channels,
                    st.derived
                ),
                Err(e) => tracing::error!("{}: cannot finish: {e}", path.display()),
            }
        }
    }
}
