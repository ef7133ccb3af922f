//! The datagrams the C++ pShare sent (`shared/pshare/datagrams.json`): each decodes and
//! re-encodes byte for byte, and the router with the captured configuration, given the message
//! pShare had from its DB, sends exactly those bytes.

use std::path::PathBuf;

use bytes::Bytes;
use moos_lite::wire::{DataType, MsgType};
use moos_share::config::{CommandLine, ShareConfig};
use moos_share::datagram;

/// `$PSHARE_SHARED`, or the first `shared/pshare` holding the capture found walking up from this
/// crate. Panics when absent: these tests must not pass without their data.
fn capture_path() -> PathBuf {
    const FILE: &str = "datagrams.json";
    if let Ok(p) = std::env::var("PSHARE_SHARED") {
        let p = PathBuf::from(p).join(FILE);
        assert!(p.is_file(), "PSHARE_SHARED has no {FILE}: {}", p.display());
        return p;
    }
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        let cand = dir.join("shared").join("pshare").join(FILE);
        if cand.is_file() {
            return cand;
        }
        if !dir.pop() {
            panic!(
                "shared/pshare/{FILE} not found above {} — set PSHARE_SHARED to its folder",
                env!("CARGO_MANIFEST_DIR")
            );
        }
    }
}

fn capture() -> serde_json::Value {
    let path = capture_path();
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn cases() -> Vec<(String, Vec<u8>)> {
    let v = capture();
    let cases = v["cases"].as_array().expect("a `cases` array");
    assert_eq!(cases.len(), 5, "the capture's five datagrams");
    cases
        .iter()
        .map(|c| {
            let what = c["what"].as_str().expect("what").to_string();
            let hex = c["datagram_hex"].as_str().expect("datagram_hex");
            (what, hex::decode(hex).expect("hex"))
        })
        .collect()
}

/// The pShare block the capture was made with, as its `source` states it.
const CAPTURED_BLOCK: [&str; 3] = [
    "src_name = SHARE_D, route = localhost:9931",
    "src_name = SHARE_S, dest_name = RENAMED_S, route = localhost:9931",
    "src_name = SHARE_*:*, dest_name = W_, route = localhost:9931",
];

/// The variable each case was poked as (its `what` names it first).
fn poked_key(what: &str) -> &str {
    for k in ["SHARE_D", "SHARE_S", "SHARE_X", "SHARE_T"] {
        if what.contains(k) {
            return k;
        }
    }
    panic!("no poked variable named in {what:?}");
}

#[test]
fn the_capture_states_the_configuration_used_here() {
    let source = capture()["source"].as_str().expect("source").to_string();
    for o in CAPTURED_BLOCK {
        assert!(
            source.contains(&format!("output = {o}")),
            "{o:?} not in {source:?}"
        );
    }
}

#[test]
fn every_captured_datagram_decodes_and_reencodes_byte_for_byte() {
    for (what, bytes) in cases() {
        let m = datagram::decode(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(datagram::encode(&m).unwrap(), bytes, "{what}");
        assert_eq!(m.msg_type, MsgType::NOTIFY, "{what}");
        assert_eq!(m.src.as_ref(), b"uPokeDB", "{what}");
        assert_eq!(m.community.as_ref(), b"#1", "{what}");
        assert!(m.time > 1.7e9, "{what}: a UNIX time");
        assert!(m.id == 7 || m.id == -1, "{what}");
    }
}

#[test]
fn the_captured_values() {
    let c = cases();
    let m: Vec<_> = c
        .iter()
        .map(|(_, b)| datagram::decode(b).unwrap())
        .collect();
    assert_eq!(
        (m[0].key.as_ref(), m[0].data_type, m[0].dval),
        (&b"SHARE_D"[..], DataType::DOUBLE, 3.25)
    );
    assert_eq!(
        (m[1].key.as_ref(), m[1].data_type, m[1].sval.as_ref()),
        (&b"RENAMED_S"[..], DataType::STRING, &b"hello"[..])
    );
    assert_eq!((m[2].key.as_ref(), m[2].dval), (&b"W_SHARE_X"[..], 7.0));
    assert_eq!(
        (m[3].key.as_ref(), m[3].sval.as_ref()),
        (&b"W_SHARE_T"[..], &b"text_via_wildcard"[..])
    );
    assert_eq!(m[4].id, -1);
    assert_eq!(
        Bytes::from(c[4].1[8..].to_vec()),
        Bytes::from(c[3].1[8..].to_vec()),
        "only the id differs"
    );
}

#[test]
fn the_router_with_the_captured_block_sends_what_the_reference_sent() {
    let text = format!(
        "ProcessConfig = pShare\n{{\n{}\n}}\n",
        CAPTURED_BLOCK.map(|o| format!("  output = {o}")).join("\n")
    );
    let mission = moos_lite::mission::Mission::parse(&text, "captured.moos").unwrap();
    let mut cfg =
        ShareConfig::from_block(mission.block("pShare").unwrap(), &CommandLine::default()).unwrap();
    for (what, sent) in cases() {
        // what pShare had from its DB: the sent message under the poked name
        let mut mail = datagram::decode(&sent).unwrap();
        mail.key = Bytes::copy_from_slice(poked_key(&what).as_bytes());
        let deliveries = cfg
            .router
            .route(&mail.key_str(), &mail.src_str(), mail.time);
        assert_eq!(deliveries.len(), 1, "{what}: one route");
        let d = &deliveries[0];
        assert_eq!(d.endpoint.to_string(), "localhost:9931", "{what}");
        let out = datagram::encode(&datagram::renamed(&mail, &d.dest_name)).unwrap();
        assert_eq!(hex::encode(&out), hex::encode(&sent), "{what}");
    }
    assert_eq!(
        cfg.router.output_summary(),
        "SHARE_D->SHARE_D:localhost:9931, SHARE_S->RENAMED_S:localhost:9931, \
         SHARE_T->W_SHARE_T:localhost:9931, SHARE_X->W_SHARE_X:localhost:9931"
    );
}
