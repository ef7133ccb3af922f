//! pLogger's `.alog` text (`moos-mcap from-alog`: a file another program wrote), on arbitrary
//! text. Checked:
//!
//! - nothing panics;
//! - a file that reads has a finite LOGSTART and finite line times, and every error names a
//!   line of the text;
//! - what reads, written back as pLogger writes it and read again, gives the same entries:
//!   the same keys, sources and times as written, and values that are the same but for what the
//!   format cannot hold (a string value is compared after it has been through the text once).

#![no_main]

use libfuzzer_sys::fuzz_target;
use moos_mcap::alog::{AlogError, AlogValue, Entry, Header, parse, write_header, write_line};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let lines = text.lines().count();
    let (h, entries) = match parse(text) {
        Ok(r) => r,
        Err(AlogError::Line { line, .. }) => {
            assert!(line >= 1 && line <= lines, "line {line} of {lines}");
            return;
        }
        Err(AlogError::NoLogstart) => return,
    };
    assert!(h.logstart.is_finite());
    for e in &entries {
        assert!(e.rel_time.is_finite(), "{e:?}");
    }
    // written back as pLogger writes it
    let write_back = |h: &Header, entries: &[Entry]| {
        let mut text = String::new();
        write_header(&mut text, h);
        for e in entries {
            write_line(&mut text, &e.to_message(h, ""), h.logstart);
        }
        text
    };
    let once = write_back(&h, &entries);
    let (h1, first) = parse(&once).unwrap_or_else(|e| panic!("{e}: {once:?}"));
    assert_eq!(first.len(), entries.len(), "{once:?}");
    // once through the text, a second time changes nothing
    let twice = write_back(&h1, &first);
    let (_, second) = parse(&twice).unwrap_or_else(|e| panic!("{e}: {twice:?}"));
    assert_eq!(second.len(), first.len());
    for (a, b) in first.iter().zip(&second) {
        assert_eq!((&a.key, &a.src, &a.src_aux), (&b.key, &b.src, &b.src_aux));
        // five decimals, and what LOGSTART's own precision leaves of them
        let ulp = 4.0 * f64::EPSILON * (h1.logstart.abs() + a.rel_time.abs());
        assert!(
            (a.rel_time - b.rel_time).abs() <= 1e-5 + ulp,
            "{} against {}",
            a.rel_time,
            b.rel_time
        );
        match (&a.value, &b.value) {
            (AlogValue::Double(x), AlogValue::Double(y)) => assert_eq!(x.to_bits(), y.to_bits()),
            (x, y) => assert_eq!(x, y, "{twice:?}"),
        }
    }
});
