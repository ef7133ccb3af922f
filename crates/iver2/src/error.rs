//! Typed errors: why a line is not a front-seat sentence, and why a value cannot be written as
//! one.

use crate::frame::MAX_LINE_LEN;

/// Why a received line could not be read as a sentence (FRONTSEAT.md, "The link").
///
/// A well-formed sentence that this crate does not know is not an error: it is
/// [`Parsed::Ignored`](crate::Parsed::Ignored).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SentenceError {
    /// Nothing but a line end.
    #[error("empty line")]
    Empty,
    /// More than [`MAX_LINE_LEN`] bytes before the line end (`len` counts them all).
    #[error("line of {len} bytes exceeds the maximum of {max} bytes")]
    LineTooLong { len: usize, max: usize },
    /// The line does not start with `$` (`found` is its first byte).
    #[error("line starts with byte 0x{found:02X}, not '$'")]
    NoLeadingDollar { found: u8 },
    /// A byte of 0x80 or above, at byte `index` of the line.
    #[error("byte 0x{byte:02X} at index {index} is not ASCII")]
    NonAscii { index: usize, byte: u8 },
    /// A control character (below 0x20, or DEL) inside the line.
    #[error("control character 0x{byte:02X} at index {index}")]
    ControlCharacter { index: usize, byte: u8 },
    /// A `$` or `*` inside the sentence body, where NMEA 0183 reserves them for the framing.
    #[error("reserved character '{}' at index {index} inside the sentence", char::from(*byte))]
    ReservedCharacter { index: usize, byte: u8 },
    /// No `*hh` at the end of the line.
    #[error("no '*hh' checksum")]
    MissingChecksum,
    /// Something other than two hex digits after the `*`.
    #[error("checksum {text:?} is not two hex digits")]
    MalformedChecksum { text: String },
    /// The line's checksum is not the XOR of the body. `expected` is what the body gives,
    /// `found` what the line says.
    #[error("bad checksum: the body gives {expected:02X}, the line says {found:02X}")]
    BadChecksum { expected: u8, found: u8 },
    /// A field the sentence needs is absent or empty.
    #[error("${sentence}: missing field `{field}`")]
    MissingField {
        sentence: &'static str,
        field: &'static str,
    },
    /// A numeric field that is not a plain decimal number (no exponents, no `inf`/`nan`).
    #[error("${sentence}: field `{field}` is not a number: {text:?}")]
    NotANumber {
        sentence: &'static str,
        field: &'static str,
        text: String,
    },
    /// A field whose text is well formed but not one of the values the field allows: a
    /// hemisphere other than N/S, a time of 25 h, a flag other than 0/1, a latitude beyond
    /// 90°, a number beyond [`MAX_MAGNITUDE`](crate::MAX_MAGNITUDE).
    #[error("${sentence}: field `{field}` has a value it does not allow: {text:?}")]
    BadValue {
        sentence: &'static str,
        field: &'static str,
        text: String,
    },
}

impl SentenceError {
    pub(crate) fn too_long(len: usize) -> Self {
        SentenceError::LineTooLong {
            len,
            max: MAX_LINE_LEN,
        }
    }
}

/// Why a value could not be written as a sentence.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatError {
    /// `$OMSTART` with an empty mission name (FRONTSEAT.md: "never with an empty name").
    #[error("$OMSTART needs a mission name")]
    EmptyMission,
    /// A NaN or infinite number.
    #[error("field `{field}` is not finite ({value})")]
    NotFinite { field: &'static str, value: f64 },
    /// A number outside what the field can carry (a latitude beyond 90°, a magnitude beyond
    /// [`MAX_MAGNITUDE`](crate::MAX_MAGNITUDE), a time of day beyond 23:59:60.99).
    #[error("field `{field}` is out of range ({value})")]
    OutOfRange { field: &'static str, value: f64 },
    /// Text that is not printable ASCII, or contains `,`, `*` or `$`, which would break the
    /// framing.
    #[error("field `{field}` cannot be sent as a sentence field: {text:?}")]
    BadText { field: &'static str, text: String },
    /// The sentence would be longer than [`MAX_LINE_LEN`] bytes (line end not counted).
    #[error("sentence of {len} bytes exceeds the maximum of {max} bytes")]
    LineTooLong { len: usize, max: usize },
}
