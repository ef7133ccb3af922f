//! A viewer's post on arbitrary bytes: the first line is the channel's topic, the rest the
//! payload. Checked:
//!
//! - nothing panics;
//! - only a variable of the allow-list is ever accepted, and only with a payload within the
//!   size limit;
//! - a double that comes out is finite (NaN never reaches the bus from a viewer).

#![no_main]

use libfuzzer_sys::fuzz_target;
use moos_lite::wire::Value;
use moos_live::publish::{AllowList, DEFAULT_ALLOW, MAX_PAYLOAD, parse_payload};

fuzz_target!(|data: &[u8]| {
    let (topic, payload) = match data.iter().position(|&b| b == b'\n') {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(topic) = std::str::from_utf8(topic) else { return };
    let allow = AllowList::new(DEFAULT_ALLOW.iter().copied());
    let Ok(key) = allow.key_for(topic) else { return };
    assert!(DEFAULT_ALLOW.contains(&key));
    if let Ok(v) = parse_payload(key, payload) {
        assert!(payload.len() <= MAX_PAYLOAD);
        if let Value::Double(d) = v {
            assert!(d.is_finite());
        }
    }
});
