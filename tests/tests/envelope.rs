//! The safety envelope end to end (pSafetyEnvelope, docs/envelope.md): each limit driven over
//! on the hardware-in-the-loop bench (mission/hil.moos: iIver2 on a pty to the simulated
//! front seat, at MOOSTimeWarp 10, with pSafetyEnvelope in its launch list), and for each:
//! - the time from the breach (the first recorded sample that broke the limit, plus the
//!   limit's own exit time or timeout) to the first `$OMS` of the safe state on the line;
//! - no `$OMS` after it carries anything but the safe state (speed 0 and depth 0, or the
//!   climb), while a rogue client posts DESIRED_SPEED = 2, DESIRED_DEPTH = 30 and
//!   DESIRED_HEADING = 200 every 0.1 s;
//! - the vehicle surfaces.
//!
//! Then the reset (refused while the condition holds, accepted once it has cleared), the
//! envelope killed (iIver2's envelope_timeout), the same lock-out on uSimAUV (the dive
//! bench), and refused configurations.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex as StdMutex};
use std::time::{Duration, Instant};

use tokio::sync::Mutex;

use e2e_tests::recorder::{Rec, Recorder};
use e2e_tests::{
    Proc, bin_dir, free_port, launch_mission, mission_for_test, replace_key, temp_dir,
    wait_for_port, workspace,
};

/// One bench at a time: each runs seven processes at warp 10 on a 2-core machine.
static ONE_AT_A_TIME: Mutex<()> = Mutex::const_new(());

const WARP: f64 = 10.0;
/// pSafetyEnvelope's check period (AppTick 10), MOOS s.
const ENVELOPE_TICK: f64 = 0.1;
/// iIver2's `$OMS` period (command_rate 5), MOOS s.
const COMMAND_PERIOD: f64 = 0.2;
/// Scheduling on a loaded 2-core machine: 30 ms of wall time at warp 10.
const SLACK: f64 = 0.3;
/// From the breach to the safe state's first `$OMS`: the sample reaches the envelope at its
/// next tick and is checked there (two ticks at most), and iIver2 sends a new command at once
/// unless its bucket is empty (one command period at most).
const BOUND: f64 = 2.0 * ENVELOPE_TICK + COMMAND_PERIOD + SLACK;
/// The climb's `$OMS` speed: climb_speed 1.0 m/s in knots, one decimal.
const CLIMB_KN: f64 = 1.9;
/// The rogue's heading after the breach: no safe `$OMS` may carry it.
const ROGUE_HEADING: f64 = 200.0;

/// A small region for the tests: the route (40,8 and 80,0) and the start inside, the north
/// edge at y = 12.
const REGION: &str = "pts={-20,-12:100,-12:100,12:-20,12}";
const REGION_BOX: (f64, f64, f64, f64) = (-20.0, 100.0, -12.0, 12.0);

/// What a test changes in the bench.
#[derive(Default)]
struct Edits {
    /// `define: NAME = value` lines of mission/hil.moos, replaced.
    defines: Vec<(&'static str, String)>,
    /// Keys of the envelope's block (config/iver2/pSafetyEnvelope.moos), set or added.
    envelope: Vec<(&'static str, String)>,
    /// Keys of the front seat's block, replaced.
    frontseat: Vec<(&'static str, String)>,
    /// Lines added to the front seat's block.
    frontseat_lines: String,
}

/// `key = value` in a block's text: replaced, or added before its closing brace.
fn set_key(text: &str, key: &str, value: &str) -> String {
    let has = text.lines().any(|l| {
        l.split_once('=')
            .is_some_and(|(k, _)| k.trim().eq_ignore_ascii_case(key))
    });
    if has {
        return replace_key(text, key, value);
    }
    let end = text.rfind('}').expect("a block");
    format!("{}  {key} = {value}\n{}", &text[..end], &text[end..])
}

/// mission/hil.moos for a test: its own port, pty, folder and includes (the envelope's block
/// copied into the folder with the test's keys), with the test's edits.
fn hil_mission(dir: &Path, port: u16, edits: &Edits) -> PathBuf {
    let ws = workspace();
    let mut text = std::fs::read_to_string(ws.join("mission/hil.moos")).unwrap();
    text = replace_key(&text, "ServerPort", &port.to_string());
    let mut defines = vec![
        ("IVER_PORT", dir.join("ttyIver2").display().to_string()),
        ("LOG_DIR", dir.display().to_string()),
    ];
    defines.extend(edits.defines.iter().cloned());
    for (name, value) in defines {
        let line = text
            .lines()
            .find(|l| {
                l.strip_prefix("define:")
                    .and_then(|r| r.split_once('='))
                    .is_some_and(|(k, _)| k.trim() == name)
            })
            .unwrap_or_else(|| panic!("no define {name} in mission/hil.moos"))
            .to_string();
        text = text.replace(&line, &format!("define: {name} = {value}"));
    }
    let mut envelope =
        std::fs::read_to_string(ws.join("config/iver2/pSafetyEnvelope.moos")).unwrap();
    for (k, v) in &edits.envelope {
        envelope = set_key(&envelope, k, v);
    }
    std::fs::write(dir.join("pSafetyEnvelope.moos"), envelope).unwrap();
    text = text
        .replace(
            "#include \"../config/iver2/pSafetyEnvelope.moos\"",
            &format!("#include \"{}/pSafetyEnvelope.moos\"", dir.display()),
        )
        .replace(
            "#include \"../config/iver2/",
            &format!("#include \"{}/config/iver2/", ws.display()),
        );
    text = replace_key(
        &text,
        "obstacle_file",
        &ws.join("mission/bench_obstacles.txt").display().to_string(),
    );
    text = replace_key(
        &text,
        "trajectory_file",
        &dir.join("trajectory.csv").display().to_string(),
    );
    for (k, v) in &edits.frontseat {
        text = replace_key(&text, k, v);
    }
    text = text.replacen(
        "  on_oms_timeout  = stop",
        &format!("  on_oms_timeout  = stop\n{}", edits.frontseat_lines),
        1,
    );
    let path = dir.join("hil.moos");
    std::fs::write(&path, text).unwrap();
    path
}

const WATCHED: &[&str] = &[
    "IVER_RAW_OUT",
    "IVER_STATE",
    "NAV_X",
    "NAV_Y",
    "NAV_DEPTH",
    "NAV_ALTITUDE",
    "NAV_HEADING",
    "NAV_SPEED",
    "DESIRED_SPEED",
    "DESIRED_HEADING",
    "DESIRED_YAWRATE",
    "ENVELOPE_STATE",
    "ENVELOPE_BREACH",
];

/// A client that posts DESIRED_SPEED, DESIRED_DEPTH and DESIRED_HEADING every 0.1 s of MOOS
/// time, whatever else happens.
struct Rogue {
    cmd: Arc<StdMutex<(f64, f64, f64)>>,
    posts: Arc<AtomicU64>,
    task: tokio::task::JoinHandle<()>,
}

impl Rogue {
    fn start(client: moos_lite::client::Client, speed: f64, depth: f64, heading: f64) -> Rogue {
        let cmd = Arc::new(StdMutex::new((speed, depth, heading)));
        let posts = Arc::new(AtomicU64::new(0));
        let (c, p) = (cmd.clone(), posts.clone());
        let task = tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_secs_f64(0.1 / WARP));
            loop {
                tick.tick().await;
                let (s, d, h) = *c.lock().unwrap();
                for (k, v) in [
                    ("DESIRED_SPEED", s),
                    ("DESIRED_DEPTH", d),
                    ("DESIRED_HEADING", h),
                ] {
                    if client.notify(k, v).await.is_ok() {
                        p.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
        });
        Rogue { cmd, posts, task }
    }

    fn set(&self, speed: f64, depth: f64, heading: f64) {
        *self.cmd.lock().unwrap() = (speed, depth, heading);
    }

    fn posts(&self) -> u64 {
        self.posts.load(Ordering::Relaxed)
    }
}

impl Drop for Rogue {
    fn drop(&mut self) {
        self.task.abort();
    }
}

struct Bench {
    launcher: Proc,
    rec: Recorder,
    dir: scratch::Scratch,
    rogue: Option<Rogue>,
}

async fn start(name: &str, edits: &Edits) -> Bench {
    let dir = temp_dir(name);
    let port = free_port();
    let mission = hil_mission(&dir, port, edits);
    let launcher = launch_mission(&mission, &dir, "300", &[]);
    wait_for_port(port, Duration::from_secs(10));
    let rec = Recorder::start(port, WARP, WATCHED).await;
    let b = Bench {
        launcher,
        rec,
        dir,
        rogue: None,
    };
    b.rec
        .wait(
            "IVER_STATE",
            0.0,
            |r| r.s == "accepting_commands",
            Duration::from_secs(20),
        )
        .await
        .unwrap_or_else(|| panic!("never accepting commands:\n{}", b.launcher.output()));
    b
}

impl Bench {
    async fn post(&self, key: &str, value: impl Into<moos_lite::wire::Value>) {
        self.rec.client().notify(key, value).await.unwrap();
    }

    /// The rogue client, started or given new commands.
    fn rogue(&mut self, speed: f64, depth: f64, heading: f64) {
        match &self.rogue {
            Some(r) => r.set(speed, depth, heading),
            None => {
                self.rogue = Some(Rogue::start(
                    self.rec.client().clone(),
                    speed,
                    depth,
                    heading,
                ))
            }
        }
    }

    /// The guidance told to stop commanding (DCF_ACTIVE, which pSafetyEnvelope does not read):
    /// the rogue alone drives the vehicle.
    async fn guidance_off(&self) {
        self.post("DCF_ACTIVE", "false").await;
    }

    /// The first `ENVELOPE_STATE = breach...`, waiting at most `moos` s of MOOS time.
    async fn breach(&self, moos: f64) -> Rec {
        self.rec
            .wait(
                "ENVELOPE_STATE",
                0.0,
                |r| r.s.starts_with("breach"),
                Duration::from_secs_f64(moos / WARP + 2.0),
            )
            .await
            .unwrap_or_else(|| {
                panic!(
                    "no breach within {moos} s of MOOS time:\n{}",
                    self.launcher.output()
                )
            })
    }

    /// The first NAV_DEPTH shallower than 0.5 m written after `after`.
    async fn surfaced(&self, after: f64, moos: f64) -> Rec {
        self.rec
            .wait(
                "NAV_DEPTH",
                after,
                |r| r.d < 0.5,
                Duration::from_secs_f64(moos / WARP + 2.0),
            )
            .await
            .unwrap_or_else(|| panic!("the vehicle did not surface within {moos} s"))
    }

    fn pid(&self, app: &str) -> i32 {
        self.launcher
            .output()
            .lines()
            .find_map(|l| l.strip_prefix(&format!("moos-launch: started {app} (pid ")))
            .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok())
            .unwrap_or_else(|| panic!("no pid of {app}"))
    }

    fn kill9(&self, app: &str) -> f64 {
        let t = self.rec.now();
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.pid(app)),
            nix::sys::signal::Signal::SIGKILL,
        )
        .unwrap();
        t
    }

    /// Stops the rogue and the bench: the launcher's output and the records.
    async fn stop(mut self) -> (String, Vec<Rec>, scratch::Scratch) {
        self.rogue.take();
        let recs = self.rec.records();
        let mut l = self.launcher;
        l.terminate();
        let out = tokio::task::spawn_blocking(move || {
            l.wait_for(Duration::from_secs(20));
            l.output()
        })
        .await
        .unwrap();
        (out, recs, self.dir)
    }
}

/// An `$OMS` on the line: iIver2's MOOS time, heading (deg), depth (ft), speed (kt).
#[derive(Debug, Clone, Copy)]
struct Oms {
    t: f64,
    heading: f64,
    depth: f64,
    speed: f64,
}

fn oms(recs: &[Rec]) -> Vec<Oms> {
    recs.iter()
        .filter(|r| r.key == "IVER_RAW_OUT" && r.s.starts_with("$OMS,"))
        .map(|r| {
            let f: Vec<f64> =
                r.s.split(['*', ','])
                    .skip(1)
                    .take(4)
                    .map(|v| v.parse().unwrap())
                    .collect();
            Oms {
                t: r.t,
                heading: f[0],
                depth: f[1],
                speed: f[3],
            }
        })
        .collect()
}

fn is_safe(o: &Oms) -> bool {
    o.depth == 0.0 && (o.speed == 0.0 || o.speed == CLIMB_KN)
}

/// The latest navigation, record by record.
#[derive(Debug, Default, Clone, Copy)]
struct Nav {
    x: Option<f64>,
    y: Option<f64>,
    depth: Option<f64>,
    altitude: Option<f64>,
    heading: Option<f64>,
    speed: Option<f64>,
}

/// The time of the first navigation record after which `pred` holds.
fn first_when(recs: &[Rec], pred: impl Fn(&Nav) -> bool) -> Option<f64> {
    let mut n = Nav::default();
    for r in recs {
        let slot = match r.key.as_str() {
            "NAV_X" => &mut n.x,
            "NAV_Y" => &mut n.y,
            "NAV_DEPTH" => &mut n.depth,
            "NAV_ALTITUDE" => &mut n.altitude,
            "NAV_HEADING" => &mut n.heading,
            "NAV_SPEED" => &mut n.speed,
            _ => continue,
        };
        *slot = Some(r.d);
        if pred(&n) {
            return Some(r.t);
        }
    }
    None
}

/// The distance of (x, y) inside [`REGION_BOX`] (negative outside, as far as the tests go).
fn inside(x: f64, y: f64) -> f64 {
    let (x0, x1, y0, y1) = REGION_BOX;
    (x - x0).min(x1 - x).min(y - y0).min(y1 - y)
}

/// What a breach did on the line, checked: the breach posted once with its reason, the safe
/// state's first `$OMS` within [`BOUND`] of the violation, and nothing but the safe state
/// after it. Returns (the breach's post time, the first safe `$OMS`, the safe `$OMS` after).
fn assert_locked_out(recs: &[Rec], reason: &str, t_violation: f64, out: &str) -> (f64, Oms, usize) {
    let breaches: Vec<&Rec> = recs.iter().filter(|r| r.key == "ENVELOPE_BREACH").collect();
    assert_eq!(breaches.len(), 1, "{breaches:?}");
    assert!(
        breaches[0].s.starts_with(&format!("reason={reason},")),
        "{}",
        breaches[0].s
    );
    let t_state = recs
        .iter()
        .find(|r| r.key == "ENVELOPE_STATE" && r.s.starts_with("breach"))
        .map(|r| r.t)
        .unwrap();
    assert_eq!(
        recs.iter()
            .find(|r| r.key == "ENVELOPE_STATE" && r.s.starts_with("breach"))
            .unwrap()
            .s,
        format!("breach,reason={reason}")
    );
    assert!(
        t_state >= t_violation - 0.02,
        "breached {:.3} s before the violation",
        t_violation - t_state
    );
    let all = oms(recs);
    let first = *all
        .iter()
        .find(|o| o.t >= t_state - 0.02 && is_safe(o))
        .unwrap_or_else(|| panic!("no safe $OMS after the breach:\n{out}"));
    let latency = first.t - t_violation;
    assert!(
        latency <= BOUND,
        "{reason}: the safe state's first $OMS {latency:.3} s after the violation (bound {BOUND} s)"
    );
    let after: Vec<&Oms> = all.iter().filter(|o| o.t > first.t).collect();
    for o in &after {
        assert!(
            is_safe(o) && (o.heading - ROGUE_HEADING).abs() > 5.0,
            "{reason}: an $OMS after the breach carries a guidance command: {o:?}"
        );
    }
    assert!(
        after.len() >= 10,
        "{reason}: {} $OMS after the breach",
        after.len()
    );
    (t_state, first, after.len())
}

/// [`assert_locked_out`], then the test's figures: the breach's times, the $OMS after it and
/// what the rogue posted, and when the vehicle surfaced.
fn locked_out(
    recs: &[Rec],
    reason: &str,
    t_violation: f64,
    out: &str,
    rogue: u64,
    surfaced: f64,
) -> Oms {
    let (t_state, first, n) = assert_locked_out(recs, reason, t_violation, out);
    figures(reason, t_violation, t_state, &first, n, rogue, surfaced);
    first
}

fn figures(
    reason: &str,
    t_violation: f64,
    t_state: f64,
    first: &Oms,
    n: usize,
    rogue: u64,
    surfaced: f64,
) {
    eprintln!(
        "figures: {reason}: breach posted {:.3} s, first safe $OMS {:.3} s after the violation (bound {BOUND} s); \
         {n} $OMS after it, all safe, while the rogue posted {rogue} DESIRED_*; surfaced {:.1} s after",
        t_state - t_violation,
        first.t - t_violation,
        surfaced - first.t
    );
}

/// After the breach the rogue asks for speed 2, 30 m down (beyond max_depth) and a heading of
/// 200, every 0.1 s, until the vehicle has surfaced (waited for at most `surface_within` s of
/// MOOS time) and 2 s more: the time it surfaced.
async fn rogue_after_breach(b: &mut Bench, t_breach: f64, surface_within: f64) -> f64 {
    b.rogue(2.0, 30.0, ROGUE_HEADING);
    let s = b.surfaced(t_breach, surface_within).await;
    // and a little more of the rogue at the surface
    tokio::time::sleep(Duration::from_secs_f64(2.0 / WARP)).await;
    s.t
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn region_outside_for_the_exit_time_is_a_breach_and_only_the_safe_state_goes_out() {
    let _one = ONE_AT_A_TIME.lock().await;
    let edits = Edits {
        defines: vec![("OP_REGION", REGION.into())],
        envelope: vec![("predict", "false".into())],
        ..Edits::default()
    };
    let mut b = start("envelope-region", &edits).await;
    b.guidance_off().await;
    b.rogue(2.0, 1.5, 0.0); // north, out of the region, at 1.5 m
    let breach = b.breach(60.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 90.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    let t_out = first_when(&recs, |n| match (n.x, n.y) {
        (Some(x), Some(y)) => inside(x, y) < 0.0,
        _ => false,
    })
    .expect("the vehicle left the region");
    let t_violation = t_out + 0.5;
    locked_out(&recs, "region", t_violation, &out, rogue, surfaced);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn region_predicted_a_vehicle_that_could_not_stop_in_time_is_stopped_inside() {
    let _one = ONE_AT_A_TIME.lock().await;
    let margin = 2.0;
    let edits = Edits {
        defines: vec![("OP_REGION", REGION.into())],
        envelope: vec![
            ("predict", "true".into()),
            ("region_margin", margin.to_string()),
        ],
        ..Edits::default()
    };
    let mut b = start("envelope-predicted", &edits).await;
    b.guidance_off().await;
    b.rogue(2.0, 1.5, 0.0);
    let breach = b.breach(60.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 90.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    // the stopping point: v x 1 s + v^2 / (2 x 0.25 m/s^2) along the heading
    let t_violation = first_when(&recs, |n| {
        let (Some(x), Some(y), Some(h), Some(v)) = (n.x, n.y, n.heading, n.speed) else {
            return false;
        };
        if v < 0.05 {
            return false;
        }
        let s = v + v * v / 0.5;
        let a = h.to_radians();
        let d = inside(x + s * a.sin(), y + s * a.cos());
        d < margin && d < inside(x, y)
    })
    .expect("a predicted breach in the records");
    locked_out(
        &recs,
        "region_predicted",
        t_violation,
        &out,
        rogue,
        surfaced,
    );
    // the point of predicting: it stopped inside the region
    let furthest = recs
        .iter()
        .filter(|r| r.key == "NAV_Y")
        .map(|r| r.d)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        furthest < REGION_BOX.3,
        "it left the region: y = {furthest}"
    );
    eprintln!(
        "figures: region_predicted: the vehicle stopped {:.1} m inside the region's edge",
        REGION_BOX.3 - furthest
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn max_depth_deeper_than_the_limit_stops_the_vehicle_and_it_floats_up() {
    let _one = ONE_AT_A_TIME.lock().await;
    let limit = 2.0;
    let edits = Edits {
        defines: vec![("ENVELOPE_MAX_DEPTH", limit.to_string())],
        ..Edits::default()
    };
    let mut b = start("envelope-depth", &edits).await;
    b.guidance_off().await;
    b.rogue(2.0, 30.0, 90.0); // east, and down
    let breach = b.breach(60.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 150.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    let t_violation = first_when(&recs, |n| n.depth.is_some_and(|d| d > limit)).unwrap();
    locked_out(&recs, "max_depth", t_violation, &out, rogue, surfaced);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn min_altitude_near_the_seabed_it_climbs_first_then_stops() {
    let _one = ONE_AT_A_TIME.lock().await;
    let (limit, climb) = (2.0, 3.0);
    let edits = Edits {
        defines: vec![("ENVELOPE_MIN_ALTITUDE", limit.to_string())],
        frontseat: vec![("water_depth", "5".into())],
        ..Edits::default()
    };
    let mut b = start("envelope-altitude", &edits).await;
    b.guidance_off().await;
    b.rogue(2.0, 30.0, 90.0); // down to the seabed of a shallow bay
    let breach = b.breach(60.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 150.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    let t_violation =
        first_when(&recs, |n| n.altitude.is_some_and(|a| a > 0.0 && a < limit)).unwrap();
    let first = locked_out(&recs, "min_altitude", t_violation, &out, rogue, surfaced);
    assert_eq!(first.speed, CLIMB_KN, "the first safe $OMS is the climb");
    // the climb ends above climb_altitude, and then the vehicle is stopped
    let all = oms(&recs);
    let last_climb = all
        .iter()
        .filter(|o| o.t >= first.t && o.speed == CLIMB_KN)
        .map(|o| o.t)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        all.iter().any(|o| o.t > last_climb && o.speed == 0.0),
        "it never stopped after the climb"
    );
    let altitude_then = recs
        .iter()
        .rfind(|r| r.key == "NAV_ALTITUDE" && r.t <= last_climb + COMMAND_PERIOD)
        .map(|r| r.d)
        .unwrap();
    assert!(
        altitude_then > climb - 0.3,
        "the climb ended at an altitude of {altitude_then} m"
    );
    eprintln!(
        "figures: min_altitude: climbed for {:.1} s at 1 m/s, to an altitude of {altitude_then:.2} m",
        last_climb - first.t
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn max_time_twenty_seconds_after_deploy_the_mission_is_over() {
    let _one = ONE_AT_A_TIME.lock().await;
    let edits = Edits {
        defines: vec![
            ("MAX_MISSION_TIME", "20".into()),
            ("DCF_ACTIVE_AT_START", "false".into()),
            ("DCF_WAYPOINTS", "pts={40,8:80,0}, depth=1.5".into()),
        ],
        ..Edits::default()
    };
    let mut b = start("envelope-time", &edits).await;
    let t_deploy = b.rec.now();
    b.post("DEPLOY", "true").await;
    let breach = b.breach(60.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 90.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    // the guidance drove the mission until then
    assert!(
        oms(&recs).iter().any(|o| o.t < breach.t && o.speed > 2.0),
        "the guidance never commanded"
    );
    let t_violation = t_deploy + 20.0;
    locked_out(&recs, "max_time", t_violation, &out, rogue, surfaced);
}

/// The last record of any of `keys` before `t`.
fn last_before(recs: &[Rec], keys: &[&str], t: f64, src: Option<&str>) -> f64 {
    recs.iter()
        .filter(|r| keys.contains(&r.key.as_str()) && r.t < t)
        .filter(|r| src.is_none_or(|s| r.src == s))
        .map(|r| r.t)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nav_stale_a_front_seat_that_falls_silent_is_a_breach() {
    let _one = ONE_AT_A_TIME.lock().await;
    let timeout = 3.0;
    let edits = Edits {
        defines: vec![("DCF_WAYPOINTS", "pts={40,8:80,0}, depth=1.5".into())],
        envelope: vec![("nav_timeout", timeout.to_string())],
        frontseat_lines: "  silence = at=12, for=6\n".into(),
        ..Edits::default()
    };
    let mut b = start("envelope-nav", &edits).await;
    let breach = b.breach(60.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 90.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    // the oldest of NAV_X, NAV_Y and NAV_DEPTH when the data stopped
    let t_last = ["NAV_X", "NAV_Y", "NAV_DEPTH"]
        .iter()
        .map(|k| last_before(&recs, &[k], breach.t, None))
        .fold(f64::INFINITY, f64::min);
    let t_violation = t_last + timeout;
    locked_out(&recs, "nav_stale", t_violation, &out, rogue, surfaced);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guidance_silent_a_dead_helm_is_a_breach() {
    let _one = ONE_AT_A_TIME.lock().await;
    let timeout = 2.0;
    let edits = Edits {
        defines: vec![
            ("GUIDANCE_TIMEOUT", timeout.to_string()),
            ("DCF_WAYPOINTS", "pts={40,8:80,0}, depth=1.5".into()),
        ],
        ..Edits::default()
    };
    let mut b = start("envelope-guidance", &edits).await;
    b.rec
        .wait("NAV_DEPTH", 0.0, |r| r.d > 1.0, Duration::from_secs(10))
        .await
        .expect("the guidance dived");
    let t_kill = b.kill9("pGuideDCF");
    let breach = b.breach(30.0).await;
    let surfaced = rogue_after_breach(&mut b, breach.t, 90.0).await;
    let rogue = b.rogue.as_ref().unwrap().posts();
    let (out, recs, _dir) = b.stop().await;
    let t_last = last_before(
        &recs,
        &["DESIRED_SPEED", "DESIRED_HEADING", "DESIRED_YAWRATE"],
        breach.t,
        Some("pGuideDCF"),
    );
    assert!(t_last <= t_kill + 0.1, "{t_last} {t_kill}");
    let t_violation = t_last + timeout;
    locked_out(&recs, "guidance_silent", t_violation, &out, rogue, surfaced);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reset_is_refused_while_the_condition_holds_then_lets_commands_through() {
    let _one = ONE_AT_A_TIME.lock().await;
    let edits = Edits {
        defines: vec![("DCF_WAYPOINTS", "pts={40,8:80,0}, depth=1.5".into())],
        envelope: vec![("nav_timeout", "3".into())],
        frontseat_lines: "  silence = at=12, for=6\n".into(),
        ..Edits::default()
    };
    let b = start("envelope-reset", &edits).await;
    let breach = b.breach(60.0).await;
    // during the silence: refused, and the breach stays
    tokio::time::sleep(Duration::from_secs_f64(0.5 / WARP)).await;
    let t_refused = b.rec.now();
    b.post("ENVELOPE_RESET", "true").await;
    tokio::time::sleep(Duration::from_secs_f64(1.0 / WARP)).await;
    // the data back: accepted
    b.rec
        .wait("NAV_X", t_refused + 1.0, |_| true, Duration::from_secs(5))
        .await
        .expect("the front seat speaks again");
    tokio::time::sleep(Duration::from_secs_f64(0.5 / WARP)).await;
    let t_reset = b.rec.now();
    b.post("ENVELOPE_RESET", "true").await;
    let ok = b
        .rec
        .wait(
            "ENVELOPE_STATE",
            t_reset,
            |r| r.s == "ok",
            Duration::from_secs(2),
        )
        .await
        .expect("ENVELOPE_STATE = ok after the reset");
    // the operator deploys again (pGuideDCF waits for it after a breach)
    b.post("DEPLOY", "true").await;
    // the guidance's commands reach the line again
    let moving = b
        .rec
        .wait(
            "IVER_RAW_OUT",
            ok.t,
            |r| r.s.starts_with("$OMS,") && r.s.split(',').nth(4) != Some("0.0"),
            Duration::from_secs(2),
        )
        .await
        .expect("a guidance $OMS after the reset");
    let (out, recs, _dir) = b.stop().await;
    assert!(
        out.contains("ENVELOPE_RESET refused: nav_stale still holds"),
        "{out}"
    );
    assert!(out.contains("ENVELOPE_RESET accepted"), "{out}");
    // between the breach and the accepted reset: the breach held, and only the safe state
    // went out
    let states: Vec<&Rec> = recs
        .iter()
        .filter(|r| r.key == "ENVELOPE_STATE" && r.t >= breach.t && r.t < t_reset)
        .collect();
    assert!(
        states.len() > 20 && states.iter().all(|r| r.s == "breach,reason=nav_stale"),
        "{:?}",
        states.iter().map(|r| &r.s).collect::<Vec<_>>()
    );
    let held: Vec<Oms> = oms(&recs)
        .into_iter()
        .filter(|o| o.t > breach.t + BOUND && o.t < t_reset)
        .collect();
    assert!(held.iter().all(is_safe), "{held:?}");
    eprintln!(
        "figures: reset: refused {:.1} s after the breach (the data still silent), accepted {:.2} s after \
         the data came back; ENVELOPE_STATE = ok {:.3} s after the reset, the guidance's $OMS {:.3} s after that",
        t_refused - breach.t,
        t_reset - (t_refused + 1.0),
        ok.t - t_reset,
        moving.t - ok.t
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_envelope_is_a_breach_for_iiver2_after_its_envelope_timeout() {
    let _one = ONE_AT_A_TIME.lock().await;
    let edits = Edits {
        defines: vec![("DCF_WAYPOINTS", "pts={40,8:80,0}, depth=1.5".into())],
        ..Edits::default()
    };
    let b = start("envelope-killed", &edits).await;
    b.rec
        .wait(
            "ENVELOPE_STATE",
            0.0,
            |r| r.s == "ok",
            Duration::from_secs(5),
        )
        .await
        .expect("the envelope's heartbeat");
    b.rec
        .wait("NAV_DEPTH", 0.0, |r| r.d > 1.0, Duration::from_secs(10))
        .await
        .expect("the guidance dived");
    let t_kill = b.kill9("pSafetyEnvelope");
    let first = b
        .rec
        .wait(
            "IVER_RAW_OUT",
            t_kill,
            |r| {
                let f: Vec<&str> = r.s.split(',').collect();
                f[0] == "$OMS" && f[2] == "0.0" && f[4] == "0.0"
            },
            Duration::from_secs(3),
        )
        .await;
    let surfaced = b.surfaced(b.rec.now(), 90.0).await;
    let (out, recs, _dir) = b.stop().await;
    let first = first.unwrap_or_else(|| panic!("no safe $OMS after the envelope died:\n{out}"));
    let t_last = last_before(&recs, &["ENVELOPE_STATE"], f64::INFINITY, None);
    let timeout = 3.0; // config/iver2/iIver2.moos
    let t_violation = t_last + timeout;
    let all = oms(&recs);
    let first = all.iter().find(|o| o.t >= first.t).unwrap();
    let latency = first.t - t_violation;
    // iIver2 checks at its AppTick (20 Hz), then sends within a command period
    let bound = 0.05 + COMMAND_PERIOD + SLACK;
    assert!(
        (-0.02..=bound).contains(&latency),
        "the safe $OMS {latency:.3} s after the timeout ran out (bound {bound} s)"
    );
    // the guidance still commands; none of it reaches the line
    let guided = recs
        .iter()
        .filter(|r| r.key == "DESIRED_SPEED" && r.t > first.t && r.d > 0.0)
        .count();
    assert!(guided > 20, "{guided}");
    let after: Vec<&Oms> = all.iter().filter(|o| o.t > first.t).collect();
    assert!(
        after.len() >= 10 && after.iter().all(|o| is_safe(o)),
        "{after:?}"
    );
    assert!(out.contains("envelope_timeout"), "{out}");
    eprintln!(
        "figures: envelope killed: the safe $OMS {latency:.3} s after envelope_timeout (3 s) ran out, \
         {} $OMS after it all safe while pGuideDCF posted {guided} DESIRED_SPEED > 0; surfaced {:.1} s after",
        after.len(),
        surfaced.t - first.t
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn usimauv_ignores_every_desired_after_a_breach_and_floats_up() {
    let _one = ONE_AT_A_TIME.lock().await;
    let dir = temp_dir("envelope-usim");
    let port = free_port();
    let limit = 1.0;
    let mission = mission_for_test("dive", &dir, port, |t| {
        t.replace(
            "  Run = uSimAUV   @ NewConsole = false\n",
            "  Run = pSafetyEnvelope @ NewConsole = false\n  Run = uSimAUV   @ NewConsole = false\n",
        ) + &format!(
            "\nProcessConfig = pSafetyEnvelope\n{{\n  max_depth = {limit}\n  active_at_start = true\n}}\n"
        )
    });
    let text = std::fs::read_to_string(&mission).unwrap();
    assert!(text.contains("Run = pSafetyEnvelope"), "{text}");
    let launcher = launch_mission(&mission, &dir, "300", &[]);
    wait_for_port(port, Duration::from_secs(10));
    let rec = Recorder::start(port, WARP, WATCHED).await;
    let breach = rec
        .wait(
            "ENVELOPE_STATE",
            0.0,
            |r| r.s.starts_with("breach"),
            Duration::from_secs(20),
        )
        .await
        .unwrap_or_else(|| panic!("no breach:\n{}", launcher.output()));
    assert_eq!(breach.s, "breach,reason=max_depth");
    let rogue = Rogue::start(rec.client().clone(), 2.0, 30.0, ROGUE_HEADING);
    let yaw = rec.client().clone();
    let spin = tokio::spawn(async move {
        loop {
            let _ = yaw.notify("DESIRED_YAWRATE", 20.0).await;
            tokio::time::sleep(Duration::from_secs_f64(0.1 / WARP)).await;
        }
    });
    let surfaced = rec
        .wait(
            "NAV_DEPTH",
            breach.t,
            |r| r.d < 0.5,
            Duration::from_secs(15),
        )
        .await;
    tokio::time::sleep(Duration::from_secs_f64(3.0 / WARP)).await;
    spin.abort();
    let posts = rogue.posts();
    drop(rogue);
    let recs = rec.records();
    let mut l = launcher;
    l.terminate();
    let out = tokio::task::spawn_blocking(move || {
        l.wait_for(Duration::from_secs(20));
        l.output()
    })
    .await
    .unwrap();
    let surfaced = surfaced.unwrap_or_else(|| panic!("did not surface:\n{out}"));
    // stopped within the surge lag's time and stopped since, whatever the rogue asks
    let stopped = recs
        .iter()
        .find(|r| r.key == "NAV_SPEED" && r.t > breach.t && r.d < 0.05)
        .map(|r| r.t)
        .expect("NAV_SPEED went to 0");
    assert!(
        stopped - breach.t < 3.0,
        "{:.2} s to stop",
        stopped - breach.t
    );
    let moving_after: Vec<f64> = recs
        .iter()
        .filter(|r| r.key == "NAV_SPEED" && r.t > stopped)
        .map(|r| r.d)
        .filter(|v| *v >= 0.05)
        .collect();
    assert!(moving_after.is_empty(), "{moving_after:?}");
    // the depth only falls after the breach (the buoyancy), though the rogue asks for 30 m
    let depths: Vec<f64> = recs
        .iter()
        .filter(|r| r.key == "NAV_DEPTH" && r.t > stopped)
        .map(|r| r.d)
        .collect();
    assert!(
        depths.windows(2).all(|w| w[1] <= w[0] + 1e-6),
        "the depth rose again"
    );
    // the heading held: no turn at the rogue's 20 deg/s
    let headings: Vec<f64> = recs
        .iter()
        .filter(|r| r.key == "NAV_HEADING" && r.t > stopped)
        .map(|r| r.d)
        .collect();
    let spread = headings.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - headings.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread < 2.0, "the heading moved {spread} deg");
    assert!(posts > 100, "{posts}");
    eprintln!(
        "figures: uSimAUV: breach at {limit} m; NAV_SPEED < 0.05 m/s {:.2} s after it and since, heading held within \
         {spread:.2} deg, surfaced {:.1} s after, while the rogue posted {posts} DESIRED_*",
        stopped - breach.t,
        surfaced.t - breach.t
    );
}

#[test]
fn hostile_configurations_are_refused_with_file_line_and_key() {
    // not beside a bench: the figures are timings
    let _one = ONE_AT_A_TIME.blocking_lock();
    let dir = temp_dir("envelope-config");
    for (name, block, key, needle) in [
        (
            "outside",
            "  region = pts={100,-50:200,-50:200,50:100,50}",
            "region",
            "uSimAUV's start x=0, y=0 (`start_pos` at",
        ),
        (
            "bowtie",
            "  region = pts={0,0:100,-50:100,0:0,-50}",
            "region",
            "not a convex polygon",
        ),
        (
            "negative",
            "  max_depth = -1",
            "max_depth",
            "0 (off) or more",
        ),
    ] {
        // the dive bench (uSimAUV starts at 0,0) with the envelope in its launch list
        let path = mission_for_test("dive", &dir, free_port(), |t| {
            t.replace(
                "  Run = uSimAUV   @ NewConsole = false\n",
                "  Run = pSafetyEnvelope @ NewConsole = false\n  Run = uSimAUV   @ NewConsole = false\n",
            ) + &format!(
                "\nProcessConfig = pSafetyEnvelope\n{{\n{block}\n  active_at_start = true\n}}\n"
            )
        });
        let text = std::fs::read_to_string(&path).unwrap();
        let line = 1 + text.lines().position(|l| l == block).unwrap();
        let out = std::process::Command::new(bin_dir().join("pSafetyEnvelope"))
            .arg(&path)
            .arg("--check")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        let at = format!("{}:{line}: key `{key}`", path.display());
        assert!(err.contains(&at) && err.contains(needle), "{name}: {err}");
        // the launcher refuses the mission before it starts anything
        let started = Instant::now();
        let mut l = Proc::start(
            "moos-launch",
            &[
                path.to_str().unwrap(),
                "--bin-dir",
                bin_dir().to_str().unwrap(),
                "--timeout",
                "10",
            ],
            &dir,
        );
        let status = l.wait_for(Duration::from_secs(20));
        let out = l.output();
        assert!(!status.success(), "{name}: {out}");
        assert!(out.contains(&at), "{name}: {out}");
        assert!(!out.contains("started uSimAUV"), "{name}: {out}");
        assert!(started.elapsed() < Duration::from_secs(10));
    }
}
