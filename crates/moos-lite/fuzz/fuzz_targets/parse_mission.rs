//! The `.moos` mission-file reader (`Mission::parse`), on arbitrary text. Checked:
//!
//! - nothing panics, and no text makes the reader build more than a bounded expansion of it
//!   (a define that doubles another, thirty times over, is refused at its line);
//! - every error at a line names a line of the text;
//! - what reads has every entry at a line of the text, with a key that is trimmed and not
//!   empty, and no two blocks for one app.
//!
//! Includes are resolved against a folder that does not exist, so each one fails at its line;
//! a text that includes a path with a `/` is skipped, since it could name any file here.

#![no_main]

use libfuzzer_sys::fuzz_target;
use moos_lite::mission::Mission;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let includes_a_path = text.lines().any(|l| {
        let l = l.trim_start();
        l.get(..8).is_some_and(|h| h.eq_ignore_ascii_case("#include")) && l.contains('/')
    });
    if includes_a_path {
        return;
    }
    let lines = text.lines().count();
    let at_a_line = |line: usize| (1..=lines).contains(&line);
    match Mission::parse(text, "/nonexistent-fuzz-folder/mission.moos") {
        Err(e) => {
            if let Some(at) = e.location() {
                assert!(at_a_line(at.line), "{e} (the text has {lines} lines)");
            }
        }
        Ok(m) => {
            let entries = m.globals.iter().chain(m.blocks.iter().flat_map(|b| &b.entries));
            for e in entries {
                assert!(at_a_line(e.at.line), "{e:?}");
                assert!(!e.key.is_empty() && e.key.trim() == e.key, "{e:?}");
                assert!(e.value.trim() == e.value, "{e:?}");
            }
            for (i, b) in m.blocks.iter().enumerate() {
                assert!(at_a_line(b.at.line), "{b:?}");
                assert!(
                    !m.blocks[..i].iter().any(|o| o.name.eq_ignore_ascii_case(&b.name)),
                    "two blocks for {}",
                    b.name
                );
            }
        }
    }
});
