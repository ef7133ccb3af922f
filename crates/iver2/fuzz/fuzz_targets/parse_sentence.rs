//! The front-seat link's reader on arbitrary bytes: the stream through `LineReader` in two
//! chunks split where the data says, every line through `parse`, and the whole input as one
//! line. Checked:
//!
//! - nothing panics, and the reader never holds more than `MAX_LINE_LEN` bytes;
//! - every line the reader returns is at most `MAX_LINE_LEN` bytes, has no line end, and has
//!   no `$` except as its first byte;
//! - a parsed sentence writes a line (unless fixed precisions make it too long) that parses
//!   as the same kind of sentence and writes exactly the same line again;
//! - an ignored sentence's talker is the start of its line.

#![no_main]

use iver2::{FormatError, LineReader, MAX_LINE_LEN, Parsed, Sentence, parse};
use libfuzzer_sys::fuzz_target;

fn check_line(line: &[u8]) {
    match parse(line) {
        Ok(Parsed::Sentence(s)) => match s.to_line() {
            Ok(written) => {
                assert!(written.ends_with("\r\n"), "{written:?}");
                assert!(written.len() <= MAX_LINE_LEN + 2, "{written:?}");
                let again: Sentence = match parse(&written) {
                    Ok(Parsed::Sentence(again)) => again,
                    other => panic!("{s:?} wrote {written:?}, which reads as {other:?}"),
                };
                assert_eq!(again.name(), s.name());
                assert_eq!(again.to_line().as_deref(), Ok(written.as_str()));
            }
            Err(FormatError::LineTooLong { .. }) => {}
            Err(e) => panic!("{s:?}, read from {line:?}, does not write: {e}"),
        },
        Ok(Parsed::Ignored { talker }) => {
            assert!(line[1..].starts_with(talker.as_bytes()), "{talker:?}");
        }
        Err(_) => {}
    }
}

fn check_reader_line(line: &[u8]) {
    assert!(!line.is_empty() && line.len() <= MAX_LINE_LEN);
    assert!(!line.contains(&b'\r') && !line.contains(&b'\n'));
    assert!(!line[1..].contains(&b'$'));
    check_line(line);
}

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |&b| b as usize % (data.len() + 1));
    let mut reader = LineReader::new();
    for chunk in [&data[..split], &data[split..]] {
        let mut input = chunk;
        while let Some(line) = reader.next_line(&mut input) {
            if let Ok(line) = line {
                check_reader_line(line);
            }
            assert!(reader.buffered() <= MAX_LINE_LEN);
        }
        assert!(input.is_empty());
        assert!(reader.buffered() <= MAX_LINE_LEN);
    }
    if let Some(Ok(line)) = reader.finish() {
        check_reader_line(line);
    }
    check_line(data);
});
