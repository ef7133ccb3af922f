//! pLogMCAP and moos-mcap over real processes: a bench mission recorded by the launcher, read
//! by the Python and the Foxglove app's (@mcap/core) readers, replayed into a fresh server at
//! warp 1 and 10, replayed through the guidance; a logger killed with SIGKILL.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use e2e_tests::{Proc, bench_mission, bin_dir, free_port, launch_mission, temp_dir, wait_for_port};
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::wire::Message;
use moos_mcap::reader::LogFile;
use moos_mcap::replay::{Filters, Window, select};

#[path = "../../crates/moos-mcap/tests/support/reference_readers.rs"]
mod reference_readers;
use reference_readers::{derived_checked, reference_read};

/// The tests that load the machine (a writer at 200 Hz measured for what it loses, the disk
/// tests' 300 kB/s into a small file system) run one at a time.
static HEAVY: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    v.sort();
    v
}

/// The bench mission through the launcher, once for this file's tests: (mission, log), in a
/// folder of the build's own (a static is never dropped: a scratch folder would be left behind).
fn bench_log() -> &'static (PathBuf, PathBuf) {
    static LOG: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    LOG.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("e2e-mcap-bench");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mission = bench_mission(&dir, free_port(), |t| t);
        let mut l = launch_mission(&mission, &dir, "900", &[]);
        let status = l.wait_for(Duration::from_secs(120));
        assert!(status.success(), "launcher failed:\n{}", l.output());
        let logs = mcap_files(&dir);
        assert_eq!(
            logs.len(),
            1,
            "one log per run in {}: {logs:?}",
            dir.display()
        );
        (mission, logs[0].clone())
    })
}

#[test]
fn the_bench_log_is_complete_and_the_reference_readers_find_the_same_messages() {
    let (mission, log) = bench_log();
    let name = log.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.starts_with("bench_2") && name.len() == "bench_YYYYMMDD_HHMMSS.mcap".len(),
        "{name}"
    );
    let f = LogFile::open(log).unwrap();
    assert!(f.complete, "{:?}", f.damage);
    let py = reference_read(log);
    assert_eq!(
        py["summary"]["message_count"].as_u64().unwrap() as usize,
        f.messages.len()
    );
    let pm = py["messages"].as_array().unwrap();
    assert_eq!(pm.len(), f.messages.len());
    for (p, o) in pm.iter().zip(&f.messages) {
        assert_eq!(
            (
                p[0].as_u64().unwrap(),
                p[1].as_u64().unwrap(),
                p[2].as_u64().unwrap(),
                p[3].as_u64().unwrap()
            ),
            (
                o.channel as u64,
                o.sequence as u64,
                o.log_time,
                o.publish_time
            )
        );
    }
    // The whole mission is in it, with its sources, and the logger said where it writes.
    let msgs: Vec<Message> = f.moos_messages().map(|(_, m)| m.unwrap()).collect();
    let has = |k: &str, s: &str| msgs.iter().any(|m| m.key_str() == k && m.src_str() == s);
    assert!(
        has("NAV_X", "uSimAUV")
            && has("DESIRED_SPEED", "pGuideDCF")
            && has("DB_TIME", "MOOSDB_auv1")
    );
    assert!(
        msgs.iter()
            .any(|m| m.key_str() == "DCF_COMPLETE" && m.sval_str() == "true")
    );
    let file = msgs
        .iter()
        .find(|m| m.key_str() == "MCAP_FILE")
        .expect("MCAP_FILE announced");
    assert_eq!(
        Path::new(file.sval_str().as_ref()),
        std::path::absolute(log).unwrap()
    );
    assert!(msgs.iter().any(|m| m.key_str() == "LOGGER_DIRECTORY"));
    assert_eq!(
        f.mission_text().unwrap(),
        std::fs::read_to_string(mission).unwrap()
    );
    let meta = f.moos_metadata().unwrap();
    assert_eq!(meta["community"], "auv1");
    assert_eq!(meta["time_warp"], "10");
    let topics: Vec<&str> = f.channels.values().map(|c| c.topic.as_str()).collect();
    for t in ["/nav/pose", "/nav/path", "/nav/fix", "/log"] {
        assert!(topics.contains(&t), "{t}");
    }
    // Every message of the derived channels was checked against Foxglove's own schema.
    for (t, schema, n, checked) in derived_checked(&py, &f) {
        assert_eq!(checked, n, "{t}: messages checked against {schema}");
        assert!(n > 0 || t == "/log", "{t} has no message");
    }
    assert!(
        f.messages
            .iter()
            .filter(|m| &*m.topic == "/nav/fix")
            .count()
            > 100
    );
}

/// `moos-mcap to-alog` of a live log (warp 10) writes pLogger's header: the real wall-clock
/// date the log opened (not one built from warped MOOS time), the logger's start in MOOS time,
/// and times with five decimals.
#[test]
fn to_alog_of_a_live_log_has_ploggers_header_with_the_real_date() {
    let (_, log) = bench_log();
    let alog = log.with_extension("alog");
    let out = Command::new(bin_dir().join("moos-mcap"))
        .args(["to-alog", log.to_str().unwrap(), alog.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&alog).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let rule = "%".repeat(59);
    assert_eq!(lines[0], rule);
    assert!(lines[1].starts_with("%% LOG FILE:       "), "{}", lines[1]);
    assert!(lines[2].starts_with("%% FILE OPENED ON  "), "{}", lines[2]);
    assert!(lines[3].starts_with("%% LOGSTART        "), "{}", lines[3]);
    assert_eq!(lines[4], rule);
    // the date is today's, from the wall clock
    let opened = lines[2].trim_start_matches("%% FILE OPENED ON  ");
    let year: i64 = opened.rsplit(' ').next().unwrap().parse().unwrap();
    let now_year = 1970 + (moos_lite::local_time::unix_now() / (365.2425 * 86_400.0)) as i64;
    assert!((year - now_year).abs() <= 1, "{opened}");
    // LOGSTART is MOOS time, warped: about 10 x the Unix time at warp 10
    let logstart: f64 = lines[3][19..].trim().parse().unwrap();
    let ratio = logstart / moos_lite::local_time::unix_now();
    assert!((ratio - 10.0).abs() < 0.01, "LOGSTART {logstart}");
    assert_eq!(
        &lines[3][19..].len(),
        &20,
        "LOGSTART in 20 columns: {}",
        lines[3]
    );
    // every entry's time has five decimals, in 15 columns; the only lines that are not entries
    // continue DB_VARSUMMARY's value (one line per variable), as in pLogger's files
    let mut key = "";
    let mut continued = 0;
    for l in &lines[5..] {
        if !l.starts_with(|c: char| c.is_ascii_digit()) {
            assert_eq!(key, "DB_VARSUMMARY", "a line that continues a value: {l}");
            continued += 1;
            continue;
        }
        let t = l.split(' ').next().unwrap();
        assert_eq!(t.split('.').nth(1).map(str::len), Some(5), "{l}");
        assert!(l.len() > 16 && l.as_bytes()[15] == b' ', "{l}");
        key = l.split_whitespace().nth(1).unwrap();
    }
    assert!(continued > 0, "DB_VARSUMMARY spans lines");
    // and it reads back, every value as the log holds it
    let (h, e) = moos_mcap::alog::parse(&text).unwrap();
    assert_eq!(h.logstart, logstart);
    assert!(e.iter().any(|e| e.key == "DCF_COMPLETE"));
    let logged: Vec<String> = LogFile::open(log)
        .unwrap()
        .moos_messages()
        .map(|(_, m)| m.unwrap())
        .filter(|m| m.key_str() == "DB_VARSUMMARY")
        .map(|m| m.sval_str().into_owned())
        .collect();
    let read: Vec<String> = e
        .iter()
        .filter(|e| e.key == "DB_VARSUMMARY")
        .map(|e| match &e.value {
            moos_mcap::alog::AlogValue::String(s) => s.clone(),
            v => panic!("{v:?}"),
        })
        .collect();
    assert!(!logged.is_empty());
    assert_eq!(read, logged);
}

#[test]
fn the_guidance_replay_reproduces_its_own_recording_and_shows_a_changed_parameter() {
    let (_, log) = bench_log();
    let dir = log.parent().unwrap();
    let reg = dir.join("regression.mcap.out");
    let exe = bin_dir().join("pGuideDCF");
    let first = Command::new(&exe)
        .args([
            "--replay",
            log.to_str().unwrap(),
            "--json",
            "--record",
            reg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&first.stdout).expect("JSON report");
    assert!(j["ticks"].as_u64().unwrap() > 300, "{j}");
    // The live log (pLogMCAP's, of real processes): pGuideDCF's DCF_TICK markers say what each
    // tick had, so its commands are reproduced bit for bit.
    assert_eq!(j["ticks_from"], "DCF_TICK", "{j}");
    assert_eq!(j["mark_mismatches"], 0, "{j}");
    assert_eq!(j["marks_not_found"], 0, "{j}");
    assert_eq!(j["divergent_ticks"], 0, "{j}");
    assert_eq!(j["exact"], true, "{j}");
    assert!(first.status.success(), "{j}");
    let again = Command::new(&exe)
        .args(["--replay", reg.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    let j2: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert!(again.status.success(), "{j2}");
    assert_eq!(j2["exact"], true, "{j2}");
    assert_eq!(j2["divergent_ticks"], 0);
    assert_eq!(j2["ticks"], j["ticks"]);
    assert_eq!(j2["inputs"], j["inputs"]);
    assert_eq!(j2["ticks_from"], "DCF_TICK", "{j2}");
    assert_eq!(j2["mark_mismatches"], 0, "{j2}");
    let changed = Command::new(&exe)
        .args([
            "--replay",
            reg.to_str().unwrap(),
            "--json",
            "--set",
            "max_speed=2.0",
        ])
        .output()
        .unwrap();
    let j3: serde_json::Value = serde_json::from_slice(&changed.stdout).unwrap();
    assert_eq!(changed.status.code(), Some(1), "{j3}");
    assert!(j3["divergent_ticks"].as_u64().unwrap() > 0, "{j3}");
    assert_eq!(j3["first_diffs"][0]["key"], "DESIRED_SPEED", "{j3}");
}

/// Replays a window of the bench log into a fresh server and checks what a subscriber gets:
/// the same messages (key, source, source aux, value) in the same order, each within
/// `tolerance` of its recorded time offset divided by the warp. Returns the worst error.
async fn replay_and_compare(
    warp: f64,
    exclude_sources: &[&str],
    tolerance: Duration,
) -> (usize, f64) {
    let (_, log) = bench_log();
    let dir = temp_dir("mcap-replay");
    let port = free_port();
    let mission = dir.join("replay.moos");
    std::fs::write(
        &mission,
        format!("ServerPort = {port}\nCommunity = replay\n"),
    )
    .unwrap();
    let _db = Proc::start("moosdb-lite", &[mission.to_str().unwrap()], &dir);
    wait_for_port(port, Duration::from_secs(10));
    let (sub, mut mail) =
        Client::connect(ClientConfig::new("subscriber").server("127.0.0.1", port))
            .await
            .unwrap();
    sub.register_wildcard("*", "*", 0.0).await.unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    while mail.try_recv().is_some() {}

    let window = Window {
        start: Some(20.0),
        end: Some(30.0),
    };
    let filters = Filters {
        exclude_sources: exclude_sources.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    };
    let (_, want) = select(&LogFile::open(log).unwrap(), &filters, &window).unwrap();
    assert!(!want.is_empty());

    let mut args = vec![
        "replay".to_string(),
        log.display().to_string(),
        "--warp".into(),
        warp.to_string(),
        "--start".into(),
        "20".into(),
        "--end".into(),
        "30".into(),
        "--moos_host".into(),
        "127.0.0.1".into(),
        "--moos_port".into(),
        port.to_string(),
    ];
    for s in exclude_sources {
        args.push("--exclude-source".into());
        args.push(s.to_string());
    }
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut rp = Proc::start("moos-mcap", &argv, &dir);
    let mut got: Vec<(Instant, Message)> = Vec::new();
    let mut playback: Vec<f64> = Vec::new();
    let mut ended: Option<Instant> = None;
    loop {
        if ended.is_none() && rp.child.try_wait().unwrap().is_some() {
            ended = Some(Instant::now());
        }
        if ended.is_some_and(|t| t.elapsed() > Duration::from_millis(500)) {
            break;
        }
        if let Ok(Some(Event::Mail(m))) =
            tokio::time::timeout(Duration::from_millis(20), mail.recv()).await
        {
            let src = m.src_str();
            if src == "uPlayback" && m.key_str() == "PLAYBACK_DB_TIME" {
                playback.push(m.dval);
                continue;
            }
            if src.starts_with("MOOSDB_replay") || src == "uPlayback" || src == "subscriber" {
                continue; // the fresh DB's own variables and PLAYBACK_DB_TIME
            }
            got.push((Instant::now(), m));
        }
    }
    let st = rp.wait_for(Duration::from_secs(5));
    assert!(st.success(), "{}", rp.output());

    let ident = |m: &Message| {
        (
            m.key.clone(),
            m.src.clone(),
            m.src_aux.clone(),
            m.data_type,
            m.dval.to_bits(),
            m.sval.clone(),
        )
    };
    assert_eq!(
        got.len(),
        want.len(),
        "every message of the window once (warp {warp})"
    );
    for (i, ((_, g), w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(ident(g), ident(w), "message {i} (warp {warp})");
    }
    for s in exclude_sources {
        assert!(!got.iter().any(|(_, m)| m.src_str() == *s));
    }
    // PLAYBACK_DB_TIME follows the recorded time, ending at the last message's.
    assert!(!playback.is_empty());
    let latest = want
        .iter()
        .map(|m| m.time)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        playback.windows(2).all(|w| w[0] <= w[1]),
        "PLAYBACK_DB_TIME went back: {playback:?}"
    );
    assert!(playback.iter().all(|t| *t >= want[0].time && *t <= latest));
    assert_eq!(*playback.last().unwrap(), latest);
    // Timing: offsets from the first message, against the recorded ones / warp (a message is
    // never sent before the one logged before it).
    let t0 = want[0].time;
    let a0 = got[0].0;
    let mut due = 0.0f64;
    let mut worst = 0.0f64;
    for ((at, _), w) in got.iter().zip(&want) {
        due = due.max((w.time - t0) / warp);
        let err = (at.duration_since(a0).as_secs_f64() - due).abs();
        worst = worst.max(err);
    }
    assert!(
        worst <= tolerance.as_secs_f64(),
        "warp {warp}: a message {:.1} ms off its recorded time (tolerance {tolerance:?})",
        worst * 1e3
    );
    (got.len(), worst)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replay_with_the_sim_and_the_guidance_filtered_out_keeps_order_and_timing_at_warp_1_and_10()
 {
    // 10 s of recorded MOOS time: 10 s at warp 1, 1 s at warp 10. Tolerance 50 ms of wall
    // time per message, relative to the first (debug build, two shared cores).
    let tol = Duration::from_millis(50);
    let (n1, e1) = replay_and_compare(1.0, &["uSimAUV", "pGuideDCF"], tol).await;
    let (n10, e10) = replay_and_compare(10.0, &["uSimAUV", "pGuideDCF"], tol).await;
    assert_eq!(n1, n10);
    // The new-guidance case: everything but the recorded guidance, the sim's stream included.
    // 2000 messages in 1 s, in bursts of 20 at one MOOS time: 100 ms.
    let (n, e) = replay_and_compare(10.0, &["pGuideDCF"], Duration::from_millis(100)).await;
    assert!(n > 1000, "{n} messages");
    eprintln!(
        "replay timing: warp 1 {n1} messages worst {:.1} ms; warp 10 {n10} worst {:.1} ms; warp 10 with uSimAUV {n} worst {:.1} ms",
        e1 * 1e3,
        e10 * 1e3,
        e * 1e3
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_logger_killed_with_sigkill_loses_at_most_the_last_second_and_recover_completes_the_file()
{
    let _heavy = HEAVY.lock().await;
    let dir = temp_dir("mcap-kill");
    let port = free_port();
    let mission = dir.join("kill.moos");
    std::fs::write(
        &mission,
        format!(
            "ServerPort = {port}\nCommunity = kill\n\nProcessConfig = pLogMCAP\n{{\n  AppTick = 50\n  log_dir = {}\n  flush_period = 0.5\n}}\n",
            dir.display()
        ),
    )
    .unwrap();
    let m = mission.to_str().unwrap();
    let _db = Proc::start("moosdb-lite", &[m], &dir);
    wait_for_port(port, Duration::from_secs(10));
    let mut logger = Proc::start("pLogMCAP", &[m], &dir);
    let (c, mut mail) = Client::connect(ClientConfig::new("pCount").server("127.0.0.1", port))
        .await
        .unwrap();
    c.register("MCAP_FILE", 0.0).await.unwrap();
    let path = loop {
        match tokio::time::timeout(Duration::from_secs(20), mail.recv()).await {
            Ok(Some(Event::Mail(m))) if m.key_str() == "MCAP_FILE" => {
                break PathBuf::from(m.sval_str().into_owned());
            }
            Ok(Some(_)) => {}
            _ => panic!("no MCAP_FILE from pLogMCAP: {}", logger.output()),
        }
    };
    // An app's run warning, as its AppCast carries it, becomes a foxglove.Log entry.
    c.notify(
        "APPCAST",
        "proc=pFake!@#iter=1!@#node=kill!@#messages=!@#run_warning_total=2!@#run_warnings=2:sonar silent",
    )
    .await
    .unwrap();
    // 200 Hz for 3 s, then SIGKILL while still posting.
    let rate = 200.0;
    let start = Instant::now();
    let mut i = 0u64;
    while start.elapsed() < Duration::from_secs(3) {
        c.notify("COUNT", i as f64).await.unwrap();
        i += 1;
        tokio::time::sleep_until(tokio::time::Instant::from_std(
            start + Duration::from_secs_f64(i as f64 / rate),
        ))
        .await;
    }
    logger.kill9();
    let posted = i;

    let f = LogFile::open(&path).unwrap();
    assert!(!f.complete, "a killed writer leaves no footer");
    let counts: Vec<f64> = f
        .moos_messages()
        .map(|(_, m)| m.unwrap())
        .filter(|m| m.key_str() == "COUNT")
        .map(|m| m.dval)
        .collect();
    for (k, v) in counts.iter().enumerate() {
        assert_eq!(*v, k as f64, "whole messages, in order, none missing");
    }
    let logs: Vec<serde_json::Value> = f
        .messages
        .iter()
        .filter(|m| &*m.topic == "/log")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert!(
        logs.iter()
            .any(|l| l["name"] == "pFake" && l["level"] == 3 && l["message"] == "sonar silent"),
        "{logs:?}"
    );
    let lost = posted - counts.len() as u64;
    assert!(
        lost as f64 <= rate * 1.0,
        "{lost} of {posted} messages lost: more than the last second"
    );
    let out = dir.join("recovered.mcap");
    let st = Command::new(bin_dir().join("moos-mcap"))
        .args(["recover", path.to_str().unwrap(), out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let r = LogFile::open(&out).unwrap();
    assert!(r.complete && r.damage.is_none());
    assert_eq!(r.messages.len(), f.messages.len());
    let py = reference_read(&out);
    assert_eq!(
        py["summary"]["message_count"].as_u64().unwrap() as usize,
        f.messages.len()
    );
    eprintln!(
        "SIGKILL: {lost} of {posted} messages lost ({:.2} s at {rate} Hz)",
        lost as f64 / rate
    );
}

/// A tmpfs of `size` (mount's syntax, e.g. `8m`) on a fresh folder, unmounted when dropped. It
/// needs root, as CI here has: without it the test fails, saying so.
struct Tmpfs {
    dir: scratch::Scratch,
}

impl Tmpfs {
    fn mount(name: &str, size: &str) -> Tmpfs {
        let dir = temp_dir(name);
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&*dir)
            .output()
            .expect("mount");
        assert!(
            out.status.success(),
            "cannot mount a {size} tmpfs on {} (the disk tests need root): {}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        Tmpfs { dir }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&*self.dir).status();
    }
}

/// A client that posts `BULK` (1 kB of random text, 400 Hz: about 300 kB/s in the file
/// after compression) and `COUNT` (0, 1, 2, ... at 100 Hz) until told to stop; the last COUNT
/// posted is in the returned handle's value.
fn bulk_poster(
    c: moos_lite::client::Client,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> tokio::task::JoinHandle<u64> {
    tokio::spawn(async move {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let alphabet = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let start = Instant::now();
        let mut i = 0u64;
        let mut count = 0u64;
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            let s: String = (0..1024)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    alphabet[(x % 64) as usize] as char
                })
                .collect();
            let _ = c.notify("BULK", s).await;
            if i.is_multiple_of(4) {
                let _ = c.notify("COUNT", count as f64).await;
                count += 1;
            }
            i += 1;
            tokio::time::sleep_until(tokio::time::Instant::from_std(
                start + Duration::from_secs_f64(i as f64 / 400.0),
            ))
            .await;
        }
        count.saturating_sub(1)
    })
}

/// The latest APPCAST of pLogMCAP and the latest value of each of `keys`, read for `d`.
async fn read_for(
    mail: &mut moos_lite::client::MailReceiver,
    d: Duration,
    keys: &[&str],
    seen: &mut std::collections::HashMap<String, String>,
) {
    let end = tokio::time::Instant::now() + d;
    while let Ok(Some(ev)) = tokio::time::timeout_at(end, mail.recv()).await {
        let Event::Mail(m) = ev else { continue };
        let k = m.key_str().into_owned();
        if k == "APPCAST" && m.sval_str().contains("proc=pLogMCAP") {
            seen.insert(k, m.sval_str().into_owned());
        } else if keys.contains(&k.as_str()) {
            let v = match m.value() {
                Some(moos_lite::wire::Value::Double(d)) => d.to_string(),
                _ => m.sval_str().into_owned(),
            };
            seen.insert(k, v);
        }
    }
}

/// The logs of a folder with their sizes, oldest name first.
fn logs_in(dir: &Path) -> Vec<(PathBuf, u64)> {
    mcap_files(dir)
        .into_iter()
        .map(|p| {
            let n = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            (p, n)
        })
        .collect()
}

/// pLogMCAP on a logs-only mission on `dir`, with `extra` lines in its block; the DB and the
/// logger, and a client registered for what the tests read. The mission and the processes'
/// output are in `out`, off the file system under test.
async fn disk_bench(
    dir: &Path,
    out: &Path,
    name: &str,
    extra: &str,
) -> (
    Proc,
    Proc,
    moos_lite::client::Client,
    moos_lite::client::MailReceiver,
) {
    let port = free_port();
    let mission = out.join(format!("{name}.moos"));
    std::fs::write(
        &mission,
        format!(
            "ServerPort = {port}\nCommunity = disk\n\nProcessConfig = pLogMCAP\n{{\n  AppTick = 20\n  log_dir = {}\n  flush_period = 0.2\n  derived_channels = false\n{extra}}}\n",
            dir.display()
        ),
    )
    .unwrap();
    let m = mission.to_str().unwrap();
    let db = Proc::start("moosdb-lite", &[m], out);
    wait_for_port(port, Duration::from_secs(10));
    let logger = Proc::start("pLogMCAP", &[m], out);
    let (c, mail) = Client::connect(ClientConfig::new("uDiskTest").server("127.0.0.1", port))
        .await
        .unwrap();
    for k in ["MCAP_FILE", "PLOGMCAP_UNWRITTEN", "APPCAST", "ECHO"] {
        c.register(k, 0.0).await.unwrap();
    }
    c.notify(
        "APPCAST_REQ",
        "node=all,app=pLogMCAP,duration=60,key=uDiskTest,thresh=any",
    )
    .await
    .unwrap();
    (db, logger, c, mail)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_logger_rotates_keeps_its_space_and_stops_at_the_free_space_floor_without_stopping_the_bus()
 {
    let _heavy = HEAVY.lock().await;
    let fs = Tmpfs::mount("mcap-budget", "12m");
    let logs = fs.dir.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    // a file of another program in the folder: never deleted
    std::fs::write(logs.join("notes.txt"), b"not a log").unwrap();
    let out = temp_dir("mcap-budget-out");
    let (_db, mut logger, c, mut mail) = disk_bench(
        &logs,
        &out,
        "budget",
        "  rotate_size = 0.4\n  max_log_space = 0.0015\n  min_free_space = 4\n",
    )
    .await;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let poster = bulk_poster(c.clone(), stop.clone());
    let mut seen = std::collections::HashMap::new();
    // 1. Rotation and the cap: some 2 MB written in 7 s, 1.5 MB kept.
    read_for(&mut mail, Duration::from_secs(7), &["MCAP_FILE"], &mut seen).await;
    let files = logs_in(&logs);
    let total: u64 = files.iter().map(|(_, n)| n).sum();
    let current = PathBuf::from(&seen["MCAP_FILE"]);
    assert!(current.exists(), "the current file {current:?} is there");
    assert!(
        files.len() >= 2,
        "rotated at 0.4 MB: {files:?}\n{}",
        logger.output()
    );
    assert!(
        !files[0].0.ends_with("disk_") && total <= 1_500_000 + 450_000,
        "{total} bytes kept against a cap of 1.5 MB (and one file's growth between checks): {files:?}"
    );
    assert!(
        logs.join("notes.txt").exists(),
        "another program's file was deleted"
    );
    let out = logger.output();
    assert!(
        out.contains("(the logs' budget)"),
        "nothing deleted:\n{out}"
    );
    assert!(out.contains("rotated: logging to"), "{out}");
    // every file but the current one is closed (complete) and rotated whole
    for (p, _) in files.iter().filter(|(p, _)| *p != current) {
        let f = LogFile::open(p).unwrap();
        assert!(f.complete, "{p:?} closed at its rotation");
    }
    // 2. The floor: another program takes the room; the logger deletes its closed logs, then
    //    stops writing and counts what it cannot write; the bus goes on.
    let free_before = nix::sys::statvfs::statvfs(&*fs.dir).unwrap();
    let free_before = free_before.blocks_available() as u64 * free_before.fragment_size() as u64;
    let filler = fs.dir.join("filler.bin");
    // 1.5 MB left: under the 4 MB floor even once every closed log (at most 1.5 MB) is gone
    std::fs::write(&filler, vec![7u8; (free_before - 1_500_000) as usize]).unwrap();
    read_for(
        &mut mail,
        Duration::from_secs(4),
        &["MCAP_FILE", "PLOGMCAP_UNWRITTEN"],
        &mut seen,
    )
    .await;
    let unwritten: f64 = seen
        .get("PLOGMCAP_UNWRITTEN")
        .unwrap_or_else(|| {
            panic!(
                "no PLOGMCAP_UNWRITTEN under the floor:\n{}",
                logger.output()
            )
        })
        .parse()
        .unwrap();
    assert!(unwritten > 0.0);
    let cast = seen.get("APPCAST").expect("pLogMCAP's AppCast");
    assert!(
        cast.contains("NOT WRITING") && cast.contains("under min_free_space"),
        "{cast}"
    );
    assert!(
        cast.contains("messages not written"),
        "the run warning: {cast}"
    );
    assert_eq!(
        logs_in(&logs).len(),
        1,
        "only the current (closed) file left: {:?}",
        logs_in(&logs)
    );
    // the bus is untouched: a round trip through the DB
    c.notify("ECHO", "still here").await.unwrap();
    read_for(&mut mail, Duration::from_millis(500), &["ECHO"], &mut seen).await;
    assert_eq!(seen.get("ECHO").map(String::as_str), Some("still here"));
    assert!(
        logger.child.try_wait().unwrap().is_none(),
        "the logger died"
    );
    // 3. Room again: it opens a new file and writes on.
    std::fs::remove_file(&filler).unwrap();
    let before = seen["MCAP_FILE"].clone();
    read_for(&mut mail, Duration::from_secs(3), &["MCAP_FILE"], &mut seen).await;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let last_count = poster.await.unwrap();
    assert_ne!(
        seen["MCAP_FILE"], before,
        "no new file after the room came back"
    );
    logger.terminate();
    logger.wait_for(Duration::from_secs(10));
    // the files kept since: each closed whole, and together the last second's COUNTs in order
    let mut counts: Vec<f64> = Vec::new();
    for (p, _) in logs_in(&logs) {
        let f = LogFile::open(&p).unwrap();
        assert!(f.complete, "{p:?}");
        counts.extend(
            f.moos_messages()
                .map(|(_, m)| m.unwrap())
                .filter(|m| m.key_str() == "COUNT")
                .map(|m| m.dval),
        );
    }
    let tail: Vec<f64> = counts
        .iter()
        .copied()
        .filter(|c| *c as u64 + 100 > last_count)
        .collect();
    assert!(
        tail.len() >= 95 && tail.windows(2).all(|w| w[1] == w[0] + 1.0),
        "the last 100 COUNTs (of {last_count}) logged once there was room, in order: {} of them",
        tail.len()
    );
    eprintln!(
        "figures: {} files rotated at 0.4 MB, {total} bytes kept (cap 1.5 MB); under the 4 MB floor {unwritten} messages counted unwritten; the last {} COUNTs logged once there was room",
        files.len(),
        tail.len()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_keeps_the_logger_running_counts_what_it_lost_and_it_resumes_when_there_is_room()
 {
    let _heavy = HEAVY.lock().await;
    let fs = Tmpfs::mount("mcap-full", "6m");
    let logs = fs.dir.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let out = temp_dir("mcap-full-out");
    let (_db, mut logger, c, mut mail) = disk_bench(&logs, &out, "full", "").await;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let poster = bulk_poster(c.clone(), stop.clone());
    let mut seen = std::collections::HashMap::new();
    read_for(&mut mail, Duration::from_secs(2), &["MCAP_FILE"], &mut seen).await;
    let first = seen.get("MCAP_FILE").cloned().expect("MCAP_FILE");
    // another program fills the disk to the last byte
    let filler = fs.dir.join("filler.bin");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&filler).unwrap();
        let block = vec![7u8; 64 * 1024];
        while f.write_all(&block).is_ok() {}
        while f.write_all(&[7u8]).is_ok() {}
    }
    read_for(
        &mut mail,
        Duration::from_secs(4),
        &["PLOGMCAP_UNWRITTEN"],
        &mut seen,
    )
    .await;
    let unwritten: f64 = seen
        .get("PLOGMCAP_UNWRITTEN")
        .unwrap_or_else(|| panic!("no PLOGMCAP_UNWRITTEN on a full disk:\n{}", logger.output()))
        .parse()
        .unwrap();
    assert!(unwritten > 100.0, "{unwritten}");
    let cast = seen.get("APPCAST").expect("pLogMCAP's AppCast");
    assert!(cast.contains("NOT WRITING: cannot write"), "{cast}");
    assert!(
        logger.child.try_wait().unwrap().is_none(),
        "the logger died"
    );
    c.notify("ECHO", "still here").await.unwrap();
    read_for(&mut mail, Duration::from_millis(500), &["ECHO"], &mut seen).await;
    assert_eq!(seen.get("ECHO").map(String::as_str), Some("still here"));
    // room again
    std::fs::remove_file(&filler).unwrap();
    read_for(&mut mail, Duration::from_secs(3), &["MCAP_FILE"], &mut seen).await;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    poster.await.unwrap();
    let second = seen["MCAP_FILE"].clone();
    assert_ne!(
        second,
        first,
        "a new file once there was room:\n{}",
        logger.output()
    );
    logger.terminate();
    logger.wait_for(Duration::from_secs(10));
    // the first file, cut by the full disk, reads as far as it got; the second is whole
    let cut = LogFile::open(Path::new(&first)).unwrap();
    let whole = LogFile::open(Path::new(&second)).unwrap();
    assert!(whole.complete);
    let n_cut = cut.moos_messages().count();
    let n_whole = whole.moos_messages().count();
    assert!(
        n_cut > 100 && n_whole > 100,
        "{n_cut} and {n_whole} messages"
    );
    eprintln!(
        "figures: full disk: {unwritten} messages counted unwritten, {n_cut} in the cut file, {n_whole} in the one opened after"
    );
}
