//! What a viewer may post to the bus: a Foxglove client's message on a channel it advertised,
//! read into one MOOS variable and value, or refused. Pure: no sockets, no bus.
//!
//! The channel's topic names the variable (`/DEPLOY` or `DEPLOY`), which must be on the
//! allow-list. The payload (JSON) is either
//! - a record as the bridge sends them: `{"value": false}`, `{"key": "DEPLOY", "value": "true"}`,
//!   `{"type": "D", "value": 3}` (a `key`, when present, must be the topic's variable);
//! - or a bare JSON value: a number is a MOOS double, a string a MOOS string, `true` and
//!   `false` the strings `true` and `false` (as MOOS posts `DEPLOY=true`).
//!
//! A double must be finite: NaN never reaches the bus from a viewer.

use bytes::Bytes;
use moos_lite::wire::Value;
use serde_json::Value as Json;

/// The largest payload read (a way-point list of a few thousand points fits).
pub const MAX_PAYLOAD: usize = 64 * 1024;

/// The longest variable name accepted.
pub const MAX_KEY: usize = 256;

/// The variables a viewer may post by default: pMarineViewer's buttons.
pub const DEFAULT_ALLOW: &[&str] = &[
    "DEPLOY",
    "MOOS_MANUAL_OVERRIDE",
    "DCF_WAYPOINTS",
    "DCF_ACTIVE",
];

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PublishError {
    #[error("topic `{0}` is not a MOOS variable name")]
    BadTopic(String),
    #[error("`{0}` is not on the allow-list ({1})")]
    NotAllowed(String, String),
    #[error("payload of {0} bytes is over the limit of {MAX_PAYLOAD}")]
    TooLarge(usize),
    #[error("payload is not JSON: {0}")]
    Json(String),
    #[error("the record's key `{key}` is not the channel's variable `{topic}`")]
    KeyMismatch { key: String, topic: String },
    #[error("no value to post: {0}")]
    BadValue(String),
}

/// The variables a viewer may post (exact names: MOOS variable names are case-sensitive).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AllowList(Vec<String>);

impl AllowList {
    pub fn new<I: IntoIterator<Item = S>, S: Into<String>>(names: I) -> Self {
        AllowList(names.into_iter().map(Into::into).collect())
    }

    pub fn names(&self) -> &[String] {
        &self.0
    }

    pub fn allows(&self, key: &str) -> bool {
        self.0.iter().any(|k| k == key)
    }

    /// The variable a topic names, when it may be posted.
    pub fn key_for<'t>(&self, topic: &'t str) -> Result<&'t str, PublishError> {
        let key = topic.strip_prefix('/').unwrap_or(topic);
        if key.is_empty()
            || key.len() > MAX_KEY
            || key
                .bytes()
                .any(|b| b.is_ascii_whitespace() || b.is_ascii_control() || b == b'/')
        {
            return Err(PublishError::BadTopic(topic.chars().take(80).collect()));
        }
        if !self.allows(key) {
            return Err(PublishError::NotAllowed(key.to_string(), self.0.join(", ")));
        }
        Ok(key)
    }
}

fn json_value(key: &str, v: &Json, want_double: Option<bool>) -> Result<Value, PublishError> {
    match (v, want_double) {
        (Json::Number(n), Some(true) | None) => match n.as_f64() {
            Some(d) if d.is_finite() => Ok(Value::Double(d)),
            _ => Err(PublishError::BadValue(format!(
                "{n} is not a finite double"
            ))),
        },
        (Json::Number(n), Some(false)) => Ok(Value::String(Bytes::from(n.to_string()))),
        (Json::String(s), Some(true)) => match s.trim().parse::<f64>() {
            Ok(d) if d.is_finite() => Ok(Value::Double(d)),
            _ => Err(PublishError::BadValue(format!(
                "`{s}` is not a finite double for {key}"
            ))),
        },
        (Json::String(s), _) => Ok(Value::String(Bytes::from(s.clone()))),
        (Json::Bool(b), Some(true)) => Ok(Value::Double(if *b { 1.0 } else { 0.0 })),
        (Json::Bool(b), _) => Ok(Value::String(Bytes::from(b.to_string()))),
        (other, _) => Err(PublishError::BadValue(format!(
            "a {} is not a MOOS double or string",
            match other {
                Json::Null => "null",
                Json::Array(_) => "list",
                _ => "object",
            }
        ))),
    }
}

/// Reads a client's payload on the channel of variable `key` into the value to post.
pub fn parse_payload(key: &str, payload: &[u8]) -> Result<Value, PublishError> {
    if payload.len() > MAX_PAYLOAD {
        return Err(PublishError::TooLarge(payload.len()));
    }
    let j: Json = serde_json::from_slice(payload).map_err(|e| PublishError::Json(e.to_string()))?;
    match &j {
        Json::Object(o) => {
            if let Some(k) = o.get("key") {
                let k = k.as_str().unwrap_or_default();
                if k != key {
                    return Err(PublishError::KeyMismatch {
                        key: k.chars().take(80).collect(),
                        topic: key.to_string(),
                    });
                }
            }
            let want_double = match o.get("type").and_then(Json::as_str) {
                Some("D") => Some(true),
                Some("S") => Some(false),
                None => None,
                Some(t) => {
                    return Err(PublishError::BadValue(format!(
                        "type `{}` (D or S)",
                        t.chars().take(8).collect::<String>()
                    )));
                }
            };
            let v = o
                .get("value")
                .ok_or_else(|| PublishError::BadValue("the record has no `value`".into()))?;
            json_value(key, v, want_double)
        }
        v => json_value(key, v, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn allow() -> AllowList {
        AllowList::new(DEFAULT_ALLOW.iter().copied())
    }

    #[test]
    fn topics_name_allowed_variables_only() {
        assert_eq!(allow().key_for("/DEPLOY"), Ok("DEPLOY"));
        assert_eq!(allow().key_for("DCF_ACTIVE"), Ok("DCF_ACTIVE"));
        assert!(matches!(
            allow().key_for("/DESIRED_SPEED"),
            Err(PublishError::NotAllowed(k, _)) if k == "DESIRED_SPEED"
        ));
        assert!(matches!(
            allow().key_for("/deploy"),
            Err(PublishError::NotAllowed(..))
        ));
        for bad in ["/", "", "/A B", "/a/b", "/X\n"] {
            assert!(
                matches!(allow().key_for(bad), Err(PublishError::BadTopic(_))),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn payloads_become_moos_values() {
        let s = |v: &str| Value::String(Bytes::from(v.to_string()));
        assert_eq!(parse_payload("DEPLOY", b"false"), Ok(s("false")));
        assert_eq!(parse_payload("DEPLOY", br#"{"value":true}"#), Ok(s("true")));
        assert_eq!(parse_payload("DEPLOY", br#""true""#), Ok(s("true")));
        assert_eq!(parse_payload("X", b"2.5"), Ok(Value::Double(2.5)));
        assert_eq!(
            parse_payload("X", br#"{"type":"D","value":"3"}"#),
            Ok(Value::Double(3.0))
        );
        assert_eq!(parse_payload("X", br#"{"type":"S","value":3}"#), Ok(s("3")));
        assert_eq!(
            parse_payload(
                "DCF_WAYPOINTS",
                br#"{"key":"DCF_WAYPOINTS","value":"pts={1,2:3,4}"}"#
            ),
            Ok(s("pts={1,2:3,4}"))
        );
        assert!(matches!(
            parse_payload("DEPLOY", br#"{"key":"DESIRED_SPEED","value":3}"#),
            Err(PublishError::KeyMismatch { .. })
        ));
        assert!(matches!(
            parse_payload("X", b"null"),
            Err(PublishError::BadValue(_))
        ));
        assert!(matches!(
            parse_payload("X", b"[1]"),
            Err(PublishError::BadValue(_))
        ));
        assert!(matches!(
            parse_payload("X", br#"{"type":"D","value":"NaN"}"#),
            Err(PublishError::BadValue(_))
        ));
        assert!(parse_payload("X", b"1e999").is_err());
        assert!(matches!(
            parse_payload("X", b"{"),
            Err(PublishError::Json(_))
        ));
        let big = vec![b' '; MAX_PAYLOAD + 1];
        assert_eq!(
            parse_payload("X", &big),
            Err(PublishError::TooLarge(MAX_PAYLOAD + 1))
        );
    }

    proptest! {
        #[test]
        fn any_payload_is_a_value_or_an_error_and_never_a_non_finite_double(
            bytes in proptest::collection::vec(any::<u8>(), 0..200)
        ) {
            if let Ok(Value::Double(d)) = parse_payload("X", &bytes) {
                prop_assert!(d.is_finite());
            }
        }

        #[test]
        fn any_finite_double_goes_through(d in any::<f64>().prop_filter("finite", |d| d.is_finite())) {
            let text = serde_json::to_string(&d).unwrap();
            prop_assert_eq!(parse_payload("X", text.as_bytes()), Ok(Value::Double(d)));
        }
    }
}
