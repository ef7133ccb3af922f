//! One live connection after the handshake: the writer (one packet per flush with the TIMING
//! heart-beat in front) and the reader (skew from TIMING echoes, mail to the inbox), as the
//! async client of libMOOS does it (PROTOCOL.md §6, `MOOSAsyncCommClient::DoWriting/DoReading`).

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use bytes::{Bytes, BytesMut};
use futures::StreamExt;
use tokio::io::AsyncWriteExt;
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::sync::watch;
use tokio_util::codec::FramedRead;

use crate::client::config::WRITER_WAKE_PERIOD;
use crate::client::handle::Inner;
use crate::client::{DisconnectReason, Event};
use crate::wire::{Message, MsgType, PacketCodec, WireError, encode_packet_into};

/// `MOOS_SERVER_REQUEST_ID`: the id of server requests and of their replies (§2).
pub const SERVER_REQUEST_ID: i32 = -2;
/// Key of the async heart-beat (§6).
pub const TIMING_KEY: &str = "_async_timing";
/// Upper bound on the write throttle a DB can ask for in a TIMING reply's dval2.
const MAX_WRITE_DELAY: Duration = Duration::from_secs(1);

/// `CMOOSMsg(MOOS_TIMING, "_async_timing", 0.0, MOOSLocalTime())`: data type D, dval 0,
/// time = our *local* clock (no skew), src empty, id -1 (it is not posted, so no id or src).
pub fn timing_message(local_time: f64) -> Message {
    Message {
        time: local_time,
        dval: 0.0,
        ..Message::new(MsgType::TIMING, Bytes::from_static(TIMING_KEY.as_bytes()))
    }
}

/// Runs until the connection fails (`Some(reason)`) or shutdown is asked (`None`, after a last
/// flush of the outbox).
pub async fn run(
    inner: &Inner,
    reader: FramedRead<OwnedReadHalf, PacketCodec>,
    writer: OwnedWriteHalf,
    correct_skew: bool,
    db_is_async: bool,
    shutdown: &mut watch::Receiver<bool>,
) -> Option<DisconnectReason> {
    tokio::select! {
        r = read_loop(inner, reader, correct_skew, db_is_async) => Some(r),
        r = write_loop(inner, writer, shutdown) => r,
    }
}

async fn write_loop(
    inner: &Inner,
    mut w: OwnedWriteHalf,
    shutdown: &mut watch::Receiver<bool>,
) -> Option<DisconnectReason> {
    let mut buf = BytesMut::with_capacity(64 * 1024);
    let mut batch: Vec<Message> = Vec::new();
    // libMOOS starts with m_dfLastTimingMessage = 0: the first packet carries a TIMING.
    let mut last_timing: Option<Instant> = None;
    loop {
        if !*shutdown.borrow() && inner.outbox.is_empty() {
            tokio::select! {
                _ = inner.outbox.pushed() => {}
                _ = tokio::time::sleep(WRITER_WAKE_PERIOD) => {}
                _ = shutdown.changed() => {}
            }
        }
        let stopping = *shutdown.borrow();
        batch.clear();
        inner.outbox.drain_into(&mut batch);
        // The period is measured on the real (unwarped) clock: the DB's silence timeout
        // is in real seconds (§9).
        let timing_due = last_timing.is_none_or(|t| t.elapsed() >= inner.cfg.timing_period);
        if timing_due && !stopping {
            batch.insert(0, timing_message(inner.clock.local_time()));
            last_timing = Some(Instant::now());
        }
        if !batch.is_empty() {
            for m in batch.iter_mut() {
                if m.msg_type == MsgType::TIMING {
                    continue;
                }
                // `CMOOSCommClient::Post`: server requests get -2, everything else the next
                // id of this client (counted from 0 when the client is made, never reset).
                m.id = if m.msg_type == MsgType::SERVER_REQUEST {
                    SERVER_REQUEST_ID
                } else {
                    inner.next_id.fetch_add(1, Ordering::Relaxed)
                };
            }
            buf.clear();
            encode_packet_into(batch.iter(), &mut buf);
            if let Err(e) = w.write_all(&buf).await {
                // Not sent: put the posted messages back for the next connection.
                inner.outbox.edit(|q| {
                    for m in batch.drain(..).rev() {
                        if m.msg_type != MsgType::TIMING {
                            q.push_front(m);
                        }
                    }
                });
                return Some(DisconnectReason::Io(e.to_string()));
            }
            inner.stats.packets_sent.fetch_add(1, Ordering::Relaxed);
            inner
                .stats
                .messages_sent
                .fetch_add(batch.len() as u64, Ordering::Relaxed);
            // `MonitorAndLimitWriteSpeed`: the DB may ask for a pause after each write.
            let delay = f64::from_bits(inner.write_delay.load(Ordering::Relaxed));
            if delay > 0.0 && !stopping {
                tokio::time::sleep(Duration::from_secs_f64(delay).min(MAX_WRITE_DELAY)).await;
            }
        }
        if stopping {
            let _ = w.shutdown().await;
            return None;
        }
    }
}

async fn read_loop(
    inner: &Inner,
    mut r: FramedRead<OwnedReadHalf, PacketCodec>,
    correct_skew: bool,
    db_is_async: bool,
) -> DisconnectReason {
    // Only an async DB answers our heart-beat, so only then is silence a failure.
    let silence = inner.cfg.silence_timeout.filter(|_| db_is_async);
    // packets taken since the read buffer was last empty
    let mut gulp = 0u32;
    loop {
        let next = match silence {
            Some(limit) => match tokio::time::timeout(limit, r.next()).await {
                Ok(n) => n,
                Err(_) => return DisconnectReason::Silent(limit),
            },
            None => r.next().await,
        };
        let pkt = match next {
            None => return DisconnectReason::ServerClosed,
            Some(Err(WireError::Io(e))) => return DisconnectReason::Io(e.to_string()),
            Some(Err(e)) => return DisconnectReason::Protocol(e.to_string()),
            Some(Ok(p)) => p,
        };
        let rx_time = inner.clock.local_time();
        inner.stats.packets_received.fetch_add(1, Ordering::Relaxed);
        let mut msgs = pkt.messages;
        // Only the first message of a packet can be the clock sample (§6).
        match msgs.first().map(|m| m.msg_type) {
            Some(MsgType::TIMING) => {
                let t = msgs.remove(0);
                if correct_skew {
                    // The echo keeps our send time in `time` and carries the DB clock in dval.
                    inner.clock.update_skew(t.time, t.dval, rx_time);
                }
                if db_is_async {
                    let d = if t.dval2.is_finite() {
                        t.dval2.max(0.0)
                    } else {
                        0.0
                    };
                    inner.write_delay.store(d.to_bits(), Ordering::Relaxed);
                }
            }
            Some(MsgType::NULL) => {
                // An old-style DB clock sample. libMOOS's arithmetic for it makes the
                // measured skew exactly 0, so it is not used here (docs/moos-lite-client.md).
                msgs.remove(0);
            }
            _ => {}
        }
        if msgs.iter().any(|m| m.id == SERVER_REQUEST_ID)
            && let Some(waiter) = inner.take_request_waiter()
        {
            let (replies, rest): (Vec<_>, Vec<_>) =
                msgs.into_iter().partition(|m| m.id == SERVER_REQUEST_ID);
            let _ = waiter.send(replies);
            msgs = rest;
        }
        inner
            .stats
            .messages_received
            .fetch_add(msgs.len() as u64, Ordering::Relaxed);
        // one lock and one wake-up per packet, not per message
        inner.inbox.push_many(
            msgs.into_iter()
                .filter(|m| m.msg_type != MsgType::NULL)
                .map(Event::Mail),
        );
        gulp += 1;
        if r.read_buffer().is_empty() {
            // Mail is coming faster than one packet a read: let it pile up (read_pause).
            if gulp > 1 && !inner.cfg.read_pause.is_zero() {
                tokio::time::sleep(inner.cfg.read_pause).await;
            }
            gulp = 0;
        }
    }
}
