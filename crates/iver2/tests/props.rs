//! Properties: every sentence written reads back within the precision it was written with, and
//! writing what was read gives the same line; parse never panics; the line reader never holds
//! more than MAX_LINE_LEN bytes and cuts the same lines whatever the chunking.

use iver2::units::{FOOT_M, KNOT_MPS};
use iver2::{
    Compass, LineReader, MAX_LINE_LEN, OmStart, OmStop, Oms, Osd, Osi, Parsed, Rmc, RmcDate,
    RmcStatus, Sentence, UtcTime, checksum, parse,
};
use proptest::prelude::*;

/// Slack for the binary arithmetic of unit conversions, on top of half a last place.
const EPS: f64 = 1e-9;

fn read(line: &str) -> Sentence {
    match parse(line) {
        Ok(Parsed::Sentence(s)) => s,
        other => panic!("{line:?}: {other:?}"),
    }
}

/// The line, and the line written from what it reads as: the same.
fn stable(s: Sentence) -> (String, Sentence) {
    let line = s.to_line().unwrap();
    assert!(line.ends_with("\r\n"));
    assert!(line.len() - 2 <= MAX_LINE_LEN);
    let back = read(&line);
    assert_eq!(back.to_line().unwrap(), line, "not stable");
    (line, back)
}

fn within(a: f64, b: f64, half_step: f64) -> bool {
    (a - b).abs() <= half_step + EPS
}

/// Headings are compared on the circle: 359.96 was written 0.0.
fn within_deg(a: f64, b: f64, half_step: f64) -> bool {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d) <= half_step + EPS
}

fn text() -> impl Strategy<Value = String> {
    "[ -~&&[^,*$]]{0,12}"
}

fn mission() -> impl Strategy<Value = String> {
    "[A-Za-z0-9_.-]{1,20}"
}

fn osi() -> impl Strategy<Value = Osi> {
    (
        (
            text(),
            prop_oneof![
                Just("N".to_string()),
                Just("mP".to_string()),
                "[A-Za-z]{0,2}"
            ],
            proptest::option::of(any::<i32>()),
            -90.0..=90.0f64,
            -180.0..=180.0f64,
            0.0..10.0f64,
            proptest::option::of(0.0..1e5f64),
            text(),
        ),
        (
            -1.0..200.0f64,
            proptest::option::of(0.0..1e4f64),
            proptest::option::of(-30.0..30.0f64),
            text(),
            proptest::option::of(0.0..1e5f64),
            -720.0..720.0f64,
            -1.0..200.0f64,
            proptest::option::of(any::<bool>()),
        ),
    )
        .prop_map(
            |(
                (
                    fin_motor,
                    mode_letters,
                    next_waypoint,
                    lat_deg,
                    lon_deg,
                    speed_mps,
                    distance,
                    error_code,
                ),
                (
                    altimeter_m,
                    park_time,
                    declination,
                    mission_name,
                    remaining,
                    heading,
                    depth_m,
                    srp,
                ),
            )| Osi {
                fin_motor,
                mode_letters,
                next_waypoint,
                lat_deg,
                lon_deg,
                speed_mps,
                distance_to_next_waypoint: distance,
                error_code,
                altimeter_m,
                park_time,
                magnetic_declination_deg: declination,
                mission_name,
                remaining_mission_time: remaining,
                true_heading_deg: heading,
                depth_m,
                srp_active: srp,
            },
        )
}

fn rmc() -> impl Strategy<Value = Rmc> {
    let time =
        (0u8..24, 0u8..60, 0u8..61, 0u8..100).prop_map(|(hour, minute, second, c)| UtcTime {
            hour,
            minute,
            second,
            centisecond: c,
        });
    let date =
        (1u8..32, 1u8..13, 0u8..100).prop_map(|(day, month, year)| RmcDate { day, month, year });
    (
        (
            prop_oneof![Just(*b"GP"), Just(*b"GN")],
            proptest::option::of(time),
            any::<bool>(),
            proptest::option::of(-90.0..=90.0f64),
            proptest::option::of(-180.0..=180.0f64),
        ),
        (
            proptest::option::of(0.0..50.0f64),
            proptest::option::of(-10.0..370.0f64),
            proptest::option::of(date),
            proptest::option::of(-30.0..30.0f64),
            proptest::option::of(proptest::char::range('A', 'Z')),
            proptest::option::of(proptest::char::range('A', 'Z')),
        ),
    )
        .prop_map(
            |((talker, time, active, lat, lon), (speed, course, date, var, mode, nav))| Rmc {
                talker,
                time,
                status: if active {
                    RmcStatus::Active
                } else {
                    RmcStatus::Void
                },
                lat_deg: lat,
                lon_deg: lon,
                speed_mps: speed,
                course_deg: course,
                date,
                magnetic_variation_deg: var,
                mode_indicator: mode,
                nav_status: nav,
            },
        )
}

fn opt_within(a: Option<f64>, b: Option<f64>, half_step: f64) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => within(a, b, half_step),
        (None, None) => true,
        _ => false,
    }
}

fn oms() -> impl Strategy<Value = Oms> {
    (
        -1000.0..1000.0f64,
        -10.0..500.0f64,
        0.0..90.0f64,
        0.0..5.0f64,
        any::<u32>(),
    )
        .prop_map(
            |(heading_deg, depth_m, max_pitch_deg, speed_mps, timeout_s)| Oms {
                heading_deg,
                depth_m,
                max_pitch_deg,
                speed_mps,
                timeout_s,
            },
        )
}

fn compass() -> impl Strategy<Value = Compass> {
    (
        -720.0..720.0f64,
        -90.0..90.0f64,
        -180.0..180.0f64,
        -5.0..40.0f64,
        -1.0..300.0f64,
    )
        .prop_map(
            |(heading_deg, pitch_deg, roll_deg, temperature_c, depth_m)| Compass {
                heading_deg,
                pitch_deg,
                roll_deg,
                temperature_c,
                depth_m,
            },
        )
}

fn omstart() -> impl Strategy<Value = OmStart> {
    (
        any::<(bool, bool, bool)>(),
        any::<u32>(),
        mission(),
        prop_oneof![Just(String::new()), mission()],
    )
        .prop_map(|(flags, mission_type, mission, srp_mission)| OmStart {
            ignore_gps: flags.0,
            ignore_sounder: flags.1,
            ignore_pressure: flags.2,
            mission_type,
            mission,
            srp_mission,
        })
}

fn sentence() -> impl Strategy<Value = Sentence> {
    prop_oneof![
        osi().prop_map(Sentence::from),
        rmc().prop_map(Sentence::from),
        compass().prop_map(Sentence::from),
        oms().prop_map(Sentence::from),
        omstart().prop_map(Sentence::from),
        any::<u32>().prop_map(|flag| OmStop { flag }.into()),
        "[A-Z]{0,6}".prop_map(|requests| Osd { requests }.into()),
    ]
}

/// Field text near the edges of what the readers accept.
fn field() -> impl Strategy<Value = String> {
    prop_oneof![
        "-?[0-9]{0,12}(\\.[0-9]{0,8})?",
        "[0-9]{6}(\\.[0-9]{0,3})?",
        "[NSEWAVmP01]",
        "[ -~&&[^,*$]]{0,8}",
        prop::sample::select(vec![
            "",
            "-0",
            "+1",
            ".5",
            "5.",
            "-.0",
            "999999999.99",
            "1000000000",
            "1000000000.01",
            "-1000000000",
            "2147483648",
            "-2147483649",
            "4294967296",
            "6000.0",
            "9000.00000",
            "9000.00001",
            "18000.0",
            "18000.00001",
            "5960",
            "235960",
            "240000",
            "000000",
            "311299",
            "000100",
            "1e3",
            "inf",
            "NaN",
            "0x1",
        ])
        .prop_map(str::to_owned),
    ]
}

/// Bodies that get past the framing and into every field reader: written sentences with a
/// few fields replaced, dropped or repeated, compass lines of edge numbers, and random fields
/// after a known talker.
fn body() -> impl Strategy<Value = String> {
    let mutated = (
        sentence(),
        proptest::collection::vec((any::<usize>(), 0u8..4, field()), 0..4),
    )
        .prop_map(|(s, edits)| {
            let line = s.to_line().unwrap();
            let body = &line[1..line.len() - 5];
            let mut fields: Vec<String> = body.split(',').map(str::to_owned).collect();
            for (i, op, text) in edits {
                // the talker is field 0: edits leave it alone
                let i = 1 + i % fields.len().max(1);
                match op {
                    0 | 1 if i < fields.len() => fields[i] = text,
                    2 if i < fields.len() => {
                        fields.remove(i);
                    }
                    _ => fields.insert(i.min(fields.len()), text),
                }
            }
            fields.join(",")
        });
    let compass = proptest::collection::vec(field(), 5)
        .prop_map(|n| format!("C{}P{}R{}T{}D{}", n[0], n[1], n[2], n[3], n[4]));
    let talker = prop_oneof![
        Just("OSD".to_string()),
        Just("OMS".to_string()),
        Just("OMSTART".to_string()),
        Just("OMSTOP".to_string()),
        Just("OSI".to_string()),
        Just("GPRMC".to_string()),
        "C[0-9.+PRTD-]{0,30}",
        "[A-Z]{0,6}",
    ];
    let random = (talker, proptest::collection::vec(field(), 0..20)).prop_map(|(t, fields)| {
        let mut b = t;
        for f in fields {
            b.push(',');
            b.push_str(&f);
        }
        b
    });
    prop_oneof![4 => mutated, 1 => compass, 1 => random]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn oms_reads_back_within_its_precision(oms in oms()) {
        let (heading, depth, pitch, speed, timeout) =
            (oms.heading_deg, oms.depth_m, oms.max_pitch_deg, oms.speed_mps, oms.timeout_s);
        let (line, back) = stable(oms.into());
        let Sentence::Oms(back) = back else { panic!() };
        // always in [0, 360) with one decimal
        let h: f64 = line[5..].split(',').next().unwrap().parse().unwrap();
        prop_assert!((0.0..360.0).contains(&h), "{line}");
        prop_assert!(within_deg(back.heading_deg, heading, 0.05));
        prop_assert!(within(back.depth_m, depth, 0.05 * FOOT_M));
        prop_assert!(within(back.max_pitch_deg, pitch, 0.05));
        prop_assert!(within(back.speed_mps, speed, 0.05 * KNOT_MPS));
        prop_assert_eq!(back.timeout_s, timeout);
    }

    #[test]
    fn osi_reads_back_within_its_precision(osi in osi()) {
        let (_, back) = stable(osi.clone().into());
        let Sentence::Osi(b) = back else { panic!() };
        prop_assert_eq!(&b.fin_motor, &osi.fin_motor);
        prop_assert_eq!(&b.mode_letters, &osi.mode_letters);
        prop_assert_eq!(b.mode(), osi.mode());
        prop_assert_eq!(b.next_waypoint, osi.next_waypoint);
        prop_assert!(within(b.lat_deg, osi.lat_deg, 0.5e-7));
        prop_assert!(within(b.lon_deg, osi.lon_deg, 0.5e-7));
        prop_assert!(within(b.speed_mps, osi.speed_mps, 0.005 * KNOT_MPS));
        prop_assert!(opt_within(b.distance_to_next_waypoint, osi.distance_to_next_waypoint, 0.0005));
        prop_assert_eq!(&b.error_code, &osi.error_code);
        prop_assert!(within(b.altimeter_m, osi.altimeter_m, 0.05 * FOOT_M));
        prop_assert!(opt_within(b.park_time, osi.park_time, 0.0005));
        prop_assert!(opt_within(b.magnetic_declination_deg, osi.magnetic_declination_deg, 0.005));
        prop_assert_eq!(&b.mission_name, &osi.mission_name);
        prop_assert!(opt_within(b.remaining_mission_time, osi.remaining_mission_time, 0.0005));
        prop_assert!(within_deg(b.true_heading_deg, osi.true_heading_deg, 0.05));
        prop_assert!(within(b.depth_m, osi.depth_m, 0.005 * FOOT_M));
        prop_assert_eq!(b.srp_active, osi.srp_active);
    }

    #[test]
    fn compass_reads_back_within_its_precision(c in compass()) {
        let (heading, pitch, roll, temperature, depth) =
            (c.heading_deg, c.pitch_deg, c.roll_deg, c.temperature_c, c.depth_m);
        let (_, back) = stable(c.into());
        let Sentence::Compass(b) = back else { panic!() };
        prop_assert!(within_deg(b.heading_deg, heading, 0.05));
        prop_assert!(within(b.pitch_deg, pitch, 0.005));
        prop_assert!(within(b.roll_deg, roll, 0.005));
        prop_assert!(within(b.temperature_c, temperature, 0.05));
        prop_assert!(within(b.depth_m, depth, 0.05 * FOOT_M));
    }

    #[test]
    fn rmc_reads_back_within_its_precision(rmc in rmc()) {
        let (_, back) = stable(rmc.clone().into());
        let Sentence::Rmc(b) = back else { panic!() };
        prop_assert_eq!(b.talker, rmc.talker);
        prop_assert_eq!(b.time, rmc.time);
        prop_assert_eq!(b.status, rmc.status);
        // half of 1e-5 minute, in degrees
        let half = 0.5e-5 / 60.0;
        prop_assert!(opt_within(b.lat_deg, rmc.lat_deg, half));
        prop_assert!(opt_within(b.lon_deg, rmc.lon_deg, half));
        prop_assert!(opt_within(b.speed_mps, rmc.speed_mps, 0.005 * KNOT_MPS));
        match (b.course_deg, rmc.course_deg) {
            (Some(a), Some(c)) => prop_assert!(within_deg(a, c, 0.05)),
            (a, c) => prop_assert_eq!(a.is_some(), c.is_some()),
        }
        prop_assert_eq!(b.date, rmc.date);
        prop_assert!(opt_within(b.magnetic_variation_deg, rmc.magnetic_variation_deg, 0.05));
        prop_assert_eq!(b.mode_indicator, rmc.mode_indicator);
        prop_assert_eq!(b.nav_status, rmc.nav_status);
    }

    #[test]
    fn commands_read_back_exactly(
        start in omstart(),
        flag in any::<u32>(),
        requests in "[A-Z0-9]{0,10}",
    ) {
        prop_assert_eq!(stable(start.clone().into()).1, Sentence::OmStart(start));
        let stop = OmStop { flag };
        prop_assert_eq!(stable(stop.into()).1, Sentence::OmStop(stop));
        let osd = Osd { requests };
        prop_assert_eq!(stable(osd.clone().into()).1, Sentence::Osd(osd));
    }

    #[test]
    fn parse_never_panics_on_bytes(data in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = parse(&data);
        let mut framed = b"$".to_vec();
        framed.extend_from_slice(&data);
        let _ = parse(&framed);
    }

    /// Bodies that get past the framing: whatever parses writes a line that reads back and
    /// writes the same again.
    #[test]
    fn whatever_parses_writes_a_stable_line(body in body(), lower in any::<bool>()) {
        let sum = checksum(body.as_bytes());
        let line = if lower { format!("${body}*{sum:02x}\r\n") } else { format!("${body}*{sum:02X}") };
        if let Ok(Parsed::Sentence(s)) = parse(&line) {
            match s.to_line() {
                Ok(written) => {
                    let again = read(&written);
                    prop_assert_eq!(again.to_line().unwrap(), written);
                }
                // fixed precisions can make a line longer than the one read
                Err(iver2::FormatError::LineTooLong { .. }) => {}
                Err(e) => prop_assert!(false, "{line:?} read as {s:?} does not write: {e}"),
            }
        }
    }

    #[test]
    fn line_reader_is_bounded_and_ignores_chunking(
        data in proptest::collection::vec(
            prop_oneof![
                4 => any::<u8>(),
                1 => Just(b'$'),
                1 => Just(b'\r'),
                1 => Just(b'\n'),
                2 => Just(b'a'),
            ],
            0..2000,
        ),
        cuts in proptest::collection::vec(1usize..300, 1..20),
    ) {
        fn run(data: &[u8], cuts: &[usize]) -> Vec<Result<Vec<u8>, iver2::SentenceError>> {
            let mut reader = LineReader::new();
            let mut out = Vec::new();
            let mut rest = data;
            let mut i = 0;
            while !rest.is_empty() {
                let n = cuts[i % cuts.len()].min(rest.len());
                i += 1;
                let mut chunk = &rest[..n];
                rest = &rest[n..];
                while let Some(line) = reader.next_line(&mut chunk) {
                    if let Ok(l) = &line {
                        assert!(!l.is_empty() && l.len() <= MAX_LINE_LEN);
                        assert!(!l.contains(&b'\r') && !l.contains(&b'\n'));
                        // from its '$', or no '$' at all
                        let dollars = l.iter().filter(|&&b| b == b'$').count();
                        assert!(dollars == 0 || (dollars == 1 && l[0] == b'$'));
                    }
                    out.push(line.map(<[u8]>::to_vec));
                    assert!(reader.buffered() <= MAX_LINE_LEN);
                }
                assert!(chunk.is_empty());
                assert!(reader.buffered() <= MAX_LINE_LEN);
            }
            if let Some(line) = reader.finish() {
                out.push(line.map(<[u8]>::to_vec));
            }
            out
        }
        let whole = run(&data, &[usize::MAX]);
        prop_assert_eq!(run(&data, &cuts), whole);
    }
}
