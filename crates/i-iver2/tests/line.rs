//! The real iIver2 process on a real pseudo-terminal, read by an independent peer: a parser
//! written here from FRONTSEAT.md alone (not the `iver2` crate) must accept every line iIver2
//! writes, checksums included, and the front seat's answers, written here by hand, must come out
//! on the bus in MOOS units.

use std::io::{Read, Write};
use std::os::fd::{AsRawFd, OwnedFd};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use moos_lite::client::{Client, ClientConfig, Event, MailReceiver};
use moos_lite::server::{Server, ServerConfig};
use moos_lite::wire::Value;

/// The app, killed when the test ends, passed or not (a failed assertion must not leave it
/// running).
struct Killed(std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// FRONTSEAT.md, "The link": `$` + body + `*hh` + CR LF, hh the XOR of the body in upper-case hex.
fn checked_body(line: &str) -> Result<&str, String> {
    let l = line.strip_suffix("\r\n").ok_or("no CR LF at the end")?;
    let l = l.strip_prefix('$').ok_or("no leading $")?;
    let (body, hh) = l.rsplit_once('*').ok_or("no *hh")?;
    if hh.len() != 2
        || !hh
            .chars()
            .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_lowercase())
    {
        return Err(format!("checksum {hh:?} is not two upper-case hex digits"));
    }
    let want = body.bytes().fold(0u8, |a, b| a ^ b);
    if u8::from_str_radix(hh, 16).unwrap() != want {
        return Err(format!("checksum {hh} but the body gives {want:02X}"));
    }
    if !body
        .bytes()
        .all(|b| (0x20..0x7f).contains(&b) && b != b'$' && b != b'*')
    {
        return Err("a byte that is not printable ASCII in the body".into());
    }
    Ok(body)
}

/// A number with exactly `decimals` decimals (FRONTSEAT.md: "one decimal").
fn decimals(f: &str, decimals: usize) -> Result<f64, String> {
    let (_, frac) = f.split_once('.').ok_or(format!("{f:?} has no decimals"))?;
    if frac.len() != decimals {
        return Err(format!("{f:?} does not have {decimals} decimal(s)"));
    }
    f.parse().map_err(|_| format!("{f:?} is not a number"))
}

/// The backseat -> front seat table of FRONTSEAT.md.
fn check_backseat_line(line: &str) -> Result<String, String> {
    let body = checked_body(line)?;
    let f: Vec<&str> = body.split(',').collect();
    match f[0] {
        "OSD" => {
            if f.len() != 9
                || f[1..5] != ["G", "C", "S", "P"]
                || f[5..].iter().any(|x| !x.is_empty())
            {
                return Err(format!("$OSD is not $OSD,G,C,S,P,,,,: {body}"));
            }
        }
        "OMS" => {
            if f.len() != 6 {
                return Err(format!("$OMS has {} fields, not 5", f.len() - 1));
            }
            let heading = decimals(f[1], 1)?;
            if !(0.0..360.0).contains(&heading) {
                return Err(format!("heading {heading} is outside [0, 360)"));
            }
            let depth_ft = decimals(f[2], 1)?;
            let _pitch = decimals(f[3], 1)?;
            let speed_kn = decimals(f[4], 1)?;
            if depth_ft < 0.0 || speed_kn < 0.0 {
                return Err(format!("negative depth or speed: {body}"));
            }
            if f[5].parse::<u32>().is_err() {
                return Err(format!("timeout {:?} is not whole seconds", f[5]));
            }
        }
        "OMSTART" => {
            if f.len() != 7
                || f[1..5]
                    .iter()
                    .any(|x| !["0", "1"].contains(x) && x.parse::<u32>().is_err())
            {
                return Err(format!("$OMSTART fields: {body}"));
            }
            if f[5].is_empty() {
                return Err("$OMSTART with an empty mission name".into());
            }
        }
        "OMSTOP" => {
            if f.len() != 2 || f[1] != "0" {
                return Err(format!("$OMSTOP is not $OMSTOP,0: {body}"));
            }
        }
        other => return Err(format!("{other} is not a backseat sentence")),
    }
    Ok(f[0].to_string())
}

fn with_checksum(body: &str) -> String {
    format!("${body}*{:02X}\r\n", body.bytes().fold(0u8, |a, b| a ^ b))
}

/// The front seat's answer to `$OSD`, written by hand from the table: mode, lat, lon, speed
/// 2.0 kn, altimeter 40 ft, true heading 123.4, depth 10 ft; and the compass line.
fn answer(mode: &str) -> String {
    with_checksum(&format!(
        "OSI,8080808080,{mode},2,43.8253000,-70.3304000,2.00,15.3,0,40.0,0,-15.2,survey.mis,120,123.4,10.00,0"
    )) + &with_checksum("C123.5P-3.89R-2.63T20.3D10.0")
}

struct Seat {
    lines: Arc<Mutex<Vec<(Instant, String)>>>,
    mode: Arc<Mutex<String>>,
}

fn front_seat(master: OwnedFd) -> Seat {
    let lines = Arc::new(Mutex::new(Vec::new()));
    let mode = Arc::new(Mutex::new("N".to_string()));
    let (l, m) = (lines.clone(), mode.clone());
    std::thread::spawn(move || {
        let mut f = std::fs::File::from(master);
        let mut pending = Vec::new();
        let mut buf = [0u8; 4096];
        while let Ok(n) = f.read(&mut buf) {
            if n == 0 {
                return;
            }
            pending.extend_from_slice(&buf[..n]);
            while let Some(end) = pending.windows(2).position(|w| w == b"\r\n") {
                let line: Vec<u8> = pending.drain(..end + 2).collect();
                let line = String::from_utf8_lossy(&line).into_owned();
                if line.starts_with("$OSD") {
                    let a = answer(&m.lock().unwrap());
                    if f.write_all(a.as_bytes()).is_err() {
                        return;
                    }
                }
                l.lock().unwrap().push((Instant::now(), line));
            }
        }
    });
    Seat { lines, mode }
}

async fn latest(mail: &mut MailReceiver, key: &str, limit: Duration) -> Option<Value> {
    let deadline = tokio::time::Instant::now() + limit;
    let mut last = None;
    while let Ok(Some(ev)) = tokio::time::timeout_at(deadline, mail.recv()).await {
        if let Event::Mail(m) = ev
            && m.key_str() == key
        {
            last = m.value();
            break;
        }
    }
    last
}

fn num(v: Option<Value>) -> f64 {
    match v {
        Some(Value::Double(d)) => d,
        other => panic!("not a number: {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_line_iiver2_writes_is_a_sentence_of_the_spec_and_the_answers_reach_the_bus() {
    let server = Server::bind(ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        ..Default::default()
    })
    .await
    .unwrap();
    let port = server.local_addr().port();
    let _db = server.spawn();
    let dir = scratch::Scratch::new("iiver2-line");
    let pty = nix::pty::openpty(None, None).unwrap();
    let slave = std::fs::read_link(format!("/proc/self/fd/{}", pty.slave.as_raw_fd())).unwrap();
    let link = dir.join("ttyIver2");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&slave, &link).unwrap();
    let mission = dir.join("line.moos");
    std::fs::write(
        &mission,
        format!(
            "ServerPort = {port}\nCommunity = iver\nLatOrigin = 43.8253\nLongOrigin = -70.3304\n\
             ProcessConfig = iIver2\n{{\n  AppTick = 20\n  port = {}\n  command_timeout = 1.0\n}}\n",
            link.display()
        ),
    )
    .unwrap();
    let seat = front_seat(pty.master);
    let mut app = Killed(
        std::process::Command::new(env!("CARGO_BIN_EXE_iIver2"))
            .arg(&mission)
            .env("RUST_LOG", "warn")
            .spawn()
            .unwrap(),
    );
    let (helm, _) = Client::start(ClientConfig::new("helm").server("127.0.0.1", port)).unwrap();
    let (watch, mut mail) =
        Client::start(ClientConfig::new("watch").server("127.0.0.1", port)).unwrap();
    for k in [
        "NAV_X",
        "NAV_HEADING",
        "NAV_DEPTH",
        "NAV_SPEED",
        "NAV_ALTITUDE",
        "NAV_PITCH",
        "IVER_STATE",
    ] {
        watch.register(k, 0.0).await.unwrap();
    }

    // The answers, in MOOS units.
    assert!(num(latest(&mut mail, "NAV_X", Duration::from_secs(10)).await).abs() < 0.02);
    assert_eq!(
        num(latest(&mut mail, "NAV_HEADING", Duration::from_secs(2)).await),
        123.4
    );
    assert!(
        (num(latest(&mut mail, "NAV_DEPTH", Duration::from_secs(2)).await) - 3.048).abs() < 1e-9
    );
    assert!(
        (num(latest(&mut mail, "NAV_SPEED", Duration::from_secs(2)).await) - 1.028888).abs() < 1e-6
    );
    assert!(
        (num(latest(&mut mail, "NAV_ALTITUDE", Duration::from_secs(2)).await) - 12.192).abs()
            < 1e-9
    );
    assert_eq!(
        num(latest(&mut mail, "NAV_PITCH", Duration::from_secs(2)).await),
        (-3.89f64).to_radians(),
        "radians, as MOOS-IvP has them"
    );

    // Commands of every kind, a mission start and stop, and the values that must wrap.
    for (h, s, d) in [
        (359.96, 1.5, 0.0),
        (-0.04, 0.0, 2.0),
        (90.0, 2.5, 30.0),
        (180.05, 1.0, 0.5),
    ] {
        helm.notify("DESIRED_DEPTH", d).await.unwrap();
        helm.notify("DESIRED_SPEED", s).await.unwrap();
        helm.notify("DESIRED_HEADING", h).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    helm.notify("IVER_MISSION", "start,name=survey.mis")
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    helm.notify("IVER_MISSION", "stop").await.unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;

    // Manual override on the bus: nothing is commanded while it holds.
    helm.notify("MOOS_MANUAL_OVERRIDE", "true").await.unwrap();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let override_at = Instant::now();
    for _ in 0..5 {
        helm.notify("DESIRED_HEADING", 45.0).await.unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    helm.notify("MOOS_MANUAL_OVERRIDE", "false").await.unwrap();
    // ... and the front seat's manual override mode stops commands as well.
    helm.notify("DESIRED_HEADING", 46.0).await.unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    *seat.mode.lock().unwrap() = "M".into();
    tokio::time::sleep(Duration::from_millis(400)).await;
    let m_at = Instant::now();
    for _ in 0..5 {
        helm.notify("DESIRED_HEADING", 47.0).await.unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(
        latest_state(&mut mail).await.as_deref(),
        Some("front_seat_in_control")
    );
    let _ = app.0.kill();
    let _ = app.0.wait();

    let lines = seat.lines.lock().unwrap().clone();
    let mut kinds = std::collections::BTreeMap::<String, usize>::new();
    for (_, l) in &lines {
        let kind = check_backseat_line(l).unwrap_or_else(|e| panic!("{l:?}: {e}"));
        *kinds.entry(kind).or_default() += 1;
    }
    for k in ["OSD", "OMS", "OMSTART", "OMSTOP"] {
        assert!(
            kinds.get(k).copied().unwrap_or(0) > 0,
            "no ${k} in {kinds:?}"
        );
    }
    let oms: Vec<&str> = lines
        .iter()
        .map(|(_, l)| l.as_str())
        .filter(|l| l.starts_with("$OMS,"))
        .collect();
    // 359.96 -> 0.0 (not 360.0), -0.04 -> 0.0, depth 30 m = 98.4 ft, 2.5 m/s = 4.9 kn
    for want in [
        "$OMS,0.0,0.0,45.0,2.9,5*",
        "$OMS,0.0,6.6,45.0,0.0,5*",
        "$OMS,90.0,98.4,45.0,4.9,5*",
        "$OMS,180.1,1.6,45.0,1.9,5*",
    ] {
        assert!(
            oms.iter().any(|l| l.starts_with(want)),
            "{want} not in {oms:#?}"
        );
    }
    assert!(
        lines
            .iter()
            .any(|(_, l)| l.starts_with("$OMSTART,0,0,0,0,survey.mis,"))
    );
    for (what, from) in [("MOOS_MANUAL_OVERRIDE", override_at), ("mode M", m_at)] {
        let during: Vec<&String> = lines
            .iter()
            .filter(|(t, l)| {
                *t >= from && *t < from + Duration::from_millis(450) && l.starts_with("$OMS")
            })
            .map(|(_, l)| l)
            .collect();
        assert!(during.is_empty(), "$OMS under {what}: {during:?}");
    }
}

async fn latest_state(mail: &mut MailReceiver) -> Option<String> {
    let mut state = None;
    let deadline = tokio::time::Instant::now() + Duration::from_millis(300);
    while let Ok(Some(ev)) = tokio::time::timeout_at(deadline, mail.recv()).await {
        if let Event::Mail(m) = ev
            && m.key_str() == "IVER_STATE"
        {
            state = Some(m.sval_str().into_owned());
        }
    }
    state
}
