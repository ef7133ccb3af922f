//! Reading and writing the fields of a sentence body: plain decimal numbers, whole numbers,
//! 0/1 flags and text, with the precisions each sentence chooses.
//!
//! Numbers are read only in plain decimal form (`-3.89`, `20`, `.5`): no exponent, no `inf` or
//! `nan`, no magnitude above [`MAX_MAGNITUDE`]. They are written in fixed point from an integer
//! count of the last decimal place, so `-0.0` never appears and every written number reads
//! back within half its last place.

use std::fmt::Write as _;

use crate::error::{FormatError, SentenceError};
use crate::frame;

/// The largest magnitude of any number on the link, in the field's own wire unit (feet,
/// knots, degrees, seconds). Nothing the vehicle reports comes near it; a number beyond it is
/// [`SentenceError::BadValue`] when read and [`FormatError::OutOfRange`] when written.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// Plain decimal: optional sign, digits with at most one point, at least one digit.
fn is_decimal(text: &str) -> bool {
    let digits = text.strip_prefix(['-', '+']).unwrap_or(text);
    let mut seen_digit = false;
    let mut seen_point = false;
    for b in digits.bytes() {
        match b {
            b'0'..=b'9' => seen_digit = true,
            b'.' if !seen_point => seen_point = true,
            _ => return false,
        }
    }
    seen_digit
}

/// Printable ASCII without the separators `,`, `*`, `$`: what a text field may hold.
pub(crate) fn is_field_text(text: &str) -> bool {
    text.bytes().all(|b| frame::is_body_byte(b) && b != b',')
}

/// The comma-separated fields of one sentence body, after its talker.
pub(crate) struct Fields<'a> {
    sentence: &'static str,
    iter: std::str::Split<'a, char>,
}

impl<'a> Fields<'a> {
    /// `rest` is the body after the talker's comma.
    pub(crate) fn new(sentence: &'static str, rest: Option<&'a str>) -> Self {
        // a body without fields splits as none at all
        let mut iter = rest.unwrap_or("").split(',');
        if rest.is_none() {
            iter.next();
        }
        Fields { sentence, iter }
    }

    pub(crate) fn missing(&self, field: &'static str) -> SentenceError {
        SentenceError::MissingField {
            sentence: self.sentence,
            field,
        }
    }

    pub(crate) fn bad_value(&self, field: &'static str, text: &str) -> SentenceError {
        SentenceError::BadValue {
            sentence: self.sentence,
            field,
            text: text.to_owned(),
        }
    }

    fn not_a_number(&self, field: &'static str, text: &str) -> SentenceError {
        SentenceError::NotANumber {
            sentence: self.sentence,
            field,
            text: text.to_owned(),
        }
    }

    /// The next field, which must be present (it may be empty).
    pub(crate) fn raw(&mut self, field: &'static str) -> Result<&'a str, SentenceError> {
        self.iter.next().ok_or_else(|| self.missing(field))
    }

    /// The next field if there is one: for trailing fields that older senders omit.
    pub(crate) fn raw_if_present(&mut self) -> Option<&'a str> {
        self.iter.next()
    }

    /// The next field, present and not empty.
    pub(crate) fn required(&mut self, field: &'static str) -> Result<&'a str, SentenceError> {
        match self.raw(field)? {
            "" => Err(self.missing(field)),
            text => Ok(text),
        }
    }

    pub(crate) fn text(&mut self, field: &'static str) -> Result<String, SentenceError> {
        self.raw(field).map(str::to_owned)
    }

    pub(crate) fn number_of(&self, field: &'static str, text: &str) -> Result<f64, SentenceError> {
        if !is_decimal(text) {
            return Err(self.not_a_number(field, text));
        }
        match text.parse::<f64>() {
            Ok(v) if v.abs() <= MAX_MAGNITUDE => Ok(v),
            Ok(_) => Err(self.bad_value(field, text)),
            Err(_) => Err(self.not_a_number(field, text)),
        }
    }

    pub(crate) fn number(&mut self, field: &'static str) -> Result<f64, SentenceError> {
        let text = self.required(field)?;
        self.number_of(field, text)
    }

    /// A number that may be empty.
    pub(crate) fn opt_number(&mut self, field: &'static str) -> Result<Option<f64>, SentenceError> {
        match self.raw(field)? {
            "" => Ok(None),
            text => self.number_of(field, text).map(Some),
        }
    }

    pub(crate) fn whole_of(&self, field: &'static str, text: &str) -> Result<u32, SentenceError> {
        let digits = text.strip_prefix('+').unwrap_or(text);
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(self.not_a_number(field, text));
        }
        digits.parse().map_err(|_| self.bad_value(field, text))
    }

    pub(crate) fn whole(&mut self, field: &'static str) -> Result<u32, SentenceError> {
        let text = self.required(field)?;
        self.whole_of(field, text)
    }

    /// A whole number with an optional sign.
    pub(crate) fn signed_of(&self, field: &'static str, text: &str) -> Result<i32, SentenceError> {
        let (negative, digits) = match text.strip_prefix('-') {
            Some(digits) => (true, digits),
            None => (false, text.strip_prefix('+').unwrap_or(text)),
        };
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(self.not_a_number(field, text));
        }
        let magnitude: i64 = digits.parse().map_err(|_| self.bad_value(field, text))?;
        i32::try_from(if negative { -magnitude } else { magnitude })
            .map_err(|_| self.bad_value(field, text))
    }

    fn flag_of(&self, field: &'static str, text: &str) -> Result<bool, SentenceError> {
        match text {
            "0" => Ok(false),
            "1" => Ok(true),
            _ => Err(self.bad_value(field, text)),
        }
    }

    /// `0` or `1`.
    pub(crate) fn flag(&mut self, field: &'static str) -> Result<bool, SentenceError> {
        let text = self.required(field)?;
        self.flag_of(field, text)
    }

    pub(crate) fn opt_flag(&mut self, field: &'static str) -> Result<Option<bool>, SentenceError> {
        match self.raw(field)? {
            "" => Ok(None),
            text => self.flag_of(field, text).map(Some),
        }
    }
}

/// `value` times `10^decimals`, rounded half away from zero, as an integer.
fn scaled(field: &'static str, value: f64, decimals: u32) -> Result<i64, FormatError> {
    if !value.is_finite() {
        return Err(FormatError::NotFinite { field, value });
    }
    let scale = 10f64.powi(decimals as i32);
    let n = (value * scale).round();
    if n.abs() > MAX_MAGNITUDE * scale {
        return Err(FormatError::OutOfRange { field, value });
    }
    Ok(n as i64)
}

/// Writes `n / 10^decimals` in fixed point (`n` = -5, 2 decimals: `-0.05`).
pub(crate) fn push_scaled(out: &mut String, n: i64, decimals: u32) {
    if n < 0 {
        out.push('-');
    }
    let a = n.unsigned_abs();
    let p = 10u64.pow(decimals);
    let _ = write!(out, "{}", a / p);
    if decimals > 0 {
        let _ = write!(out, ".{:0w$}", a % p, w = decimals as usize);
    }
}

/// `value` with exactly `decimals` decimals.
pub(crate) fn push_fixed(
    out: &mut String,
    field: &'static str,
    value: f64,
    decimals: u32,
) -> Result<(), FormatError> {
    let n = scaled(field, value, decimals)?;
    push_scaled(out, n, decimals);
    Ok(())
}

/// `value` rounded to `max_decimals`, without trailing zeros (`5`, `12.5`): for fields whose
/// unit and precision the sources do not give, so what the front seat sends reads back as it
/// came.
pub(crate) fn push_trimmed(
    out: &mut String,
    field: &'static str,
    value: f64,
    max_decimals: u32,
) -> Result<(), FormatError> {
    let mut n = scaled(field, value, max_decimals)?;
    let mut decimals = max_decimals;
    while decimals > 0 && n % 10 == 0 {
        n /= 10;
        decimals -= 1;
    }
    push_scaled(out, n, decimals);
    Ok(())
}

/// An angle in degrees with `decimals` decimals, rounded first and then wrapped to
/// `[0, 360)`: 359.96 is written `0.0`, never `360.0`; -90 is `270.0`.
pub(crate) fn push_angle(
    out: &mut String,
    field: &'static str,
    degrees: f64,
    decimals: u32,
) -> Result<(), FormatError> {
    if !degrees.is_finite() {
        return Err(FormatError::NotFinite {
            field,
            value: degrees,
        });
    }
    let scale = 10f64.powi(decimals as i32);
    let n = (degrees * scale).round().rem_euclid(360.0 * scale);
    if !n.is_finite() {
        return Err(FormatError::OutOfRange {
            field,
            value: degrees,
        });
    }
    push_scaled(out, n as i64, decimals);
    Ok(())
}

/// Writes a sentence: `$`, the talker, then comma-separated fields; [`Writer::finish`] adds
/// the checksum and line end.
pub(crate) struct Writer {
    pub(crate) out: String,
}

impl Writer {
    pub(crate) fn new(talker: &str) -> Self {
        let mut out = String::with_capacity(128);
        out.push('$');
        out.push_str(talker);
        Writer { out }
    }

    pub(crate) fn empty(&mut self) {
        self.out.push(',');
    }

    pub(crate) fn fixed(
        &mut self,
        field: &'static str,
        value: f64,
        decimals: u32,
    ) -> Result<(), FormatError> {
        self.out.push(',');
        push_fixed(&mut self.out, field, value, decimals)
    }

    pub(crate) fn opt_fixed(
        &mut self,
        field: &'static str,
        value: Option<f64>,
        decimals: u32,
    ) -> Result<(), FormatError> {
        match value {
            Some(v) => self.fixed(field, v, decimals),
            None => {
                self.empty();
                Ok(())
            }
        }
    }

    pub(crate) fn opt_trimmed(
        &mut self,
        field: &'static str,
        value: Option<f64>,
        max_decimals: u32,
    ) -> Result<(), FormatError> {
        self.out.push(',');
        match value {
            Some(v) => push_trimmed(&mut self.out, field, v, max_decimals),
            None => Ok(()),
        }
    }

    pub(crate) fn angle(
        &mut self,
        field: &'static str,
        degrees: f64,
        decimals: u32,
    ) -> Result<(), FormatError> {
        self.out.push(',');
        push_angle(&mut self.out, field, degrees, decimals)
    }

    pub(crate) fn whole(&mut self, value: u32) {
        let _ = write!(self.out, ",{value}");
    }

    pub(crate) fn opt_signed(&mut self, value: Option<i32>) {
        match value {
            Some(v) => {
                let _ = write!(self.out, ",{v}");
            }
            None => self.empty(),
        }
    }

    pub(crate) fn flag(&mut self, value: bool) {
        self.out.push_str(if value { ",1" } else { ",0" });
    }

    pub(crate) fn opt_flag(&mut self, value: Option<bool>) {
        match value {
            Some(v) => self.flag(v),
            None => self.empty(),
        }
    }

    pub(crate) fn text(&mut self, field: &'static str, text: &str) -> Result<(), FormatError> {
        if !is_field_text(text) {
            return Err(FormatError::BadText {
                field,
                text: text.to_owned(),
            });
        }
        self.out.push(',');
        self.out.push_str(text);
        Ok(())
    }

    pub(crate) fn finish(self) -> Result<String, FormatError> {
        frame::finish(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: f64, d: u32) -> String {
        let mut s = String::new();
        push_fixed(&mut s, "x", v, d).unwrap();
        s
    }

    fn angle(v: f64, d: u32) -> String {
        let mut s = String::new();
        push_angle(&mut s, "x", v, d).unwrap();
        s
    }

    fn trimmed(v: f64, d: u32) -> String {
        let mut s = String::new();
        push_trimmed(&mut s, "x", v, d).unwrap();
        s
    }

    #[test]
    fn fixed_point_never_writes_negative_zero() {
        assert_eq!(fixed(-0.0, 1), "0.0");
        assert_eq!(fixed(-0.04, 1), "0.0");
        assert_eq!(fixed(-0.05, 1), "-0.1");
        assert_eq!(fixed(-3.89, 2), "-3.89");
        assert_eq!(fixed(12.0, 0), "12");
        assert_eq!(fixed(0.05, 2), "0.05");
        assert_eq!(fixed(1e9, 1), "1000000000.0");
    }

    #[test]
    fn angles_are_rounded_then_wrapped() {
        assert_eq!(angle(359.96, 1), "0.0");
        assert_eq!(angle(359.94, 1), "359.9");
        assert_eq!(angle(360.0, 1), "0.0");
        assert_eq!(angle(-0.04, 1), "0.0");
        assert_eq!(angle(-0.06, 1), "359.9");
        assert_eq!(angle(-90.0, 1), "270.0");
        assert_eq!(angle(725.25, 1), "5.3");
        assert!(angle(1e300, 1).parse::<f64>().unwrap() < 360.0);
    }

    #[test]
    fn trimmed_numbers_keep_only_the_digits_they_need() {
        assert_eq!(trimmed(5.0, 3), "5");
        assert_eq!(trimmed(12.5, 3), "12.5");
        assert_eq!(trimmed(-0.0001, 3), "0");
        assert_eq!(trimmed(0.1234, 3), "0.123");
    }

    #[test]
    fn numbers_that_cannot_be_written() {
        let mut s = String::new();
        assert!(matches!(
            push_fixed(&mut s, "x", f64::NAN, 1),
            Err(FormatError::NotFinite { .. })
        ));
        assert!(matches!(
            push_angle(&mut s, "x", f64::INFINITY, 1),
            Err(FormatError::NotFinite { .. })
        ));
        assert!(matches!(
            push_fixed(&mut s, "x", 1.1e9, 1),
            Err(FormatError::OutOfRange { .. })
        ));
        assert!(matches!(
            push_angle(&mut s, "x", f64::MAX, 1),
            Err(FormatError::OutOfRange { .. })
        ));
    }

    #[test]
    fn only_plain_decimals_are_numbers() {
        for ok in ["0", "-3.89", "+2", ".5", "5.", "007"] {
            assert!(is_decimal(ok), "{ok}");
        }
        for bad in [
            "", "-", ".", "1e5", "inf", "NaN", "1.2.3", "--1", " 1", "0x10", "1,5",
        ] {
            assert!(!is_decimal(bad), "{bad}");
        }
    }

    #[test]
    fn fields_are_counted_and_typed() {
        let mut f = Fields::new("OMS", Some("12.5,,x,7"));
        assert_eq!(f.number("a"), Ok(12.5));
        assert_eq!(f.opt_number("b"), Ok(None));
        assert_eq!(
            f.number("c"),
            Err(SentenceError::NotANumber {
                sentence: "OMS",
                field: "c",
                text: "x".into()
            })
        );
        assert_eq!(f.whole("d"), Ok(7));
        assert_eq!(
            f.raw("e"),
            Err(SentenceError::MissingField {
                sentence: "OMS",
                field: "e"
            })
        );
        let mut none = Fields::new("OMSTOP", None);
        assert!(none.raw("flag").is_err());
        let mut big = Fields::new("OMS", Some("1000000000.5,-5,2"));
        assert!(matches!(
            big.number("a"),
            Err(SentenceError::BadValue { .. })
        ));
        assert!(matches!(
            big.whole("b"),
            Err(SentenceError::NotANumber { .. })
        ));
        assert!(matches!(big.flag("c"), Err(SentenceError::BadValue { .. })));
    }
}
