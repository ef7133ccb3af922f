//! `$OSI`: the vehicle state (FRONTSEAT.md, table "Front seat -> backseat").

use crate::error::{FormatError, SentenceError};
use crate::field::{Fields, Writer};
use crate::mode::Mode;
use crate::units::{feet_to_m, knots_to_mps, m_to_feet, mps_to_knots};

/// `$OSI`, the front seat's state in answer to `$OSD` with `S`. Fields by their index after
/// the talker, as FRONTSEAT.md's table numbers them.
///
/// The fields the backseat navigates with (position, speed, altimeter, heading, depth)
/// must be present; the others may be empty. Fields after the 16th are ignored. Fields whose
/// unit the sources do not give are kept in the unit they came in, unconverted.
///
/// Written with these precisions: latitude and longitude 7 decimals (1e-7° is 1.1 cm, so
/// within 6 mm), speed 2 decimals of a knot, altimeter 1 decimal and depth 2 decimals of a
/// foot, true heading 1 decimal in `[0, 360)`, and the fields of unstated unit with as many
/// decimals as they need up to 3 (2 for the declination), so `0` stays `0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Osi {
    /// 1: fin and motor positions, as sent.
    pub fin_motor: String,
    /// 2: the mode field as sent (may be empty); [`Osi::mode`] reads its first character.
    pub mode_letters: String,
    /// 3: the next way-point's number.
    pub next_waypoint: Option<i32>,
    /// 4: latitude, decimal degrees (north positive).
    pub lat_deg: f64,
    /// 5: longitude, decimal degrees (east positive).
    pub lon_deg: f64,
    /// 6: speed over ground (knots on the wire).
    pub speed_mps: f64,
    /// 7: distance to the next way-point, in the front seat's unit (the sources do not give
    /// it).
    pub distance_to_next_waypoint: Option<f64>,
    /// 8: error code, as sent.
    pub error_code: String,
    /// 9: altitude above the bottom (feet on the wire).
    pub altimeter_m: f64,
    /// 10: park time, in the front seat's unit.
    pub park_time: Option<f64>,
    /// 11: magnetic declination, degrees.
    pub magnetic_declination_deg: Option<f64>,
    /// 12: the current UVC mission's name.
    pub mission_name: String,
    /// 13: remaining mission time, in the front seat's unit.
    pub remaining_mission_time: Option<f64>,
    /// 14: true heading, degrees.
    pub true_heading_deg: f64,
    /// 15: depth from the surface, corrected, positive down (feet on the wire).
    pub depth_m: f64,
    /// 16: is the safety-return path active (`1`/`0`)?
    pub srp_active: Option<bool>,
}

impl Osi {
    /// The mode of field 2 (FRONTSEAT.md, "Modes").
    pub fn mode(&self) -> Mode {
        Mode::from_field(&self.mode_letters)
    }

    pub fn to_line(&self) -> Result<String, FormatError> {
        if self.lat_deg.abs() > 90.0 {
            return Err(FormatError::OutOfRange {
                field: "latitude",
                value: self.lat_deg,
            });
        }
        if self.lon_deg.abs() > 180.0 {
            return Err(FormatError::OutOfRange {
                field: "longitude",
                value: self.lon_deg,
            });
        }
        let mut w = Writer::new("OSI");
        w.text("fin_motor", &self.fin_motor)?;
        w.text("mode", &self.mode_letters)?;
        w.opt_signed(self.next_waypoint);
        w.fixed("latitude", self.lat_deg, 7)?;
        w.fixed("longitude", self.lon_deg, 7)?;
        w.fixed("speed", mps_to_knots(self.speed_mps), 2)?;
        w.opt_trimmed(
            "distance_to_next_waypoint",
            self.distance_to_next_waypoint,
            3,
        )?;
        w.text("error_code", &self.error_code)?;
        w.fixed("altimeter", m_to_feet(self.altimeter_m), 1)?;
        w.opt_trimmed("park_time", self.park_time, 3)?;
        w.opt_trimmed("magnetic_declination", self.magnetic_declination_deg, 2)?;
        w.text("mission_name", &self.mission_name)?;
        w.opt_trimmed("remaining_mission_time", self.remaining_mission_time, 3)?;
        w.angle("true_heading", self.true_heading_deg, 1)?;
        w.fixed("depth", m_to_feet(self.depth_m), 2)?;
        w.opt_flag(self.srp_active);
        w.finish()
    }

    pub(crate) fn parse_fields(rest: Option<&str>) -> Result<Self, SentenceError> {
        let mut f = Fields::new("OSI", rest);
        let fin_motor = f.text("fin_motor")?;
        let mode_letters = f.text("mode")?;
        let next_waypoint = match f.raw("next_waypoint")? {
            "" => None,
            text => Some(f.signed_of("next_waypoint", text)?),
        };
        let lat_text = f.required("latitude")?;
        let lat_deg = f.number_of("latitude", lat_text)?;
        if lat_deg.abs() > 90.0 {
            return Err(f.bad_value("latitude", lat_text));
        }
        let lon_text = f.required("longitude")?;
        let lon_deg = f.number_of("longitude", lon_text)?;
        if lon_deg.abs() > 180.0 {
            return Err(f.bad_value("longitude", lon_text));
        }
        Ok(Osi {
            fin_motor,
            mode_letters,
            next_waypoint,
            lat_deg,
            lon_deg,
            speed_mps: knots_to_mps(f.number("speed")?),
            distance_to_next_waypoint: f.opt_number("distance_to_next_waypoint")?,
            error_code: f.text("error_code")?,
            altimeter_m: feet_to_m(f.number("altimeter")?),
            park_time: f.opt_number("park_time")?,
            magnetic_declination_deg: f.opt_number("magnetic_declination")?,
            mission_name: f.text("mission_name")?,
            remaining_mission_time: f.opt_number("remaining_mission_time")?,
            true_heading_deg: f.number("true_heading")?,
            depth_m: feet_to_m(f.number("depth")?),
            srp_active: f.opt_flag("srp_active")?,
        })
    }
}
