//! NMEA 0183 framing as the Iver 2 link uses it (FRONTSEAT.md, "The link"): `$`, body, `*hh`,
//! `\r\n`, where `hh` is the XOR of every byte between `$` and `*` as two hex digits. The
//! talker is not checked for length (`$OSI`, `$OMSTART`, `$C82.8P…`).

use crate::error::{FormatError, SentenceError};

/// The longest line this crate reads or writes, in bytes from the `$` to the checksum's last
/// digit (the line end not counted). NMEA 0183 itself allows 82 with the line end; the front
/// seat's `$OSI` carries a mission name, so this leaves room for one.
pub const MAX_LINE_LEN: usize = 256;

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// The XOR of every byte of `body` (the bytes between `$` and `*`).
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |acc, b| acc ^ b)
}

/// Checks a line's framing and checksum and returns its body (the text between `$` and `*`).
///
/// Line ends (`\r`, `\n`, in any mix) at the end of `line` are dropped first. Checksum digits
/// are accepted in either case.
pub fn unframe(line: &[u8]) -> Result<&str, SentenceError> {
    let mut end = line.len();
    while end > 0 && matches!(line[end - 1], b'\r' | b'\n') {
        end -= 1;
    }
    let line = &line[..end];
    let Some(&first) = line.first() else {
        return Err(SentenceError::Empty);
    };
    if line.len() > MAX_LINE_LEN {
        return Err(SentenceError::too_long(line.len()));
    }
    if first != b'$' {
        return Err(SentenceError::NoLeadingDollar { found: first });
    }
    for (index, &byte) in line.iter().enumerate() {
        if byte >= 0x80 {
            return Err(SentenceError::NonAscii { index, byte });
        }
        if byte < 0x20 || byte == 0x7F {
            return Err(SentenceError::ControlCharacter { index, byte });
        }
    }
    let Some(star) = line.iter().rposition(|&b| b == b'*') else {
        return Err(SentenceError::MissingChecksum);
    };
    let body = &line[1..star];
    if let Some(i) = body.iter().position(|&b| b == b'$' || b == b'*') {
        return Err(SentenceError::ReservedCharacter {
            index: i + 1,
            byte: body[i],
        });
    }
    let digits = &line[star + 1..];
    let found = match digits {
        [hi, lo] => hex_value(*hi).zip(hex_value(*lo)).map(|(h, l)| h << 4 | l),
        _ => None,
    };
    let Some(found) = found else {
        return Err(SentenceError::MalformedChecksum {
            // ASCII, checked above
            text: String::from_utf8_lossy(digits).into_owned(),
        });
    };
    let expected = checksum(body);
    if expected != found {
        return Err(SentenceError::BadChecksum { expected, found });
    }
    std::str::from_utf8(body).map_err(|_| SentenceError::NonAscii {
        index: 1,
        byte: body.first().copied().unwrap_or(0),
    })
}

fn hex_value(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'A'..=b'F' => Some(b - b'A' + 10),
        b'a'..=b'f' => Some(b - b'a' + 10),
        _ => None,
    }
}

/// Frames an arbitrary body (the text between `$` and `*`) as a line: `$body*HH\r\n`. For
/// sentences this crate does not type (a front seat's other NMEA, replies).
pub fn frame(body: &str) -> Result<String, FormatError> {
    if !body.bytes().all(is_body_byte) {
        return Err(FormatError::BadText {
            field: "body",
            text: body.to_owned(),
        });
    }
    let mut out = String::with_capacity(body.len() + 6);
    out.push('$');
    out.push_str(body);
    finish(out)
}

/// Printable ASCII other than the framing's `$` and `*`.
pub(crate) fn is_body_byte(b: u8) -> bool {
    (0x20..0x7F).contains(&b) && b != b'$' && b != b'*'
}

/// Appends `*HH\r\n` to `out`, which holds `$` and a body of checked printable ASCII.
pub(crate) fn finish(mut out: String) -> Result<String, FormatError> {
    let len = out.len() + 3;
    if len > MAX_LINE_LEN {
        return Err(FormatError::LineTooLong {
            len,
            max: MAX_LINE_LEN,
        });
    }
    let sum = checksum(&out.as_bytes()[1..]);
    out.push('*');
    out.push(char::from(HEX[usize::from(sum >> 4)]));
    out.push(char::from(HEX[usize::from(sum & 0xF)]));
    out.push_str("\r\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_compass_example_of_frontseat_md_has_checksum_78() {
        // computed by hand from the body: XOR of "C82.8P-3.89R-2.63T20.3D3.2"
        assert_eq!(checksum(b"C82.8P-3.89R-2.63T20.3D3.2"), 0x78);
        assert_eq!(
            unframe(b"$C82.8P-3.89R-2.63T20.3D3.2*78\r\n"),
            Ok("C82.8P-3.89R-2.63T20.3D3.2")
        );
    }

    #[test]
    fn line_ends_of_any_kind_and_lower_case_digits_are_accepted() {
        let line = frame("OMSTOP,0").unwrap();
        let body = "OMSTOP,0";
        let hh = format!("{:02x}", checksum(body.as_bytes()));
        for end in ["", "\r", "\n", "\r\n", "\n\r"] {
            assert_eq!(unframe(format!("${body}*{hh}{end}").as_bytes()), Ok(body));
        }
        assert_eq!(unframe(line.as_bytes()), Ok(body));
    }

    #[test]
    fn frame_writes_upper_case_digits_and_crlf() {
        assert_eq!(frame("OMSTOP,0").unwrap(), "$OMSTOP,0*06\r\n");
        assert_eq!(checksum(b"OMSTOP,0"), 0x06);
    }

    #[test]
    fn every_framing_error() {
        assert_eq!(unframe(b""), Err(SentenceError::Empty));
        assert_eq!(unframe(b"\r\n"), Err(SentenceError::Empty));
        let long = format!("$OSI,{}*00", "x".repeat(MAX_LINE_LEN));
        assert_eq!(
            unframe(long.as_bytes()),
            Err(SentenceError::LineTooLong {
                len: long.len(),
                max: MAX_LINE_LEN
            })
        );
        assert_eq!(
            unframe(b"OSD,G*00"),
            Err(SentenceError::NoLeadingDollar { found: b'O' })
        );
        assert_eq!(
            unframe(b"$OS\xC3\xA9*00"),
            Err(SentenceError::NonAscii {
                index: 3,
                byte: 0xC3
            })
        );
        assert_eq!(
            unframe(b"$OS\tD*00"),
            Err(SentenceError::ControlCharacter {
                index: 3,
                byte: b'\t'
            })
        );
        assert_eq!(
            unframe(b"$OSI,a$b*00"),
            Err(SentenceError::ReservedCharacter {
                index: 6,
                byte: b'$'
            })
        );
        assert_eq!(
            unframe(b"$OSI,a*b*00"),
            Err(SentenceError::ReservedCharacter {
                index: 6,
                byte: b'*'
            })
        );
        assert_eq!(unframe(b"$OMSTOP,0"), Err(SentenceError::MissingChecksum));
        for digits in ["", "5", "5C0", "G0", "5 "] {
            assert_eq!(
                unframe(format!("$OMSTOP,0*{digits}").as_bytes()),
                Err(SentenceError::MalformedChecksum {
                    text: digits.to_owned()
                })
            );
        }
        assert_eq!(
            unframe(b"$OMSTOP,0*07"),
            Err(SentenceError::BadChecksum {
                expected: 0x06,
                found: 0x07
            })
        );
    }

    #[test]
    fn frame_refuses_what_would_break_the_framing() {
        for body in ["a*b", "a$b", "a\r\nb", "é"] {
            assert!(matches!(frame(body), Err(FormatError::BadText { .. })));
        }
        let body = "x".repeat(MAX_LINE_LEN - 3);
        assert!(matches!(
            frame(&body),
            Err(FormatError::LineTooLong { len: 257, .. })
        ));
        assert_eq!(frame(&body[1..]).unwrap().len(), MAX_LINE_LEN + 2);
    }
}
