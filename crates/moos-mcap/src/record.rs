//! One MOOS message as a JSON record, and back: the value encoding of every `/KEY` channel.
//!
//! ```json
//! {"key":"NAV_X","type":"D","value":12.5,"time":1765630000.125,"src":"uSimAUV","src_aux":"","community":"auv1"}
//! ```
//!
//! - `type` is MOOS's data type letter: `D` double, `S` string, `B` binary.
//! - A double is a JSON number written with the shortest text that parses back to the same
//!   bits (serde_json's `float_roundtrip`). JSON has no NaN or infinities, so a non-finite
//!   double is a string: `"NaN"`, `"Infinity"`, `"-Infinity"`; a NaN whose bits are not the
//!   canonical quiet NaN (`0x7ff8000000000000`) is `"NaN:0x<16 hex digits>"`, so every bit
//!   pattern survives. `time` uses the same encoding.
//! - A string is a JSON string when it is UTF-8; MOOS strings are bytes, so one that is not
//!   UTF-8 goes in `value_base64` instead (and `value` is absent).
//! - Binary data is base64 (`contentEncoding: base64` in the schema).
//! - `dval2` (rarely used) appears only when it is not CMOOSMsg's default, -1.

use base64::Engine;
use base64::engine::general_purpose::STANDARD as B64;
use bytes::Bytes;
use moos_lite::wire::{DataType, Message, MsgType};
use serde_json::{Map, Value as Json};

/// Why a record cannot be read back into a message.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("not JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("field `{0}` is missing or has the wrong type")]
    Field(&'static str),
    #[error("bad double `{0}`")]
    Double(String),
    #[error("bad base64 in `{0}`")]
    Base64(&'static str),
    #[error("unknown data type `{0}`")]
    DataType(String),
}

const CANONICAL_NAN: u64 = 0x7ff8_0000_0000_0000;
/// `CMOOSMsg`'s default `dval2`: records leave it out.
const DEFAULT_DVAL2: f64 = -1.0;

/// A double as JSON, losslessly.
pub fn double_to_json(v: f64) -> Json {
    if v.is_finite() {
        serde_json::Number::from_f64(v).map_or(Json::Null, Json::Number)
    } else if v.is_nan() {
        let bits = v.to_bits();
        if bits == CANONICAL_NAN {
            Json::String("NaN".into())
        } else {
            Json::String(format!("NaN:0x{bits:016x}"))
        }
    } else if v > 0.0 {
        Json::String("Infinity".into())
    } else {
        Json::String("-Infinity".into())
    }
}

/// The inverse of [`double_to_json`].
pub fn double_from_json(j: &Json) -> Result<f64, RecordError> {
    match j {
        Json::Number(n) => n.as_f64().ok_or_else(|| RecordError::Double(n.to_string())),
        Json::String(s) => match s.as_str() {
            "NaN" => Ok(f64::from_bits(CANONICAL_NAN)),
            "Infinity" => Ok(f64::INFINITY),
            "-Infinity" => Ok(f64::NEG_INFINITY),
            s => s
                .strip_prefix("NaN:0x")
                .and_then(|h| u64::from_str_radix(h, 16).ok())
                .map(f64::from_bits)
                .filter(|v| v.is_nan())
                .ok_or_else(|| RecordError::Double(s.to_string())),
        },
        other => Err(RecordError::Double(other.to_string())),
    }
}

fn text(b: &Bytes) -> Json {
    Json::String(String::from_utf8_lossy(b).into_owned())
}

/// The JSON record of a message.
pub fn to_json(m: &Message) -> Json {
    let mut o = Map::with_capacity(8);
    o.insert("key".into(), text(&m.key));
    o.insert(
        "type".into(),
        Json::String((m.data_type.as_char()).to_string()),
    );
    match m.data_type {
        DataType::DOUBLE => {
            o.insert("value".into(), double_to_json(m.dval));
        }
        DataType::BINARY => {
            o.insert("value".into(), Json::String(B64.encode(&m.sval)));
        }
        _ => match std::str::from_utf8(&m.sval) {
            Ok(s) => {
                o.insert("value".into(), Json::String(s.to_string()));
            }
            Err(_) => {
                o.insert("value_base64".into(), Json::String(B64.encode(&m.sval)));
            }
        },
    }
    o.insert("time".into(), double_to_json(m.time));
    o.insert("src".into(), text(&m.src));
    o.insert("src_aux".into(), text(&m.src_aux));
    o.insert("community".into(), text(&m.community));
    if m.dval2.to_bits() != DEFAULT_DVAL2.to_bits() {
        o.insert("dval2".into(), double_to_json(m.dval2));
    }
    Json::Object(o)
}

/// The JSON record's bytes, as written to the MCAP file.
pub fn to_bytes(m: &Message) -> Vec<u8> {
    let mut v = Vec::with_capacity(128 + m.sval.len() * 4 / 3);
    write_into(m, &mut v);
    v
}

/// Printable ASCII with nothing JSON escapes: written as it is (most MOOS names and values).
fn plain(b: &[u8]) -> bool {
    b.iter()
        .all(|&c| (0x20..0x7f).contains(&c) && c != b'"' && c != b'\\')
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    if plain(s.as_bytes()) {
        out.push(b'"');
        out.extend_from_slice(s.as_bytes());
        out.push(b'"');
        return;
    }
    serde_json::to_writer(&mut *out, s).expect("writing to a Vec cannot fail");
}

fn put_lossy(out: &mut Vec<u8>, b: &[u8]) {
    match std::str::from_utf8(b) {
        Ok(s) => put_str(out, s),
        Err(_) => put_str(out, &String::from_utf8_lossy(b)),
    }
}

fn put_double(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        // what `double_to_json` makes of it, without building the value
        serde_json::to_writer(&mut *out, &v).expect("writing to a Vec cannot fail");
    } else {
        serde_json::to_writer(&mut *out, &double_to_json(v)).expect("writing to a Vec cannot fail");
    }
}

/// Appends the record of `m` to `out`: the same JSON as [`to_json`] (same field order),
/// written without building a JSON value (the logger's hot path).
pub fn write_into(m: &Message, out: &mut Vec<u8>) {
    out.extend_from_slice(b"{\"key\":");
    put_lossy(out, &m.key);
    out.extend_from_slice(b",\"type\":\"");
    let t = match m.data_type {
        DataType::DOUBLE => b'D',
        DataType::BINARY => b'B',
        other => other.0,
    };
    if t.is_ascii_alphanumeric() {
        out.push(t);
    } else {
        // An unknown type letter: take the general path for its escaping.
        out.truncate(out.len() - 1);
        put_str(out, &(t as char).to_string());
        out.push(b'"');
    }
    out.extend_from_slice(b"\",");
    match m.data_type {
        DataType::DOUBLE => {
            out.extend_from_slice(b"\"value\":");
            put_double(out, m.dval);
        }
        DataType::BINARY => {
            out.extend_from_slice(b"\"value\":\"");
            let start = out.len();
            out.resize(start + m.sval.len().div_ceil(3) * 4, 0);
            let n = B64
                .encode_slice(&m.sval, &mut out[start..])
                .expect("sized for the encoding");
            out.truncate(start + n);
            out.push(b'"');
        }
        _ => match std::str::from_utf8(&m.sval) {
            Ok(s) => {
                out.extend_from_slice(b"\"value\":");
                put_str(out, s);
            }
            Err(_) => {
                out.extend_from_slice(b"\"value_base64\":");
                put_str(out, &B64.encode(&m.sval));
            }
        },
    }
    out.extend_from_slice(b",\"time\":");
    put_double(out, m.time);
    out.extend_from_slice(b",\"src\":");
    put_lossy(out, &m.src);
    out.extend_from_slice(b",\"src_aux\":");
    put_lossy(out, &m.src_aux);
    out.extend_from_slice(b",\"community\":");
    put_lossy(out, &m.community);
    if m.dval2.to_bits() != DEFAULT_DVAL2.to_bits() {
        out.extend_from_slice(b",\"dval2\":");
        put_double(out, m.dval2);
    }
    out.push(b'}');
}

fn field<'a>(o: &'a Map<String, Json>, name: &'static str) -> Result<&'a Json, RecordError> {
    o.get(name).ok_or(RecordError::Field(name))
}

fn string_field(o: &Map<String, Json>, name: &'static str) -> Result<Bytes, RecordError> {
    match o.get(name) {
        Some(Json::String(s)) => Ok(Bytes::from(s.clone())),
        None => Ok(Bytes::new()),
        _ => Err(RecordError::Field(name)),
    }
}

/// A message from its JSON record (a NOTIFY, as the logger saw it).
pub fn from_bytes(data: &[u8]) -> Result<Message, RecordError> {
    let j: Json = serde_json::from_slice(data)?;
    let Json::Object(o) = j else {
        return Err(RecordError::Field("record"));
    };
    let key = string_field(&o, "key")?;
    let ty = match field(&o, "type")? {
        Json::String(s) => s.clone(),
        _ => return Err(RecordError::Field("type")),
    };
    let mut m = Message::new(MsgType::NOTIFY, key);
    match ty.as_str() {
        "D" => {
            m.data_type = DataType::DOUBLE;
            m.dval = double_from_json(field(&o, "value")?)?;
        }
        "S" => {
            m.data_type = DataType::STRING;
            m.sval = match (o.get("value"), o.get("value_base64")) {
                (Some(Json::String(s)), _) => Bytes::from(s.clone()),
                (None, Some(Json::String(b))) => Bytes::from(
                    B64.decode(b)
                        .map_err(|_| RecordError::Base64("value_base64"))?,
                ),
                _ => return Err(RecordError::Field("value")),
            };
        }
        "B" => {
            m.data_type = DataType::BINARY;
            let Json::String(b) = field(&o, "value")? else {
                return Err(RecordError::Field("value"));
            };
            m.sval = Bytes::from(B64.decode(b).map_err(|_| RecordError::Base64("value"))?);
        }
        other => return Err(RecordError::DataType(other.to_string())),
    }
    m.time = double_from_json(field(&o, "time")?)?;
    m.src = string_field(&o, "src")?;
    m.src_aux = string_field(&o, "src_aux")?;
    m.community = string_field(&o, "community")?;
    if let Some(d) = o.get("dval2") {
        m.dval2 = double_from_json(d)?;
    }
    Ok(m)
}

/// The JSON schema of the records of one data type (shared by every channel of that type).
pub fn schema(data_type: DataType) -> (&'static str, String) {
    let (name, value) = match data_type {
        DataType::DOUBLE => (
            "moos.Double",
            r#"{"type":["number","string"],"description":"the double; non-finite values as \"NaN\", \"Infinity\", \"-Infinity\" or \"NaN:0x<bits>\""}"#,
        ),
        DataType::BINARY => (
            "moos.Binary",
            r#"{"type":"string","contentEncoding":"base64","description":"the binary payload"}"#,
        ),
        _ => (
            "moos.String",
            r#"{"type":"string","description":"the string (absent when it is not UTF-8: see value_base64)"}"#,
        ),
    };
    let extra = if data_type == DataType::STRING {
        r#","value_base64":{"type":"string","contentEncoding":"base64","description":"a string that is not UTF-8"}"#
    } else {
        ""
    };
    let time = r#"{"type":["number","string"],"description":"MOOS time of the message, s since the Unix epoch"}"#;
    let s = format!(
        r#"{{"title":"{name}","description":"One MOOS message (CMOOSMsg) as pLogMCAP received it","type":"object","properties":{{"key":{{"type":"string"}},"type":{{"type":"string","enum":["D","S","B"]}},"value":{value}{extra},"time":{time},"src":{{"type":"string"}},"src_aux":{{"type":"string"}},"community":{{"type":"string"}},"dval2":{{"type":["number","string"]}}}},"required":["key","type","time","src","src_aux","community"]}}"#
    );
    (name, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use moos_lite::wire::Value;

    fn msg(v: Value) -> Message {
        let mut m = Message::notify(Bytes::from_static(b"NAV_X"), v, 1765630000.125);
        m.src = Bytes::from_static(b"uSimAUV");
        m.src_aux = Bytes::from_static(b"aux");
        m.community = Bytes::from_static(b"auv1");
        m
    }

    #[test]
    fn every_double_bit_pattern_survives() {
        for v in [
            0.0,
            -0.0,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff4_0000_0000_0001),
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let m = msg(Value::Double(v));
            let back = from_bytes(&to_bytes(&m)).unwrap();
            assert_eq!(back.dval.to_bits(), v.to_bits(), "{v:?}");
            let same_bits = Message { dval: 0.0, ..back };
            assert_eq!(same_bits, Message { dval: 0.0, ..m });
        }
    }

    #[test]
    fn strings_and_binary_survive() {
        for v in [
            Value::String(Bytes::from_static(b"12")),
            Value::String(Bytes::from_static(b"x=1,y=\"2\"\n\t\\")),
            Value::String(Bytes::from_static(b"\xff\xfe not utf8")),
            Value::Binary(Bytes::from_static(b"\0\x01\x02\xff")),
            Value::Binary(Bytes::new()),
        ] {
            let m = msg(v);
            assert_eq!(from_bytes(&to_bytes(&m)).unwrap(), m);
        }
        let s =
            String::from_utf8(to_bytes(&msg(Value::Binary(Bytes::from_static(b"abc"))))).unwrap();
        assert!(s.contains(r#""value":"YWJj""#), "{s}");
    }

    #[test]
    fn the_fast_writer_writes_what_to_json_says() {
        for v in [
            Value::Double(f64::NAN),
            Value::Double(-1.25e-300),
            Value::Double(12.0),
            Value::Double(f64::NEG_INFINITY),
            Value::String(Bytes::from_static(b"plain ASCII, with = and , and :")),
            Value::String(Bytes::from_static("caf\u{e9} \u{1f30a}".as_bytes())),
            Value::String(Bytes::from_static(b"tab\tand DEL\x7f")),
            Value::String(Bytes::from_static(b"a \"quoted\" \\ string\n\x01")),
            Value::String(Bytes::from_static(b"\xff")),
            Value::Binary(Bytes::from_static(b"\0\x01\x02\x03\x04")),
        ] {
            let mut m = msg(v);
            m.dval2 = 3.5;
            let fast: Json = serde_json::from_slice(&to_bytes(&m)).unwrap();
            assert_eq!(fast, to_json(&m));
        }
    }

    #[test]
    fn schemas_are_json() {
        for t in [DataType::DOUBLE, DataType::STRING, DataType::BINARY] {
            let (_, s) = schema(t);
            let _: Json = serde_json::from_str(&s).unwrap();
        }
    }
}
