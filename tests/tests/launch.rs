//! The launcher as pAntler: the launch line of every process (`App mission.moos RunName`,
//! `ExtraProcessParams`, `InhibitMOOSParams`, apps by path), and a clean end: the apps are
//! stopped before the MOOSDB, so no app loses its DB and the logger records the end.

use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::time::Duration;

use e2e_tests::{bench_mission, bin_dir, free_port, launch_mission, temp_dir};
use moos_mcap::reader::LogFile;

/// A stand-in for a C++ MOOS app: it writes the arguments it was started with, one a line, to
/// `argv-<its name>.txt` beside itself, then runs until SIGTERM, as a CMOOSApp does. Like one,
/// it answers `--help` and exits.
fn fake_app(dir: &Path, name: &str) -> String {
    let path = dir.join(name);
    std::fs::write(
        &path,
        "#!/bin/sh\n\
         case \"$1\" in --help|-h) echo \"usage: $0 mission.moos [RunName]\"; exit 0;; esac\n\
         printf '%s\\n' \"$@\" > \"$(dirname \"$0\")/argv-$(basename \"$0\").txt\"\n\
         trap 'echo stopped by SIGTERM; exit 0' TERM\n\
         while :; do sleep 0.1; done\n",
    )
    .unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path.display().to_string()
}

fn argv(dir: &Path, name: &str) -> Vec<String> {
    std::fs::read_to_string(dir.join(format!("argv-{name}.txt")))
        .unwrap_or_else(|e| panic!("{name} was not started: {e}"))
        .lines()
        .map(String::from)
        .collect()
}

#[test]
fn a_mission_written_for_pantler_runs_unchanged_and_ends_cleanly() {
    let dir = temp_dir("pantler");
    let helm = fake_app(&dir, "pFakeHelm");
    let gps = fake_app(&dir, "iFakeGPS");
    let sim = bin_dir().join("uSimAUV").display().to_string();
    let antler = format!(
        "ProcessConfig = ANTLER\n{{\n  MSBetweenLaunches = 100\n  \
         Run = MOOSDB @ NewConsole = false, ExtraProcessParams = DbParams\n  \
         Run = pLogMCAP @ NewConsole = false\n  \
         Run = {sim} @ NewConsole = false\n  \
         Run = pGuideDCF @ NewConsole = false\n  \
         Run = {helm} @ NewConsole = false, ExtraProcessParams = HelmParams ~ pHelmIvP\n  \
         Run = {gps} @ NewConsole = false, InhibitMOOSParams = true, ExtraProcessParams = GpsParams\n  \
         DbParams = --moos_suicide_disable,--response=*:0\n  \
         HelmParams = --verbose\n  \
         GpsParams = /dev/ttyS0,4800\n}}\n"
    );
    let mission = bench_mission(&dir, free_port(), |t| {
        let start = t.find("ProcessConfig = ANTLER").unwrap();
        let end = start + t[start..].find("}\n").unwrap() + 2;
        format!("{}{antler}{}", &t[..start], &t[end..])
    });
    let m = mission.display().to_string();
    let mut l = launch_mission(&mission, &dir, "900", &[]);
    let status = l.wait_for(Duration::from_secs(120));
    let out = l.output();
    assert!(status.success(), "launcher failed:\n{out}");
    assert!(out.contains("PASSED: DCF_COMPLETE=true"), "{out}");

    // The launch lines, as pAntler makes them.
    assert_eq!(
        argv(&dir, "pFakeHelm"),
        [m.as_str(), "pHelmIvP", "--verbose"]
    );
    assert_eq!(argv(&dir, "iFakeGPS"), ["/dev/ttyS0", "4800"]);
    // the DB got its ExtraProcessParams; the app started by path found its block by run name
    assert!(
        out.contains("[MOOSDB] moosdb-lite: --moos_suicide_disable: no effect here"),
        "{out}"
    );
    assert!(out.contains("[uSimAUV]"), "{out}");
    assert!(out.contains("[pHelmIvP] stopped by SIGTERM"), "{out}");

    // A clean end: no app saw the DB vanish, and every process was stopped by the launcher.
    for bad in [
        "lost the MOOSDB",
        "reconnecting",
        "ignored SIGTERM",
        "server shutting down",
        "\u{1b}[",
    ] {
        assert!(!out.contains(bad), "`{bad}` in a passed mission:\n{out}");
    }
    assert!(
        out.contains("every process stopped (the apps first, then the MOOSDB)"),
        "{out}"
    );
    // the apps left the DB, closing their connections themselves, before it shut down: a
    // session the DB ends says "server shutting down"; one the app ended, "closed by the
    // client". (The order of the two log lines is not the order of the events: the DB may log
    // its own shutdown before it reads the EOF of an app that exited just before.)
    assert!(
        out.contains("MOOSDB shutting down"),
        "the DB's last line:\n{out}"
    );
    for app in ["pLogMCAP", "pGuideDCF", "uSimAUV"] {
        let left = out
            .lines()
            .filter(|l| l.starts_with("[MOOSDB]") && l.contains("client disconnected"))
            .find(|l| l.contains(&format!("client={app} ")))
            .unwrap_or_else(|| panic!("{app} never left the DB:\n{out}"));
        assert!(left.contains("closed by the client"), "{left}");
    }

    // The logger recorded the mail that ended the mission.
    let logs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert_eq!(logs.len(), 1, "{logs:?}");
    let f = LogFile::open(&logs[0]).unwrap();
    assert!(f.complete, "{:?}", f.damage);
    assert!(
        f.moos_messages()
            .map(|(_, m)| m.unwrap())
            .any(|m| m.key_str() == "DCF_COMPLETE" && m.sval_str() == "true"),
        "pLogMCAP recorded DCF_COMPLETE=true"
    );
}
