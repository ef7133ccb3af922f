//! The command line moos-launch relies on: --help offers --check, --check exits 0 or 2 with
//! file:line and creates nothing, -e prints a block that checks.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_iver2-frontseat"))
}

fn temp_dir(name: &str) -> scratch::Scratch {
    scratch::Scratch::new(&format!("iver2-frontseat-cli-{name}"))
}

#[test]
fn help_offers_check() {
    let out = bin().arg("--help").output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("--check") && help.contains("-e"), "{help}");
}

#[test]
fn check_passes_a_good_block_without_creating_anything() {
    let dir = temp_dir("good");
    let link = dir.join("tty");
    let traj = dir.join("out/t.csv");
    let m = dir.join("m.moos");
    std::fs::write(
        &m,
        format!(
            "LatOrigin = 43.8\nLongOrigin = -70.3\nProcessConfig = iver2-frontseat\n{{\n link = pty:{}\n trajectory_file = {}\n heading_gian = 2\n}}\n",
            link.display(),
            traj.display()
        ),
    )
    .unwrap();
    let out = bin().arg("--check").arg(&m).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("configuration of iver2-frontseat OK (1 warnings)"),
        "{err}"
    );
    assert!(err.contains("did you mean `heading_gain`"), "{err}");
    assert!(!link.exists() && !traj.exists() && !dir.join("out").exists());
}

#[test]
fn check_refuses_a_bad_block_at_its_line() {
    let dir = temp_dir("bad");
    let m = dir.join("m.moos");
    std::fs::write(
        &m,
        "LatOrigin = 43.8\nLongOrigin = -70.3\nProcessConfig = fs2\n{\n link = tcp:2001\n garble_fraction = 2\n}\n",
    )
    .unwrap();
    let out = bin().args(["--check"]).arg(&m).arg("fs2").output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{}:6", m.display())) && err.contains("garble_fraction"),
        "{err}"
    );
    // without the origin
    std::fs::write(&m, "ProcessConfig = iver2-frontseat\n{\n}\n").unwrap();
    let out = bin().arg(&m).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("LatOrigin"), "{err}");
    // no block
    let out = bin().arg("--check").arg(&m).arg("nobody").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_example_block_checks() {
    let out = bin().arg("-e").output().unwrap();
    assert!(out.status.success());
    let example = String::from_utf8(out.stdout).unwrap();
    let dir = temp_dir("example");
    std::fs::write(
        dir.join("obstacles.txt"),
        "circle = x=10,y=0,radius=1,label=a\n",
    )
    .unwrap();
    let m = dir.join("m.moos");
    std::fs::write(
        &m,
        format!("LatOrigin = 43.8\nLongOrigin = -70.3\n{example}"),
    )
    .unwrap();
    let out = bin().arg("--check").arg(&m).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("OK (0 warnings)"), "{err}");
}
