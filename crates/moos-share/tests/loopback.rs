//! Two communities on loopback, each with its own embedded MOOSDB and a real `pShareLite`
//! process started as pAntler starts it (`pShareLite mission.moos pShare`): a share crosses
//! keeping its source and community, hostile datagrams are counted and dropped, a dead route
//! beside a good one does not stop it, and the summaries read as the reference writes them.
//! Only 127.0.0.1 is used; every wait is bounded.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use moos_lite::client::{Client, ClientConfig, Event, MailReceiver};
use moos_lite::wire::{Message, Value};
use tokio::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_pShareLite");

mod common;
use common::{Proc, community, free_udp_port};

fn dir(name: &str) -> scratch::Scratch {
    scratch::Scratch::new(&format!("pshare-lite-{name}"))
}

fn start_share(dir: &Path, community: &str, db_port: u16, block: &str) -> Proc {
    common::start_share(Path::new(BIN), dir, community, db_port, block, false)
}

async fn client(name: &str, port: u16) -> (Client, MailReceiver) {
    Client::start(ClientConfig::new(name).server("127.0.0.1", port)).unwrap()
}

/// A client that watches `keys` (every change).
async fn watcher(name: &str, port: u16, keys: &[&str]) -> (Client, MailReceiver) {
    let (c, mail) = client(name, port).await;
    for k in keys {
        c.register(k, 0.0).await.unwrap();
    }
    (c, mail)
}

/// The first mail within `within` that `f` accepts.
async fn until(
    mail: &mut MailReceiver,
    within: Duration,
    what: &str,
    mut f: impl FnMut(&Message) -> bool,
) -> Message {
    let deadline = Instant::now() + within;
    loop {
        match tokio::time::timeout_at(deadline, mail.recv()).await {
            Ok(Some(Event::Mail(m))) if f(&m) => return m,
            Ok(Some(_)) => {}
            Ok(None) => panic!("mail closed while waiting for {what}"),
            Err(_) => panic!("no {what} within {within:?}"),
        }
    }
}

/// Posts `key = value` every 100 ms until `f` accepts a mail, within `within`: the routes
/// and the sockets of both sides come up in their own time.
async fn post_until(
    poster: &Client,
    key: &str,
    value: impl Into<Value> + Clone,
    mail: &mut MailReceiver,
    within: Duration,
    what: &str,
    mut f: impl FnMut(&Message) -> bool,
) -> Message {
    let deadline = Instant::now() + within;
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    loop {
        tokio::select! {
            _ = tick.tick() => poster.notify(key, value.clone()).await.unwrap(),
            ev = tokio::time::timeout_at(deadline, mail.recv()) => match ev {
                Ok(Some(Event::Mail(m))) if f(&m) => return m,
                Ok(Some(_)) => {}
                Ok(None) => panic!("mail closed while waiting for {what}"),
                Err(_) => panic!("no {what} within {within:?}"),
            },
        }
    }
}

fn is(m: &Message, key: &str) -> bool {
    m.key.as_ref() == key.as_bytes()
}

fn double(m: &Message) -> f64 {
    match m.value() {
        Some(Value::Double(d)) => d,
        other => panic!("{} is not a number: {other:?}", m.key_str()),
    }
}

/// The AppCast of `app` on the DB `watch` is connected to, once `f` accepts its text.
async fn appcast_until(
    watch: &Client,
    mail: &mut MailReceiver,
    app: &str,
    what: &str,
    mut f: impl FnMut(&str) -> bool,
) -> String {
    watch
        .notify(
            "APPCAST_REQ",
            format!("node=all,app={app},duration=10,key=test"),
        )
        .await
        .unwrap();
    let m = until(mail, Duration::from_secs(10), what, |m| {
        is(m, "APPCAST") && m.sval_str().contains(&format!("proc={app}")) && f(&m.sval_str())
    })
    .await;
    m.sval_str().into_owned()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shares_cross_communities_keeping_their_source_past_bad_datagrams_and_dead_routes() {
    let d = dir("cross");
    let (_db_a, port_a) = community("alpha").await;
    let (_db_b, port_b) = community("bravo").await;
    let share_port = free_udp_port();
    // The dead route comes first: every share is sent to it before the good one.
    let _a = start_share(
        &d,
        "alpha",
        port_a,
        &format!(
            "  output = src_name = NAV_X, dest_name = NAV_X_A, route = 127.0.0.1:1 & 127.0.0.1:{share_port}"
        ),
    );
    let _b = start_share(
        &d,
        "bravo",
        port_b,
        &format!("  input = route = 127.0.0.1:{share_port}\n  bind_loopback = true"),
    );

    let (sim, _sim_mail) = client("uSimAUV", port_a).await;
    let (watch_a, mut mail_a) =
        watcher("watch_a", port_a, &["PSHARE_OUTPUT_SUMMARY", "APPCAST"]).await;
    let (watch_b, mut mail_b) = watcher(
        "watch_b",
        port_b,
        &["NAV_X_A", "PSHARE_INPUT_SUMMARY", "APPCAST"],
    )
    .await;

    // A NAV_X written by uSimAUV in alpha arrives in bravo as NAV_X_A, under uSimAUV's name
    // and alpha's community.
    let m = post_until(
        &sim,
        "NAV_X",
        12.5,
        &mut mail_b,
        Duration::from_secs(15),
        "NAV_X_A in bravo",
        |m| is(m, "NAV_X_A"),
    )
    .await;
    assert_eq!(double(&m), 12.5);
    assert_eq!(m.src_str(), "uSimAUV");
    assert_eq!(m.community.as_ref(), b"alpha");

    // The summaries, as the reference writes them.
    let s = until(
        &mut mail_b,
        Duration::from_secs(5),
        "PSHARE_INPUT_SUMMARY",
        |m| is(m, "PSHARE_INPUT_SUMMARY"),
    )
    .await;
    assert_eq!(s.sval_str(), format!("127.0.0.1:{share_port}"));
    let s = until(
        &mut mail_a,
        Duration::from_secs(5),
        "PSHARE_OUTPUT_SUMMARY",
        |m| is(m, "PSHARE_OUTPUT_SUMMARY"),
    )
    .await;
    assert_eq!(
        s.sval_str(),
        format!("NAV_X->NAV_X_A:127.0.0.1:1 & NAV_X_A:127.0.0.1:{share_port}")
    );

    // Datagrams that are not one MOOS message are counted and dropped; the next good share
    // still arrives.
    let hostile = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let good = {
        let mut m = Message::notify("NAV_X_A", 1.0, 1.0);
        m.src = bytes::Bytes::from_static(b"intruder");
        let mut v = Vec::new();
        m.encode(&mut v);
        v
    };
    for d in [
        b"not a MOOS message".to_vec(),
        good[..good.len() - 3].to_vec(),
        [&good[..], b"xx"].concat(),
    ] {
        hostile.send_to(&d, ("127.0.0.1", share_port)).unwrap();
    }
    let m = post_until(
        &sim,
        "NAV_X",
        7.25,
        &mut mail_b,
        Duration::from_secs(10),
        "NAV_X_A = 7.25 in bravo",
        |m| is(m, "NAV_X_A") && m.value() == Some(Value::Double(7.25)),
    )
    .await;
    assert_eq!(m.src_str(), "uSimAUV");
    let cast = appcast_until(&watch_b, &mut mail_b, "pShare", "bravo's AppCast", |c| {
        c.contains("3 malformed")
    })
    .await;
    assert!(cast.contains("0 not allowed"), "{cast}");
    assert!(
        cast.contains(&format!("127.0.0.1:{share_port} on 127.0.0.1:{share_port}")),
        "{cast}"
    );

    // The dead route was sent to as often as the good one, and the good one kept working.
    let cast = appcast_until(&watch_a, &mut mail_a, "pShare", "alpha's AppCast", |c| {
        c.contains(&format!("127.0.0.1:{share_port}: "))
    })
    .await;
    // AppCast lines are joined by `!@`; an address's line is `  host:port: N sent, ...`.
    let sent = |addr: &str| -> u64 {
        let line = cast
            .split("!@")
            .find_map(|l| l.trim_start().strip_prefix(&format!("{addr}: ")))
            .unwrap_or_else(|| panic!("no line for {addr} in {cast}"));
        line.split(' ').next().unwrap().parse().unwrap()
    };
    let good_sent = sent(&format!("127.0.0.1:{share_port}"));
    assert!(good_sent >= 2, "{cast}");
    assert!(sent("127.0.0.1:1") + 1 >= good_sent, "{cast}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn routes_added_at_run_time_by_pshare_cmd() {
    let d = dir("cmd");
    let (_db_a, port_a) = community("alpha").await;
    let (_db_b, port_b) = community("bravo").await;
    let port = free_udp_port();
    let _a = start_share(&d, "alpha", port_a, "  bind_loopback = true");
    let _b = start_share(&d, "bravo", port_b, "  bind_loopback = true");
    let (broker, mut mail_a) = client("uFldNodeBroker", port_a).await;
    let (shore, mut mail_b) = client("uFldShoreBroker", port_b).await;
    broker.register("PSHARE_OUTPUT_SUMMARY", 0.0).await.unwrap();
    shore.register("PSHARE_INPUT_SUMMARY", 0.0).await.unwrap();
    shore.register("DEPLOY_B", 0.0).await.unwrap();
    let within = Duration::from_secs(10);

    // A summary means the app is up and subscribed to PSHARE_CMD: bravo is told to listen.
    let s = until(&mut mail_b, within, "bravo's first summary", |m| {
        is(m, "PSHARE_INPUT_SUMMARY")
    })
    .await;
    assert_eq!(s.sval_str(), "");
    shore
        .notify("PSHARE_CMD", format!("cmd=input,route=127.0.0.1:{port}"))
        .await
        .unwrap();
    until(&mut mail_b, within, "bravo's new input", |m| {
        is(m, "PSHARE_INPUT_SUMMARY") && m.sval_str() == format!("127.0.0.1:{port}")
    })
    .await;

    // alpha is told to send.
    until(&mut mail_a, within, "alpha's first summary", |m| {
        is(m, "PSHARE_OUTPUT_SUMMARY")
    })
    .await;
    broker
        .notify(
            "PSHARE_CMD",
            format!("cmd=output,src_name=DEPLOY,dest_name=DEPLOY_B,route=127.0.0.1:{port}"),
        )
        .await
        .unwrap();
    until(&mut mail_a, within, "alpha's new output", |m| {
        is(m, "PSHARE_OUTPUT_SUMMARY")
            && m.sval_str() == format!("DEPLOY->DEPLOY_B:127.0.0.1:{port}")
    })
    .await;

    let m = post_until(
        &broker,
        "DEPLOY",
        "true",
        &mut mail_b,
        within,
        "DEPLOY_B in bravo",
        |m| is(m, "DEPLOY_B"),
    )
    .await;
    assert_eq!(m.sval_str(), "true");
    assert_eq!(m.src_str(), "uFldNodeBroker");
    assert_eq!(m.community.as_ref(), b"alpha");
}

#[test]
fn example_interface_and_check() {
    let out = Command::new(BIN).arg("-e").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("ProcessConfig = pShare") && text.contains("output ="),
        "{text}"
    );
    let out = Command::new(BIN).arg("-i").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("PSHARE_INPUT_SUMMARY"));

    let d = dir("check");
    let m = d.join("check.moos");
    let write = |block: &str| {
        std::fs::write(
            &m,
            format!("ServerPort = 9000\nProcessConfig = pShare\n{{\n{block}\n}}\n"),
        )
        .unwrap()
    };
    write("  output = src_name = X, route = localhost:9301");
    let out = Command::new(BIN)
        .args([m.to_str().unwrap(), "pShare", "--check"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    write("  output = src_name = X, route = localhost:93x1");
    let out = Command::new(BIN)
        .args([m.to_str().unwrap(), "pShare", "--check"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("check.moos:4") && err.contains("93x1"),
        "{err}"
    );
    // The shorthand on the command line is read, and checked, too.
    write("");
    let out = Command::new(BIN)
        .args([m.to_str().unwrap(), "pShare", "--check", "-o=X->h:nine"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("h:nine"));
}

const NETNS_ENV: &str = "PSHARE_LITE_IN_NETNS";
const NETNS_TEST: &str = "multicast_reaches_every_listener_in_a_network_namespace";

/// Multicast needs a route for 224.0.0.0/4, which a test may only add in a network namespace
/// of its own: this test runs itself again inside one (`unshare --user --map-root-user --net`,
/// loopback up, the multicast route on `lo`). There, with the reference's settings (inputs on
/// every address, groups joined on the default interface), one share sent to `multicast_7`
/// reaches the two communities that listen on it. Where the machine forbids user namespaces the
/// test says so and why; the unicast tests cover the rest.
#[test]
fn multicast_reaches_every_listener_in_a_network_namespace() {
    if std::env::var_os(NETNS_ENV).is_some() {
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap()
            .block_on(multicast_inside_the_namespace());
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let script = "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let out = match Command::new("unshare")
        .args(["--user", "--map-root-user", "--net", "sh", "-c", script])
        .arg(&exe)
        .args([NETNS_TEST, "--exact", "--nocapture", "--test-threads=1"])
        .env(NETNS_ENV, "1")
        .output()
    {
        Ok(out) => out,
        Err(e) => {
            eprintln!(
                "multicast NOT tested: cannot run unshare ({e}); the unicast tests cover the rest"
            );
            return;
        }
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let refused = [
        "Operation not permitted",
        "Permission denied",
        "not supported",
    ];
    if !out.status.success()
        && !stdout.contains("running 1 test")
        && refused.iter().any(|r| stderr.contains(r))
    {
        eprintln!(
            "multicast NOT tested: this machine does not allow a network namespace here ({}); the unicast tests cover the rest",
            stderr.trim()
        );
        return;
    }
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "the test in the namespace failed:\n{stdout}\n{stderr}"
    );
    eprintln!("{stdout}");
}

async fn multicast_inside_the_namespace() {
    let d = dir("multicast");
    let (_db_a, port_a) = community("alpha").await;
    let (_db_b, port_b) = community("bravo").await;
    let (_db_c, port_c) = community("charlie").await;
    // multicast_7 is this base + 7: a port free here
    let base = free_udp_port() - 7;
    let common = format!("  multicast_base_port = {base}\n  multicast_address = 239.1.1.11\n");
    let _a = start_share(
        &d,
        "alpha",
        port_a,
        &format!("{common}  output = src_name = NAV_X, dest_name = NAV_X_A, route = multicast_7"),
    );
    let _b = start_share(
        &d,
        "bravo",
        port_b,
        &format!("{common}  input = route = multicast_7"),
    );
    let _c = start_share(
        &d,
        "charlie",
        port_c,
        &format!("{common}  input = route = multicast_7"),
    );
    let (sim, _sim_mail) = client("uSimAUV", port_a).await;
    let keys = ["NAV_X_A", "PSHARE_INPUT_SUMMARY"];
    let (_watch_b, mut mail_b) = watcher("watch_b", port_b, &keys).await;
    let (_watch_c, mut mail_c) = watcher("watch_c", port_c, &keys).await;
    let m = post_until(
        &sim,
        "NAV_X",
        7.25,
        &mut mail_b,
        Duration::from_secs(15),
        "NAV_X_A in bravo",
        |m| is(m, "NAV_X_A"),
    )
    .await;
    assert_eq!((double(&m), m.src_str().as_ref()), (7.25, "uSimAUV"));
    assert_eq!(m.community.as_ref(), b"alpha");
    // and charlie, listening on the same group and port, gets them too (posting goes on
    // until it has: its share may have joined the group after bravo's)
    let m = post_until(
        &sim,
        "NAV_X",
        7.25,
        &mut mail_c,
        Duration::from_secs(15),
        "NAV_X_A in charlie",
        |m| is(m, "NAV_X_A"),
    )
    .await;
    assert_eq!((double(&m), m.community.as_ref()), (7.25, &b"alpha"[..]));
    let s = until(
        &mut mail_c,
        Duration::from_secs(5),
        "PSHARE_INPUT_SUMMARY",
        |m| is(m, "PSHARE_INPUT_SUMMARY"),
    )
    .await;
    assert_eq!(s.sval_str(), format!("239.1.1.11:{}:multicast_7", base + 7));
    println!(
        "multicast: NAV_X shared on 239.1.1.11:{} reached bravo and charlie",
        base + 7
    );
}
