//! `iver2-preflight` against the simulated front seat on a pty, with the HIL survey mission
//! (mission/hil_survey.moos): once healthy, then once with each fault — a wrong baud, a silent
//! front seat, manual mode, no GPS fix, and a survey that leaves the operating region. Each
//! run checks the exit code and the red line with its cause.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use e2e_tests::{Proc, bin_dir, free_port, mission_for_test, set_define, temp_dir, workspace};

/// The HIL survey for a test: its own port, pty, log folder and includes; `front_seat` lines
/// added to the simulated front seat's block, iIver2 at `baud`, and `edit` applied last.
fn mission(dir: &Path, baud: u32, front_seat: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let ws = workspace();
    let iiver2 = std::fs::read_to_string(ws.join("config/iver2/iIver2.moos")).unwrap();
    let iiver2 = e2e_tests::replace_key(&iiver2, "baud", &baud.to_string());
    std::fs::write(dir.join("iIver2.moos"), iiver2).unwrap();
    mission_for_test("hil_survey", dir, free_port(), |t| {
        let t = set_define(&t, "IVER_PORT", &dir.join("ttyIver2").display().to_string());
        let t = set_define(&t, "LOG_DIR", &dir.join("logs").display().to_string());
        let t = t
            .replace(
                "#include \"../config/iver2/iIver2.moos\"",
                &format!("#include \"{}\"", dir.join("iIver2.moos").display()),
            )
            .replace(
                "#include \"../config/iver2/",
                &format!("#include \"{}/config/iver2/", ws.display()),
            )
            .replacen(
                "  on_oms_timeout  = stop",
                &format!("  on_oms_timeout  = stop\n{front_seat}"),
                1,
            );
        edit(t)
    })
}

/// Starts the front seat of `mission` and runs the preflight on it: exit code and output.
fn preflight(
    name: &str,
    baud: u32,
    front_seat: &str,
    edit: impl Fn(String) -> String,
) -> (i32, String) {
    let dir = temp_dir(name);
    let m = mission(&dir, baud, front_seat, edit);
    let ms = m.display().to_string();
    let _fs = Proc::start("iver2-frontseat", &[&ms], &dir);
    let pty = dir.join("ttyIver2");
    let start = Instant::now();
    while !pty.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "no pty at {}",
            pty.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = Command::new(bin_dir().join("iver2-preflight"))
        .arg(&m)
        .arg("--bin-dir")
        .arg(bin_dir())
        .args(["--color", "never"])
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    eprintln!("--- {name}\n{text}");
    (out.status.code().unwrap_or(-1), text)
}

/// The line of a check (its first line), e.g. `FAIL  mode  ...`.
fn line<'a>(text: &'a str, check: &str) -> &'a str {
    text.lines()
        .find(|l| {
            l.get(6..)
                .is_some_and(|r| r.starts_with(&format!("{check} ")))
        })
        .unwrap_or_else(|| panic!("no {check} line:\n{text}"))
}

fn passed(text: &str, check: &str) -> bool {
    line(text, check).starts_with("  ok")
}

#[test]
fn healthy_the_preflight_passes_every_check() {
    let (code, text) = preflight("preflight-ok", 19200, "", |t| t);
    assert_eq!(code, 0, "{text}");
    for c in [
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
        assert!(passed(&text, c), "{c}:\n{text}");
    }
    assert!(text.contains("preflight passed: 12 checks"), "{text}");
}

#[test]
fn a_wrong_baud_is_found_and_the_right_one_named() {
    let (code, text) = preflight("preflight-baud", 9600, "", |t| t);
    assert_eq!(code, 1, "{text}");
    let l = line(&text, "front seat");
    assert!(
        l.starts_with("FAIL") && l.contains("at 9600 baud, but it answers at 19200 baud"),
        "{l}"
    );
    assert!(text.contains("fix: set iIver2's baud = 19200"), "{text}");
    assert!(passed(&text, "serial"), "the port itself opens:\n{text}");
}

#[test]
fn a_silent_front_seat_is_told_from_a_wrong_baud() {
    let (code, text) = preflight(
        "preflight-silent",
        19200,
        "  silence = at=0, for=600\n",
        |t| t,
    );
    assert_eq!(code, 1, "{text}");
    let l = line(&text, "front seat");
    assert!(
        l.starts_with("FAIL") && l.contains("silent: not a byte"),
        "{l}"
    );
}

#[test]
fn manual_mode_is_red_with_its_letter() {
    let (code, text) = preflight("preflight-manual", 19200, "  mode = M\n", |t| {
        t.replace("  mode            = N", "  mode            = M")
    });
    assert_eq!(code, 1, "{text}");
    let l = line(&text, "mode");
    assert!(l.starts_with("FAIL") && l.contains("(`M`)"), "{l}");
    assert!(
        passed(&text, "front seat") && passed(&text, "gps"),
        "{text}"
    );
}

#[test]
fn no_gps_fix_is_red_and_so_is_the_clock_it_cannot_check() {
    // under water at the start: $GPRMC is void
    let (code, text) = preflight("preflight-nogps", 19200, "", |t| {
        let t2 = t.replace(
            "start_pos       = x=-25, y=25, heading=150, speed=0",
            "start_pos       = x=-25, y=25, heading=150, speed=0, depth=3",
        );
        assert_ne!(t2, t, "the front seat's start_pos");
        t2
    });
    assert_eq!(code, 1, "{text}");
    let l = line(&text, "gps");
    assert!(l.starts_with("FAIL") && l.contains("void"), "{l}");
    assert!(!passed(&text, "clock"), "{text}");
    assert!(passed(&text, "mode"), "{text}");
}

#[test]
fn a_survey_that_leaves_the_region_is_red_with_the_point() {
    let (code, text) = preflight("preflight-region", 19200, "", |t| {
        set_define(&t, "OP_REGION", "pts={-30,-40:50,-40:50,40:-30,40}")
    });
    assert_eq!(code, 1, "{text}");
    // the envelope's own block check refuses it too (apps), naming the way-point
    let l = line(&text, "region");
    assert!(
        l.starts_with("FAIL") && l.contains("way-point 1") && l.contains("10.0 m outside"),
        "{l}"
    );
    assert!(passed(&text, "front seat"), "{text}");
}
