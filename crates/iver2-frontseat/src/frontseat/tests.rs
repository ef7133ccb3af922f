//! The front seat's logic without a link: what it answers, how the vehicle follows, the
//! watchdog, the modes and the faults.

use super::*;
use iver2::{OmStart, OmStop, units};
use moos_lite::mission::Mission;

const T0: f64 = 1_000_000.0;

fn setup(body: &str) -> Setup {
    let text = format!(
        "LatOrigin = 43.8253\nLongOrigin = -70.3304\nProcessConfig = iver2-frontseat\n{{\n{body}\n}}\n"
    );
    let m = Mission::parse(&text, "/tmp/f.moos").unwrap();
    Setup::from_mission(&m, "iver2-frontseat").unwrap()
}

fn seat(body: &str) -> FrontSeat {
    FrontSeat::new(&setup(body), T0)
}

fn line(s: impl Into<Sentence>) -> Vec<u8> {
    s.into().to_line().unwrap().into_bytes()
}

fn osd() -> Vec<u8> {
    line(Osd::default())
}

/// An `$OMS` line; the speed in knots, as the wire carries it (one decimal).
fn oms(heading_deg: f64, depth_m: f64, speed_kn: f64, timeout_s: u32) -> Vec<u8> {
    let mut o = Oms::new(heading_deg, depth_m, units::knots_to_mps(speed_kn));
    o.timeout_s = timeout_s;
    line(o)
}

/// Steps `seconds` of its clock in ticks of 0.05 s from `t`, sending `each` at every tick;
/// returns the new time.
fn run(fs: &mut FrontSeat, t: f64, seconds: f64, each: Option<&[u8]>) -> f64 {
    let n = (seconds / 0.05).round() as usize;
    let mut now = t;
    for _ in 0..n {
        now += 0.05;
        if let Some(l) = each {
            fs.on_line(l, now);
        }
        fs.step(now);
    }
    now
}

fn parsed(lines: &[String]) -> Vec<Sentence> {
    lines
        .iter()
        .map(|l| match iver2::parse(l) {
            Ok(Parsed::Sentence(s)) => s,
            other => panic!("{l:?}: {other:?}"),
        })
        .collect()
}

#[test]
fn osd_is_answered_with_osi_compass_and_rmc_in_the_specs_units() {
    let mut fs = seat("start_pos = x=100, y=0, heading=90, speed=1.0");
    // dive to 10 ft at 2 kn for a minute, still heading east
    let mut t = T0;
    fs.on_line(&oms(90.0, units::feet_to_m(10.0), 2.0, 100), t);
    t = run(&mut fs, t, 60.0, None);
    let lines = fs.on_line(&osd(), t);
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert!(lines.iter().all(|l| l.ends_with("\r\n")));
    assert!(
        lines[0].starts_with("$OSI,")
            && lines[1].starts_with("$C")
            && lines[2].starts_with("$GPRMC,")
    );
    let s = parsed(&lines);
    let (Sentence::Osi(osi), Sentence::Compass(c), Sentence::Rmc(rmc)) = (&s[0], &s[1], &s[2])
    else {
        panic!("{s:?}");
    };
    let st = fs.state();
    let g = Geodesy::new(43.8253, -70.3304).unwrap();
    let (lat, lon) = g.utm_to_latlon(st.position.x, st.position.y).unwrap();
    assert!(
        (osi.lat_deg - lat).abs() < 1e-7 && (osi.lon_deg - lon).abs() < 1e-7,
        "{osi:?}"
    );
    assert_eq!(osi.mode_letters, "N");
    assert!(
        (osi.speed_mps - units::knots_to_mps(2.0)).abs() < 0.01 * units::KNOT_MPS,
        "{}",
        osi.speed_mps
    );
    assert!(
        (osi.true_heading_deg - 90.0).abs() < 0.1,
        "{}",
        osi.true_heading_deg
    );
    assert!(
        (units::m_to_feet(osi.depth_m) - 10.0).abs() < 0.05,
        "{}",
        osi.depth_m
    );
    // on the wire: knots, feet
    let f: Vec<&str> = lines[0].split(',').collect();
    let kn: f64 = f[6].parse().unwrap();
    assert!((kn - 2.0).abs() < 0.01, "{}", lines[0]);
    let ft: f64 = f[15].parse().unwrap();
    assert!((ft - 10.0).abs() < 0.05, "{}", lines[0]);
    assert!((units::m_to_feet(c.depth_m) - 10.0).abs() < 0.1 && (c.heading_deg - 90.0).abs() < 0.1);
    assert_eq!(c.roll_deg, 0.0);
    // 10 ft down the GPS has no sky: $GPRMC is void, without a position
    assert_eq!(rmc.status, RmcStatus::Void);
    assert_eq!(
        (rmc.lat_deg, rmc.lon_deg, rmc.speed_mps),
        (None, None, None)
    );
    // the UTC time of the wall clock (T0 / warp 1): 1 000 060 s is 1970-01-12 13:47:40
    let tm = rmc.time.unwrap();
    assert_eq!((tm.hour, tm.minute, tm.second), (13, 47, 40));
    assert_eq!(
        rmc.date,
        Some(RmcDate {
            day: 12,
            month: 1,
            year: 70
        })
    );
    // only what is asked for
    let only_c = fs.on_line(&line(Osd::new("C")), t);
    assert_eq!(only_c.len(), 1);
    assert!(only_c[0].starts_with("$C"));
    assert_eq!(fs.counters().osd, 2);
    // back at the surface the fix comes (gps_fix_time, 1 s, after the antenna is out)
    fs.on_line(&oms(90.0, 0.0, 2.0, 100), t);
    t = run(&mut fs, t, 40.0, None);
    assert!(fs.depth() < 0.5 && fs.has_gps(), "{}", fs.depth());
    assert_eq!(fs.counters().gps_fixes, 1);
    let s = parsed(&fs.on_line(&line(Osd::new("G")), t));
    let Sentence::Rmc(rmc) = &s[0] else {
        panic!("{s:?}")
    };
    let st = fs.state();
    let (lat, lon) = g.utm_to_latlon(st.position.x, st.position.y).unwrap();
    assert_eq!(rmc.status, RmcStatus::Active);
    assert!((rmc.lat_deg.unwrap() - lat).abs() < 1e-6 && (rmc.lon_deg.unwrap() - lon).abs() < 1e-6);
    assert!((rmc.speed_mps.unwrap() - units::knots_to_mps(2.0)).abs() < 0.01);
}

#[test]
fn the_utc_date_is_the_calendars() {
    for (unix, d) in [
        (0.0, (1, 1, 70)),
        (951_782_400.0, (29, 2, 0)),     // 2000-02-29
        (1_798_675_200.0, (31, 12, 26)), // 2026-12-31
        (1_798_761_599.0, (31, 12, 26)),
        (1_798_761_600.0, (1, 1, 27)),
    ] {
        let got = utc_date(unix).unwrap();
        assert_eq!((got.day, got.month, got.year), d, "{unix}");
    }
}

#[test]
fn an_oms_heading_turns_the_vehicle_toward_it_within_the_yaw_limits() {
    let mut fs = seat("start_pos = x=0, y=0, heading=90, speed=0");
    let cmd = oms(180.0, 0.0, 3.0, 5);
    let (w_max, a_max) = (38f64.to_radians(), 16f64.to_radians());
    let mut t = T0;
    let mut prev = *fs.state();
    let mut reached = None;
    for i in 0..600 {
        t += 0.05;
        if i % 10 == 0 {
            fs.on_line(&cmd, t); // every 0.5 s, as a backseat does
        }
        fs.step(t);
        for s in fs.take_samples() {
            let w = s.state.yaw.y;
            assert!(w.abs() <= w_max + 1e-9, "yaw rate {} deg/s", w.to_degrees());
            // clockwise (toward south from east), never the long way round
            assert!(
                reached.is_some() || w <= 1e-9,
                "turning left at {}",
                s.t - T0
            );
            let accel = (w - prev.yaw.y) / 0.1;
            assert!(
                accel.abs() <= a_max + 1e-6,
                "yaw accel {} deg/s²",
                accel.to_degrees()
            );
            prev = s.state;
        }
        let hdg = paper_to_compass_deg(fs.state().heading);
        if reached.is_none() && (hdg - 180.0).abs() < 1.0 {
            reached = Some(t - T0);
        }
    }
    let reached = reached.expect("never reached the heading");
    // 90° at 38°/s with the lags and a P loop of 1/s: a few seconds, well under 15
    assert!(reached > 90.0 / 38.0 && reached < 15.0, "{reached}");
    let hdg = paper_to_compass_deg(fs.state().heading);
    assert!((hdg - 180.0).abs() < 0.5, "{hdg}");
    assert!((fs.state().surge.y - units::knots_to_mps(3.0)).abs() < 0.01);
    // the short way across north: from 350 to 10 is a right turn
    let mut fs = seat("start_pos = x=0, y=0, heading=350, speed=0");
    fs.on_line(&oms(10.0, 0.0, 1.0, 5), T0);
    run(&mut fs, T0, 1.0, None);
    assert!(fs.state().yaw.y < 0.0, "{}", fs.state().yaw.y);
}

#[test]
fn an_oms_timeout_stops_the_vehicle() {
    let mut fs = seat("start_pos = x=0, y=0, heading=90, speed=0");
    let cmd = oms(90.0, 2.0, 3.0, 3);
    let t = run(&mut fs, T0, 10.0, Some(&cmd));
    assert!((fs.state().surge.y - units::knots_to_mps(3.0)).abs() < 0.01);
    assert_eq!(fs.counters().oms_timeouts, 0);
    fs.take_log();
    // silence from the backseat: at 3 s the timeout runs out, once
    let t = run(&mut fs, t, 10.0, None);
    assert_eq!(fs.counters().oms_timeouts, 1);
    let log = fs.take_log();
    let expiries: Vec<&String> = log.iter().filter(|l| l.contains("timeout")).collect();
    assert_eq!(expiries.len(), 1, "{log:?}");
    // the last command came at 10 s: it runs out at the first sample at or after 13 s
    assert!(
        (expiries[0].starts_with("[t=13.00") || expiries[0].starts_with("[t=13.10"))
            && expiries[0].contains("stop"),
        "{log:?}"
    );
    assert!(fs.state().surge.y < 0.01, "{}", fs.state().surge.y);
    assert!(fs.helm().is_none());
    // stopped, it floats up at the buoyancy rate (0.025 m/s: the designed safe state)
    let d0 = fs.depth();
    let t = run(&mut fs, t, 4.0, None);
    assert!(
        (d0 - fs.depth() - 4.0 * 0.025).abs() < 0.01,
        "rising: {d0} -> {}",
        fs.depth()
    );
    // a new command is followed again, and its own expiry counts again
    let t = run(&mut fs, t, 2.0, Some(&cmd));
    run(&mut fs, t, 5.0, None);
    assert_eq!(fs.counters().oms_timeouts, 2);
}

#[test]
fn an_oms_timeout_with_hold_keeps_the_last_command() {
    let mut fs = seat("start_pos = x=0, y=0, heading=90, speed=0\non_oms_timeout = hold");
    let t = run(&mut fs, T0, 10.0, Some(&oms(45.0, 1.0, 2.5, 2)));
    run(&mut fs, t, 20.0, None);
    assert_eq!(fs.counters().oms_timeouts, 1);
    assert!((fs.state().surge.y - units::knots_to_mps(2.5)).abs() < 0.01);
    assert!((paper_to_compass_deg(fs.state().heading) - 45.0).abs() < 0.5);
    assert!((fs.depth() - 1.0).abs() < 0.05);
    assert!(
        fs.take_log()
            .iter()
            .any(|l| l.contains("timeout (2 s)") && l.contains("hold"))
    );
}

fn osi_mode(fs: &mut FrontSeat, t: f64) -> String {
    match &parsed(&fs.on_line(&line(Osd::new("S")), t))[0] {
        Sentence::Osi(o) => o.mode_letters.clone(),
        other => panic!("{other:?}"),
    }
}

#[test]
fn omstart_and_omstop_set_the_mode() {
    let mut fs = seat("mode = S");
    assert_eq!(osi_mode(&mut fs, T0), "S");
    fs.on_line(&line(OmStart::new("survey.mis")), T0 + 1.0);
    assert_eq!(osi_mode(&mut fs, T0 + 1.0), "N");
    match &parsed(&fs.on_line(&line(Osd::new("S")), T0 + 1.0))[0] {
        Sentence::Osi(o) => assert_eq!(o.mission_name, "survey.mis"),
        other => panic!("{other:?}"),
    }
    fs.on_line(&oms(90.0, 0.0, 1.0, 5), T0 + 1.0);
    assert!(fs.helm().is_some());
    fs.on_line(&line(OmStop::default()), T0 + 2.0);
    assert_eq!(osi_mode(&mut fs, T0 + 2.0), "S");
    // stopping drops the helm
    assert!(fs.helm().is_none());
    assert_eq!((fs.counters().omstart, fs.counters().omstop), (1, 1));
    assert!(
        fs.take_log()
            .iter()
            .any(|l| l.contains("mode N -> S ($OMSTOP)"))
    );
}

#[test]
fn stopped_parking_and_manual_override_modes_ignore_oms() {
    for mode in ["S", "P", "M", "mP"] {
        let mut fs = seat(&format!("mode = {mode}"));
        let cmd = oms(0.0, 0.0, 3.0, 5);
        run(&mut fs, T0, 5.0, Some(&cmd));
        assert_eq!(fs.counters().oms_ignored, 100, "{mode}");
        assert_eq!(fs.counters().oms, 0);
        assert_eq!(fs.state().surge.y, 0.0, "{mode}: the vehicle moved");
        assert_eq!(
            fs.take_log()
                .iter()
                .filter(|l| l.contains("$OMS ignored"))
                .count(),
            2
        );
    }
    // servo and mission mode take them
    for mode in ["A", "W", "N"] {
        let mut fs = seat(&format!("mode = {mode}"));
        fs.on_line(&oms(0.0, 0.0, 1.5, 5), T0);
        assert!(fs.helm().is_some(), "{mode}");
    }
}

#[test]
fn unreadable_and_foreign_lines_are_counted() {
    let mut fs = seat("");
    assert!(fs.on_line(b"$OSD,G,C,S,P,,,,*00", T0).is_empty());
    assert!(fs.on_line(b"hello", T0).is_empty());
    let gga = format!("$GPGGA,1*{:02X}", iver2::checksum(b"GPGGA,1"));
    assert!(fs.on_line(gga.as_bytes(), T0).is_empty());
    let osi = fs.reports(&Osd::new("S"), T0).remove(0);
    fs.on_line(osi.as_bytes(), T0);
    let c = fs.counters();
    assert_eq!(
        (c.bad_lines, c.ignored, c.unexpected, c.lines),
        (2, 1, 1, 4),
        "{c:?}"
    );
}

#[test]
fn the_fault_schedule_fires_at_its_times() {
    let mut fs = seat("silence = at=2, for=1\nmode_change = at=3, mode=M\ndrop_link = at=4, for=2");
    let mut changes = Vec::new();
    let mut answers = Vec::new();
    let mut t = T0;
    for _ in 0..160 {
        t += 0.05;
        for c in fs.step(t) {
            changes.push((c, ((t - T0) * 100.0).round() / 100.0));
        }
        answers.push((t - T0, fs.on_line(&osd(), t).len()));
    }
    for (at, n) in &answers {
        let silent = (2.0..3.0).contains(at);
        assert_eq!(*n, if silent { 0 } else { 3 }, "at {at}");
        assert_eq!(fs.is_silent(T0 + at), silent);
    }
    assert_eq!(changes, [(LinkChange::Down, 4.0), (LinkChange::Up, 6.0)]);
    assert!(fs.link_dropped(T0 + 5.0) && !fs.link_dropped(T0 + 6.5));
    assert_eq!(fs.mode(), "M");
    assert_eq!(fs.counters().silenced, 3 * 20);
    let log = fs.take_log();
    for (needle, at) in [
        ("silence for 1 s begins", "[t=2.00 s]"),
        ("silence ends", "[t=3.00 s]"),
        ("mode N -> M (fault: mode_change)", "[t=3.00 s]"),
        ("link dropped for 2 s", "[t=4.00 s]"),
        ("link up again", "[t=6.00 s]"),
    ] {
        assert!(
            log.iter().any(|l| l.contains(needle) && l.starts_with(at)),
            "{needle} at {at}: {log:?}"
        );
    }
    // a mode change to a mode that does not take commands drops the helm
    let mut fs = seat("mode_change = at=1, mode=P");
    fs.on_line(&oms(0.0, 0.0, 1.0, 5), T0);
    run(&mut fs, T0, 2.0, None);
    assert!(fs.helm().is_none());
}

#[test]
fn the_garble_fraction_is_kept_with_a_fixed_seed() {
    let count = |body: &str| {
        let mut fs = seat(body);
        let (mut garbled, mut bad, mut total) = (0, 0, 0);
        for i in 0..4000 {
            for l in fs.on_line(&osd(), T0 + i as f64 * 0.1) {
                total += 1;
                match iver2::parse(&l) {
                    Ok(_) => {}
                    Err(SentenceError::BadChecksum { .. }) => garbled += 1,
                    Err(e) => panic!("{l:?}: {e}"),
                }
            }
        }
        bad += fs.counters().bad_checksums;
        (garbled, bad, total, fs.counters().clone())
    };
    let (failed, bad, total, c) = count("garble_fraction = 0.05\nseed = 42");
    assert_eq!(total, 12_000);
    let fraction = failed as f64 / total as f64;
    assert!((0.045..0.055).contains(&fraction), "{fraction}");
    assert_eq!((c.garbled, bad), (failed as u64, 0));
    // the same seed, the same run; another seed, another
    assert_eq!(count("garble_fraction = 0.05\nseed = 42").3, c);
    assert_ne!(count("garble_fraction = 0.05\nseed = 43").3, c);
    let (failed, _, _, c) = count("bad_checksum_fraction = 0.1\nseed = 7");
    let fraction = failed as f64 / 12_000.0;
    assert!((0.09..0.11).contains(&fraction), "{fraction}");
    assert_eq!((c.bad_checksums, c.garbled), (failed as u64, 0));
    // none without the keys
    assert_eq!(count("").0, 0);
    // each damage is logged, naming the sentence
    let mut fs = seat("garble_fraction = 0.5\nbad_checksum_fraction = 0.5");
    for i in 0..10 {
        fs.on_line(&osd(), T0 + f64::from(i));
    }
    let log = fs.take_log();
    assert_eq!(log.len(), 30, "{log:?}");
    for talker in ["$OSI", "$C", "$GPRMC"] {
        assert!(
            log.iter().any(|l| l.contains(&format!(" {talker}:"))),
            "{talker}: {log:?}"
        );
    }
}

#[test]
fn a_current_carries_the_vehicle_and_the_reports_carry_the_navigation_noise() {
    let g = Geodesy::new(43.8253, -70.3304).unwrap();
    // no $OMS: the vehicle makes no way through the water; 0.25 m/s east carries it
    let mut fs = seat("start_pos = x=100, y=0, heading=0, speed=0\ncurrent_east = 0.25");
    let t = run(&mut fs, T0, 20.0, None);
    let st = *fs.state();
    assert!((st.position.x - 105.0).abs() < 1e-6, "{:?}", st.position);
    assert!(st.position.y.abs() < 1e-9 && st.surge.y == 0.0);
    // without navigation noise the reports are the truth
    let s = parsed(&fs.on_line(&osd(), t));
    let Sentence::Osi(osi) = &s[0] else {
        panic!("{s:?}")
    };
    let (lat, lon) = g.utm_to_latlon(105.0, 0.0).unwrap();
    assert!((osi.lat_deg - lat).abs() < 1e-7 && (osi.lon_deg - lon).abs() < 1e-7);

    // Navigation noise of 0.3 m and 1 deg: each answer is off the truth by about that much;
    // the truth (the trajectory's samples) is untouched.
    let mut fs = seat(
        "start_pos = x=100, y=0, heading=90, speed=0\nposition_sigma = 0.3\n\
         heading_sigma_deg = 1\ndisturbance_seed = 5",
    );
    let (mut ex, mut eh) = (Vec::new(), Vec::new());
    let mut t = T0;
    for _ in 0..1000 {
        t = run(&mut fs, t, 0.05, None);
        let s = parsed(&fs.on_line(&osd(), t));
        let (Sentence::Osi(osi), Sentence::Compass(c)) = (&s[0], &s[1]) else {
            panic!("{s:?}")
        };
        let (x, _) = g.latlon_to_local_utm(osi.lat_deg, osi.lon_deg).unwrap();
        ex.push(x - 100.0);
        // $OSI and the compass line of one answer carry the same heading
        assert!(
            (osi.true_heading_deg - c.heading_deg).abs() < 0.051,
            "{osi:?} {c:?}"
        );
        eh.push(c.heading_deg - 90.0);
    }
    assert!(
        fs.take_samples()
            .iter()
            .all(|s| s.state.position == dcf::Vec2::new(100.0, 0.0))
    );
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (
            m,
            (v.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / v.len() as f64).sqrt(),
        )
    };
    let ((mx, sx), (mh, sh)) = (sd(&ex), sd(&eh));
    assert!(mx.abs() < 0.05 && (sx - 0.3).abs() < 0.04, "x {mx} ± {sx}");
    assert!(
        mh.abs() < 0.15 && (sh - 1.0).abs() < 0.12,
        "heading {mh} ± {sh}"
    );
}
