//! iIver2's configuration block: every key with its units and default.

use std::path::PathBuf;

use moos_geodesy::Geodesy;
use moos_lite::mission::{Block, Entry, Mission, MissionError};

pub const KEYS: &[&str] = &[
    "port",
    "baud",
    "request_rate",
    "request",
    "command_rate",
    "command_timeout",
    "oms_timeout",
    "max_pitch",
    "depth",
    "max_depth",
    "stale_time",
    "projection",
    "raw_traffic",
    "reconnect_max",
    "envelope_timeout",
];

pub const EXAMPLE: &str = r#"ProcessConfig = iIver2
{
  AppTick         = 20             // Hz of MOOS time: NAV_* are published as the lines arrive
  port            = /dev/ttyS1     // the front seat's serial line, or tcp:HOST:PORT (ser2net)
  baud            = 19200          // 8N1
  request_rate    = 5              // Hz: $OSD data requests
  request         = GCSP           // the reports asked for in $OSD: GPS, compass, state, P
  command_rate    = 5              // Hz: $OMS commands at most (and a new DESIRED_* at once)
  command_timeout = 1.0            // s: a DESIRED_* older than this is stale; nothing is sent
  oms_timeout     = 5              // s: the timeout in each $OMS; the front seat takes over then
  max_pitch       = 45             // deg: in each $OMS
  depth           = 0              // m: the depth sent while no DESIRED_DEPTH has arrived
  max_depth       = 100            // m: no $OMS deeper, whatever DESIRED_DEPTH says (counted); the
                                   //   Iver 2's rated depth
  stale_time      = 1.0            // s: no $OSI or compass line for this long: NAV_* stop
  projection      = utm            // utm (CMOOSGeodesy's default) | grid
  raw_traffic     = false          // true: post every line as IVER_RAW_IN / IVER_RAW_OUT
  reconnect_max   = 5              // s: the longest wait between two attempts to reopen the line
  envelope_timeout = 0             // s: once an ENVELOPE_STATE has been heard, no new one for this
                                   //   long (pSafetyEnvelope died) is a breach: the safe state
                                   //   (0 = off)
}"#;

pub const INTERFACE: &str = r#"iIver2 — interface (the Iver 2 front seat, OceanServer UVC "Remote Helm")

Subscribes:
  DESIRED_HEADING       double  deg        compass heading command (0 = north, clockwise)
  DESIRED_SPEED         double  m/s        speed command (sent in knots)
  DESIRED_DEPTH         double  m          depth command, positive down (sent in feet)
  MOOS_MANUAL_OVERRIDE  string  true/false true: nothing is sent
  IVER_MISSION          string  start,name=<mission> | stop   ($OMSTART / $OMSTOP); a stop during
                                           a breach also holds every $OMS until ENVELOPE_STATE = ok
  ENVELOPE_STATE        string  ok | breach,reason=<r>   pSafetyEnvelope's state: from a breach
                                           until ok, every DESIRED_* is ignored (counted) and the
                                           envelope's safe state is sent; with envelope_timeout,
                                           its silence is a breach too
  ENVELOPE_SPEED        double  m/s        the safe state's speed (while fresh; else 0)
  ENVELOPE_DEPTH        double  m          the safe state's depth (while fresh; else 0)
  ENVELOPE_HEADING      double  deg        the safe state's heading (while fresh; else the
                                           front seat's current heading)

Publishes (from $OSI and the compass line):
  NAV_X, NAV_Y          double  m          from LatOrigin/LongOrigin (CMOOSGeodesy, utm or grid)
  NAV_LAT, NAV_LONG     double  deg
  NAV_HEADING           double  deg        true heading, $OSI field 14, in [0, 360)
  NAV_SPEED             double  m/s        over ground
  NAV_DEPTH             double  m          positive down, $OSI field 15
  NAV_Z                 double  m          -NAV_DEPTH
  NAV_ALTITUDE          double  m          altimeter, $OSI field 9
  NAV_PITCH, NAV_ROLL   double  rad        from the compass line (MOOS-IvP's units: radians, nose up
                                           and starboard down positive)
  GPS_UPDATE_RECEIVED   double  s          MOOS time of a valid $GPRMC (at most once a second): a
                                           surface fix (void under water)
  NAV_YAW_RATE          double  deg/s      from successive headings, clockwise positive
  IVER_MODE             string  letter,name   e.g. N,normal
  IVER_STATE            string  not_connected | not_providing_data | idle |
                                front_seat_in_control | accepting_commands
  IVER_RAW_IN/OUT       string  every line, with raw_traffic = true
"#;

/// Where the front seat's line is.
#[derive(Debug, Clone, PartialEq)]
pub enum Port {
    /// A serial device (or a symlink to one, as the simulated front seat makes).
    Serial(PathBuf),
    /// A serial-over-IP bridge (ser2net): `tcp:HOST:PORT`.
    Tcp(String, u16),
}

impl std::fmt::Display for Port {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Port::Serial(p) => write!(f, "{}", p.display()),
            Port::Tcp(h, p) => write!(f, "tcp:{h}:{p}"),
        }
    }
}

/// The two conversions of CMOOSGeodesy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Projection {
    Utm,
    Grid,
}

#[derive(Debug, Clone)]
pub struct IverConfig {
    pub port: Port,
    pub baud: u32,
    /// Hz of MOOS time.
    pub request_rate: f64,
    /// The letters of `$OSD` (`GCSP`).
    pub request: String,
    /// Hz of MOOS time.
    pub command_rate: f64,
    /// s of MOOS time.
    pub command_timeout: f64,
    /// s, the `$OMS` timeout field.
    pub oms_timeout: u32,
    /// deg.
    pub max_pitch: f64,
    /// m, sent while no DESIRED_DEPTH has come.
    pub depth: f64,
    /// m: no `$OMS` deeper.
    pub max_depth: f64,
    /// s of MOOS time.
    pub stale_time: f64,
    pub projection: Projection,
    pub raw_traffic: bool,
    /// s (wall): the longest back-off between attempts to reopen the line.
    pub reconnect_max: f64,
    /// s of MOOS time: the envelope's silence that is a breach (0: off).
    pub envelope_timeout: f64,
    /// LatOrigin/LongOrigin.
    pub geodesy: Geodesy,
}

fn origin(mission: &Mission, key: &str) -> Result<f64, MissionError> {
    match mission.global(key) {
        Some(e) => e.as_f64(),
        None => Err(MissionError::BadValue {
            at: moos_lite::mission::Location {
                file: mission.path.clone(),
                line: 1,
            },
            key: key.into(),
            value: String::new(),
            expected: "a global LatOrigin and LongOrigin (degrees)".into(),
            hint: "iIver2 turns the front seat's latitude and longitude into NAV_X/NAV_Y about them: add `LatOrigin = 43.8253` and `LongOrigin = -70.3304`".into(),
        }),
    }
}

fn parse_port(e: &Entry) -> Result<Port, MissionError> {
    let v = e.value.trim();
    if let Some(rest) = v.strip_prefix("tcp:") {
        let (host, port) = rest.rsplit_once(':').ok_or_else(|| {
            e.bad_value(
                "tcp:HOST:PORT",
                "e.g. port = tcp:192.168.1.20:2001 (ser2net)",
            )
        })?;
        let port: u16 = port.parse().ok().filter(|p| *p > 0).ok_or_else(|| {
            e.bad_value(
                "tcp:HOST:PORT with a port 1-65535",
                "e.g. tcp:localhost:2001",
            )
        })?;
        if host.is_empty() {
            return Err(e.bad_value("tcp:HOST:PORT", "name the host, e.g. tcp:localhost:2001"));
        }
        return Ok(Port::Tcp(host.to_string(), port));
    }
    if v.is_empty() {
        return Err(e.bad_value("a serial device or tcp:HOST:PORT", "port = /dev/ttyS1"));
    }
    Ok(Port::Serial(PathBuf::from(v)))
}

impl IverConfig {
    pub fn from_block(block: &Block, mission: &Mission) -> Result<IverConfig, MissionError> {
        let port = match block.get("port") {
            Some(e) => parse_port(e)?,
            None => {
                return Err(MissionError::BadValue {
                    at: block.at.clone(),
                    key: "port".into(),
                    value: String::new(),
                    expected: "the front seat's serial line".into(),
                    hint: "add `port = /dev/ttyS1` (or tcp:HOST:PORT) to the block".into(),
                });
            }
        };
        let lat0 = origin(mission, "LatOrigin")?;
        let lon0 = origin(mission, "LongOrigin")?;
        let geodesy = Geodesy::new(lat0, lon0).map_err(|err| {
            let e = mission.global("LatOrigin").expect("read above");
            e.bad_value(
                "a latitude and longitude MOOS can convert about",
                &err.to_string(),
            )
        })?;
        let baud = block.app_number(
            "iIver2",
            "baud",
            19200.0,
            |v| v >= 50.0 && v.fract() == 0.0,
            "a baud rate such as 19200",
        )? as u32;
        let rate = |k: &str, d: f64| {
            block.app_number(
                "iIver2",
                k,
                d,
                |v| v > 0.0 && v <= 100.0,
                "a rate in Hz between 0 and 100",
            )
        };
        let request = match block.get("request") {
            Some(e) => {
                let r = e.value.trim().to_string();
                if r.is_empty() || r.len() > 8 || !r.chars().all(|c| c.is_ascii_alphanumeric()) {
                    return Err(e.bad_value(
                        "1 to 8 letters naming the reports, e.g. GCSP",
                        "request = GCSP ($OSD,G,C,S,P,,,,)",
                    ));
                }
                r
            }
            None => "GCSP".into(),
        };
        let oms_timeout = block.app_number(
            "iIver2",
            "oms_timeout",
            5.0,
            |v| (1.0..=3600.0).contains(&v) && v.fract() == 0.0,
            "whole seconds between 1 and 3600",
        )? as u32;
        let projection = match block.get("projection") {
            None => Projection::Utm,
            Some(e) if e.value.eq_ignore_ascii_case("utm") => Projection::Utm,
            Some(e) if e.value.eq_ignore_ascii_case("grid") => Projection::Grid,
            Some(e) => {
                return Err(e.bad_value("utm or grid", "projection = utm, as MOOS-IvP's apps"));
            }
        };
        Ok(IverConfig {
            port,
            baud,
            request_rate: rate("request_rate", 5.0)?,
            request,
            command_rate: rate("command_rate", 5.0)?,
            command_timeout: block.app_number(
                "iIver2",
                "command_timeout",
                1.0,
                |v| v > 0.0,
                "a positive number of seconds",
            )?,
            oms_timeout,
            max_pitch: block.app_number(
                "iIver2",
                "max_pitch",
                45.0,
                |v| (0.0..=90.0).contains(&v),
                "degrees between 0 and 90",
            )?,
            depth: block.app_number(
                "iIver2",
                "depth",
                0.0,
                |v| (0.0..=6000.0).contains(&v),
                "metres, 0 or more",
            )?,
            max_depth: block.app_number(
                "iIver2",
                "max_depth",
                100.0,
                |v| v > 0.0 && v <= 6000.0,
                "metres above 0",
            )?,
            stale_time: block.app_number(
                "iIver2",
                "stale_time",
                1.0,
                |v| v > 0.0,
                "a positive number of seconds",
            )?,
            projection,
            raw_traffic: block.get_bool("raw_traffic")?.unwrap_or(false),
            reconnect_max: block.app_number(
                "iIver2",
                "reconnect_max",
                5.0,
                |v| v >= 0.1,
                "seconds, at least 0.1",
            )?,
            envelope_timeout: block.app_number(
                "iIver2",
                "envelope_timeout",
                0.0,
                |v| v >= 0.0,
                "seconds, 0 (off) or more",
            )?,
            geodesy,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(block: &str) -> Result<IverConfig, MissionError> {
        let text = format!(
            "LatOrigin = 43.8253\nLongOrigin = -70.3304\nProcessConfig = iIver2\n{{\n{block}\n}}\n"
        );
        let m = Mission::parse(&text, "m.moos").unwrap();
        IverConfig::from_block(m.block("iIver2").unwrap(), &m)
    }

    #[test]
    fn defaults_and_ports() {
        let c = cfg("port = /dev/ttyS1").unwrap();
        assert_eq!(c.port, Port::Serial("/dev/ttyS1".into()));
        assert_eq!((c.baud, c.request_rate, c.command_rate), (19200, 5.0, 5.0));
        assert_eq!((c.oms_timeout, c.max_pitch, c.stale_time), (5, 45.0, 1.0));
        assert_eq!(c.projection, Projection::Utm);
        let c = cfg("port = tcp:192.168.1.20:2001\nprojection = grid").unwrap();
        assert_eq!(c.port, Port::Tcp("192.168.1.20".into(), 2001));
        assert_eq!(c.projection, Projection::Grid);
    }

    #[test]
    fn bad_lines_are_named() {
        for (block, line) in [
            ("", 3),
            ("port = tcp:nohost", 5),
            ("port = /dev/ttyS1\nbaud = fast", 6),
            ("port = /dev/ttyS1\noms_timeout = 2.5", 6),
            ("port = /dev/ttyS1\ncommand_rate = 0", 6),
            ("port = /dev/ttyS1\nprojection = mercator", 6),
            ("port = /dev/ttyS1\nrequest = G,C", 6),
            ("port = /dev/ttyS1\nenvelope_timeout = -1", 6),
            ("port = /dev/ttyS1\nenvelope_timeout = nan", 6),
        ] {
            let e = cfg(block).unwrap_err();
            assert_eq!(e.location().unwrap().line, line, "{block}: {e}");
        }
        let m = Mission::parse("ProcessConfig = iIver2\n{\nport = /dev/x\n}\n", "m.moos").unwrap();
        let e = IverConfig::from_block(m.block("iIver2").unwrap(), &m).unwrap_err();
        assert!(e.to_string().contains("LatOrigin"), "{e}");
    }
}
