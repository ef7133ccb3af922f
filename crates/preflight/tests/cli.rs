//! The command line: its help lists every check, and a mission it cannot read is exit code 2
//! with the file named. (The checks against a front seat are in tests/tests/preflight.rs.)

use std::process::Command;

fn preflight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_iver2-preflight"))
}

#[test]
fn the_help_names_every_check() {
    let out = preflight().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for check in [
        "apps",
        "port",
        "serial",
        "front seat",
        "gps",
        "compass",
        "mode",
        "clock",
        "disk",
        "region",
        "depth",
        "duration",
    ] {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{check} "))),
            "{check} missing:\n{text}"
        );
    }
}

#[test]
fn a_mission_that_cannot_be_read_is_exit_code_2_naming_it() {
    let out = preflight()
        .arg("/nonexistent/vehicle.moos")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("/nonexistent/vehicle.moos"), "{text}");
}
