//! Whole missions over real processes and sockets: the bench mission through the launcher,
//! a stalled extra client, a server killed and restarted mid-mission, stale navigation, and
//! a bad mission file.

use std::io::Write;
use std::time::{Duration, Instant};

use bytes::Bytes;
use e2e_tests::{
    Proc, bench_mission, bin_dir, free_port, launch_mission, mission_for_test, replace_key, report,
    temp_dir, wait_for_port, wait_mail,
};
use moos_lite::client::{Client, ClientConfig};
use moos_lite::wire::{Message, MsgType, Packet, banner_bytes};

/// The bench mission needs about 80-130 s of MOOS time; at warp 10 that is 8-13 s.
const MISSION_LIMIT: Duration = Duration::from_secs(120);

fn launch(mission: &std::path::Path, dir: &std::path::Path, extra: &[&str]) -> Proc {
    launch_mission(mission, dir, "900", extra)
}

fn assert_reached(mission: &std::path::Path, dir: &std::path::Path) -> serde_json::Value {
    let (status, summary, text) = report(mission, dir);
    assert!(status.success(), "mission-report: {text}");
    assert_eq!(summary["reached"], true, "{summary}");
    assert_eq!(summary["collided"], false, "{summary}");
    assert!(
        summary["min_clearance"].as_f64().unwrap() > 0.0,
        "{summary}"
    );
    summary
}

/// The rows of uSimAUV's trajectory file in `dir` (t, x, y, heading, speed, yaw rate,
/// clearance, depth, ...), a number that does not read as NaN.
fn trajectory_rows(dir: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join("trajectory.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// The least distance of the trajectory's positions from (x, y).
fn nearest(rows: &[Vec<f64>], x: f64, y: f64) -> f64 {
    rows.iter()
        .map(|r| ((r[1] - x).powi(2) + (r[2] - y).powi(2)).sqrt())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn bench_mission_through_the_launcher_reaches_its_waypoints() {
    let dir = temp_dir("bench");
    let mission = bench_mission(&dir, free_port(), |t| t);
    let mut l = launch(&mission, &dir, &[]);
    let status = l.wait_for(MISSION_LIMIT);
    let out = l.output();
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
    for name in ["[MOOSDB]", "[uSimAUV]", "[pGuideDCF]"] {
        assert!(out.contains(name), "no output prefixed {name}:\n{out}");
    }
    let s = assert_reached(&mission, &dir);
    assert_eq!(s["waypoints_reached"], 2);
}

/// The dive mission: down to 5 m, over the rocks whose tops are below the depth band and round
/// the others, over a sloping seabed from an ESRI ASCII grid, and back to the surface before
/// DCF_COMPLETE.
#[test]
fn the_dive_mission_dives_passes_over_low_rocks_and_surfaces_at_the_end() {
    let dir = temp_dir("dive");
    let mission = mission_for_test("dive", &dir, free_port(), |t| t);
    let mut l = launch(&mission, &dir, &[]);
    let status = l.wait_for(MISSION_LIMIT);
    let out = l.output();
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
    let s = assert_reached(&mission, &dir);
    assert!(s["max_depth"].as_f64().unwrap() > 4.8, "{s}");
    assert!(s["depth_error_p99"].as_f64().unwrap() < 1.0, "{s}");
    assert!(s["min_altitude"].as_f64().unwrap() >= 2.0, "{s}");
    assert!(dir.join("depth.png").is_file() && dir.join("depth.svg").is_file());
    let rows = trajectory_rows(&dir);
    let near = |x: f64, y: f64| nearest(&rows, x, y);
    // over the low rock (top 9 m, radius 2.5 m) at 5 m; round the one whose top is at 3.5 m
    assert!(near(15.0, 0.5) < 2.5, "went round low_a");
    assert!(near(31.0, 3.0) > 2.0 + 0.5, "too near mid_c");
    // at the surface at the end (DCF_COMPLETE comes once NAV_DEPTH < 0.5 m)
    let last = rows.last().unwrap();
    assert!(last[7] < 0.6, "depth at the end {}", last[7]);
}

/// The dive mission with the R³ law: over the ledge (top 6.2 m, within the band at 5 m) that
/// the depth band goes round, 2 m above its top at least, round the rock whose top is at 3.5 m
/// (no room over it for the surface margin), and up at the end.
#[test]
fn the_dive_mission_with_the_r3_law_climbs_over_the_ledge() {
    let dir = temp_dir("dive-r3");
    let mission = mission_for_test("dive", &dir, free_port(), |t| {
        t.replacen(
            "  depth_band      = true\n",
            "  depth_band      = true\n  r3              = true\n",
            1,
        )
    });
    assert!(
        std::fs::read_to_string(&mission)
            .unwrap()
            .contains("r3              = true")
    );
    let mut l = launch(&mission, &dir, &[]);
    let status = l.wait_for(MISSION_LIMIT);
    let out = l.output();
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
    let s = assert_reached(&mission, &dir);
    assert!(s["min_altitude"].as_f64().unwrap() >= 2.0, "{s}");
    let rows = trajectory_rows(&dir);
    // over ledge_e (x=54, y=1, radius 2, top 6.2 m), every sample over it 2 m above its top
    let over: Vec<&Vec<f64>> = rows
        .iter()
        .filter(|r| ((r[1] - 54.0).powi(2) + (r[2] - 1.0).powi(2)).sqrt() < 2.0)
        .collect();
    assert!(!over.is_empty(), "went round ledge_e");
    let least = over
        .iter()
        .map(|r| 6.2 - r[7])
        .fold(f64::INFINITY, f64::min);
    assert!(least >= 2.0, "{least} m over ledge_e's top");
    let near = |x: f64, y: f64| nearest(&rows, x, y);
    assert!(near(31.0, 3.0) > 2.0 + 0.5, "too near mid_c");
    let last = rows.last().unwrap();
    assert!(last[7] < 0.6, "depth at the end {}", last[7]);
}

/// Opens a MOOS connection by hand, subscribes to the navigation, and then never reads.
#[test]
fn the_survey_mission_covers_its_lanes_surfaces_for_fixes_returns_and_holds() {
    let dir = temp_dir("survey");
    let mission = mission_for_test("survey", &dir, free_port(), |t| t);
    let mut l = launch(&mission, &dir, &[]);
    let status = l.wait_for(MISSION_LIMIT);
    let out = l.output();
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
    assert!(
        !out.contains("ENVELOPE_BREACH"),
        "the envelope was breached:\n{out}"
    );
    // the report, with the phases and fixes from pLogMCAP's log
    let log = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("pLogMCAP's log");
    let r = std::process::Command::new(e2e_tests::bin_dir().join("mission-report"))
        .arg(&mission)
        .arg("--out")
        .arg(&dir)
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&r.stdout).into_owned() + &String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "mission-report: {text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["reached"], true, "{s}");
    assert_eq!(s["collided"], false, "{s}");
    assert!(s["min_clearance"].as_f64().unwrap() > 0.5, "{s}");
    assert!(s["min_altitude"].as_f64().unwrap() >= 2.0 - 0.5, "{s}");
    let v = &s["survey"];
    // the lanes, flown at the survey's altitude within 2 m (the rocks on them take the rest)
    assert!(v["coverage"].as_f64().unwrap() > 0.8, "{v}");
    assert_eq!(v["lanes"].as_array().unwrap().len(), 7, "{v}");
    assert!(
        v["lanes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|l| l["within"].as_f64().unwrap() > 0.5),
        "{v}"
    );
    // every phase, in order, and a fix at each surfacing
    let phases: Vec<&str> = v["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[1].as_str().unwrap())
        .collect();
    let mut at = 0;
    for want in [
        "dive",
        "survey",
        "ascend",
        "at_surface",
        "dive",
        "survey",
        "return",
        "surface",
        "hold",
    ] {
        at += 1 + phases[at..]
            .iter()
            .position(|p| *p == want)
            .unwrap_or_else(|| panic!("no {want} from {at}: {phases:?}"));
    }
    let fixes = v["fixes"].as_array().unwrap();
    assert!(fixes.len() >= 2, "{v}");
    assert!(
        fixes
            .iter()
            .all(|f| f["dr_error"].as_f64().is_some_and(|e| e < 6.0)),
        "the DR error before a fix beyond the bound: {v}"
    );
    assert!(dir.join("depth.png").is_file());
    eprintln!(
        "figures: coverage {:.1} %, off the pattern p50 {} p99 {}, {} fixes, {:.1} s at the surface, min clearance {}",
        100.0 * v["coverage"].as_f64().unwrap(),
        v["xtrack_p50"],
        v["xtrack_p99"],
        fixes.len(),
        v["time_at_surface"].as_f64().unwrap(),
        s["min_clearance"]
    );
}

fn stalled_client(port: u16) -> std::net::TcpStream {
    let s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    let sock = socket2::SockRef::from(&s);
    let _ = sock.set_recv_buffer_size(4096);
    let mut w = &s;
    w.write_all(&banner_bytes()).unwrap();
    let mut name = Message::new(MsgType::DATA, Bytes::from_static(b"asynchronous"));
    name.data_type = moos_lite::wire::DataType::STRING;
    name.sval = Bytes::from_static(b"stalled");
    w.write_all(&Packet::new(vec![name]).to_bytes()).unwrap();
    let mut regs = Vec::new();
    for v in [
        "NAV_X",
        "NAV_Y",
        "NAV_HEADING",
        "NAV_SPEED",
        "SONAR_CONTACT",
        "DESIRED_SPEED",
        "DB_TIME",
    ] {
        let mut r = Message::new(MsgType::REGISTER, Bytes::copy_from_slice(v.as_bytes()));
        r.src = Bytes::from_static(b"stalled");
        r.dval = 0.0;
        regs.push(r);
    }
    w.write_all(&Packet::new(regs).to_bytes()).unwrap();
    s
}

#[test]
fn a_stalled_extra_client_does_not_stop_the_mission() {
    let dir = temp_dir("stalled");
    let port = free_port();
    let mission = bench_mission(&dir, port, |t| t);
    let mut db = Proc::start("moosdb-lite", &[mission.to_str().unwrap()], &dir);
    wait_for_port(port, Duration::from_secs(10));
    let _stalled = stalled_client(port);
    let mut l = launch(&mission, &dir, &["--external-db"]);
    let status = l.wait_for(MISSION_LIMIT);
    assert!(
        status.success(),
        "launcher failed:\n{}\nDB:\n{}",
        l.output(),
        db.output()
    );
    assert_reached(&mission, &dir);
    db.terminate();
    db.wait_for(Duration::from_secs(10));
}

#[test]
fn the_mission_survives_a_server_killed_and_restarted() {
    let dir = temp_dir("restart");
    let port = free_port();
    let mission = bench_mission(&dir, port, |t| t);
    let m = mission.to_str().unwrap().to_string();
    let mut db = Proc::start("moosdb-lite", &[&m], &dir);
    wait_for_port(port, Duration::from_secs(10));
    let mut l = launch(&mission, &dir, &["--external-db"]);
    // Let the vehicle get going (about 30 s of MOOS time), then crash the DB.
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        l.child.try_wait().unwrap().is_none(),
        "mission ended before the fault:\n{}",
        l.output()
    );
    db.kill9();
    std::thread::sleep(Duration::from_millis(700));
    let db2 = Proc::start("moosdb-lite", &[&m], &dir);
    let status = l.wait_for(MISSION_LIMIT);
    let out = l.output();
    assert!(
        status.success(),
        "launcher failed after the restart:\n{out}\nDB:\n{}",
        db2.output()
    );
    // Every app saw the connection drop and come back.
    for app in ["[uSimAUV]", "[pGuideDCF]"] {
        let lines: Vec<&str> = out.lines().filter(|l| l.starts_with(app)).collect();
        assert!(
            lines.iter().any(|l| l.contains("disconnected")),
            "{app} never disconnected:\n{out}"
        );
        assert!(
            lines
                .iter()
                .filter(|l| l.contains("connected to the MOOSDB at"))
                .count()
                >= 2,
            "{app} did not reconnect:\n{out}"
        );
    }
    assert!(
        db2.output().contains("client connected"),
        "{}",
        db2.output()
    );
    assert_reached(&mission, &dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_navigation_commands_speed_zero_and_guidance_resumes() {
    let dir = temp_dir("stale");
    let port = free_port();
    let mission = bench_mission(&dir, port, |t| t);
    let m = mission.to_str().unwrap().to_string();
    let _db = Proc::start("moosdb-lite", &[&m], &dir);
    wait_for_port(port, Duration::from_secs(10));
    let mut sim = Proc::start("uSimAUV", &[&m], &dir);
    let guide = Proc::start("pGuideDCF", &[&m], &dir);

    let cfg = ClientConfig::new("watcher")
        .server("127.0.0.1", port)
        .time_warp(10.0);
    let (client, mut mail) = Client::connect(cfg).await.unwrap();
    client.register("DESIRED_SPEED", 0.0).await.unwrap();
    client.register("DCF_STATUS", 0.0).await.unwrap();
    let moving = wait_mail(
        &mut mail,
        "DESIRED_SPEED",
        |m| m.dval > 0.3,
        Duration::from_secs(20),
    )
    .await;
    assert!(
        moving.is_some(),
        "guidance never commanded speed:\n{}",
        guide.output()
    );

    // The simulator dies: navigation goes stale. stale_nav_timeout is 2 s of MOOS time
    // (0.2 s wall at warp 10); allow a generous 3 s wall for the zero command.
    sim.kill9();
    let killed = Instant::now();
    let stale = wait_mail(
        &mut mail,
        "DCF_STATUS",
        |m| m.sval_str().contains("state=stale_nav"),
        Duration::from_secs(3),
    )
    .await;
    assert!(stale.is_some(), "no stale_nav status:\n{}", guide.output());
    let zero = wait_mail(
        &mut mail,
        "DESIRED_SPEED",
        |m| m.dval == 0.0,
        Duration::from_secs(1),
    )
    .await;
    assert!(
        zero.is_some(),
        "no DESIRED_SPEED = 0 within {:?} of the kill",
        killed.elapsed()
    );
    assert!(
        guide.output().contains("stale navigation"),
        "no run warning:\n{}",
        guide.output()
    );

    // The simulator comes back: guidance resumes.
    let _sim2 = Proc::start("uSimAUV", &[&m], &dir);
    let again = wait_mail(
        &mut mail,
        "DESIRED_SPEED",
        |m| m.dval > 0.0,
        Duration::from_secs(20),
    )
    .await;
    assert!(
        again.is_some(),
        "guidance did not resume:\n{}",
        guide.output()
    );
    client.close().await;
}

#[test]
fn a_bad_mission_file_is_rejected_with_file_and_line() {
    let dir = temp_dir("bad");
    let port = free_port();
    let good = bench_mission(&dir, port, |t| t);
    type Edit = Box<dyn Fn(String) -> String>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "unterminated",
            Box::new(|t: String| {
                t.replace("  vehicle_name    = auv1\n}", "  vehicle_name    = auv1\n")
            }),
            "not closed",
        ),
        (
            "bad number",
            Box::new(|t: String| replace_key(&t, "MOOSTimeWarp", "fast")),
            "MOOSTimeWarp",
        ),
        (
            "bad define",
            Box::new(|t: String| {
                t.replace("Community    = auv1", "Community = ${NO_SUCH_MACRO_E2E}")
            }),
            "NO_SUCH_MACRO_E2E",
        ),
        (
            "bad run line",
            Box::new(|t: String| {
                t.replace(
                    "Run = uSimAUV   @ NewConsole = false",
                    "Run = uSim AUV @ NewConsole",
                )
            }),
            "Run",
        ),
    ];
    for (what, edit, needle) in cases {
        let text = edit(std::fs::read_to_string(&good).unwrap());
        let bad = dir.join(format!("{}.moos", what.replace(' ', "_")));
        std::fs::write(&bad, &text).unwrap();
        let out = std::process::Command::new(bin_dir().join("moos-launch"))
            .arg(&bad)
            .arg("--bin-dir")
            .arg(bin_dir())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        let file_line = format!("{}:", bad.display());
        assert!(
            err.contains(&file_line) && err.contains(needle),
            "{what}: {err}"
        );
        assert!(
            !err.contains("started"),
            "{what}: something was started: {err}"
        );
    }
    // An app refuses a bad value in its own block, naming file, line and key.
    let text = replace_key(
        &std::fs::read_to_string(&good).unwrap(),
        "sonar_range",
        "-3",
    );
    let bad = dir.join("sonar.moos");
    std::fs::write(&bad, text).unwrap();
    let out = std::process::Command::new(bin_dir().join("uSimAUV"))
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("sonar.moos:") && err.contains("sonar_range"),
        "{err}"
    );
}

/// `mission/usimmarine.moos` runs beside MOOS-IvP's own simulator and PID, which CI does not
/// build; the blocks of this workspace's apps in it (pGuideDCF with its steerage settings,
/// uSimAUV as a sonar only, pLogMCAP) pass their own checks, with no warning.
#[test]
fn the_mission_beside_usimmarine_is_checked_by_our_apps() {
    let mission = e2e_tests::workspace().join("mission/usimmarine.moos");
    for app in ["pGuideDCF", "uSimAUV", "pLogMCAP"] {
        let out = std::process::Command::new(bin_dir().join(app))
            .arg("--check")
            .arg(&mission)
            .arg(app)
            .output()
            .unwrap();
        let said = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.status.success(), "{app}: {said}");
        assert!(said.contains("OK (0 warnings)"), "{app}: {said}");
    }
}
