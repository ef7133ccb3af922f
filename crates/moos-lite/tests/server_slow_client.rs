//! A client that subscribes and then never reads must not slow anyone else down, and the server's
//! queue for it stays bounded (where the reference DB's held mail grows without limit, §9).

mod server_support;

use std::time::Duration;

use bytes::Bytes;
use moos_lite::server::ServerConfig;
use moos_lite::wire::{Message, MsgType, Value};
use server_support::{Got, Raw, register, server, timing};

const MESSAGES: usize = 10_000;
const PAYLOAD: usize = 4096;
const PER_PACKET: usize = 50;
const OUTBOX: usize = 1000;

fn rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_reads_is_bounded_and_harms_nobody() {
    let stats = never_reading_client(ServerConfig {
        outbox_limit: OUTBOX,
        ..ServerConfig::default()
    })
    .await;
    assert!(stats.peak_outbox <= OUTBOX as u64, "{stats:?}");
}

/// The same with the bound in bytes: what the slow client holds and what its writer has taken
/// stay within `outbox_bytes` (mail it cannot drop, being written, counts too).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_byte_bound_holds_for_a_client_that_never_reads() {
    // The publisher lets the healthy reader fall up to 1000 messages (4.4 MB) behind. Mail a
    // writer has written stays charged until the writer, woken again, says so: under a starved
    // scheduler that is one more batch of up to 1000 messages. 16 MiB holds both.
    const BYTES: usize = 16 << 20;
    let stats = never_reading_client(ServerConfig {
        outbox_bytes: BYTES,
        ..ServerConfig::default()
    })
    .await;
    assert!(stats.peak_outbox_bytes <= BYTES as u64, "{stats:?}");
    assert!(
        stats.peak_outbox < (BYTES / PAYLOAD) as u64,
        "bounded by bytes, not by the message limit: {stats:?}"
    );
    assert!(
        stats.peak_total_outbox_bytes <= 3 * BYTES as u64,
        "{stats:?}"
    );
}

async fn never_reading_client(config: ServerConfig) -> moos_lite::server::ServerStats {
    let limit = config.outbox_limit;
    let server = server(ServerConfig {
        // the slow client sends nothing either: keep it connected for the whole test
        client_timeout: Duration::from_secs(120),
        ..config
    })
    .await;
    let addr = server.local_addr();
    let rss_before = rss_kib();

    // the slow one: async (so the server keeps trying to push to it), registers, never reads
    let (mut slow, _) = Raw::join(addr, "slow", true).await;
    slow.send(&[timing(), register("DATA", 0.0)]).await;

    // a healthy async subscriber that reads everything in its own task
    let (mut fast, _) = Raw::join(addr, "fast", true).await;
    fast.send(&[timing(), register("DATA", 0.0)]).await;
    assert!(matches!(
        fast.recv(Duration::from_secs(5)).await,
        Got::Packet(_)
    ));
    let (progress_tx, mut progress) = tokio::sync::watch::channel(0usize);
    let reader = tokio::spawn(async move {
        let mut seen = 0usize;
        let mut next_expected = 0.0;
        while seen < MESSAGES {
            match fast.recv(Duration::from_secs(30)).await {
                Got::Packet(p) => {
                    for m in p.messages.iter().filter(|m| m.msg_type == MsgType::NOTIFY) {
                        let v = f64::from_le_bytes(m.sval[..8].try_into().unwrap());
                        assert_eq!(v, next_expected, "fast subscriber: mail lost or reordered");
                        assert_eq!(m.sval.len(), PAYLOAD);
                        next_expected += 1.0;
                        seen += 1;
                    }
                    let _ = progress_tx.send(seen);
                }
                other => panic!("fast subscriber stopped after {seen}: {other:?}"),
            }
        }
        // keep the connection open: the check below counts connected clients
        (seen, fast)
    });

    let (mut publ, _) = Raw::join(addr, "publisher", true).await;
    let mut n = 0usize;
    while n < MESSAGES {
        let batch: Vec<Message> = (n..n + PER_PACKET)
            .map(|i| {
                let mut payload = vec![0u8; PAYLOAD];
                payload[..8].copy_from_slice(&(i as f64).to_le_bytes());
                let mut m = Message::notify("DATA", Value::Binary(Bytes::from(payload)), 1.0);
                m.src = Bytes::from_static(b"publisher");
                m.id = i as i32;
                m
            })
            .collect();
        publ.send(&batch).await;
        n += PER_PACKET;
        // application-level flow control towards the healthy reader only (never towards the slow
        // one): keeps the fast subscriber inside its own outbox limit whatever the machine load
        if n.is_multiple_of(500) {
            let target = n - 500;
            progress
                .wait_for(|&seen| seen >= target)
                .await
                .expect("fast reader alive");
        }
    }
    let (seen, _fast) = reader.await.unwrap();
    assert_eq!(seen, MESSAGES, "the healthy subscriber got every message");

    // the publisher is still served normally: its TIMING is echoed
    publ.send(&[timing()]).await;
    let echo = publ.expect_packet().await;
    assert_eq!(echo.messages[0].msg_type, MsgType::TIMING);

    let stats = server.stats();
    let held = server.outbox_len("slow");
    let rss_after = rss_kib();
    eprintln!(
        "slow client: {held} messages held (limit {limit}), {} dropped, peak outbox {} messages \
         {} bytes, process RSS {:?} KiB -> {:?} KiB for {} MiB published",
        stats.mail_dropped,
        stats.peak_outbox,
        stats.peak_outbox_bytes,
        rss_before,
        rss_after,
        MESSAGES * PAYLOAD / (1024 * 1024)
    );
    assert!(
        held <= limit,
        "outbox of the slow client is bounded: {held}"
    );
    assert!(stats.peak_outbox <= limit as u64, "{stats:?}");
    assert!(
        stats.mail_dropped > 0,
        "the slow client lost its oldest mail: {stats:?}"
    );
    assert_eq!(
        stats.slow_clients, 1,
        "only the slow client lost mail: {stats:?}"
    );
    assert_eq!(stats.clients, 3, "nobody was dropped");
    drop(slow);
    server.shutdown().await;
    stats
}
