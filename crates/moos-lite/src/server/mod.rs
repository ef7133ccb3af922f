//! A MOOSDB-compatible TCP server (PROTOCOL.md §5–§9), built like mini-redis:
//!
//! - [`connection`]: framed packet reading and coalesced packet writing over one `TcpStream`;
//! - `session`: one task per client: handshake, then a reader (packets into the [`Db`]) and a
//!   writer (replies and pushed mail out, all pending mail coalesced into one write);
//! - `listener`: the accept loop with a connection limit and graceful shutdown;
//! - [`crate::db`]: the shared state behind one short-held lock.
//!
//! Differences from the reference DB (see `docs/moos-lite.md`): bounded per-client outboxes, a
//! malformed packet closes that connection, a maximum packet size, a maximum number of clients and
//! a loopback bind by default.
//!
//! [`Db`]: crate::db::Db

mod allow;
pub mod connection;
mod listener;
mod log_limit;
mod session;

use std::net::{Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::db::{
    DEFAULT_MAX_VARIABLES, DEFAULT_OUTBOX_BYTES, DEFAULT_OUTBOX_LIMIT, DEFAULT_OUTBOX_TOTAL_BYTES,
    Db, ResponseList,
};
use crate::wire::DEFAULT_MAX_PACKET_SIZE;

pub use allow::{AllowList, AllowListError, AllowRule};
pub use listener::{Server, ServerHandle};
pub use log_limit::Budget as LogBudget;

/// `DEFAULT_MOOS_SERVER_PORT`.
pub const DEFAULT_PORT: u16 = 9000;
/// Default limit of simultaneous connections (handshaking ones included).
pub const DEFAULT_MAX_CLIENTS: usize = 256;
/// Largest packet accepted before the handshake is complete (the name message, §5 step 3): a
/// peer that has not said who it is cannot make the DB buffer more than this.
pub const HANDSHAKE_MAX_PACKET: usize = 64 * 1024;

/// How the server runs. `Default` is the reference DB's behaviour where it has one
/// (port 9000, community `#1`, 5 s client timeout) and our limits otherwise.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Where to listen; 127.0.0.1:9000 by default (port 0 picks a free port).
    pub bind: SocketAddr,
    /// Community name; the DB publishes as `MOOSDB_<community>`.
    pub community: String,
    /// MOOSTimeWarp: the DB clock is the wall clock times this.
    pub time_warp: f64,
    /// A client that sends nothing for this long is dropped (§9, `--moos_timeout`).
    pub client_timeout: Duration,
    /// Simultaneous connections; more are closed at once.
    pub max_clients: usize,
    /// Simultaneous connections from one address; more are closed at once. Zero (the default)
    /// sets no limit beyond `max_clients` (every app of a vehicle shares 127.0.0.1).
    pub max_clients_per_address: usize,
    /// Largest packet accepted (a larger length field closes the connection) and sent.
    pub max_packet_size: usize,
    /// Messages held per client before the oldest are dropped.
    pub outbox_limit: usize,
    /// Bytes of mail per client (held, and being written) before the oldest is dropped.
    pub outbox_bytes: usize,
    /// Bytes of mail of all clients together before the biggest holder loses its oldest.
    pub outbox_total_bytes: usize,
    /// Variables the DB will create; writes that would create more are refused.
    pub max_variables: usize,
    /// The handshake's name message must arrive within this (§5 step 3: 5 s).
    pub name_timeout: Duration,
    /// Pause after accept before the handshake; the reference sleeps 100 ms, we need not.
    pub handshake_delay: Duration,
    /// Sent in the WELCOME as `hostname=<host>`.
    pub hostname: String,
    /// Client addresses allowed to connect; empty (the default) allows every address. Others
    /// are closed before the banner is read.
    pub allow: AllowList,
    /// `--response`: each client's write-consolidation period, sent in its TIMING replies.
    pub response: ResponseList,
    /// `--warning_latency`: a packet whose first NOTIFY is older than this (times the warp) gets
    /// a warning line (rate-limited); 50 ms as in the reference.
    pub warning_latency: Duration,
    /// `tcpnodelay`: Nagle off on every connection (the reference build's default too).
    pub tcp_nodelay: bool,
    /// `--event_log`: append connects, disconnects, registrations and creations to this file.
    pub event_log: Option<PathBuf>,
    /// `--print_heart_beat`: a line on stderr every second.
    pub print_heart_beat: bool,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            bind: SocketAddr::from((Ipv4Addr::LOCALHOST, DEFAULT_PORT)),
            community: "#1".into(),
            time_warp: 1.0,
            client_timeout: Duration::from_secs(5),
            max_clients: DEFAULT_MAX_CLIENTS,
            max_clients_per_address: 0,
            max_packet_size: DEFAULT_MAX_PACKET_SIZE,
            outbox_limit: DEFAULT_OUTBOX_LIMIT,
            outbox_bytes: DEFAULT_OUTBOX_BYTES,
            outbox_total_bytes: DEFAULT_OUTBOX_TOTAL_BYTES,
            max_variables: DEFAULT_MAX_VARIABLES,
            name_timeout: Duration::from_secs(5),
            handshake_delay: Duration::ZERO,
            hostname: hostname(),
            allow: AllowList::default(),
            response: ResponseList::default(),
            warning_latency: Duration::from_millis(50),
            tcp_nodelay: true,
            event_log: None,
            print_heart_beat: false,
        }
    }
}

/// This machine's host name (Linux), else `localhost`.
pub fn hostname() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

/// A snapshot of the server's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServerStats {
    /// TCP connections accepted (refused ones not included).
    pub accepted: u64,
    /// Connections closed at once because `max_clients` were open.
    pub refused: u64,
    /// Connections closed at once because their address had `max_clients_per_address` open.
    pub refused_per_address: u64,
    /// Connections closed at once because their address is not in the allow-list.
    pub not_allowed: u64,
    /// Clients past the handshake right now.
    pub clients: u64,
    /// Bad banner, no or bad name message, duplicate name.
    pub handshake_failures: u64,
    /// Connections closed because of a malformed or oversized packet.
    pub malformed: u64,
    /// Clients dropped by the silence timeout (or for not reading their replies).
    pub timed_out: u64,
    pub packets_in: u64,
    pub packets_out: u64,
    /// Mail dropped from full outboxes, oldest first.
    pub mail_dropped: u64,
    /// Clients that lost mail at least once.
    pub slow_clients: u64,
    /// The longest any client's outbox has been, in messages (never above `outbox_limit`).
    pub peak_outbox: u64,
    /// The most mail bytes charged to one client (at most `outbox_bytes`, or one larger message).
    pub peak_outbox_bytes: u64,
    /// The most mail bytes charged to all clients together (at most `outbox_total_bytes`).
    pub peak_total_outbox_bytes: u64,
    /// Writes refused because they would change a variable's type.
    pub type_mismatches: u64,
    /// Writes and registrations refused because they would exceed `max_variables`.
    pub vars_refused: u64,
}

#[derive(Debug, Default)]
struct Counters {
    accepted: AtomicU64,
    refused: AtomicU64,
    refused_per_address: AtomicU64,
    not_allowed: AtomicU64,
    clients: AtomicU64,
    handshake_failures: AtomicU64,
    malformed: AtomicU64,
    timed_out: AtomicU64,
    packets_in: AtomicU64,
    packets_out: AtomicU64,
}

impl Counters {
    fn bump(c: &AtomicU64) {
        c.fetch_add(1, Ordering::Relaxed);
    }
}

/// The lock-protected part: the DB and the writers to wake.
struct State {
    db: Db,
    wakers: std::collections::HashMap<bytes::Bytes, std::sync::Arc<tokio::sync::Notify>>,
}

/// Everything the tasks share.
struct Shared {
    state: Mutex<State>,
    counters: Counters,
    config: ServerConfig,
    /// Rate limit of the log lines about refused and misbehaving peers.
    log: log_limit::LogLimiter,
}

impl Shared {
    fn new(config: ServerConfig) -> Shared {
        let mut db = Db::new(&config.community, moos_time(config.time_warp));
        db.set_outbox_limit(config.outbox_limit);
        db.set_outbox_bytes(config.outbox_bytes, config.outbox_total_bytes);
        db.set_max_variables(config.max_variables);
        db.set_response(config.response.clone());
        if config.event_log.is_some() {
            db.enable_event_log();
        }
        Shared {
            state: Mutex::new(State {
                db,
                wakers: Default::default(),
            }),
            counters: Counters::default(),
            config,
            log: log_limit::LogLimiter::default(),
        }
    }

    /// The DB clock (§10: local wall clock times the warp; the DB has no skew).
    fn now(&self) -> f64 {
        moos_time(self.config.time_warp)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // a panic while holding the lock would be a bug; keep serving with the state as it is
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn stats(&self) -> ServerStats {
        let c = &self.counters;
        let l = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let db = self.lock().db.stats();
        ServerStats {
            accepted: l(&c.accepted),
            refused: l(&c.refused),
            refused_per_address: l(&c.refused_per_address),
            not_allowed: l(&c.not_allowed),
            clients: l(&c.clients),
            handshake_failures: l(&c.handshake_failures),
            malformed: l(&c.malformed),
            timed_out: l(&c.timed_out),
            packets_in: l(&c.packets_in),
            packets_out: l(&c.packets_out),
            mail_dropped: db.mail_dropped,
            slow_clients: db.slow_clients,
            peak_outbox: db.peak_mailbox as u64,
            peak_outbox_bytes: db.peak_client_bytes as u64,
            peak_total_outbox_bytes: db.peak_total_bytes as u64,
            type_mismatches: db.type_mismatches,
            vars_refused: db.vars_refused,
        }
    }

    fn outbox_len(&self, client: &str) -> usize {
        self.lock().db.mailbox_len(client.as_bytes())
    }
}

/// MOOSTime of this host: seconds since the Unix epoch times the warp.
pub fn moos_time(warp: f64) -> f64 {
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    t * warp
}
