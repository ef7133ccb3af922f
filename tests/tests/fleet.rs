//! The paper's four-vehicle study as a fleet: `mission/fleet/` (four vehicle communities and a
//! shoreside, each its own MOOSDB, sharing NODE_REPORTs through pShareLite over UDP) started by
//! one moos-launch with five mission files, until DCF_COMPLETE=true on every bus.
//! - With one datagram in five lost on every vehicle's routes, every vehicle must reach its
//!   way-point without touching an obstacle, no two may come closer than 2 m, and the
//!   shoreside's log must hold every vehicle's NODE_REPORT, with the gaps the loss makes.
//! - With one vehicle's share app killed on the way, that vehicle must stop (it hears no one),
//!   and the other three must reach their way-points keeping clear of it.
//!
//! The fleets run one at a time: each is 19 processes on a machine of 2 cores.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::Mutex;

use e2e_tests::{Proc, bin_dir, free_port, report, temp_dir, wait_for_port, wait_mail, workspace};
use moos_lite::client::{Client, ClientConfig};
use moos_mcap::reader::LogFile;

/// One fleet at a time.
static FLEET: Mutex<()> = Mutex::const_new(());

const VEHICLES: [&str; 4] = ["alpha", "bravo", "charlie", "delta"];

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Replaces every whole number `from` (not part of a longer number) by `to`.
fn replace_number(text: &str, from: &str, to: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::new();
    let mut i = 0;
    while i < text.len() {
        let here = text[i..].starts_with(from)
            && (i == 0 || !b[i - 1].is_ascii_digit())
            && b.get(i + from.len()).is_none_or(|c| !c.is_ascii_digit());
        if here {
            out.push_str(to);
            i += from.len();
        } else {
            let c = text[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

/// The fleet's files copied under `dir` (mission/fleet/ and config/fleet/, so that the
/// includes and the relative paths hold), every port of theirs replaced by a free one, and
/// each file's text passed through `edit` (with the file's name).
fn fleet_missions(dir: &Path, edit: impl Fn(&str, String) -> String) -> Vec<PathBuf> {
    // the DBs' ServerPorts (shoreside, then the vehicles) and the pShareLite input ports
    let mut ports: Vec<(String, String)> = Vec::new();
    for p in 9100..=9104 {
        ports.push((p.to_string(), free_port().to_string()));
    }
    for p in 9300..=9304 {
        ports.push((p.to_string(), free_udp_port().to_string()));
    }
    let mut missions = Vec::new();
    for sub in ["mission/fleet", "config/fleet"] {
        let to = dir.join(sub);
        std::fs::create_dir_all(&to).unwrap();
        let mut names: Vec<PathBuf> = std::fs::read_dir(workspace().join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        for from in names {
            let mut text = std::fs::read_to_string(&from).unwrap();
            for (old, new) in &ports {
                text = replace_number(&text, old, new);
            }
            let name = from.file_name().unwrap().to_str().unwrap();
            let text = edit(name, text);
            let path = to.join(name);
            std::fs::write(&path, text).unwrap();
            if sub == "mission/fleet" && path.extension().is_some_and(|e| e == "moos") {
                missions.push(path);
            }
        }
    }
    missions
}

/// (t, x, y) rows of a trajectory CSV.
fn trajectory(path: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',').map(|v| v.trim().parse::<f64>());
            Some((f.next()?.ok()?, f.next()?.ok()?, f.next()?.ok()?))
        })
        .collect()
}

/// The smallest distance between two vehicles, each sample of `a` paired with the sample of
/// `b` nearest in time (both sorted by time, on the same MOOS clock).
fn min_distance(a: &[(f64, f64, f64)], b: &[(f64, f64, f64)]) -> f64 {
    let mut j = 0;
    let mut min = f64::INFINITY;
    for &(t, x, y) in a {
        while j + 1 < b.len() && (b[j + 1].0 - t).abs() <= (b[j].0 - t).abs() {
            j += 1;
        }
        let (_, bx, by) = b[j];
        min = min.min((x - bx).hypot(y - by));
    }
    min
}

/// The launcher's arguments for the fleet's five files.
fn launch_args(missions: &[PathBuf], timeout: &str) -> Vec<String> {
    let b = bin_dir().display().to_string();
    let mut args: Vec<String> = missions.iter().map(|m| m.display().to_string()).collect();
    args.extend(
        [
            "--bin-dir",
            &b,
            "--until",
            "DCF_COMPLETE=true",
            "--timeout",
            timeout,
        ]
        .map(String::from),
    );
    args
}

/// The ServerPort of a mission file.
fn server_port(mission: &Path) -> u16 {
    std::fs::read_to_string(mission)
        .unwrap()
        .lines()
        .find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == "ServerPort").then(|| v.trim().parse().unwrap())
        })
        .unwrap()
}

/// A trajectory's rows.
type Track = Vec<(f64, f64, f64)>;

/// Each vehicle's trajectory, checked to be long enough.
fn tracks(dir: &Path) -> Vec<(&'static str, Track)> {
    VEHICLES
        .iter()
        .map(|v| {
            let t = trajectory(&dir.join(format!("out/fleet/{v}_trajectory.csv")));
            assert!(t.len() > 100, "{v}: {} samples", t.len());
            (*v, t)
        })
        .collect()
}

/// No two vehicles closer than 2 m.
fn assert_apart(tracks: &[(&str, Track)]) {
    for i in 0..tracks.len() {
        for j in i + 1..tracks.len() {
            let ((a, ta), (b, tb)) = (&tracks[i], &tracks[j]);
            let d = min_distance(ta, tb);
            eprintln!("{a}-{b}: closest {d:.2} m");
            assert!(d >= 2.0, "{a} and {b} came within {d:.2} m");
        }
    }
}

/// mission-report on a vehicle: (reached, collided, summary).
fn vehicle_report(dir: &Path, v: &str) -> (bool, bool, serde_json::Value) {
    let mission = dir.join(format!("mission/fleet/{v}.moos"));
    let (_, summary, text) = report(&mission, &dir.join(format!("report-{v}")));
    let reached = summary["reached"]
        .as_bool()
        .unwrap_or_else(|| panic!("{v}: {text}"));
    let collided = summary["collided"].as_bool().unwrap();
    (reached, collided, summary)
}

#[test]
fn the_four_vehicle_study_runs_as_a_fleet_of_communities_through_a_lossy_link() {
    let _one = FLEET.blocking_lock();
    let dir = temp_dir("fleet");
    // one outgoing datagram in five lost, each vehicle with its own draws
    let missions = fleet_missions(&dir, |name, text| match name {
        "vehicle.moos" => text.replace(
            "  bind_loopback = true\n",
            "  bind_loopback = true\n  simulated_loss = 0.2\n  loss_seed = ${SHARE_IN}\n",
        ),
        _ => text,
    });
    assert_eq!(missions.len(), 5, "{missions:?}");
    let args = launch_args(&missions, "900");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut l = Proc::start("moos-launch", &args, &dir);
    let status = l.wait_for(Duration::from_secs(240));
    let out = l.output();
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(
        out.contains("PASSED: DCF_COMPLETE=true on all 5 communities"),
        "{out}"
    );
    for v in VEHICLES.iter().chain(&["shoreside"]) {
        assert!(
            out.contains(&format!("DCF_COMPLETE=true held on {v}")),
            "{v}:\n{out}"
        );
    }
    // every line says its community and its app
    for v in VEHICLES {
        for app in ["MOOSDB", "uSimAUV", "pGuideDCF", "pShare"] {
            assert!(out.contains(&format!("[{v}:{app}] ")), "{v}:{app}:\n{out}");
        }
    }
    assert!(out.contains("[shoreside:pLogMCAP] "), "{out}");

    // A clean end: every community's apps stopped before the first DB went down.
    for bad in ["lost the MOOSDB", "reconnecting", "ignored SIGTERM"] {
        assert!(!out.contains(bad), "`{bad}` in a passed mission:\n{out}");
    }
    let first_db_down = out
        .find("MOOSDB shutting down")
        .expect("the DBs' last lines");
    for v in VEHICLES {
        for app in ["uSimAUV", "pGuideDCF", "pShare"] {
            let prefix = format!("[{v}:{app}] ");
            let stopped = out
                .lines()
                .find(|l| l.starts_with(&prefix) && l.ends_with(&format!("{app} stopped")))
                .unwrap_or_else(|| panic!("{v}:{app} did not stop by itself:\n{out}"));
            assert!(
                out.find(stopped).unwrap() < first_db_down,
                "{v}:{app} stopped after a DB:\n{out}"
            );
        }
    }

    // Every vehicle reached its way-points without a collision (mission-report on the truth).
    for v in VEHICLES {
        let (reached, collided, summary) = vehicle_report(&dir, v);
        assert!(reached && !collided, "{v}: {summary}");
        assert!(
            summary["min_clearance"].as_f64().unwrap() > 0.0,
            "{v}: {summary}"
        );
    }
    assert_apart(&tracks(&dir));
    // and the fleet's own report: one table, one summary, one map
    let fleet: Vec<PathBuf> = VEHICLES
        .iter()
        .map(|v| dir.join(format!("mission/fleet/{v}.moos")))
        .collect();
    let rep = std::process::Command::new(bin_dir().join("mission-report"))
        .args(&fleet)
        .arg("--out")
        .arg(dir.join("report-fleet"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&rep.stdout).into_owned();
    assert!(
        rep.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&rep.stderr)
    );
    assert!(text.contains("bus        all reached: yes"), "{text}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("report-fleet/fleet_summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["bus"]["vehicles"].as_array().unwrap().len(), 4);
    assert_eq!(summary["bus"]["separations"].as_array().unwrap().len(), 6);
    assert!(
        summary["bus"]["separations"][0]["distance"]
            .as_f64()
            .unwrap()
            >= 2.0
    );
    for f in ["fleet.svg", "fleet.png"] {
        assert!(
            std::fs::metadata(dir.join("report-fleet").join(f))
                .unwrap()
                .len()
                > 1000
        );
    }

    // The shoreside's log holds NODE_REPORTs of all four, received through pShareLite.
    let logs: Vec<PathBuf> = std::fs::read_dir(dir.join("out/fleet"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert_eq!(logs.len(), 1, "{logs:?}");
    let f = LogFile::open(&logs[0]).unwrap();
    assert!(f.complete, "{:?}", f.damage);
    // each vehicle's reports, by the MOOS time of their sending
    let mut sent: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for m in f.moos_messages().map(|(_, m)| m.unwrap()) {
        if m.key_str() == "NODE_REPORT"
            && let Some(name) = m
                .sval_str()
                .split(',')
                .find_map(|kv| kv.trim().strip_prefix("NAME=").map(str::to_string))
        {
            sent.entry(name).or_default().push(m.time);
        }
    }
    let names: BTreeSet<String> = sent.keys().cloned().collect();
    // The route sends one report each 0.2 s (5 Hz): with one in five lost, about one interval
    // in five is 0.4 s or more.
    for (name, times) in &sent {
        let gaps = times.windows(2).filter(|w| w[1] - w[0] > 0.35).count();
        let share = gaps as f64 / (times.len() - 1) as f64;
        eprintln!(
            "{name}: {} reports, {:.0} % gaps",
            times.len(),
            100.0 * share
        );
        assert!(
            (0.1..0.35).contains(&share),
            "{name}: {:.0} % of the intervals are gaps",
            100.0 * share
        );
    }
    assert_eq!(
        names,
        VEHICLES
            .iter()
            .map(|v| v.to_string())
            .collect::<BTreeSet<_>>(),
        "NODE_REPORT names in the shoreside's log"
    );
}

/// The pShareLite process of a vehicle (found by its mission file on its command line).
fn share_pid(mission: &Path) -> i32 {
    let want = mission.display().to_string();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        if args.first().is_some_and(|a| a.ends_with("pShareLite")) && args.contains(&want) {
            return pid;
        }
    }
    panic!("no pShareLite running {want}");
}

/// A vehicle cut off from the fleet on its way (its share app killed: it neither sends nor
/// hears a report) stops, because it hears no one; the other three reach their way-points
/// keeping clear of the region it can be in.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_vehicle_cut_off_from_the_fleet_stops_and_the_others_keep_clear_of_it() {
    let _one = FLEET.lock().await;
    let dir = temp_dir("fleet-cut");
    let missions = fleet_missions(&dir, |_, text| text);
    let alpha = dir.join("mission/fleet/alpha.moos");
    let port = server_port(&alpha);
    let args = launch_args(&missions, "250");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut l = Proc::start("moos-launch", &args, &dir);
    wait_for_port(port, Duration::from_secs(30));
    let (client, mut mail) =
        Client::start(ClientConfig::new("cut-off-test").server("127.0.0.1", port)).unwrap();
    for v in ["NAV_X", "DCF_STATUS"] {
        client.register(v, 0.0).await.unwrap();
    }
    // alpha goes east from x = 2: cut it off at x = 14, well before the middle
    let at = wait_mail(
        &mut mail,
        "NAV_X",
        |m| m.dval > 14.0,
        Duration::from_secs(60),
    )
    .await
    .expect("alpha on its way");
    let pid = share_pid(&alpha);
    let killed = std::process::Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let stopped = wait_mail(
        &mut mail,
        "DCF_STATUS",
        |m| m.sval_str().starts_with("state=no_comms"),
        Duration::from_secs(30),
    )
    .await
    .expect("alpha stops: it hears no one");
    eprintln!(
        "alpha cut off at x = {:.2} (MOOS {:.1}), stopped at MOOS {:.1}",
        at.dval, at.time, stopped.time
    );
    client.close().await;

    let status = tokio::task::spawn_blocking(move || {
        let s = l.wait_for(Duration::from_secs(240));
        (s, l.output())
    })
    .await
    .unwrap();
    let (status, out) = status;
    assert!(!status.success(), "alpha cannot arrive:\n{out}");
    assert!(
        out.contains("not reached within 250 s of MOOS time on alpha\n"),
        "the others must arrive:\n{out}"
    );
    assert!(
        out.lines().any(|l| l.starts_with("moos-launch: ")
            && l.contains("alpha")
            && l.contains("pShare")
            && l.contains(" exited (")),
        "the launcher reports the killed app:\n{out}"
    );

    for v in ["bravo", "charlie", "delta"] {
        let (reached, collided, summary) = vehicle_report(&dir, v);
        assert!(reached && !collided, "{v}: {summary}");
    }
    let (reached, collided, summary) = vehicle_report(&dir, "alpha");
    assert!(!reached && !collided, "alpha: {summary}");
    let tracks = tracks(&dir);
    assert_apart(&tracks);
    // alpha went no further than the fleet rule lets the others assume: (comms_timeout + 1 s)
    // at top speed and the braking distance, 1.5 x 2.5 + 1.5 m, from where it was last heard
    let a = &tracks[0].1;
    let from = a.iter().find(|s| s.0 >= at.time).unwrap();
    let last = a.last().unwrap();
    let went = (last.1 - from.1).hypot(last.2 - from.2);
    eprintln!("alpha went {went:.2} m after it was cut off");
    assert!(
        went < 1.55 * 2.5 + 1.6,
        "alpha went {went:.2} m on, cut off"
    );
    // and it is at rest: the last second of its track does not move
    let rest = a.iter().rev().take_while(|s| s.0 >= last.0 - 1.0);
    for s in rest {
        assert!(
            (s.1 - last.1).hypot(s.2 - last.2) < 0.01,
            "{s:?} vs {last:?}"
        );
    }
}
