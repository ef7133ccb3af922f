//! Our client against our server over loopback: many clients with plain, wildcard and interval
//! subscriptions, and a server restart under live clients.

use std::collections::{BTreeMap, HashMap};
use std::net::SocketAddr;
use std::time::Duration;

use moos_lite::client::{Backoff, Client, ClientConfig, Event, MailReceiver};
use moos_lite::server::{Server, ServerConfig, ServerHandle};
use moos_lite::wire::{DataType, Message};

const WAIT: Duration = Duration::from_secs(20);

async fn within<F: std::future::Future>(what: &str, f: F) -> F::Output {
    tokio::time::timeout(WAIT, f)
        .await
        .unwrap_or_else(|_| panic!("timed out waiting for {what}"))
}

async fn start_server(bind: SocketAddr) -> ServerHandle {
    // After a shutdown the port can take a moment to be free again.
    let mut tries = 0;
    loop {
        let cfg = ServerConfig {
            bind,
            ..Default::default()
        };
        match Server::bind(cfg).await {
            Ok(s) => return s.spawn(),
            Err(e) if tries < 100 && e.kind() == std::io::ErrorKind::AddrInUse => {
                tries += 1;
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            Err(e) => panic!("cannot bind {bind}: {e}"),
        }
    }
}

fn cfg(name: &str, addr: SocketAddr) -> ClientConfig {
    let mut c = ClientConfig::new(name).server(addr.ip().to_string(), addr.port());
    c.backoff = Backoff {
        initial: Duration::from_millis(20),
        max: Duration::from_millis(200),
    };
    c
}

/// One client with its mail, plus the mail read while waiting for something else.
struct Peer {
    client: Client,
    mail: MailReceiver,
    got: Vec<Message>,
    sync: f64,
}

impl Peer {
    async fn connect(name: &str, addr: SocketAddr) -> Peer {
        let (client, mail) = within("connect", Client::connect(cfg(name, addr)))
            .await
            .unwrap();
        Peer {
            client,
            mail,
            got: vec![],
            sync: 0.0,
        }
    }

    fn sync_var(&self) -> String {
        format!("SYNC_{}", self.client.name())
    }

    /// Reads mail until `stop` says so, keeping every message but our own SYNC_ ones.
    async fn read_until(&mut self, what: &str, mut stop: impl FnMut(&Message) -> bool) {
        let sync = self.sync_var();
        within(what, async {
            loop {
                match self.mail.recv().await.expect("mail stream ended") {
                    Event::Mail(m) => {
                        let done = stop(&m);
                        if m.key_str() != sync {
                            self.got.push(m);
                        }
                        if done {
                            return;
                        }
                    }
                    Event::Connected { .. } | Event::Disconnected { .. } => {}
                }
            }
        })
        .await
    }

    /// A barrier through the DB: once our own write of SYNC_<name> comes back, everything we
    /// posted before it (registrations included) has been processed.
    async fn barrier(&mut self) {
        self.sync += 1.0;
        let var = self.sync_var();
        self.client.register(&var, 0.0).await.unwrap();
        self.client.notify(&var, self.sync).await.unwrap();
        let want = self.sync;
        self.read_until("the barrier", |m| m.key_str() == var && m.dval == want)
            .await;
    }

    fn values(&self, key: &str) -> Vec<f64> {
        self.got
            .iter()
            .filter(|m| m.key_str() == key)
            .map(|m| m.dval)
            .collect()
    }

    fn keys(&self) -> BTreeMap<String, usize> {
        let mut k = BTreeMap::new();
        for m in &self.got {
            *k.entry(m.key_str().into_owned()).or_default() += 1;
        }
        k
    }
}

const WRITES: usize = 40;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn twenty_clients_with_plain_wildcard_and_interval_subscriptions() {
    let server = start_server("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.local_addr();

    // 5 publishers: pub<i> writes NAV_<i> (doubles) and TXT_<i> (strings), then DONE_<i>.
    let mut pubs = Vec::new();
    for i in 0..5 {
        pubs.push(Peer::connect(&format!("pub{i}"), addr).await);
    }
    // 20 subscribers of four kinds.
    let mut plain = Vec::new(); // NAV_<k> and DONE_<k>
    let mut wild_var = Vec::new(); // NAV_* and DONE_* from anyone
    let mut wild_app = Vec::new(); // everything first written by pub1
    let mut interval = Vec::new(); // NAV_0 at most once an hour, DONE_0
    for k in 0..5 {
        let p = Peer::connect(&format!("plain{k}"), addr).await;
        p.client.register(&format!("NAV_{k}"), 0.0).await.unwrap();
        p.client.register(&format!("DONE_{k}"), 0.0).await.unwrap();
        plain.push(p);
        let p = Peer::connect(&format!("wvar{k}"), addr).await;
        p.client.register_wildcard("NAV_*", "*", 0.0).await.unwrap();
        p.client
            .register_wildcard("DONE_*", "*", 0.0)
            .await
            .unwrap();
        wild_var.push(p);
        let p = Peer::connect(&format!("wapp{k}"), addr).await;
        p.client.register_wildcard("*", "pub1", 0.0).await.unwrap();
        wild_app.push(p);
        let p = Peer::connect(&format!("every_hour{k}"), addr).await;
        p.client.register("NAV_0", 3600.0).await.unwrap();
        p.client.register("DONE_0", 0.0).await.unwrap();
        interval.push(p);
    }
    for p in plain
        .iter_mut()
        .chain(wild_var.iter_mut())
        .chain(wild_app.iter_mut())
        .chain(interval.iter_mut())
    {
        p.barrier().await;
    }

    for (i, p) in pubs.iter().enumerate() {
        for n in 0..WRITES {
            p.client
                .notify(&format!("NAV_{i}"), n as f64)
                .await
                .unwrap();
            p.client
                .notify(&format!("TXT_{i}"), format!("text {n}"))
                .await
                .unwrap();
        }
        p.client.notify(&format!("DONE_{i}"), 1.0).await.unwrap();
    }
    let seq: Vec<f64> = (0..WRITES).map(|n| n as f64).collect();

    for (k, p) in plain.iter_mut().enumerate() {
        let done = format!("DONE_{k}");
        p.read_until("DONE", |m| m.key_str() == done).await;
        assert_eq!(
            p.values(&format!("NAV_{k}")),
            seq,
            "plain{k}: every write, in order"
        );
        let keys = p.keys();
        assert_eq!(keys.len(), 2, "plain{k} got only its variables: {keys:?}");
        let m = p
            .got
            .iter()
            .find(|m| m.key_str() == format!("NAV_{k}"))
            .unwrap();
        assert_eq!(m.src_str(), format!("pub{k}"));
        assert_eq!(m.community.as_ref(), b"#1");
    }
    for (k, p) in wild_var.iter_mut().enumerate() {
        let mut dones = 0;
        p.read_until("five DONEs", |m| {
            if m.key_str().starts_with("DONE_") {
                dones += 1;
            }
            dones == 5
        })
        .await;
        for i in 0..5 {
            assert_eq!(p.values(&format!("NAV_{i}")), seq, "wvar{k} NAV_{i}");
        }
        assert!(
            p.keys()
                .keys()
                .all(|key| key.starts_with("NAV_") || key.starts_with("DONE_")),
            "wvar{k}: {:?}",
            p.keys()
        );
    }
    for (k, p) in wild_app.iter_mut().enumerate() {
        p.read_until("DONE_1", |m| m.key_str() == "DONE_1").await;
        assert_eq!(p.values("NAV_1"), seq, "wapp{k}");
        let texts: Vec<String> = p
            .got
            .iter()
            .filter(|m| m.key_str() == "TXT_1")
            .map(|m| {
                assert_eq!(m.data_type, DataType::STRING);
                m.sval_str().into_owned()
            })
            .collect();
        assert_eq!(texts.len(), WRITES, "wapp{k} strings");
        assert_eq!(texts[3], "text 3");
        let keys: Vec<String> = p.keys().into_keys().collect();
        assert_eq!(
            keys,
            vec!["DONE_1", "NAV_1", "TXT_1"],
            "wapp{k}: only pub1's"
        );
    }
    for (k, p) in interval.iter_mut().enumerate() {
        p.read_until("DONE_0", |m| m.key_str() == "DONE_0").await;
        // 40 writes well inside one hour: the first is forwarded, the rest dropped (§7).
        assert_eq!(p.values("NAV_0"), vec![0.0], "every_hour{k}");
    }
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn server_restart_under_live_clients() {
    let server = start_server("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.local_addr();
    let mut publisher = Peer::connect("restart_pub", addr).await;
    let mut subs = Vec::new();
    for k in 0..3 {
        let p = Peer::connect(&format!("restart_sub{k}"), addr).await;
        p.client.register("LIVE", 0.0).await.unwrap();
        p.client
            .register_wildcard("WILD_*", "*", 0.0)
            .await
            .unwrap();
        subs.push(p);
    }
    for p in subs.iter_mut() {
        p.barrier().await;
    }
    publisher.client.notify("LIVE", -1.0).await.unwrap();
    for p in subs.iter_mut() {
        p.read_until("LIVE before the restart", |m| m.key_str() == "LIVE")
            .await;
    }

    // Restart the server on the same port.
    server.shutdown().await;
    let server = start_server(addr).await;

    // Every client reports the loss, reconnects and re-registers by itself.
    for p in subs.iter_mut().chain(std::iter::once(&mut publisher)) {
        let mut saw_disconnect = false;
        within("reconnect", async {
            loop {
                match p.mail.recv().await.unwrap() {
                    Event::Disconnected { .. } => saw_disconnect = true,
                    Event::Connected { .. } if saw_disconnect => return,
                    _ => {}
                }
            }
        })
        .await;
        assert!(p.client.is_connected());
        assert_eq!(p.client.stats().connections, 2);
    }
    // The barrier goes behind the re-registrations, so after it they are in force.
    for p in subs.iter_mut() {
        p.got.clear();
        p.barrier().await;
    }
    const N: usize = 200;
    for n in 0..N {
        publisher.client.notify("LIVE", n as f64).await.unwrap();
        publisher
            .client
            .notify(&format!("WILD_{}", n % 4), n as f64)
            .await
            .unwrap();
    }
    publisher.client.notify("LIVE", 1e9).await.unwrap();
    for (k, p) in subs.iter_mut().enumerate() {
        p.read_until("the end marker", |m| m.key_str() == "LIVE" && m.dval == 1e9)
            .await;
        let mut live = p.values("LIVE");
        assert_eq!(live.pop(), Some(1e9));
        let want: Vec<f64> = (0..N).map(|n| n as f64).collect();
        assert_eq!(live, want, "restart_sub{k}: none lost after the reconnect");
        let mut wild: HashMap<String, usize> = HashMap::new();
        for m in &p.got {
            if m.key_str().starts_with("WILD_") {
                *wild.entry(m.key_str().into_owned()).or_default() += 1;
            }
        }
        assert_eq!(wild.len(), 4, "restart_sub{k}: the wildcard was re-sent");
        assert_eq!(wild.values().sum::<usize>(), N);
    }
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unregister_and_wildcard_unregister_stop_the_mail() {
    let server = start_server("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.local_addr();
    let publisher = Peer::connect("unreg_pub", addr).await;
    let mut sub = Peer::connect("unreg_sub", addr).await;
    sub.client.register("A", 0.0).await.unwrap();
    sub.client.register_wildcard("B_*", "*", 0.0).await.unwrap();
    sub.client.register("END", 0.0).await.unwrap();
    sub.barrier().await;
    publisher.client.notify("A", 1.0).await.unwrap();
    publisher.client.notify("B_X", 1.0).await.unwrap();
    publisher.client.notify("END", 1.0).await.unwrap();
    sub.read_until("END 1", |m| m.key_str() == "END").await;
    assert_eq!(sub.values("A"), vec![1.0]);
    assert_eq!(sub.values("B_X"), vec![1.0]);

    sub.client.unregister("A").await.unwrap();
    sub.client.unregister_wildcard("B_*", "*").await.unwrap();
    sub.barrier().await;
    sub.got.clear();
    publisher.client.notify("A", 2.0).await.unwrap();
    publisher.client.notify("B_X", 2.0).await.unwrap();
    publisher.client.notify("END", 2.0).await.unwrap();
    sub.read_until("END 2", |m| m.key_str() == "END" && m.dval == 2.0)
        .await;
    assert_eq!(sub.keys().into_keys().collect::<Vec<_>>(), vec!["END"]);
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_taken_name_is_refused_with_a_typed_error() {
    let server = start_server("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.local_addr();
    let first = Peer::connect("twin", addr).await;
    match Client::connect(cfg("twin", addr)).await {
        Err(moos_lite::client::ClientError::Poisoned(why)) => {
            assert_eq!(why, "A client of this name (\"twin\") already exists")
        }
        other => panic!("expected Poisoned, got {other:?}"),
    }
    assert!(first.client.is_connected());
    server.shutdown().await;
}

/// A pausing reader pauses only when mail comes faster than a packet a read: at a trickle,
/// each lone packet is read as it comes, not a pause after the one before it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pausing_reader_at_a_trickle_reads_each_packet_as_it_comes() {
    let server = start_server("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.local_addr();
    let mut c = cfg("trickle", addr);
    c.read_pause = Duration::from_secs(1);
    // no clock samples (and their echoes) during the test: only the TICKs come
    c.timing_period = Duration::from_secs(3600);
    let (client, mut mail) = within("connect", Client::connect(c)).await.unwrap();
    client.register("TICK", 0.0).await.unwrap();
    let (publisher, _pmail) = within("connect", Client::connect(cfg("tick_pub", addr)))
        .await
        .unwrap();
    // the registration's answers have come, and any pause after them has ended
    tokio::time::sleep(Duration::from_millis(1500)).await;
    for i in 0..5 {
        let sent = std::time::Instant::now();
        publisher.notify("TICK", i as f64).await.unwrap();
        loop {
            match within("a TICK", mail.recv()).await {
                Some(Event::Mail(m)) if m.key_str() == "TICK" => {
                    assert_eq!(m.dval, i as f64);
                    break;
                }
                Some(_) => {}
                None => panic!("mail closed"),
            }
        }
        // a pause after the previous packet would hold this one for 0.9 s
        let waited = sent.elapsed();
        assert!(
            waited < Duration::from_millis(600),
            "TICK {i} took {waited:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    server.shutdown().await;
}

/// A client that pauses between reads (`read_pause`, as the logger does) still gets every
/// message in order, many packets per read, and with the same inbox bound.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pausing_reader_gets_everything_in_order() {
    const N: usize = 20_000;
    let server = start_server("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.local_addr();
    let mut c = cfg("gulper", addr);
    c.read_pause = Duration::from_millis(5);
    c.inbox_limit = N + 100;
    let (client, mut mail) = within("connect", Client::connect(c)).await.unwrap();
    client.register("SEQ", 0.0).await.unwrap();
    let mut p = cfg("seq_pub", addr);
    p.outbox_limit = N + 100; // the publisher's own queue must not drop what it sends at once
    let (publisher, _pmail) = within("connect", Client::connect(p)).await.unwrap();
    // the subscription is in place once the DB has answered it (with the current value: none)
    tokio::time::sleep(Duration::from_millis(200)).await;
    for i in 0..N {
        publisher.notify("SEQ", i as f64).await.unwrap();
    }
    let mut got = Vec::with_capacity(N);
    while got.len() < N {
        let what = format!("mail after {} messages", got.len());
        match within(&what, mail.recv()).await {
            Some(Event::Mail(m)) if m.key_str() == "SEQ" => got.push(m.dval),
            Some(_) => {}
            None => panic!("mail closed after {}", got.len()),
        }
    }
    assert_eq!(got, (0..N).map(|i| i as f64).collect::<Vec<_>>());
    assert_eq!(mail.dropped(), 0);
    let stats = client.stats();
    assert!(
        stats.packets_received < N as u64,
        "the DB coalesced while we paused: {stats:?}"
    );
    server.shutdown().await;
}
