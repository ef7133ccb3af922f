//! moos-bench: N publishers x M subscribers against any MOOSDB, over the wire protocol only.
//!
//! Every publisher `i` writes binary messages to `BENCH_<i>`; every subscriber registers for
//! all of them. Each payload starts with the publisher's sequence number and its send time
//! (wall clock), so subscribers measure latency and count lost messages. Prints ONE JSON
//! object on stdout.
//!
//! A DB answers a REGISTER with the variable's current value (PROTOCOL.md §7): against a DB
//! that an earlier run already filled, every subscriber gets one old `BENCH_<i>` per variable
//! first. Payloads sent before this run started are therefore counted apart (`stale_ignored`),
//! not as deliveries or reordering.

#![forbid(unsafe_code)]

mod cpu;
mod rss;
mod slow;

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use bytes::{BufMut, Bytes, BytesMut};
use clap::Parser;
use moos_lite::client::{Client, ClientConfig, Event, wall_clock};
use moos_lite::wire::DataType;
use serde_json::json;

/// Sequence number (u64), publisher index (u32), send time (f64): 20 bytes.
pub(crate) const HEADER: usize = 8 + 4 + 8;

/// The header of a bench payload.
pub(crate) struct Sample {
    pub seq: u64,
    pub publisher: u32,
    pub sent: f64,
}

impl Sample {
    /// `b` holds at least [`HEADER`] bytes.
    pub fn parse(b: &[u8]) -> Sample {
        Sample {
            seq: u64::from_le_bytes(b[0..8].try_into().unwrap()),
            publisher: u32::from_le_bytes(b[8..12].try_into().unwrap()),
            sent: f64::from_le_bytes(b[12..20].try_into().unwrap()),
        }
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "moos-bench",
    version,
    about = "Load-test a MOOSDB (ours or the C++ one) with N publishers and M subscribers",
    long_about = "Load-test a MOOSDB over the MOOS wire protocol only, so any DB can be measured \
        by host and port. Publisher i writes binary messages of --size bytes to BENCH_<i> at \
        --rate messages/s (0 = as fast as the connection takes them) for --duration seconds; \
        every subscriber registers for every BENCH_<i>. The payload carries a sequence number \
        and the send time, so the subscribers measure latency (same machine clock) and count \
        lost messages.\n\nPrints one JSON object: delivered msgs/s, latency p50/p99/max in ms, \
        lost messages (healthy subscribers) and, with --server-pid (or --embedded), the server's \
        peak and current RSS from /proc/<pid>/status (VmHWM, VmRSS), sampled over the run with \
        --rss-every, and its CPU time (user and system, /proc/<pid>/stat) from the first \
        publication to the end of the drain, per delivered message. --slow-subscriber adds a subscriber that reads slowly: its losses (what \
        the DB dropped for it) are reported apart. Payloads sent before the run started (the \
        current values a DB hands out on REGISTER) are counted as stale_ignored."
)]
struct Args {
    /// MOOSDB host.
    #[arg(long = "moos_host", default_value = "localhost")]
    moos_host: String,
    /// MOOSDB port.
    #[arg(long = "moos_port", default_value_t = 9000)]
    moos_port: u16,
    /// Number of publishing clients.
    #[arg(long, short = 'n', default_value_t = 1)]
    publishers: usize,
    /// Number of subscribing clients.
    #[arg(long, short = 'm', default_value_t = 1)]
    subscribers: usize,
    /// Payload bytes per message (at least 20).
    #[arg(long, default_value_t = 64)]
    size: usize,
    /// Messages per second per publisher; 0 = as fast as possible.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Seconds of publishing.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// Seconds to wait for the last messages after publishing stops.
    #[arg(long, default_value_t = 3.0)]
    drain: f64,
    /// PID of the server process, to report its RSS.
    #[arg(long = "server-pid")]
    server_pid: Option<u32>,
    /// Start a moos-lite server in this process (on 127.0.0.1, a free port) and measure it.
    #[arg(long)]
    embedded: bool,
    /// Prefix of the client names (several benches can share a DB).
    #[arg(long, default_value = "bench")]
    prefix: String,
    /// Add one subscriber that reads its socket at only --slow-read-rate bytes/s while the
    /// publishers run (then drains), so the DB's queue for it overflows; its losses are
    /// reported apart from the healthy subscribers'.
    #[arg(long)]
    slow_subscriber: bool,
    /// Bytes per second the slow subscriber reads while publishing lasts.
    #[arg(long, value_name = "BYTES", default_value_t = 65536.0)]
    slow_read_rate: f64,
    /// Sample the server's VmRSS every this many seconds into `rss_samples_kb` (0 = off;
    /// needs --server-pid or --embedded).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    rss_every: f64,
}

#[derive(Default)]
struct SubStats {
    received: u64,
    /// Payloads sent before this run: current values handed out on REGISTER (§7).
    stale: u64,
    latencies: Vec<f64>,
    /// Per publisher: how many distinct sequence numbers arrived.
    per_pub: HashMap<u32, u64>,
    out_of_order: u64,
}

fn payload(seq: u64, publisher: u32, size: usize) -> Bytes {
    let mut b = BytesMut::with_capacity(size);
    b.put_u64_le(seq);
    b.put_u32_le(publisher);
    b.put_f64_le(wall_clock());
    b.resize(size, 0xA5);
    b.freeze()
}

fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let idx = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    Some(sorted[idx.min(sorted.len() - 1)])
}

fn client_cfg(name: String, host: &str, port: u16) -> ClientConfig {
    let mut c = ClientConfig::new(name).server(host, port);
    // The bench must see the server's losses, not its own: large client-side queues.
    c.inbox_limit = 1 << 22;
    c.outbox_limit = 1 << 20;
    c
}

#[tokio::main]
async fn main() -> Result<()> {
    moos_lite::app::init_stderr_logging("moos-bench", "warn", moos_lite::app::stderr_colour());
    let args = Args::parse();
    let started_wall = wall_clock();
    if args.size < HEADER {
        bail!("--size must be at least {HEADER} bytes (sequence number and send time)");
    }
    if args.publishers == 0 || args.subscribers == 0 {
        bail!("need at least one publisher and one subscriber");
    }

    let mut embedded = None;
    let (host, port, server_pid) = if args.embedded {
        let cfg = moos_lite::server::ServerConfig {
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            ..Default::default()
        };
        let handle = moos_lite::server::Server::bind(cfg)
            .await
            .context("starting the embedded server")?
            .spawn();
        let port = handle.local_addr().port();
        embedded = Some(handle);
        ("127.0.0.1".to_string(), port, Some(std::process::id()))
    } else {
        (args.moos_host.clone(), args.moos_port, args.server_pid)
    };

    let (rss_stop, rss_stop_rx) = tokio::sync::watch::channel(false);
    let sampler = match server_pid {
        Some(pid) if args.rss_every > 0.0 => Some(tokio::spawn(rss::sample(
            pid,
            Duration::from_secs_f64(args.rss_every),
            rss_stop_rx,
        ))),
        _ => None,
    };

    // The slow subscriber, then the healthy ones, registered for every publisher's variable.
    let publishing = Arc::new(AtomicBool::new(true));
    let slow_task = if args.slow_subscriber {
        let name = format!("{}_slow", args.prefix);
        let s = slow::connect(&host, port, &name, args.publishers).await?;
        Some(tokio::spawn(slow::run(
            s,
            args.slow_read_rate,
            publishing.clone(),
            started_wall,
            Duration::from_secs(1),
            Duration::from_secs_f64(args.drain + 30.0),
        )))
    } else {
        None
    };
    let mut subs = Vec::new();
    for k in 0..args.subscribers {
        let name = format!("{}_sub_{k}", args.prefix);
        let (client, mut mail) = Client::connect(client_cfg(name, &host, port))
            .await
            .with_context(|| format!("connecting subscriber {k} to {host}:{port}"))?;
        for i in 0..args.publishers {
            client.register(&format!("BENCH_{i}"), 0.0).await?;
        }
        let task = tokio::spawn(async move {
            let mut st = SubStats::default();
            let mut last_seq: HashMap<u32, u64> = HashMap::new();
            while let Some(ev) = mail.recv().await {
                let Event::Mail(m) = ev else { continue };
                if m.data_type != DataType::BINARY || m.sval.len() < HEADER {
                    continue;
                }
                let now = wall_clock();
                let Sample {
                    seq,
                    publisher,
                    sent,
                } = Sample::parse(&m.sval);
                if sent < started_wall {
                    st.stale += 1;
                    continue;
                }
                st.received += 1;
                st.latencies.push((now - sent) * 1000.0);
                *st.per_pub.entry(publisher).or_default() += 1;
                if let Some(&prev) = last_seq.get(&publisher)
                    && seq <= prev
                {
                    st.out_of_order += 1;
                }
                last_seq.insert(publisher, seq);
            }
            st
        });
        subs.push((client, task));
    }
    // Let the registrations reach the DB before anything is published.
    tokio::time::sleep(Duration::from_millis(500)).await;

    let stop = Arc::new(AtomicBool::new(false));
    let sent_total = Arc::new(AtomicU64::new(0));
    let mut pubs = Vec::new();
    for i in 0..args.publishers {
        let name = format!("{}_pub_{i}", args.prefix);
        let (client, _mail) = Client::connect(client_cfg(name, &host, port))
            .await
            .with_context(|| format!("connecting publisher {i}"))?;
        let stop = stop.clone();
        let sent_total = sent_total.clone();
        let (size, rate) = (args.size, args.rate);
        pubs.push(tokio::spawn(async move {
            let var = format!("BENCH_{i}");
            let period = if rate > 0.0 {
                Some(Duration::from_secs_f64(1.0 / rate))
            } else {
                None
            };
            let start = tokio::time::Instant::now();
            let mut seq: u64 = 0;
            while !stop.load(Ordering::Relaxed) {
                match period {
                    Some(p) => {
                        tokio::time::sleep_until(start + p.mul_f64(seq as f64)).await;
                    }
                    None => {
                        // As fast as the connection drains: keep the outbox short.
                        while client.unsent() > 256 && !stop.load(Ordering::Relaxed) {
                            tokio::time::sleep(Duration::from_micros(200)).await;
                        }
                    }
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let _ = client
                    .notify_binary(&var, payload(seq, i as u32, size))
                    .await;
                seq += 1;
            }
            sent_total.fetch_add(seq, Ordering::Relaxed);
            client.close().await;
            (i as u32, seq)
        }));
    }

    let cpu_start = server_pid.and_then(cpu::cpu_seconds);
    let t0 = Instant::now();
    tokio::time::sleep(Duration::from_secs_f64(args.duration)).await;
    stop.store(true, Ordering::Relaxed);
    let mut sent_per_pub: HashMap<u32, u64> = HashMap::new();
    for p in pubs {
        let (i, n) = p.await?;
        sent_per_pub.insert(i, n);
    }
    let publish_secs = t0.elapsed().as_secs_f64();
    publishing.store(false, Ordering::Relaxed);

    // Drain: wait until the subscribers have everything or stop making progress.
    let expected: u64 = sent_per_pub.values().sum::<u64>() * args.subscribers as u64;
    let drain_until = Instant::now() + Duration::from_secs_f64(args.drain);
    let mut last = (0, Instant::now());
    while Instant::now() < drain_until {
        let got: u64 = subs.iter().map(|(c, _)| c.stats().messages_received).sum();
        if got >= expected {
            break;
        }
        if got != last.0 {
            last = (got, Instant::now());
        } else if last.1.elapsed() > Duration::from_millis(1000) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    let rss = server_pid.and_then(rss::rss_kb);
    // the server's CPU from the first publication to the end of the drain
    let cpu_end = server_pid.and_then(cpu::cpu_seconds);
    let mut all = SubStats::default();
    let mut lost: u64 = 0;
    for (client, task) in subs {
        client.close().await;
        let st = task.await?;
        for (p, n) in &sent_per_pub {
            lost += n.saturating_sub(*st.per_pub.get(p).unwrap_or(&0));
        }
        all.received += st.received;
        all.stale += st.stale;
        all.out_of_order += st.out_of_order;
        all.latencies.extend(st.latencies);
    }
    let slow = match slow_task {
        Some(t) => {
            let r = t.await??;
            let lost: u64 = sent_per_pub
                .iter()
                .map(|(p, n)| n.saturating_sub(*r.per_pub.get(p).unwrap_or(&0)))
                .sum();
            Some(json!({
                "read_rate_bytes_per_s": args.slow_read_rate,
                "received": r.received,
                "lost": lost,
                "out_of_order": r.out_of_order,
                "stale_ignored": r.stale,
            }))
        }
        None => None,
    };
    let _ = rss_stop.send(true);
    let rss_samples = match sampler {
        Some(t) => Some(t.await?),
        None => None,
    };
    let server_stats = embedded.as_ref().map(|h| h.stats());
    if let Some(h) = embedded {
        h.shutdown().await;
    }
    all.latencies.sort_by(f64::total_cmp);
    let lat = |p: f64| percentile(&all.latencies, p);
    let out = json!({
        "server": format!("{host}:{port}"),
        "embedded": args.embedded,
        "publishers": args.publishers,
        "subscribers": args.subscribers,
        "size_bytes": args.size,
        "rate_per_publisher": args.rate,
        "duration_s": publish_secs,
        "sent": sent_per_pub.values().sum::<u64>(),
        "expected_deliveries": expected,
        "delivered": all.received,
        "delivered_per_s": all.received as f64 / publish_secs,
        "lost": lost,
        "out_of_order": all.out_of_order,
        "stale_ignored": all.stale,
        "slow_subscriber": slow,
        "server_mail_dropped": server_stats.map(|s| s.mail_dropped),
        "rss_samples_kb": rss_samples,
        "latency_ms": {
            "p50": lat(50.0),
            "p99": lat(99.0),
            "max": all.latencies.last().copied(),
        },
        "server_cpu": cpu_start.zip(cpu_end).map(|((u0, s0), (u1, s1))| json!({
            "user_s": u1 - u0,
            "system_s": s1 - s0,
            "us_per_delivered": if all.received > 0 {
                Some((u1 - u0 + s1 - s0) * 1e6 / all.received as f64)
            } else {
                None
            },
            "includes_bench_clients": args.embedded,
        })),
        "server_rss_kb": rss.map(|(peak, now)| json!({
            "peak": peak,
            "current": now,
            "includes_bench_clients": args.embedded,
        })),
    });
    println!("{out}");
    Ok(())
}
