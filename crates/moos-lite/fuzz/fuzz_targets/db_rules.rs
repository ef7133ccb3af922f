//! The MOOSDB rules (`db`, PROTOCOL.md §6–§8) as pure state, driven by a script of operations
//! decoded from the input: up to four clients connect (sync or async), send packets of
//! messages of every type (NOTIFY, REGISTER with odd intervals, wildcard specs, server
//! requests including DB_CLEAR, TIMING, unknown types), disconnect, take what the DB has for
//! them, while the clock jumps (the 2 s built-ins, intervals). Far faster than the socket
//! target, so it reaches deeper DB states. After every step:
//!
//! - no mailbox holds more than the outbox limit, and the peak never exceeded it;
//! - every reply and push is non-empty, a synchronous client's replies start with a NULL, and
//!   everything the DB sends is a NOTIFY, NULL or TIMING (§6);
//! - what the DB sends re-encodes and decodes to the same messages (§3);
//! - a connected name is refused a second time, a free one accepted (§5 step 4).

#![no_main]

use std::collections::HashMap;

use bytes::Bytes;
use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use moos_lite::db::{Db, Mail};
use moos_lite::wire::{DataType, Message, MsgType, decode_packet, encode_packet};

const LIMIT: usize = 16;
const CLIENT_BYTES: usize = 4096;
const TOTAL_BYTES: usize = 6000;
const NAMES: [&str; 4] = ["c0", "c1", "c2", "c3"];
const KEYS: [&[u8]; 9] = [
    b"A", b"B", b"AB", b"X_1", b"DB_CLIENTS", b"DB_TIME", b"DB_QOS", b"*", b"",
];
const PATTERNS: [&str; 7] = ["*", "?", "A*", "c?", "X_?", "", "DB_*"];
const INTERVALS: [&str; 7] = ["0", "0.5", "2", "-1", "nan", "1e9", "x"];
const REQUESTS: [&[u8]; 6] = [
    b"ALL",
    b"VAR_SUMMARY",
    b"PROC_SUMMARY",
    b"DB_CLEAR",
    b"xxPROC_SUMMARYxx",
    b"NONE",
];
const TYPES: [u8; 11] = [b'N', b'R', b'U', b'*', b'/', b'Q', b'T', b'.', b'i', b'C', b'K'];
const DATA_TYPES: [u8; 4] = [b'D', b'S', b'B', b'~'];

fn double(u: &mut Unstructured) -> Result<f64> {
    Ok(match u.int_in_range(0..=6)? {
        0 => 0.0,
        1 => 0.5,
        2 => 1.0,
        3 => -1.0,
        4 => f64::NAN,
        5 => f64::INFINITY,
        _ => u.arbitrary()?,
    })
}

fn small_bytes(u: &mut Unstructured, max: usize) -> Result<Bytes> {
    let n = u.int_in_range(0..=max)?;
    Ok(Bytes::copy_from_slice(u.bytes(n)?))
}

fn message(u: &mut Unstructured, now: f64, name: &str) -> Result<Message> {
    let msg_type = if u.ratio(1, 16)? {
        MsgType(u.arbitrary()?)
    } else {
        MsgType(*u.choose(&TYPES)?)
    };
    let data_type = if u.ratio(1, 16)? {
        DataType(u.arbitrary()?)
    } else {
        DataType(*u.choose(&DATA_TYPES)?)
    };
    let key = match msg_type {
        MsgType::SERVER_REQUEST => Bytes::from_static(u.choose(&REQUESTS)?),
        MsgType::WILDCARD_REGISTER | MsgType::WILDCARD_UNREGISTER => {
            Bytes::copy_from_slice(name.as_bytes())
        }
        _ if u.ratio(1, 8)? => small_bytes(u, 8)?,
        _ => Bytes::from_static(u.choose(&KEYS)?),
    };
    let sval = match msg_type {
        MsgType::WILDCARD_REGISTER | MsgType::WILDCARD_UNREGISTER if !u.ratio(1, 8)? => {
            Bytes::from(format!(
                "AppPattern={},VarPattern={},Interval={}",
                u.choose(&PATTERNS)?,
                u.choose(&PATTERNS)?,
                u.choose(&INTERVALS)?
            ))
        }
        _ => small_bytes(u, 24)?,
    };
    Ok(Message {
        id: u.arbitrary()?,
        msg_type,
        data_type,
        src: if u.ratio(1, 4)? {
            small_bytes(u, 6)?
        } else {
            Bytes::copy_from_slice(name.as_bytes())
        },
        src_aux: small_bytes(u, 4)?,
        community: small_bytes(u, 3)?,
        key,
        time: if u.ratio(1, 4)? { double(u)? } else { now },
        dval: double(u)?,
        dval2: double(u)?,
        sval,
    })
}

/// The checks on everything the DB hands a client's writer.
fn check_outgoing(batches: &[Vec<Mail>], asynchronous: bool) {
    for b in batches {
        assert!(!b.is_empty(), "an empty reply or push");
        let held: Vec<Message> = b.iter().map(Mail::to_message).collect();
        for m in &held {
            assert!(
                matches!(m.msg_type, MsgType::NOTIFY | MsgType::NULL | MsgType::TIMING),
                "the DB sent a {:?}",
                m.msg_type
            );
        }
        // the packet the writer makes of the held bytes (§3 header, then each message as held)
        // decodes, and is what encoding the messages gives
        let mut bytes = Vec::new();
        let len = 9 + b.iter().map(|m| m.wire().len()).sum::<usize>();
        bytes.extend_from_slice(&(len as i32).to_le_bytes());
        bytes.extend_from_slice(&(b.len() as i32).to_le_bytes());
        bytes.push(0);
        for m in b {
            bytes.extend_from_slice(m.wire());
        }
        assert_eq!(&encode_packet(held.iter())[..], &bytes[..]);
        let back = decode_packet(bytes.into()).expect("what the DB sends decodes");
        assert_eq!(back.messages.len(), b.len());
        for (x, y) in back.messages.iter().zip(&held) {
            assert_eq!(x.key, y.key);
            assert_eq!(x.sval, y.sval);
            assert_eq!(x.dval.to_bits(), y.dval.to_bits());
        }
    }
    if !asynchronous {
        for b in batches {
            assert_eq!(
                b[0].view().msg_type,
                MsgType::NULL,
                "a sync reply starts with NULL"
            );
        }
    }
}

fn run(u: &mut Unstructured) -> Result<()> {
    let mut now = 1.0e9;
    let mut db = Db::new("#1", now);
    db.set_outbox_limit(LIMIT);
    // small enough that the byte bounds, per client and in total, are reached too
    db.set_outbox_bytes(CLIENT_BYTES, TOTAL_BYTES);
    db.set_max_variables(64);
    // name -> asynchronous, for the connected ones
    let mut connected: HashMap<usize, bool> = HashMap::new();
    let mut wake = Vec::new();
    let mut out = Vec::new();
    for _ in 0..u.int_in_range(0..=200)? {
        let i = u.int_in_range(0..=3usize)?;
        let name = NAMES[i];
        match u.int_in_range(0..=5)? {
            0 => {
                let asynchronous: bool = u.arbitrary()?;
                let r = db.connect(Bytes::from_static(name.as_bytes()), asynchronous, now);
                assert_eq!(r.is_ok(), !connected.contains_key(&i), "{name}: {r:?}");
                connected.entry(i).or_insert(asynchronous);
            }
            1 => {
                let was = db.disconnect(name.as_bytes(), now);
                assert_eq!(was, connected.remove(&i).is_some());
            }
            2 => {
                let n = u.int_in_range(0..=8)?;
                let mut msgs = Vec::with_capacity(n);
                for _ in 0..n {
                    msgs.push(message(u, now, name)?);
                }
                wake.clear();
                db.on_packet(name.as_bytes(), msgs, now, &mut wake);
                for w in &wake {
                    assert!(db.is_connected(w), "woke a client that is not there");
                }
            }
            3 => {
                out.clear();
                let handed = db.take_outgoing(name.as_bytes(), &mut out);
                assert_eq!(handed.is_some(), connected.contains_key(&i));
                // written at once, or later: the charge stays until the writer says so
                if u.arbitrary()? {
                    db.mail_written(name.as_bytes(), handed.unwrap_or(0));
                }
                check_outgoing(&out, connected.get(&i).copied().unwrap_or(true));
            }
            4 => now += f64::from(u.arbitrary::<u8>()?) * 0.05,
            _ => {
                // a packet of raw bytes, as the decoder would pass it on
                let raw = small_bytes(u, 256)?;
                if let Ok(p) = decode_packet(raw) {
                    wake.clear();
                    db.on_packet(name.as_bytes(), p.messages, now, &mut wake);
                }
            }
        }
        let mut charged = 0;
        for (j, _) in connected.iter() {
            assert!(db.mailbox_len(NAMES[*j].as_bytes()) <= LIMIT);
            let b = db.outbox_bytes(NAMES[*j].as_bytes());
            assert!(b <= CLIENT_BYTES, "{b} bytes charged to one client");
            charged += b;
        }
        assert_eq!(charged, db.outbox_total_bytes(), "the total is the sum of the clients'");
        assert!(charged <= TOTAL_BYTES);
        assert!(db.stats().peak_mailbox <= LIMIT);
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let _ = run(&mut u);
});
