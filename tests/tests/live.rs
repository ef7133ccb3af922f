//! pFoxglove over real processes: the bench mission with the bridge, Foxglove's own client
//! library (@foxglove/ws-protocol over npm ws) and headless Chromium on the map page; a
//! viewer that never reads; a recorded mission replayed live.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use e2e_tests::{
    Proc, bench_mission, bin_dir, free_port, launch_mission, temp_dir, wait_for_port, workspace,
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
    let node = reference_readers::node();
    let mut client = Command::new(&node)
        .arg(js("live_client.mjs"))
        .arg(format!("ws://127.0.0.1:{ws}"))
        .arg("7")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(client.stderr.take().unwrap());
    let mut line = String::new();
    let start = Instant::now();
    while !line.contains("subscribed") {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "the client ended before subscribing"
        );
        assert!(start.elapsed() < Duration::from_secs(30));
    }
    // the client posts DEPLOY=false 1.5 s after subscribing; read NAV_X from the DB meanwhile
    std::thread::sleep(Duration::from_millis(800));
    let (scope_t, scope_row, scope_x) = scope_once(db, "NAV_X");
    let out = client.wait_with_output().unwrap();
    let r: Json = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "client output: {e}: {}",
            String::from_utf8_lossy(&out.stdout)
        )
    });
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
    let obstacles = std::fs::read_to_string(workspace().join("mission/bench_obstacles.txt"))
        .unwrap()
        .lines()
        .filter(|l| l.contains('=') && !l.trim_start().starts_with("//"))
        .count();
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
    let obstacles = std::fs::read_to_string(workspace().join("mission/bench_obstacles.txt"))
        .unwrap()
        .lines()
        .filter(|l| l.contains('=') && !l.trim_start().starts_with("//"))
        .count();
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

#[allow(dead_code)]
fn keep(_: Proc) {}
