//! The typed sentences of both directions, [`parse`] and [`format`].

mod command;
mod compass;
mod osi;
mod rmc;

pub use command::{OmStart, OmStop, Oms, Osd};
pub use compass::Compass;
pub use osi::Osi;
pub use rmc::{Rmc, RmcDate, RmcStatus, UtcTime};

use crate::error::{FormatError, SentenceError};
use crate::frame::unframe;

/// A sentence of the Iver 2 link, either direction (FRONTSEAT.md, tables "Backseat -> front
/// seat" and "Front seat -> backseat").
#[derive(Debug, Clone, PartialEq)]
pub enum Sentence {
    /// `$OSD`: backseat data request.
    Osd(Osd),
    /// `$OMS`: backseat remote-helm command.
    Oms(Oms),
    /// `$OMSTART`: backseat mission start.
    OmStart(OmStart),
    /// `$OMSTOP`: backseat mission stop.
    OmStop(OmStop),
    /// `$OSI`: front-seat vehicle state.
    Osi(Osi),
    /// `$C…`: front-seat compass line.
    Compass(Compass),
    /// `$GPRMC`: front-seat GPS fix.
    Rmc(Rmc),
}

impl Sentence {
    /// The sentence's name as the tables write it (`"OSI"`, `"C"`, `"RMC"`).
    pub fn name(&self) -> &'static str {
        match self {
            Sentence::Osd(_) => "OSD",
            Sentence::Oms(_) => "OMS",
            Sentence::OmStart(_) => "OMSTART",
            Sentence::OmStop(_) => "OMSTOP",
            Sentence::Osi(_) => "OSI",
            Sentence::Compass(_) => "C",
            Sentence::Rmc(_) => "RMC",
        }
    }

    /// The exact line: `$`, body, `*HH`, `\r\n`.
    pub fn to_line(&self) -> Result<String, FormatError> {
        match self {
            Sentence::Osd(s) => s.to_line(),
            Sentence::Oms(s) => s.to_line(),
            Sentence::OmStart(s) => s.to_line(),
            Sentence::OmStop(s) => s.to_line(),
            Sentence::Osi(s) => s.to_line(),
            Sentence::Compass(s) => s.to_line(),
            Sentence::Rmc(s) => s.to_line(),
        }
    }
}

macro_rules! from_sentence {
    ($($t:ident),*) => {$(
        impl From<$t> for Sentence {
            fn from(s: $t) -> Self {
                Sentence::$t(s)
            }
        }
    )*};
}
from_sentence!(Osd, Oms, OmStart, OmStop, Osi, Compass, Rmc);

/// What a line held.
#[derive(Debug, Clone, PartialEq)]
pub enum Parsed {
    Sentence(Sentence),
    /// A well-formed sentence this crate does not type (other NMEA, replies, debug text in
    /// sentence form): FRONTSEAT.md says ignore it and count it. `talker` is the body up to
    /// its first comma (`GPGGA`, `ODVL`).
    Ignored {
        talker: String,
    },
}

/// Reads one line (with or without its line end) as a sentence.
///
/// Never panics. A line that is not a well-formed sentence is an error; a well-formed one of
/// a talker this crate does not know is [`Parsed::Ignored`]. Fields after the last one a
/// sentence defines are ignored (a later firmware may add some).
pub fn parse(line: impl AsRef<[u8]>) -> Result<Parsed, SentenceError> {
    let body = unframe(line.as_ref())?;
    let (talker, rest) = match body.split_once(',') {
        Some((talker, rest)) => (talker, Some(rest)),
        None => (body, None),
    };
    let sentence = match talker {
        "" => {
            return Err(SentenceError::MissingField {
                sentence: "",
                field: "talker",
            });
        }
        "OSD" => Osd::parse_fields(rest)?.into(),
        "OMS" => Oms::parse_fields(rest)?.into(),
        "OMSTART" => OmStart::parse_fields(rest)?.into(),
        "OMSTOP" => OmStop::parse_fields(rest)?.into(),
        "OSI" => Osi::parse_fields(rest)?.into(),
        t if rmc::is_rmc(t) => Rmc::parse_fields(t, rest)?.into(),
        t if compass::is_compass(t) => Compass::parse_body(body)?.into(),
        t => {
            return Ok(Parsed::Ignored {
                talker: t.to_owned(),
            });
        }
    };
    Ok(Parsed::Sentence(sentence))
}

/// The exact line of a sentence (the same as [`Sentence::to_line`]).
pub fn format(sentence: &Sentence) -> Result<String, FormatError> {
    sentence.to_line()
}

#[cfg(test)]
mod tests;
