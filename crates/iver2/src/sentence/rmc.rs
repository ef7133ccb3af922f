//! `$GPRMC`, the standard NMEA 0183 "recommended minimum" GPS fix the front seat forwards when
//! surfaced (FRONTSEAT.md, table "Front seat -> backseat").

use std::fmt::Write as _;

use crate::error::{FormatError, SentenceError};
use crate::field::{Fields, Writer, push_fixed};
use crate::units::{knots_to_mps, mps_to_knots};

/// Field 2 of RMC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RmcStatus {
    /// `A`: the fix is valid.
    Active,
    /// `V`: navigation receiver warning, the fix is not to be used.
    Void,
}

/// UTC time of day, `hhmmss.ss` on the wire. Digits past the hundredths are dropped when
/// read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct UtcTime {
    pub hour: u8,
    pub minute: u8,
    /// Up to 60 (a leap second).
    pub second: u8,
    pub centisecond: u8,
}

impl UtcTime {
    /// Seconds since midnight.
    pub fn seconds_of_day(self) -> f64 {
        f64::from(self.hour) * 3600.0
            + f64::from(self.minute) * 60.0
            + f64::from(self.second)
            + f64::from(self.centisecond) / 100.0
    }

    /// The time of day of `seconds` since any midnight (a Unix time, say), down to the
    /// hundredth; `None` if it is not finite.
    pub fn from_seconds_of_day(seconds: f64) -> Option<UtcTime> {
        if !seconds.is_finite() {
            return None;
        }
        let centis = (seconds.rem_euclid(86_400.0) * 100.0).floor() as u64 % 8_640_000;
        Some(UtcTime {
            hour: (centis / 360_000) as u8,
            minute: (centis / 6000 % 60) as u8,
            second: (centis / 100 % 60) as u8,
            centisecond: (centis % 100) as u8,
        })
    }

    fn is_valid(self) -> bool {
        self.hour < 24 && self.minute < 60 && self.second <= 60 && self.centisecond < 100
    }
}

/// UTC date, `ddmmyy` on the wire (the year as its two digits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RmcDate {
    pub day: u8,
    pub month: u8,
    /// 0–99.
    pub year: u8,
}

impl RmcDate {
    fn is_valid(self) -> bool {
        (1..=31).contains(&self.day) && (1..=12).contains(&self.month) && self.year < 100
    }
}

/// An RMC sentence: `$GPRMC,<time>,<status>,<lat>,<N|S>,<lon>,<E|W>,<speed kn>,<course>,
/// <date>,<magvar>,<E|W>[,<mode>[,<nav status>]]`. Any two-letter talker is read (`GN` from a
/// multi-constellation receiver); empty fields (no fix) are `None`.
///
/// Written as: time `hhmmss.ss`; latitude `ddmm.mmmmm` and longitude `dddmm.mmmmm` (5
/// decimals of a minute: 1.85 cm, so within a centimetre); speed 2 decimals of a knot; course
/// 1 decimal in `[0, 360)`; magnetic variation 1 decimal. The mode indicator (NMEA 2.3) and
/// navigational status (NMEA 4.1) are written only when present.
#[derive(Debug, Clone, PartialEq)]
pub struct Rmc {
    /// The talker's two letters, `*b"GP"` for `$GPRMC`.
    pub talker: [u8; 2],
    pub time: Option<UtcTime>,
    pub status: RmcStatus,
    /// Decimal degrees, north positive.
    pub lat_deg: Option<f64>,
    /// Decimal degrees, east positive.
    pub lon_deg: Option<f64>,
    /// Speed over ground (knots on the wire).
    pub speed_mps: Option<f64>,
    /// Course over ground, degrees true.
    pub course_deg: Option<f64>,
    pub date: Option<RmcDate>,
    /// Magnetic variation, degrees, east positive.
    pub magnetic_variation_deg: Option<f64>,
    /// NMEA 2.3 mode indicator (`A` autonomous, `D` differential, `E` estimated, `N` not
    /// valid, ...).
    pub mode_indicator: Option<char>,
    /// NMEA 4.1 navigational status.
    pub nav_status: Option<char>,
}

/// Is this talker `xxRMC` with two upper-case letters?
pub(crate) fn is_rmc(talker: &str) -> bool {
    let b = talker.as_bytes();
    b.len() == 5 && b[..2].iter().all(u8::is_ascii_uppercase) && &b[2..] == b"RMC"
}

/// Decimal degrees with the hemisphere letter, as `(d)ddmm.mmmmm` (`degree_digits` wide).
fn push_lat_lon(
    w: &mut Writer,
    field: &'static str,
    value: Option<f64>,
    limit: f64,
    degree_digits: usize,
    hemispheres: [char; 2],
) -> Result<(), FormatError> {
    let Some(v) = value else {
        w.out.push_str(",,");
        return Ok(());
    };
    if !v.is_finite() {
        return Err(FormatError::NotFinite { field, value: v });
    }
    if v.abs() > limit {
        return Err(FormatError::OutOfRange { field, value: v });
    }
    // in hundred-thousandths of a minute
    let n = (v.abs() * 60.0 * 1e5).round() as u64;
    let (degrees, rest) = (n / 6_000_000, n % 6_000_000);
    let _ = write!(
        w.out,
        ",{degrees:0degree_digits$}{:02}.{:05},{}",
        rest / 100_000,
        rest % 100_000,
        // the hemisphere of what was written: a value that rounds to zero is north/east
        if v < 0.0 && n != 0 {
            hemispheres[1]
        } else {
            hemispheres[0]
        },
    );
    Ok(())
}

/// `ddmm.mmmm` and its hemisphere letter, to decimal degrees.
fn parse_lat_lon(
    f: &mut Fields,
    field: &'static str,
    hemisphere_field: &'static str,
    limit: f64,
    hemispheres: [&str; 2],
) -> Result<Option<f64>, SentenceError> {
    let text = f.raw(field)?;
    let hemisphere = f.raw(hemisphere_field)?;
    if text.is_empty() {
        return match hemisphere {
            "" => Ok(None),
            _ => Err(f.missing(field)),
        };
    }
    let sign = match hemisphere {
        "" => return Err(f.missing(hemisphere_field)),
        h if h == hemispheres[0] => 1.0,
        h if h == hemispheres[1] => -1.0,
        h => return Err(f.bad_value(hemisphere_field, h)),
    };
    if text.starts_with(['+', '-']) {
        return Err(f.bad_value(field, text));
    }
    // a plain decimal: the integer part is (d)dd then two digits of minutes
    f.number_of(field, text)?;
    let int_len = text.find('.').unwrap_or(text.len());
    if int_len < 2 {
        return Err(f.bad_value(field, text));
    }
    let degrees: f64 = match &text[..int_len - 2] {
        "" => 0.0,
        d => f.number_of(field, d)?,
    };
    let minutes = f.number_of(field, &text[int_len - 2..])?;
    if minutes >= 60.0 {
        return Err(f.bad_value(field, text));
    }
    let decimal = degrees + minutes / 60.0;
    if decimal > limit {
        return Err(f.bad_value(field, text));
    }
    Ok(Some(sign * decimal))
}

fn digits2(text: &[u8]) -> Option<u8> {
    match text {
        [a @ b'0'..=b'9', b @ b'0'..=b'9'] => Some((a - b'0') * 10 + (b - b'0')),
        _ => None,
    }
}

fn parse_time(f: &Fields, text: &str) -> Result<Option<UtcTime>, SentenceError> {
    if text.is_empty() {
        return Ok(None);
    }
    let bad = || f.bad_value("time", text);
    let b = text.as_bytes();
    if b.len() < 6 {
        return Err(bad());
    }
    let centisecond = match &b[6..] {
        [] => 0,
        [b'.', frac @ ..] if frac.iter().all(u8::is_ascii_digit) => match frac {
            [] => 0,
            [d] => (d - b'0') * 10,
            [d, e, ..] => (d - b'0') * 10 + (e - b'0'),
        },
        _ => return Err(bad()),
    };
    let time = UtcTime {
        hour: digits2(&b[0..2]).ok_or_else(bad)?,
        minute: digits2(&b[2..4]).ok_or_else(bad)?,
        second: digits2(&b[4..6]).ok_or_else(bad)?,
        centisecond,
    };
    if !time.is_valid() {
        return Err(bad());
    }
    Ok(Some(time))
}

fn parse_date(f: &Fields, text: &str) -> Result<Option<RmcDate>, SentenceError> {
    if text.is_empty() {
        return Ok(None);
    }
    let bad = || f.bad_value("date", text);
    let b = text.as_bytes();
    if b.len() != 6 {
        return Err(bad());
    }
    let date = RmcDate {
        day: digits2(&b[0..2]).ok_or_else(bad)?,
        month: digits2(&b[2..4]).ok_or_else(bad)?,
        year: digits2(&b[4..6]).ok_or_else(bad)?,
    };
    if !date.is_valid() {
        return Err(bad());
    }
    Ok(Some(date))
}

/// A one-letter field (mode indicator, status) that may be empty.
fn parse_letter(
    f: &Fields,
    field: &'static str,
    text: Option<&str>,
) -> Result<Option<char>, SentenceError> {
    let Some(text) = text.filter(|t| !t.is_empty()) else {
        return Ok(None);
    };
    let mut chars = text.chars();
    match (chars.next(), chars.next()) {
        (Some(c), None) if c.is_ascii_uppercase() => Ok(Some(c)),
        _ => Err(f.bad_value(field, text)),
    }
}

fn check_letter(field: &'static str, c: char) -> Result<char, FormatError> {
    if c.is_ascii_uppercase() {
        Ok(c)
    } else {
        Err(FormatError::BadText {
            field,
            text: c.to_string(),
        })
    }
}

impl Rmc {
    pub fn to_line(&self) -> Result<String, FormatError> {
        let talker = std::str::from_utf8(&self.talker)
            .ok()
            .filter(|t| t.bytes().all(|b| b.is_ascii_uppercase()))
            .ok_or_else(|| FormatError::BadText {
                field: "talker",
                text: String::from_utf8_lossy(&self.talker).into_owned(),
            })?;
        let mut w = Writer::new(talker);
        w.out.push_str("RMC,");
        if let Some(t) = self.time {
            if !t.is_valid() {
                return Err(FormatError::OutOfRange {
                    field: "time",
                    value: t.seconds_of_day(),
                });
            }
            let _ = write!(
                w.out,
                "{:02}{:02}{:02}.{:02}",
                t.hour, t.minute, t.second, t.centisecond
            );
        }
        w.out.push_str(match self.status {
            RmcStatus::Active => ",A",
            RmcStatus::Void => ",V",
        });
        push_lat_lon(&mut w, "latitude", self.lat_deg, 90.0, 2, ['N', 'S'])?;
        push_lat_lon(&mut w, "longitude", self.lon_deg, 180.0, 3, ['E', 'W'])?;
        w.opt_fixed("speed", self.speed_mps.map(mps_to_knots), 2)?;
        match self.course_deg {
            Some(c) => w.angle("course", c, 1)?,
            None => w.empty(),
        }
        w.out.push(',');
        if let Some(d) = self.date {
            if !d.is_valid() {
                return Err(FormatError::OutOfRange {
                    field: "date",
                    value: f64::from(d.day),
                });
            }
            let _ = write!(w.out, "{:02}{:02}{:02}", d.day, d.month, d.year);
        }
        match self.magnetic_variation_deg {
            Some(v) => {
                let mut text = String::new();
                push_fixed(&mut text, "magnetic_variation", v.abs(), 1)?;
                let west = v < 0.0 && text.bytes().any(|b| (b'1'..=b'9').contains(&b));
                let _ = write!(w.out, ",{text},{}", if west { 'W' } else { 'E' });
            }
            None => w.out.push_str(",,"),
        }
        if self.mode_indicator.is_some() || self.nav_status.is_some() {
            w.out.push(',');
            if let Some(m) = self.mode_indicator {
                w.out.push(check_letter("mode_indicator", m)?);
            }
        }
        if let Some(s) = self.nav_status {
            w.out.push(',');
            w.out.push(check_letter("nav_status", s)?);
        }
        w.finish()
    }

    /// `talker` is `xxRMC` (see [`is_rmc`]).
    pub(crate) fn parse_fields(talker: &str, rest: Option<&str>) -> Result<Self, SentenceError> {
        let mut f = Fields::new("RMC", rest);
        let time_text = f.raw("time")?;
        let time = parse_time(&f, time_text)?;
        let status = match f.required("status")? {
            "A" => RmcStatus::Active,
            "V" => RmcStatus::Void,
            other => return Err(f.bad_value("status", other)),
        };
        let lat_deg = parse_lat_lon(&mut f, "latitude", "lat_hemisphere", 90.0, ["N", "S"])?;
        let lon_deg = parse_lat_lon(&mut f, "longitude", "lon_hemisphere", 180.0, ["E", "W"])?;
        let speed_mps = f.opt_number("speed")?.map(knots_to_mps);
        let course_deg = f.opt_number("course")?;
        let date_text = f.raw("date")?;
        let date = parse_date(&f, date_text)?;
        let variation_text = f.raw("magnetic_variation")?;
        let variation_hemisphere = f.raw("variation_hemisphere")?;
        let magnetic_variation_deg = match (variation_text, variation_hemisphere) {
            ("", "") => None,
            ("", _) => return Err(f.missing("magnetic_variation")),
            (_, "") => return Err(f.missing("variation_hemisphere")),
            (text, hemisphere) => {
                // a magnitude: the hemisphere gives the sign
                if text.starts_with(['-', '+']) {
                    return Err(f.bad_value("magnetic_variation", text));
                }
                let v = f.number_of("magnetic_variation", text)?;
                match hemisphere {
                    "E" => Some(v),
                    "W" => Some(-v),
                    h => return Err(f.bad_value("variation_hemisphere", h)),
                }
            }
        };
        let mode_text = f.raw_if_present();
        let mode_indicator = parse_letter(&f, "mode_indicator", mode_text)?;
        let nav_text = f.raw_if_present();
        let nav_status = parse_letter(&f, "nav_status", nav_text)?;
        let b = talker.as_bytes();
        Ok(Rmc {
            talker: [b[0], b[1]],
            time,
            status,
            lat_deg,
            lon_deg,
            speed_mps,
            course_deg,
            date,
            magnetic_variation_deg,
            mode_indicator,
            nav_status,
        })
    }
}
