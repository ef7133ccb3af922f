//! mission-report as a user runs it: a mission, its obstacle file and a trajectory file in,
//! a summary, JSON and the maps out, and an exit code that says whether the run passed.

use std::path::{Path, PathBuf};
use std::process::Command;

fn setup(name: &str, rows: &[(f64, f64)]) -> (scratch::Scratch, PathBuf) {
    let dir = scratch::Scratch::new(&format!("mission-report-cli-{name}"));
    std::fs::write(
        dir.join("obs.txt"),
        "circle = x=5,y=2,radius=1,label=rock\n",
    )
    .unwrap();
    let mut csv = String::from("t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance\n");
    for (i, (x, y)) in rows.iter().enumerate() {
        csv.push_str(&format!("{},{x},{y},90,1,0,0\n", 100.0 + i as f64));
    }
    std::fs::write(dir.join("traj.csv"), csv).unwrap();
    let mission = dir.join("m.moos");
    std::fs::write(
        &mission,
        "ProcessConfig = uSimAUV\n{\n obstacle_file = obs.txt\n trajectory_file = traj.csv\n start_pos = x=0,y=0,heading=90\n}\n\
         ProcessConfig = pGuideDCF\n{\n waypoints = pts={5,0:10,0}\n capture_radius = 1\n}\n",
    )
    .unwrap();
    (dir, mission)
}

fn run(mission: &Path) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mission-report"))
        .arg(mission)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn a_clean_run_passes_and_writes_its_files() {
    let (dir, mission) = setup(
        "clean",
        &[(0.0, 0.0), (2.5, 0.0), (5.0, 0.0), (7.5, 0.0), (10.0, 0.0)],
    );
    let (code, out) = run(&mission);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("reached   yes (2 of 2 way-points)"), "{out}");
    assert!(out.contains("clearance 1.00 m"), "{out}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["t_reach"], 4.0);
    assert_eq!(summary["path_length"], 10.0);
    let svg = std::fs::read_to_string(dir.join("path.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") || svg.starts_with("<?xml"),
        "{}",
        &svg[..40.min(svg.len())]
    );
    assert!(std::fs::metadata(dir.join("path.png")).unwrap().len() > 100);
}

#[test]
fn a_collision_or_a_missed_waypoint_fails() {
    let (_dir, mission) = setup("hit", &[(0.0, 0.0), (5.0, 2.0), (10.0, 0.0)]);
    let (code, out) = run(&mission);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("COLLISION"), "{out}");
    let (_dir, mission) = setup("short", &[(0.0, 0.0), (2.0, 0.0)]);
    let (code, out) = run(&mission);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("reached   NO (0 of 2 way-points)"), "{out}");
}

#[test]
fn bad_input_is_exit_code_2_with_the_reason() {
    let (dir, mission) = setup("bad", &[(0.0, 0.0)]);
    std::fs::write(dir.join("traj.csv"), "nonsense\n").unwrap();
    let (code, out) = run(&mission);
    assert_eq!(code, Some(2), "{out}");
    assert!(
        out.contains("traj.csv") && out.contains("not a uSimAUV trajectory file"),
        "{out}"
    );
    let (code, out) = run(&dir.join("absent.moos"));
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("absent.moos"), "{out}");
}
