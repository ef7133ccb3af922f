//! mcap-bench: the logger's and the replay's throughput, printed as JSON.
//!
//! - `writer`: a synthetic bus mix (30 variables, 2/3 doubles, 1/3 strings of 20-80 bytes, as
//!   NAV_*/DESIRED_*/status traffic) pushed into the writer thread ([`moos_mcap::sink`]):
//!   first as fast as the thread takes (its capacity on its one core), then paced at a fraction
//!   of that for a few seconds, counting drops; bytes per message of the file.
//! - `replay`: a log of that mix replayed as fast as possible into an embedded moosdb-lite
//!   with one subscriber to everything: messages/s posted and received.

use std::time::{Duration, Instant};

use anyhow::Result;
use bytes::Bytes;
use clap::Parser;
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::server::{Server, ServerConfig};
use moos_lite::wire::{Message, Value};
use moos_mcap::sink::{Sink, SinkOptions};
use moos_mcap::writer::RunInfo;
use std::sync::atomic::Ordering;

#[derive(Parser)]
struct Args {
    /// Messages for the capacity run.
    #[arg(long, default_value_t = 400_000)]
    messages: usize,
    /// Seconds of the paced run.
    #[arg(long, default_value_t = 3.0)]
    paced_seconds: f64,
    /// Fraction of the capacity the paced run offers.
    #[arg(long, default_value_t = 0.8)]
    paced_fraction: f64,
    /// Messages of the replay run.
    #[arg(long, default_value_t = 100_000)]
    replay_messages: usize,
    #[arg(long, default_value = "/tmp")]
    dir: std::path::PathBuf,
}

fn feed(i: usize, t: f64) -> Message {
    const KEYS: [&str; 30] = [
        "NAV_X",
        "NAV_Y",
        "NAV_HEADING",
        "NAV_SPEED",
        "NAV_YAW_RATE",
        "NAV_DEPTH",
        "NAV_LAT",
        "NAV_LONG",
        "DESIRED_SPEED",
        "DESIRED_YAWRATE",
        "DESIRED_HEADING",
        "ALTIMETER",
        "DEPTH_CMD",
        "IMU_ROLL",
        "IMU_PITCH",
        "ALT",
        "BATT_V",
        "RPM",
        "THRUST",
        "RUDDER",
        "SONAR_CONTACT",
        "DCF_STATUS",
        "NODE_REPORT_LOCAL",
        "VIEW_POINT",
        "VIEW_SEGLIST",
        "APPCAST",
        "PGUIDEDCF_STATUS",
        "USIMAUV_STATUS",
        "VIEW_POLYGON",
        "DCF_WPT_INDEX",
    ];
    let k = i % KEYS.len();
    let v = if k < 20 {
        Value::Double((i as f64 * 0.001).sin() * 100.0)
    } else {
        Value::String(Bytes::from(format!(
            "label=c{},x={:.2},y={:.2},range={:.2},expires={:.2}",
            i % 7,
            (i as f64).cos() * 50.0,
            (i as f64).sin() * 50.0,
            (i % 10) as f64,
            t + 1.0
        )))
    };
    let mut m = Message::notify(Bytes::from_static(KEYS[k].as_bytes()), v, t);
    m.src = Bytes::from_static(if k < 8 { b"uSimAUV" } else { b"pGuideDCF" });
    m.community = Bytes::from_static(b"auv1");
    m
}

fn run_info() -> RunInfo {
    RunInfo {
        community: "auv1".into(),
        time_warp: 1.0,
        writer: "mcap-bench".into(),
        start_ns: moos_mcap::unix_ns(),
        ..Default::default()
    }
}

fn main() -> Result<()> {
    let a = Args::parse();
    let t0 = 1.7e9;

    // Capacity: a queue as large as the run, fed without pause.
    let path = a
        .dir
        .join(format!("mcap-bench-{}.mcap", std::process::id()));
    let sink = Sink::create(
        path.clone(),
        &run_info(),
        SinkOptions {
            queue: a.messages + 16,
            ..Default::default()
        },
    )?;
    let msgs: Vec<Message> = (0..a.messages)
        .map(|i| feed(i, t0 + i as f64 * 1e-4))
        .collect();
    let start = Instant::now();
    for (i, m) in msgs.iter().enumerate() {
        sink.push(m.clone(), 1_700_000_000_000_000_000 + i as u64 * 100_000);
    }
    let stats = sink.finish()?;
    let secs = start.elapsed().as_secs_f64();
    let capacity = a.messages as f64 / secs;
    let bytes = std::fs::metadata(&path)?.len();
    let _ = std::fs::remove_file(&path);

    // Paced: the default queue, a fraction of the capacity, in 1 ms bursts; the fraction
    // steps down until a run drops nothing.
    let mut paced = Vec::new();
    let mut fraction = a.paced_fraction;
    loop {
        let rate = capacity * fraction;
        let path2 = a
            .dir
            .join(format!("mcap-bench-paced-{}.mcap", std::process::id()));
        let sink = Sink::create(path2.clone(), &run_info(), SinkOptions::default())?;
        let start = Instant::now();
        let mut sent = 0usize;
        while start.elapsed().as_secs_f64() < a.paced_seconds {
            let want = (start.elapsed().as_secs_f64() * rate) as usize;
            while sent < want {
                sink.push(feed(sent, t0 + sent as f64 * 1e-4), moos_mcap::unix_ns());
                sent += 1;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let dropped = sink.counters().dropped.load(Ordering::Relaxed);
        sink.finish()?;
        let paced_bytes = std::fs::metadata(&path2)?.len();
        let _ = std::fs::remove_file(&path2);
        paced.push(serde_json::json!({
            "offered_messages_per_s": rate,
            "seconds": a.paced_seconds,
            "messages": sent,
            "dropped": dropped,
            "bytes_per_message": paced_bytes as f64 / sent.max(1) as f64,
        }));
        if dropped == 0 || fraction < 0.15 {
            break;
        }
        fraction -= 0.2;
    }

    // Replay throughput, as fast as possible, into an embedded server.
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let replay = rt.block_on(async {
        let server = Server::bind(ServerConfig {
            bind: "127.0.0.1:0".parse().unwrap(),
            // the subscriber may lag the replay by the whole run: the DB must not drop for it
            outbox_limit: 1 << 20,
            outbox_bytes: 1 << 30,
            outbox_total_bytes: 1 << 31,
            ..Default::default()
        })
        .await?;
        let h = server.spawn();
        let port = h.local_addr().port();
        let mut cfg = ClientConfig::new("bench-sub").server("127.0.0.1", port);
        cfg.inbox_limit = 1 << 20;
        let (sub, mut mail) = Client::connect(cfg).await?;
        sub.register_wildcard("*", "*", 0.0).await?;
        tokio::time::sleep(Duration::from_millis(200)).await;
        let n = a.replay_messages;
        let counter = tokio::spawn(async move {
            let mut got = 0usize;
            while got < n {
                match tokio::time::timeout(Duration::from_secs(5), mail.recv()).await {
                    Ok(Some(Event::Mail(m)))
                        if m.key.as_ref() != b"PLAYBACK_DB_TIME"
                            && !m.src.starts_with(b"MOOSDB") =>
                    {
                        got += 1;
                    }
                    Ok(Some(_)) => {}
                    _ => break,
                }
            }
            (got, Instant::now())
        });
        let t_start = Instant::now();
        let msgs: Vec<Message> = (0..n).map(|i| feed(i, t0 + i as f64 * 1e-3)).collect();
        let st = moos_mcap::replay::replay(
            &msgs,
            &moos_mcap::replay::ReplayOptions {
                warp: None,
                host: "127.0.0.1".into(),
                port,
                name: "uPlayback".into(),
                progress: false,
            },
        )
        .await?;
        let (got, t_last) = counter.await?;
        let delivered_s = t_last.duration_since(t_start).as_secs_f64();
        let sub_dropped = sub.stats().inbox_dropped;
        drop(sub);
        anyhow::Ok((st, got, sub_dropped, delivered_s))
    })?;
    let (st, got, sub_dropped, delivered_s) = replay;

    println!(
        "{}",
        serde_json::json!({
            "writer": {
                "messages": a.messages,
                "seconds": secs,
                "capacity_messages_per_s": capacity,
                "file_bytes": bytes,
                "bytes_per_message": bytes as f64 / a.messages as f64,
                "written": stats.messages,
            },
            "paced": paced,
            "replay_fast": {
                "messages": st.messages,
                "seconds": st.seconds,
                "posted_messages_per_s": st.messages as f64 / st.seconds,
                "received_by_subscriber": got,
                "delivered_seconds": delivered_s,
                "delivered_messages_per_s": got as f64 / delivered_s,
                "replay_outbox_dropped": st.dropped,
                "subscriber_inbox_dropped": sub_dropped,
            }
        })
    );
    Ok(())
}
