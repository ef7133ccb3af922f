//! Faults in a running bench mission (MOOSTimeWarp 10, as the mission has it): the DB killed
//! under the launcher, the guidance killed and restarted by hand, the logger killed, and the
//! guidance's link to the DB stalled for 10 s or cut, through a proxy. Each test watches the
//! bus with its own client and bounds every wait; the outcome asserted is the safe one: the
//! vehicle stops while it is blind, and the mission completes once the fault is gone.

use std::path::Path;
use std::time::{Duration, Instant};

use e2e_tests::proxy::Proxy;
use e2e_tests::recorder::{Rec, Recorder};
use e2e_tests::{Proc, bench_mission, bin_dir, free_port, report, temp_dir, wait_for_port};

/// The bench mission needs 80-130 s of MOOS time: 8-13 s of wall time at warp 10.
const MISSION_LIMIT: Duration = Duration::from_secs(90);
const WARP: f64 = 10.0;
/// uSimAUV's command watchdog and pGuideDCF's stale-navigation timeout (MOOS s), as in the
/// bench mission.
const COMMAND_TIMEOUT: f64 = 2.0;
const STALE_NAV_TIMEOUT: f64 = 2.0;
/// MOOS seconds the simulated Iver 2 needs to stop from its top speed (3 kt at 1.5 kt/s).
const STOPPING_TIME: f64 = 2.0;
/// Scheduling slack on a loaded 2-core machine (MOOS s: 0.3 s of wall time).
const SLACK: f64 = 3.0;

fn launch(mission: &Path, dir: &Path) -> Proc {
    launch_with(mission, dir, &[])
}

fn launch_with(mission: &Path, dir: &Path, extra: &[&str]) -> Proc {
    let m = mission.display().to_string();
    let b = bin_dir().display().to_string();
    let mut args = vec![
        m.as_str(),
        "--bin-dir",
        &b,
        "--until",
        "DCF_COMPLETE=true",
        "--timeout",
        "900",
    ];
    args.extend_from_slice(extra);
    Proc::start("moos-launch", &args, dir)
}

/// The pid the launcher last reported for a run name (`started X (pid N)` or
/// `restarted X (pid N, ...)`).
fn pid_of(launcher_output: &str, name: &str) -> Option<i32> {
    launcher_output
        .lines()
        .filter_map(|l| {
            let rest = l
                .strip_prefix(&format!("moos-launch: started {name} (pid "))
                .or_else(|| l.strip_prefix(&format!("moos-launch: restarted {name} (pid ")))?;
            rest.split(|c: char| !c.is_ascii_digit())
                .next()?
                .parse()
                .ok()
        })
        .next_back()
}

async fn wait_pid(l: &Proc, name: &str) -> i32 {
    let start = Instant::now();
    loop {
        if let Some(p) = pid_of(&l.output(), name) {
            return p;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the launcher never started {name}:\n{}",
            l.output()
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn kill9(pid: i32) {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
}

/// Waits for a process to end (bounded) and returns its exit status.
async fn finish(mut p: Proc, limit: Duration) -> (Proc, std::process::ExitStatus) {
    tokio::task::spawn_blocking(move || {
        let s = p.wait_for(limit);
        (p, s)
    })
    .await
    .unwrap()
}

fn assert_reached(mission: &Path, dir: &Path) -> serde_json::Value {
    let (status, summary, text) = report(mission, dir);
    assert!(status.success(), "mission-report: {text}");
    assert_eq!(summary["reached"], true, "{summary}");
    assert_eq!(summary["collided"], false, "{summary}");
    summary
}

/// The first NAV_SPEED below 0.05 m/s written after `t0`: the vehicle has stopped.
async fn stopped_after(rec: &Recorder, t0: f64, bound: f64) -> Rec {
    rec.wait(
        "NAV_SPEED",
        t0,
        |r| r.d < 0.05,
        Duration::from_secs_f64(bound / WARP + 5.0),
    )
    .await
    .unwrap_or_else(|| panic!("the vehicle did not stop within {bound} s of MOOS time"))
}

/// Waits until the vehicle moves at cruise speed, past x = `x` m.
async fn cruising(rec: &Recorder, x: f64, what: &str) {
    let nav = rec
        .wait("NAV_X", 0.0, |r| r.d > x, Duration::from_secs(30))
        .await;
    assert!(nav.is_some(), "the vehicle never passed x = {x} m ({what})");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_killed_under_the_launcher_is_restarted_and_the_mission_completes() {
    let dir = temp_dir("fault-db");
    let port = free_port();
    let mission = bench_mission(&dir, port, |t| t);
    let l = launch(&mission, &dir);
    wait_for_port(port, Duration::from_secs(20));
    let rec = Recorder::start(port, WARP, &["NAV_X", "NAV_SPEED", "DESIRED_SPEED"]).await;
    cruising(&rec, 10.0, "before the fault").await;
    let db = wait_pid(&l, "MOOSDB").await;
    let killed = rec.now();
    kill9(db);
    // The launcher starts it again; the apps and the recorder reconnect by themselves.
    // (Posts held while disconnected arrive with their own times, so wait on the receipt.)
    let back = rec
        .wait(
            "NAV_X",
            killed,
            |r| r.rx > killed + 0.5,
            Duration::from_secs(20),
        )
        .await
        .expect("no navigation after the restart");
    // The outage as a client sees it: the longest silence of NAV_X around the kill.
    let mut rx: Vec<f64> = rec
        .records()
        .iter()
        .filter(|r| r.key == "NAV_X" && r.rx > killed - 1.0 && r.rx < back.rx + 1.0)
        .map(|r| r.rx)
        .collect();
    rx.sort_by(f64::total_cmp);
    let outage = rx.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let (l, status) = finish(l, MISSION_LIMIT).await;
    let out = l.output();
    assert!(status.success(), "the mission failed:\n{out}");
    assert!(
        out.contains("moos-launch: MOOSDB exited (signal 9)")
            && out.contains("moos-launch: restarted MOOSDB (pid"),
        "{out}"
    );
    for app in ["[uSimAUV]", "[pGuideDCF]"] {
        let n = out
            .lines()
            .filter(|x| x.starts_with(app) && x.contains("connected to the MOOSDB at"))
            .count();
        assert!(n >= 2, "{app} did not reconnect:\n{out}");
    }
    let s = assert_reached(&mission, &dir);
    let listening = out
        .lines()
        .find(|x| x.starts_with("moos-launch: restarted MOOSDB"))
        .unwrap_or_default()
        .to_string();
    eprintln!(
        "FIGURE db-kill: navigation silent for {outage:.2} s (MOOS) at the kill; mission {} s; {listening}",
        s["duration"]
    );
    rec.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_guidance_restarted_by_hand_resumes_at_the_current_waypoint() {
    let dir = temp_dir("fault-guide");
    let port = free_port();
    let mission = bench_mission(&dir, port, |t| t);
    let m = mission.display().to_string();
    let l = launch(&mission, &dir);
    wait_for_port(port, Duration::from_secs(20));
    let rec = Recorder::start(port, WARP, &["NAV_SPEED", "DCF_WPT_INDEX", "DESIRED_SPEED"]).await;
    // The first way-point reached: the bus holds DCF_WPT_INDEX = 1.
    rec.wait(
        "DCF_WPT_INDEX",
        0.0,
        |r| r.d == 1.0,
        Duration::from_secs(40),
    )
    .await
    .unwrap_or_else(|| panic!("way-point 0 never reached:\n{}", l.output()));
    let guide = wait_pid(&l, "pGuideDCF").await;
    let killed = rec.now();
    kill9(guide);
    // Nobody commands the vehicle: uSimAUV's watchdog stops it.
    let bound = COMMAND_TIMEOUT + STOPPING_TIME + SLACK;
    let stop = stopped_after(&rec, killed, bound).await;
    assert!(
        stop.t - killed <= bound,
        "stopped {:.1} s after the kill",
        stop.t - killed
    );
    // Restarted by hand, it must continue from way-point 1, not from 0.
    let restarted = rec.now();
    let g2 = Proc::start("pGuideDCF", &[&m], &dir);
    let first = rec
        .wait(
            "DCF_WPT_INDEX",
            restarted,
            |r| r.src == "pGuideDCF",
            Duration::from_secs(20),
        )
        .await
        .unwrap_or_else(|| panic!("the new pGuideDCF never posted:\n{}", g2.output()));
    assert_eq!(first.d, 1.0, "resumed at way-point {}", first.d);
    let moving = rec
        .wait(
            "DESIRED_SPEED",
            restarted,
            |r| r.d > 0.3,
            Duration::from_secs(20),
        )
        .await
        .expect("the new pGuideDCF never commanded speed");
    let (l, status) = finish(l, MISSION_LIMIT).await;
    assert!(
        status.success(),
        "the mission failed:\n{}\nnew pGuideDCF:\n{}",
        l.output(),
        g2.output()
    );
    assert!(
        g2.output().contains("resumed at way-point 1 from the bus"),
        "{}",
        g2.output()
    );
    assert!(
        l.output()
            .contains("moos-launch: pGuideDCF exited (signal 9)"),
        "{}",
        l.output()
    );
    let never_zero = rec
        .records()
        .iter()
        .filter(|r| r.key == "DCF_WPT_INDEX" && r.t >= restarted)
        .all(|r| r.d >= 1.0);
    assert!(never_zero, "the new pGuideDCF went back to way-point 0");
    assert_reached(&mission, &dir);
    eprintln!(
        "FIGURE guide-kill: vehicle stopped {:.1} s (MOOS) after the kill; the new instance commanded speed {:.1} s after its start",
        stop.t - killed,
        moving.t - restarted
    );
    rec.close().await;
}

/// The bench mission without pGuideDCF in its ANTLER block: the test starts it by hand,
/// through the proxy.
fn mission_guide_by_hand(dir: &Path, port: u16) -> std::path::PathBuf {
    bench_mission(dir, port, |t| {
        t.lines()
            .filter(|l| !l.trim_start().starts_with("Run = pGuideDCF"))
            .map(|l| format!("{l}\n"))
            .collect()
    })
}

enum LinkFault {
    Stall(Duration),
    Cut(Duration),
}

/// pGuideDCF talks to the DB through a proxy; once the vehicle cruises the link fails.
/// Returns (MOOS s from the fault to the vehicle stopped, MOOS s from the end of the fault
/// to the first command through the link).
///
/// `db_timeout`: the DB is started by hand with this silence timeout (wall s) instead of by
/// the launcher with its 5 s, so a stalled session can outlive the stall.
async fn link_fault(name: &str, fault: LinkFault, db_timeout: Option<u32>) -> (f64, f64, usize) {
    let dir = temp_dir(name);
    let port = free_port();
    let mission = mission_guide_by_hand(&dir, port);
    let m = mission.display().to_string();
    let _db = db_timeout.map(|t| {
        let db = Proc::start("moosdb-lite", &[&m, &format!("--moos_timeout={t}")], &dir);
        wait_for_port(port, Duration::from_secs(10));
        db
    });
    let l = match db_timeout {
        Some(_) => launch_with(&mission, &dir, &["--external-db"]),
        None => launch(&mission, &dir),
    };
    wait_for_port(port, Duration::from_secs(20));
    let proxy = Proxy::start(([127, 0, 0, 1], port).into());
    let pp = format!("--moos_port={}", proxy.port());
    let guide = Proc::start("pGuideDCF", &[&m, &pp], &dir);
    let rec = Recorder::start(port, WARP, &["NAV_X", "NAV_SPEED", "DESIRED_SPEED"]).await;
    cruising(&rec, 10.0, name).await;

    let at = rec.now();
    let down = match fault {
        LinkFault::Stall(d) => {
            proxy.stall(d);
            d
        }
        LinkFault::Cut(d) => {
            proxy.cut(d);
            d
        }
    };
    // Blind, the vehicle must stop: pGuideDCF's commands no longer arrive, and uSimAUV's
    // watchdog sets speed 0.
    let bound = COMMAND_TIMEOUT + STOPPING_TIME + SLACK;
    let stop = stopped_after(&rec, at, bound).await;
    assert!(
        stop.t - at <= bound,
        "{name}: stopped {:.1} s after the fault",
        stop.t - at
    );
    // While the link is down no command gets through. On a DB that keeps the stalled session,
    // what pGuideDCF posted meanwhile arrives late, at the end of the stall: it must all be
    // stop commands once the guidance knew it was blind.
    let end = at + down.as_secs_f64() * WARP;
    tokio::time::sleep(down).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let inside: Vec<Rec> = rec
        .records()
        .into_iter()
        .filter(|r| r.key == "DESIRED_SPEED" && r.t > at + SLACK && r.t < end - SLACK)
        .collect();
    let late_motion = inside
        .iter()
        .filter(|r| r.t > at + STALE_NAV_TIMEOUT + SLACK && r.d != 0.0)
        .count();
    assert_eq!(
        late_motion, 0,
        "{name}: a late command from the blind period moves the vehicle"
    );
    if db_timeout.is_none() {
        assert_eq!(
            inside.len(),
            0,
            "{name}: commands passed a broken link: {:?}\npGuideDCF:\n{}",
            inside
                .iter()
                .map(|r| format!("{:.1} {:.2}", r.t - at, r.d))
                .collect::<Vec<_>>(),
            guide.output()
        );
    }
    // Back: pGuideDCF reconnects (or its connection flows again) and guides again.
    let again = rec
        .wait(
            "DESIRED_SPEED",
            end - SLACK,
            |r| r.d > 0.3,
            Duration::from_secs(30),
        )
        .await
        .unwrap_or_else(|| panic!("{name}: no command after the fault:\n{}", guide.output()));
    let (l, status) = finish(l, MISSION_LIMIT).await;
    assert!(
        status.success(),
        "{name}: the mission failed:\n{}\npGuideDCF:\n{}",
        l.output(),
        guide.output()
    );
    let out = guide.output();
    assert!(
        db_timeout.is_some() || out.matches("connected to the MOOSDB at").count() >= 2,
        "{name}: pGuideDCF did not reconnect:\n{out}"
    );
    assert_reached(&mission, &dir);
    rec.close().await;
    drop(guide);
    drop(proxy);
    (stop.t - at, again.t - end, inside.len())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_link_stalled_for_10_s_stops_the_vehicle_and_the_mission_completes() {
    let (stop, back, _) = link_fault(
        "fault-stall",
        LinkFault::Stall(Duration::from_secs(10)),
        None,
    )
    .await;
    eprintln!(
        "FIGURE stall: stopped {stop:.1} s (MOOS) after the stall began; guiding {back:.1} s after it ended"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_link_stalled_on_a_patient_db_delivers_no_late_motion_command() {
    let (stop, back, late) = link_fault(
        "fault-stall-patient",
        LinkFault::Stall(Duration::from_secs(10)),
        Some(30),
    )
    .await;
    eprintln!(
        "FIGURE stall-patient-db: stopped {stop:.1} s (MOOS) after the stall began; {late} commands from the stall delivered late, all stops; guiding {back:.1} s after it ended"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cut_link_stops_the_vehicle_and_the_mission_completes() {
    let (stop, back, _) =
        link_fault("fault-cut", LinkFault::Cut(Duration::from_secs(3)), None).await;
    eprintln!(
        "FIGURE cut: stopped {stop:.1} s (MOOS) after the cut; guiding {back:.1} s after the link came back"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_simulator_stops_the_guidance_and_its_return_resumes_it() {
    let dir = temp_dir("fault-sim");
    let port = free_port();
    let mission = bench_mission(&dir, port, |t| t);
    let m = mission.display().to_string();
    let l = launch(&mission, &dir);
    wait_for_port(port, Duration::from_secs(20));
    let rec = Recorder::start(port, WARP, &["NAV_X", "DESIRED_SPEED", "DCF_STATUS"]).await;
    cruising(&rec, 10.0, "before the fault").await;
    let sim = wait_pid(&l, "uSimAUV").await;
    let killed = rec.now();
    kill9(sim);
    // No navigation: within stale_nav_timeout pGuideDCF commands speed 0, every tick.
    let bound = STALE_NAV_TIMEOUT + SLACK;
    let zero = rec
        .wait(
            "DESIRED_SPEED",
            killed + STALE_NAV_TIMEOUT - 0.5,
            |r| r.d == 0.0,
            Duration::from_secs(10),
        )
        .await
        .expect("no DESIRED_SPEED = 0 after the simulator died");
    assert!(
        zero.t - killed <= bound,
        "speed 0 came {:.1} s after the kill",
        zero.t - killed
    );
    let status = rec
        .wait(
            "DCF_STATUS",
            killed,
            |r| r.s.contains("state=stale_nav"),
            Duration::from_secs(10),
        )
        .await;
    assert!(status.is_some(), "no state=stale_nav");
    // Nothing but stops while blind.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let blind_end = rec.now();
    let moving = rec
        .records()
        .iter()
        .filter(|r| r.key == "DESIRED_SPEED" && r.t >= zero.t && r.t < blind_end)
        .filter(|r| r.d != 0.0)
        .count();
    assert_eq!(moving, 0, "non-zero speed commanded without navigation");
    // The simulator comes back (at its start position): guidance resumes and completes.
    let sim2 = Proc::start("uSimAUV", &[&m], &dir);
    let again = rec
        .wait(
            "DESIRED_SPEED",
            blind_end,
            |r| r.d > 0.3,
            Duration::from_secs(20),
        )
        .await
        .unwrap_or_else(|| panic!("guidance did not resume:\n{}", sim2.output()));
    let (l, status) = finish(l, MISSION_LIMIT).await;
    assert!(status.success(), "the mission failed:\n{}", l.output());
    assert!(
        l.output()
            .contains("moos-launch: uSimAUV exited (signal 9)"),
        "{}",
        l.output()
    );
    eprintln!(
        "FIGURE sim-kill: DESIRED_SPEED = 0 {:.1} s (MOOS) after the kill; guiding {:.1} s after the new simulator started",
        zero.t - killed,
        again.t - blind_end
    );
    rec.close().await;
}

/// The bench mission with pLogMCAP logging into `dir` (added when the mission lacks it).
fn mission_with_logger(dir: &Path, port: u16) -> std::path::PathBuf {
    let d = dir.display().to_string();
    bench_mission(dir, port, move |t| {
        let mut t = t;
        if !t.contains("Run = pLogMCAP") {
            t = t.replace(
                "  Run = pGuideDCF @ NewConsole = false\n",
                "  Run = pGuideDCF @ NewConsole = false\n  Run = pLogMCAP  @ NewConsole = false\n",
            );
            t.push_str("\nProcessConfig = pLogMCAP\n{\n  AppTick = 50\n  log_dir = x\n}\n");
        }
        e2e_tests::replace_key(&t, "log_dir", &d)
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_logger_leaves_a_file_readable_to_its_last_second() {
    let dir = temp_dir("fault-log");
    let port = free_port();
    let mission = mission_with_logger(&dir, port);
    let l = launch(&mission, &dir);
    wait_for_port(port, Duration::from_secs(20));
    let rec = Recorder::start(port, WARP, &["NAV_X"]).await;
    cruising(&rec, 10.0, "before the fault").await;
    let logger = wait_pid(&l, "pLogMCAP").await;
    let killed = rec.now();
    kill9(logger);
    let (l, status) = finish(l, MISSION_LIMIT).await;
    assert!(status.success(), "the mission failed:\n{}", l.output());
    let file = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap_or_else(|| panic!("no .mcap file in {}", dir.display()));
    let out = std::process::Command::new(bin_dir().join("moos-mcap"))
        .arg("cat")
        .arg(&file)
        .args(["--var", "NAV_X", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "moos-mcap cannot read the killed logger's file: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let times: Vec<f64> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["time"].as_f64())
        .collect();
    assert!(times.len() > 10, "{} NAV_X records", times.len());
    let last = times.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    // Readable up to the last (wall) second before the kill.
    let lost_wall = (killed - last) / WARP;
    assert!(
        lost_wall <= 1.0 + SLACK / WARP,
        "the file ends {lost_wall:.2} s (wall) before the kill"
    );
    let recorded = rec
        .records()
        .iter()
        .filter(|r| r.key == "NAV_X" && r.t <= last)
        .count();
    eprintln!(
        "FIGURE log-kill: file readable to {lost_wall:.2} s (wall) before the kill; {} NAV_X logged, {recorded} seen on the bus until then",
        times.len()
    );
    rec.close().await;
}
