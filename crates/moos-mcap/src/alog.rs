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
//! `BINARY:<base64>` and comes back as that string.
//!
//! A value may span lines: pLogger writes a string as it is, so a newline in it (the MOOSDB's
//! `DB_VARSUMMARY` holds one per variable) starts a line of its own. Reading takes a line whose
//! first field does not begin with a digit as the continuation of the value above, as the
//! MOOS-IvP alog tools recognise it (`getNextRawALogEntry`, which then drops it; here it is
//! kept). Writing keeps a newline where the next line reads back as a continuation, and writes a
//! space instead where it would not (the next line would begin with a digit or `%%`). A carriage
//! return is written as a space.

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

/// What separates a line's fields: a carriage return inside a line is blank too (one at its end
/// is the line's end), so that a key never holds one, which would be written as a space.
const BLANKS: [char; 3] = [' ', '\t', '\r'];

/// Whether a line (not a header line) begins an entry: its first field begins with a digit, the
/// MOOS-IvP alog tools' test. Any other line continues the value of the entry above.
fn begins_entry(line: &str) -> bool {
    line.trim_start_matches(BLANKS)
        .starts_with(|c: char| c.is_ascii_digit())
}

/// An entry whose value may still go on in the lines below.
struct Open {
    entry: Entry,
    value: String,
}

impl Open {
    fn close(mut self) -> Entry {
        // Lines left empty at the end are blank lines of the file, not of the value; the value
        // then ends with pLogger's one space.
        while self.value.ends_with('\n') {
            self.value.pop();
        }
        let v = self.value.strip_suffix(' ').unwrap_or(&self.value);
        self.entry.value = infer(v);
        self.entry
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
    let mut open: Option<Open> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if let Some(rest) = line.strip_prefix("%%") {
            entries.extend(open.take().map(Open::close));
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
                h.logstart = h
                    .logstart_text
                    .parse::<f64>()
                    .ok()
                    .filter(|t| t.is_finite())
                    .ok_or_else(|| AlogError::Line {
                        line: i + 1,
                        what: format!("bad LOGSTART `{}`", h.logstart_text),
                    })?;
            }
            continue;
        }
        if !begins_entry(line) {
            match &mut open {
                Some(o) => {
                    o.value.push('\n');
                    o.value.push_str(line);
                }
                None if line.trim().is_empty() => {}
                None => {
                    return Err(AlogError::Line {
                        line: i + 1,
                        what: format!(
                            "`{}` is neither a header line (`%%`) nor an entry (time, key, source, value)",
                            line.trim()
                        ),
                    });
                }
            }
            continue;
        }
        entries.extend(open.take().map(Open::close));
        let mut rest = line.trim_start_matches(BLANKS);
        let mut field = || {
            let end = rest.find(BLANKS).unwrap_or(rest.len());
            let f = &rest[..end];
            rest = rest[end..].trim_start_matches(BLANKS);
            f
        };
        let time_text = field().to_string();
        let key = field().to_string();
        let src_field = field().to_string();
        let rel_time = time_text
            .parse::<f64>()
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| AlogError::Line {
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
            None => (src_field.clone(), String::new()),
        };
        if src.is_empty() {
            // `:aux` names no source: written back, the line would have no source field
            return Err(AlogError::Line {
                line: i + 1,
                what: format!("the source `{src_field}` is empty before its `:`"),
            });
        }
        open = Some(Open {
            entry: Entry {
                time_text,
                rel_time,
                key,
                src,
                src_aux,
                value: AlogValue::String(String::new()),
            },
            value: rest.to_string(),
        });
    }
    entries.extend(open.take().map(Open::close));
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

/// A string value as a line holds it: a newline is kept where the line after it reads back as
/// the value's continuation, and written as a space where the first text after it (past blanks
/// and newlines) is a digit, or the line after it would begin with `%%`.
fn multiline(s: &str) -> String {
    let s = s.replace('\r', " ");
    let mut out = String::with_capacity(s.len());
    for (i, c) in s.char_indices() {
        if c != '\n' {
            out.push(c);
            continue;
        }
        let after = &s[i + 1..];
        let next = after.trim_start_matches([' ', '\t', '\n']).chars().next();
        let continues = !after.starts_with("%%") && !next.is_some_and(|c| c.is_ascii_digit());
        out.push(if continues { '\n' } else { ' ' });
    }
    out
}

/// The text of a value on one line (newlines as spaces), as `moos-mcap cat` shows it.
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
        match m.data_type {
            DataType::STRING => multiline(&String::from_utf8_lossy(&m.sval)),
            _ => value_text(m),
        }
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

    /// The head of a log written by MOOS-IvP's bundled pLogger (`WildCardLogging = true`) on
    /// the C++ MOOSDB: `DB_VARSUMMARY` is one line per variable, so its value spans lines, the
    /// first of them on the entry's own line, and pLogger's one space ends the last.
    const PLOGGER_VARSUMMARY: &str = include_str!("../tests/data/plogger_varsummary.alog");

    #[test]
    fn a_value_over_several_lines_is_one_entry_and_comes_back_byte_for_byte() {
        let (h, e) = parse(PLOGGER_VARSUMMARY).unwrap();
        let keys: Vec<&str> = e.iter().map(|e| e.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "DB_EVENT",
                "DB_TIME",
                "DB_UPTIME",
                "DB_CLIENTS",
                "DB_VARSUMMARY",
                "DB_QOS",
                "DB_RWSUMMARY",
                "LOGGER_DIRECTORY"
            ]
        );
        let AlogValue::String(summary) = &e[4].value else {
            panic!("{:?}", e[4].value)
        };
        assert_eq!(summary.lines().count(), 8, "{summary}");
        assert!(summary.starts_with("DB_CLIENTS           "), "{summary}");
        assert!(
            summary.ends_with("(write pending)      0.0 Hz ~  \n"),
            "{summary:?}"
        );
        assert_eq!(e[5].rel_time, 0.11722);
        let mut out = String::new();
        write_header(&mut out, &h);
        for x in &e {
            write_line(&mut out, &x.to_message(&h, ""), h.logstart);
        }
        // pLogger pads a double's text; the shortest text that reads back is written instead
        assert_eq!(
            out,
            PLOGGER_VARSUMMARY.replace("10.16152     ", "10.16152 ")
        );
    }

    #[test]
    fn a_line_that_is_neither_header_nor_entry_before_any_entry_is_named() {
        let err = parse("%% LOGSTART 1\n1e999 NAV_X uSimAUV 3\n").unwrap_err();
        assert_eq!(err.to_string(), "line 2: bad time `1e999`");
        let err = parse("%% LOGSTART 1\n0.5 A :aux x\n").unwrap_err();
        assert_eq!(
            err.to_string(),
            "line 2: the source `:aux` is empty before its `:`"
        );
        let err = parse("%% LOGSTART inf\n").unwrap_err();
        assert_eq!(err.to_string(), "line 1: bad LOGSTART `inf`");
        let err = parse("%% LOGSTART 1\nNAV_X uSimAUV 3\n").unwrap_err();
        assert_eq!(
            err.to_string(),
            "line 2: `NAV_X uSimAUV 3` is neither a header line (`%%`) nor an entry (time, key, source, value)"
        );
        // blank lines between entries belong to no value
        let (_, e) = parse("%% LOGSTART 1\n\n0.5 A s 12 \n\n\n1.0 B s x \n\n").unwrap();
        assert_eq!(e[0].value, AlogValue::Double(12.0));
        assert_eq!(e[1].value, AlogValue::String("x".into()));
    }

    /// A carriage return inside a line separates fields like a blank (it would be written back
    /// as a space), so a key or source never holds one (found by fuzzing).
    #[test]
    fn a_carriage_return_inside_a_line_is_blank() {
        let (_, e) = parse("%% LOGSTART 1\n0.5 \r\rKEY\rsrc \r x\r\n").unwrap();
        assert_eq!((e[0].key.as_str(), e[0].src.as_str()), ("KEY", "src"));
        assert_eq!(
            e[0].value,
            AlogValue::String("x".into()),
            "a CRLF line end is a line end"
        );
    }

    proptest::proptest! {
        /// Any text, pLogger's lines and damage alike, reads or is refused with a line number:
        /// never a panic.
        #[test]
        fn any_text_reads_or_is_refused(body in "(([0-9. ]{0,8}|%%|[A-Z_ ]{0,6})[ -~\t\u{e9}\u{4e2d}]{0,30}\r?\n){0,12}") {
            let text = format!("%% LOGSTART 5\n{body}");
            match parse(&text) {
                Ok((h, e)) => {
                    proptest::prop_assert_eq!(h.logstart, 5.0);
                    for x in &e {
                        proptest::prop_assert!(x.rel_time.is_finite(), "{}", x.time_text);
                    }
                }
                Err(AlogError::Line { line, .. }) => proptest::prop_assert!((1..=13).contains(&line)),
                Err(e) => proptest::prop_assert!(false, "{e}"),
            }
        }

        /// Any string value reads back as written, but for what the format cannot hold: a
        /// carriage return, a newline before a line that would read as an entry or a header
        /// (both become spaces), and the value's leading blanks.
        #[test]
        fn a_string_value_reads_back(v in "[ a-z0-9%\n\r\t.:=,-]{0,40}") {
            let mut m = Message::new(MsgType::NOTIFY, Bytes::from_static(b"KEY"));
            m.data_type = DataType::STRING;
            m.sval = Bytes::from(v.clone());
            m.src = Bytes::from_static(b"src");
            m.time = 10.5;
            let mut text = String::from("%% LOGSTART 10\n");
            write_line(&mut text, &m, 10.0);
            write_line(&mut text, &m, 10.0);
            let (_, e) = parse(&text).unwrap();
            let kept = multiline(&v);
            let expected = infer(kept.trim_start_matches([' ', '\t']));
            proptest::prop_assert_eq!(e.len(), 2, "{:?}", text);
            proptest::prop_assert_eq!(&e[0].value, &expected, "{:?}", text);
            proptest::prop_assert_eq!(&e[1].value, &expected, "{:?}", text);
        }
    }
}
