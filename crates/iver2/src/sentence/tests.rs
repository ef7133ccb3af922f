//! Sentences written from FRONTSEAT.md's tables, read and written back; every error.

use super::*;
use crate::frame::{MAX_LINE_LEN, frame};
use crate::mode::Mode;
use crate::units::{FOOT_M, KNOT_MPS};

fn sentence(line: &str) -> Sentence {
    match parse(line) {
        Ok(Parsed::Sentence(s)) => s,
        other => panic!("{line:?}: {other:?}"),
    }
}

fn err(line: &str) -> SentenceError {
    match parse(line) {
        Err(e) => e,
        Ok(p) => panic!("{line:?} parsed as {p:?}"),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// A valid line for `body`.
fn line(body: &str) -> String {
    frame(body).unwrap()
}

#[test]
fn the_compass_line_of_frontseat_md() {
    let text = "$C82.8P-3.89R-2.63T20.3D3.2*78\r\n";
    let Sentence::Compass(c) = sentence(text) else {
        panic!()
    };
    assert_eq!(c.heading_deg, 82.8);
    assert_eq!(c.pitch_deg, -3.89);
    assert_eq!(c.roll_deg, -2.63);
    assert_eq!(c.temperature_c, 20.3);
    assert!(close(c.depth_m, 3.2 * FOOT_M));
    // written with the example's own precisions: byte for byte
    assert_eq!(c.to_line().unwrap(), text);
    // without its line end
    assert!(matches!(
        sentence("$C82.8P-3.89R-2.63T20.3D3.2*78"),
        Sentence::Compass(_)
    ));
}

#[test]
fn compass_fields_are_found_by_their_letters() {
    assert_eq!(
        err(&line("C82.8P-3.89R-2.63T20.3")),
        SentenceError::MissingField {
            sentence: "C",
            field: "depth"
        }
    );
    assert_eq!(
        err(&line("CP-3.89R-2.63T20.3D3.2")),
        SentenceError::MissingField {
            sentence: "C",
            field: "heading"
        }
    );
    assert_eq!(
        err(&line("C82.8P-3.89R-2.63T20.3D3.2D1")),
        SentenceError::NotANumber {
            sentence: "C",
            field: "depth",
            text: "3.2D1".into()
        }
    );
    // a C… talker that is not the compass
    assert_eq!(
        parse(line("CDDSC,1,2")),
        Ok(Parsed::Ignored {
            talker: "CDDSC".into()
        })
    );
}

#[test]
fn oms_heading_is_rounded_then_wrapped() {
    let oms = Oms::new(359.96, 10.0 * FOOT_M, 2.0 * KNOT_MPS);
    assert_eq!(oms.to_line().unwrap(), "$OMS,0.0,10.0,45.0,2.0,5*4A\r\n");
    let Sentence::Oms(back) = sentence("$OMS,0.0,10.0,45.0,2.0,5*4a") else {
        panic!()
    };
    assert_eq!(back.heading_deg, 0.0);
    assert!(close(back.depth_m, 3.048));
    assert_eq!(back.max_pitch_deg, 45.0);
    assert!(close(back.speed_mps, 2.0 * KNOT_MPS));
    assert_eq!(back.timeout_s, 5);
    assert_eq!(
        Oms::new(-90.04, 0.0, 0.0).to_line().unwrap(),
        line("OMS,270.0,0.0,45.0,0.0,5")
    );
}

#[test]
fn oms_refuses_numbers_it_cannot_send() {
    let mut oms = Oms::new(f64::NAN, 1.0, 1.0);
    assert!(matches!(
        oms.to_line(),
        Err(FormatError::NotFinite {
            field: "heading",
            ..
        })
    ));
    oms.heading_deg = 10.0;
    oms.speed_mps = f64::INFINITY;
    assert!(matches!(
        oms.to_line(),
        Err(FormatError::NotFinite { field: "speed", .. })
    ));
    oms.speed_mps = 1.0;
    oms.depth_m = 1e12;
    assert!(matches!(
        oms.to_line(),
        Err(FormatError::OutOfRange { field: "depth", .. })
    ));
}

#[test]
fn osd_as_the_drivers_send_it() {
    assert_eq!(Osd::default().to_line().unwrap(), "$OSD,G,C,S,P,,,,*5F\r\n");
    let Sentence::Osd(osd) = sentence("$OSD,G,C,S,P,,,,*5F") else {
        panic!()
    };
    assert_eq!(osd, Osd::default());
    assert!(osd.requests('S') && !osd.requests('Y'));
    // PeRL's and ACFR's letters, more than four
    let wide = Osd::new("GCSPYD");
    assert_eq!(wide.to_line().unwrap(), line("OSD,G,C,S,P,Y,D,,"));
    assert_eq!(sentence(&wide.to_line().unwrap()), Sentence::Osd(wide));
    assert!(matches!(
        err(&line("OSD,G,CC")),
        SentenceError::BadValue {
            field: "request",
            ..
        }
    ));
    assert!(matches!(
        Osd::new("G,C").to_line(),
        Err(FormatError::BadText { .. })
    ));
}

/// An `$OSI` with every field of FRONTSEAT.md's table, in the precisions it is written with.
const OSI: &str = "$OSI,8080808080,N,3,42.2936133,-83.7111050,2.50,120.5,0,33.0,0,-7.4,\
                   survey.mis,315,145.3,12.25,0*64\r\n";

#[test]
fn osi_from_the_field_table() {
    let Sentence::Osi(osi) = sentence(OSI) else {
        panic!()
    };
    assert_eq!(osi.fin_motor, "8080808080");
    assert_eq!(osi.mode(), Mode::Normal);
    assert!(osi.mode().backseat_may_command());
    assert_eq!(osi.next_waypoint, Some(3));
    assert_eq!(osi.lat_deg, 42.2936133);
    assert_eq!(osi.lon_deg, -83.711105);
    assert!(close(osi.speed_mps, 2.5 * KNOT_MPS));
    assert_eq!(osi.distance_to_next_waypoint, Some(120.5));
    assert_eq!(osi.error_code, "0");
    assert!(close(osi.altimeter_m, 33.0 * FOOT_M));
    assert_eq!(osi.park_time, Some(0.0));
    assert_eq!(osi.magnetic_declination_deg, Some(-7.4));
    assert_eq!(osi.mission_name, "survey.mis");
    assert_eq!(osi.remaining_mission_time, Some(315.0));
    assert_eq!(osi.true_heading_deg, 145.3);
    assert!(close(osi.depth_m, 12.25 * FOOT_M));
    assert_eq!(osi.srp_active, Some(false));
    assert_eq!(osi.to_line().unwrap(), OSI);
}

#[test]
fn osi_modes_and_optional_fields() {
    // manual parking, empty optional fields, extra trailing fields
    let text = line("OSI,,mP,,0,0,0,,,0,,,,,0,0,,extra");
    let Sentence::Osi(osi) = sentence(&text) else {
        panic!()
    };
    assert_eq!(osi.mode(), Mode::ManualParking);
    assert_eq!(osi.mode_letters, "mP");
    assert_eq!(osi.next_waypoint, None);
    assert_eq!(osi.srp_active, None);
    assert_eq!(
        osi.to_line().unwrap(),
        line("OSI,,mP,,0.0000000,0.0000000,0.00,,,0.0,,,,,0.0,0.00,")
    );
    // an empty mode is unknown (idle), not an error
    let Sentence::Osi(osi) = sentence(&line("OSI,,,-1,0,0,0,,,0,,,,,0,0,1")) else {
        panic!()
    };
    assert_eq!(osi.mode(), Mode::Unknown(None));
    assert!(!osi.mode().backseat_may_command());
    assert_eq!(osi.next_waypoint, Some(-1));
    assert_eq!(osi.srp_active, Some(true));
}

#[test]
fn osi_errors_name_the_field() {
    assert_eq!(
        err(&line("OSI,1,N,3,42.1,-83.7,2.5,1,0,33")),
        SentenceError::MissingField {
            sentence: "OSI",
            field: "park_time"
        }
    );
    assert_eq!(
        err(&line("OSI,1,N,3,,-83.7,2.5,1,0,33,0,0,m,0,1,1,0")),
        SentenceError::MissingField {
            sentence: "OSI",
            field: "latitude"
        }
    );
    assert_eq!(
        err(&line("OSI,1,N,3,91,-83.7,2.5,1,0,33,0,0,m,0,1,1,0")),
        SentenceError::BadValue {
            sentence: "OSI",
            field: "latitude",
            text: "91".into()
        }
    );
    assert_eq!(
        err(&line("OSI,1,N,3,42,-83.7,fast,1,0,33,0,0,m,0,1,1,0")),
        SentenceError::NotANumber {
            sentence: "OSI",
            field: "speed",
            text: "fast".into()
        }
    );
    assert_eq!(
        err(&line("OSI,1,N,3,42,-83.7,1,1,0,33,0,0,m,0,1,1,2")),
        SentenceError::BadValue {
            sentence: "OSI",
            field: "srp_active",
            text: "2".into()
        }
    );
}

#[test]
fn gprmc_standard_example() {
    let text = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
    let Sentence::Rmc(rmc) = sentence(text) else {
        panic!()
    };
    assert_eq!(&rmc.talker, b"GP");
    let t = rmc.time.unwrap();
    assert_eq!((t.hour, t.minute, t.second, t.centisecond), (12, 35, 19, 0));
    assert_eq!(t.seconds_of_day(), 45319.0);
    assert_eq!(rmc.status, RmcStatus::Active);
    assert!(close(rmc.lat_deg.unwrap(), 48.0 + 7.038 / 60.0));
    assert!(close(rmc.lon_deg.unwrap(), 11.0 + 31.0 / 60.0));
    assert!(close(rmc.speed_mps.unwrap(), 22.4 * KNOT_MPS));
    assert_eq!(rmc.course_deg, Some(84.4));
    let d = rmc.date.unwrap();
    assert_eq!((d.day, d.month, d.year), (23, 3, 94));
    assert_eq!(rmc.magnetic_variation_deg, Some(-3.1));
    assert_eq!((rmc.mode_indicator, rmc.nav_status), (None, None));
    let written = rmc.to_line().unwrap();
    assert_eq!(
        written,
        line("GPRMC,123519.00,A,4807.03800,N,01131.00000,E,22.40,84.4,230394,3.1,W")
    );
    assert_eq!(sentence(&written).to_line().unwrap(), written);
}

#[test]
fn gprmc_without_a_fix_and_other_talkers() {
    let Sentence::Rmc(rmc) = sentence("$GPRMC,,V,,,,,,,,,,N*53") else {
        panic!()
    };
    assert_eq!(rmc.status, RmcStatus::Void);
    assert_eq!((rmc.time, rmc.lat_deg, rmc.date), (None, None, None));
    assert_eq!(rmc.mode_indicator, Some('N'));
    assert_eq!(rmc.to_line().unwrap(), "$GPRMC,,V,,,,,,,,,,N*53\r\n");
    // southern and western hemispheres, fractions of a second, NMEA 4.1 status
    let text = line("GNRMC,235959.999,A,3352.12345,S,15112.54321,W,0.13,359.96,311299,,,D,V");
    let Sentence::Rmc(rmc) = sentence(&text) else {
        panic!()
    };
    assert_eq!(&rmc.talker, b"GN");
    assert_eq!(rmc.time.unwrap().centisecond, 99);
    assert!(close(rmc.lat_deg.unwrap(), -(33.0 + 52.12345 / 60.0)));
    assert!(close(rmc.lon_deg.unwrap(), -(151.0 + 12.54321 / 60.0)));
    assert_eq!(rmc.magnetic_variation_deg, None);
    assert_eq!((rmc.mode_indicator, rmc.nav_status), (Some('D'), Some('V')));
    assert_eq!(
        rmc.to_line().unwrap(),
        line("GNRMC,235959.99,A,3352.12345,S,15112.54321,W,0.13,0.0,311299,,,D,V")
    );
}

#[test]
fn gprmc_errors() {
    let base = |time: &str, lat: &str, hemi: &str, date: &str| {
        line(&format!(
            "GPRMC,{time},A,{lat},{hemi},01131.000,E,022.4,084.4,{date},003.1,W"
        ))
    };
    let bad = |field: &'static str, text: &str| SentenceError::BadValue {
        sentence: "RMC",
        field,
        text: text.into(),
    };
    assert_eq!(
        err(&base("250000", "4807.038", "N", "230394")),
        bad("time", "250000")
    );
    assert_eq!(
        err(&base("12351", "4807.038", "N", "230394")),
        bad("time", "12351")
    );
    assert_eq!(
        err(&base("123519", "4807.038", "X", "230394")),
        bad("lat_hemisphere", "X")
    );
    assert_eq!(
        err(&base("123519", "4860.5", "N", "230394")),
        bad("latitude", "4860.5")
    );
    assert_eq!(
        err(&base("123519", "9100.0", "N", "230394")),
        bad("latitude", "9100.0")
    );
    assert_eq!(
        err(&base("123519", "4807.038", "N", "320394")),
        bad("date", "320394")
    );
    assert_eq!(
        err(&base("123519", "4807.038", "", "230394")),
        SentenceError::MissingField {
            sentence: "RMC",
            field: "lat_hemisphere"
        }
    );
    assert_eq!(
        err(&line("GPRMC,123519,A,4807.038,N")),
        SentenceError::MissingField {
            sentence: "RMC",
            field: "longitude"
        }
    );
    assert_eq!(err(&line("GPRMC,123519,X,,,,,,,,,")), bad("status", "X"));
}

#[test]
fn omstart_and_omstop() {
    let start = OmStart::new("survey.mis");
    assert_eq!(
        start.to_line().unwrap(),
        "$OMSTART,0,0,0,0,survey.mis,*05\r\n"
    );
    assert_eq!(
        sentence("$OMSTART,0,0,0,0,survey.mis,*05"),
        Sentence::OmStart(start.clone())
    );
    let full = OmStart {
        ignore_gps: true,
        ignore_sounder: false,
        ignore_pressure: true,
        mission_type: 0,
        mission: "a.mis".into(),
        srp_mission: "home.mis".into(),
    };
    assert_eq!(sentence(&full.to_line().unwrap()), Sentence::OmStart(full));
    // a sender that leaves the empty safety-return field out
    assert_eq!(
        sentence(&line("OMSTART,0,0,0,0,survey.mis")),
        Sentence::OmStart(start)
    );
    assert_eq!(OmStart::new("").to_line(), Err(FormatError::EmptyMission));
    assert_eq!(
        err(&line("OMSTART,0,0,0,0,,")),
        SentenceError::MissingField {
            sentence: "OMSTART",
            field: "mission"
        }
    );
    assert!(matches!(
        OmStart::new("a,b").to_line(),
        Err(FormatError::BadText {
            field: "mission",
            ..
        })
    ));
    assert_eq!(OmStop::default().to_line().unwrap(), "$OMSTOP,0*06\r\n");
    assert_eq!(
        sentence("$OMSTOP,0*06"),
        Sentence::OmStop(OmStop { flag: 0 })
    );
}

#[test]
fn unknown_talkers_are_ignored_not_errors() {
    for (body, talker) in [
        (
            "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            "GPGGA",
        ),
        ("ODVL,0.1,0.2,5", "ODVL"),
        ("OSIX", "OSIX"),
        ("debug text here", "debug text here"),
    ] {
        assert_eq!(
            parse(line(body)),
            Ok(Parsed::Ignored {
                talker: talker.into()
            })
        );
    }
}

#[test]
fn every_parse_error() {
    assert_eq!(err(""), SentenceError::Empty);
    let long = format!("$OSI,{}*00\r\n", "x".repeat(MAX_LINE_LEN));
    assert!(matches!(
        parse(long.as_bytes()),
        Err(SentenceError::LineTooLong { max: 256, .. })
    ));
    assert_eq!(
        err("OMSTOP,0*06"),
        SentenceError::NoLeadingDollar { found: b'O' }
    );
    assert_eq!(
        parse(b"$OMST\xD6P,0*06"),
        Err(SentenceError::NonAscii {
            index: 5,
            byte: 0xD6
        })
    );
    assert_eq!(
        err("$OMSTOP,\x000*06"),
        SentenceError::ControlCharacter { index: 8, byte: 0 }
    );
    assert_eq!(
        err("$OMSTOP,$0*06"),
        SentenceError::ReservedCharacter {
            index: 8,
            byte: b'$'
        }
    );
    assert_eq!(err("$OMSTOP,0"), SentenceError::MissingChecksum);
    assert_eq!(
        err("$OMSTOP,0*6"),
        SentenceError::MalformedChecksum { text: "6".into() }
    );
    assert_eq!(
        err("$OMSTOP,0*60"),
        SentenceError::BadChecksum {
            expected: 0x06,
            found: 0x60
        }
    );
    assert_eq!(
        err(&line("OMSTOP")),
        SentenceError::MissingField {
            sentence: "OMSTOP",
            field: "flag"
        }
    );
    assert_eq!(
        err(&line(",1")),
        SentenceError::MissingField {
            sentence: "",
            field: "talker"
        }
    );
    assert_eq!(
        err(&line("OMS,1e2,1,45,1,5")),
        SentenceError::NotANumber {
            sentence: "OMS",
            field: "heading",
            text: "1e2".into()
        }
    );
    assert_eq!(
        err(&line("OMS,nan,1,45,1,5")),
        SentenceError::NotANumber {
            sentence: "OMS",
            field: "heading",
            text: "nan".into()
        }
    );
    assert_eq!(
        err(&line("OMS,1,1,45,1,5.0")),
        SentenceError::NotANumber {
            sentence: "OMS",
            field: "timeout",
            text: "5.0".into()
        }
    );
    assert_eq!(
        err(&line("OMS,1,1,45,1,99999999999")),
        SentenceError::BadValue {
            sentence: "OMS",
            field: "timeout",
            text: "99999999999".into()
        }
    );
    assert_eq!(
        err(&line("OMS,1,2000000000,45,1,5")),
        SentenceError::BadValue {
            sentence: "OMS",
            field: "depth",
            text: "2000000000".into()
        }
    );
}

#[test]
fn every_format_error() {
    assert_eq!(OmStart::new("").to_line(), Err(FormatError::EmptyMission));
    assert!(matches!(
        Compass {
            heading_deg: 0.0,
            pitch_deg: f64::NAN,
            roll_deg: 0.0,
            temperature_c: 0.0,
            depth_m: 0.0
        }
        .to_line(),
        Err(FormatError::NotFinite { field: "pitch", .. })
    ));
    let Sentence::Osi(mut osi) = sentence(OSI) else {
        panic!()
    };
    osi.lat_deg = 90.5;
    assert!(matches!(
        osi.to_line(),
        Err(FormatError::OutOfRange {
            field: "latitude",
            ..
        })
    ));
    osi.lat_deg = 0.0;
    osi.mission_name = "a*b".into();
    assert!(matches!(
        osi.to_line(),
        Err(FormatError::BadText {
            field: "mission_name",
            ..
        })
    ));
    osi.mission_name = "m".repeat(200);
    assert!(matches!(
        osi.to_line(),
        Err(FormatError::LineTooLong { max: 256, .. })
    ));
    let mut rmc = match sentence("$GPRMC,,V,,,,,,,,,,N*53") {
        Sentence::Rmc(r) => r,
        _ => panic!(),
    };
    rmc.time = Some(UtcTime {
        hour: 24,
        minute: 0,
        second: 0,
        centisecond: 0,
    });
    assert!(matches!(
        rmc.to_line(),
        Err(FormatError::OutOfRange { field: "time", .. })
    ));
    rmc.time = None;
    rmc.talker = *b"g1";
    assert!(matches!(
        rmc.to_line(),
        Err(FormatError::BadText {
            field: "talker",
            ..
        })
    ));
}

#[test]
fn utc_time_from_seconds() {
    let t = UtcTime::from_seconds_of_day(1_797_162_190.439).unwrap();
    assert_eq!(
        (t.hour, t.minute, t.second, t.centisecond),
        (11, 43, 10, 43)
    );
    let t = UtcTime::from_seconds_of_day(-0.5).unwrap();
    assert_eq!(
        (t.hour, t.minute, t.second, t.centisecond),
        (23, 59, 59, 50)
    );
    assert_eq!(UtcTime::from_seconds_of_day(f64::NAN), None);
}
