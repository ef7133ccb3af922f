//! pFoxglove's cost and delay, as one JSON object: an embedded MOOSDB, the pFoxglove
//! executable on it, a poster writing `X` (its value the Unix time of posting), a MOOS
//! subscriber of `X` (the baseline: the bus alone) and a Foxglove client subscribed to `/X`.
//!
//!   cargo bench -p moos-live --bench bridge
//!
//! Per offered rate: the bridge's CPU per message (utime + stime from /proc over the phase),
//! the latency from the post to the WebSocket client (p50, p99) beside the bus subscriber's.
//! Then a client that subscribes and never reads: the bus subscriber's latency against the
//! baseline of the same run, and the bridge's resident memory before and after.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use futures::{SinkExt, StreamExt};
use moos_lite::client::{Client, ClientConfig, Event, MailReceiver};
use moos_lite::local_time::unix_now;
use moos_lite::server::{Server, ServerConfig};
use serde_json::{Value as Json, json};
use tokio_tungstenite::tungstenite::Message as Ws;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

struct Proc(Child);
impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn proc_cpu_s(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = s.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    // fields 14 and 15 of stat (utime, stime), counted from after the command name
    let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize] * 1e3
}

type WsStream =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// A Foxglove client subscribed to `/X`.
async fn ws_subscribe(port: u16, poster: &Client) -> WsStream {
    let mut req = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tokio_tungstenite::connect_async(req).await.unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        assert!(Instant::now() < deadline, "/X never advertised");
        poster.notify("X", -1.0).await.unwrap();
        let Ok(Some(Ok(Ws::Text(t)))) =
            tokio::time::timeout(Duration::from_millis(100), ws.next()).await
        else {
            continue;
        };
        let j: Json = serde_json::from_str(&t).unwrap();
        if j["op"] == "advertise"
            && let Some(c) = j["channels"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["topic"] == "/X")
        {
            let sub = json!({"op":"subscribe","subscriptions":[{"id":1,"channelId":c["id"]}]});
            ws.send(Ws::Text(sub.to_string().into())).await.unwrap();
            return ws;
        }
    }
}

struct Phase {
    ws: Vec<f64>,
    bus: Vec<f64>,
    posted: u64,
    cpu_s: f64,
    secs: f64,
}

async fn phase(
    rate: u64,
    secs: f64,
    pid: u32,
    poster: &Client,
    mail: &mut MailReceiver,
    ws: Option<WsStream>,
) -> (Phase, Option<WsStream>) {
    let stop = Arc::new(AtomicBool::new(false));
    let ws_lat = {
        let stop = stop.clone();
        let mut ws = ws;
        async move {
            let mut lat = Vec::new();
            if let Some(w) = ws.as_mut() {
                while !stop.load(Ordering::Relaxed) {
                    match tokio::time::timeout(Duration::from_millis(50), w.next()).await {
                        Ok(Some(Ok(Ws::Binary(b)))) if b.len() > 13 && b[0] == 1 => {
                            let j: Json = serde_json::from_slice(&b[13..]).unwrap();
                            let v = j["value"].as_f64().unwrap_or(-1.0);
                            if v > 0.0 {
                                lat.push(unix_now() - v);
                            }
                        }
                        _ => {}
                    }
                }
            }
            (lat, ws)
        }
    };
    let bus_lat = async {
        let mut lat = Vec::new();
        let end = Instant::now() + Duration::from_secs_f64(secs + 0.5);
        while Instant::now() < end {
            if let Ok(Some(Event::Mail(m))) =
                tokio::time::timeout(Duration::from_millis(50), mail.recv()).await
                && m.dval > 0.0
            {
                lat.push(unix_now() - m.dval);
            }
        }
        lat
    };
    let post = async {
        let cpu0 = proc_cpu_s(pid);
        let t0 = Instant::now();
        let mut posted = 0u64;
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        while t0.elapsed().as_secs_f64() < secs {
            tick.tick().await;
            let due = (t0.elapsed().as_secs_f64() * rate as f64) as u64;
            while posted < due {
                poster.notify("X", unix_now()).await.unwrap();
                posted += 1;
            }
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        let cpu = proc_cpu_s(pid) - cpu0;
        stop.store(true, Ordering::Relaxed);
        (posted, cpu, t0.elapsed().as_secs_f64())
    };
    let ((lat, back), bus, (posted, cpu_s, secs)) = tokio::join!(ws_lat, bus_lat, post);
    (
        Phase {
            ws: lat,
            bus,
            posted,
            cpu_s,
            secs,
        },
        back,
    )
}

#[tokio::main]
async fn main() {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_pFoxglove"));
    let server = Server::bind(ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        community: "bench".into(),
        ..Default::default()
    })
    .await
    .unwrap();
    let db = server.local_addr().port();
    let _db = server.spawn();
    let ws_port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = scratch::Scratch::new("live-bench");
    let mission = dir.join("bench.moos");
    std::fs::write(
        &mission,
        format!(
            "ServerHost = localhost\nServerPort = {db}\nCommunity = bench\n\nProcessConfig = pFoxglove\n{{\n  AppTick = 20\n  bind = 127.0.0.1:{ws_port}\n  map_bind = off\n  appcast_request = false\n  derived_channels = false\n}}\n"
        ),
    )
    .unwrap();
    let child = Command::new(&exe)
        .arg(&mission)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id();
    let _p = Proc(child);
    let (poster, _pm) = Client::start(ClientConfig::new("poster").server("127.0.0.1", db)).unwrap();
    poster.wait_connected().await.unwrap();
    let (sub, mut mail) = Client::start(ClientConfig::new("bus").server("127.0.0.1", db)).unwrap();
    sub.wait_connected().await.unwrap();
    sub.register("X", 0.0).await.unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while std::net::TcpStream::connect(("127.0.0.1", ws_port)).is_err() {
        assert!(Instant::now() < deadline, "pFoxglove does not serve");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let mut ws = Some(ws_subscribe(ws_port, &poster).await);
    tokio::time::sleep(Duration::from_millis(500)).await;
    while mail.try_recv().is_some() {}

    let mut rates = Vec::new();
    for rate in [2_000u64, 20_000] {
        // the phase takes the stream and gives it back
        let (mut p, back) = phase(rate, 5.0, pid, &poster, &mut mail, ws.take()).await;
        ws = back;
        tokio::time::sleep(Duration::from_millis(300)).await;
        while mail.try_recv().is_some() {}
        rates.push(json!({
            "offered_per_s": rate,
            "posted": p.posted,
            "ws_received": p.ws.len(),
            "bus_received": p.bus.len(),
            "bridge_cpu_s": p.cpu_s,
            "bridge_cpu_us_per_message": p.cpu_s * 1e6 / p.posted.max(1) as f64,
            "bridge_cpu_share_of_a_core": p.cpu_s / p.secs,
            "ws_latency_ms": {"p50": pct(&mut p.ws, 0.5), "p99": pct(&mut p.ws, 0.99)},
            "bus_latency_ms": {"p50": pct(&mut p.bus, 0.5), "p99": pct(&mut p.bus, 0.99)},
        }));
    }
    drop(ws);
    // a viewer that subscribes and never reads, three rounds of the bus alone and with it
    let rss0 = rss_kib(pid);
    let mut rounds = Vec::new();
    let mut rss_mid = 0;
    for _ in 0..3 {
        let mut base = phase_without(2_000, 5.0, pid, &poster, &mut mail).await;
        let stalled = ws_subscribe(ws_port, &poster).await;
        let mut slow = phase_without(2_000, 5.0, pid, &poster, &mut mail).await;
        rss_mid = rss_mid.max(rss_kib(pid));
        drop(stalled);
        let (b50, b99) = (pct(&mut base.bus, 0.5), pct(&mut base.bus, 0.99));
        let (s50, s99) = (pct(&mut slow.bus, 0.5), pct(&mut slow.bus, 0.99));
        rounds.push(json!({
            "bus_latency_ms_without": {"p50": b50, "p99": b99},
            "bus_latency_ms_with": {"p50": s50, "p99": s99},
            "p50_ratio": s50 / b50,
            "p99_ratio": s99 / b99,
        }));
    }
    let stalled = ws_subscribe(ws_port, &poster).await;
    let slow2 = phase_without(20_000, 5.0, pid, &poster, &mut mail).await;
    let rss1 = rss_kib(pid);
    drop(stalled);
    println!(
        "{}",
        serde_json::to_string_pretty(&json!({
            "rates": rates,
            "stalled_client": {
                "rounds_at_2000_per_s": rounds,
                "bus_received_at_20000_per_s": slow2.bus.len(),
                "posted_at_20000_per_s": slow2.posted,
                "bridge_rss_kib": {"before": rss0, "most_at_2000_per_s": rss_mid, "after_20000_per_s_5_s": rss1},
            },
        }))
        .unwrap()
    );
}

async fn phase_without(
    rate: u64,
    secs: f64,
    pid: u32,
    poster: &Client,
    mail: &mut MailReceiver,
) -> Phase {
    phase(rate, secs, pid, poster, mail, None).await.0
}
