//! pLogger's `.alog` text, both ways.
//!
//! ```text
//! %%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
//! %% LOG FILE:       ./LOG_BENCH_13_12_2026_____12_00_00/LOG_BENCH_13_12_2026_____12_00_00.alog
//! %% FILE OPENED ON  Sun Dec 13 12:00:00 2026
//! %% LOGSTART               1765627200.25
//! %%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
//! 0.12500         NAV_X                uSimAUV         12.5
//! ```
//!
//! The header is MOOS-IvP's pLogger's (`CMOOSLogger::DoLogBanner`): `FILE OPENED ON` is the
//! wall-clock date in `ctime`'s layout (local time), and `LOGSTART` the logger's start in MOOS
//! time with 16 significant digits, right-aligned in 20 columns. A line is pLogger's too: time
//! since `LOGSTART` (s, 5 decimals, 15 columns), key (20 columns), source (`src:src_aux` when the
//! message carried a source aux, as pLogger's `LogAuxSrc` writes it, 15 columns), value (the
//! rest of the line, followed by pLogger's one space). Reading also takes the older
//! `%% LOGFILE:` header and lines without the trailing space. The text loses types, so reading infers them as the MOOS-IvP alog tools do
//! (`ALogEntry` via MBUtils' `isNumber`): a value that is a number — an optional sign, digits
//! with at most one decimal point, surrounding blanks allowed, no exponent — becomes a double,
//! anything else a string. So a string `"12"` comes back as the double 12, and a non-finite
//! double (written `NaN`, `inf`, `-inf`) comes back as a string. Binary data is written as
//! `BINARY:<base64>` and comes back as that string. A newline or carriage return inside a
//! string is written as a space (a line is a message).

use std::fmt::Write as _;

use bytes::Bytes;
use moos_lite::wire::{DataType, Message, MsgType};

use base64::Engine;

/// The header of an alog file.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub logfile: String,
    pub opened_on: String,
    /// Unix time the file's line times count from, as written.
    pub logstart_text: String,
    pub logstart: f64,
}

/// One line.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Seconds since LOGSTART, as written.
    pub time_text: String,
    pub rel_time: f64,
    pub key: String,
    pub src: String,
    pub src_aux: String,
    pub value: AlogValue,
}

#[derive(Debug, Clone, PartialEq)]
pub enum AlogValue {
    Double(f64),
    String(String),
}

#[derive(Debug, thiserror::Error)]
pub enum AlogError {
    #[error("line {line}: {what}")]
    Line { line: usize, what: String },
    #[error("no `%% LOGSTART` line in the header")]
    NoLogstart,
}

/// MBUtils' `isNumber` (blanks allowed): sign, digits, at most one point, no exponent.
pub fn is_number(s: &str) -> bool {
    let t = s.trim_matches(|c| c == ' ' || c == '\t');
    let t = t.strip_prefix(['+', '-']).unwrap_or(t);
    let mut digits = 0;
    let mut points = 0;
    for c in t.chars() {
        match c {
            '0'..='9' => digits += 1,
            '.' => points += 1,
            _ => return false,
        }
    }
    digits > 0 && points <= 1
}

/// The value of a line, typed as the MOOS-IvP alog tools type it.
pub fn infer(value: &str) -> AlogValue {
    if is_number(value) {
        match value.trim().parse::<f64>() {
            Ok(v) => AlogValue::Double(v),
            Err(_) => AlogValue::String(value.to_string()),
        }
    } else {
        AlogValue::String(value.to_string())
    }
}

/// Parses a whole alog text.
pub fn parse(text: &str) -> Result<(Header, Vec<Entry>), AlogError> {
    let mut h = Header {
        logfile: String::new(),
        opened_on: String::new(),
        logstart_text: String::new(),
        logstart: f64::NAN,
    };
    let mut entries = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if let Some(rest) = line.strip_prefix("%%") {
            let rest = rest.trim_start();
            if let Some(v) = rest
                .strip_prefix("LOG FILE:")
                .or_else(|| rest.strip_prefix("LOGFILE:"))
            {
                h.logfile = v.trim().to_string();
            } else if let Some(v) = rest.strip_prefix("FILE OPENED ON") {
                h.opened_on = v.trim().to_string();
            } else if let Some(v) = rest.strip_prefix("LOGSTART") {
                h.logstart_text = v.trim().to_string();
                h.logstart = h.logstart_text.parse().map_err(|_| AlogError::Line {
                    line: i + 1,
                    what: format!("bad LOGSTART `{}`", h.logstart_text),
                })?;
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let mut rest = line.trim_start();
        let mut field = || {
            let end = rest.find([' ', '\t']).unwrap_or(rest.len());
            let f = &rest[..end];
            rest = rest[end..].trim_start_matches([' ', '\t']);
            f
        };
        let time_text = field().to_string();
        let key = field().to_string();
        let src_field = field().to_string();
        // pLogger ends every value with one space
        let value = rest.strip_suffix(' ').unwrap_or(rest).to_string();
        let rel_time: f64 = time_text.parse().map_err(|_| AlogError::Line {
            line: i + 1,
            what: format!("bad time `{time_text}`"),
        })?;
        if key.is_empty() || src_field.is_empty() {
            return Err(AlogError::Line {
                line: i + 1,
                what: "fewer than three fields (time, key, source)".into(),
            });
        }
        let (src, src_aux) = match src_field.split_once(':') {
            Some((s, a)) => (s.to_string(), a.to_string()),
            None => (src_field, String::new()),
        };
        entries.push(Entry {
            time_text,
            rel_time,
            key,
            src,
            src_aux,
            value: infer(&value),
        });
    }
    if h.logstart.is_nan() {
        return Err(AlogError::NoLogstart);
    }
    Ok((h, entries))
}

impl Entry {
    /// The message this line stands for (time = LOGSTART + the line's time).
    pub fn to_message(&self, h: &Header, community: &str) -> Message {
        let mut m = Message::new(MsgType::NOTIFY, Bytes::from(self.key.clone()));
        match &self.value {
            AlogValue::Double(v) => {
                m.data_type = DataType::DOUBLE;
                m.dval = *v;
            }
            AlogValue::String(s) => {
                m.data_type = DataType::STRING;
                m.sval = Bytes::from(s.clone());
            }
        }
        m.time = h.logstart + self.rel_time;
        m.src = Bytes::from(self.src.clone());
        m.src_aux = Bytes::from(self.src_aux.clone());
        m.community = Bytes::from(community.to_string());
        m
    }
}

/// pLogger's rule above and below the header.
pub const BANNER_RULE: &str = "%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%";

/// Writes the header, as pLogger does.
pub fn write_header(out: &mut String, h: &Header) {
    let _ = writeln!(out, "{BANNER_RULE}");
    let _ = writeln!(out, "%% LOG FILE:       {}", h.logfile);
    let _ = writeln!(out, "%% FILE OPENED ON  {}", h.opened_on);
    let _ = writeln!(out, "%% LOGSTART        {:>20}", h.logstart_text);
    let _ = writeln!(out, "{BANNER_RULE}");
}

/// pLogger's text of a LOGSTART time (`setprecision(16)`, C++'s default notation).
pub fn logstart_text(t: f64) -> String {
    moos_lite::db::format::fmt_g_precision(t, 16)
}

fn clean(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

/// The text of a value in a line.
pub fn value_text(m: &Message) -> String {
    match m.data_type {
        DataType::DOUBLE => {
            let v = m.dval;
            if v.is_nan() {
                "NaN".into()
            } else if v.is_infinite() {
                if v > 0.0 { "inf".into() } else { "-inf".into() }
            } else {
                // Rust's shortest round-trip text, never with an exponent.
                format!("{v}")
            }
        }
        DataType::BINARY => format!(
            "BINARY:{}",
            base64::engine::general_purpose::STANDARD.encode(&m.sval)
        ),
        _ => clean(&String::from_utf8_lossy(&m.sval)),
    }
}

/// Writes one line for a message, its time counted from `logstart`.
pub fn write_line(out: &mut String, m: &Message, logstart: f64) {
    let src = if m.src_aux.is_empty() {
        String::from_utf8_lossy(&m.src).into_owned()
    } else {
        format!(
            "{}:{}",
            String::from_utf8_lossy(&m.src),
            String::from_utf8_lossy(&m.src_aux)
        )
    };
    let _ = writeln!(
        out,
        "{:<15.5} {:<20} {:<15} {} ",
        m.time - logstart,
        clean(&m.key_str()),
        clean(&src),
        value_text(m)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_as_moos_ivp_sees_them() {
        for s in ["12", "-3.5", "+0.25", " 7 ", ".5", "5."] {
            assert!(is_number(s), "{s}");
        }
        for s in [
            "", "-", ".", "1e5", "nan", "inf", "1.2.3", "x=1", "12 m", "0x10",
        ] {
            assert!(!is_number(s), "{s}");
        }
        assert_eq!(infer("12"), AlogValue::Double(12.0));
        assert_eq!(infer("x=1,y=2"), AlogValue::String("x=1,y=2".into()));
    }

    #[test]
    fn a_plogger_file_parses() {
        let text = "%% LOGFILE:       /tmp/a.alog\n%% FILE OPENED ON Sun Dec 13 12:00:00 2026\n%% LOGSTART           1765627200.5\n%%%%%%%%\n0.125      NAV_X                uSimAUV              12.5\n1.000 DCF_STATUS pGuideDCF:aux state=running, wpt=1\n";
        let (h, e) = parse(text).unwrap();
        assert_eq!(h.logstart, 1765627200.5);
        assert_eq!(h.opened_on, "Sun Dec 13 12:00:00 2026");
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].value, AlogValue::Double(12.5));
        assert_eq!(e[1].src_aux, "aux");
        assert_eq!(e[1].value, AlogValue::String("state=running, wpt=1".into()));
        let m = e[0].to_message(&h, "auv1");
        assert_eq!(m.time, 1765627200.625);
        let mut out = String::new();
        write_header(&mut out, &h);
        for x in &e {
            write_line(&mut out, &x.to_message(&h, ""), h.logstart);
        }
        let (h2, e2) = parse(&out).unwrap();
        assert_eq!(h2, h);
        assert_eq!(
            e2.iter().map(|x| &x.value).collect::<Vec<_>>(),
            e.iter().map(|x| &x.value).collect::<Vec<_>>()
        );
    }

    /// A header and two lines laid out as MOOS-IvP's pLogger writes them (`DoLogBanner`,
    /// `DoAsyncLog`: `setw(20) << setprecision(16)` for LOGSTART; `setw(15)`, fixed, 5 decimals
    /// for the time; key in 20 columns, source in 15; one space after the value).
    const PLOGGER: &str = "\
%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
%% LOG FILE:       ./LOG_ALPHA_16_12_2026_____15_02_54/LOG_ALPHA_16_12_2026_____15_02_54.alog
%% FILE OPENED ON  Wed Dec 16 15:02:54 2026
%% LOGSTART           1765897374.123456
%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
0.25000         NAV_X                uSimAUV         12.5 
12.00125        DCF_STATUS           pGuideDCF:aux   state=running, wpt=1 
";

    #[test]
    fn the_header_and_lines_are_ploggers_byte_for_byte() {
        let (h, e) = parse(PLOGGER).unwrap();
        assert_eq!(h.logstart, 1765897374.123456);
        assert_eq!(h.opened_on, "Wed Dec 16 15:02:54 2026");
        assert_eq!(e[1].value, AlogValue::String("state=running, wpt=1".into()));
        let mut out = String::new();
        write_header(&mut out, &h);
        for x in &e {
            write_line(&mut out, &x.to_message(&h, ""), h.logstart);
        }
        assert_eq!(out, PLOGGER);
        assert_eq!(logstart_text(1765897374.123456), "1765897374.123456");
    }
}
