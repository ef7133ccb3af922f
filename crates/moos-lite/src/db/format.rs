//! Text formats of the built-in variables (PROTOCOL.md §8): C++ stream formatting rules in Rust.

/// A double as a default C++ `ostream` writes it (`%g`, 6 significant digits): `0`, `0.306129`,
/// `1e+09`. DB_QOS uses it.
pub fn fmt_g(x: f64) -> String {
    fmt_g_precision(x, 6)
}

/// A double as a C++ `ostream` writes it after `setprecision(digits)` in its default float
/// notation (`%.<digits>g`): pLogger writes LOGSTART with 16 digits.
pub fn fmt_g_precision(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    // Round to the significant digits first: the exponent after rounding decides the notation.
    let sci = format!("{x:.*e}", digits - 1);
    let (mantissa, exp) = sci.split_once('e').expect("`e` in {:e} output");
    let exp: i32 = exp.parse().expect("exponent");
    if (-4..digits as i32).contains(&exp) {
        let decimals = (digits as i32 - 1 - exp).max(0) as usize;
        trim_zeros(format!("{x:.decimals$}"))
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!(
            "{}e{sign}{:02}",
            trim_zeros(mantissa.to_string()),
            exp.abs()
        )
    }
}

fn trim_zeros(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `HH:MM:SS.mmm` of a MOOSTime (UTC; the reference prints local time, which equals UTC on a
/// machine set to UTC such as the capture host).
pub fn time_of_day(t: f64) -> String {
    if !t.is_finite() {
        return "00:00:00.000".into();
    }
    let ms_total = (t * 1000.0).floor() as i64;
    let ms_of_day = ms_total.rem_euclid(86_400_000);
    let (h, rest) = (ms_of_day / 3_600_000, ms_of_day % 3_600_000);
    let (m, rest) = (rest / 60_000, rest % 60_000);
    let (s, ms) = (rest / 1000, rest % 1000);
    format!("{h:02}:{m:02}:{s:02}.{ms:03}")
}

/// The value column of DB_VARSUMMARY: doubles fixed with one decimal (the stream is left in
/// `std::fixed` with precision 1 by the frequency column), strings over 25 bytes cut to 22 + `...`,
/// binary as its size.
pub fn summary_value(data_type: u8, dval: f64, sval: &[u8]) -> Vec<u8> {
    match data_type {
        b'D' => format!("{dval:.1}").into_bytes(),
        b'S' => {
            if sval.len() > 25 {
                let mut v = sval[..22].to_vec();
                v.extend_from_slice(b"...");
                v
            } else {
                sval.to_vec()
            }
        }
        b'B' => {
            let n = sval.len();
            if n < 1024 {
                format!("*binary* {n:<4} B  ").into_bytes()
            } else if n < 1024 * 1024 {
                format!("*binary* {:.3} KB ", n as f64 / 1024.0).into_bytes()
            } else {
                format!("*binary* {:.3} MB ", n as f64 / (1024.0 * 1024.0)).into_bytes()
            }
        }
        _ => Vec::new(),
    }
}

/// Appends `bytes` left-justified in a field of `width` (never truncated), as `std::setw` + `std::left`.
pub fn push_padded(out: &mut Vec<u8>, bytes: &[u8], width: usize) {
    out.extend_from_slice(bytes);
    for _ in bytes.len()..width {
        out.push(b' ');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_digits_as_plogger_writes_logstart() {
        assert_eq!(fmt_g_precision(1765897374.123456, 16), "1765897374.123456");
        assert_eq!(fmt_g_precision(1765897374.5, 16), "1765897374.5");
        assert_eq!(fmt_g_precision(35318947480.25, 16), "35318947480.25");
        assert_eq!(fmt_g_precision(1765897374.0, 16), "1765897374");
        assert_eq!(fmt_g_precision(0.000_012_5, 3), "1.25e-05");
    }

    #[test]
    fn g_format_like_cpp_streams() {
        assert_eq!(fmt_g(0.0), "0");
        assert_eq!(fmt_g(0.306129), "0.306129");
        assert_eq!(fmt_g(0.3061294), "0.306129");
        assert_eq!(fmt_g(1e9), "1e+09");
        assert_eq!(fmt_g(2.5), "2.5");
        assert_eq!(fmt_g(123456.0), "123456");
        assert_eq!(fmt_g(1234567.0), "1.23457e+06");
        assert_eq!(fmt_g(0.0001), "0.0001");
        assert_eq!(fmt_g(0.00001), "1e-05");
        assert_eq!(fmt_g(-3.25), "-3.25");
    }

    #[test]
    fn time_of_day_from_the_capture() {
        // DB_VARSUMMARY of vector 08 shows 11:43:40.484 for this DB_TIME value
        assert_eq!(time_of_day(1797162220.484517), "11:43:40.484");
    }

    #[test]
    fn summary_values() {
        assert_eq!(summary_value(b'D', 1797162220.484517, b""), b"1797162220.5");
        assert_eq!(summary_value(b'D', 1.0, b""), b"1.0");
        assert_eq!(
            summary_value(b'S', -1.0, b"peer=0:0.306129:0.306129:0,watch=0:0:1e+09:0,"),
            b"peer=0:0.306129:0.3061..."
        );
        assert_eq!(summary_value(b'B', -1.0, &[0; 3]), b"*binary* 3    B  ");
        assert_eq!(summary_value(b'B', -1.0, &[0; 2048]), b"*binary* 2.000 KB ");
        assert_eq!(summary_value(b'~', -1.0, b""), b"");
    }
}
