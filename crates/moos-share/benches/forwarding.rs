//! Forwarding capacity and latency of a share app between two communities on this machine,
//! printed as JSON. Two MOOSDBs (embedded moosdb-lite servers on 127.0.0.1), a share process
//! on each side (pShareLite, or the C++ pShare given with `--pshare PATH`, the same block for
//! both), a poster on the first bus and a receiver on the second.
//!
//! - capacity: a burst of `--burst` posts of a double to a variable with one route, then with
//!   ten (the same variable sent under ten names to ten ports); what arrives per second, from
//!   the first post to the last arrival, and what was lost;
//! - latency: `--latency-count` posts at 50 Hz, each carrying its send time (Unix seconds) as
//!   its value; the p50 and p99 of arrival minus send, beside the same figures for a receiver
//!   on the first bus (the DB alone, the baseline of the run).
//!
//!   cargo bench -p moos-share --bench forwarding
//!   cargo bench -p moos-share --bench forwarding -- --pshare /path/to/essential-moos/build/bin/pShare

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use moos_lite::client::{Client, ClientConfig, Event, MailReceiver};
use moos_lite::local_time::unix_now;
use moos_lite::server::ServerHandle;
use moos_lite::wire::Value;

#[path = "../tests/common/mod.rs"]
mod common;
use common::{Proc, community, free_udp_port};

fn start_share(exe: &Path, dir: &Path, community: &str, db_port: u16, block: &str) -> Proc {
    // SHARE_BENCH_BLOCK: more lines for both blocks (e.g. `queue_length = 4096`)
    let block = format!(
        "{block}\n{}",
        std::env::var("SHARE_BENCH_BLOCK").unwrap_or_default()
    );
    common::start_share(exe, dir, community, db_port, &block, true)
}

async fn client(name: &str, port: u16) -> (Client, MailReceiver) {
    let (c, m) = Client::start(ClientConfig::new(name).server("127.0.0.1", port)).unwrap();
    c.wait_connected().await.unwrap();
    (c, m)
}

struct Pair {
    _a: Proc,
    _b: Proc,
    poster: Client,
    far: Option<MailReceiver>,
    near: Option<MailReceiver>,
    names: Vec<String>,
    _keep: (ServerHandle, ServerHandle, Client, Client, MailReceiver),
    /// (last: dropped after the processes that write in it)
    _dir: scratch::Scratch,
}

/// Two communities joined by a share with `routes` routes of `X`.
async fn pair(exe: &Path, routes: usize) -> Pair {
    let dir = scratch::Scratch::new(&format!("share-bench-{routes}"));
    let (db_a, port_a) = community("alpha").await;
    let (db_b, port_b) = community("bravo").await;
    let ports: Vec<u16> = (0..routes).map(|_| free_udp_port()).collect();
    let names: Vec<String> = (0..routes).map(|i| format!("X_{i}")).collect();
    let outputs: String = ports
        .iter()
        .zip(&names)
        .map(|(p, n)| format!("  output = src_name = X, dest_name = {n}, route = 127.0.0.1:{p}\n"))
        .collect();
    let inputs = ports
        .iter()
        .map(|p| format!("127.0.0.1:{p}"))
        .collect::<Vec<_>>()
        .join(" & ");
    let a = start_share(exe, &dir, "alpha", port_a, &outputs);
    let b = start_share(
        exe,
        &dir,
        "bravo",
        port_b,
        &format!("  input = route = {inputs}"),
    );
    let (poster, poster_mail) = client("poster", port_a).await;
    let (near_c, near) = client("near", port_a).await;
    near_c.register("X", 0.0).await.unwrap();
    let (far_c, mut far) = client("far", port_b).await;
    for n in &names {
        far_c.register(n, 0.0).await.unwrap();
    }
    // until a share has crossed every route
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut seen = std::collections::BTreeSet::new();
    while seen.len() < routes {
        assert!(Instant::now() < deadline, "the share does not cross");
        poster.notify("X", -1.0).await.unwrap();
        if let Ok(Some(Event::Mail(m))) =
            tokio::time::timeout(Duration::from_millis(100), far.recv()).await
        {
            seen.insert(m.key_str().to_string());
        }
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    while far.try_recv().is_some() {}
    Pair {
        _dir: dir,
        _a: a,
        _b: b,
        poster,
        far: Some(far),
        near: Some(near),
        names,
        _keep: (db_a, db_b, near_c, far_c, poster_mail),
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// Records each mail of `keys` as it arrives: (Unix time of arrival, value), until `stop`.
fn record(
    mut mail: MailReceiver,
    keys: Vec<String>,
    stop: tokio::sync::watch::Receiver<bool>,
    count: Arc<AtomicUsize>,
) -> tokio::task::JoinHandle<(MailReceiver, Vec<(f64, f64)>)> {
    tokio::spawn(async move {
        let mut got = Vec::new();
        let mut stop = stop;
        loop {
            tokio::select! {
                ev = mail.recv() => match ev {
                    Some(Event::Mail(m)) if keys.iter().any(|k| m.key.as_ref() == k.as_bytes()) => {
                        got.push((unix_now(), m.dval));
                        count.fetch_add(1, Ordering::Relaxed);
                    }
                    Some(_) => {}
                    None => break,
                },
                _ = stop.changed() => break,
            }
        }
        (mail, got)
    })
}

/// Offered `rate` posts a second for `seconds` (in batches every 10 ms): what arrives.
async fn offered(p: &mut Pair, rate: f64, seconds: f64) -> serde_json::Value {
    let routes = p.names.len();
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let count = Arc::new(AtomicUsize::new(0));
    let rec = record(
        p.far.take().unwrap(),
        p.names.clone(),
        stop_rx,
        count.clone(),
    );
    let batches = (seconds * 100.0).round() as usize;
    let per_batch = rate / 100.0;
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
    let (mut posted, mut owed) = (0usize, 0.0);
    let t0 = Instant::now();
    for _ in 0..batches {
        tick.tick().await;
        owed += per_batch;
        while owed >= 1.0 {
            p.poster.notify("X", posted as f64).await.unwrap();
            posted += 1;
            owed -= 1.0;
        }
    }
    let post_seconds = t0.elapsed().as_secs_f64();
    // until 1 s passes with nothing new
    let mut last = 0;
    loop {
        tokio::time::sleep(Duration::from_secs(1)).await;
        let n = count.load(Ordering::Relaxed);
        if n == last {
            break;
        }
        last = n;
    }
    stop_tx.send(true).unwrap();
    let (far, got) = rec.await.unwrap();
    p.far = Some(far);
    let expected = posted * routes;
    serde_json::json!({
        "offered_per_second": rate * routes as f64,
        "posted": posted,
        "post_seconds": post_seconds,
        "arrived": got.len(),
        "lost_fraction": 1.0 - got.len() as f64 / expected as f64,
        "forwarded_per_second": got.len() as f64 / post_seconds,
    })
}

/// Offered loads from 500 to 256 000 forwards a second: the capacity is the most forwarded a
/// second with under 1 % lost.
async fn capacity(exe: &Path, routes: usize) -> serde_json::Value {
    let mut p = pair(exe, routes).await;
    let mut runs = Vec::new();
    let mut best: f64 = 0.0;
    let mut total = 500.0;
    while total <= 256_000.0 {
        let r = offered(&mut p, total / routes as f64, 2.0).await;
        let lost = r["lost_fraction"].as_f64().unwrap();
        if lost < 0.01 {
            best = best.max(r["forwarded_per_second"].as_f64().unwrap());
        }
        eprintln!("{routes} route(s), {total} a second offered: {r}");
        runs.push(r);
        if lost > 0.2 {
            break;
        }
        total *= 2.0;
    }
    serde_json::json!({
        "routes": routes,
        "capacity_per_second": best,
        "runs": runs,
    })
}

async fn latency(exe: &Path, count: usize) -> serde_json::Value {
    let mut p = pair(exe, 1).await;
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let n = Arc::new(AtomicUsize::new(0));
    let far = record(
        p.far.take().unwrap(),
        vec!["X_0".into()],
        stop_rx.clone(),
        n.clone(),
    );
    let near = record(p.near.take().unwrap(), vec!["X".into()], stop_rx, n);
    let mut tick = tokio::time::interval(Duration::from_millis(20));
    for _ in 0..count {
        tick.tick().await;
        p.poster
            .notify("X", Value::Double(unix_now()))
            .await
            .unwrap();
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    stop_tx.send(true).unwrap();
    // (the -1 posts that opened the routes are not timed)
    let delays = |got: Vec<(f64, f64)>| {
        let mut v: Vec<f64> = got
            .into_iter()
            .filter(|(_, sent)| *sent > 0.0)
            .map(|(t, sent)| t - sent)
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let far = delays(far.await.unwrap().1);
    let near = delays(near.await.unwrap().1);
    let ms = |v: &[f64], q| 1000.0 * percentile(v, q);
    serde_json::json!({
        "posted": count,
        "arrived": far.len(),
        "share_p50_ms": ms(&far, 0.5),
        "share_p99_ms": ms(&far, 0.99),
        "db_only_p50_ms": ms(&near, 0.5),
        "db_only_p99_ms": ms(&near, 0.99),
    })
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut exe = PathBuf::from(env!("CARGO_BIN_EXE_pShareLite"));
    let mut lat_count = 500usize;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--pshare" => exe = PathBuf::from(args.next().expect("--pshare PATH")),
            "--latency-count" => {
                lat_count = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--latency-count N")
            }
            "--bench" => {}
            other => panic!("unknown argument {other}"),
        }
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let out = rt.block_on(async {
        let one = capacity(&exe, 1).await;
        let ten = capacity(&exe, 10).await;
        let lat = latency(&exe, lat_count).await;
        serde_json::json!({
            "share_app": exe.display().to_string(),
            "capacity_one_route": one,
            "capacity_ten_routes": ten,
            "latency": lat,
        })
    });
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
}
