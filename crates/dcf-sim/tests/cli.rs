//! The `dcf-sim` binary end to end, and scenario errors naming their field.
#[path = "../../dcf/tests/common/mod.rs"]
mod common;

use dcf_sim::scenario::Scenario;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dcf-sim"))
}

fn tmpdir(name: &str) -> scratch::Scratch {
    scratch::Scratch::new(&format!("dcf-sim-test-{name}"))
}

#[test]
fn run_writes_summary_trajectory_and_plots() {
    let ex = common::shared_dcf().join("examples");
    let out = tmpdir("run");
    for plot in ["map.svg", "map.png"] {
        let st = bin()
            .arg("run")
            .arg(ex.join("one_obstacle.json"))
            .arg("--summary")
            .arg(out.join("s.json"))
            .arg("--trajectory")
            .arg(out.join("t.csv"))
            .arg("--plot")
            .arg(out.join(plot))
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("s.json")).unwrap()).unwrap();
    let want: serde_json::Value =
        serde_json::from_str(&common::read(&ex.join("one_obstacle.summary.json"))).unwrap();
    assert_eq!(summary["runs"].as_array().unwrap().len(), 3);
    assert_eq!(summary["scenario"], want["scenario"]);
    assert_eq!(
        summary["runs"][1]["vehicles"][0]["t_reach"],
        want["runs"][1]["vehicles"][0]["t_reach"]
    );
    let csv = std::fs::read_to_string(out.join("t.csv")).unwrap();
    assert!(csv.starts_with("run,vehicle,t,x,y,heading_deg,speed,yaw_rate_deg_s\n"));
    assert!(csv.contains("\n0,auv,0.0,10.0,30.0,90.0,0.0,0.0\n"));
    // The whole run, not only 30 s.
    let last: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
    assert_eq!(last[0], "2");
    assert!(
        (last[2].parse::<f64>().unwrap() - 45.0).abs() < 1e-9,
        "{last:?}"
    );
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("a_s = 5") && svg.matches("<polyline").count() >= 3
    );
    let png = std::fs::read(out.join("map.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // --profile overrides the file's profile.
    let st = bin()
        .arg("run")
        .arg(ex.join("open_water.json"))
        .args(["--profile", "robust", "--summary"])
        .arg(out.join("r.json"))
        .arg("--trajectory")
        .arg(out.join("r.csv"))
        .output()
        .unwrap();
    assert!(st.status.success());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["profile"], "robust");
    assert_eq!(r["runs"][0]["vehicles"][0]["reached"], true);
}

#[test]
fn bad_scenario_is_rejected_naming_the_field() {
    let out = tmpdir("bad");
    let path = out.join("bad.json");
    std::fs::write(
        &path,
        r#"{"obstacles": [], "vehicles": [{"start": [0, 0], "heading_deg": 0, "waypoints": [[1, 2, 3]]}]}"#,
    )
    .unwrap();
    let st = bin()
        .arg("run")
        .arg(&path)
        .arg("--summary")
        .arg(out.join("s.json"))
        .arg("--trajectory")
        .arg(out.join("t.csv"))
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("vehicles[0].waypoints[0]"), "{err}");
    assert!(!out.join("s.json").exists());
}

fn field_of(json: &str) -> String {
    Scenario::from_json(json)
        .expect_err("must be rejected")
        .field
}

#[test]
fn schema_violations_name_their_field() {
    let v = r#""vehicles": [{"start": [0, 0], "heading_deg": 0, "waypoints": [[1, 2]]}]"#;
    assert_eq!(
        field_of(&format!(r#"{{"obstacles": [], {v}, "colour": 1}}"#)),
        "colour"
    );
    assert_eq!(field_of(r#"{"obstacles": []}"#), "vehicles");
    assert_eq!(
        field_of(&format!(r#"{{"obstacles": [], {v}, "dt": 0}}"#)),
        "dt"
    );
    assert_eq!(
        field_of(&format!(r#"{{"obstacles": [], {v}, "profile": "fast"}}"#)),
        "profile"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [{{"type": "circle", "center": [1, 1], "radius": -1}}], {v}}}"#
        )),
        "obstacles[0].radius"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [{{"type": "square", "center": [1, 1]}}], {v}}}"#
        )),
        "obstacles[0].type"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [{{"type": "polygon", "vertices": [[0,0],[1,0]]}}], {v}}}"#
        )),
        "obstacles[0].vertices"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [{{"type": "polygon", "vertices": [[0,0],[4,0],[4,4],[2,1],[0,4]]}}], {v}}}"#
        )),
        "obstacles[0].vertices"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [], {v}, "guidance": {{"a_x": 1}}}}"#
        )),
        "guidance.a_x"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [], {v}, "guidance": {{"occlusion": "some"}}}}"#
        )),
        "guidance.occlusion"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [], {v}, "dynamics": {{"t_v": "x"}}}}"#
        )),
        "dynamics.t_v"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [], {v}, "sweep": {{"parameter": "guidance.occlusion", "values": [1]}}}}"#
        )),
        "sweep.parameter"
    );
    assert_eq!(
        field_of(&format!(
            r#"{{"obstacles": [], {v}, "sweep": {{"parameter": "guidance.a_s", "values": []}}}}"#
        )),
        "sweep.values"
    );
    assert_eq!(
        field_of(
            r#"{"obstacles": [], "vehicles": [{"start": [0, 0], "heading_deg": 0, "waypoints": []}]}"#
        ),
        "vehicles[0].waypoints"
    );
    assert_eq!(
        field_of(r#"{"obstacles": [], "vehicles": [{"start": [0, 0], "waypoints": [[1, 1]]}]}"#),
        "vehicles[0].heading_deg"
    );
}

#[test]
fn settings_and_sweep_apply_on_the_profile_defaults() {
    let scn = Scenario::from_json(
        r#"{"obstacles": [], "vehicles": [{"start": [0, 0], "heading_deg": 0, "waypoints": [[1, 2]]}],
            "dt": 0.05, "guidance": {"a_r": 3.0, "yaw_law": "literal"}, "dynamics": {"w_max_deg_s": 20},
            "sweep": {"parameter": "guidance.a_s", "values": [0.5, 7]}}"#,
    )
    .unwrap();
    let cfg = scn.run_config(dcf::Profile::Paper, Some(7.0)).unwrap();
    assert_eq!((cfg.dt, cfg.guidance.dt), (0.05, 0.05));
    assert_eq!((cfg.guidance.a_s, cfg.guidance.a_r), (7.0, 3.0));
    assert_eq!(cfg.guidance.yaw_law, dcf::YawLaw::Literal);
    assert!((cfg.guidance.limits.w_max - 20f64.to_radians()).abs() < 1e-15);
    assert_eq!(cfg.t_max, 150.0);
    let robust = scn.run_config(dcf::Profile::Robust, None).unwrap();
    assert_eq!(robust.guidance.law, dcf::Law::Robust);
    assert_eq!(robust.guidance.a_r, 3.0);
}

/// The `disturbance` section: a current carries the vehicle over the ground, navigation noise
/// reaches the guidance, and a run is the same for the same seed.
#[test]
fn a_current_and_navigation_noise_disturb_the_run() {
    use dcf_sim::batch::{BatchOptions, run_batch};
    let scn = |extra: &str| {
        Scenario::from_json(&format!(
            r#"{{"profile": "robust", "t_max": 120, "obstacles": [{{"type": "circle", "center": [20, 0.5], "radius": 2}}],
                "vehicles": [{{"start": [0, 0], "heading_deg": 90, "waypoints": [[40, 0]]}}]{extra}}}"#
        ))
        .unwrap()
    };
    let run = |s: &Scenario| {
        let r = run_batch(s, dcf::Profile::Robust, BatchOptions::default(), |_, _| {}).unwrap();
        (r.summary.runs[0].vehicles[0].clone(), r.paths[0][0].clone())
    };
    let (calm, calm_path) = run(&scn(""));
    let water = r#", "disturbance": {"current_north": 0.4, "current_sigma": 0.05, "position_sigma": 0.3, "heading_sigma_deg": 1, "seed": 4}"#;
    let cfg = scn(water).run_config(dcf::Profile::Robust, None).unwrap();
    assert_eq!(cfg.disturbance.current, dcf::Vec2::new(0.0, 0.4));
    assert_eq!(
        (cfg.disturbance.position_sigma, cfg.disturbance.seed),
        (0.3, 4)
    );
    let (rough, rough_path) = run(&scn(water));
    for v in [&calm, &rough] {
        assert!(v.reached && !v.collided, "{v:?}");
    }
    assert_ne!(calm_path, rough_path);
    // the same seed, the same run, sample for sample
    assert_eq!(run(&scn(water)).1, rough_path);
    // a current the law does not know about moves the path north of the calm one somewhere
    let drift = rough_path
        .iter()
        .zip(&calm_path)
        .map(|(r, c)| r.y - c.y)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(drift > 0.3, "{drift}");
    let bad = Scenario::from_json(
        r#"{"obstacles": [], "vehicles": [{"start": [0, 0], "heading_deg": 0, "waypoints": [[1, 2]]}],
            "disturbance": {"current_speed": 1}}"#,
    )
    .unwrap_err();
    assert!(
        bad.to_string().contains("disturbance.current_speed"),
        "{bad}"
    );
}

/// `dcf-sim field` writes each field as uSimAUV's obstacle file (read back by the same parser
/// uSimAUV and pGuideDCF use) and a JSON description for runs on the bus.
#[test]
fn field_exports_obstacle_files_for_the_bus() {
    let out = tmpdir("field");
    let st = bin()
        .args([
            "field", "--family", "dense", "--seed", "1", "--first", "3", "--count", "2", "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for i in [3, 4] {
        let scn = dcf_sim::fields::dense_field(1, i);
        let path = out.join(format!("dense-{i}.txt"));
        let text = std::fs::read_to_string(&path).unwrap();
        let read = dcf_moos::obstacle_file::parse_obstacles(&text, &path).unwrap();
        assert_eq!(read.len(), scn.obstacles.len());
        for (a, b) in read.iter().zip(&scn.obstacles) {
            for p in [dcf::Vec2::new(40.0, 25.0), dcf::Vec2::new(10.0, 3.0)] {
                let (da, db) = (a.obstacle.signed_distance(p), b.obstacle.signed_distance(p));
                assert!((da - db).abs() < 1e-9, "{da} {db}");
            }
        }
        let j: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("dense-{i}.json"))).unwrap(),
        )
        .unwrap();
        let v = &scn.vehicles[0];
        assert_eq!(j["start"][0].as_f64().unwrap(), v.start.x);
        assert_eq!(j["goal"][1].as_f64().unwrap(), v.waypoints[0].y);
        assert_eq!(j["heading_deg"].as_f64().unwrap(), v.heading_deg);
        assert_eq!(
            j["obstacles"].as_array().unwrap().len(),
            scn.obstacles.len()
        );
        assert_eq!(
            j["solvable"].as_bool().unwrap(),
            dcf_sim::fields::solvable_at(&scn, 1.5)
        );
        assert!(j["t_lower_bound"].as_f64().unwrap() > 70.0 / 1.6);
        assert!(
            j["t_current_bound"].is_null(),
            "no current, no current bound"
        );
    }
    // with a steady current along the way (the fields run west to east): the least time in
    // it, below the still-water bound and above the straight line at the ground speed v + 0.2
    let st = bin()
        .args([
            "field",
            "--seed",
            "2",
            "--count",
            "1",
            "--current",
            "0.2,0",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("classic-0.json")).unwrap())
            .unwrap();
    let (s, g) = (&j["start"], &j["goal"]);
    let straight = (s[0].as_f64().unwrap() - g[0].as_f64().unwrap())
        .hypot(s[1].as_f64().unwrap() - g[1].as_f64().unwrap());
    let t = j["t_current_bound"].as_f64().unwrap();
    assert!(t < j["t_lower_bound"].as_f64().unwrap(), "{j}");
    let v = dcf::GuidanceParams::robust().limits.v_max;
    assert!(
        t > (straight - 1.0) / (v + 0.2) * 0.99,
        "{t} against {straight} m"
    );
    assert_eq!(j["current"][0].as_f64().unwrap(), 0.2);
    // a current given by halves is an error that says so
    let bad = bin()
        .args(["field", "--current", "0.2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--current EAST,NORTH"));
}
