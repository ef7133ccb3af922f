//! The string and angle helpers MOOS-IvP's geometry readers are built on (its MBUtils,
//! AngleUtils and GeomUtils), with their quirks: the edge cases of the readers follow from them.
//!
//! Every function here is total: no input makes one panic or loop for long.

use std::f64::consts::PI;

/// MOOS's `stripBlankEnds`: blanks and tabs off the front; blanks, tabs, CR, LF and NUL off the
/// back.
pub(crate) fn strip(s: &str) -> &str {
    s.trim_start_matches([' ', '\t'])
        .trim_end_matches([' ', '\t', '\r', '\n', '\0'])
}

/// MOOS's `biteString`: the text before the first `sep`, and the rest after it (the whole text
/// and nothing when there is no `sep`).
pub(crate) fn bite(s: &str, sep: char) -> (&str, &str) {
    s.split_once(sep).unwrap_or((s, ""))
}

/// MOOS's `biteStringX`: [`bite`], both parts stripped.
pub(crate) fn bite_x(s: &str, sep: char) -> (&str, &str) {
    let (front, back) = bite(s, sep);
    (strip(front), strip(back))
}

/// MOOS's `parseString`: split on every `sep`, an empty field between two separators kept, no
/// empty field after a trailing separator, fields not trimmed.
pub(crate) fn parse_string(s: &str, sep: char) -> Vec<&str> {
    let mut out: Vec<&str> = s.split(sep).collect();
    if s.is_empty() || s.ends_with(sep) {
        out.pop();
    }
    out
}

/// MOOS's `parseStringQ`: [`parse_string`], but a separator inside `"..."` or inside `{...}`
/// (nesting counted) does not split.
pub(crate) fn parse_string_q(s: &str, sep: char) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut in_quotes, mut braces) = (false, 0usize);
    let mut start = 0;
    for (i, c) in s.char_indices() {
        if c == sep && !in_quotes && braces == 0 {
            out.push(&s[start..i]);
            start = i + c.len_utf8();
            continue;
        }
        match c {
            '"' => in_quotes = !in_quotes,
            '{' => braces += 1,
            '}' => braces = braces.saturating_sub(1),
            _ => {}
        }
    }
    if start < s.len() {
        out.push(&s[start..]);
    }
    out
}

/// MOOS's `removeWhite`: every blank and tab removed.
pub(crate) fn remove_white(s: &str) -> String {
    s.chars().filter(|&c| c != ' ' && c != '\t').collect()
}

/// MOOS's `isNumber` (blanks allowed): after an optional `+`, digits, at most one `.`, and `-`
/// signs only before any digit or dot; at least one digit. `1e3`, `nan` and `inf` are not
/// numbers; `--5` is (and [`atof`] reads it as 0).
pub(crate) fn is_number(s: &str) -> bool {
    let s = strip(s);
    let s = match s.strip_prefix('+') {
        Some(rest) if !rest.is_empty() => rest,
        _ => s,
    };
    let (mut digits, mut dots) = (0, 0);
    for b in s.bytes() {
        match b {
            b'0'..=b'9' => digits += 1,
            b'.' => {
                dots += 1;
                if dots > 1 {
                    return false;
                }
            }
            b'-' if digits == 0 && dots == 0 => {}
            _ => return false,
        }
    }
    digits > 0
}

/// MOOS's `isBoolean`: `true` or `false`, any case.
pub(crate) fn is_boolean(s: &str) -> bool {
    s.eq_ignore_ascii_case("true") || s.eq_ignore_ascii_case("false")
}

/// C's `isspace` in the C locale.
fn is_c_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | 0x0b | 0x0c | b'\r')
}

/// C's `atof`: the longest numeric prefix after white space (decimal with an exponent,
/// hexadecimal, `inf`, `infinity`, `nan`), 0 when there is none.
pub(crate) fn atof(s: &str) -> f64 {
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() && is_c_space(b[i]) {
        i += 1;
    }
    let start = i;
    let negative = b.get(i) == Some(&b'-');
    if matches!(b.get(i), Some(b'+' | b'-')) {
        i += 1;
    }
    let sign = if negative { -1.0 } else { 1.0 };
    let rest = &s[i..];
    let lower = |n: usize| rest.get(..n).map(str::to_ascii_lowercase);
    if lower(3).as_deref() == Some("inf") {
        return sign * f64::INFINITY;
    }
    if lower(3).as_deref() == Some("nan") {
        return f64::NAN;
    }
    if lower(2).as_deref() == Some("0x") {
        if let Some(v) = hex_prefix(&rest[2..]) {
            return sign * v;
        }
        return 0.0;
    }
    let digits = |mut j: usize| {
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        j
    };
    let int_end = digits(i);
    let mut end = int_end;
    let mut any = int_end > i;
    if b.get(end) == Some(&b'.') {
        let frac_end = digits(end + 1);
        any |= frac_end > end + 1;
        end = frac_end;
    }
    if !any {
        return 0.0;
    }
    if matches!(b.get(end), Some(b'e' | b'E')) {
        let mut j = end + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let exp_end = digits(j);
        if exp_end > j {
            end = exp_end;
        }
    }
    s[start..end].parse().unwrap_or(0.0)
}

/// The value of a C hexadecimal float after its `0x` (`1A`, `1.8p3`), or `None` with no digit.
fn hex_prefix(s: &str) -> Option<f64> {
    let b = s.as_bytes();
    let (mut mantissa, mut exp, mut any, mut i) = (0f64, 0i64, false, 0);
    while i < b.len() && b[i].is_ascii_hexdigit() {
        mantissa = mantissa * 16.0 + f64::from((b[i] as char).to_digit(16)?);
        any = true;
        i += 1;
    }
    if b.get(i) == Some(&b'.') {
        i += 1;
        while i < b.len() && b[i].is_ascii_hexdigit() {
            mantissa = mantissa * 16.0 + f64::from((b[i] as char).to_digit(16)?);
            exp -= 4;
            any = true;
            i += 1;
        }
    }
    if !any {
        return None;
    }
    if matches!(b.get(i), Some(b'p' | b'P')) {
        let mut j = i + 1;
        let neg = b.get(j) == Some(&b'-');
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let (mut e, start) = (0i64, j);
        while j < b.len() && b[j].is_ascii_digit() {
            e = (e * 10 + i64::from(b[j] - b'0')).min(1 << 20);
            j += 1;
        }
        if j > start {
            exp += if neg { -e } else { e };
        }
    }
    let exp = exp.clamp(-1 << 20, 1 << 20) as i32;
    Some(mantissa * 2f64.powi(exp))
}

/// C's `atoi`: an optional sign and decimal digits after white space, 0 when there are none
/// (saturated at the ends of `i64`).
pub(crate) fn atoi(s: &str) -> i64 {
    let t = s.trim_start_matches(|c: char| c.is_ascii() && is_c_space(c as u8));
    let (negative, digits) = match t.as_bytes().first() {
        Some(b'-') => (true, &t[1..]),
        Some(b'+') => (false, &t[1..]),
        _ => (false, t),
    };
    let mut v: i64 = 0;
    for b in digits.bytes().take_while(u8::is_ascii_digit) {
        let d = i64::from(b - b'0');
        v = v
            .saturating_mul(10)
            .saturating_add(if negative { -d } else { d });
    }
    v
}

/// MOOS's `snapToStep`: `v` rounded to a multiple of `step`, halves away from zero; `v` itself
/// when `step <= 0`. `None` when `v / step` is beyond the integer MOOS-IvP rounds through (its
/// C++ cast is undefined there).
pub(crate) fn snap_to_step(v: f64, step: f64) -> Option<f64> {
    if step.is_nan() || step <= 0.0 {
        return Some(v);
    }
    let q = v / step;
    let shifted = if q < 0.0 { q - 0.5 } else { q + 0.5 };
    // the range of C's `long` on a 64-bit target
    const LIMIT: f64 = 9_223_372_036_854_775_808.0;
    if !(-LIMIT..LIMIT).contains(&shifted) {
        return None;
    }
    Some((shifted.trunc() + 0.0) * step)
}

/// MOOS's `angle360`: 360 added or taken away until the angle is in [0, 360). Non-finite
/// angles (on which MOOS-IvP would loop for ever) give NaN.
pub(crate) fn angle360(a: f64) -> f64 {
    if !a.is_finite() {
        return f64::NAN;
    }
    let mut a = a;
    if a.abs() >= 360.0 * 1024.0 {
        // each step of the loop is exact at this size, so the loop ends on the exact remainder
        a = a % 360.0 + 0.0;
    }
    while a >= 360.0 {
        a -= 360.0;
    }
    while a < 0.0 {
        a += 360.0;
    }
    a
}

/// Degrees to radians, as MOOS computes it.
fn radians(deg: f64) -> f64 {
    (deg / 180.0) * PI
}

/// MOOS's `projectPoint` that returns through references: the point at compass bearing `deg`
/// (0 north, 90 east) and distance `dist` from `(cx, cy)`, exact on the four axes.
pub(crate) fn project_exact(deg: f64, dist: f64, cx: f64, cy: f64) -> (f64, f64) {
    let deg = if (0.0..360.0).contains(&deg) {
        deg
    } else {
        angle360(deg)
    };
    if deg == 0.0 {
        (cx, cy + dist)
    } else if deg == 90.0 {
        (cx + dist, cy)
    } else if deg == 180.0 {
        (cx, cy - dist)
    } else if deg == 270.0 {
        (cx - dist, cy)
    } else {
        let r = radians(deg);
        (cx + r.sin() * dist, cy + r.cos() * dist)
    }
}

/// MOOS's `projectPoint` that returns an `XYPoint`: the same with sine and cosine on the axes
/// too (so a residue such as 1e-15 appears where [`project_exact`] gives 0).
pub(crate) fn project(deg: f64, dist: f64, cx: f64, cy: f64) -> (f64, f64) {
    let deg = if (0.0..360.0).contains(&deg) {
        deg
    } else {
        angle360(deg)
    };
    let r = radians(deg);
    (cx + r.sin() * dist, cy + r.cos() * dist)
}

/// MOOS's `relAng`: the compass bearing from A to B in [0, 360), 0 when they are the same
/// point, exact on the axes.
pub(crate) fn rel_ang(xa: f64, ya: f64, xb: f64, yb: f64) -> f64 {
    if xa == xb && ya == yb {
        return 0.0;
    }
    let (mut w, mut sop) = (0.0, 0.0);
    if xa < xb {
        if ya == yb {
            return 90.0;
        }
        w = 90.0;
    } else if xa > xb {
        if ya == yb {
            return 270.0;
        }
        w = 270.0;
    }
    if ya < yb {
        if xa == xb {
            return 0.0;
        }
        sop = if xb > xa { -1.0 } else { 1.0 };
    } else if yb < ya {
        if xa == xb {
            return 180.0;
        }
        sop = if xb > xa { 1.0 } else { -1.0 };
    }
    let a = ((yb - ya).abs() / (xb - xa).abs()).atan();
    angle360((a / PI) * 180.0 * sop + w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_and_bite() {
        assert_eq!(strip(" \t a b \r\n\0"), "a b");
        assert_eq!(strip("\na"), "\na");
        assert_eq!(bite("a=b=c", '='), ("a", "b=c"));
        assert_eq!(bite("abc", '='), ("abc", ""));
        assert_eq!(bite("abc=", '='), ("abc", ""));
        assert_eq!(bite_x(" a = b ", '='), ("a", "b"));
    }

    #[test]
    fn parse_string_keeps_inner_empty_fields() {
        assert_eq!(parse_string("a::b", ':'), ["a", "", "b"]);
        assert_eq!(parse_string("a:b:", ':'), ["a", "b"]);
        assert_eq!(parse_string(":a", ':'), ["", "a"]);
        assert_eq!(parse_string(":", ':'), [""]);
        assert_eq!(parse_string("::", ':'), ["", ""]);
        assert!(parse_string("", ':').is_empty());
        assert_eq!(parse_string(" a , b", ','), [" a ", " b"]);
    }

    #[test]
    fn parse_string_q_protects_braces_and_quotes() {
        assert_eq!(
            parse_string_q("a={1,2},b=\"x,y\",c", ','),
            ["a={1,2}", "b=\"x,y\"", "c"]
        );
        assert_eq!(parse_string_q("a={{1,2},3},b", ','), ["a={{1,2},3}", "b"]);
        assert_eq!(parse_string_q("a},b", ','), ["a}", "b"]);
        assert_eq!(parse_string_q("a,,b,", ','), ["a", "", "b"]);
        assert_eq!(parse_string_q("\"a,b", ','), ["\"a,b"]);
    }

    #[test]
    fn is_number_as_moos() {
        for s in [
            "5", "-5", "+5", ".5", "5.", "-.5", "--5", " 7 ", "+-5", "007",
        ] {
            assert!(is_number(s), "{s}");
        }
        for s in [
            "", "+", "-", ".", "1e3", "5-", "1.2.3", "nan", "inf", "0x10", "1 2", "-+5", "5 .",
        ] {
            assert!(!is_number(s), "{s}");
        }
    }

    #[test]
    fn atof_as_c() {
        assert_eq!(atof("5"), 5.0);
        assert_eq!(atof("  -2.5xyz"), -2.5);
        assert_eq!(atof("--5"), 0.0);
        assert_eq!(atof("+-5"), 0.0);
        assert_eq!(atof("1e3"), 1000.0);
        assert_eq!(atof("1e"), 1.0);
        assert_eq!(atof("1e+"), 1.0);
        assert_eq!(atof(".5"), 0.5);
        assert_eq!(atof("5."), 5.0);
        assert_eq!(atof("."), 0.0);
        assert_eq!(atof("abc"), 0.0);
        assert_eq!(atof(""), 0.0);
        assert_eq!(atof("\n\x0b 4"), 4.0);
        assert_eq!(atof("0x1A"), 26.0);
        assert_eq!(atof("-0x1.8p1"), -3.0);
        assert_eq!(atof("0x"), 0.0);
        assert_eq!(atof("INF"), f64::INFINITY);
        assert_eq!(atof("-infinity"), f64::NEG_INFINITY);
        assert!(atof("nan").is_nan());
        assert_eq!(atof("1e999"), f64::INFINITY);
        assert_eq!(atof(&"9".repeat(400)), f64::INFINITY);
        assert_eq!(atof("1é"), 1.0);
    }

    #[test]
    fn atoi_as_c() {
        assert_eq!(atoi("8.7"), 8);
        assert_eq!(atoi(" -3x"), -3);
        assert_eq!(atoi("--5"), 0);
        assert_eq!(atoi("+12"), 12);
        assert_eq!(atoi(&"9".repeat(40)), i64::MAX);
        assert_eq!(atoi(""), 0);
    }

    #[test]
    fn snap_rounds_halves_away_from_zero() {
        assert_eq!(snap_to_step(6.18, 0.5), Some(6.0));
        assert_eq!(snap_to_step(6.18, 5.0), Some(5.0));
        assert_eq!(snap_to_step(2.5, 1.0), Some(3.0));
        assert_eq!(snap_to_step(-2.5, 1.0), Some(-3.0));
        assert_eq!(snap_to_step(-2.4, 1.0), Some(-2.0));
        assert_eq!(snap_to_step(3.3, 0.0), Some(3.3));
        assert_eq!(snap_to_step(3.3, -1.0), Some(3.3));
        assert_eq!(snap_to_step(1e300, 1e-5), None);
    }

    #[test]
    fn angle360_as_moos() {
        assert_eq!(angle360(-90.0), 270.0);
        assert_eq!(angle360(720.0), 0.0);
        assert_eq!(angle360(359.5), 359.5);
        assert_eq!(angle360(-1e-20), 360.0);
        assert_eq!(angle360(1e6 + 10.0), (1e6 + 10.0) % 360.0);
        assert_eq!(angle360(-1e9), 80.0);
        assert!(angle360(f64::INFINITY).is_nan());
        let far = 123_456.789 + 360.0 * 2000.0;
        let mut looped = far;
        while looped >= 360.0 {
            looped -= 360.0;
        }
        assert_eq!(angle360(far), looped);
    }

    #[test]
    fn projections() {
        assert_eq!(project_exact(90.0, 5.0, 1.0, 1.0), (6.0, 1.0));
        assert_eq!(project_exact(-90.0, 5.0, 1.0, 1.0), (-4.0, 1.0));
        assert_eq!(project_exact(540.0, 5.0, 0.0, 0.0), (0.0, -5.0));
        let (x, y) = project(90.0, 5.0, 0.0, 0.0);
        assert_eq!(x, 5.0);
        assert!(y != 0.0 && y.abs() < 1e-15);
        let (x, y) = project(45.0, 2f64.sqrt(), 0.0, 0.0);
        assert!((x - 1.0).abs() < 1e-15 && (y - 1.0).abs() < 1e-15);
    }

    #[test]
    fn rel_ang_as_moos() {
        assert_eq!(rel_ang(0.0, 0.0, 0.0, 0.0), 0.0);
        assert_eq!(rel_ang(0.0, 0.0, 0.0, 5.0), 0.0);
        assert_eq!(rel_ang(0.0, 0.0, 5.0, 0.0), 90.0);
        assert_eq!(rel_ang(0.0, 0.0, 0.0, -5.0), 180.0);
        assert_eq!(rel_ang(0.0, 0.0, -5.0, 0.0), 270.0);
        assert!((rel_ang(0.0, 0.0, 1.0, 1.0) - 45.0).abs() < 1e-12);
        assert!((rel_ang(0.0, 0.0, 1.0, -1.0) - 135.0).abs() < 1e-12);
        assert!((rel_ang(0.0, 0.0, -1.0, -1.0) - 225.0).abs() < 1e-12);
        assert!((rel_ang(0.0, 0.0, -1.0, 1.0) - 315.0).abs() < 1e-12);
    }

    #[test]
    fn remove_white_and_booleans() {
        assert_eq!(remove_white(" format = lawn\tmower "), "format=lawnmower");
        assert!(is_boolean("TRUE") && is_boolean("false") && !is_boolean("yes"));
    }
}
