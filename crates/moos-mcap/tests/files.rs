//! Files we write, read by the two reference readers (Python `mcap` and the Foxglove app's
//! `@mcap/core`, which must agree); truncated files; alog round trips. The readers come from
//! scripts/setup-python.sh and scripts/setup-node.sh (see support/reference_readers.rs); a
//! missing one fails the test.

use std::io::Cursor;
use std::process::Command;

use base64::Engine;
use bytes::Bytes;
use moos_lite::wire::{DataType, Message, Value};
use moos_mcap::alog;
use moos_mcap::reader::LogFile;
use moos_mcap::record;
use moos_mcap::writer::{LayoutOptions, LogWriter, RunInfo};
use serde_json::Value as Json;

#[path = "support/reference_readers.rs"]
mod reference_readers;
use reference_readers::{derived_checked, reference_read};

fn tmp(name: &str) -> scratch::Scratch {
    scratch::Scratch::new(&format!("moos-mcap-{name}"))
}

fn msg(key: &str, v: Value, t: f64, src: &str) -> Message {
    let mut m = Message::notify(Bytes::from(key.to_string()), v, t);
    m.src = Bytes::from(src.to_string());
    m.community = Bytes::from_static(b"auv1");
    m
}

/// A feed with every kind of value: doubles (NaN, infinities, -0, extremes), strings (UTF-8,
/// not UTF-8, numbers as text), binary, a variable posted with two types, navigation.
fn feed() -> Vec<Message> {
    let t0 = 1_765_630_000.0;
    let mut v = Vec::new();
    for i in 0..600 {
        let t = t0 + i as f64 * 0.05;
        v.push(msg("NAV_X", Value::Double(i as f64 * 0.1), t, "uSimAUV"));
        v.push(msg("NAV_Y", Value::Double(-(i as f64) / 3.0), t, "uSimAUV"));
        v.push(msg(
            "NAV_HEADING",
            Value::Double(90.0 + i as f64),
            t,
            "uSimAUV",
        ));
        v.push(msg(
            "NAV_LAT",
            Value::Double(43.8 + i as f64 * 1e-7),
            t,
            "uSimAUV",
        ));
        v.push(msg(
            "NAV_LONG",
            Value::Double(-70.3 - i as f64 * 1e-7),
            t,
            "uSimAUV",
        ));
        let odd = match i % 9 {
            0 => Value::Double(f64::NAN),
            1 => Value::Double(f64::INFINITY),
            2 => Value::Double(f64::NEG_INFINITY),
            3 => Value::Double(-0.0),
            4 => Value::Double(f64::from_bits(0x7ff4_0000_0000_0001)),
            5 => Value::String(Bytes::from_static(b"12")),
            6 => Value::String(Bytes::from_static(b"\xff\xfe not UTF-8")),
            7 => Value::Binary(Bytes::from(vec![0u8, 1, 2, 255, i as u8])),
            _ => Value::Double(5e-324),
        };
        let mut m = msg("ODD", odd, t, "pOdd");
        m.src_aux = Bytes::from_static(b"aux:1");
        v.push(m);
        if i % 50 == 0 {
            v.push(msg(
                "APPCAST",
                Value::from(format!("proc=pX!@#iter={i}!@#node=auv1!@#messages=!@#run_warning_total=1!@#run_warnings=1:stale nav {i}")),
                t,
                "pX",
            ));
        }
    }
    v
}

fn run_info() -> RunInfo {
    RunInfo {
        community: "auv1".into(),
        time_warp: 1.0,
        lat_origin: Some(43.8),
        long_origin: Some(-70.3),
        mission_path: "test.moos".into(),
        mission_text: Some("ServerPort = 9000\nCommunity = auv1\n".into()),
        writer: "test".into(),
        start_ns: 1_765_630_000_000_000_000,
        extra: Default::default(),
    }
}

/// Writes `msgs` with a flush every `flush_every` messages; returns the file's bytes.
fn write(msgs: &[Message], flush_every: usize) -> Vec<u8> {
    let mut w = LogWriter::new(
        Cursor::new(Vec::new()),
        &run_info(),
        LayoutOptions::default(),
    )
    .unwrap();
    for (i, m) in msgs.iter().enumerate() {
        w.write_moos(m, 1_765_630_000_000_000_000 + i as u64 * 1000)
            .unwrap();
        if (i + 1) % flush_every == 0 {
            w.flush().unwrap();
        }
    }
    w.finish_into_inner().unwrap().into_inner()
}

/// Bit-exact equality of two messages (NaN payloads included).
fn same(a: &Message, b: &Message) -> bool {
    a.key == b.key
        && a.data_type == b.data_type
        && a.src == b.src
        && a.src_aux == b.src_aux
        && a.community == b.community
        && a.time.to_bits() == b.time.to_bits()
        && (a.data_type != DataType::DOUBLE || a.dval.to_bits() == b.dval.to_bits())
        && (a.data_type == DataType::DOUBLE || a.sval == b.sval)
}

#[test]
fn the_reference_readers_read_every_message_summary_included() {
    let msgs = feed();
    let bytes = write(&msgs, 500);
    let d = tmp("readers");
    let p = d.join("feed.mcap");
    std::fs::write(&p, &bytes).unwrap();
    let py = reference_read(&p);
    let ours = LogFile::parse(&bytes).unwrap();
    assert!(ours.complete && ours.damage.is_none());

    // The summary agrees with the file.
    let s = &py["summary"];
    assert_eq!(
        s["message_count"].as_u64().unwrap() as usize,
        ours.messages.len()
    );
    assert_eq!(
        s["channel_count"].as_u64().unwrap() as usize,
        ours.channels.len()
    );
    assert_eq!(s["attachment_count"], 1);
    assert_eq!(s["metadata_count"], 1);
    assert_eq!(s["chunk_compression"], serde_json::json!(["zstd"]));
    assert!(
        s["chunk_count"].as_u64().unwrap() >= 6,
        "a chunk per flush: {s}"
    );

    // Every MOOS message, in order, decodes from the readers' bytes to the message written.
    let pm = py["messages"].as_array().unwrap();
    assert_eq!(pm.len(), ours.messages.len());
    let chans = &py["channels"];
    let mut moos = Vec::new();
    for m in pm {
        let ch = &chans[m[0].as_u64().unwrap().to_string()];
        assert_eq!(ch["message_encoding"], "json");
        assert_eq!(ch["schema_encoding"], "jsonschema");
        let data = base64::engine::general_purpose::STANDARD
            .decode(m[4].as_str().unwrap())
            .unwrap();
        if ch["metadata"].get("moos.key").is_some() {
            assert_eq!(
                ch["topic"],
                format!("/{}", ch["metadata"]["moos.key"].as_str().unwrap())
            );
            let r = record::from_bytes(&data).unwrap();
            assert_eq!(
                m[3].as_u64().unwrap(),
                (r.time * 1e9).round() as u64,
                "publish_time is the MOOS time"
            );
            moos.push(r);
        } else {
            let j: Json = serde_json::from_slice(&data).unwrap();
            assert!(j["timestamp"]["sec"].is_u64(), "{j}");
        }
    }
    assert_eq!(moos.len(), msgs.len());
    for (a, b) in moos.iter().zip(&msgs) {
        assert!(same(a, b), "{a:?} != {b:?}");
    }
    // Per-channel sequences count from 1.
    let mut seq = std::collections::HashMap::new();
    for m in pm {
        let e = seq.entry(m[0].as_u64().unwrap()).or_insert(0u64);
        *e += 1;
        assert_eq!(m[1].as_u64().unwrap(), *e);
    }

    // Schemas and channels: shared per data type, Foxglove's names for the derived ones.
    let mut names: Vec<String> = chans
        .as_object()
        .unwrap()
        .values()
        .map(|c| {
            format!(
                "{} {}",
                c["topic"].as_str().unwrap(),
                c["schema_name"].as_str().unwrap()
            )
        })
        .collect();
    names.sort();
    for want in [
        "/NAV_X moos.Double",
        "/ODD moos.Binary",
        "/ODD moos.Double",
        "/ODD moos.String",
        "/APPCAST moos.String",
        "/nav/pose foxglove.PoseInFrame",
        "/nav/path foxglove.PosesInFrame",
        "/nav/fix foxglove.LocationFix",
        "/log foxglove.Log",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
    }
    // The derived channels' messages were checked against Foxglove's own schemas.
    for schema in [
        "foxglove.PoseInFrame",
        "foxglove.PosesInFrame",
        "foxglove.LocationFix",
    ] {
        assert!(
            py["foxglove_checked"][schema].as_u64().unwrap_or(0) > 0,
            "no {schema} message checked: {}",
            py["foxglove_checked"]
        );
    }
    let odd_d = chans
        .as_object()
        .unwrap()
        .values()
        .find(|c| c["topic"] == "/ODD" && c["schema_name"] == "moos.Double")
        .unwrap();
    assert_eq!(odd_d["metadata"]["moos.type"], "double");
    assert_eq!(py["attachments"][0][0], "mission.moos");
    assert_eq!(py["metadata"][0][0], "moos");
    assert_eq!(py["metadata"][0][1]["community"], "auv1");
    // One /nav/fix per NAV_LONG, one pose per NAV_Y, a path about every second of log time.
    let count = |t: &str| {
        chans
            .as_object()
            .unwrap()
            .iter()
            .filter(|(_, c)| c["topic"] == t)
            .map(|(id, _)| s["channel_message_counts"][id].as_u64().unwrap_or(0))
            .sum::<u64>()
    };
    assert_eq!(count("/nav/fix"), 600);
    assert_eq!(count("/nav/pose"), 600);
    assert_eq!(
        count("/log"),
        0,
        "the APPCAST lines reach /log only through pLogMCAP"
    );
}

#[test]
fn the_derived_channels_match_foxglove_schemas_message_by_message() {
    // Navigation for /nav/pose, /nav/path and /nav/fix, the scene's every kind of entity for
    // /scene, and /log entries of every level with text that needs escaping.
    let mut msgs = feed();
    let t = msgs.last().map_or(0.0, |m| m.time);
    for (k, v) in [
        ("SONAR_CONTACT", "x=5,y=5,radius=1,label=c1,expires=99"),
        (
            "GIVEN_OBSTACLE",
            "pts={10,10:12,10:12,12},label=g1,duration=60",
        ),
        ("VIEW_SEGLIST", "pts={40,8:80,0},label=wpts"),
        ("VIEW_POINT", "x=40,y=8,label=next"),
        ("NODE_REPORT", "NAME=bravo,X=3,Y=4,SPD=1,HDG=45,TIME=10"),
    ] {
        msgs.push(Message::notify(k, Value::from(v), t));
    }
    let mut w = LogWriter::new(
        Cursor::new(Vec::new()),
        &run_info(),
        LayoutOptions::default(),
    )
    .unwrap();
    let t0 = 1_765_630_000_000_000_000u64;
    for (i, m) in msgs.iter().enumerate() {
        w.write_moos(m, t0 + i as u64 * 1000).unwrap();
    }
    let texts = [
        "plain",
        "a \"quoted\" path C:\\x",
        "non-ASCII: 12° → ok",
        "tab\tand\nnewline",
    ];
    for (level, text) in (1u8..=5).zip(texts.iter().cycle()) {
        w.write_log(t0 + 10_000_000 + level as u64, level, "pGuideDCF", text)
            .unwrap();
    }
    let bytes = w.finish_into_inner().unwrap().into_inner();
    let d = tmp("foxglove");
    let p = d.join("derived.mcap");
    std::fs::write(&p, &bytes).unwrap();
    let found = reference_read(&p);
    let f = LogFile::parse(&bytes).unwrap();
    for (topic, schema, n, checked) in derived_checked(&found, &f) {
        assert!(n > 0, "{topic}: no message");
        assert_eq!(checked, n, "{topic}: messages checked against {schema}");
    }
}

#[test]
fn a_cut_file_reads_to_its_last_whole_message_and_recover_completes_it() {
    let msgs = feed();
    let full = write(&msgs, 400);
    let whole = LogFile::parse(&full).unwrap();
    let all: Vec<_> = whole
        .messages
        .iter()
        .map(|m| (m.channel, m.sequence, m.data.clone()))
        .collect();
    // Where each chunk ends (by counting messages readable at growing cut points).
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let d = tmp("cut");
    let mut checked_readers = 0;
    let mut max_seen = 0;
    for k in 0..24 {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let cut = 8 + (rng % (full.len() as u64 - 8)) as usize;
        let f = LogFile::parse(&full[..cut]).unwrap();
        assert!(!f.complete);
        assert!(f.damage.is_some(), "cut at {cut}");
        // A prefix of the messages, each whole.
        assert!(f.messages.len() <= all.len());
        for (a, b) in f.messages.iter().zip(&all) {
            assert_eq!(
                (a.channel, a.sequence, &a.data),
                (b.0, b.1, &b.2),
                "cut at {cut}"
            );
        }
        max_seen = max_seen.max(f.messages.len());
        // Messages of the chunks wholly before the cut are all there: a cut loses at most
        // the messages of the chunk it falls in (400 MOOS messages plus what they derive).
        let before = full[..cut].len() as f64 / full.len() as f64;
        assert!(
            f.messages.len() as f64 >= before * all.len() as f64 - 1400.0,
            "cut at {cut} of {}: {} messages of {}",
            full.len(),
            f.messages.len(),
            all.len()
        );
        let mut out = Cursor::new(Vec::new());
        let n = moos_mcap::recover::rewrite(&f, &mut out).unwrap();
        assert_eq!(n as usize, f.messages.len());
        let r = LogFile::parse(out.get_ref()).unwrap();
        assert!(
            r.complete && r.damage.is_none(),
            "recovered: {:?}",
            r.damage
        );
        assert_eq!(r.messages.len(), f.messages.len());
        if checked_readers < 3 && f.messages.len() > 100 {
            checked_readers += 1;
            let p = d.join(format!("rec{k}.mcap"));
            std::fs::write(&p, out.get_ref()).unwrap();
            let py = reference_read(&p);
            assert_eq!(
                py["summary"]["message_count"].as_u64().unwrap() as usize,
                f.messages.len()
            );
            assert_eq!(py["messages"].as_array().unwrap().len(), f.messages.len());
        }
    }
    assert!(checked_readers > 0);
    assert!(max_seen > 0);
    // Whole messages inside a chunk cut short are read too (the zstd stream is decoded as far
    // as it goes): cut in the middle of the last chunk's records.
    let f = LogFile::parse(&full[..full.len() * 9 / 10]).unwrap();
    let chunk_ends = LogFile::parse(&full).unwrap().messages.len();
    assert!(!f.messages.is_empty() && f.messages.len() < chunk_ends);
}

const ALOG: &str = "\
%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
%% LOG FILE:       ./LOG_BENCH_13_12_2026_____12_00_00/LOG_BENCH_13_12_2026_____12_00_00.alog
%% FILE OPENED ON  Sun Dec 13 12:00:00 2026
%% LOGSTART               1765627200.25
%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
0.00000         DB_TIME              MOOSDB_auv1     1765627200.25 
0.12500         NAV_X                uSimAUV         12.5 
0.12500         NAV_Y                uSimAUV         -3 
0.13000         DCF_STATUS           pGuideDCF       state=running,wpt=1,of=2,dist=12.30 
0.20000         DEPLOY               pMarineViewer:shore true 
0.25000         NAV_HEADING          uSimAUV         +359.999999999 
0.25000         VIEW_POINT           pGuideDCF       x=40,y=8,label=wpt 
1.00000         SONAR_CONTACT        uSimAUV         label=c1, x=3.5, y=-2, range=4.1 
12.34567        NAV_DEPTH            uSimAUV         0 
";

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_moos-mcap")
}

fn run(args: &[&str]) -> String {
    let out = Command::new(bin()).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "moos-mcap {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn alog_to_mcap_to_alog_is_lossless_for_typed_data() {
    let d = tmp("alog");
    let a = d.join("in.alog");
    std::fs::write(&a, ALOG).unwrap();
    let m = d.join("in.mcap");
    let said = run(&[
        "from-alog",
        a.to_str().unwrap(),
        m.to_str().unwrap(),
        "--community",
        "auv1",
    ]);
    assert!(
        said.contains("inferred"),
        "from-alog says how it typed: {said}"
    );
    assert!(said.contains("5 doubles, 4 strings"), "{said}");
    let b = d.join("out.alog");
    run(&["to-alog", m.to_str().unwrap(), b.to_str().unwrap()]);
    let (h1, e1) = alog::parse(ALOG).unwrap();
    let (h2, e2) = alog::parse(&std::fs::read_to_string(&b).unwrap()).unwrap();
    assert_eq!(h1, h2, "the header survives");
    assert_eq!(
        e1, e2,
        "every line: time as written, key, source, source aux, typed value"
    );
    // byte for byte, but for a number's text: the shortest that reads back as the same double
    // (the leading `+` is not kept)
    assert_eq!(
        std::fs::read_to_string(&b).unwrap(),
        ALOG.replace("+359.999999999 ", "359.999999999 "),
        "a pLogger file comes back byte for byte"
    );
    // The types in the MCAP file are MOOS-IvP's inference.
    let f = LogFile::open(&m).unwrap();
    let types: Vec<(String, char)> = f
        .moos_messages()
        .map(|(_, m)| {
            let m = m.unwrap();
            (m.key_str().into_owned(), m.data_type.as_char())
        })
        .collect();
    assert_eq!(types[1], ("NAV_X".into(), 'D'));
    assert_eq!(types[3], ("DCF_STATUS".into(), 'S'));
    assert_eq!(types[4], ("DEPLOY".into(), 'S'));
    assert_eq!(types[5], ("NAV_HEADING".into(), 'D'));
    // And the reference readers read the converted file.
    let py = reference_read(&m);
    assert_eq!(
        py["summary"]["message_count"].as_u64().unwrap() as usize,
        f.messages.len()
    );
}

#[test]
fn mcap_to_alog_to_mcap_keeps_every_message() {
    let msgs = feed();
    let bytes = write(&msgs, 1000);
    let d = tmp("back");
    let m1 = d.join("a.mcap");
    std::fs::write(&m1, &bytes).unwrap();
    let a = d.join("a.alog");
    run(&["to-alog", m1.to_str().unwrap(), a.to_str().unwrap()]);
    let m2 = d.join("b.mcap");
    run(&[
        "from-alog",
        a.to_str().unwrap(),
        m2.to_str().unwrap(),
        "--community",
        "auv1",
    ]);
    let back: Vec<Message> = LogFile::open(&m2)
        .unwrap()
        .moos_messages()
        .map(|(_, m)| m.unwrap())
        .collect();
    assert_eq!(back.len(), msgs.len(), "every message");
    for (o, b) in msgs.iter().zip(&back) {
        assert_eq!((&o.key, &o.src, &o.src_aux), (&b.key, &b.src, &b.src_aux));
        assert!(
            (o.time - b.time).abs() <= 0.000005 + 1e-6,
            "time to the alog's five decimals"
        );
        match o.data_type {
            DataType::DOUBLE if o.dval.is_finite() => {
                assert_eq!(b.data_type, DataType::DOUBLE);
                assert_eq!(b.dval.to_bits(), o.dval.to_bits(), "{o:?}");
            }
            // The text loses the type of non-finite doubles, numbers in strings, binary.
            DataType::DOUBLE => assert_eq!(b.data_type, DataType::STRING),
            DataType::BINARY => assert!(b.sval.starts_with(b"BINARY:")),
            _ if alog::is_number(&o.sval_str()) => assert_eq!(b.data_type, DataType::DOUBLE),
            _ => assert_eq!(
                String::from_utf8_lossy(&b.sval),
                String::from_utf8_lossy(&o.sval)
            ),
        }
    }
}

#[test]
fn info_and_cat_filter_by_variable_source_and_time() {
    let msgs = feed();
    let d = tmp("cat");
    let p = d.join("feed.mcap");
    std::fs::write(&p, write(&msgs, 1000)).unwrap();
    let info: Json = serde_json::from_str(&run(&["info", p.to_str().unwrap(), "--json"])).unwrap();
    assert_eq!(info["moos_messages"].as_u64().unwrap() as usize, msgs.len());
    assert_eq!(info["topics"]["/NAV_X"]["count"], 600);
    assert_eq!(info["sources"]["pOdd"], 600);
    assert_eq!(info["complete"], true);
    // NAV_X from 1 s to 2 s after the first message: 21 lines (one per 0.05 s, both ends).
    let out = run(&[
        "cat",
        p.to_str().unwrap(),
        "--var",
        "NAV_X",
        "--start",
        "1",
        "--end",
        "2",
    ]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 21, "{out}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains("NAV_X") && l.contains("uSimAUV"))
    );
    let odd = run(&[
        "cat",
        p.to_str().unwrap(),
        "--source",
        "pO*",
        "--end",
        "0.3",
    ]);
    assert_eq!(odd.lines().count(), 7, "{odd}");
    assert!(odd.lines().next().unwrap().contains(" D NaN"), "{odd}");
    let j = run(&[
        "cat",
        p.to_str().unwrap(),
        "--var",
        "ODD",
        "--json",
        "--end",
        "0.1",
    ]);
    let first: Json = serde_json::from_str(j.lines().next().unwrap()).unwrap();
    assert_eq!(first["value"], "NaN");
    assert_eq!(first["src_aux"], "aux:1");
}
