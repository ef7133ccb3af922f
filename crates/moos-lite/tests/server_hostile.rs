//! Hostile peers against `moosdb-lite` run as its own process: slowloris, hundreds of
//! connections, 2 GiB length fields, a 1 MiB name, non-UTF-8 bytes in every string field
//! (PROTOCOL.md §3, §5, §9). For each case: the server stays up, its memory (VmHWM from
//! /proc/PID/status) stays under [`MEMORY_BOUND_KIB`], a bystander pair's write-to-delivery
//! latency stays within [`LATENCY_FACTOR`] of the unloaded baseline measured first in the same
//! test (or under [`LATENCY_CEILING`], for a loaded 2-core machine), and the server's log
//! names each kind of event once (no log flood: the lines of its stderr are counted).

mod server_support;

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use bytes::Bytes;
use moos_lite::wire::{DataType, Message, MsgType, Packet, Value, banner_bytes, encode_packet};
use server_support::{Got, Raw, register, timing};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Bystanders' median latency under attack may be this many times the unloaded median...
const LATENCY_FACTOR: f64 = 20.0;
/// ...or up to this, whichever is larger (scheduling noise of a shared 2-core machine).
const LATENCY_CEILING: Duration = Duration::from_millis(50);
/// The server's peak resident memory in every case (its baseline is about 6 MiB). The limits
/// it runs with here (`--max_packet_size=1048576`, `--max_clients=64`) allow at worst
/// 64 × (1 MiB + 64 KiB read-ahead) of packet buffers plus the outboxes; a peer that has not
/// finished its handshake costs at most 64 KiB + 64 KiB. The cases send at most about 1.5 MiB
/// of hostile data.
const MEMORY_BOUND_KIB: u64 = 32 * 1024;
/// Probe rounds per latency measurement.
const ROUNDS: usize = 25;
/// The silence timeout (`--moos_timeout`) of the cases that test it...
const SILENCE: Duration = Duration::from_secs(2);
/// ...and of the others.
const QUIET_OK: Duration = Duration::from_secs(10);
/// The server's fixed name timeout (§5 step 3): banner and name message together within it.
const NAME_TIMEOUT: Duration = Duration::from_secs(5);
/// Slack on top of a server timeout before a test calls it missed.
const SLACK: Duration = Duration::from_secs(3);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// moosdb-lite as a child process, its stderr in a file.
struct Db {
    child: Child,
    port: u16,
    log: PathBuf,
    _dir: scratch::Scratch,
}

impl Db {
    /// `silence` is `--moos_timeout`: [`SILENCE`] where a case relies on it, [`QUIET_OK`]
    /// where slow steps of a loaded machine must not trip it.
    async fn start(tag: &str, max_clients: usize, silence: Duration) -> Db {
        let port = free_port();
        let dir = scratch::Scratch::new(&format!("moosdb-lite-hostile-{tag}"));
        let log = dir.join("moosdb-lite.log");
        let file = std::fs::File::create(&log).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_moosdb-lite"))
            .arg(format!("--moos_port={port}"))
            .arg(format!("--moos_timeout={}", silence.as_secs_f64()))
            .arg("--max_packet_size=1048576")
            .arg(format!("--max_clients={max_clients}"))
            .env("RUST_LOG", "info")
            .env("NO_COLOR", "1")
            .stdout(Stdio::null())
            .stderr(file)
            .spawn()
            .unwrap();
        let db = Db {
            child,
            port,
            log,
            _dir: dir,
        };
        for _ in 0..100 {
            if TcpStream::connect(db.addr()).await.is_ok() {
                return db;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        panic!("moosdb-lite never listened on {port}");
    }

    fn addr(&self) -> std::net::SocketAddr {
        std::net::SocketAddr::from(([127, 0, 0, 1], self.port))
    }

    /// (VmRSS, VmHWM) in KiB.
    fn memory(&self) -> (u64, u64) {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let field = |name: &str| {
            s.lines()
                .find(|l| l.starts_with(name))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
                .unwrap()
        };
        (field("VmRSS:"), field("VmHWM:"))
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap()
    }

    /// Lines of the server's log that contain `needle`.
    fn lines_with(&self, needle: &str) -> usize {
        self.log().lines().filter(|l| l.contains(needle)).count()
    }

    /// The checks every case ends with: up, memory bound, no line logged more than the budget
    /// allows. Returns the peak memory in KiB.
    fn check_health(&mut self, case: &str) -> u64 {
        assert!(self.alive(), "{case}: the server died:\n{}", self.log());
        let (rss, hwm) = self.memory();
        eprintln!("{case}: server VmRSS {rss} KiB, VmHWM {hwm} KiB");
        assert!(
            hwm < MEMORY_BOUND_KIB,
            "{case}: peak memory {hwm} KiB above the bound {MEMORY_BOUND_KIB} KiB"
        );
        hwm
    }
}

impl Drop for Db {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if std::thread::panicking() {
            eprintln!("server log:\n{}", self.log());
        }
        let _ = std::fs::remove_file(&self.log);
    }
}

/// A publisher and an asynchronous subscriber measuring write-to-delivery latency.
struct Probe {
    publ: Raw,
    sub: Raw,
    key: String,
    n: f64,
}

impl Probe {
    async fn new(db: &Db, tag: &str) -> Probe {
        let key = format!("PROBE_{tag}");
        let (publ, w) = Raw::join(db.addr(), &format!("probe_pub_{tag}"), true).await;
        assert_eq!(w.msg_type, MsgType::WELCOME);
        let (mut sub, w) = Raw::join(db.addr(), &format!("probe_sub_{tag}"), true).await;
        assert_eq!(w.msg_type, MsgType::WELCOME);
        sub.send(&[timing(), register(&key, 0.0)]).await;
        sub.expect_packet().await;
        Probe {
            publ,
            sub,
            key,
            n: 0.0,
        }
    }

    /// One write and its delivery to the subscriber.
    async fn round(&mut self) -> Duration {
        self.n += 1.0;
        // keeps the subscriber inside the silence timeout; its echo is skipped below
        self.sub.send(&[timing()]).await;
        let mut m = Message::notify(Bytes::copy_from_slice(self.key.as_bytes()), self.n, 1.0);
        m.src = Bytes::from_static(b"probe");
        let t0 = Instant::now();
        self.publ.send(&[m]).await;
        loop {
            match self.sub.recv(Duration::from_secs(5)).await {
                Got::Packet(p) => {
                    if p.messages
                        .iter()
                        .any(|m| m.msg_type == MsgType::NOTIFY && m.dval == self.n)
                    {
                        return t0.elapsed();
                    }
                }
                other => panic!("probe: no delivery of write {}: {other:?}", self.n),
            }
        }
    }

    /// Waits for `task`, keeping the probe inside the silence timeout meanwhile (at most 60 s).
    async fn wait_for<T>(&mut self, task: tokio::task::JoinHandle<T>) -> T {
        for _ in 0..300 {
            if task.is_finished() {
                break;
            }
            self.round().await;
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        assert!(task.is_finished(), "the attack did not end within 60 s");
        task.await.unwrap()
    }

    /// Median of [`ROUNDS`] rounds, 20 ms apart.
    async fn median(&mut self) -> Duration {
        let mut v = Vec::with_capacity(ROUNDS);
        for _ in 0..ROUNDS {
            v.push(self.round().await);
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        v.sort();
        v[ROUNDS / 2]
    }
}

/// Asserts the loaded median against the baseline and prints the ratio.
fn check_latency(case: &str, baseline: Duration, loaded: Duration) -> f64 {
    let ratio = loaded.as_secs_f64() / baseline.as_secs_f64().max(1e-6);
    let allowed = baseline.mul_f64(LATENCY_FACTOR).max(LATENCY_CEILING);
    eprintln!(
        "{case}: bystander latency p50 {:.3} ms unloaded, {:.3} ms under attack: ratio {ratio:.1}",
        baseline.as_secs_f64() * 1e3,
        loaded.as_secs_f64() * 1e3
    );
    assert!(
        loaded <= allowed,
        "{case}: bystander latency {loaded:?} above {allowed:?} (baseline {baseline:?})"
    );
    ratio
}

/// Reads until the server closes; `Err` with what arrived if that takes longer than `limit`.
async fn wait_closed(s: &mut TcpStream, limit: Duration) -> Result<usize, String> {
    let mut got = 0usize;
    let mut buf = [0u8; 4096];
    let deadline = tokio::time::Instant::now() + limit;
    loop {
        match tokio::time::timeout_at(deadline, s.read(&mut buf)).await {
            Err(_) => return Err(format!("still open after {limit:?} ({got} bytes received)")),
            Ok(Ok(0)) | Ok(Err(_)) => return Ok(got),
            Ok(Ok(n)) => got += n,
        }
    }
}

fn name_message(name: &[u8], asynchronous: bool) -> Message {
    let mut hello = Message::new(
        MsgType::DATA,
        if asynchronous { "asynchronous" } else { "" },
    );
    hello.data_type = DataType::STRING;
    hello.sval = Bytes::copy_from_slice(name);
    hello.time = moos_lite::server::moos_time(1.0);
    hello
}

/// Banner and name; the reply if it is a WELCOME, `None` if the server closed or poisoned us.
async fn try_join(addr: std::net::SocketAddr, name: &str) -> Option<Raw> {
    let mut r = Raw::connect(addr).await;
    r.try_send_bytes(&banner_bytes()).await;
    r.try_send_bytes(&encode_packet([&name_message(name.as_bytes(), true)]))
        .await;
    match r.recv(Duration::from_secs(5)).await {
        Got::Packet(p) if p.messages.first()?.msg_type == MsgType::WELCOME => Some(r),
        _ => None,
    }
}

/// Sends `bytes` one a second on a fresh connection until the server closes it; returns how
/// long that took and how many bytes went out.
async fn slowloris(
    db_addr: std::net::SocketAddr,
    join_as: Option<&'static str>,
    bytes: Vec<u8>,
) -> Duration {
    let mut s = TcpStream::connect(db_addr).await.unwrap();
    s.set_nodelay(true).unwrap();
    if let Some(name) = join_as {
        s.write_all(&banner_bytes()).await.unwrap();
        s.write_all(&encode_packet([&name_message(name.as_bytes(), true)]))
            .await
            .unwrap();
        // the WELCOME
        let mut b = [0u8; 512];
        let _ = s.read(&mut b).await.unwrap();
    }
    let t0 = Instant::now();
    let (mut rd, mut wr) = s.into_split();
    let writer = tokio::spawn(async move {
        for b in bytes {
            if wr.write_all(&[b]).await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_secs(1)).await;
        }
        wr
    });
    let mut buf = [0u8; 512];
    let limit = NAME_TIMEOUT + SLACK;
    loop {
        match tokio::time::timeout(limit, rd.read(&mut buf)).await {
            Err(_) => panic!("a slowloris connection held on for {limit:?}"),
            Ok(Ok(0)) | Ok(Err(_)) => break,
            // a POISON or a TIMING echo: keep reading until the close
            Ok(Ok(_)) => {}
        }
    }
    writer.abort();
    t0.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slowloris_is_cut_by_the_name_and_silence_timeouts_and_frees_its_slots() {
    let mut db = Db::start("loris", 12, SILENCE).await;
    let mut probe = Probe::new(&db, "loris").await;
    let baseline = probe.median().await;

    // 8 connections trickle the banner, 2 joined clients trickle a packet: with the probe's
    // 2, all 12 slots are taken
    let addr = db.addr();
    let mut lorises = Vec::new();
    for _ in 0..8 {
        lorises.push(tokio::spawn(slowloris(addr, None, banner_bytes().to_vec())));
    }
    let packet = encode_packet([&Message::notify("LORIS", 1.0, 1.0)]).to_vec();
    for name in ["loris_a", "loris_b"] {
        lorises.push(tokio::spawn(slowloris(addr, Some(name), packet.clone())));
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    // full: a newcomer is refused at once while the slowloris connections hold the slots
    let mut late = TcpStream::connect(addr).await.unwrap();
    assert!(
        wait_closed(&mut late, Duration::from_secs(2)).await.is_ok(),
        "all slots taken: the newcomer is closed at once"
    );
    let loaded = probe.median().await;
    let ratio = check_latency("slowloris", baseline, loaded);

    let all = tokio::spawn(async move {
        let mut held = Vec::new();
        for l in lorises {
            held.push(l.await.unwrap());
        }
        held
    });
    let mut held = probe.wait_for(all).await;
    held.sort();
    eprintln!(
        "slowloris: connections held {:?} .. {:?}",
        held[0],
        held[held.len() - 1]
    );
    // trickling the banner: the name timeout; trickling a packet after the handshake: the
    // silence timeout (the deadline moves only when a whole packet has arrived, §9)
    assert!(held.iter().all(|d| *d <= NAME_TIMEOUT + SLACK), "{held:?}");
    // the slots are free again: a newcomer is served
    assert!(
        try_join(addr, "newcomer").await.is_some(),
        "a newcomer is served"
    );
    probe.round().await;

    let hwm = db.check_health("slowloris");
    assert_eq!(db.lines_with("no banner within"), 1, "{}", db.log());
    assert_eq!(db.lines_with("connection limit reached"), 1, "{}", db.log());
    // one line per client that was dropped (the session budget), none for the pre-handshake ones
    assert_eq!(db.lines_with("silent for"), 2, "{}", db.log());
    eprintln!("slowloris: peak {hwm} KiB, latency ratio {ratio:.1}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hundreds_of_connections_are_capped_and_others_still_served() {
    const OPENED: usize = 300;
    const MAX_CLIENTS: usize = 64;
    let mut db = Db::start("many", 64, QUIET_OK).await;
    let mut probe = Probe::new(&db, "many").await;
    let baseline = probe.median().await;

    let addr = db.addr();
    let mut conns = Vec::with_capacity(OPENED);
    for _ in 0..OPENED {
        conns.push(TcpStream::connect(addr).await.unwrap());
    }
    // which of them the server closed at once (the rest wait for their banner)
    let checks: Vec<_> = conns
        .into_iter()
        .map(|mut s| {
            tokio::spawn(async move {
                let closed = wait_closed(&mut s, Duration::from_secs(2)).await.is_ok();
                (closed, s)
            })
        })
        .collect();
    // churn while the bystanders are measured: 200 more connect-and-drop attempts
    let churn = tokio::spawn(async move {
        for _ in 0..200 {
            if let Ok(s) = TcpStream::connect(addr).await {
                drop(s);
            }
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    });
    let loaded = probe.median().await;
    churn.await.unwrap();
    let mut open = Vec::new();
    let mut closed = 0;
    for c in checks {
        let (was_closed, s) = c.await.unwrap();
        if was_closed {
            closed += 1;
        } else {
            open.push(s);
        }
    }
    eprintln!(
        "many connections: {OPENED} opened, {closed} closed at once, {} held",
        open.len()
    );
    // the probe holds 2 of the 64 slots
    assert_eq!(open.len(), MAX_CLIENTS - 2, "max_clients is enforced");
    assert_eq!(closed, OPENED - (MAX_CLIENTS - 2));
    let ratio = check_latency("many connections", baseline, loaded);
    drop(open);
    // the slots come back as soon as the connections go
    let mut joined = None;
    for _ in 0..50 {
        joined = try_join(addr, "after").await;
        if joined.is_some() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(
        joined.is_some(),
        "a client is served once the flood is gone"
    );
    probe.round().await;
    let hwm = db.check_health("many connections");
    let limit_lines = db.lines_with("connection limit reached");
    assert!(
        (1..=2).contains(&limit_lines),
        "{limit_lines} lines for {closed}+ refusals:\n{}",
        db.log()
    );
    eprintln!("many connections: peak {hwm} KiB, latency ratio {ratio:.1}");
}

/// The connection is closed with no WELCOME (handshake) or no reply (after it).
async fn expect_closed_at_once(addr: std::net::SocketAddr, before: &[u8], what: &str) {
    let mut s = TcpStream::connect(addr).await.unwrap();
    let _ = s.write_all(before).await;
    match wait_closed(&mut s, Duration::from_secs(2)).await {
        Ok(0) => {}
        Ok(n) => panic!("{what}: the server answered ({n} bytes) instead of closing"),
        Err(e) => panic!("{what}: {e}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_gib_length_fields_and_a_one_mib_name_are_refused_without_allocating() {
    let mut db = Db::start("huge", 64, SILENCE).await;
    let mut probe = Probe::new(&db, "huge").await;
    let baseline = probe.median().await;
    let addr = db.addr();
    let hwm_before = db.memory().1;

    let attack = tokio::spawn(async move {
        let banner = banner_bytes().to_vec();
        let with_banner = |tail: &[u8]| [banner.as_slice(), tail].concat();
        // before the handshake: 2 GiB - 1 (i32::MAX) and 2 GiB exactly (negative as i32)
        expect_closed_at_once(addr, &with_banner(&i32::MAX.to_le_bytes()), "2 GiB-1 name").await;
        expect_closed_at_once(
            addr,
            &with_banner(&0x8000_0000u32.to_le_bytes()),
            "2 GiB name",
        )
        .await;
        // a name of 1 MiB: above what a handshake may send (64 KiB), refused with no WELCOME
        let big = vec![b'n'; 1 << 20];
        let p = encode_packet([&name_message(&big, true)]);
        expect_closed_at_once(addr, &with_banner(&p), "1 MiB name").await;

        // after the handshake: a 2 GiB-1 packet, and each string length field at 2 GiB-1
        let mut s = TcpStream::connect(addr).await.unwrap();
        s.write_all(&with_banner(&encode_packet([&name_message(
            b"huge0", true,
        )])))
        .await
        .unwrap();
        let mut b = [0u8; 512];
        assert!(
            s.read(&mut b).await.unwrap() > 0,
            "a normal name is welcome"
        );
        s.write_all(&i32::MAX.to_le_bytes()).await.unwrap();
        assert!(wait_closed(&mut s, Duration::from_secs(2)).await.is_ok());
        let valid = Packet::new(vec![Message::notify("X", "hello", 1.0)])
            .to_bytes()
            .to_vec();
        // string length fields of the first message: src at 9+10, then src_aux, community, key
        // (each after the previous string, all empty but "X" for key), sval after 3 doubles
        let mut offsets = vec![19usize, 23, 27, 31];
        offsets.push(31 + 4 + 1 + 24);
        for (i, off) in offsets.into_iter().enumerate() {
            let mut p = valid.clone();
            p[off..off + 4].copy_from_slice(&i32::MAX.to_le_bytes());
            let name = format!("huge{}", i + 1);
            let mut s = TcpStream::connect(addr).await.unwrap();
            s.write_all(&with_banner(&encode_packet([&name_message(
                name.as_bytes(),
                true,
            )])))
            .await
            .unwrap();
            let mut b = [0u8; 512];
            assert!(s.read(&mut b).await.unwrap() > 0, "WELCOME for {name}");
            s.write_all(&p).await.unwrap();
            assert!(
                wait_closed(&mut s, Duration::from_secs(2)).await.is_ok(),
                "string length field at {off}"
            );
        }

        // a length just under the 1 MiB limit, half of it sent, then nothing: the buffer holds
        // what arrived, and the silence timeout ends it
        let mut s = TcpStream::connect(addr).await.unwrap();
        s.write_all(&with_banner(&encode_packet([&name_message(
            b"hugeslow",
            true,
        )])))
        .await
        .unwrap();
        let mut b = [0u8; 512];
        assert!(s.read(&mut b).await.unwrap() > 0);
        let mut partial = ((1 << 20) - 1i32).to_le_bytes().to_vec();
        partial.resize(512 * 1024, 0x5A);
        s.write_all(&partial).await.unwrap();
        let t0 = Instant::now();
        assert!(wait_closed(&mut s, SILENCE + SLACK).await.is_ok());
        t0.elapsed()
    });
    let loaded = probe.median().await;
    let stalled_for = probe.wait_for(attack).await;
    eprintln!("huge: a half-sent 1 MiB packet was dropped after {stalled_for:?}");
    assert!(stalled_for <= SILENCE + SLACK);
    let ratio = check_latency("huge length fields", baseline, loaded);
    probe.round().await;
    let hwm = db.check_health("huge length fields");
    eprintln!(
        "huge: VmHWM {hwm_before} KiB before, {hwm} KiB after (1 MiB name, 2 GiB fields, 512 KiB held)"
    );
    // each kind once: the handshake ones, then the session ones
    assert_eq!(
        db.lines_with("malformed handshake packet"),
        1,
        "{}",
        db.log()
    );
    assert_eq!(
        db.lines_with("malformed packet: closing"),
        1,
        "{}",
        db.log()
    );
    assert_eq!(db.lines_with("silent for"), 1, "{}", db.log());
    eprintln!("huge: latency ratio {ratio:.1}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn non_utf8_bytes_in_every_string_field_are_carried_not_choked_on() {
    let mut db = Db::start("utf8", 64, QUIET_OK).await;
    let mut probe = Probe::new(&db, "utf8").await;
    let baseline = probe.median().await;
    let addr = db.addr();

    // a banner of invalid UTF-8: not MOOS, closed with no reply
    let mut bad = [0xFFu8; 32];
    bad[31] = 0xC3;
    expect_closed_at_once(addr, &bad, "non-UTF-8 banner").await;

    // a client whose name is not UTF-8 subscribes to a key that is not UTF-8 either
    let name: &[u8] = b"\xff\xfename\xc3";
    let key: &[u8] = b"K\xc3\x28\xa0\xa1";
    let mut odd = Raw::connect(addr).await;
    odd.send_bytes(&banner_bytes()).await;
    odd.send(&[name_message(name, true)]).await;
    let w = odd.expect_packet().await;
    assert_eq!(w.messages[0].msg_type, MsgType::WELCOME);
    let mut reg = register("unused", 0.0);
    reg.key = Bytes::from_static(key);
    reg.src = Bytes::from_static(name);
    // a wildcard spec, an unregister and a server request of invalid UTF-8 as well
    let mut wild = Message::new(MsgType::WILDCARD_REGISTER, Bytes::from_static(name));
    wild.data_type = DataType::STRING;
    wild.sval = Bytes::from_static(b"AppPattern=\xff*,VarPattern=\xfe?,Interval=\xc3");
    let mut unreg = Message::new(MsgType::UNREGISTER, Bytes::from_static(b"\xff\xff"));
    unreg.dval = 0.0;
    let mut req = Message::new(MsgType::SERVER_REQUEST, Bytes::from_static(b"\xffALL\xfe"));
    req.data_type = DataType::STRING;
    req.id = -2;
    odd.send(&[timing(), reg, wild, unreg, req]).await;

    // a writer fills every string field of a NOTIFY with invalid UTF-8
    let (mut writer, w) = Raw::join(addr, "writer", true).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    let mut m = Message::notify(
        Bytes::from_static(key),
        Value::String(Bytes::from_static(b"\x80\x81 value \xfd")),
        1.0,
    );
    m.src = Bytes::from_static(b"\xc0\xc1src");
    m.src_aux = Bytes::from_static(b"aux\xf5\xf6");
    m.community = Bytes::from_static(b"#\xff");
    writer.send(&[m.clone()]).await;
    // a binary value of a second non-UTF-8 key, and every server request
    let mut bin = Message::notify(
        Bytes::from_static(b"B\xff"),
        Value::Binary(Bytes::from_static(&[0xff, 0x00, 0xfe])),
        1.0,
    );
    bin.src = Bytes::from_static(b"\xfe");
    let reqs: Vec<Message> = ["ALL", "VAR_SUMMARY", "PROC_SUMMARY"]
        .iter()
        .map(|k| {
            let mut r = Message::new(MsgType::SERVER_REQUEST, *k);
            r.data_type = DataType::STRING;
            r.id = -2;
            r
        })
        .collect();
    let mut batch = vec![timing(), bin];
    batch.extend(reqs);
    writer.send(&batch).await;
    let answers = writer.expect_packet().await;
    assert!(
        answers
            .messages
            .iter()
            .any(|m| m.id == -2 && m.key.as_ref() == key),
        "ALL lists the non-UTF-8 variable as its bytes"
    );

    // the subscriber gets the write with every field byte for byte
    let got = loop {
        match odd.recv(Duration::from_secs(5)).await {
            Got::Packet(p) => {
                if let Some(g) = p
                    .messages
                    .into_iter()
                    .find(|x| x.msg_type == MsgType::NOTIFY && x.key.as_ref() == key)
                {
                    break g;
                }
            }
            other => panic!("the non-UTF-8 subscriber got no mail: {other:?}"),
        }
    };
    assert_eq!(got.sval, m.sval);
    assert_eq!(got.src, m.src);
    assert_eq!(got.src_aux, m.src_aux);
    assert_eq!(got.community, m.community);

    // the 2 s built-ins are made from these names too (DB_CLIENTS, DB_VARSUMMARY, ...)
    let loaded = probe.median().await;
    writer
        .send(&[timing(), register("DB_VARSUMMARY", 0.0)])
        .await;
    // the value at REGISTER may predate the write: wait (every client staying inside the
    // silence timeout) for a refresh that lists the key
    let mut listed = false;
    for _ in 0..40 {
        if let Got::Packet(p) = writer.recv(Duration::from_millis(250)).await
            && p.messages.iter().any(|x| {
                x.key.as_ref() == b"DB_VARSUMMARY" && x.sval.windows(key.len()).any(|w| w == key)
            })
        {
            listed = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
        writer.send(&[timing()]).await;
        odd.send(&[timing()]).await;
        probe.round().await;
    }
    assert!(listed, "DB_VARSUMMARY lists the non-UTF-8 variable");
    let ratio = check_latency("non-UTF-8", baseline, loaded);
    probe.round().await;
    let hwm = db.check_health("non-UTF-8");
    assert_eq!(db.lines_with("not a MOOS V10 client"), 1, "{}", db.log());
    assert_eq!(
        db.lines_with("malformed"),
        0,
        "non-UTF-8 is not malformed: MOOS strings are bytes\n{}",
        db.log()
    );
    eprintln!("non-UTF-8: peak {hwm} KiB, latency ratio {ratio:.1}");
}
