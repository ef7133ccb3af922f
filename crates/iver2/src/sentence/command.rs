//! The backseat's sentences (FRONTSEAT.md, table "Backseat -> front seat"): `$OSD`, `$OMS`,
//! `$OMSTART`, `$OMSTOP`.

use crate::error::{FormatError, SentenceError};
use crate::field::{Fields, Writer};
use crate::units::{feet_to_m, knots_to_mps, m_to_feet, mps_to_knots};

/// `$OSD`: the data request. Each field is one letter naming a report wanted: `G` (`$GPRMC`),
/// `C` (the compass line), `S` (`$OSI`), and `P`, PeRL's `Y`, ACFR's `D`, which the sources do
/// not explain. The front seat's reports are answers to it.
///
/// Written as one field per letter, padded with empty fields to [`Osd::FIELDS`] as the drivers
/// send it: the default is `$OSD,G,C,S,P,,,,*hh`. Read back, empty fields are skipped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Osd {
    /// The requested letters, in order (ASCII letters or digits), e.g. `"GCSP"`.
    pub requests: String,
}

impl Osd {
    /// The number of fields the drivers send (four letters, four empty).
    pub const FIELDS: usize = 8;

    pub fn new(requests: &str) -> Self {
        Osd {
            requests: requests.to_owned(),
        }
    }

    /// Is the report named by `letter` requested?
    pub fn requests(&self, letter: char) -> bool {
        self.requests.contains(letter)
    }

    pub fn to_line(&self) -> Result<String, FormatError> {
        let mut w = Writer::new("OSD");
        let mut count = 0;
        for c in self.requests.chars() {
            if !c.is_ascii_alphanumeric() {
                return Err(FormatError::BadText {
                    field: "requests",
                    text: self.requests.clone(),
                });
            }
            w.out.push(',');
            w.out.push(c);
            count += 1;
        }
        for _ in count..Self::FIELDS {
            w.empty();
        }
        w.finish()
    }

    pub(crate) fn parse_fields(rest: Option<&str>) -> Result<Self, SentenceError> {
        let mut f = Fields::new("OSD", rest);
        let mut requests = String::new();
        while let Some(text) = f.raw_if_present() {
            let mut chars = text.chars();
            match (chars.next(), chars.next()) {
                (None, _) => {}
                (Some(c), None) if c.is_ascii_alphanumeric() => requests.push(c),
                _ => return Err(f.bad_value("request", text)),
            }
        }
        Ok(Osd { requests })
    }
}

impl Default for Osd {
    /// `G`, `C`, `S`, `P`: what goby sends on every loop.
    fn default() -> Self {
        Osd::new("GCSP")
    }
}

/// `$OMS,<heading>,<depth>,<max_pitch>,<speed>,<timeout>`: the "remote helm" command. The
/// front seat follows it until `timeout_s` passes without a new one, then falls back to its
/// own mission.
///
/// On the wire (FRONTSEAT.md): heading in degrees true, one decimal, in `[0, 360)` (rounded
/// first, then wrapped: 359.96 is sent as `0.0`); depth in feet, one decimal; max pitch in
/// degrees, one decimal (as goby sends it); speed in knots, one decimal; timeout in whole
/// seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Oms {
    pub heading_deg: f64,
    /// Positive down.
    pub depth_m: f64,
    pub max_pitch_deg: f64,
    pub speed_mps: f64,
    pub timeout_s: u32,
}

impl Oms {
    /// goby's default maximum pitch.
    pub const DEFAULT_MAX_PITCH_DEG: f64 = 45.0;
    /// What goby sends as the timeout.
    pub const DEFAULT_TIMEOUT_S: u32 = 5;

    /// A command with the default maximum pitch and timeout.
    pub fn new(heading_deg: f64, depth_m: f64, speed_mps: f64) -> Self {
        Oms {
            heading_deg,
            depth_m,
            max_pitch_deg: Self::DEFAULT_MAX_PITCH_DEG,
            speed_mps,
            timeout_s: Self::DEFAULT_TIMEOUT_S,
        }
    }

    pub fn to_line(&self) -> Result<String, FormatError> {
        let mut w = Writer::new("OMS");
        w.angle("heading", self.heading_deg, 1)?;
        w.fixed("depth", m_to_feet(self.depth_m), 1)?;
        w.fixed("max_pitch", self.max_pitch_deg, 1)?;
        w.fixed("speed", mps_to_knots(self.speed_mps), 1)?;
        w.whole(self.timeout_s);
        w.finish()
    }

    pub(crate) fn parse_fields(rest: Option<&str>) -> Result<Self, SentenceError> {
        let mut f = Fields::new("OMS", rest);
        Ok(Oms {
            heading_deg: f.number("heading")?,
            depth_m: feet_to_m(f.number("depth")?),
            max_pitch_deg: f.number("max_pitch")?,
            speed_mps: knots_to_mps(f.number("speed")?),
            timeout_s: f.whole("timeout")?,
        })
    }
}

/// `$OMSTART,<ign_gps>,<ign_sounder>,<ign_pressure>,<type>,<mission>,<srp>`: start a UVC
/// mission. Never with an empty mission name: writing one is [`FormatError::EmptyMission`],
/// reading one is [`SentenceError::MissingField`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OmStart {
    pub ignore_gps: bool,
    pub ignore_sounder: bool,
    pub ignore_pressure: bool,
    /// [`OmStart::NORMAL_MISSION`] for a normal mission.
    pub mission_type: u32,
    /// The UVC mission file name.
    pub mission: String,
    /// The safety-return mission; may be empty.
    pub srp_mission: String,
}

impl OmStart {
    pub const NORMAL_MISSION: u32 = 0;

    /// Start `mission` as a normal mission, nothing ignored, no safety-return mission (what
    /// goby sends).
    pub fn new(mission: &str) -> Self {
        OmStart {
            ignore_gps: false,
            ignore_sounder: false,
            ignore_pressure: false,
            mission_type: Self::NORMAL_MISSION,
            mission: mission.to_owned(),
            srp_mission: String::new(),
        }
    }

    pub fn to_line(&self) -> Result<String, FormatError> {
        if self.mission.is_empty() {
            return Err(FormatError::EmptyMission);
        }
        let mut w = Writer::new("OMSTART");
        w.flag(self.ignore_gps);
        w.flag(self.ignore_sounder);
        w.flag(self.ignore_pressure);
        w.whole(self.mission_type);
        w.text("mission", &self.mission)?;
        w.text("srp", &self.srp_mission)?;
        w.finish()
    }

    pub(crate) fn parse_fields(rest: Option<&str>) -> Result<Self, SentenceError> {
        let mut f = Fields::new("OMSTART", rest);
        Ok(OmStart {
            ignore_gps: f.flag("ign_gps")?,
            ignore_sounder: f.flag("ign_sounder")?,
            ignore_pressure: f.flag("ign_pressure")?,
            mission_type: f.whole("type")?,
            mission: f.required("mission")?.to_owned(),
            // a sender that leaves the empty safety-return field out entirely
            srp_mission: f.raw_if_present().unwrap_or("").to_owned(),
        })
    }
}

/// `$OMSTOP,0`: stop the running mission. The flag is always 0 in the drivers; another value
/// is kept as it came (a stop is never refused for its flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OmStop {
    pub flag: u32,
}

impl OmStop {
    pub fn to_line(&self) -> Result<String, FormatError> {
        let mut w = Writer::new("OMSTOP");
        w.whole(self.flag);
        w.finish()
    }

    pub(crate) fn parse_fields(rest: Option<&str>) -> Result<Self, SentenceError> {
        let mut f = Fields::new("OMSTOP", rest);
        Ok(OmStop {
            flag: f.whole("flag")?,
        })
    }
}
