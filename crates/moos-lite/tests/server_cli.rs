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
    Db(Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap())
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
    let dir = std::env::temp_dir().join(format!("moosdb-lite-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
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
    let _ = std::fs::remove_dir_all(dir);
}

#[tokio::test]
async fn command_line_overrides_the_mission_file() {
    let port = free_port();
    let dir = std::env::temp_dir().join(format!("moosdb-lite-cli2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mission = dir.join("test.moos");
    std::fs::write(&mission, "ServerPort = 1\nCommunity = fromfile\n").unwrap();
    let _db = start(&[
        mission.to_str().unwrap(),
        &format!("--moos_port={port}"),
        "--moos_community=fromcli",
    ]);
    let w = join(port, "probe").await;
    assert_eq!(w.community.as_ref(), b"fromcli");
    let _ = std::fs::remove_dir_all(dir);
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
        "[default: 5]",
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

/// Starts moosdb-lite with stderr in a file (RUST_LOG=info) and returns it with the file path.
fn start_logged(args: &[&str], tag: &str) -> (Db, std::path::PathBuf) {
    let log = std::env::temp_dir().join(format!("moosdb-lite-{tag}-{}.log", std::process::id()));
    let file = std::fs::File::create(&log).unwrap();
    let db = Db(Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
        .args(args)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(file)
        .spawn()
        .unwrap());
    (db, log)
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
    let _ = std::fs::remove_file(log);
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
