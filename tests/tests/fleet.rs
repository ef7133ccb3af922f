//! The paper's four-vehicle study as a fleet: `mission/fleet/` (four vehicle communities and a
//! shoreside, each its own MOOSDB, sharing NODE_REPORTs through pShareLite over UDP) started by
//! one moos-launch with five mission files, until DCF_COMPLETE=true on every bus. Every vehicle
//! must reach its way-point without touching an obstacle, no two may come closer than 2 m, and
//! the shoreside's log must hold every vehicle's NODE_REPORT.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use e2e_tests::{Proc, bin_dir, free_port, report, temp_dir, workspace};
use moos_mcap::reader::LogFile;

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
/// includes and the relative paths hold), every port of theirs replaced by a free one.
fn fleet_missions(dir: &Path) -> Vec<PathBuf> {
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
            let path = to.join(from.file_name().unwrap());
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

#[test]
fn the_four_vehicle_study_runs_as_a_fleet_of_communities() {
    let dir = temp_dir("fleet");
    let missions = fleet_missions(&dir);
    assert_eq!(missions.len(), 5, "{missions:?}");
    let b = bin_dir().display().to_string();
    let mut args: Vec<String> = missions.iter().map(|m| m.display().to_string()).collect();
    args.extend(
        [
            "--bin-dir",
            &b,
            "--until",
            "DCF_COMPLETE=true",
            "--timeout",
            "900",
        ]
        .map(String::from),
    );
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
    let mut tracks = Vec::new();
    for v in VEHICLES {
        let mission = dir.join(format!("mission/fleet/{v}.moos"));
        let rdir = dir.join(format!("report-{v}"));
        let (status, summary, text) = report(&mission, &rdir);
        assert!(status.success(), "{v}: {text}");
        assert_eq!(summary["reached"], true, "{v}: {summary}");
        assert_eq!(summary["collided"], false, "{v}: {summary}");
        assert!(
            summary["min_clearance"].as_f64().unwrap() > 0.0,
            "{v}: {summary}"
        );
        tracks.push((
            v,
            trajectory(&dir.join(format!("out/fleet/{v}_trajectory.csv"))),
        ));
    }

    // No two vehicles closer than 2 m.
    for i in 0..tracks.len() {
        for j in i + 1..tracks.len() {
            let ((a, ta), (b, tb)) = (&tracks[i], &tracks[j]);
            assert!(
                ta.len() > 100 && tb.len() > 100,
                "{a}: {}, {b}: {}",
                ta.len(),
                tb.len()
            );
            let d = min_distance(ta, tb);
            eprintln!("{a}-{b}: closest {d:.2} m");
            assert!(d >= 2.0, "{a} and {b} came within {d:.2} m");
        }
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
    let names: BTreeSet<String> = f
        .moos_messages()
        .map(|(_, m)| m.unwrap())
        .filter(|m| m.key_str() == "NODE_REPORT")
        .filter_map(|m| {
            m.sval_str()
                .split(',')
                .find_map(|kv| kv.trim().strip_prefix("NAME=").map(str::to_string))
        })
        .collect();
    assert_eq!(
        names,
        VEHICLES
            .iter()
            .map(|v| v.to_string())
            .collect::<BTreeSet<_>>(),
        "NODE_REPORT names in the shoreside's log"
    );
}
