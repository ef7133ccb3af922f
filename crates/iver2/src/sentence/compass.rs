//! The OceanServer compass line `$C<hdg>P<pitch>R<roll>T<temp>D<depth>` (FRONTSEAT.md, table
//! "Front seat -> backseat"). It has no comma: the body is split on the letters C, P, R, T, D.

use crate::error::{FormatError, SentenceError};
use crate::field::{Fields, Writer, push_angle, push_fixed};
use crate::units::{feet_to_m, m_to_feet};

/// The compass line, e.g. `$C82.8P-3.89R-2.63T20.3D3.2*78`. goby takes roll and pitch from
/// it, and its arrival as "the front seat is providing data".
///
/// Written with the precisions of FRONTSEAT.md's example, so that line reads and writes back
/// byte for byte: heading 1 decimal in `[0, 360)`, pitch and roll 2, temperature 1, depth 1
/// decimal of a foot.
#[derive(Debug, Clone, PartialEq)]
pub struct Compass {
    pub heading_deg: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    pub temperature_c: f64,
    /// Positive down (feet on the wire).
    pub depth_m: f64,
}

/// Is this talker (the body up to its first comma) a compass line: `C` then only the
/// characters of the compass's numbers and letters? `$CDDSC` (another NMEA talker) is not.
pub(crate) fn is_compass(talker: &str) -> bool {
    match talker.strip_prefix('C') {
        Some(rest) => rest
            .bytes()
            .all(|b| b.is_ascii_digit() || b"+-.PRTD".contains(&b)),
        None => false,
    }
}

impl Compass {
    pub fn to_line(&self) -> Result<String, FormatError> {
        let mut w = Writer::new("C");
        push_angle(&mut w.out, "heading", self.heading_deg, 1)?;
        w.out.push('P');
        push_fixed(&mut w.out, "pitch", self.pitch_deg, 2)?;
        w.out.push('R');
        push_fixed(&mut w.out, "roll", self.roll_deg, 2)?;
        w.out.push('T');
        push_fixed(&mut w.out, "temperature", self.temperature_c, 1)?;
        w.out.push('D');
        push_fixed(&mut w.out, "depth", m_to_feet(self.depth_m), 1)?;
        w.finish()
    }

    /// `body` is the whole body, starting with `C`.
    pub(crate) fn parse_body(body: &str) -> Result<Self, SentenceError> {
        const FIELDS: [&str; 5] = ["heading", "pitch", "roll", "temperature", "depth"];
        let f = Fields::new("C", None);
        let mut texts = [""; 5];
        let mut rest = body.strip_prefix('C').unwrap_or(body);
        for (i, letter) in ['P', 'R', 'T', 'D'].into_iter().enumerate() {
            let (before, after) = rest
                .split_once(letter)
                .ok_or_else(|| f.missing(FIELDS[i + 1]))?;
            texts[i] = before;
            rest = after;
        }
        texts[4] = rest;
        let mut values = [0.0; 5];
        for (i, text) in texts.into_iter().enumerate() {
            if text.is_empty() {
                return Err(f.missing(FIELDS[i]));
            }
            values[i] = f.number_of(FIELDS[i], text)?;
        }
        let [heading_deg, pitch_deg, roll_deg, temperature_c, depth_ft] = values;
        Ok(Compass {
            heading_deg,
            pitch_deg,
            roll_deg,
            temperature_c,
            depth_m: feet_to_m(depth_ft),
        })
    }
}
