//! pFoxglove over real processes: the bench mission with the bridge, Foxglove's own client
//! library (@foxglove/ws-protocol over npm ws) and headless Chromium on the map page; a
//! viewer that never reads; a recorded mission replayed live.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use e2e_tests::{
    bench_mission, bin_dir, free_port, launch_mission, temp_dir, wait_for_port, workspace,
};
use serde_json::Value as Json;

#[path = "../../crates/moos-mcap/tests/support/reference_readers.rs"]
#[allow(dead_code)]
mod reference_readers;

/// The bench mission with pFoxglove on its own ports: (mission, DB port, ws port, map port).
fn live_mission(dir: &Path, edit: impl Fn(String) -> String) -> (PathBuf, u16, u16, u16) {
    let (db, ws, map) = (free_port(), free_port(), free_port());
    let m = bench_mission(dir, db, |t| {
        let t = t.replace(
            "  Run = pLogMCAP  @ NewConsole = false",
            "  Run = pLogMCAP  @ NewConsole = false\n  Run = pFoxglove @ NewConsole = false",
        );
        edit(format!(
            "{t}\nProcessConfig = pFoxglove\n{{\n  AppTick = 20\n  bind = 127.0.0.1:{ws}\n  map_bind = 127.0.0.1:{map}\n}}\n"
        ))
    });
    (m, db, ws, map)
}

/// How many obstacles the bench mission's obstacle file holds (one per `kind = spec` line).
fn bench_obstacle_count() -> usize {
    std::fs::read_to_string(workspace().join("mission/bench_obstacles.txt"))
        .unwrap()
        .lines()
        .filter(|l| l.contains('=') && !l.trim_start().starts_with("//"))
        .count()
}

fn js(script: &str) -> PathBuf {
    workspace().join("crates/moos-mcap/tests/js").join(script)
}

/// One variable as `moos-scope --once` reads it from the DB: (MOOS time, source, value).
fn scope_once(db: u16, var: &str) -> (f64, String, String) {
    let out = Command::new(bin_dir().join("moos-scope"))
        .args([
            "--once",
            &format!("--moos_port={db}"),
            "--moos_name=live-test-scope",
            var,
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let row = text
        .lines()
        .find(|l| l.split_whitespace().next() == Some(var))
        .unwrap_or_else(|| panic!("moos-scope shows no {var}:\n{text}"));
    let cols: Vec<&str> = row.split_whitespace().collect();
    // VARIABLE  TYPE  SOURCE  TIME  COMMUNITY  VALUE
    let time = cols
        .iter()
        .find_map(|c| c.parse::<f64>().ok().filter(|t| *t > 1e9))
        .unwrap_or_else(|| panic!("no MOOS time in {row:?}"));
    (time, row.to_string(), cols[1].trim_matches('"').to_string())
}

#[test]
fn foxglove_client_sees_the_bus_live_and_posts_through_the_allow_list() {
    let dir = temp_dir("live-client");
    let (mission, db, ws, _) = live_mission(&dir, |t| t);
    let mut l = launch_mission(&mission, &dir, "900", &[]);
    wait_for_port(ws, Duration::from_secs(30));
    // the client posts DEPLOY=false 1.5 s after subscribing; read NAV_X from the DB meanwhile
    let mut scope = None;
    let r = with_client(ws, 7, true, || {
        std::thread::sleep(Duration::from_millis(800));
        scope = Some(scope_once(db, "NAV_X"));
    });
    let (scope_t, scope_row, scope_x) = scope.unwrap();
    assert_eq!(r["subprotocol"], "foxglove.sdk.v1");
    let chans = r["channels"].as_array().unwrap();
    let chan = |t: &str| {
        chans
            .iter()
            .find(|c| c["topic"] == t)
            .unwrap_or_else(|| panic!("{t} not advertised: {chans:?}"))
    };
    for (t, schema) in [
        ("/NAV_X", "moos.Double"),
        ("/DCF_STATUS", "moos.String"),
        ("/nav/pose", "foxglove.PoseInFrame"),
        ("/nav/path", "foxglove.PosesInFrame"),
        ("/nav/fix", "foxglove.LocationFix"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/log", "foxglove.Log"),
    ] {
        let c = chan(t);
        assert_eq!(c["schemaName"], schema, "{t}");
        assert_eq!(c["encoding"], "json", "{t}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{t}");
        assert_eq!(c["schema_parses"], true, "{t}");
    }
    // live NAV_X, and the value moos-scope read from the DB among them
    let nav: Vec<(f64, f64)> = r["nav_x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    assert!(nav.len() > 50, "{} NAV_X in 7 s", nav.len());
    let (x, _) = nav
        .iter()
        .min_by(|a, b| (a.1 - scope_t).abs().total_cmp(&(b.1 - scope_t).abs()))
        .unwrap();
    let same_time = nav.iter().any(|(_, t)| (t - scope_t).abs() < 0.0015);
    assert!(
        same_time,
        "moos-scope's NAV_X at {scope_t} not among the client's: {scope_row}"
    );
    let shown: f64 = scope_x.parse().unwrap();
    assert!(
        (x - shown).abs() < 1e-3,
        "client {x}, moos-scope {shown} ({scope_row})"
    );
    // the scene: the bench obstacles, checked against Foxglove's schemas like every pose
    assert!(r["checked"]["/scene"].as_u64().unwrap() >= 1, "{r}");
    assert!(r["checked"]["/nav/pose"].as_u64().unwrap() > 50, "{r}");
    assert_eq!(r["schema_errors"], serde_json::json!([]), "{r}");
    let obstacles = bench_obstacle_count();
    let in_scene = r["scene_entities"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e.as_str().unwrap().starts_with("obstacle/"))
        .count();
    assert_eq!(in_scene, obstacles, "{r}");
    // DEPLOY=false reached the bus and stopped the vehicle; DESIRED_SPEED=5 was refused
    assert_eq!(r["deploy_posted"], true);
    let refused = r["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .any(|s| s["message"].as_str().unwrap().contains("DESIRED_SPEED") && s["level"] == 2);
    assert!(refused, "no refusal of DESIRED_SPEED: {r}");
    let (_, deploy_row, deploy) = scope_once(db, "DEPLOY");
    assert_eq!(deploy, "false", "{deploy_row}");
    assert!(deploy_row.contains("pFoxglove"), "{deploy_row}");
    let (_, speed_row, _) = scope_once(db, "DESIRED_SPEED");
    assert!(!speed_row.contains("pFoxglove"), "{speed_row}");
    let s0 = scope_once(db, "NAV_SPEED").2.parse::<f64>().unwrap();
    assert!(
        s0 < 0.05,
        "the vehicle still moves at {s0} m/s after DEPLOY=false"
    );
    assert!(
        !std::fs::read_to_string(dir.join("trajectory.csv"))
            .unwrap()
            .is_empty(),
        "the run wrote its trajectory"
    );
    l.terminate();
    l.wait_for(Duration::from_secs(20));
}

#[test]
fn map_page_draws_the_vehicle_and_the_obstacles_in_chromium() {
    let dir = temp_dir("live-map");
    // slower, so the page has the run to draw for a while
    let (mission, db, ws, map) =
        live_mission(&dir, |t| e2e_tests::replace_key(&t, "MOOSTimeWarp", "4"));
    let mut l = launch_mission(&mission, &dir, "900", &[]);
    wait_for_port(map, Duration::from_secs(30));
    wait_for_port(ws, Duration::from_secs(30));
    // a few seconds into the run, so there is a trail
    std::thread::sleep(Duration::from_secs(3));
    let artifacts = workspace().join("target/e2e-artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    let shot = artifacts.join("live-map.png");
    let _ = std::fs::remove_file(&shot);
    let out = Command::new(reference_readers::node())
        .arg(js("map_page.mjs"))
        .arg(format!("http://127.0.0.1:{map}/"))
        .arg(&shot)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "map_page.mjs failed (is Debian's chromium installed? scripts/setup-browser.sh):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Json = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["drawn"], true, "{r}");
    assert_eq!(r["errors"], serde_json::json!([]), "{r}");
    let obstacles = bench_obstacle_count();
    assert_eq!(r["obstacles"].as_u64().unwrap() as usize, obstacles, "{r}");
    assert_eq!(r["vehicle"], 1, "{r}");
    assert!(r["trail_points"].as_u64().unwrap() >= 2, "{r}");
    assert!(r["waypoints"].as_u64().unwrap() >= 2, "{r}");
    assert_eq!(r["command"], 1, "the commanded heading: {r}");
    assert!(
        r["panel"]["conn"].as_str().unwrap().starts_with("live"),
        "{r}"
    );
    assert!(
        r["panel"]["speed"].as_str().unwrap().ends_with("m/s"),
        "{r}"
    );
    assert!(
        r["panel"]["navage"].as_str().unwrap().ends_with("s ago"),
        "{r}"
    );
    // the depth from NAV_DEPTH (the bench mission is at the surface)
    assert!(r["panel"]["depth"].as_str().unwrap().ends_with(" m"), "{r}");
    // the panel keeps every value inside its edge: DCF_STATUS one key=value a line
    assert!(r["dcf_lines"].as_u64().unwrap() >= 5, "{r}");
    assert_eq!(r["overflowing"], serde_json::json!([]), "{r}");
    assert_eq!(r["panel_scrolls_sideways"], false, "{r}");
    // the picture is a real PNG of the page's size
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 1200);
    // STOP went through the allow-list to the bus
    assert!(
        r["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("DEPLOY=false")),
        "{r}"
    );
    let (_, row, deploy) = scope_once(db, "DEPLOY");
    assert_eq!(deploy, "false", "{row}");
    l.terminate();
    l.wait_for(Duration::from_secs(20));
}

/// Runs the Foxglove client script against `ws` for `secs`; `during` runs once it has
/// subscribed (or, with `subscribed = false`, once it has started: a channel it wants may not
/// be there yet). Returns its JSON.
fn with_client(ws: u16, secs: u32, subscribed: bool, during: impl FnOnce()) -> Json {
    let mut client = Command::new(reference_readers::node())
        .arg(js("live_client.mjs"))
        .arg(format!("ws://127.0.0.1:{ws}"))
        .arg(secs.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(client.stderr.take().unwrap());
    let mut line = String::new();
    let start = Instant::now();
    while subscribed && !line.contains("subscribed") {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "the client ended before subscribing"
        );
        assert!(start.elapsed() < Duration::from_secs(30));
    }
    if !subscribed {
        std::thread::sleep(Duration::from_millis(1000));
    }
    during();
    let out = client.wait_with_output().unwrap();
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "client output: {e}: {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// A community of its own with only a DB and pFoxglove: (mission, DB, ws port, processes).
fn bare_community(dir: &Path, extra: &str) -> (PathBuf, u16, u16, Vec<e2e_tests::Proc>) {
    let (db, ws) = (free_port(), free_port());
    let mission = dir.join("live.moos");
    std::fs::write(
        &mission,
        format!(
            "ServerHost = localhost\nServerPort = {db}\nCommunity = auv1\nMOOSTimeWarp = 1\n\n\
             ProcessConfig = pFoxglove\n{{\n  AppTick = 20\n  bind = 127.0.0.1:{ws}\n  map_bind = off\n\
             \x20 obstacle_file = {}\n{extra}\n}}\n",
            workspace().join("mission/bench_obstacles.txt").display()
        ),
    )
    .unwrap();
    let m = mission.display().to_string();
    let dbp = e2e_tests::Proc::start("moosdb-lite", &[&m], dir);
    wait_for_port(db, Duration::from_secs(20));
    let fx = e2e_tests::Proc::start("pFoxglove", &[&m], dir);
    wait_for_port(ws, Duration::from_secs(20));
    (mission, db, ws, vec![fx, dbp])
}

#[test]
fn a_recorded_mission_replayed_into_a_live_db_is_seen_live() {
    let dir = temp_dir("live-replay");
    // record a bench mission (pLogMCAP is in it)
    let mission = bench_mission(&dir, free_port(), |t| t);
    let mut l = launch_mission(&mission, &dir, "900", &[]);
    assert!(
        l.wait_for(Duration::from_secs(120)).success(),
        "{}",
        l.output()
    );
    let log = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .expect("the bench mission's log");
    let f = moos_mcap::reader::LogFile::open(&log).unwrap();
    let logged: Vec<f64> = f
        .moos_messages()
        .filter_map(|(_, m)| m.ok())
        .filter(|m| m.key.as_ref() == b"NAV_X")
        .map(|m| m.dval)
        .collect();
    assert!(logged.len() > 100);
    // replay it into a fresh DB with pFoxglove, a client watching
    let replay_dir = dir.join("replay");
    std::fs::create_dir_all(&replay_dir).unwrap();
    let (_m, db, ws, _procs) = bare_community(&replay_dir, "");
    let mut replay = None;
    let r = with_client(ws, 10, false, || {
        replay = Some(e2e_tests::Proc::start(
            "moos-mcap",
            &[
                "replay",
                &log.display().to_string(),
                "--warp",
                "4",
                "--moos_port",
                &db.to_string(),
                "--exclude-var",
                "DB_*",
            ],
            &replay_dir,
        ));
    });
    let nav: Vec<f64> = r["nav_x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[0].as_f64().unwrap())
        .filter(|v| *v != -1.0)
        .collect();
    assert!(nav.len() > 50, "{} NAV_X seen live: {r}", nav.len());
    // the values seen live are a run of the recorded ones, in the recorded order (the client
    // subscribes to /NAV_X once the replay has brought it, so it may miss the first few)
    let run = (0..logged.len().saturating_sub(nav.len() - 1))
        .any(|s| logged[s..s + nav.len()] == nav[..]);
    assert!(
        run,
        "the live NAV_X are not a run of the recorded ones: {nav:?}"
    );
    assert!(r["checked"]["/nav/pose"].as_u64().unwrap() > 50, "{r}");
    assert_eq!(r["schema_errors"], serde_json::json!([]), "{r}");
    let contacts = r["scene_entities"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e.as_str().unwrap().starts_with("contact/"))
        .count();
    assert!(
        contacts > 0,
        "the recorded sonar contacts are in the live scene: {r}"
    );
}

fn rss_kib(pid: i32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_viewer_that_never_reads_holds_up_nobody_and_costs_bounded_memory() {
    use moos_lite::client::{Client, ClientConfig, Event};
    use tokio::io::AsyncWriteExt;
    let dir = temp_dir("live-stalled");
    let (_m, db, ws, procs) = bare_community(&dir, "  message_backlog_size = 256");
    let fx_pid = procs[0].pid();
    let (poster, _pm) = Client::start(ClientConfig::new("poster").server("127.0.0.1", db)).unwrap();
    poster.wait_connected().await.unwrap();
    let (sub, mut mail) =
        Client::start(ClientConfig::new("watcher").server("127.0.0.1", db)).unwrap();
    sub.wait_connected().await.unwrap();
    sub.register("X", 0.0).await.unwrap();
    poster.notify("X", 0.0).await.unwrap();
    poster.notify("PAD", "").await.unwrap();
    // let pFoxglove make their channels before the viewer subscribes
    tokio::time::sleep(Duration::from_millis(500)).await;
    // a viewer that says hello, subscribes to everything it is told of, and never reads again:
    // a hand-written WebSocket handshake and one masked subscribe frame per channel id 1..64
    let mut stalled = tokio::net::TcpStream::connect(("127.0.0.1", ws))
        .await
        .unwrap();
    stalled
        .write_all(
            format!(
                "GET / HTTP/1.1\r\nHost: 127.0.0.1:{ws}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
                 Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
                 Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            )
            .as_bytes(),
        )
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let subs: Vec<Json> = (1..=64)
        .map(|i| serde_json::json!({"id": i, "channelId": i}))
        .collect();
    let body = serde_json::json!({"op": "subscribe", "subscriptions": subs}).to_string();
    let mut frame = vec![0x81u8, 0xfe];
    frame.extend_from_slice(&(body.len() as u16).to_be_bytes());
    let mask = [1u8, 2, 3, 4];
    frame.extend_from_slice(&mask);
    frame.extend(body.bytes().enumerate().map(|(i, b)| b ^ mask[i % 4]));
    stalled.write_all(&frame).await.unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    while mail.try_recv().is_some() {}
    let rss0 = rss_kib(fx_pid);
    // 40 000 messages of 1 KiB: many times what the viewer's queue (256) and its socket hold
    let pad = "p".repeat(1000);
    let n = 40_000usize;
    let mut got = 0usize;
    let deadline = Instant::now() + Duration::from_secs(120);
    // paced at 5 000 of each a second (8 s), a rate the bus itself carries without loss
    let post = async {
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        for i in 0..n {
            if i % 50 == 0 {
                tick.tick().await;
            }
            poster.notify("X", i as f64 + 1.0).await.unwrap();
            poster.notify("PAD", pad.as_str()).await.unwrap();
        }
    };
    let watch = async {
        while got < n && Instant::now() < deadline {
            if let Ok(Some(Event::Mail(m))) =
                tokio::time::timeout(Duration::from_secs(5), mail.recv()).await
                && m.key.as_ref() == b"X"
                && m.dval >= 1.0
            {
                got += 1;
            }
        }
    };
    tokio::join!(post, watch);
    // the bus delivered every message to its other subscriber
    assert_eq!(got, n, "the watcher got {got} of {n}");
    let rss1 = rss_kib(fx_pid);
    // the viewer's queue holds 256 messages: what it costs stays far below what was sent (80 MB)
    assert!(
        rss1 < rss0 + 16 * 1024,
        "pFoxglove grew from {rss0} KiB to {rss1} KiB with a viewer that never reads"
    );
    // and pFoxglove still serves a viewer that does read
    let r = with_client(ws, 3, false, || {});
    assert_eq!(r["subprotocol"], "foxglove.sdk.v1");
    assert!(
        r["channels"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["topic"] == "/X"),
        "{r}"
    );
    drop(stalled);
}
