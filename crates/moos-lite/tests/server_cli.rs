//! The `moosdb-lite` binary: mission keys, command-line overrides, loopback default,
//! `--moos_bind`, the allow-list, the limits in `--help`, SIGTERM.

mod server_support;

use std::process::{Child, Command, Stdio};
use std::time::Duration;

use moos_lite::wire::MsgType;
use server_support::Raw;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

struct Db(Child);

impl Drop for Db {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start(args: &[&str]) -> Db {
    let child = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    Db(child)
}

/// Joins as soon as the binary listens.
async fn join(port: u16, name: &str) -> moos_lite::wire::Message {
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    for _ in 0..100 {
        if tokio::net::TcpStream::connect(addr).await.is_ok() {
            return Raw::join(addr, name, true).await.1;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("moosdb-lite never listened on {port}");
}

#[tokio::test]
async fn mission_file_sets_port_community_and_sigterm_stops_it() {
    let port = free_port();
    let dir = scratch::Scratch::new("moosdb-lite-cli");
    let mission = dir.join("test.moos");
    std::fs::write(
        &mission,
        format!(
            "ServerHost = localhost\nServerPort = {port}\nCommunity = auv1\nMOOSTimeWarp = 1\n"
        ),
    )
    .unwrap();
    let mut db = start(&[mission.to_str().unwrap()]);
    let w = join(port, "probe").await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    assert_eq!(w.community.as_ref(), b"auv1");
    let status = Command::new("kill")
        .args(["-TERM", &db.0.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let mut exited = None;
    for _ in 0..100 {
        if let Some(s) = db.0.try_wait().unwrap() {
            exited = Some(s);
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let s = exited.expect("moosdb-lite exits on SIGTERM");
    assert!(s.success(), "graceful exit: {s:?}");
}

#[tokio::test]
async fn command_line_overrides_the_mission_file() {
    let port = free_port();
    let dir = scratch::Scratch::new("moosdb-lite-cli2");
    let mission = dir.join("test.moos");
    std::fs::write(&mission, "ServerPort = 1\nCommunity = fromfile\n").unwrap();
    let _db = start(&[
        mission.to_str().unwrap(),
        &format!("--moos_port={port}"),
        "--moos_community=fromcli",
    ]);
    let w = join(port, "probe").await;
    assert_eq!(w.community.as_ref(), b"fromcli");
}

#[test]
fn help_says_loopback_by_default_and_shows_the_limits() {
    let out = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "--moos_port",
        "--moos_community",
        "--moos_time_warp",
        "--moos_timeout",
        "--moos_bind",
        "127.0.0.1",
        "--max_clients",
        "--max_clients_per_address",
        "--max_packet_size",
        "--outbox_limit",
        "--outbox_bytes",
        "--outbox_total_bytes",
        "--allow",
        "any address",
        // the limits' defaults
        "[default: 256]",
        "[default: 67108864]",
        "[default: 1048576]",
        "[default: 16777216]",
        "[default: 268435456]",
        "else 5]",
    ] {
        assert!(help.contains(needle), "--help lacks {needle}:\n{help}");
    }
}

#[test]
fn unreadable_mission_file_is_an_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .arg("/nonexistent/mission.moos")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("mission"));
}

/// The local addresses (hex, as /proc/net/tcp{,6} prints them) that listen on `port`.
fn listening(port: u16) -> Vec<String> {
    let mut found = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let cols: Vec<&str> = line.split_whitespace().collect();
            // local_address is ADDR:PORT in hex; state 0A is LISTEN
            if cols.len() > 3
                && cols[3] == "0A"
                && let Some((addr, p)) = cols[1].split_once(':')
                && u16::from_str_radix(p, 16).ok() == Some(port)
            {
                found.push(addr.to_string());
            }
        }
    }
    found
}

/// Waits until something listens on `port` and returns its local addresses.
async fn wait_listening(port: u16) -> Vec<String> {
    for _ in 0..100 {
        let l = listening(port);
        if !l.is_empty() {
            return l;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("moosdb-lite never listened on {port}");
}

#[tokio::test]
async fn listens_on_loopback_only_unless_moos_bind_says_otherwise() {
    // no --moos_bind: 127.0.0.1 and nothing else
    let port = free_port();
    let _db = start(&[&format!("--moos_port={port}")]);
    assert_eq!(wait_listening(port).await, vec!["0100007F".to_string()]);
    assert_eq!(join(port, "probe").await.msg_type, MsgType::WELCOME);

    // --moos_bind moves it: here to the IPv6 loopback, which the default never uses
    let port6 = free_port();
    let _db6 = start(&[&format!("--moos_port={port6}"), "--moos_bind=::1"]);
    assert_eq!(
        wait_listening(port6).await,
        vec!["00000000000000000000000001000000".to_string()]
    );
    let addr = std::net::SocketAddr::from((std::net::Ipv6Addr::LOCALHOST, port6));
    let (_peer, w) = Raw::join(addr, "probe6", true).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
}

/// A server's log file, in a folder of its own that lasts as long as this does (past the server).
struct Log {
    path: std::path::PathBuf,
    _dir: scratch::Scratch,
}

impl AsRef<std::path::Path> for Log {
    fn as_ref(&self) -> &std::path::Path {
        &self.path
    }
}

/// Starts moosdb-lite with stderr in a file (RUST_LOG=info) and returns it with the file.
fn start_logged(args: &[&str], tag: &str) -> (Db, Log) {
    let dir = scratch::Scratch::new(&format!("moosdb-lite-{tag}"));
    let log = dir.join("moosdb-lite.log");
    let file = std::fs::File::create(&log).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .args(args)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(file)
        .spawn()
        .unwrap();
    (
        Db(child),
        Log {
            path: log,
            _dir: dir,
        },
    )
}

#[tokio::test]
async fn allow_list_closes_other_addresses_before_the_banner_and_logs_once() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    // our loopback address 127.0.0.1 is in neither entry (no traffic goes to them)
    let port = free_port();
    let (_db, log) = start_logged(
        &[
            &format!("--moos_port={port}"),
            "--allow=127.0.0.2,192.0.2.0/24",
        ],
        "allow",
    );
    wait_listening(port).await;
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    const TRIES: usize = 5;
    for _ in 0..TRIES {
        let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
        // the banner may or may not be taken by the kernel before the close arrives
        let _ = s.write_all(&moos_lite::wire::banner_bytes()).await;
        let mut b = [0u8; 64];
        let n = tokio::time::timeout(Duration::from_secs(5), s.read(&mut b))
            .await
            .expect("closed at once");
        // EOF or a reset: never a byte, never a WELCOME or POISON
        assert!(matches!(n, Ok(0) | Err(_)), "refused peer got {n:?}");
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    let text = std::fs::read_to_string(&log).unwrap();
    let lines = text
        .lines()
        .filter(|l| l.contains("not in the allow-list"))
        .count();
    assert_eq!(lines, 1, "{TRIES} refusals are logged once:\n{text}");
    assert!(
        text.contains("127.0.0.2,192.0.2.0/24"),
        "the list is logged at start:\n{text}"
    );

    // a network that holds us lets us in
    let port2 = free_port();
    let _db2 = start(&[
        &format!("--moos_port={port2}"),
        "--allow=10.0.0.0/8,127.0.0.0/8",
    ]);
    assert_eq!(join(port2, "probe").await.msg_type, MsgType::WELCOME);
}

#[test]
fn a_bad_allow_entry_is_a_usage_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .arg("--allow=localhost")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not an IP address"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .arg("--allow=10.0.0.0/40")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Starts moosdb-lite with `args`, its stderr kept, and waits until it listens on `port`.
async fn start_listening(args: &[&str], port: u16) -> (Db, Log) {
    let started = start_logged(args, &format!("listening-{port}"));
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    for _ in 0..100 {
        if tokio::net::TcpStream::connect(addr).await.is_ok() {
            return started;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("moosdb-lite {args:?} never listened on {port}");
}

fn mission_with(name: &str, text: &str) -> (scratch::Scratch, std::path::PathBuf) {
    let dir = scratch::Scratch::new(&format!("moosdb-lite-{name}"));
    let mission = dir.join("mission.moos");
    std::fs::write(&mission, text).unwrap();
    (dir, mission)
}

#[tokio::test]
async fn pantlers_command_line_with_a_run_name_and_every_moosdb_flag_starts_it() {
    let port = free_port();
    let (_dir, mission) = mission_with(
        "pantler",
        &format!("ServerPort = {port}\nCommunity = alpha\n"),
    );
    let m = mission.to_str().unwrap();
    // exactly what pAntler runs for `Run = MOOSDB`: the mission file and the run name
    let (mut db, log) = start_listening(&[m, "MOOSDB"], port).await;
    let w = join(port, "probe").await;
    assert_eq!(w.community.as_ref(), b"alpha");
    drop(db);
    // ... followed by a line's ExtraProcessParams: every flag of `MOOSDB --help`
    let port2 = free_port();
    let flags = [
        format!("--moos_port={port2}"),
        "--moos_suicide_disable".into(),
        "--moos_suicide_channel=224.1.1.11".into(),
        "--moos_suicide_port=9010".into(),
        "--moos_suicide_phrase=bye".into(),
        "--moos_suicide_print".into(),
        "--moos_no_colour".into(),
        "--dns".into(),
        "--single_threaded".into(),
        "--moos_boost".into(),
        "--moos_timeout=8".into(),
        "--response=x_app:20,*_instrument:0".into(),
        "--warning_latency=100".into(),
        "--tcpnodelay".into(),
        "--audit_port=9020".into(),
        "--print_heart_beat".into(),
        "--webserver_port=9080".into(),
        "--moos_community=bravo".into(),
        "--moos_time_warp=2".into(),
    ];
    let mut args = vec![m, "MOOSDB"];
    args.extend(flags.iter().map(String::as_str));
    let log2;
    (db, log2) = start_listening(&args, port2).await;
    let w = join(port2, "probe2").await;
    assert_eq!(w.community.as_ref(), b"bravo");
    // the heart beat is printed every second
    tokio::time::sleep(Duration::from_millis(1300)).await;
    drop(db);
    let said = std::fs::read_to_string(&log).unwrap();
    let said2 = std::fs::read_to_string(&log2).unwrap();
    assert!(!said.contains("no effect"), "no flag, no note: {said}");
    for flag in [
        "--moos_suicide_disable: no effect here",
        "--moos_suicide_channel: no effect here",
        "-d/--dns: no effect here",
        "-s/--single_threaded: no effect here",
        "-b/--moos_boost: no effect here",
        "--audit_port: no effect here",
        "--webserver_port: no effect here",
        "remote-kill",
        "--response: clients matched in this order: *_instrument:0ms, x_app:20ms",
        "DB::ServerLoop ticks at",
    ] {
        assert!(said2.contains(flag), "`{flag}` in {said2}");
    }
    assert!(!said2.contains('\u{1b}'), "no colour codes: {said2}");
}

#[tokio::test]
async fn the_db_block_of_the_mission_sets_what_the_globals_do_not() {
    let port = free_port();
    let (_dir, mission) = mission_with(
        "block",
        &format!(
            "ServerPort = {port}\nProcessConfig = MOOSDB\n{{\n  Community = fromblock\n  ClientTimeout = 0.5\n  WebServerPort = 9080\n}}\n"
        ),
    );
    let (_db, log) = start_listening(
        &[mission.to_str().unwrap(), "MOOSDB", "-d", "-s", "-b"],
        port,
    )
    .await;
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    let (mut raw, w) = Raw::join(addr, "quiet", true).await;
    assert_eq!(w.community.as_ref(), b"fromblock");
    // ClientTimeout = 0.5: a silent client is dropped well before the 5 s default
    let t0 = std::time::Instant::now();
    assert!(raw.closed_without_reply(Duration::from_secs(4)).await);
    assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", t0.elapsed());
    let said = std::fs::read_to_string(&log).unwrap();
    for note in [
        "mission.moos:6: WebServerPort = 9080: no effect here",
        "-d/--dns: no effect here",
        "-s/--single_threaded: no effect here",
        "-b/--moos_boost: no effect here",
    ] {
        assert!(said.contains(note), "`{note}` in {said}");
    }
}

#[tokio::test]
async fn response_reaches_each_client_in_its_timing_reply_and_the_event_log_records_it() {
    let port = free_port();
    let (dir, _) = mission_with("events", "");
    let events = dir.join("events.txt");
    let (db, _) = start_listening(
        &[
            &format!("--moos_port={port}"),
            "--response=x_app:20,*_instrument:250",
            &format!("--event_log={}", events.display()),
        ],
        port,
    )
    .await;
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    for (name, want) in [("x_app", 0.020), ("gps_instrument", 0.250), ("other", 0.0)] {
        let (mut raw, _) = Raw::join(addr, name, true).await;
        raw.send(&[
            server_support::timing(),
            server_support::register("NAV_X", 0.0),
        ])
        .await;
        let p = raw.expect_packet().await;
        assert_eq!(p.messages[0].msg_type, MsgType::TIMING);
        assert_eq!(p.messages[0].dval2, want, "{name}");
    }
    tokio::time::sleep(Duration::from_millis(700)).await;
    let log = std::fs::read_to_string(&events).unwrap();
    drop(db);
    let lines: Vec<Vec<&str>> = log
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    // `HH:MM:SS D/M/YYYY EVENT client details`
    assert_eq!(
        &lines[0][2..],
        ["DBSTART", "MOOSDB", &format!("Port={port}")]
    );
    assert!(
        lines
            .iter()
            .any(|l| l[2..] == ["CONNECT", "x_app", "client", "connects"])
    );
    assert!(lines.iter().any(|l| l[2..] == ["CREATE", "x_app", "NAV_X"]));
    assert!(
        lines
            .iter()
            .any(|l| l[2..] == ["REGISTER", "gps_instrument", "NAV_X@0.0"])
    );
}

#[test]
fn print_version_exits_and_a_bad_response_list_is_exit_code_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .arg("--moos_print_version")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("moosdb-lite"));
    let out = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .args(["--response=x_app:soon", "--moos_port=1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("`x_app:soon`"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
