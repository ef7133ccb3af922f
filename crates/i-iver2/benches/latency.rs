//! The latency from a DESIRED_HEADING post to the `$OMS` that carries it on the serial line,
//! through the real iIver2 process over a real pseudo-terminal, at 5 Hz of posts. Prints JSON.
//!
//! The baseline, measured in the same run: the same posts reaching a plain MOOS subscriber
//! (the bus itself). `cargo bench -p i-iver2 --bench latency [-- --samples N]`.

use std::io::{Read, Write};
use std::os::fd::{AsRawFd, OwnedFd};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use iver2::{Compass, Osi, Parsed, Sentence};
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::server::{Server, ServerConfig};

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn osi_line() -> String {
    Osi {
        fin_motor: "P0S0".into(),
        mode_letters: "N".into(),
        next_waypoint: Some(1),
        lat_deg: 43.8253,
        lon_deg: -70.3304,
        speed_mps: 1.0,
        distance_to_next_waypoint: None,
        error_code: String::new(),
        altimeter_m: 10.0,
        park_time: None,
        magnetic_declination_deg: None,
        mission_name: "bench".into(),
        remaining_mission_time: None,
        true_heading_deg: 90.0,
        depth_m: 0.0,
        srp_active: None,
    }
    .to_line()
    .unwrap()
}

/// The front seat's end: answers each `$OSD` with `$OSI` (mode N) and a compass line, and
/// notes when each `$OMS` heading first arrives.
fn front_seat(master: OwnedFd, arrivals: Arc<Mutex<Vec<(f64, Instant)>>>) {
    let mut f = std::fs::File::from(master);
    let compass = Compass {
        heading_deg: 90.0,
        pitch_deg: 0.0,
        roll_deg: 0.0,
        temperature_c: 12.0,
        depth_m: 0.0,
    }
    .to_line()
    .unwrap();
    let answer = format!("{}{}", osi_line(), compass);
    let mut reader = iver2::LineReader::new();
    let mut buf = [0u8; 4096];
    loop {
        let n = match f.read(&mut buf) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        let now = Instant::now();
        let mut input = &buf[..n];
        let mut reply = false;
        while let Some(Ok(line)) = reader.next_line(&mut input) {
            match iver2::parse(line) {
                Ok(Parsed::Sentence(Sentence::Osd(_))) => reply = true,
                Ok(Parsed::Sentence(Sentence::Oms(o))) => {
                    arrivals.lock().unwrap().push((o.heading_deg, now));
                }
                _ => {}
            }
        }
        if reply && f.write_all(answer.as_bytes()).is_err() {
            return;
        }
    }
}

#[tokio::main]
async fn main() {
    let samples: usize = std::env::args()
        .skip_while(|a| a != "--samples")
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or(150);
    let server = Server::bind(ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        ..Default::default()
    })
    .await
    .unwrap();
    let port = server.local_addr().port();
    let _db = server.spawn();

    let dir = scratch::Scratch::new("iver2-latency");
    let pty = nix::pty::openpty(None, None).expect("openpty");
    let mut t = nix::sys::termios::tcgetattr(&pty.slave).unwrap();
    nix::sys::termios::cfmakeraw(&mut t);
    nix::sys::termios::tcsetattr(&pty.slave, nix::sys::termios::SetArg::TCSANOW, &t).unwrap();
    let slave = std::fs::read_link(format!("/proc/self/fd/{}", pty.slave.as_raw_fd())).unwrap();
    let link = dir.join("ttyIver2");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&slave, &link).unwrap();
    // the pty alone: a line written at the slave end until it is read at the master end
    let mut pty_ms = Vec::new();
    {
        let mut s_end = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&slave)
            .unwrap();
        let mut m_end = std::fs::File::from(pty.master.try_clone().unwrap());
        let mut buf = [0u8; 256];
        for _ in 0..200 {
            let t = Instant::now();
            s_end.write_all(b"$OMS,10.0,0.0,45.0,1.9,5*40\r\n").unwrap();
            let mut got = 0;
            while got < 29 {
                got += m_end.read(&mut buf[got..]).unwrap();
            }
            pty_ms.push(t.elapsed().as_secs_f64() * 1000.0);
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let mission = dir.join("latency.moos");
    std::fs::write(
        &mission,
        format!(
            "ServerHost = localhost\nServerPort = {port}\nCommunity = bench\nLatOrigin = 43.8253\nLongOrigin = -70.3304\n\
             ProcessConfig = iIver2\n{{\n  AppTick = 20\n  port = {}\n  command_rate = 5\n  command_timeout = 2\n}}\n",
            link.display()
        ),
    )
    .unwrap();
    let arrivals = Arc::new(Mutex::new(Vec::new()));
    let a = arrivals.clone();
    std::thread::spawn(move || front_seat(pty.master, a));

    let mut app = std::process::Command::new(env!("CARGO_BIN_EXE_iIver2"))
        .arg(&mission)
        .env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("start iIver2");

    let (helm, _) =
        Client::start(ClientConfig::new("bench_helm").server("127.0.0.1", port)).unwrap();
    let (sub, mut mail) =
        Client::start(ClientConfig::new("bench_sub").server("127.0.0.1", port)).unwrap();
    sub.register("DESIRED_HEADING", 0.0).await.unwrap();
    // wait for iIver2 to command at all
    let t0 = Instant::now();
    loop {
        helm.notify("DESIRED_SPEED", 1.0).await.unwrap();
        helm.notify("DESIRED_HEADING", 1.0).await.unwrap();
        tokio::time::sleep(Duration::from_millis(200)).await;
        if arrivals.lock().unwrap().iter().any(|(h, _)| *h == 1.0) {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "iIver2 never commanded"
        );
    }
    let received = Arc::new(Mutex::new(Vec::<(f64, Instant)>::new()));
    let r = received.clone();
    tokio::spawn(async move {
        while let Some(ev) = mail.recv().await {
            if let Event::Mail(m) = ev
                && let Some(moos_lite::wire::Value::Double(h)) = m.value()
            {
                r.lock().unwrap().push((h, Instant::now()));
            }
        }
    });
    let mut posts = Vec::new();
    let mut tick = tokio::time::interval(Duration::from_millis(200));
    for k in 0..samples {
        tick.tick().await;
        let h = 10.0 + (k % 600) as f64 * 0.5;
        helm.notify("DESIRED_SPEED", 1.0).await.unwrap();
        let at = Instant::now();
        helm.notify("DESIRED_HEADING", h).await.unwrap();
        posts.push((h, at));
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    let _ = app.kill();
    let _ = app.wait();
    let first = |log: &[(f64, Instant)], h: f64, after: Instant| {
        log.iter()
            .find(|(x, t)| (*x - h).abs() < 1e-9 && *t >= after)
            .map(|(_, t)| t.duration_since(after).as_secs_f64() * 1000.0)
    };
    let line = arrivals.lock().unwrap().clone();
    let bus = received.lock().unwrap().clone();
    let mut to_line: Vec<f64> = posts
        .iter()
        .filter_map(|(h, t)| first(&line, *h, *t))
        .collect();
    let mut to_bus: Vec<f64> = posts
        .iter()
        .filter_map(|(h, t)| first(&bus, *h, *t))
        .collect();
    let (n_line, n_bus) = (to_line.len(), to_bus.len());
    let (l50, l99, lmax) = (
        pct(&mut to_line, 0.5),
        pct(&mut to_line, 0.99),
        pct(&mut to_line, 1.0),
    );
    let (b50, b99) = (pct(&mut to_bus, 0.5), pct(&mut to_bus, 0.99));
    println!(
        "{}",
        serde_json::json!({
            "bench": "DESIRED_HEADING post -> $OMS on the pty (iIver2 process, 5 Hz posts, command_rate 5)",
            "samples": samples,
            "reached_the_line": n_line,
            "post_to_line_ms": {"p50": l50, "p99": l99, "max": lmax},
            "baseline_post_to_subscriber_ms": {"p50": b50, "p99": b99, "samples": n_bus},
            "baseline_pty_write_to_read_ms": {"p50": pct(&mut pty_ms, 0.5), "p99": pct(&mut pty_ms, 0.99), "samples": 200},
            "ratio_p50": l50 / b50,
            "ratio_p99": l99 / b99,
        })
    );
}
