//! Bad input closes only the connection that sent it; everyone else keeps being served
//! (where the reference DB wedges or allocates whatever a length field says, PROTOCOL.md §9).

mod server_support;

use std::time::Duration;

use moos_lite::server::{AllowList, ServerConfig, ServerHandle};
use moos_lite::wire::{Message, MsgType, Packet, banner_bytes};
use server_support::{Got, Raw, register, server};
use tokio::io::AsyncWriteExt;

const LIMIT: Duration = Duration::from_secs(3);

fn cfg() -> ServerConfig {
    ServerConfig {
        max_packet_size: 1024 * 1024,
        ..ServerConfig::default()
    }
}

fn valid_packet() -> Vec<u8> {
    let mut m = Message::notify("X", "hello", 1.0);
    m.src = "bad".into();
    Packet::new(vec![m]).to_bytes().to_vec()
}

/// Two good clients (a subscriber and a publisher) that must not notice anything.
struct Bystanders {
    sub: Raw,
    publ: Raw,
    n: f64,
}

impl Bystanders {
    async fn new(server: &ServerHandle) -> Bystanders {
        let addr = server.local_addr();
        let (mut sub, w) = Raw::join(addr, "keeper", false).await;
        assert_eq!(w.msg_type, MsgType::WELCOME);
        sub.send(&[register("GOOD", 0.0)]).await;
        sub.expect_packet().await;
        let (publ, w) = Raw::join(addr, "writer", true).await;
        assert_eq!(w.msg_type, MsgType::WELCOME);
        Bystanders { sub, publ, n: 0.0 }
    }

    /// A write from the publisher reaches the subscriber's next poll.
    async fn still_served(&mut self) {
        self.n += 1.0;
        let mut m = Message::notify("GOOD", self.n, 1.0);
        m.src = "writer".into();
        self.publ.send(&[m]).await;
        // the write is processed before the poll: wait for it through a round trip on the writer
        self.publ.send(&[server_support::timing()]).await;
        self.publ.expect_packet().await;
        let p = self.sub.poll().await;
        let vals: Vec<f64> = p.messages[1..].iter().map(|m| m.dval).collect();
        assert_eq!(vals, vec![self.n], "the bystander still gets its mail");
    }
}

async fn check_closes(bytes_after_handshake: &[u8]) {
    let server = server(cfg()).await;
    let mut others = Bystanders::new(&server).await;
    let (mut bad, w) = Raw::join(server.local_addr(), "bad", false).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    bad.try_send_bytes(bytes_after_handshake).await;
    assert!(
        bad.closed_without_reply(LIMIT).await,
        "the bad connection is closed with no reply"
    );
    others.still_served().await;
    assert_eq!(server.stats().malformed, 1);
    assert_eq!(server.stats().clients, 2);
    server.shutdown().await;
}

#[tokio::test]
async fn random_bytes_close_the_connection() {
    // a fixed-seed xorshift stream: the same bytes every run
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let bytes: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect();
    check_closes(&bytes).await;
}

#[tokio::test]
async fn negative_length_field_closes_the_connection() {
    let mut p = valid_packet();
    p[0..4].copy_from_slice(&(-5i32).to_le_bytes());
    check_closes(&p).await;
}

#[tokio::test]
async fn huge_length_field_closes_at_once_without_waiting_for_the_bytes() {
    check_closes(&i32::MAX.to_le_bytes()).await;
}

#[tokio::test]
async fn length_field_shorter_than_the_message_closes_the_connection() {
    // the frame ends inside the message: a truncated packet
    let mut p = valid_packet();
    let cut = (p.len() - 10) as i32;
    p[0..4].copy_from_slice(&cut.to_le_bytes());
    check_closes(&p).await;
}

#[tokio::test]
async fn n_msgs_larger_than_the_content_closes_the_connection() {
    let mut p = valid_packet();
    p[4..8].copy_from_slice(&2i32.to_le_bytes());
    check_closes(&p).await;
}

#[tokio::test]
async fn string_length_past_the_end_closes_the_connection() {
    // the first string (src) of the first message claims 100000 bytes, as in vector 13
    let mut p = valid_packet();
    p[9 + 10..9 + 14].copy_from_slice(&100_000i32.to_le_bytes());
    check_closes(&p).await;
}

#[tokio::test]
async fn connection_closed_inside_a_packet_only_drops_that_client() {
    let server = server(cfg()).await;
    let mut others = Bystanders::new(&server).await;
    let (mut bad, _) = Raw::join(server.local_addr(), "bad", false).await;
    let p = valid_packet();
    bad.send_bytes(&p[..p.len() / 2]).await;
    bad.stream.shutdown().await.unwrap();
    assert!(bad.closed_without_reply(LIMIT).await);
    others.still_served().await;
    // the DB forgot the client: its name can be used again
    let (_again, w) = Raw::join(server.local_addr(), "bad", false).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    server.shutdown().await;
}

#[tokio::test]
async fn garbage_banner_is_closed_without_a_reply() {
    let server = server(cfg()).await;
    let mut others = Bystanders::new(&server).await;
    let mut bad = Raw::connect(server.local_addr()).await;
    let mut garbage = [0u8; 32];
    garbage[..16].copy_from_slice(b"GET / HTTP/1.1\r\n");
    bad.send_bytes(&garbage).await;
    assert!(bad.closed_without_reply(LIMIT).await);
    // the older protocol text of vector 12 is refused too
    let mut old = Raw::connect(server.local_addr()).await;
    let mut b = [0u8; 32];
    b[..24].copy_from_slice(b"ELKS CAN'T DANCE 30/7/10");
    old.send_bytes(&b).await;
    assert!(old.closed_without_reply(LIMIT).await);
    others.still_served().await;
    assert_eq!(server.stats().handshake_failures, 2);
    server.shutdown().await;
}

#[tokio::test]
async fn missing_name_message_is_poisoned() {
    let server = server(ServerConfig {
        name_timeout: Duration::from_millis(300),
        ..cfg()
    })
    .await;
    let mut others = Bystanders::new(&server).await;
    let mut bad = Raw::connect(server.local_addr()).await;
    bad.send_bytes(&banner_bytes()).await;
    let p = bad.expect_packet().await;
    assert_eq!(p.messages[0].msg_type, MsgType::POISON);
    assert_eq!(
        p.messages[0].sval_str(),
        "Failed to read receive client's name"
    );
    assert!(bad.closed_without_reply(LIMIT).await);
    others.still_served().await;
    server.shutdown().await;
}

#[tokio::test]
async fn duplicate_name_is_poisoned_and_the_first_client_kept() {
    let server = server(cfg()).await;
    let mut others = Bystanders::new(&server).await;
    let (mut twin, w) = Raw::join(server.local_addr(), "keeper", false).await;
    assert_eq!(w.msg_type, MsgType::POISON);
    assert_eq!(
        w.sval_str(),
        "A client of this name (\"keeper\") already exists"
    );
    assert!(twin.closed_without_reply(LIMIT).await);
    others.still_served().await;
    server.shutdown().await;
}

#[tokio::test]
async fn connections_above_the_limit_are_closed() {
    let server = server(ServerConfig {
        max_clients: 3,
        ..cfg()
    })
    .await;
    let mut others = Bystanders::new(&server).await;
    let (_third, w) = Raw::join(server.local_addr(), "third", true).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    let mut fourth = Raw::connect(server.local_addr()).await;
    fourth.try_send_bytes(&banner_bytes()).await;
    assert!(fourth.closed_without_reply(LIMIT).await);
    assert_eq!(server.stats().refused, 1);
    others.still_served().await;
    server.shutdown().await;
}

#[tokio::test]
async fn one_address_may_hold_only_its_share_of_connections() {
    let server = server(ServerConfig {
        max_clients_per_address: 2,
        ..cfg()
    })
    .await;
    let addr = server.local_addr();
    let (a, w) = Raw::join(addr, "a", true).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    let (_b, w) = Raw::join(addr, "b", true).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    let mut third = Raw::connect(addr).await;
    third.try_send_bytes(&banner_bytes()).await;
    assert!(third.closed_without_reply(LIMIT).await);
    assert_eq!(server.stats().refused_per_address, 1);
    // another address is not held back by the first one's connections
    let hello = |name: &'static str| {
        let mut m = Message::new(MsgType::DATA, "asynchronous");
        m.data_type = moos_lite::wire::DataType::STRING;
        m.sval = bytes::Bytes::from_static(name.as_bytes());
        m
    };
    let mut other = Raw::connect_from(addr, "127.0.0.2".parse().unwrap()).await;
    other.send_bytes(&banner_bytes()).await;
    other.send(&[hello("elsewhere")]).await;
    assert_eq!(
        other.expect_packet().await.messages[0].msg_type,
        MsgType::WELCOME
    );
    // a connection that ends gives its place back
    drop(a);
    let deadline = tokio::time::Instant::now() + LIMIT;
    loop {
        let mut c = Raw::connect(addr).await;
        c.try_send_bytes(&banner_bytes()).await;
        c.try_send_bytes(&moos_lite::wire::encode_packet([hello("c")].iter()))
            .await;
        if let Got::Packet(p) = c.recv(Duration::from_millis(500)).await {
            assert_eq!(p.messages[0].msg_type, MsgType::WELCOME);
            break;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "the place of `a` never came back"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(server.stats().clients, 3, "b, elsewhere and c");
    server.shutdown().await;
}

#[tokio::test]
async fn silent_client_is_dropped_after_the_timeout() {
    let server = server(ServerConfig {
        client_timeout: Duration::from_millis(500),
        ..cfg()
    })
    .await;
    let (mut quiet, _) = Raw::join(server.local_addr(), "rawSilent", false).await;
    assert!(quiet.closed_without_reply(LIMIT).await);
    assert_eq!(server.stats().timed_out, 1);
    assert_eq!(server.stats().clients, 0);
    server.shutdown().await;
}

#[tokio::test]
async fn peers_outside_the_allow_list_are_closed_before_the_banner_and_counted() {
    // 127.0.0.1 (where the test connects from) is not in the list; nothing is sent to 127.0.0.2
    let server = server(ServerConfig {
        allow: AllowList::parse("127.0.0.2,::1").unwrap(),
        ..cfg()
    })
    .await;
    for _ in 0..3 {
        let mut r = Raw::connect(server.local_addr()).await;
        r.try_send_bytes(&banner_bytes()).await;
        assert!(r.closed_without_reply(LIMIT).await);
    }
    let stats = server.stats();
    assert_eq!(stats.not_allowed, 3, "{stats:?}");
    assert_eq!(stats.accepted, 0, "never handed to a session: {stats:?}");
    assert_eq!(stats.handshake_failures, 0, "{stats:?}");
    server.shutdown().await;
    let open = server_support::server(ServerConfig {
        allow: AllowList::parse("127.0.0.0/8").unwrap(),
        ..cfg()
    })
    .await;
    let (_c, w) = Raw::join(open.local_addr(), "inside", true).await;
    assert_eq!(w.msg_type, MsgType::WELCOME);
    open.shutdown().await;
}

#[tokio::test]
async fn one_name_timeout_covers_the_banner_and_the_name_together() {
    // the banner comes late (at 70 % of the timeout), the name never: the POISON is due one
    // timeout after the connection, not a timeout after the banner
    let name_timeout = Duration::from_secs(2);
    let server = server(ServerConfig {
        name_timeout,
        ..cfg()
    })
    .await;
    let t0 = std::time::Instant::now();
    let mut slow = Raw::connect(server.local_addr()).await;
    tokio::time::sleep(name_timeout.mul_f64(0.7)).await;
    slow.send_bytes(&banner_bytes()).await;
    let p = slow.expect_packet().await;
    let waited = t0.elapsed();
    assert_eq!(p.messages[0].msg_type, MsgType::POISON);
    assert!(
        waited < name_timeout.mul_f64(1.35),
        "poisoned after {waited:?}: the deadline restarted at the banner"
    );
    assert!(waited >= name_timeout, "not before the timeout: {waited:?}");
    server.shutdown().await;
}
