//! Comma-separated `key=value` lists, with `{...}` groups kept whole (`pts={1,2:3,4}`).

/// Why a MOOS-IvP string could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KvError {
    #[error("`{0}` is not key=value")]
    NotAPair(String),
    #[error("unbalanced braces in `{0}`")]
    Braces(String),
    #[error("`{key}={value}` is not a finite number")]
    BadNumber { key: String, value: String },
    #[error("missing `{0}=`")]
    Missing(&'static str),
    #[error("bad point list `{0}`: expected {{x,y:x,y:...}}")]
    BadPoints(String),
    #[error("{0}")]
    Invalid(String),
    /// A finite number beyond what the reader allows (e.g. a coordinate beyond ±1e7 m).
    #[error("{what}: {value} is beyond ±{max:e}")]
    OutOfRange { what: String, value: f64, max: f64 },
}

/// Splits `a=1,pts={1,2:3,4},label=x` into pairs. Keys are trimmed; values are trimmed.
/// Empty fields (a trailing comma) are skipped.
pub fn parse_kv(s: &str) -> Result<Vec<(String, String)>, KvError> {
    let mut out = Vec::new();
    let mut depth: i32 = 0;
    let mut start = 0;
    let bytes = s.as_bytes();
    let mut push = |field: &str| -> Result<(), KvError> {
        let field = field.trim();
        if field.is_empty() {
            return Ok(());
        }
        let (k, v) = field
            .split_once('=')
            .ok_or_else(|| KvError::NotAPair(field.to_string()))?;
        let k = k.trim();
        if k.is_empty() {
            return Err(KvError::NotAPair(field.to_string()));
        }
        out.push((k.to_string(), v.trim().to_string()));
        Ok(())
    };
    for (i, &b) in bytes.iter().enumerate() {
        match b {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth < 0 {
                    return Err(KvError::Braces(s.to_string()));
                }
            }
            b',' if depth == 0 => {
                push(&s[start..i])?;
                start = i + 1;
            }
            _ => {}
        }
    }
    if depth != 0 {
        return Err(KvError::Braces(s.to_string()));
    }
    push(&s[start..])?;
    Ok(out)
}

/// Reads a finite number for `key`.
pub(crate) fn num(key: &str, value: &str) -> Result<f64, KvError> {
    match value.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(KvError::BadNumber {
            key: key.to_string(),
            value: value.to_string(),
        }),
    }
}

/// A number as MOOS-IvP apps print them: at most `decimals` places, trailing zeros dropped.
pub fn format_num(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".to_string() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn braces_are_kept_whole() {
        let kv = parse_kv("pts={1,2:3,4},label=a b, x = 5 ,").unwrap();
        assert_eq!(
            kv,
            vec![
                ("pts".into(), "{1,2:3,4}".into()),
                ("label".into(), "a b".into()),
                ("x".into(), "5".into())
            ]
        );
    }

    #[test]
    fn malformed_lists_are_errors() {
        assert!(parse_kv("pts={1,2:3,4").is_err());
        assert!(parse_kv("a=1}").is_err());
        assert!(parse_kv("a=1,b").is_err());
        assert!(parse_kv("=3").is_err());
        assert_eq!(parse_kv("").unwrap(), vec![]);
    }

    #[test]
    fn numbers_print_short() {
        assert_eq!(format_num(1.5, 2), "1.5");
        assert_eq!(format_num(2.0, 2), "2");
        assert_eq!(format_num(-0.0001, 2), "0");
        assert_eq!(format_num(12.3456, 2), "12.35");
    }
}
