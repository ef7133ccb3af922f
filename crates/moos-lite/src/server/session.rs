//! One client connection: handshake (PROTOCOL.md §5), then a reader task feeding packets to the
//! DB and a writer task sending what the DB has for this client (§6), until EOF, a malformed
//! packet, the silence timeout (§9) or shutdown.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;
use tokio::net::TcpStream;
use tokio::sync::Notify;
use tokio::time::{Instant, sleep_until, timeout, timeout_at};
use tokio_util::sync::CancellationToken;
use tracing::{debug, warn};

use crate::db::Mail;
use crate::server::connection::{PacketReader, PacketWriter, read_banner};
use crate::server::log_limit::{Budget, limited};
use crate::server::{Counters, HANDSHAKE_MAX_PACKET, Shared};
use crate::wire::{DataType, Message, MsgType, WireError, check_banner, packet_views};

/// `--warning_latency` (`ThreadedCommServer::ProcessClient`): the first NOTIFY of a packet that
/// is older than the latency (in MOOS time) is named in a warning, within the log budget.
fn warn_if_late(shared: &Shared, who: &str, frame: &[u8], now: f64) {
    let Some((m, _)) = packet_views(frame).find(|(m, _)| m.msg_type == MsgType::NOTIFY) else {
        return;
    };
    let late = now - m.time;
    if late > shared.config.warning_latency.as_secs_f64() * shared.config.time_warp {
        limited!(
            shared.log,
            "late",
            warn,
            client = %who,
            "message {} from {} is {:.0} ms delayed (--warning_latency {} ms)",
            String::from_utf8_lossy(m.key),
            String::from_utf8_lossy(m.src),
            late * 1000.0,
            shared.config.warning_latency.as_millis()
        );
    }
}

/// A client whose writer is this many replies behind is not read until it catches up.
const MAX_PENDING_REPLIES: usize = 64;

/// How long a closing connection may take to write out what is already queued for it.
const FINAL_FLUSH: Duration = Duration::from_secs(1);

/// §5 step 4: the reason sent when no name message could be read.
const NO_NAME: &str = "Failed to read receive client's name";

pub(super) async fn run(
    stream: TcpStream,
    peer: SocketAddr,
    shared: Arc<Shared>,
    shutdown: CancellationToken,
) {
    let _ = stream.set_nodelay(shared.config.tcp_nodelay);
    let Some(client) = handshake(stream, peer, &shared, &shutdown).await else {
        Counters::bump(&shared.counters.handshake_failures);
        return;
    };
    serve(client, &shared, shutdown).await;
}

/// A client past the handshake.
struct Joined {
    name: Bytes,
    peer: SocketAddr,
    reader: PacketReader,
    writer: PacketWriter,
    waker: Arc<Notify>,
}

fn poison(reason: &str) -> Message {
    let mut m = Message::new(MsgType::POISON, Bytes::new());
    m.data_type = DataType::STRING;
    m.sval = Bytes::copy_from_slice(reason.as_bytes());
    m
}

async fn reject(writer: &mut PacketWriter, shared: &Shared, reason: &str) {
    let mut p = poison(reason);
    p.time = shared.now();
    let _ = writer.send(&[p]).await;
    let _ = writer.shutdown().await;
}

async fn handshake(
    stream: TcpStream,
    peer: SocketAddr,
    shared: &Shared,
    shutdown: &CancellationToken,
) -> Option<Joined> {
    let cfg = &shared.config;
    if !cfg.handshake_delay.is_zero() {
        tokio::time::sleep(cfg.handshake_delay).await;
    }
    // §5 step 3 gives the name message 5 s; here one deadline covers the banner and the name, so a
    // peer trickling bytes holds a slot for at most `name_timeout` before it has said who it is
    let deadline = Instant::now() + cfg.name_timeout;
    let (mut rd, wr) = stream.into_split();
    let mut writer = PacketWriter::new(wr, cfg.max_packet_size);
    let banner = tokio::select! {
        r = timeout_at(deadline, read_banner(&mut rd)) => r,
        _ = shutdown.cancelled() => return None,
    };
    match banner {
        Ok(Ok(b)) => {
            if let Err(e) = check_banner(&b) {
                // §5 step 2: a wrong banner is closed with no reply
                limited!(shared.log, "banner", info, %peer, error = %e, "closing: not a MOOS V10 client");
                return None;
            }
        }
        Ok(Err(e)) => {
            debug!(%peer, error = %e, "closed before sending the banner");
            return None;
        }
        Err(_) => {
            limited!(shared.log, "no banner", info, %peer, "closing: no banner within {:?}", cfg.name_timeout);
            return None;
        }
    }
    // until the peer has said who it is, a packet may not be larger than a name message needs
    let mut reader = PacketReader::new(rd, cfg.max_packet_size.min(HANDSHAKE_MAX_PACKET));
    let first = tokio::select! {
        r = timeout_at(deadline, reader.read_packet()) => r,
        _ = shutdown.cancelled() => return None,
    };
    let name_msg = match first {
        Ok(Ok(Some(p))) => p
            .messages
            .into_iter()
            .next()
            .filter(|m| m.msg_type == MsgType::DATA),
        Ok(Ok(None)) => {
            debug!(%peer, "closed before sending its name");
            return None;
        }
        Ok(Err(WireError::Io(e))) => {
            debug!(%peer, error = %e, "connection error during the handshake");
            return None;
        }
        Ok(Err(e)) => {
            Counters::bump(&shared.counters.malformed);
            limited!(shared.log, "handshake packet", warn, %peer, error = %e, "closing: malformed handshake packet");
            return None;
        }
        Err(_) => None,
    };
    let Some(name_msg) = name_msg else {
        limited!(shared.log, "no name", info, %peer, "closing: {NO_NAME}");
        reject(&mut writer, shared, NO_NAME).await;
        return None;
    };
    let name = name_msg.sval.clone();
    let asynchronous = name_msg.key.eq_ignore_ascii_case(b"asynchronous");
    let waker = Arc::new(Notify::new());
    let now = shared.now();
    let joined = {
        let mut st = shared.lock();
        match st.db.connect(name.clone(), asynchronous, now) {
            Ok(()) => {
                st.wakers.insert(name.clone(), waker.clone());
                Ok(())
            }
            Err(e) => Err(e),
        }
    };
    if let Err(e) = joined {
        limited!(shared.log, "duplicate name", info, %peer, "closing: {e}");
        reject(&mut writer, shared, &e.to_string()).await;
        return None;
    }
    Counters::bump(&shared.counters.clients);
    reader.set_max_packet_size(cfg.max_packet_size);
    // §5 step 5: WELCOME, data type D, sval "asynchronous", dval = skew
    let mut welcome = Message::new(MsgType::WELCOME, Bytes::new());
    welcome.data_type = DataType::DOUBLE;
    welcome.sval = Bytes::from_static(b"asynchronous");
    welcome.src_aux = Bytes::from(format!("hostname={}", cfg.hostname));
    welcome.community = Bytes::copy_from_slice(cfg.community.as_bytes());
    welcome.time = now;
    welcome.dval = now - name_msg.time;
    let client = Joined {
        name,
        peer,
        reader,
        writer,
        waker,
    };
    let mut client = client;
    if let Err(e) = client.writer.send(&[welcome]).await {
        debug!(%peer, error = %e, "could not send the welcome");
        leave(shared, &client.name);
        return None;
    }
    Counters::bump(&shared.counters.packets_out);
    limited!(
        shared.log,
        "session",
        Budget::SESSIONS,
        info,
        client = %String::from_utf8_lossy(&client.name),
        %peer,
        mode = if asynchronous { "asynchronous" } else { "synchronous" },
        "client connected"
    );
    Some(client)
}

/// Removes a client from the DB (publishing DB_EVENT disconnected=) and forgets its writer.
fn leave(shared: &Shared, name: &Bytes) {
    let now = shared.now();
    let mut st = shared.lock();
    st.db.disconnect(name, now);
    st.wakers.remove(name);
    shared
        .counters
        .clients
        .fetch_sub(1, std::sync::atomic::Ordering::Relaxed);
}

async fn serve(client: Joined, shared: &Arc<Shared>, shutdown: CancellationToken) {
    let Joined {
        name,
        peer,
        mut reader,
        writer,
        waker,
    } = client;
    let who = String::from_utf8_lossy(&name).into_owned();
    let token = shutdown.child_token();
    let finish = CancellationToken::new();
    let drained = Arc::new(Notify::new());
    let writer_task = tokio::spawn(write_loop(
        writer,
        name.clone(),
        waker,
        drained.clone(),
        shared.clone(),
        token.clone(),
        finish.clone(),
    ));
    let client_timeout = shared.config.client_timeout;
    let mut wake: Vec<Bytes> = Vec::new();
    let mut deadline = Instant::now() + client_timeout;
    let reason = loop {
        let frame = tokio::select! {
            r = reader.read_frame() => r,
            _ = sleep_until(deadline) => {
                Counters::bump(&shared.counters.timed_out);
                break format!("silent for {client_timeout:?}");
            }
            _ = token.cancelled() => break if shutdown.is_cancelled() {
                "server shutting down".to_string()
            } else {
                "write failed".to_string()
            },
        };
        let frame = match frame {
            Ok(Some(f)) => f,
            Ok(None) => break "closed by the client".to_string(),
            Err(WireError::Io(e)) => break format!("connection error: {e}"),
            Err(e) => {
                Counters::bump(&shared.counters.malformed);
                limited!(shared.log, "malformed", warn, client = %who, %peer, error = %e, "malformed packet: closing the connection");
                break format!("malformed packet: {e}");
            }
        };
        deadline = Instant::now() + client_timeout;
        Counters::bump(&shared.counters.packets_in);
        let now = shared.now();
        warn_if_late(shared, &who, &frame, now);
        let pending = {
            let mut st = shared.lock();
            wake.clear();
            st.db.on_frame(&name, &frame, now, &mut wake);
            for n in &wake {
                if let Some(w) = st.wakers.get(n) {
                    w.notify_one();
                }
            }
            st.db.pending_replies(&name)
        };
        if pending >= MAX_PENDING_REPLIES
            && let Some(r) = wait_for_writer(shared, &name, &drained, &token, client_timeout).await
        {
            break r;
        }
    };
    // let the writer send what was already built for this client (e.g. the reply to its last
    // packet before it closed), but never wait long for a peer that does not read
    finish.cancel();
    let mut writer_task = writer_task;
    // the DB forgets the client before its socket closes, so that a client reconnecting as soon
    // as it sees EOF is not refused as a duplicate
    let writer = match timeout(FINAL_FLUSH, &mut writer_task).await {
        Ok(w) => {
            leave(shared, &name);
            w.ok()
        }
        Err(_) => {
            leave(shared, &name);
            token.cancel();
            writer_task.await.ok()
        }
    };
    token.cancel();
    drop(writer);
    drop(reader);
    limited!(shared.log, "session", Budget::SESSIONS, info, client = %who, %peer, "client disconnected: {reason}");
}

/// Back-pressure on a client that sends faster than it reads: stop reading it until its writer
/// catches up; if it makes no progress for `patience`, give up on the client.
async fn wait_for_writer(
    shared: &Shared,
    name: &Bytes,
    drained: &Notify,
    token: &CancellationToken,
    patience: Duration,
) -> Option<String> {
    let give_up = Instant::now() + patience;
    loop {
        if shared.lock().db.pending_replies(name) < MAX_PENDING_REPLIES {
            return None;
        }
        tokio::select! {
            _ = drained.notified() => {}
            _ = sleep_until(give_up) => {
                Counters::bump(&shared.counters.timed_out);
                warn!(client = %String::from_utf8_lossy(name), "client does not read its replies: dropping it");
                return Some("not reading its replies".into());
            }
            _ = token.cancelled() => return Some("closed".into()),
        }
    }
}

/// Sends whatever the DB holds for this client each time it is woken: all pending replies and any
/// due push, coalesced into one write.
async fn write_loop(
    mut writer: PacketWriter,
    name: Bytes,
    waker: Arc<Notify>,
    drained: Arc<Notify>,
    shared: Arc<Shared>,
    token: CancellationToken,
    finish: CancellationToken,
) -> PacketWriter {
    let mut batch: Vec<Vec<Mail>> = Vec::new();
    let mut last = false;
    // mail taken from the DB, charged to this client's outbox bounds until it is written
    let mut handed;
    while !last {
        tokio::select! {
            _ = waker.notified() => {}
            _ = finish.cancelled() => last = true,
            _ = token.cancelled() => break,
        }
        {
            let mut st = shared.lock();
            match st.db.take_outgoing(&name, &mut batch) {
                Some(bytes) => handed = bytes,
                None => break,
            }
        }
        drained.notify_one();
        if batch.is_empty() {
            continue;
        }
        let mut packets = 0u64;
        for p in batch.drain(..) {
            packets += writer.queue_mail(&p) as u64;
        }
        shared
            .counters
            .packets_out
            .fetch_add(packets, std::sync::atomic::Ordering::Relaxed);
        let r = tokio::select! {
            r = writer.flush() => r,
            _ = token.cancelled() => break,
        };
        if let Err(e) = r {
            debug!(client = %String::from_utf8_lossy(&name), error = %e, "write failed");
            token.cancel();
            break;
        }
        if handed > 0 {
            shared.lock().db.mail_written(&name, handed);
        }
    }
    writer
}
