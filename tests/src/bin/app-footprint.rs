//! app-footprint: CPU and memory of pGuideDCF and uSimAUV running the bench mission in real
//! time (MOOSTimeWarp 1, AppTick 10 for both), read from /proc. Prints one JSON object.
//!
//! `cargo run --release -p e2e-tests --bin app-footprint -- [SECONDS]` (default 30). The
//! executables are taken from the same target folder as this one (build them first with
//! `cargo build --release --workspace --bins`).

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn ticks_per_second() -> f64 {
    100.0
}

/// (utime + stime in seconds, VmRSS kB, VmHWM kB) of a process.
fn sample(pid: u32) -> Option<(f64, u64, u64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let cpu =
        (f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / ticks_per_second();
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb = |name: &str| -> u64 {
        status
            .lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    };
    Some((cpu, kb("VmRSS:"), kb("VmHWM:")))
}

fn start(dir: &std::path::Path, exe: &str, mission: &std::path::Path) -> Child {
    Command::new(dir.join(exe))
        .arg(mission)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cannot start {exe}: {e} (build with cargo build --release --workspace --bins)")
        })
}

fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    let bin_dir: PathBuf = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let dir = e2e_tests::temp_dir("footprint");
    let port = e2e_tests::free_port();
    let mission = e2e_tests::bench_mission(&dir, port, |t| {
        let t = e2e_tests::replace_key(&t, "MOOSTimeWarp", "1");
        e2e_tests::replace_key(&t, "AppTick", "10")
    });
    let mut db = start(&bin_dir, "moosdb-lite", &mission);
    e2e_tests::wait_for_port(port, Duration::from_secs(10));
    let mut sim = start(&bin_dir, "uSimAUV", &mission);
    let mut guide = start(&bin_dir, "pGuideDCF", &mission);
    // Skip the start-up (connection, first allocations), then measure a steady window.
    std::thread::sleep(Duration::from_secs(2));
    let t0 = Instant::now();
    let s0: Vec<_> = [guide.id(), sim.id(), db.id()]
        .iter()
        .map(|&p| sample(p).expect("process alive"))
        .collect();
    std::thread::sleep(Duration::from_secs_f64(secs));
    let wall = t0.elapsed().as_secs_f64();
    let s1: Vec<_> = [guide.id(), sim.id(), db.id()]
        .iter()
        .map(|&p| sample(p).expect("process alive"))
        .collect();
    let entry = |i: usize| {
        serde_json::json!({
            "cpu_percent_of_one_core": 100.0 * (s1[i].0 - s0[i].0) / wall,
            "rss_kb": s1[i].1,
            "peak_rss_kb": s1[i].2,
        })
    };
    let out = serde_json::json!({
        "window_s": wall,
        "time_warp": 1,
        "app_tick_hz": 10,
        "cpu_clock_resolution_s": 1.0 / ticks_per_second(),
        "pGuideDCF": entry(0),
        "uSimAUV": entry(1),
        "moosdb-lite": entry(2),
    });
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
    for c in [&mut guide, &mut sim, &mut db] {
        let _ = c.kill();
        let _ = c.wait();
    }
}
