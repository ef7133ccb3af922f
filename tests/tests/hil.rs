//! The hardware-in-the-loop bench end to end (`mission/hil.moos`): iIver2 on a real serial line
//! (a pseudo-terminal) to the simulated Iver 2 front seat, pGuideDCF commanding by heading,
//! uSimAUV as the sonar alone, all through moos-launch; then the front seat's faults: garbled
//! sentences, silence, a dropped link, a manual-override mode change, and a helm that dies.
//!
//! The serial session is on the bus (iIver2's raw_traffic: IVER_RAW_OUT is each line it wrote,
//! stamped when it wrote it), so the tests read the commands from there.

use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::Mutex;

use e2e_tests::recorder::{Rec, Recorder};
use e2e_tests::{
    Proc, free_port, launch_mission, replace_key, report, set_define, temp_dir, wait_for_port,
    workspace,
};

/// One bench at a time: each runs six processes at warp 10 on a 2-core machine.
static ONE_AT_A_TIME: Mutex<()> = Mutex::const_new(());

const WARP: f64 = 10.0;

/// mission/hil.moos for a test: its own port, pty, folder and absolute includes, and `extra`
/// lines added to the front seat's block.
fn hil_mission(dir: &Path, port: u16, extra: &str) -> PathBuf {
    let ws = workspace();
    let text = std::fs::read_to_string(ws.join("mission/hil.moos")).unwrap();
    let text = replace_key(&text, "ServerPort", &port.to_string());
    let text = text
        .replace(
            "define: IVER_PORT           = /tmp/iver2-hil/ttyIver2",
            &format!("define: IVER_PORT = {}", dir.join("ttyIver2").display()),
        )
        .replace(
            "define: LOG_DIR             = ../out/hil",
            &format!("define: LOG_DIR = {}", dir.display()),
        )
        .replace(
            "#include \"../config/iver2/",
            &format!("#include \"{}/config/iver2/", ws.display()),
        );
    let text = replace_key(
        &text,
        "obstacle_file",
        &ws.join("mission/bench_obstacles.txt").display().to_string(),
    );
    let text = replace_key(
        &text,
        "trajectory_file",
        &dir.join("trajectory.csv").display().to_string(),
    );
    let text = text.replacen(
        "  on_oms_timeout  = stop",
        &format!("  on_oms_timeout  = stop\n{extra}"),
        1,
    );
    assert!(
        text.contains(&dir.display().to_string()),
        "the mission was rewritten"
    );
    let path = dir.join("hil.moos");
    std::fs::write(&path, text).unwrap();
    path
}

/// A bench started: the launcher, and a recorder of [`WATCHED`] on its bus.
struct Bench {
    launcher: Proc,
    rec: Recorder,
    mission: PathBuf,
    dir: scratch::Scratch,
}

/// Starts the bench in a fresh folder, with `extra` lines in the front seat's block, ending at
/// DCF_COMPLETE=true or `timeout` s of MOOS time.
async fn start(name: &str, extra: &str, timeout: &str) -> Bench {
    let dir = temp_dir(name);
    let port = free_port();
    let mission = hil_mission(&dir, port, extra);
    let launcher = launch_mission(&mission, &dir, timeout, &[]);
    wait_for_port(port, Duration::from_secs(10));
    let rec = Recorder::start(port, WARP, WATCHED).await;
    Bench {
        launcher,
        rec,
        mission,
        dir,
    }
}

impl Bench {
    /// Waits for the launcher (at most `limit` wall): its exit status and its output.
    async fn finish(
        self,
        limit: Duration,
    ) -> (
        std::process::ExitStatus,
        String,
        Vec<Rec>,
        PathBuf,
        scratch::Scratch,
    ) {
        let mut l = self.launcher;
        let (status, out) = tokio::task::spawn_blocking(move || {
            let s = l.wait_for(limit);
            (s, l.output())
        })
        .await
        .unwrap();
        (status, out, self.rec.records(), self.mission, self.dir)
    }
}

const WATCHED: &[&str] = &[
    "IVER_RAW_OUT",
    "IVER_RAW_IN",
    "IVER_STATE",
    "IVER_MODE",
    "NAV_SPEED",
    "DESIRED_SPEED",
];

/// The `$OMS` lines iIver2 wrote, with its MOOS time and the speed field (knots).
fn commands(recs: &[Rec]) -> Vec<(f64, f64)> {
    recs.iter()
        .filter(|r| r.key == "IVER_RAW_OUT" && r.s.starts_with("$OMS,"))
        .map(|r| (r.t, r.s.split(',').nth(4).unwrap().parse().unwrap()))
        .collect()
}

/// IVER_STATE changes in order, with their times. A repeated state is not a change: the
/// recorder may see the DB's current value on registering and then the same value posted again.
fn states(recs: &[Rec]) -> Vec<(f64, String)> {
    let mut out: Vec<(f64, String)> = Vec::new();
    for r in recs.iter().filter(|r| r.key == "IVER_STATE") {
        if out.last().is_none_or(|(_, s)| *s != r.s) {
            out.push((r.t, r.s.clone()));
        }
    }
    out
}

fn assert_arrived(mission: &Path, dir: &Path) -> serde_json::Value {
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

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_hil_mission_arrives_with_clearance_through_the_serial_line() {
    let _one = ONE_AT_A_TIME.lock().await;
    let (status, out, recs, mission, dir) = start("hil", "", "600")
        .await
        .finish(Duration::from_secs(120))
        .await;
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
    for bad in ["lost the MOOSDB", "ignored SIGTERM"] {
        assert!(!out.contains(bad), "`{bad}`:\n{out}");
    }
    let s = assert_arrived(&mission, &dir);
    assert_eq!(s["waypoints_reached"], 2, "{s}");
    eprintln!(
        "figures: arrival {} s, clearance {} m, {} $OMS",
        s["t_reach"],
        s["min_clearance"],
        commands(&recs).len()
    );
    let st = states(&recs);
    assert!(st.iter().any(|(_, s)| s == "accepting_commands"), "{st:?}");
    // the vehicle was driven through the line: many commands, and the answers came back
    assert!(commands(&recs).len() > 200, "{}", commands(&recs).len());
    assert!(
        recs.iter()
            .filter(|r| r.key == "IVER_RAW_IN" && r.s.starts_with("$OSI,"))
            .count()
            > 200
    );
    // it dived over the line: $OMS asked for 3 m (in feet), $OSI reported the depth (feet,
    // field 15) and the altimeter (field 9), $GPRMC was void below and valid at the surface
    let field = |r: &Rec, i: usize| -> f64 {
        r.s.split(['*', ','])
            .nth(i)
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    };
    let deepest_oms = recs
        .iter()
        .filter(|r| r.key == "IVER_RAW_OUT" && r.s.starts_with("$OMS,"))
        .map(|r| field(r, 2))
        .fold(0.0, f64::max);
    assert!(
        (deepest_oms - 3.0 / 0.3048).abs() < 0.15,
        "$OMS depth {deepest_oms} ft"
    );
    let osi: Vec<&Rec> = recs
        .iter()
        .filter(|r| r.key == "IVER_RAW_IN" && r.s.starts_with("$OSI,"))
        .collect();
    let deepest = osi.iter().map(|r| field(r, 15)).fold(0.0, f64::max);
    assert!(deepest > 2.7 / 0.3048, "$OSI depth at most {deepest} ft");
    assert!(
        osi.iter()
            .any(|r| field(r, 15) > 2.7 / 0.3048 && (field(r, 9) - 12.0 / 0.3048).abs() < 1.0),
        "the altimeter over the 15 m seabed at 3 m"
    );
    let rmc = |status: &str| {
        recs.iter()
            .filter(|r| r.key == "IVER_RAW_IN" && r.s.starts_with("$GPRMC,"))
            .filter(|r| r.s.split(',').nth(2) == Some(status))
            .count()
    };
    assert!(
        rmc("V") > 20 && rmc("A") > 5,
        "void {}, valid {}",
        rmc("V"),
        rmc("A")
    );
    assert!(s["max_depth"].as_f64().unwrap() > 2.8, "{s}");
    assert!(s["depth_error_p99"].as_f64().unwrap() < 1.0, "{s}");
    eprintln!(
        "figures: depth tracking through the front seat p50 {} m, p99 {} m; least altitude {} m",
        s["depth_error_p50"], s["depth_error_p99"], s["min_altitude"]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_hil_bench_flies_the_survey_over_the_serial_line() {
    let _one = ONE_AT_A_TIME.lock().await;
    let dir = temp_dir("hil-survey");
    let port = free_port();
    let ws = workspace();
    let mission = e2e_tests::mission_for_test("hil_survey", &dir, port, |t| {
        let t = set_define(&t, "IVER_PORT", &dir.join("ttyIver2").display().to_string());
        let t = set_define(&t, "LOG_DIR", &dir.display().to_string());
        t.replace(
            "#include \"../config/iver2/",
            &format!("#include \"{}/config/iver2/", ws.display()),
        )
    });
    let launcher = launch_mission(&mission, &dir, "1500", &[]);
    wait_for_port(port, Duration::from_secs(10));
    let rec = Recorder::start(port, WARP, WATCHED).await;
    let bench = Bench {
        launcher,
        rec,
        mission,
        dir,
    };
    let (status, out, recs, mission, dir) = bench.finish(Duration::from_secs(240)).await;
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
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
    let text = String::from_utf8_lossy(&r.stdout).into_owned();
    assert!(r.status.success(), "mission-report: {text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["collided"], false, "{s}");
    assert!(s["min_clearance"].as_f64().unwrap() > 0.3, "{s}");
    let v = &s["survey"];
    assert!(v["coverage"].as_f64().unwrap() > 0.75, "{v}");
    let phases: Vec<&str> = v["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[1].as_str().unwrap())
        .collect();
    for want in [
        "dive",
        "survey",
        "ascend",
        "at_surface",
        "return",
        "surface",
        "hold",
    ] {
        assert!(phases.contains(&want), "no {want}: {phases:?}");
    }
    // over the line: $GPRMC void below, a fix at each surfacing, the lawnmower's depths in $OMS
    let fixes = v["fixes"].as_array().unwrap();
    assert!(fixes.len() >= 2, "{v}");
    assert!(
        recs.iter()
            .filter(|r| r.key == "IVER_RAW_OUT" && r.s.starts_with("$OMS,"))
            .count()
            > 1000
    );
    eprintln!(
        "figures: HIL survey coverage {:.1} %, off the pattern p50 {} p99 {}, {} fixes (DR error {:?}), {:.1} s at the surface, min clearance {}, least altitude {}, depth tracking p50 {} p99 {}",
        100.0 * v["coverage"].as_f64().unwrap(),
        v["xtrack_p50"],
        v["xtrack_p99"],
        fixes.len(),
        fixes
            .iter()
            .map(|f| f["dr_error"].as_f64().unwrap_or(f64::NAN))
            .collect::<Vec<_>>(),
        v["time_at_surface"].as_f64().unwrap(),
        s["min_clearance"],
        s["min_altitude"],
        s["depth_error_p50"],
        s["depth_error_p99"]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbled_sentences_silence_and_a_dropped_link_and_still_it_arrives() {
    let _one = ONE_AT_A_TIME.lock().await;
    let (status, out, recs, mission, dir) = start(
        "hil-faults",
        "  garble_fraction = 0.05\n  silence = at=25, for=5\n  drop_link = at=50, for=2\n",
        "600",
    )
    .await
    .finish(Duration::from_secs(120))
    .await;
    assert!(status.success(), "launcher failed:\n{out}");
    assert_arrived(&mission, &dir);

    // 5 % garbled: the front seat damaged some, iIver2 saw them fail and published none of them
    let summary = out
        .lines()
        .find(|l| l.contains("[iver2-frontseat]") && l.contains("sentences sent"))
        .unwrap_or_else(|| panic!("no front seat summary:\n{out}"));
    let garbled: u64 = summary
        .split(" garbled")
        .next()
        .and_then(|s| s.rsplit(['(', ' ']).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(garbled > 20, "{summary}");
    let bad_in = recs
        .iter()
        .filter(|r| r.key == "IVER_RAW_IN" && !checksum_ok(&r.s))
        .count();
    assert!(bad_in > 20, "damaged lines reached iIver2: {bad_in}");

    // the silence: the data went stale, pGuideDCF's stop reached the front seat as $OMS with
    // speed 0, and the data came back
    // (the link starts before the front seat speaks, so the silence is the first stale state
    // after the first accepting_commands)
    let st = states(&recs);
    let first_up = st
        .iter()
        .position(|(_, s)| s == "accepting_commands")
        .unwrap_or_else(|| panic!("never accepting commands: {st:?}"));
    let stale = st[first_up..]
        .iter()
        .position(|(_, s)| s == "not_providing_data")
        .map(|i| first_up + i)
        .unwrap_or_else(|| panic!("the silence is not seen: {st:?}"));
    let (t_stale, _) = st[stale];
    let (t_back, _) = st[stale + 1..]
        .iter()
        .find(|(_, s)| s == "accepting_commands")
        .unwrap_or_else(|| panic!("never back: {st:?}"));
    let stops: Vec<_> = commands(&recs)
        .into_iter()
        .filter(|(t, kn)| *t > t_stale && t < t_back && *kn == 0.0)
        .collect();
    assert!(
        !stops.is_empty(),
        "no $OMS with speed 0 while the data was stale"
    );
    assert!(t_back - t_stale > 2.0, "{t_stale} .. {t_back}");
    eprintln!(
        "figures: {garbled} garbled sent, {bad_in} failed their checksum at iIver2; stale for {:.2} s with {} $OMS at speed 0 (first {:.2} s after the data went stale)",
        t_back - t_stale,
        stops.len(),
        stops[0].0 - t_stale
    );
    // the dropped link: closed, then open and commanding again
    let dropped = st
        .iter()
        .position(|(t, s)| s == "not_connected" && *t > *t_back)
        .unwrap_or_else(|| panic!("the drop is not seen: {st:?}"));
    let (t_up, _) = st[dropped + 1..]
        .iter()
        .find(|(_, s)| s == "accepting_commands")
        .unwrap_or_else(|| panic!("not reopened: {st:?}"));
    eprintln!(
        "figures: the line was down {:.2} s of MOOS time (the drop lasts 2 s)",
        t_up - st[dropped].0
    );
    assert!(out.contains("[iIver2]"), "{out}");
}

/// The line's checksum, as FRONTSEAT.md defines it.
fn checksum_ok(line: &str) -> bool {
    let Some(l) = line.strip_prefix('$') else {
        return false;
    };
    let Some((body, hh)) = l.rsplit_once('*') else {
        return false;
    };
    u8::from_str_radix(hh, 16).is_ok_and(|h| h == body.bytes().fold(0, |a, b| a ^ b))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_manual_override_mode_stops_the_commands_and_the_vehicle_obeys_the_front_seat() {
    let _one = ONE_AT_A_TIME.lock().await;
    let (status, out, recs, _, _) = start("hil-manual", "  mode_change = at=30, mode=M\n", "45")
        .await
        .finish(Duration::from_secs(60))
        .await;
    assert_eq!(status.code(), Some(1), "the mission cannot finish:\n{out}");
    let t_m = recs
        .iter()
        .find(|r| r.key == "IVER_MODE" && r.s.starts_with("M,"))
        .map(|r| r.t)
        .unwrap_or_else(|| panic!("IVER_MODE never M:\n{out}"));
    let cmds = commands(&recs);
    let last = cmds
        .iter()
        .map(|(t, _)| *t)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(cmds.len() > 50, "it was commanding before: {}", cmds.len());
    // not one $OMS once the mode is known; the one before came within a period of it
    assert!(last <= t_m, "an $OMS {:.3} s after the mode M", last - t_m);
    assert!(
        t_m - last <= 0.2 + 0.1,
        "commands had stopped {:.3} s early",
        t_m - last
    );
    assert!(
        states(&recs)
            .iter()
            .any(|(t, s)| *t >= t_m && s == "front_seat_in_control")
    );
    // the vehicle follows the front seat (which dropped the backseat's helm): it stops
    let after: Vec<f64> = recs
        .iter()
        .filter(|r| r.key == "NAV_SPEED" && r.t > t_m + 5.0)
        .map(|r| r.d)
        .collect();
    assert!(
        !after.is_empty() && after.iter().all(|v| *v < 0.05),
        "{after:?}"
    );
    eprintln!(
        "figures: last $OMS {:.3} s before the mode M was reported, none after; speed 5 s later at most {:.3} m/s",
        t_m - last,
        after.iter().cloned().fold(0.0, f64::max)
    );
    assert!(out.contains("mode N -> M (fault: mode_change)"), "{out}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn killing_the_helm_lets_the_front_seats_timeout_take_over() {
    let _one = ONE_AT_A_TIME.lock().await;
    let bench = start("hil-kill", "", "60").await;
    // let it command for a while, then kill pGuideDCF as a crash would
    bench
        .rec
        .wait(
            "IVER_STATE",
            0.0,
            |r| r.s == "accepting_commands",
            Duration::from_secs(20),
        )
        .await
        .expect("accepting commands");
    tokio::time::sleep(Duration::from_secs_f64(20.0 / WARP)).await;
    let pid: i32 = bench
        .launcher
        .output()
        .lines()
        .find_map(|l| l.strip_prefix("moos-launch: started pGuideDCF (pid "))
        .and_then(|r| r.trim_end_matches(')').parse().ok())
        .expect("pGuideDCF's pid");
    let t_kill = bench.rec.now();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let (status, out, recs, _, _) = bench.finish(Duration::from_secs(60)).await;
    assert_eq!(status.code(), Some(1), "no helm, no arrival:\n{out}");
    let cmds = commands(&recs);
    assert!(cmds.iter().any(|(t, _)| *t < t_kill), "it commanded before");
    let last = cmds
        .iter()
        .map(|(t, _)| *t)
        .fold(f64::NEG_INFINITY, f64::max);
    // command_timeout = 1 s: nothing after the last DESIRED_* is 1 s old (one period of slack)
    assert!(
        last <= t_kill + 1.0 + 0.2,
        "an $OMS {:.2} s after the kill",
        last - t_kill
    );
    // the front seat's own timeout (5 s) took over and stopped the vehicle
    assert!(
        out.contains("$OMS timeout (5 s) ran out without a new $OMS: stop"),
        "{out}"
    );
    let after: Vec<f64> = recs
        .iter()
        .filter(|r| r.key == "NAV_SPEED" && r.t > last + 5.0 + 3.0)
        .map(|r| r.d)
        .collect();
    assert!(
        !after.is_empty() && after.iter().all(|v| *v < 0.05),
        "{after:?}"
    );
    eprintln!(
        "figures: last $OMS {:.2} s after the kill (command_timeout 1 s); the front seat's 5 s timeout stopped the vehicle",
        last - t_kill
    );
}

/// The pid the launcher last gave a run name: its `started NAME (pid N)` or `restarted NAME
/// (pid N, ...)` line.
fn launched_pid(out: &str, name: &str) -> Option<i32> {
    out.lines()
        .filter_map(|l| {
            l.strip_prefix(&format!("moos-launch: started {name} (pid "))
                .or_else(|| l.strip_prefix(&format!("moos-launch: restarted {name} (pid ")))
        })
        .filter_map(|r| r.split([')', ',']).next()?.parse().ok())
        .next_back()
}

/// Every log pLogMCAP wrote in `dir`, a killed one's truncated file recovered first: the
/// MOOS times of each variable's messages, over all of them.
fn logged_times(dir: &Path, vars: &[&str]) -> std::collections::HashMap<String, Vec<f64>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    let mut times: std::collections::HashMap<String, Vec<f64>> = Default::default();
    for f in &files {
        let whole = f.with_extension("recovered");
        let out = std::process::Command::new(e2e_tests::bin_dir().join("moos-mcap"))
            .arg("recover")
            .arg(f)
            .arg(&whole)
            .output()
            .unwrap();
        assert!(out.status.success(), "recover {}: {out:?}", f.display());
        let mut cat = std::process::Command::new(e2e_tests::bin_dir().join("moos-mcap"));
        cat.args(["cat", "--json"]);
        for v in vars {
            cat.args(["--var", v]);
        }
        let out = cat.arg(&whole).output().unwrap();
        assert!(out.status.success(), "cat {}: {out:?}", whole.display());
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let m: serde_json::Value = serde_json::from_str(line).unwrap();
            times
                .entry(m["key"].as_str().unwrap().to_string())
                .or_default()
                .push(m["time"].as_f64().unwrap());
        }
    }
    for t in times.values_mut() {
        t.sort_by(f64::total_cmp);
    }
    times
}

#[test]
fn each_app_killed_once_comes_back_and_the_mission_completes_with_nothing_lost_outside_the_dead_time()
 {
    let _one = ONE_AT_A_TIME.blocking_lock();
    // warp 4: the route takes some 20 s of wall time, room for a kill every 2 s
    const WARP4: f64 = 4.0;
    let dir = temp_dir("hil-restarts");
    let port = free_port();
    let mission = hil_mission(&dir, port, "");
    let restartable = [
        "pLogMCAP",
        "pSafetyEnvelope",
        "iIver2",
        "uSimAUV",
        "pGuideDCF",
    ];
    let mut text = replace_key(
        &std::fs::read_to_string(&mission).unwrap(),
        "MOOSTimeWarp",
        "4",
    );
    for app in restartable {
        let line = text
            .lines()
            .find(|l| {
                l.trim_start().starts_with("Run")
                    && l.split('=')
                        .nth(1)
                        .and_then(|v| v.split_whitespace().next())
                        == Some(app)
            })
            .unwrap_or_else(|| panic!("no Run line for {app}"))
            .to_string();
        let head = line.split("//").next().unwrap().trim_end().to_string();
        text = text.replace(
            &line,
            &format!("{head}, Restart = true, RestartDelay = 0.2"),
        );
    }
    std::fs::write(&mission, &text).unwrap();
    let mut l = launch_mission(&mission, &dir, "600", &[]);
    wait_for_port(port, Duration::from_secs(10));
    let t0 = std::time::Instant::now();
    // (run name, wall seconds after the DB listens): every restartable app, then the DB
    let schedule = [
        ("pLogMCAP", 3.0),
        ("iIver2", 5.0),
        ("pSafetyEnvelope", 7.0),
        ("pGuideDCF", 9.0),
        ("uSimAUV", 11.0),
        ("MOOSDB", 13.0),
    ];
    // MOOS time (the local clock times the warp) at each kill
    let mut kills: Vec<(&str, f64)> = Vec::new();
    for (name, at) in schedule {
        let wait = Duration::from_secs_f64(at).saturating_sub(t0.elapsed());
        std::thread::sleep(wait);
        let out = l.output();
        assert!(
            l.child.try_wait().unwrap().is_none(),
            "the mission ended before {name} was killed:\n{out}"
        );
        let pid = launched_pid(&out, name).unwrap_or_else(|| panic!("no pid of {name}:\n{out}"));
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid),
            nix::sys::signal::Signal::SIGKILL,
        )
        .unwrap();
        kills.push((name, now * WARP4));
    }
    let status = l.wait_for(Duration::from_secs(240));
    let out = l.output();
    assert!(status.success(), "the mission did not complete:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");
    for app in restartable {
        assert!(
            out.contains(&format!("moos-launch: restarted {app} (pid ")),
            "{app} did not come back:\n{out}"
        );
    }
    assert!(
        out.contains("moos-launch: restarted MOOSDB (pid "),
        "the DB did not come back:\n{out}"
    );
    assert_arrived(&mission, &dir);

    // The log: whatever stopped, only a dead time. Each variable below comes several times a
    // second of MOOS time from its app; any gap of more than 2 s of MOOS time must begin in a
    // kill's dead time (from the kill to 3 s of wall time later: the restart's 0.2 s, the
    // app's start and connection, or the DB's clients reconnecting) and end within it.
    let dead = 3.0 * WARP4;
    let vars = ["NAV_X", "DESIRED_HEADING", "ENVELOPE_STATE", "IVER_RAW_OUT"];
    let times = logged_times(&dir, &vars);
    let files = std::fs::read_dir(&*dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "mcap")
        })
        .count();
    assert!(files >= 2, "the logger's restart wrote a file of its own");
    let mut worst: Vec<String> = Vec::new();
    for v in vars {
        let t = times.get(v).unwrap_or_else(|| panic!("{v} never logged"));
        assert!(t.len() > 50, "{v}: {} messages", t.len());
        let mut longest = 0.0f64;
        for w in t.windows(2) {
            let gap = w[1] - w[0];
            if gap <= 2.0 {
                continue;
            }
            longest = longest.max(gap);
            let explained = kills
                .iter()
                .any(|(_, k)| w[0] >= k - 2.0 && w[1] <= k + dead);
            assert!(
                explained,
                "{v}: {gap:.1} s of MOOS time without a message from {:.1} s, outside every kill's dead time \
                 (kills at {:?})",
                w[0] - t[0],
                kills
                    .iter()
                    .map(|(n, k)| format!("{n} {:.1}", k - t[0]))
                    .collect::<Vec<_>>()
            );
        }
        worst.push(format!("{v} {:.2} s wall", longest / WARP4));
    }
    eprintln!(
        "figures: 6 processes killed (SIGKILL) and back, {files} log files; longest gap per variable: {}",
        worst.join(", ")
    );
}
