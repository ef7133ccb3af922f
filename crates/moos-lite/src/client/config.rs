//! What a client needs to know to reach a MOOSDB and how it behaves on the wire.

use std::time::Duration;

use crate::wire::DEFAULT_MAX_PACKET_SIZE;

/// libMOOS `OUTBOX_PENDING_LIMIT` / `INBOX_PENDING_LIMIT` (PROTOCOL.md §9).
pub const DEFAULT_QUEUE_LIMIT: usize = 2048;
/// libMOOS `TIMING_MESSAGE_PERIOD` (PROTOCOL.md §6, asynchronous clients).
pub const TIMING_MESSAGE_PERIOD: Duration = Duration::from_secs(1);
/// The async writer of libMOOS wakes at least this often to check for a due TIMING message.
pub const WRITER_WAKE_PERIOD: Duration = Duration::from_millis(333);

/// Reconnect pacing: the first retry waits `initial`, each failure doubles it up to `max`.
/// A connection that completes its handshake resets it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backoff {
    pub initial: Duration,
    pub max: Duration,
}

impl Default for Backoff {
    fn default() -> Self {
        Backoff {
            initial: Duration::from_millis(100),
            max: Duration::from_secs(2),
        }
    }
}

impl Backoff {
    /// The wait after `failures` consecutive failed attempts (1 = the first failure).
    pub fn delay(&self, failures: u32) -> Duration {
        let factor = 1u32 << failures.saturating_sub(1).min(16);
        self.initial.saturating_mul(factor).min(self.max)
    }
}

/// Configuration of a [`Client`](crate::client::Client). Build it with [`ClientConfig::new`] and
/// change the public fields as needed.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// DB host name or address (`--moos_host`, default `localhost`).
    pub host: String,
    /// DB port (`--moos_port`, default 9000, PROTOCOL.md §5).
    pub port: u16,
    /// Our MOOS name: sent in the handshake and as `src` of everything we post.
    pub name: String,
    /// MOOSTimeWarp: MOOSTime = local clock x warp + skew (PROTOCOL.md §10).
    pub time_warp: f64,
    /// Estimate the clock skew against the DB (libMOOS `m_bDoLocalTimeCorrection`). Even when
    /// on, it stays off while the DB reports our own host name, as libMOOS does (§10).
    pub time_correction: bool,
    /// Unread events kept before the oldest are dropped (and counted).
    pub inbox_limit: usize,
    /// Unsent messages kept before the oldest are dropped (and counted).
    pub outbox_limit: usize,
    /// Largest packet accepted from the DB.
    pub max_packet_size: usize,
    /// Time allowed for TCP connect plus the WELCOME reply (the DB itself pauses 100 ms).
    pub handshake_timeout: Duration,
    /// Heart-beat period: a TIMING message goes out at most this often (and at least this often
    /// while connected, since the DB drops silent clients, §9).
    pub timing_period: Duration,
    /// Reconnect pacing after a lost connection or a failed attempt.
    pub backoff: Backoff,
    /// Treat the connection as dead when an asynchronous DB sends nothing for this long,
    /// although it echoes every TIMING we send (§6). Catches a wedged DB or a half-open TCP
    /// connection; libMOOS has no such check, so it is off by default.
    pub silence_timeout: Option<Duration>,
    /// After the packets waiting in the read buffer have been handled, if one read brought
    /// more than one, wait this long before reading the socket again, so that one read takes
    /// many packets: far fewer wake-ups for a client that takes much mail and needs no low
    /// latency (a logger). A read that brought a single packet is not followed by a pause: at
    /// a trickle the pause would only add a timer's wake-up to each packet's own. Zero (the
    /// default) reads as soon as bytes arrive. The socket buffers what comes meanwhile.
    pub read_pause: Duration,
}

impl ClientConfig {
    /// Defaults of libMOOS: `localhost:9000`, no warp, skew correction on, 2048-message queues.
    pub fn new(name: impl Into<String>) -> Self {
        ClientConfig {
            host: "localhost".to_string(),
            port: 9000,
            name: name.into(),
            time_warp: 1.0,
            time_correction: true,
            inbox_limit: DEFAULT_QUEUE_LIMIT,
            outbox_limit: DEFAULT_QUEUE_LIMIT,
            max_packet_size: DEFAULT_MAX_PACKET_SIZE,
            handshake_timeout: Duration::from_secs(10),
            timing_period: TIMING_MESSAGE_PERIOD,
            backoff: Backoff::default(),
            silence_timeout: None,
            read_pause: Duration::ZERO,
        }
    }

    /// Sets host and port.
    pub fn server(mut self, host: impl Into<String>, port: u16) -> Self {
        self.host = host.into();
        self.port = port;
        self
    }

    /// Sets the MOOSTimeWarp.
    pub fn time_warp(mut self, warp: f64) -> Self {
        self.time_warp = warp;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_max() {
        let b = Backoff {
            initial: Duration::from_millis(100),
            max: Duration::from_millis(700),
        };
        assert_eq!(b.delay(1), Duration::from_millis(100));
        assert_eq!(b.delay(2), Duration::from_millis(200));
        assert_eq!(b.delay(3), Duration::from_millis(400));
        assert_eq!(b.delay(4), Duration::from_millis(700));
        assert_eq!(b.delay(60), Duration::from_millis(700));
    }
}
