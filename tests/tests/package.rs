//! The Debian package (`scripts/package-deb.sh`): made from the executables the tests run, taken
//! apart into a scratch root with `dpkg -x`, and checked there: every program answers
//! `--version`, moos-launch checks the installed vehicle mission and every app's block with
//! `--check`, and systemd accepts the unit with the package's paths.

use std::path::{Path, PathBuf};
use std::process::Command;

use e2e_tests::{bin_dir, temp_dir, workspace};

/// The programs the package installs in /usr/bin.
const PROGRAMS: &[&str] = &[
    "moos-launch",
    "moosdb-lite",
    "moos-scope",
    "pGuideDCF",
    "pSafetyEnvelope",
    "iIver2",
    "pLogMCAP",
    "moos-mcap",
    "pShareLite",
    "pFoxglove",
    "mission-report",
    "iver2-preflight",
    "uSimAUV",
    "iver2-frontseat",
];

fn run(cmd: &mut Command) -> (bool, String) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

fn build_package(out: &Path) -> PathBuf {
    let (ok, text) = run(Command::new("bash")
        .arg(workspace().join("scripts/package-deb.sh"))
        .arg("--bin-dir")
        .arg(bin_dir())
        .arg("--out")
        .arg(out));
    assert!(ok, "package-deb.sh failed:\n{text}");
    let debs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "deb"))
        .collect();
    assert_eq!(debs.len(), 1, "{debs:?}");
    debs[0].clone()
}

#[test]
fn the_package_installs_its_programs_configuration_and_service_where_they_belong() {
    let dir = temp_dir("package");
    let deb = build_package(&dir);
    let version = env!("CARGO_PKG_VERSION");
    let (ok, fields) = run(Command::new("dpkg-deb").arg("-f").arg(&deb).args([
        "Package",
        "Version",
        "Architecture",
    ]));
    assert!(ok, "{fields}");
    assert!(fields.contains("Package: iver2-dcf"), "{fields}");
    assert!(fields.contains(&format!("Version: {version}")), "{fields}");
    let name = deb.file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with(&format!("iver2-dcf_{version}_")), "{name}");

    // taken apart into a scratch root
    let root = dir.join("root");
    let (ok, text) = run(Command::new("dpkg").arg("-x").arg(&deb).arg(&root));
    assert!(ok, "dpkg -x: {text}");
    for p in PROGRAMS {
        let exe = root.join("usr/bin").join(p);
        let (ok, text) = run(Command::new(&exe).arg("--version"));
        assert!(ok, "{p} --version: {text}");
        assert_eq!(text.trim(), format!("{p} {version}"), "{p}");
    }
    let etc = root.join("etc/iver2-dcf");
    let vehicle = std::fs::read_to_string(etc.join("vehicle.moos")).unwrap();
    assert!(
        vehicle
            .lines()
            .any(|l| l.starts_with("define: LOG_DIR") && l.ends_with("= /var/log/iver2-dcf")),
        "the logs go to /var/log/iver2-dcf"
    );
    assert!(root.join("var/log/iver2-dcf").is_dir());
    // the configuration is kept on upgrade: every file of /etc is a conffile
    let ctrl = dir.join("ctrl");
    let (ok, text) = run(Command::new("dpkg-deb").arg("-e").arg(&deb).arg(&ctrl));
    assert!(ok, "{text}");
    let conffiles = std::fs::read_to_string(ctrl.join("conffiles")).unwrap();
    for f in [
        "vehicle.moos",
        "iIver2.moos",
        "pGuideDCF.moos",
        "pLogMCAP.moos",
        "pSafetyEnvelope.moos",
    ] {
        assert!(etc.join(f).is_file(), "{f}");
        assert!(
            conffiles
                .lines()
                .any(|l| l == format!("/etc/iver2-dcf/{f}")),
            "{f} is not a conffile: {conffiles}"
        );
    }

    // the installed mission checks: every executable found, every block accepted
    let (ok, text) = run(Command::new(root.join("usr/bin/moos-launch"))
        .arg("--check")
        .arg(etc.join("vehicle.moos"))
        .arg("--bin-dir")
        .arg(root.join("usr/bin"))
        .env("PATH", "/usr/bin:/bin"));
    assert!(ok, "moos-launch --check on the installed mission:\n{text}");
    assert!(
        text.contains("5 processes, every executable found, 4 blocks checked"),
        "{text}"
    );
    assert!(text.contains("check passed: nothing started"), "{text}");

    // the service: moos-launch on the installed mission, restarted on failure, into the journal
    let unit_path = root.join("lib/systemd/system/iver2-dcf.service");
    let unit = std::fs::read_to_string(&unit_path).unwrap();
    for line in [
        "ExecStart=/usr/bin/moos-launch /etc/iver2-dcf/vehicle.moos --bin-dir /usr/bin",
        "Restart=on-failure",
        "StandardOutput=journal",
        "WorkingDirectory=/var/log/iver2-dcf",
        "WantedBy=multi-user.target",
    ] {
        assert!(unit.lines().any(|l| l == line), "no `{line}` in the unit");
    }
    // systemd's own check, with the package's paths moved into the scratch root (it checks that
    // every command exists and every line parses)
    let r = root.display().to_string();
    let moved = unit
        .replace("/usr/bin/", &format!("{r}/usr/bin/"))
        .replace("/etc/iver2-dcf", &format!("{r}/etc/iver2-dcf"))
        .replace("/var/log/iver2-dcf", &format!("{r}/var/log/iver2-dcf"));
    let check = dir.join("iver2-dcf.service");
    std::fs::write(&check, moved).unwrap();
    let (ok, text) = run(Command::new("systemd-analyze").arg("verify").arg(&check));
    assert!(ok, "systemd-analyze verify:\n{text}");
    assert!(
        !text.contains("ignoring") && !text.contains("Failed") && !text.contains("Unknown"),
        "systemd-analyze verify warns:\n{text}"
    );
    let size = std::fs::metadata(&deb).unwrap().len();
    eprintln!(
        "figures: {name}: {:.1} MB, {} programs, 5 conffiles, the unit verified",
        size as f64 / 1e6,
        PROGRAMS.len()
    );
}
