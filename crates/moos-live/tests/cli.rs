//! The pFoxglove executable as a user starts it (this test also makes `cargo test --workspace`
//! build the executable the end-to-end tests run).

use std::process::Command;

#[test]
fn example_block_and_interface_print_and_exit() {
    let exe = env!("CARGO_BIN_EXE_pFoxglove");
    let e = Command::new(exe).arg("-e").output().unwrap();
    assert!(e.status.success());
    let text = String::from_utf8_lossy(&e.stdout);
    assert!(
        text.contains("ProcessConfig = pFoxglove") && text.contains("allow_publish"),
        "{text}"
    );
    let i = Command::new(exe).arg("--interface").output().unwrap();
    assert!(String::from_utf8_lossy(&i.stdout).contains("foxglove.sdk.v1"));
}

#[test]
fn check_passes_a_good_block_and_names_the_line_of_a_bad_one() {
    let exe = env!("CARGO_BIN_EXE_pFoxglove");
    let dir = scratch::Scratch::new("pfoxglove-check");
    let write = |name: &str, block: &str| {
        let p = dir.join(name);
        std::fs::write(
            &p,
            format!("ServerPort = 9000\nCommunity = auv1\n\nProcessConfig = pFoxglove\n{{\n{block}\n}}\n"),
        )
        .unwrap();
        p
    };
    let good = write(
        "good.moos",
        "  bind = 127.0.0.1:8765\n  allow_publish = DEPLOY",
    );
    let out = Command::new(exe)
        .arg("--check")
        .arg(&good)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && err.contains("configuration of pFoxglove OK"),
        "{err}"
    );
    let bad = write("bad.moos", "  AppTick = 20\n  bind = everywhere");
    let out = Command::new(exe).arg("--check").arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("bad.moos:7") && err.contains("bind"), "{err}");
}
