//! The map page server's request parser on arbitrary bytes. Checked:
//!
//! - nothing panics;
//! - a head that parses ended within the size limit, and its path starts with `/` and has no
//!   query;
//! - a buffer without the end of a head is incomplete below the limit and too large at it.

#![no_main]

use libfuzzer_sys::fuzz_target;
use moos_live::http::{HttpError, MAX_REQUEST, parse_request};

fuzz_target!(|data: &[u8]| {
    let end = data.windows(4).position(|w| w == b"\r\n\r\n");
    match parse_request(data) {
        Ok(r) => {
            assert!(end.is_some_and(|e| e + 4 <= MAX_REQUEST));
            assert!(r.path.starts_with('/') && !r.path.contains('?'));
        }
        Err(HttpError::Incomplete) => assert!(end.is_none() && data.len() < MAX_REQUEST),
        Err(HttpError::TooLarge) => assert!(data.len() >= MAX_REQUEST || end.is_some()),
        Err(_) => assert!(end.is_some()),
    }
});
