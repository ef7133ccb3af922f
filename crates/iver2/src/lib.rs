//! The Iver 2 front-seat serial protocol (OceanServer "Remote Helm", as the public backseat
//! drivers use it; `shared/iver2/FRONTSEAT.md`): lines <-> typed sentences, no I/O.
//!
//! Both sides of the link use it: the backseat writes [`Osd`], [`Oms`], [`OmStart`],
//! [`OmStop`] and reads [`Osi`], [`Compass`], [`Rmc`]; a simulated front seat does the
//! reverse. Every sentence parses and formats.
//!
//! - [`LineReader`] cuts a byte stream into lines in bounded memory ([`MAX_LINE_LEN`]);
//! - [`parse`] checks a line's framing and checksum ([`unframe`]) and types it as a
//!   [`Sentence`], or [`Parsed::Ignored`] for a well-formed sentence of another talker;
//! - [`Sentence::to_line`] (or [`format`]) writes the exact line, checksum and `\r\n` included.
//!
//! Values are SI with the unit in the field name (`depth_m`, `speed_mps`), angles in degrees
//! (`heading_deg`) as MOOS uses them; the wire's knots and feet are converted here, once
//! ([`units`]). Each sentence type documents the precision it is written with; a written line
//! reads back to values within half its last decimal, and writing those gives the same line.

#![forbid(unsafe_code)]

mod error;
mod field;
mod frame;
mod mode;
mod reader;
mod sentence;
pub mod units;

pub use error::{FormatError, SentenceError};
pub use field::MAX_MAGNITUDE;
pub use frame::{MAX_LINE_LEN, checksum, frame, unframe};
pub use mode::{FrontSeatState, Mode};
pub use reader::LineReader;
pub use sentence::{
    Compass, OmStart, OmStop, Oms, Osd, Osi, Parsed, Rmc, RmcDate, RmcStatus, Sentence, UtcTime,
    format, parse,
};
