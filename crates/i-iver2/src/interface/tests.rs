use super::*;
use iver2::Osi;
use moos_lite::mission::Mission;

fn cfg(extra: &str) -> IverConfig {
    let text = format!(
        "LatOrigin = 43.8253\nLongOrigin = -70.3304\nProcessConfig = iIver2\n{{\nport = /dev/null\n{extra}\n}}\n"
    );
    let m = Mission::parse(&text, "m.moos").unwrap();
    IverConfig::from_block(m.block("iIver2").unwrap(), &m).unwrap()
}

fn osi(mode: &str, lat: f64, lon: f64, heading: f64) -> String {
    Osi {
        fin_motor: "P0S0".into(),
        mode_letters: mode.into(),
        next_waypoint: Some(1),
        lat_deg: lat,
        lon_deg: lon,
        speed_mps: 1.2,
        distance_to_next_waypoint: None,
        error_code: String::new(),
        altimeter_m: 12.0,
        park_time: None,
        magnetic_declination_deg: None,
        mission_name: "m".into(),
        remaining_mission_time: None,
        true_heading_deg: heading,
        depth_m: 1.5,
        srp_active: None,
    }
    .to_line()
    .unwrap()
}

fn post<'a>(out: &'a Output, key: &str) -> Option<&'a Value> {
    out.posts
        .iter()
        .rev()
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

fn num(out: &Output, key: &str) -> f64 {
    match post(out, key) {
        Some(Value::Double(d)) => *d,
        other => panic!("{key}: {other:?} in {:?}", out.posts),
    }
}

fn text(out: &Output, key: &str) -> String {
    match post(out, key) {
        Some(Value::String(s)) => String::from_utf8_lossy(s).into_owned(),
        other => panic!("{key}: {other:?}"),
    }
}

/// An interface with the line open and a front seat in `mode` that has just reported.
fn ready(mode: &str, now: f64) -> Interface {
    let mut i = Interface::new(cfg(""));
    let mut out = Output::default();
    i.set_link(true, now, &mut out);
    i.on_line(osi(mode, 43.8253, -70.3304, 90.0).as_bytes(), now, &mut out);
    i
}

fn oms_lines(out: &Output) -> Vec<&String> {
    out.lines
        .iter()
        .filter(|l| l.starts_with("$OMS,"))
        .collect()
}

#[test]
fn the_state_machine_follows_the_line_the_data_and_the_mode() {
    let mut i = Interface::new(cfg(""));
    let mut out = Output::default();
    i.poll(0.0, &mut out);
    assert_eq!(text(&out, "IVER_STATE"), "not_connected");
    i.set_link(true, 0.0, &mut out);
    assert_eq!(text(&out, "IVER_STATE"), "not_providing_data");
    for (mode, state) in [
        ("N", "accepting_commands"),
        ("A", "accepting_commands"),
        ("W", "accepting_commands"),
        ("P", "front_seat_in_control"),
        ("M", "front_seat_in_control"),
        ("mP", "front_seat_in_control"),
        ("S", "idle"),
        ("X", "idle"),
    ] {
        let mut out = Output::default();
        i.on_line(osi(mode, 43.8253, -70.3304, 0.0).as_bytes(), 1.0, &mut out);
        assert_eq!(i.state().unwrap().as_str(), state, "{mode}");
        assert!(text(&out, "IVER_MODE").starts_with(mode), "{mode}");
    }
    let mut out = Output::default();
    i.poll(2.1, &mut out);
    assert_eq!(
        text(&out, "IVER_STATE"),
        "not_providing_data",
        "stale after 1 s"
    );
    i.set_link(false, 2.2, &mut out);
    assert_eq!(text(&out, "IVER_STATE"), "not_connected");
}

#[test]
fn osi_becomes_nav_in_moos_units_through_moos_geodesy() {
    let mut i = Interface::new(cfg(""));
    let mut out = Output::default();
    i.set_link(true, 0.0, &mut out);
    // geodesy-vectors.json: utm (x=100, y=0) at this origin
    i.on_line(
        osi("N", 43.825314472653, -70.329156694949, 359.9).as_bytes(),
        0.0,
        &mut out,
    );
    // 7 decimals of a degree on the line: about a centimetre
    assert!(
        (num(&out, "NAV_X") - 100.0).abs() < 0.02,
        "{}",
        num(&out, "NAV_X")
    );
    assert!(num(&out, "NAV_Y").abs() < 0.02, "{}", num(&out, "NAV_Y"));
    assert!((num(&out, "NAV_SPEED") - 1.2).abs() < 0.003);
    assert!(
        (num(&out, "NAV_DEPTH") - 1.5).abs() < 0.02,
        "feet to metres"
    );
    assert!((num(&out, "NAV_ALTITUDE") - 12.0).abs() < 0.02);
    assert!((num(&out, "NAV_HEADING") - 359.9).abs() < 1e-9);
    assert_eq!(text(&out, "IVER_MODE"), "N,normal");
    // yaw rate through north: 359.9 -> 0.3 in 0.2 s is +2 deg/s
    let mut out = Output::default();
    i.on_line(
        osi("N", 43.825314472653, -70.329156694949, 0.3).as_bytes(),
        0.2,
        &mut out,
    );
    assert!(
        (num(&out, "NAV_YAW_RATE") - 2.0).abs() < 1e-6,
        "{}",
        num(&out, "NAV_YAW_RATE")
    );
    assert!(
        post(&out, "IVER_MODE").is_none(),
        "the mode is posted when it changes"
    );
    // compass line: pitch and roll, in radians as MOOS-IvP has them
    let mut out = Output::default();
    i.on_line(b"$C82.8P-3.89R-2.63T20.3D3.2*78", 0.3, &mut out);
    assert_eq!(num(&out, "NAV_PITCH"), (-3.89f64).to_radians());
    assert_eq!(num(&out, "NAV_ROLL"), (-2.63f64).to_radians());
}

#[test]
fn a_valid_gprmc_is_a_gps_fix_and_a_void_one_is_none() {
    let mut i = Interface::new(cfg(""));
    let mut out = Output::default();
    let fix = iver2::Rmc {
        talker: *b"GP",
        time: iver2::UtcTime::from_seconds_of_day(3600.0),
        status: iver2::RmcStatus::Active,
        lat_deg: Some(43.8),
        lon_deg: Some(-70.3),
        speed_mps: Some(1.0),
        course_deg: Some(90.0),
        date: None,
        magnetic_variation_deg: None,
        mode_indicator: Some('A'),
        nav_status: None,
    };
    let void = iver2::Rmc {
        status: iver2::RmcStatus::Void,
        lat_deg: None,
        lon_deg: None,
        speed_mps: None,
        course_deg: None,
        mode_indicator: Some('N'),
        ..fix.clone()
    };
    let line = |r: &iver2::Rmc| iver2::Sentence::from(r.clone()).to_line().unwrap();
    i.on_line(line(&void).as_bytes(), 1.0, &mut out);
    assert!(
        post(&out, "GPS_UPDATE_RECEIVED").is_none(),
        "no fix under water"
    );
    i.on_line(line(&fix).as_bytes(), 2.0, &mut out);
    assert_eq!(num(&out, "GPS_UPDATE_RECEIVED"), 2.0);
    // at most once a second
    let mut out = Output::default();
    i.on_line(line(&fix).as_bytes(), 2.5, &mut out);
    assert!(post(&out, "GPS_UPDATE_RECEIVED").is_none());
    assert_eq!((i.counts.gps_fixes, i.counts.gps_void), (2, 1));
}

#[test]
fn bad_lines_are_counted_and_never_published() {
    let mut i = ready("N", 0.0);
    let good = osi("N", 43.8253, -70.3304, 10.0);
    let mut bad = good.clone().into_bytes();
    bad[10] ^= 0x01; // the checksum no longer fits
    for line in [
        &bad[..],
        b"$OSI,garbage",
        b"hello",
        b"$GPGGA,1,2*7A",
        b"$OSI,,N*00",
    ] {
        let mut out = Output::default();
        i.on_line(line, 0.1, &mut out);
        assert!(
            out.posts.iter().all(|(k, _)| !k.starts_with("NAV_")),
            "{:?}",
            String::from_utf8_lossy(line)
        );
    }
    // the flipped byte, $OSI,,N*00 and $GPGGA,1,2*7A all carry a checksum that does not fit
    assert_eq!(
        i.counts.rejected["bad checksum"], 3,
        "{:?}",
        i.counts.rejected
    );
    assert_eq!(i.counts.rejected["missing checksum"], 1);
    assert_eq!(i.counts.rejected["no leading $"], 1);
    assert_eq!(i.counts.ignored, 0, "$GPGGA's checksum is wrong too");
    let mut out = Output::default();
    i.on_line(b"$GPGGA,1,2*55", 0.2, &mut out);
    assert_eq!(
        i.counts.ignored, 1,
        "a well-formed other talker is ignored, not an error"
    );
}

#[test]
fn requests_go_out_at_their_rate_and_commands_only_when_accepted_and_fresh() {
    let mut i = ready("N", 0.0);
    let mut out = Output::default();
    i.poll(0.0, &mut out);
    assert_eq!(out.lines[0], "$OSD,G,C,S,P,,,,*5F\r\n");
    assert!(oms_lines(&out).is_empty(), "no DESIRED_* yet");
    let mut out = Output::default();
    i.poll(0.1, &mut out);
    assert!(out.lines.is_empty(), "5 Hz: the next request at 0.2");
    // a command: at once
    i.set_desired("DESIRED_HEADING", 359.96, 0.15, &mut out);
    i.set_desired("DESIRED_SPEED", 1.5433, 0.15, &mut out);
    let mut out = Output::default();
    i.poll(0.15, &mut out);
    let oms = oms_lines(&out);
    assert_eq!(oms.len(), 1);
    // 359.96 rounds to 360.0 and wraps to 0.0; 1.5433 m/s is 3.0 kn; depth 0 ft
    assert!(oms[0].starts_with("$OMS,0.0,0.0,45.0,3.0,5*"), "{}", oms[0]);
    // a new value inside the period goes out at once while the bucket holds a send
    i.set_desired("DESIRED_HEADING", 90.0, 0.2, &mut out);
    let mut out = Output::default();
    i.poll(0.2, &mut out);
    assert!(
        oms_lines(&out)[0].starts_with("$OMS,90.0,"),
        "{:?}",
        out.lines
    );
    // ... and waits once it is empty: two sends back to back at most, 5 a second on average
    i.set_desired("DESIRED_HEADING", 180.0, 0.25, &mut out);
    let mut out = Output::default();
    i.poll(0.25, &mut out);
    assert!(oms_lines(&out).is_empty(), "rate-limited");
    let due = i.next_due().expect("a wake is asked for");
    assert!((due - 0.35).abs() < 1e-9, "{due}");
    let mut out = Output::default();
    i.poll(due, &mut out);
    assert!(
        oms_lines(&out)[0].starts_with("$OMS,180.0,"),
        "{:?}",
        out.lines
    );
    // with nothing new, the same command again once the bucket is full (a refresh never
    // takes the send a new value needs)
    let mut out = Output::default();
    i.poll(0.55, &mut out);
    assert!(oms_lines(&out).is_empty());
    i.poll(0.751, &mut out);
    assert_eq!(oms_lines(&out).len(), 1);
    // over a second of new values at 50 Hz, about command_rate (+ the burst) go out
    let mut sent = 0;
    for k in 0..50 {
        let t = 0.76 + k as f64 * 0.02;
        let mut out = Output::default();
        i.set_desired("DESIRED_HEADING", 100.0 + k as f64, t, &mut out);
        i.on_line(osi("N", 43.8253, -70.3304, 90.0).as_bytes(), t, &mut out);
        i.poll(t, &mut out);
        sent += oms_lines(&out).len();
    }
    assert!((4..=7).contains(&sent), "{sent}");
    // depth in feet
    i.set_desired("DESIRED_DEPTH", 3.048, 1.8, &mut out);
    let mut out = Output::default();
    i.on_line(osi("N", 43.8253, -70.3304, 90.0).as_bytes(), 2.2, &mut out);
    i.poll(2.2, &mut out);
    assert!(
        oms_lines(&out)[0].contains(",10.0,45.0,"),
        "10 ft: {:?}",
        out.lines
    );
    // stale commands: nothing at all, and no repeat
    let mut out = Output::default();
    i.on_line(osi("N", 43.8253, -70.3304, 90.0).as_bytes(), 2.9, &mut out);
    i.poll(2.9, &mut out);
    assert!(
        oms_lines(&out).is_empty(),
        "the newest DESIRED_* is 1.1 s old"
    );
    assert!(
        out.events
            .iter()
            .any(|e| e.contains("commands stopped: the DESIRED_* commands are stale"))
    );
}

#[test]
fn manual_override_modes_and_the_moos_flag_stop_commands() {
    for mode in ["M", "mP", "P", "S"] {
        let mut i = ready(mode, 0.0);
        let mut out = Output::default();
        i.set_desired("DESIRED_HEADING", 10.0, 0.0, &mut out);
        i.set_desired("DESIRED_SPEED", 1.0, 0.0, &mut out);
        i.poll(0.0, &mut out);
        assert!(oms_lines(&out).is_empty(), "{mode}");
    }
    let mut i = ready("N", 0.0);
    let mut out = Output::default();
    i.set_desired("DESIRED_HEADING", 10.0, 0.0, &mut out);
    i.set_desired("DESIRED_SPEED", 1.0, 0.0, &mut out);
    i.set_manual_override(true, 0.0, &mut out);
    i.poll(0.0, &mut out);
    assert!(oms_lines(&out).is_empty());
    i.set_manual_override(false, 0.1, &mut out);
    let mut out = Output::default();
    i.poll(0.1, &mut out);
    assert_eq!(oms_lines(&out).len(), 1);
}

#[test]
fn fresh_commands_go_out_under_the_last_mode_while_the_data_is_stale() {
    let mut i = ready("N", 0.0);
    let mut out = Output::default();
    // the data goes stale (no line for 3 s), the helm commands a stop
    i.set_desired("DESIRED_HEADING", 10.0, 3.0, &mut out);
    i.set_desired("DESIRED_SPEED", 0.0, 3.0, &mut out);
    let mut out = Output::default();
    i.poll(3.0, &mut out);
    assert_eq!(text(&out, "IVER_STATE"), "not_providing_data");
    let oms = oms_lines(&out);
    assert_eq!(oms.len(), 1);
    assert!(oms[0].contains(",0.0,5*"), "speed 0: {}", oms[0]);
}

#[test]
fn non_finite_commands_never_reach_the_line_and_mission_commands_do() {
    let mut i = ready("N", 0.0);
    let mut out = Output::default();
    assert!(!i.set_desired("DESIRED_HEADING", f64::NAN, 0.0, &mut out));
    assert!(!i.set_desired("DESIRED_SPEED", f64::INFINITY, 0.0, &mut out));
    i.poll(0.0, &mut out);
    assert!(oms_lines(&out).is_empty());
    assert_eq!(i.counts.bad_commands, 2);
    let mut out = Output::default();
    i.mission_command("start,name=survey.mis", &mut out);
    i.mission_command("dance", &mut out);
    i.poll(0.3, &mut out);
    assert!(
        out.lines
            .iter()
            .any(|l| l.starts_with("$OMSTART,0,0,0,0,survey.mis,")),
        "{:?}",
        out.lines
    );
    assert!(
        out.warnings
            .iter()
            .any(|w| w.contains("`dance` not understood"))
    );
    let mut out = Output::default();
    i.mission_command("stop", &mut out);
    i.poll(0.6, &mut out);
    assert!(
        out.lines.iter().any(|l| l.starts_with("$OMSTOP,0*")),
        "{:?}",
        out.lines
    );
}

#[test]
fn nothing_is_sent_while_the_line_is_closed() {
    let mut i = ready("N", 0.0);
    let mut out = Output::default();
    i.set_desired("DESIRED_HEADING", 10.0, 0.0, &mut out);
    i.set_desired("DESIRED_SPEED", 1.0, 0.0, &mut out);
    i.set_link(false, 0.0, &mut out);
    i.poll(0.0, &mut out);
    assert!(out.lines.is_empty());
    // after a reopen the data must come again before the state says so
    i.set_link(true, 0.1, &mut out);
    let mut out = Output::default();
    i.poll(0.1, &mut out);
    assert_eq!(i.state(), Some(IverState::NotProvidingData));
    assert!(out.lines[0].starts_with("$OSD"));
}

/// The fields of an `$OMS`: heading (deg), depth (ft), speed (kt).
fn oms_fields(l: &str) -> (f64, f64, f64) {
    let f: Vec<f64> = l
        .split(['*', ','])
        .skip(1)
        .take(4)
        .map(|v| v.parse().unwrap())
        .collect();
    (f[0], f[1], f[3])
}

/// A front seat in N that has reported a heading of 90, commanded by a helm.
fn commanded(extra: &str) -> Interface {
    let mut i = Interface::new(cfg(extra));
    let mut out = Output::default();
    i.set_link(true, 0.0, &mut out);
    i.on_line(osi("N", 43.8253, -70.3304, 90.0).as_bytes(), 0.0, &mut out);
    for (k, v) in [
        ("DESIRED_HEADING", 45.0),
        ("DESIRED_SPEED", 1.5),
        ("DESIRED_DEPTH", 3.0),
    ] {
        assert!(i.set_desired(k, v, 0.0, &mut out));
    }
    let mut out = Output::default();
    i.poll(0.0, &mut out);
    assert_eq!(oms_lines(&out).len(), 1);
    i
}

#[test]
fn a_breach_of_the_envelope_sends_its_safe_state_and_ignores_every_desired() {
    let mut i = commanded("");
    let mut out = Output::default();
    i.set_envelope_state("breach,reason=region", 0.5, &mut out);
    assert!(out.events.iter().any(|e| e.contains("DESIRED_* ignored")));
    // a rogue helm keeps commanding: ignored, counted
    for (k, v) in [
        ("DESIRED_SPEED", 2.0),
        ("DESIRED_DEPTH", 30.0),
        ("DESIRED_HEADING", 270.0),
    ] {
        assert!(!i.set_desired(k, v, 0.5, &mut out));
    }
    assert_eq!(i.gate().ignored, 3);
    let mut out = Output::default();
    i.poll(0.5, &mut out);
    // nothing from the envelope yet: speed 0, depth 0, the front seat's heading
    let l = oms_lines(&out);
    assert_eq!(l.len(), 1, "{out:?}");
    assert_eq!(oms_fields(l[0]), (90.0, 0.0, 0.0));
    // the envelope's climb, while fresh
    let mut out = Output::default();
    i.set_envelope_value("ENVELOPE_SPEED", Some(1.0), 0.6, &mut out);
    i.set_envelope_value("ENVELOPE_DEPTH", Some(0.0), 0.6, &mut out);
    i.set_envelope_value("ENVELOPE_HEADING", Some(100.0), 0.6, &mut out);
    i.set_envelope_value("ENVELOPE_SPEED", Some(f64::NAN), 0.6, &mut out);
    i.set_envelope_value("ENVELOPE_DEPTH", None, 0.6, &mut out);
    assert_eq!(out.warnings.len(), 2, "{out:?}");
    i.poll(0.6, &mut out);
    assert_eq!(oms_fields(oms_lines(&out)[0]), (100.0, 0.0, 1.9));
    // the safe state is sent on and on, though no DESIRED_* is fresh; the climb's speed only
    // while the envelope keeps sending it
    let mut sent = Vec::new();
    for k in 1..=24 {
        let t = 0.6 + 0.1 * k as f64;
        let mut out = Output::default();
        i.poll(t, &mut out);
        sent.extend(oms_lines(&out).iter().map(|l| (t, oms_fields(l))));
    }
    assert!(sent.len() >= 8, "{sent:?}");
    for (t, (_, depth, kn)) in &sent {
        assert_eq!(*depth, 0.0);
        assert_eq!(*kn, if t - 0.6 <= 1.0 + 1e-9 { 1.9 } else { 0.0 }, "at {t}");
    }
    // the change to speed 0 went out at once
    assert!(
        sent.iter().any(|(t, f)| f.2 == 0.0 && *t <= 1.7 + 1e-9),
        "{sent:?}"
    );
    // ok: the guidance's commands pass again, once they come again
    let mut out = Output::default();
    i.set_envelope_state("ok", 3.0, &mut out);
    i.poll(3.0, &mut out);
    assert!(
        oms_lines(&out).is_empty(),
        "no stale command after the breach"
    );
    i.set_desired("DESIRED_HEADING", 45.0, 3.1, &mut out);
    i.set_desired("DESIRED_SPEED", 1.5, 3.1, &mut out);
    let mut out = Output::default();
    i.poll(3.1, &mut out);
    assert_eq!(oms_fields(oms_lines(&out)[0]), (45.0, 0.0, 2.9));
    assert!(i.counts.safe_sent >= 11);
}

#[test]
fn the_safe_state_goes_out_with_no_helm_at_all_and_never_past_the_line_rules() {
    let mut i = ready("N", 0.0);
    let mut out = Output::default();
    i.set_envelope_state("breach,reason=nav_stale", 0.0, &mut out);
    i.poll(0.0, &mut out);
    assert_eq!(oms_fields(oms_lines(&out)[0]), (90.0, 0.0, 0.0));
    // manual override and a mode that does not take commands still win
    let mut out = Output::default();
    i.set_manual_override(true, 0.5, &mut out);
    i.poll(0.5, &mut out);
    assert!(oms_lines(&out).is_empty());
    i.set_manual_override(false, 0.6, &mut out);
    i.on_line(osi("P", 43.8253, -70.3304, 90.0).as_bytes(), 0.6, &mut out);
    let mut out = Output::default();
    i.poll(0.7, &mut out);
    assert!(oms_lines(&out).is_empty());
    // a value the gate refuses is warned and counted
    let mut out = Output::default();
    i.set_envelope_value("ENVELOPE_DEPTH", Some(-3.0), 1.0, &mut out);
    assert_eq!((out.warnings.len(), i.gate().refused), (1, 1));
}

#[test]
fn a_silent_envelope_is_a_breach_with_envelope_timeout() {
    let mut i = commanded("envelope_timeout = 2");
    let mut out = Output::default();
    i.set_envelope_state("ok", 0.0, &mut out);
    for t in [0.5, 1.0, 1.5, 2.0] {
        i.set_desired("DESIRED_SPEED", 1.5, t, &mut out);
        i.set_desired("DESIRED_HEADING", 45.0, t, &mut out);
        let mut out = Output::default();
        i.poll(t, &mut out);
        assert!(oms_lines(&out).iter().all(|l| oms_fields(l).2 == 2.9));
    }
    let mut out = Output::default();
    i.poll(2.1, &mut out);
    assert!(
        out.events.iter().any(|e| e.contains("envelope_timeout")),
        "{out:?}"
    );
    assert_eq!(oms_fields(oms_lines(&out)[0]), (90.0, 0.0, 0.0));
    assert!(!i.set_desired("DESIRED_SPEED", 1.5, 2.2, &mut out));
    // the envelope is back: commands pass again
    i.set_envelope_state("ok", 3.0, &mut out);
    assert!(i.set_desired("DESIRED_SPEED", 1.5, 3.0, &mut out));
    // off by default: never
    let mut i = commanded("");
    i.set_envelope_state("ok", 0.0, &mut out);
    i.poll(100.0, &mut out);
    assert!(!i.gate().is_safe());
}

#[test]
fn a_front_seat_stop_on_a_breach_sends_omstop_and_no_oms_until_it_is_over() {
    let mut i = commanded("");
    let mut out = Output::default();
    i.set_envelope_state("breach,reason=max_time", 1.0, &mut out);
    i.mission_command("stop", &mut out);
    let mut out = Output::default();
    i.poll(1.0, &mut out);
    assert!(
        out.lines.iter().any(|l| l.starts_with("$OMSTOP")),
        "{out:?}"
    );
    assert!(oms_lines(&out).is_empty());
    for t in [1.2, 1.4, 3.0] {
        let mut out = Output::default();
        i.poll(t, &mut out);
        assert!(oms_lines(&out).is_empty(), "at {t}");
    }
    let mut out = Output::default();
    i.set_envelope_state("ok", 4.0, &mut out);
    i.set_desired("DESIRED_HEADING", 45.0, 4.0, &mut out);
    i.set_desired("DESIRED_SPEED", 1.0, 4.0, &mut out);
    i.poll(4.0, &mut out);
    assert_eq!(oms_lines(&out).len(), 1);
}

#[test]
fn the_depth_on_the_line_is_never_deeper_than_max_depth_whoever_asks() {
    let mut i = commanded("max_depth = 5");
    let mut out = Output::default();
    i.set_desired("DESIRED_DEPTH", 30.0, 1.0, &mut out);
    i.poll(1.0, &mut out);
    assert!((oms_fields(oms_lines(&out)[0]).1 - 5.0 / 0.3048).abs() < 0.06);
    i.set_envelope_state("breach,reason=region", 1.1, &mut out);
    i.set_envelope_value("ENVELOPE_DEPTH", Some(8.0), 1.1, &mut out);
    let mut out = Output::default();
    i.poll(1.5, &mut out);
    assert!((oms_fields(oms_lines(&out)[0]).1 - 5.0 / 0.3048).abs() < 0.06);
}
