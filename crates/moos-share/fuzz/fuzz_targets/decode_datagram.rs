//! A received datagram on arbitrary bytes. Checked:
//!
//! - nothing panics, whatever the length fields say;
//! - a datagram that decodes is exactly one message: encoding it gives back the same bytes
//!   (it is at most the input limit, and refused on the way out only over 48 KiB);
//! - a lower input limit refuses exactly the datagrams longer than it;
//! - renaming keeps every other field: the renamed message decodes with the new key.

#![no_main]

use libfuzzer_sys::fuzz_target;
use moos_share::datagram::{self, DatagramError, MAX_DATAGRAM_IN, MAX_DATAGRAM_OUT};

fuzz_target!(|data: &[u8]| {
    let decoded = datagram::decode(data);
    let limit = data.len().saturating_sub(1).max(1);
    match datagram::decode_limited(data, limit) {
        Err(DatagramError::TooLarge { len, max }) => assert!(len > max && max == limit),
        other => assert!(data.len() <= limit && other == decoded),
    }
    let Ok(msg) = decoded else { return };
    assert!(data.len() <= MAX_DATAGRAM_IN);
    match datagram::encode(&msg) {
        Ok(bytes) => assert_eq!(bytes, data),
        Err(_) => assert!(data.len() > MAX_DATAGRAM_OUT),
    }
    let renamed = datagram::renamed(&msg, "RENAMED");
    if let Ok(bytes) = datagram::encode(&renamed) {
        let back = datagram::decode(&bytes).expect("a renamed message decodes");
        assert_eq!(back.key.as_ref(), b"RENAMED");
        assert_eq!((back.src, back.community, back.id), (msg.src, msg.community, msg.id));
        assert_eq!(back.sval, msg.sval);
    }
});
