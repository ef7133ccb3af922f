//! The binary's command line: the example block is a valid block, the interface lists what it
//! subscribes and publishes, and `--check` accepts the shipped configurations and refuses a
//! bad one with the file, the line and the key.

use std::process::Command;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pSafetyEnvelope"))
}

fn workspace() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

#[test]
fn the_example_block_checks_and_the_interface_prints() {
    let out = exe().arg("-e").output().unwrap();
    assert!(out.status.success());
    let example = String::from_utf8(out.stdout).unwrap();
    assert!(example.starts_with("ProcessConfig = pSafetyEnvelope"));
    let dir = scratch::Scratch::new("envelope-cli");
    let m = dir.join("m.moos");
    std::fs::write(&m, format!("StrictConfig = true\n{example}\n")).unwrap();
    let out = exe().arg(&m).arg("--check").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = exe().arg("-i").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for want in [
        "Subscribes:",
        "Publishes:",
        "ENVELOPE_STATE",
        "ENVELOPE_BREACH",
        "ENVELOPE_RESET",
    ] {
        assert!(text.contains(want), "{want}: {text}");
    }
    let out = exe().arg("-v").output().unwrap();
    assert!(out.status.success());
}

#[test]
fn the_shipped_configurations_check() {
    let ws = workspace();
    for m in ["config/iver2/vehicle.moos", "mission/hil.moos"] {
        let out = exe().arg(ws.join(m)).arg("--check").output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{m}: {err}");
        assert!(err.contains("OK (0 warnings)"), "{m}: {err}");
    }
}

#[test]
fn a_bad_block_is_refused_with_file_line_and_key() {
    let dir = scratch::Scratch::new("envelope-cli-bad");
    let m = dir.join("bad.moos");
    std::fs::write(
        &m,
        "ProcessConfig = pSafetyEnvelope\n{\n  max_time = 60\n  nav_timeout = -2\n}\n",
    )
    .unwrap();
    let out = exe().arg(&m).arg("--check").output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{}:4", m.display())) && err.contains("nav_timeout"),
        "{err}"
    );
}
