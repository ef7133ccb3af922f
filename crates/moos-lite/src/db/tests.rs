//! The DB rules as plain data: packets in, packets out (PROTOCOL.md §6–§9).

use bytes::Bytes;

use super::*;
use crate::wire::{DataType, Message, MsgType};

const T0: f64 = 1_000_000.0;

fn b(s: &str) -> Bytes {
    Bytes::copy_from_slice(s.as_bytes())
}

fn db() -> Db {
    Db::new("#1", T0)
}

fn msg(t: MsgType, key: &str, src: &str) -> Message {
    let mut m = Message::new(t, b(key));
    m.src = b(src);
    m
}

fn reg(key: &str, src: &str, interval: f64) -> Message {
    let mut m = msg(MsgType::REGISTER, key, src);
    m.dval = interval;
    m
}

fn note(key: &str, src: &str, v: impl Into<Value>, id: i32) -> Message {
    let mut m = Message::notify(b(key), v, T0);
    m.src = b(src);
    m.id = id;
    m
}

fn timing(t: f64) -> Message {
    let mut m = Message::new(MsgType::TIMING, b("_async_timing"));
    m.time = t;
    m.dval = 0.0;
    m
}

fn wild(t: MsgType, spec: &str, src: &str) -> Message {
    let mut m = msg(t, src, src);
    m.data_type = DataType::STRING;
    m.sval = b(spec);
    m
}

/// Sends one packet and returns what the sender and everyone else must be sent now.
fn send(db: &mut Db, who: &str, msgs: Vec<Message>, now: f64) -> Vec<Bytes> {
    let mut wake = Vec::new();
    db.on_packet(who.as_bytes(), msgs, now, &mut wake);
    wake
}

/// What `who`'s writer takes and writes at once, read back as messages.
fn out(db: &mut Db, who: &str) -> Vec<Vec<Message>> {
    let mut v = Vec::new();
    let handed = db.take_outgoing(who.as_bytes(), &mut v).expect("connected");
    db.mail_written(who.as_bytes(), handed);
    v.iter()
        .map(|p: &Vec<Mail>| p.iter().map(Mail::to_message).collect())
        .collect()
}

fn keys(p: &[Message]) -> Vec<String> {
    p.iter().map(|m| m.key_str().into_owned()).collect()
}

fn connected(names: &[(&str, bool)]) -> Db {
    let mut d = db();
    for (n, a) in names {
        d.connect(b(n), *a, T0).unwrap();
    }
    d
}

#[test]
fn sync_reply_is_null_first_with_the_db_clock() {
    let mut d = connected(&[("alice", false)]);
    let wake = send(
        &mut d,
        "alice",
        vec![msg(MsgType::NULL, "", "alice")],
        T0 + 0.5,
    );
    assert_eq!(wake, vec![b("alice")]);
    let o = out(&mut d, "alice");
    assert_eq!(o.len(), 1);
    assert_eq!(o[0].len(), 1);
    assert_eq!(o[0][0].msg_type, MsgType::NULL);
    assert_eq!(o[0][0].dval, T0 + 0.5);
    assert_eq!(o[0][0].time, -1.0);
}

#[test]
fn async_timing_is_echoed_with_db_clock_and_consolidation_period() {
    let mut d = connected(&[("bob", true)]);
    send(&mut d, "bob", vec![timing(T0 + 0.3)], T0 + 0.4);
    let o = out(&mut d, "bob");
    assert_eq!(o.len(), 1);
    let t = &o[0][0];
    assert_eq!(t.msg_type, MsgType::TIMING);
    assert_eq!(t.time, T0 + 0.3, "client time kept");
    assert_eq!(t.dval, T0 + 0.4);
    assert_eq!(t.dval2, 0.0);
}

#[test]
fn each_client_gets_its_response_period_in_the_timing_reply() {
    let mut d = db();
    d.set_response(crate::db::ResponseList::parse("x_app:20,*_instrument:250").unwrap());
    for n in ["x_app", "gps_instrument", "other"] {
        d.connect(b(n), true, T0).unwrap();
    }
    for (n, want) in [("x_app", 0.020), ("gps_instrument", 0.250), ("other", 0.0)] {
        send(&mut d, n, vec![timing(T0 + 0.1)], T0 + 0.2);
        let o = out(&mut d, n);
        assert_eq!(o[0][0].msg_type, MsgType::TIMING);
        assert_eq!(o[0][0].dval2, want, "{n}");
    }
}

#[test]
fn async_packet_without_timing_or_mail_gets_nothing() {
    let mut d = connected(&[("bob", true)]);
    let wake = send(&mut d, "bob", vec![note("X", "bob", 1.0, 0)], T0 + 0.1);
    assert!(wake.is_empty());
    assert!(out(&mut d, "bob").is_empty());
}

#[test]
fn mail_is_held_for_sync_and_pushed_to_async_after_a_notify() {
    let mut d = connected(&[("sub", false), ("asub", true), ("pub", true)]);
    send(&mut d, "sub", vec![reg("X", "sub", 0.0)], T0);
    send(&mut d, "asub", vec![timing(T0), reg("X", "asub", 0.0)], T0);
    out(&mut d, "sub");
    out(&mut d, "asub");
    let wake = send(&mut d, "pub", vec![note("X", "pub", 7.0, 0)], T0 + 1.0);
    assert_eq!(wake, vec![b("asub")], "only the async subscriber is pushed");
    let o = out(&mut d, "asub");
    assert_eq!(o.len(), 1);
    assert_eq!(o[0].len(), 1, "push has no NULL/TIMING prefix");
    let m = &o[0][0];
    assert_eq!((m.msg_type, m.dval, m.id), (MsgType::NOTIFY, 7.0, 0));
    assert_eq!(m.src, b("pub"), "original src kept");
    assert_eq!(m.community, b("#1"), "community filled in");
    // the sync client gets it behind the NULL of its next poll
    assert!(out(&mut d, "sub").is_empty());
    send(&mut d, "sub", vec![msg(MsgType::NULL, "", "sub")], T0 + 1.2);
    let o = out(&mut d, "sub");
    assert_eq!(keys(&o[0]), vec!["", "X"]);
}

#[test]
fn type_is_fixed_by_the_first_write() {
    let mut d = connected(&[("tsub", false), ("tpub", true)]);
    send(&mut d, "tsub", vec![reg("T", "tsub", 0.0)], T0);
    out(&mut d, "tsub");
    assert_eq!(d.var(b"T").unwrap().data_type, DataType::NOT_SET);
    send(&mut d, "tpub", vec![note("T", "tpub", 1.0, 0)], T0 + 0.1);
    send(&mut d, "tpub", vec![note("T", "tpub", "oops", 1)], T0 + 0.2);
    assert_eq!(d.stats().type_mismatches, 1);
    let v = d.var(b"T").unwrap();
    assert_eq!(
        (v.data_type, v.dval, v.written_to),
        (DataType::DOUBLE, 1.0, 1)
    );
    send(
        &mut d,
        "tsub",
        vec![msg(MsgType::NULL, "", "tsub")],
        T0 + 0.3,
    );
    let o = out(&mut d, "tsub");
    assert_eq!(o[0].len(), 2);
    assert_eq!(o[0][1].dval, 1.0);
}

#[test]
fn writer_gets_its_own_copy_when_subscribed() {
    let mut d = connected(&[("pinger", true)]);
    send(
        &mut d,
        "pinger",
        vec![timing(T0), reg("__ping", "pinger", 0.0)],
        T0,
    );
    out(&mut d, "pinger");
    let ping = note(
        "__ping",
        "pinger",
        Value::Binary(Bytes::from(vec![0u8; 1024])),
        2,
    );
    let wake = send(&mut d, "pinger", vec![ping], T0 + 0.8);
    assert_eq!(wake, vec![b("pinger")]);
    let o = out(&mut d, "pinger");
    assert_eq!(o.len(), 1, "one packet: the reply holding its own copy");
    assert_eq!(o[0][0].data_type, DataType::BINARY);
    assert_eq!(o[0][0].id, 2);
    assert_eq!(o[0][0].sval.len(), 1024);
}

#[test]
fn register_queues_the_current_value_with_id_minus_one() {
    let mut d = connected(&[("w", true), ("r", false)]);
    let mut m = note("S", "w", "hello", 5);
    m.src_aux = b("aux");
    m.time = T0 + 0.25;
    send(&mut d, "w", vec![m], T0 + 0.3);
    send(&mut d, "r", vec![reg("S", "r", 0.0)], T0 + 0.4);
    let o = out(&mut d, "r");
    assert_eq!(keys(&o[0]), vec!["", "S"]);
    let m = &o[0][1];
    assert_eq!(m.id, -1);
    assert_eq!(m.time, T0 + 0.25);
    assert_eq!((m.src.clone(), m.src_aux.clone()), (b("w"), b("aux")));
    assert_eq!(m.sval, b("hello"));
    assert_eq!(m.dval, -1.0);
}

#[test]
fn register_of_a_never_written_variable_sends_nothing() {
    let mut d = connected(&[("r", false)]);
    send(
        &mut d,
        "r",
        vec![reg("DB_CLIENTS", "r", 0.0), reg("NEW", "r", 0.0)],
        T0,
    );
    assert_eq!(out(&mut d, "r")[0].len(), 1, "placeholders are not written");
}

#[test]
fn interval_drops_writes_in_between() {
    let mut d = connected(&[("slow", false), ("fast", true)]);
    send(&mut d, "slow", vec![reg("FAST", "slow", 1.0)], T0);
    for i in 0..30 {
        let now = T0 + 1.0 + i as f64 * 0.1;
        send(&mut d, "fast", vec![note("FAST", "fast", i as f64, i)], now);
    }
    send(
        &mut d,
        "slow",
        vec![msg(MsgType::NULL, "", "slow")],
        T0 + 5.0,
    );
    let o = out(&mut d, "slow");
    let got: Vec<f64> = o.last().unwrap()[1..].iter().map(|m| m.dval).collect();
    // 0 at 1.0 s; the next at >= 2.0 s is write 10, then 20 (float steps may push it one later)
    assert_eq!(got.len(), 3, "{got:?}");
    assert_eq!(got[0], 0.0);
    assert!(got[1] == 10.0 || got[1] == 11.0, "{got:?}");
    assert!(got[2] - got[1] >= 10.0, "{got:?}");
}

#[test]
fn unregister_stops_mail() {
    let mut d = connected(&[("u", false), ("p", true)]);
    send(&mut d, "u", vec![reg("X", "u", 0.0)], T0);
    send(&mut d, "p", vec![note("X", "p", 1.0, 0)], T0 + 0.1);
    send(
        &mut d,
        "u",
        vec![msg(MsgType::UNREGISTER, "X", "u")],
        T0 + 0.2,
    );
    out(&mut d, "u");
    send(&mut d, "p", vec![note("X", "p", 2.0, 1)], T0 + 0.3);
    send(&mut d, "u", vec![msg(MsgType::NULL, "", "u")], T0 + 0.4);
    assert_eq!(out(&mut d, "u")[0].len(), 1);
}

#[test]
fn wildcard_matches_name_and_first_writer_and_unregister_keeps_the_filter() {
    let mut d = connected(&[("w", false), ("gps", true), ("imu", true)]);
    send(&mut d, "gps", vec![note("NAV_OLD", "gps", 0.5, 0)], T0);
    let spec = "AppPattern=gps,VarPattern=NAV_*,Interval=0";
    send(
        &mut d,
        "w",
        vec![
            reg("DUMMY", "w", 0.0),
            wild(MsgType::WILDCARD_REGISTER, spec, "w"),
        ],
        T0,
    );
    let o = out(&mut d, "w");
    assert_eq!(
        keys(&o[0]),
        vec!["", "NAV_OLD"],
        "existing match registered at once"
    );
    send(&mut d, "gps", vec![note("NAV_X", "gps", 1.0, 1)], T0 + 0.1);
    send(
        &mut d,
        "imu",
        vec![note("NAV_Y", "imu", 2.0, 0), note("OTHER", "gps", 3.0, 2)],
        T0 + 0.1,
    );
    // once subscribed via the first writer, later writes from anyone arrive
    send(&mut d, "imu", vec![note("NAV_X", "imu", 4.0, 1)], T0 + 0.2);
    send(&mut d, "w", vec![msg(MsgType::NULL, "", "w")], T0 + 0.3);
    let o = out(&mut d, "w");
    let got: Vec<(String, f64)> = o[0][1..]
        .iter()
        .map(|m| (m.key_str().into(), m.dval))
        .collect();
    assert_eq!(got, vec![("NAV_X".into(), 1.0), ("NAV_X".into(), 4.0)]);

    send(
        &mut d,
        "w",
        vec![wild(MsgType::WILDCARD_UNREGISTER, spec, "w")],
        T0 + 0.4,
    );
    out(&mut d, "w");
    // NAV_X's last writer is imu now: it no longer matches, so that subscription stays
    send(
        &mut d,
        "gps",
        vec![note("NAV_OLD", "gps", 5.0, 3), note("NAV_X", "gps", 6.0, 4)],
        T0 + 0.5,
    );
    // the kept filter still catches a variable first written later
    send(
        &mut d,
        "gps",
        vec![note("NAV_NEW", "gps", 7.0, 5)],
        T0 + 0.6,
    );
    send(&mut d, "w", vec![msg(MsgType::NULL, "", "w")], T0 + 0.7);
    let o = out(&mut d, "w");
    let got: Vec<(String, f64)> = o[0][1..]
        .iter()
        .map(|m| (m.key_str().into(), m.dval))
        .collect();
    assert_eq!(got, vec![("NAV_X".into(), 6.0), ("NAV_NEW".into(), 7.0)]);
}

#[test]
fn server_requests_all_var_summary_proc_summary() {
    let mut d = connected(&[("asker", false)]);
    send(
        &mut d,
        "asker",
        vec![note("A", "asker", 1.0, 0), note("B", "asker", "txt", 1)],
        T0 + 0.3,
    );
    out(&mut d, "asker");
    let mut q = msg(MsgType::SERVER_REQUEST, "VAR_SUMMARY", "asker");
    q.id = -2;
    send(&mut d, "asker", vec![q.clone()], T0 + 0.5);
    let o = out(&mut d, "asker");
    let r = &o[0][1];
    assert_eq!(
        (r.id, r.data_type, r.src.clone()),
        (-2, DataType::STRING, b("MOOSDB_#1"))
    );
    assert_eq!(
        r.sval_str(),
        "A,B,DB_CLIENTS,DB_EVENT,DB_QOS,DB_RWSUMMARY,DB_TIME,DB_UPTIME,DB_VARSUMMARY"
    );
    q.key = b("ALL");
    send(&mut d, "asker", vec![q.clone()], T0 + 0.6);
    let o = out(&mut d, "asker");
    assert_eq!(
        keys(&o[0])[1..].first().unwrap(),
        "DB_VARSUMMARY",
        "reverse name order"
    );
    assert_eq!(keys(&o[0]).last().unwrap(), "A");
    let a = o[0].last().unwrap();
    assert_eq!((a.id, a.dval, a.dval2), (-2, 1.0, 0.0));
    assert!(
        (a.time - 0.3).abs() < 1e-6,
        "time since DB start: {}",
        a.time
    );
    q.key = b("PROC_SUMMARY");
    send(&mut d, "asker", vec![q], T0 + 0.7);
    let o = out(&mut d, "asker");
    assert_eq!(o[0][1].sval_str(), "asker:SUBSCRIBED=,PUBLISHED=,A,B");
}

#[test]
fn later_request_replies_come_first_and_held_mail_before_them() {
    let mut d = connected(&[("a", false), ("p", true)]);
    send(&mut d, "a", vec![reg("X", "a", 0.0)], T0);
    out(&mut d, "a");
    send(&mut d, "p", vec![note("X", "p", 1.0, 0)], T0 + 0.1);
    let mut q1 = msg(MsgType::SERVER_REQUEST, "VAR_SUMMARY", "a");
    q1.id = -2;
    let mut q2 = q1.clone();
    q2.key = b("PROC_SUMMARY");
    send(&mut d, "a", vec![q1, q2], T0 + 0.2);
    let o = out(&mut d, "a");
    // one PROC_SUMMARY per client
    assert_eq!(
        keys(&o[0]),
        vec!["", "X", "PROC_SUMMARY", "PROC_SUMMARY", "VAR_SUMMARY"]
    );
}

#[test]
fn db_clear_resets_variables_and_mail() {
    let mut d = connected(&[("a", false), ("p", true)]);
    send(&mut d, "a", vec![reg("X", "a", 0.0)], T0);
    out(&mut d, "a");
    send(&mut d, "p", vec![note("X", "p", 1.0, 0)], T0 + 0.1);
    assert_eq!(d.mailbox_len(b"a"), 1);
    let mut q = msg(MsgType::SERVER_REQUEST, "DB_CLEAR", "p");
    q.id = -2;
    send(&mut d, "p", vec![q], T0 + 0.2);
    assert_eq!(d.mailbox_len(b"a"), 0);
    assert_eq!(d.var(b"X").unwrap().written_to, 0);
    assert_eq!(d.start_time(), T0 + 0.2);
}

#[test]
fn builtins_refresh_after_two_seconds_in_order() {
    let mut d = connected(&[("peer", true), ("watch", false)]);
    let all = [
        "DB_CLIENTS",
        "DB_TIME",
        "DB_UPTIME",
        "DB_VARSUMMARY",
        "DB_RWSUMMARY",
        "DB_QOS",
        "DB_EVENT",
    ];
    let regs = all.iter().map(|k| reg(k, "watch", 0.0)).collect();
    send(
        &mut d,
        "peer",
        vec![timing(T0 + 0.1), note("PEER_VAL", "peer", 1.0, 0)],
        T0 + 0.1,
    );
    send(&mut d, "watch", regs, T0 + 1.9);
    let o = out(&mut d, "watch");
    assert_eq!(
        keys(&o[0]),
        vec!["", "DB_EVENT"],
        "only DB_EVENT was written"
    );
    assert_eq!(o[0][1].sval_str(), "connected=watch");
    send(
        &mut d,
        "watch",
        vec![msg(MsgType::NULL, "", "watch")],
        T0 + 2.1,
    );
    let o = out(&mut d, "watch");
    assert_eq!(
        keys(&o[0]),
        vec![
            "",
            "DB_TIME",
            "DB_UPTIME",
            "DB_CLIENTS",
            "DB_VARSUMMARY",
            "DB_QOS",
            "DB_RWSUMMARY"
        ]
    );
    for m in &o[0][1..] {
        assert_eq!(m.src, b("MOOSDB_#1"));
        assert_eq!(m.community, b("#1"));
        assert_eq!(m.id, -1);
    }
    assert_eq!(o[0][2].dval, 2.1_f64 + T0 - T0);
    assert_eq!(o[0][3].sval_str(), "watch,peer,");
    assert_eq!(
        o[0][6].sval_str(),
        "watch=DB_CLIENTS:DB_EVENT:DB_QOS:DB_RWSUMMARY:DB_TIME:DB_UPTIME:DB_VARSUMMARY&,peer=&PEER_VAL"
    );
    let qos = o[0][5].sval_str().into_owned();
    assert!(qos.starts_with("peer=0:"), "{qos}");
    assert!(qos.ends_with(",watch=0:0:1e+09:0,"), "{qos}");
    let summary = o[0][4].sval_str().into_owned();
    let lines: Vec<&str> = summary.lines().collect();
    assert_eq!(lines.len(), 8);
    assert!(lines[0].starts_with("DB_CLIENTS           "));
    assert_eq!(&lines[0][42..62], "MOOSDB_#1           ");
    assert!(lines[0].ends_with(" 0.0 Hz S  watch,peer,"), "{}", lines[0]);
    assert_eq!(&lines[2][42..51], "MOOSDB#1 ", "placeholder writer");
    assert!(lines[7].starts_with("PEER_VAL"));
    assert!(
        lines[7].ends_with("peer                 0.0 Hz D  1.0"),
        "{}",
        lines[7]
    );
    // nothing more until another 2 s have passed
    send(
        &mut d,
        "watch",
        vec![msg(MsgType::NULL, "", "watch")],
        T0 + 4.0,
    );
    assert_eq!(out(&mut d, "watch")[0].len(), 1);
    send(
        &mut d,
        "watch",
        vec![msg(MsgType::NULL, "", "watch")],
        T0 + 4.2,
    );
    assert_eq!(out(&mut d, "watch")[0].len(), 7);
}

#[test]
fn db_event_on_connect_and_disconnect_and_unique_names() {
    let mut d = connected(&[("watcher", false)]);
    send(&mut d, "watcher", vec![reg("DB_EVENT", "watcher", 0.0)], T0);
    out(&mut d, "watcher");
    d.connect(b("victim"), true, T0 + 0.1).unwrap();
    assert_eq!(
        d.connect(b("victim"), false, T0 + 0.2)
            .unwrap_err()
            .to_string(),
        "A client of this name (\"victim\") already exists"
    );
    assert!(d.disconnect(b"victim", T0 + 0.3));
    assert!(!d.disconnect(b"victim", T0 + 0.3));
    send(
        &mut d,
        "watcher",
        vec![msg(MsgType::NULL, "", "watcher")],
        T0 + 0.4,
    );
    let o = out(&mut d, "watcher");
    let ev: Vec<String> = o[0][1..]
        .iter()
        .map(|m| m.sval_str().into_owned())
        .collect();
    assert_eq!(ev, vec!["connected=victim", "disconnected=victim"]);
    assert_eq!(o[0][1].src, b("MOOSDB_#1"));
}

#[test]
fn disconnect_drops_subscriptions_filters_and_mail() {
    let mut d = connected(&[("a", false), ("p", true)]);
    send(
        &mut d,
        "a",
        vec![
            reg("X", "a", 0.0),
            wild(
                MsgType::WILDCARD_REGISTER,
                "AppPattern=*,VarPattern=*,Interval=0",
                "a",
            ),
        ],
        T0,
    );
    d.disconnect(b"a", T0 + 0.1);
    assert!(d.var(b"X").unwrap().subscribers.is_empty());
    d.connect(b("a"), false, T0 + 0.2).unwrap();
    send(
        &mut d,
        "p",
        vec![note("X", "p", 1.0, 0), note("Y", "p", 1.0, 1)],
        T0 + 0.3,
    );
    assert_eq!(d.mailbox_len(b"a"), 0);
}

#[test]
fn full_mailbox_loses_its_oldest_mail_and_counts_it() {
    let mut d = connected(&[("slow", false), ("p", true)]);
    d.set_outbox_limit(10);
    send(&mut d, "slow", vec![reg("X", "slow", 0.0)], T0);
    out(&mut d, "slow");
    for i in 0..25 {
        send(&mut d, "p", vec![note("X", "p", i as f64, i)], T0 + 0.1);
    }
    assert_eq!(d.mailbox_len(b"slow"), 10);
    let s = d.stats();
    assert_eq!(
        (s.mail_dropped, s.slow_clients, s.peak_mailbox),
        (15, 1, 10)
    );
    send(
        &mut d,
        "slow",
        vec![msg(MsgType::NULL, "", "slow")],
        T0 + 0.2,
    );
    let o = out(&mut d, "slow");
    let got: Vec<f64> = o[0][1..].iter().map(|m| m.dval).collect();
    assert_eq!(
        got,
        (15..25).map(|i| i as f64).collect::<Vec<_>>(),
        "newest kept, in order"
    );
}

/// The charge of one `note("X", "p", <double>, _)` as the DB holds it.
fn charge_of_x() -> usize {
    let mut m = note("X", "p", 0.0, 0);
    m.community = b("#1"); // the DB stamps its community on what it delivers
    mail_charge(&Mail::new(&m))
}

#[test]
fn byte_bound_drops_a_clients_oldest_mail_and_counts_it() {
    let mut d = connected(&[("slow", true), ("p", true)]);
    let per = charge_of_x();
    d.set_outbox_bytes(10 * per, usize::MAX);
    send(&mut d, "slow", vec![reg("X", "slow", 0.0)], T0);
    out(&mut d, "slow");
    for i in 0..25 {
        send(&mut d, "p", vec![note("X", "p", i as f64, i)], T0 + 0.1);
    }
    assert_eq!(d.mailbox_len(b"slow"), 10);
    assert_eq!(d.outbox_bytes(b"slow"), 10 * per);
    assert_eq!(d.client(b"slow").unwrap().lost_mail, 15);
    let got: Vec<f64> = out(&mut d, "slow")
        .concat()
        .iter()
        .map(|m| m.dval)
        .collect();
    assert_eq!(got, (15..25).map(f64::from).collect::<Vec<_>>());
    assert_eq!(
        d.outbox_bytes(b"slow"),
        0,
        "written mail is no longer charged"
    );
}

#[test]
fn mail_being_written_counts_until_the_writer_reports_it() {
    let mut d = connected(&[("a", true), ("p", true)]);
    let per = charge_of_x();
    d.set_outbox_bytes(4 * per, usize::MAX);
    send(&mut d, "a", vec![reg("X", "a", 0.0)], T0);
    out(&mut d, "a");
    for i in 0..3 {
        send(&mut d, "p", vec![note("X", "p", i as f64, i)], T0);
    }
    let mut taken = Vec::new();
    let handed = d.take_outgoing(b"a", &mut taken).unwrap();
    assert_eq!(handed, 3 * per);
    assert_eq!(
        d.outbox_bytes(b"a"),
        3 * per,
        "handed to the writer, still charged"
    );
    // room for one more; the next one cannot push out mail the writer already has
    send(&mut d, "p", vec![note("X", "p", 3.0, 3)], T0);
    send(&mut d, "p", vec![note("X", "p", 4.0, 4)], T0);
    assert_eq!(d.mailbox_len(b"a"), 1);
    assert_eq!(d.client(b"a").unwrap().lost_mail, 1);
    d.mail_written(b"a", handed);
    assert_eq!(d.outbox_bytes(b"a"), per);
    assert_eq!(d.outbox_total_bytes(), per);
}

#[test]
fn total_bound_takes_mail_from_the_biggest_holder_not_a_healthy_client() {
    let mut d = connected(&[("stuck", true), ("healthy", true), ("p", true)]);
    let per = charge_of_x();
    d.set_outbox_bytes(1000 * per, 20 * per);
    for c in ["stuck", "healthy"] {
        send(&mut d, c, vec![reg("X", c, 0.0)], T0);
        out(&mut d, c);
    }
    for i in 0..100 {
        send(&mut d, "p", vec![note("X", "p", i as f64, i)], T0);
        // the healthy client reads everything as it comes
        let got = out(&mut d, "healthy").concat();
        assert_eq!(got.len(), 1, "message {i}");
        assert_eq!(got[0].dval, i as f64);
    }
    assert_eq!(d.client(b"healthy").unwrap().lost_mail, 0);
    assert!(d.outbox_total_bytes() <= 20 * per);
    assert!(d.stats().peak_total_bytes <= 20 * per);
    let stuck = d.client(b"stuck").unwrap();
    assert_eq!(stuck.lost_mail as usize, 100 - d.mailbox_len(b"stuck"));
    assert!(d.mailbox_len(b"stuck") >= 18);
    // leaving gives its charge back
    d.disconnect(b"stuck", T0 + 1.0);
    assert_eq!(d.outbox_total_bytes(), d.outbox_bytes(b"healthy"));
}

#[test]
fn a_message_larger_than_the_bound_still_reaches_an_empty_outbox() {
    let mut d = connected(&[("a", true), ("p", true)]);
    d.set_outbox_bytes(1024, 2048);
    send(&mut d, "a", vec![reg("BIG", "a", 0.0)], T0);
    out(&mut d, "a");
    let big = Bytes::from(vec![7u8; 10_000]);
    send(
        &mut d,
        "p",
        vec![note("BIG", "p", Value::Binary(big.clone()), 0)],
        T0,
    );
    send(
        &mut d,
        "p",
        vec![note("BIG", "p", Value::Binary(big), 1)],
        T0,
    );
    assert_eq!(d.mailbox_len(b"a"), 1, "the newest replaces the oldest");
    assert_eq!(d.client(b"a").unwrap().lost_mail, 1);
    assert_eq!(out(&mut d, "a").concat()[0].id, 1);
}

#[test]
fn db_clear_gives_back_the_charge_of_held_mail() {
    let mut d = connected(&[("a", true), ("p", true)]);
    send(&mut d, "a", vec![reg("X", "a", 0.0)], T0);
    out(&mut d, "a");
    send(&mut d, "p", vec![note("X", "p", 1.0, 0)], T0);
    assert!(d.outbox_total_bytes() > 0);
    let mut clear = msg(MsgType::SERVER_REQUEST, "DB_CLEAR", "p");
    clear.id = -2;
    send(&mut d, "p", vec![clear], T0);
    out(&mut d, "p");
    assert_eq!(d.mailbox_len(b"a"), 0);
    assert_eq!(d.outbox_bytes(b"a"), 0);
    assert_eq!(d.outbox_total_bytes(), d.outbox_bytes(b"p"));
}

#[test]
fn timing_only_packet_does_not_fetch_held_mail() {
    // `OnRxPkt` splices held mail only when the packet held more than its TIMING message
    let mut d = connected(&[("a", true)]);
    send(&mut d, "a", vec![timing(T0), reg("DB_EVENT", "a", 0.0)], T0);
    let o = out(&mut d, "a");
    assert_eq!(keys(&o[0]), vec!["_async_timing", "DB_EVENT"]);
    d.connect(b("b"), false, T0 + 0.1).unwrap();
    send(&mut d, "a", vec![timing(T0 + 0.2)], T0 + 0.2);
    assert_eq!(keys(&out(&mut d, "a")[0]), vec!["_async_timing"]);
    assert_eq!(d.mailbox_len(b"a"), 1);
    // a packet with a NOTIFY from anyone pushes it
    let wake = send(&mut d, "b", vec![note("Z", "b", 1.0, 0)], T0 + 0.3);
    assert!(wake.contains(&b("a")));
    assert_eq!(keys(&out(&mut d, "a")[0]), vec!["DB_EVENT"]);
}

#[test]
fn variable_limit_refuses_new_variables_but_keeps_serving_existing_ones() {
    let mut d = connected(&[("w", true), ("r", false)]);
    let builtins = d.vars().count();
    d.set_max_variables(builtins + 2);
    send(&mut d, "r", vec![reg("A", "r", 0.0)], T0);
    send(
        &mut d,
        "w",
        vec![
            note("A", "w", 1.0, 0),
            note("B", "w", 2.0, 1),
            note("C", "w", 3.0, 2),
        ],
        T0,
    );
    send(&mut d, "r", vec![reg("D", "r", 0.0)], T0);
    assert!(d.var(b"C").is_none() && d.var(b"D").is_none());
    assert_eq!(d.stats().vars_refused, 2);
    send(&mut d, "w", vec![note("A", "w", 4.0, 3)], T0 + 0.1);
    assert_eq!(d.var(b"A").unwrap().dval, 4.0);
}

#[test]
fn wildcard_filters_per_client_are_bounded() {
    let mut d = connected(&[("w", false)]);
    for i in 0..MAX_FILTERS_PER_CLIENT + 5 {
        let spec = format!("AppPattern=*,VarPattern=V{i}_*,Interval=0");
        send(
            &mut d,
            "w",
            vec![wild(MsgType::WILDCARD_REGISTER, &spec, "w")],
            T0,
        );
    }
    assert_eq!(
        d.client(b"w").unwrap().filters.len(),
        MAX_FILTERS_PER_CLIENT
    );
    assert_eq!(d.stats().filters_refused, 5);
}

#[test]
fn the_event_log_records_connects_registrations_and_creations() {
    let mut d = db();
    let mut ev = Vec::new();
    d.connect(b("quiet"), true, T0).unwrap();
    assert_eq!(d.take_events(&mut ev), 0);
    assert!(ev.is_empty(), "off until enabled");
    d.enable_event_log();
    d.connect(b("a"), true, T0).unwrap();
    send(&mut d, "a", vec![reg("X", "a", 0.5)], T0);
    send(
        &mut d,
        "a",
        vec![note("X", "a", 1.0, 0), note("Y", "a", 2.0, 0)],
        T0,
    );
    send(&mut d, "a", vec![note("Y", "a", 3.0, 0)], T0);
    send(
        &mut d,
        "a",
        vec![wild(
            MsgType::WILDCARD_REGISTER,
            "VarPattern=N*,Interval=0",
            "a",
        )],
        T0,
    );
    d.disconnect(b"a", T0);
    assert_eq!(d.take_events(&mut ev), 0);
    let got: Vec<(&str, &str, &str)> = ev
        .iter()
        .map(|e| (e.kind.name(), e.client.as_str(), e.detail.as_str()))
        .collect();
    assert_eq!(
        got,
        vec![
            ("CONNECT", "a", "client connects"),
            ("CREATE", "a", "X"),
            ("REGISTER", "a", "X@0.5"),
            ("CREATE", "a", "Y"),
            ("WILDCARD", "a", "VarPattern=N*,Interval=0"),
            ("DISCONNECT", "a", "client disconnects"),
        ]
    );
}
