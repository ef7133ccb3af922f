//! The front seat's block: `ProcessConfig = iver2-frontseat` (or the run name it is started
//! with). Every key has a unit and a default; errors name the file, the line and the key.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;

use auv_sim::{DynamicsParams, Vehicle};
use dcf_moos::LabeledObstacle;
use dcf_moos::vehicle_block::{
    self, StartPos, VEHICLE_KEYS, geodesy_about, load_obstacle_file, positive, read_dynamics,
    read_sample_time, read_start_pos,
};
use moos_geodesy::Geodesy;
use moos_lite::ivp::parse_kv;
use moos_lite::mission::{Block, Entry, Mission, MissionError};

use crate::faults::{FaultKind, ScheduledFault};

/// The program's name, and the default run name (the block read).
pub const NAME: &str = "iver2-frontseat";

/// The water's depth \[m\] when the block gives no seabed: the altimeter always has a bottom.
pub const DEFAULT_WATER_DEPTH: f64 = 30.0;

/// The keys of the front seat's own (the vehicle keys, shared with uSimAUV, are added).
const OWN_KEYS: &[&str] = &[
    "link",
    "baud",
    "heading_gain",
    "mode",
    "on_oms_timeout",
    "seed",
    "garble_fraction",
    "bad_checksum_fraction",
    "silence",
    "mode_change",
    "drop_link",
    "StrictConfig",
];

/// Every key the block may hold.
pub fn keys() -> Vec<&'static str> {
    OWN_KEYS.iter().chain(VEHICLE_KEYS).copied().collect()
}

pub const EXAMPLE: &str = r#"// Globals the front seat reads: LatOrigin and LongOrigin (required: $OSI and $GPRMC carry
// latitude and longitude), MOOSTimeWarp (its clock runs at wall time x warp).
ProcessConfig = iver2-frontseat
{
  // The line to the backseat (iIver2), one of:
  //   pty:PATH        a pseudo-terminal pair opened here; PATH is kept a symlink to its slave
  //                   (/dev/pts/N), made again after every drop: iIver2's `port` names PATH
  //   serial:DEVICE   a real serial device (the far end of a hardware-in-the-loop cable)
  //   tcp:PORT        listen on 127.0.0.1:PORT, one backseat at a time (tcp:ADDR:PORT for another
  //                   address)
  link = pty:/tmp/iver2/ttyIver2
  baud = 19200                 // 8N1; on a pty, a backseat whose end is at another speed reads noise

  start_pos = x=0, y=0, heading=90, speed=0, depth=0   // m, m, compass deg, m/s, m (local, about the origin)

  // The vehicle: uSimAUV's keys and defaults (Table I and III)
  sample_time = 0.1            // s of its clock per dynamics step (exact ZOH)
  t_v = 0.288                  // s, surge-speed lag time constant
  zeta_v = 0.622
  t_w = 0.341                  // s, yaw-rate lag time constant
  zeta_w = 0.470
  max_speed     = 3.0          // kt (0 .. max; no backing up)
  max_accel     = 1.5          // kt/s
  max_yaw_rate  = 38           // deg/s
  max_yaw_accel = 16           // deg/s^2
  steerage_speed = 0           // m/s: below it the yaw rate is bounded by max_yaw_rate x speed / steerage_speed
                               // (fins or a rudder turn the vehicle only while it makes way); 0: it turns
                               // on the spot, as the paper's model does

  // The Iver's inner loops
  heading_gain        = 1.0    // 1/s: $OMS heading -> yaw-rate command (P loop, error wrapped to
                               // +-180 deg, within max_yaw_rate; the yaw lag adds max_yaw_accel)
  // The depth loop, uSimAUV's keys (assumptions, docs/water-column.md): the $OMS depth is
  // followed at a rate within speed x sin(pitch) (the lower of max_pitch and the $OMS's) and
  // max_depth_rate; stopped, the vehicle rises at buoyancy_rate
  max_pitch           = 20     // deg
  max_depth_rate      = 0.5    // m/s
  depth_time_constant = 3      // s
  buoyancy_rate       = 0.025  // m/s
  // The seabed, uSimAUV's keys: the altimeter ($OSI field 9) reads the height above it (or
  // above a rock's top below). water_depth = 30, or with seabed_slope = x=, y=, or
  // bathymetry = seabed.asc; without any, flat at 30 m
  water_depth         = 30     // m
  // Under water: $GPRMC is void (no fix) deeper than gps_depth, and $OSI's position dead-
  // reckons with drift_rate until a fix gps_fix_time after coming up
  gps_depth    = 0.5           // m
  gps_fix_time = 1             // s
  altitude_sigma = 0           // m: white noise on the altimeter

  mode = N                     // the $OSI mode at start: N normal, S stopped, P parking, M manual,
                               // mP manual parking, A servo, W mission (other letters are sent as
                               // they are). $OMSTART -> N, $OMSTOP -> S; $OMS is ignored (counted)
                               // in S, P and unknown modes
  on_oms_timeout = stop        // when an $OMS's timeout runs out without a new one:
                               //   stop: speed 0, hold the heading it has, rise to the surface
                               //   hold: keep the last heading, speed and depth
                               // (each expiry is logged once)

  // Real water, uSimAUV's keys (all 0 by default: perfect). $OSI, the compass line and
  // $GPRMC carry the disturbed navigation; the trajectory file keeps the truth.
  current_east  = 0            // m/s: the current's constant part, moving the vehicle over
  current_north = 0            //   the ground
  current_sigma = 0            // m/s per axis: its slow random variation (Gauss-Markov)
  current_tau   = 60           // s: the variation's correlation time
  position_sigma    = 0        // m per axis: white noise on the reported position (GPS-like)
  drift_rate        = 0        // m/sqrt(s) per axis: dead-reckoning drift of the position
  heading_sigma_deg = 0        // deg: white noise on the reported heading
  disturbance_seed  = 1        // their draws: the same seed repeats them

  obstacle_file   = obstacles.txt          // optional: the trajectory's clearance column
  trajectory_file = out/trajectory.csv     // optional: uSimAUV's layout
                                           // (t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance)

  // Fault injection (times in s of its clock since it started; each fault is logged)
  seed = 1                     // of the deterministic generator behind the fractions
  garble_fraction       = 0    // 0..1: sentences sent with one byte changed (checksum fails)
  bad_checksum_fraction = 0    // 0..1: sentences sent with a wrong checksum
  silence     = at=20, for=5   // answers nothing in the window (still obeys commands); repeatable
  mode_change = at=30, mode=M  // the mode becomes M at that time; repeatable
  drop_link   = at=40, for=2   // closes the link (pty: a new one after `for` s; tcp: drops the
                               // client); repeatable
}"#;

/// The line to the backseat.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkSpec {
    /// A pseudo-terminal pair; the path is the symlink to its slave.
    Pty(PathBuf),
    /// A real serial device.
    Serial { device: PathBuf, baud: u32 },
    /// A TCP listener, one client at a time.
    Tcp(SocketAddr),
}

impl std::fmt::Display for LinkSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkSpec::Pty(p) => write!(f, "pty:{}", p.display()),
            LinkSpec::Serial { device, baud } => {
                write!(f, "serial:{} at {baud} baud", device.display())
            }
            LinkSpec::Tcp(a) => write!(f, "tcp:{a}"),
        }
    }
}

/// What an `$OMS` whose timeout ran out leaves the vehicle doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnTimeout {
    /// Speed 0, the heading it has, depth 0 (an Iver with its thruster off floats up).
    Stop,
    /// The last command's heading, speed and depth, until a new command or a mode change.
    Hold,
}

/// The block, read and checked.
#[derive(Debug, Clone)]
pub struct FrontSeatConfig {
    pub link: LinkSpec,
    /// The line's speed (`baud`): a serial device's, and on a pty the speed the backseat's end
    /// must be set to for the two to understand each other.
    pub baud: u32,
    pub start: StartPos,
    pub sample_time: f64,
    pub dynamics: DynamicsParams,
    /// 1/s.
    pub heading_gain: f64,
    /// The depth loop (uSimAUV's keys and defaults).
    pub depth: auv_sim::DepthParams,
    /// The seabed (uSimAUV's keys; without any, flat at [`DEFAULT_WATER_DEPTH`]): the
    /// altimeter reads the height above it, or above a rock's top below.
    pub seabed: auv_sim::Seabed,
    /// The `$OSI` mode field at start, e.g. `N`, `mP`.
    pub mode: String,
    pub on_oms_timeout: OnTimeout,
    pub obstacle_file: Option<(PathBuf, Entry)>,
    pub trajectory_file: Option<PathBuf>,
    /// LatOrigin, LongOrigin.
    pub origin: (f64, f64),
    /// MOOSTimeWarp.
    pub time_warp: f64,
    pub seed: u64,
    pub garble_fraction: f64,
    pub bad_checksum_fraction: f64,
    pub faults: Vec<ScheduledFault>,
    /// The water and the navigation's errors (uSimAUV's keys; all zero: perfect). `$OSI`,
    /// the compass line and `$GPRMC` carry the disturbed navigation; the trajectory file keeps
    /// the truth.
    pub disturbance: auv_sim::DisturbanceParams,
}

/// Everything the front seat needs, read from the mission without creating anything: the
/// configuration, the vehicle, the obstacles and MOOS's geodesy about the origin.
#[derive(Debug, Clone)]
pub struct Setup {
    pub config: FrontSeatConfig,
    pub vehicle: Vehicle,
    pub depth_channel: auv_sim::DepthChannel,
    pub obstacles: Vec<LabeledObstacle>,
    pub geodesy: Geodesy,
    /// Unknown keys (errors instead under `StrictConfig = true`).
    pub warnings: Vec<String>,
    /// The block's run name.
    pub run_name: String,
    /// The block, for errors found later at its keys.
    pub block: Block,
}

impl Setup {
    /// Reads `mission`'s block `run_name` and checks it all (the obstacle file is read; the
    /// trajectory file and the link are not touched).
    pub fn from_mission(mission: &Mission, run_name: &str) -> Result<Setup, MissionError> {
        let block = mission.require_block(run_name)?;
        let config = FrontSeatConfig::from_block(block, mission)?;
        let strict = mission.strict_config(block)?;
        let warnings = block.check_keys(&keys(), NAME, strict)?;
        let vehicle = Vehicle::new(&config.dynamics, config.sample_time)
            .map_err(|e| vehicle_block::dynamics_error(block, e))?;
        let depth_channel = auv_sim::DepthChannel::new(config.depth, config.sample_time)
            .map_err(|e| vehicle_block::dynamics_error(block, e))?;
        let obstacles = load_obstacle_file(config.obstacle_file.as_ref())?;
        let seabed = Some(&config.seabed);
        vehicle_block::check_seabed_covers(seabed, &[config.start.position], block, "the start")?;
        let centres: Vec<dcf::Vec2> = obstacles.iter().map(|o| o.obstacle.location()).collect();
        vehicle_block::check_seabed_covers(seabed, &centres, block, "an obstacle")?;
        let geodesy =
            geodesy_about(Some(config.origin), block, mission)?.expect("an origin was given");
        Ok(Setup {
            config,
            vehicle,
            depth_channel,
            obstacles,
            geodesy,
            warnings,
            run_name: run_name.to_string(),
            block: block.clone(),
        })
    }

    /// [`Setup::from_mission`] of a mission file.
    pub fn load(path: &std::path::Path, run_name: &str) -> Result<Setup, MissionError> {
        Setup::from_mission(&Mission::load(path)?, run_name)
    }
}

/// A fraction in [0, 1], or 0.
fn fraction(block: &Block, key: &str) -> Result<f64, MissionError> {
    match block.get(key) {
        None => Ok(0.0),
        Some(e) => {
            let v = e.as_f64()?;
            if (0.0..=1.0).contains(&v) {
                Ok(v)
            } else {
                Err(e.bad_value(
                    "a fraction from 0 to 1",
                    "0.05 changes one sentence in twenty",
                ))
            }
        }
    }
}

/// A `$OSI` mode field: one to three ASCII letters.
fn mode_field(e: &Entry, text: &str) -> Result<String, MissionError> {
    if (1..=3).contains(&text.len()) && text.bytes().all(|b| b.is_ascii_alphabetic()) {
        Ok(text.to_string())
    } else {
        Err(e.bad_value(
            "a mode of $OSI field 2 (one to three letters)",
            "N normal, S stopped, P parking, M manual, mP manual parking, A servo, W mission",
        ))
    }
}

fn parse_link(e: &Entry, mission: &Mission, baud: u32) -> Result<LinkSpec, MissionError> {
    let v = e.value.trim();
    let bad = |hint: &str| e.bad_value("pty:PATH, serial:DEVICE or tcp:[ADDR:]PORT", hint);
    if let Some(p) = v.strip_prefix("pty:") {
        if p.is_empty() {
            return Err(bad("name the symlink, e.g. pty:/tmp/iver2/ttyIver2"));
        }
        return Ok(LinkSpec::Pty(mission.relative_path(p)));
    }
    if let Some(p) = v.strip_prefix("serial:") {
        if p.is_empty() {
            return Err(bad("name the device, e.g. serial:/dev/ttyUSB0"));
        }
        return Ok(LinkSpec::Serial {
            device: PathBuf::from(p),
            baud,
        });
    }
    if let Some(rest) = v.strip_prefix("tcp:") {
        let (addr, port) = match rest.rsplit_once(':') {
            Some((a, p)) => (Some(a.trim_start_matches('[').trim_end_matches(']')), p),
            None => (None, rest),
        };
        let port: u16 = port
            .parse()
            .ok()
            .filter(|p| *p > 0)
            .ok_or_else(|| bad("a port from 1 to 65535, e.g. tcp:2001"))?;
        let ip = match addr {
            None | Some("localhost") => IpAddr::V4(Ipv4Addr::LOCALHOST),
            Some(a) => a
                .parse::<IpAddr>()
                .map_err(|_| bad("an IP address, e.g. tcp:127.0.0.1:2001"))?,
        };
        return Ok(LinkSpec::Tcp(SocketAddr::new(ip, port)));
    }
    Err(bad("start with pty:, serial: or tcp:"))
}

/// `at=<s>` and one more field of a fault line.
fn fault_fields(
    e: &Entry,
    expected: &'static str,
    second: &str,
) -> Result<(f64, String), MissionError> {
    let kv = parse_kv(&e.value).map_err(|err| e.bad_value(expected, &err.to_string()))?;
    let (mut at, mut other) = (None, None);
    for (k, v) in kv {
        match k.to_ascii_lowercase().as_str() {
            "at" => {
                at = Some(
                    v.parse::<f64>()
                        .ok()
                        .filter(|t| t.is_finite() && *t >= 0.0)
                        .ok_or_else(|| {
                            e.bad_value(expected, "at= is seconds >= 0 since the start")
                        })?,
                )
            }
            k if k == second => other = Some(v),
            k => return Err(e.bad_value(expected, &format!("unknown field `{k}`"))),
        }
    }
    match (at, other) {
        (Some(at), Some(other)) => Ok((at, other)),
        _ => Err(e.bad_value(expected, &format!("give both at= and {second}="))),
    }
}

fn duration(e: &Entry, expected: &'static str, text: &str) -> Result<f64, MissionError> {
    text.parse::<f64>()
        .ok()
        .filter(|d| d.is_finite() && *d > 0.0)
        .ok_or_else(|| e.bad_value(expected, "for= is seconds > 0"))
}

fn read_faults(block: &Block) -> Result<Vec<ScheduledFault>, MissionError> {
    let mut faults = Vec::new();
    for e in block.all("silence") {
        const EXPECTED: &str = "at=<s>, for=<s>";
        let (at, d) = fault_fields(e, EXPECTED, "for")?;
        faults.push(ScheduledFault {
            at,
            kind: FaultKind::Silence {
                duration: duration(e, EXPECTED, &d)?,
            },
        });
    }
    for e in block.all("mode_change") {
        let (at, m) = fault_fields(e, "at=<s>, mode=<letters>", "mode")?;
        faults.push(ScheduledFault {
            at,
            kind: FaultKind::ModeChange {
                mode: mode_field(e, &m)?,
            },
        });
    }
    for e in block.all("drop_link") {
        const EXPECTED: &str = "at=<s>, for=<s>";
        let (at, d) = fault_fields(e, EXPECTED, "for")?;
        faults.push(ScheduledFault {
            at,
            kind: FaultKind::DropLink {
                duration: duration(e, EXPECTED, &d)?,
            },
        });
    }
    faults.sort_by(|a, b| a.at.total_cmp(&b.at));
    Ok(faults)
}

impl FrontSeatConfig {
    pub fn from_block(block: &Block, mission: &Mission) -> Result<FrontSeatConfig, MissionError> {
        let baud = match block.get("baud") {
            None => 19200,
            Some(e) => e
                .as_i64()
                .ok()
                .and_then(|b| u32::try_from(b).ok())
                .filter(|b| *b > 0)
                .ok_or_else(|| e.bad_value("a baud rate", "the Iver 2's line runs at 19200"))?,
        };
        let link = match block.get("link") {
            Some(e) => parse_link(e, mission, baud)?,
            None => LinkSpec::Pty(PathBuf::from("/tmp/iver2/ttyIver2")),
        };
        let dynamics = read_dynamics(block)?;
        let start = read_start_pos(block, &dynamics)?;
        let sample_time = read_sample_time(block)?;
        let origin = match (mission.global("LatOrigin"), mission.global("LongOrigin")) {
            (Some(lat), Some(lon)) => (lat.as_f64()?, lon.as_f64()?),
            (lat, _) => {
                let missing = if lat.is_none() {
                    "LatOrigin"
                } else {
                    "LongOrigin"
                };
                return Err(MissionError::BadValue {
                    at: block.at.clone(),
                    key: missing.into(),
                    value: String::new(),
                    expected: "set: $OSI and $GPRMC carry latitude and longitude about the mission's origin".into(),
                    hint: format!("add `{missing} = ...` at the top of {}", mission.path.display()),
                });
            }
        };
        let mode = match block.get("mode") {
            Some(e) => mode_field(e, &e.value)?,
            None => "N".to_string(),
        };
        let on_oms_timeout = match block.get("on_oms_timeout") {
            None => OnTimeout::Stop,
            Some(e) => match e.value.to_ascii_lowercase().as_str() {
                "stop" => OnTimeout::Stop,
                "hold" => OnTimeout::Hold,
                _ => return Err(e.bad_value("stop or hold", "stop sets the speed to 0")),
            },
        };
        let seed = match block.get("seed") {
            None => 1,
            Some(e) => e
                .as_i64()
                .ok()
                .and_then(|s| u64::try_from(s).ok())
                .ok_or_else(|| e.bad_value("a whole number >= 0", "seed = 1"))?,
        };
        let garble_fraction = fraction(block, "garble_fraction")?;
        let bad_checksum_fraction = fraction(block, "bad_checksum_fraction")?;
        if garble_fraction + bad_checksum_fraction > 1.0 {
            let e = block.get("bad_checksum_fraction").expect("it is above 0");
            return Err(e.bad_value(
                "a fraction that, with garble_fraction, makes at most 1",
                "each sentence is garbled or given a bad checksum, not both",
            ));
        }
        Ok(FrontSeatConfig {
            link,
            baud,
            start,
            sample_time,
            dynamics,
            heading_gain: positive(block, "heading_gain", 1.0)?,
            depth: vehicle_block::read_depth(block)?,
            seabed: vehicle_block::read_seabed(block, mission)?
                .unwrap_or(auv_sim::Seabed::Flat(DEFAULT_WATER_DEPTH)),
            mode,
            on_oms_timeout,
            obstacle_file: vehicle_block::obstacle_file(block, mission),
            trajectory_file: vehicle_block::trajectory_file(block, mission),
            origin,
            time_warp: mission.time_warp()?,
            seed,
            garble_fraction,
            bad_checksum_fraction,
            faults: read_faults(block)?,
            disturbance: vehicle_block::read_disturbance(block)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup(globals: &str, body: &str) -> Result<Setup, MissionError> {
        let text = format!("{globals}ProcessConfig = iver2-frontseat\n{{\n{body}\n}}\n");
        let m = Mission::parse(&text, "/tmp/f.moos").unwrap();
        Setup::from_mission(&m, NAME)
    }

    const ORIGIN: &str = "LatOrigin = 43.8253\nLongOrigin = -70.3304\n";

    #[test]
    fn the_example_is_the_defaults() {
        let text = format!("{ORIGIN}{EXAMPLE}");
        let text = text
            .replace("obstacle_file   = obstacles.txt", "")
            .replace("silence     = at=20, for=5", "")
            .replace("mode_change = at=30, mode=M", "")
            .replace("drop_link   = at=40, for=2", "");
        let m = Mission::parse(&text, "/tmp/f.moos").unwrap();
        let from_example = Setup::from_mission(&m, NAME).unwrap();
        assert!(
            from_example.warnings.is_empty(),
            "{:?}",
            from_example.warnings
        );
        let c = from_example.config;
        let d = setup(ORIGIN, "start_pos = x=0, y=0, heading=90, speed=0")
            .unwrap()
            .config;
        assert_eq!(c.link, d.link);
        assert_eq!(c.link, LinkSpec::Pty("/tmp/iver2/ttyIver2".into()));
        assert_eq!(c.dynamics, DynamicsParams::default());
        assert_eq!(c.dynamics, d.dynamics);
        assert_eq!(c.sample_time, 0.1);
        assert_eq!(
            (c.heading_gain, c.depth, c.seabed.clone()),
            (d.heading_gain, d.depth, d.seabed.clone())
        );
        assert_eq!((c.heading_gain, c.depth.time_constant), (1.0, 3.0));
        assert_eq!(c.seabed, auv_sim::Seabed::Flat(30.0));
        assert_eq!(c.mode, "N");
        assert_eq!(c.on_oms_timeout, OnTimeout::Stop);
        assert_eq!(
            (c.seed, c.garble_fraction, c.bad_checksum_fraction),
            (1, 0.0, 0.0)
        );
        assert_eq!(c.start, d.start);
        assert_eq!(c.origin, (43.8253, -70.3304));
        assert_eq!(c.time_warp, 1.0);
        // every key of the example is known
        for line in EXAMPLE.lines() {
            let line = line.split("//").next().unwrap().trim();
            if let Some((k, _)) = line.split_once('=') {
                let k = k.trim();
                if k != "ProcessConfig" {
                    assert!(keys().contains(&k), "{k}");
                }
            }
        }
    }

    #[test]
    fn disturbances_are_read_with_usimauv_keys() {
        let c = setup(ORIGIN, "").unwrap().config;
        assert!(!c.disturbance.is_active());
        let c = setup(
            ORIGIN,
            "current_north = 0.2\nposition_sigma = 0.3\nheading_sigma_deg = 1\ndisturbance_seed = 7",
        )
        .unwrap()
        .config;
        let d = c.disturbance;
        assert_eq!(d.current, dcf::Vec2::new(0.0, 0.2));
        assert_eq!(
            (d.position_sigma, d.heading_sigma_deg, d.seed),
            (0.3, 1.0, 7)
        );
        let e = setup(ORIGIN, "drift_rate = -1").unwrap_err().to_string();
        assert!(
            e.contains("/tmp/f.moos:5") && e.contains("drift_rate"),
            "{e}"
        );
    }

    #[test]
    fn links_and_faults() {
        let c = setup(
            ORIGIN,
            "link = tcp:2001\nsilence = at=20, for=5\nmode_change = at=30, mode=mP\ndrop_link = at=10, for=2\nsilence = at=50,for=1",
        )
        .unwrap()
        .config;
        assert_eq!(c.link, LinkSpec::Tcp("127.0.0.1:2001".parse().unwrap()));
        let at: Vec<f64> = c.faults.iter().map(|f| f.at).collect();
        assert_eq!(at, [10.0, 20.0, 30.0, 50.0]);
        assert_eq!(
            c.faults[2].kind,
            FaultKind::ModeChange { mode: "mP".into() }
        );
        let c = setup(ORIGIN, "link = tcp:0.0.0.0:2001").unwrap().config;
        assert_eq!(c.link, LinkSpec::Tcp("0.0.0.0:2001".parse().unwrap()));
        let c = setup(ORIGIN, "link = serial:/dev/ttyUSB0\nbaud = 9600")
            .unwrap()
            .config;
        assert_eq!(
            c.link,
            LinkSpec::Serial {
                device: "/dev/ttyUSB0".into(),
                baud: 9600
            }
        );
        let c = setup(ORIGIN, "link = pty:tty/iver").unwrap().config;
        assert_eq!(c.link, LinkSpec::Pty("/tmp/tty/iver".into()));
    }

    #[test]
    fn bad_values_name_file_line_and_key() {
        for (body, key) in [
            ("link = com1", "link"),
            ("link = tcp:99999", "link"),
            ("link = tcp:nohost:2001", "link"),
            ("baud = -5", "baud"),
            ("start_pos = x=1,y=zz", "start_pos"),
            ("t_v = -1", "t_v"),
            ("zeta_w = 1.5", "zeta_w"),
            ("sample_time = 5", "sample_time"),
            ("heading_gain = 0", "heading_gain"),
            ("depth_time_constant = -1", "depth_time_constant"),
            ("mode = N1", "mode"),
            ("on_oms_timeout = drift", "on_oms_timeout"),
            ("seed = -1", "seed"),
            ("garble_fraction = 1.5", "garble_fraction"),
            (
                "garble_fraction = 0.6\nbad_checksum_fraction = 0.6",
                "bad_checksum_fraction",
            ),
            ("silence = at=5", "silence"),
            ("silence = at=5, for=0", "silence"),
            ("silence = at=-1, for=2", "silence"),
            ("mode_change = at=5, mode=9", "mode_change"),
            ("drop_link = at=5, for=2, why=3", "drop_link"),
            ("StrictConfig = true\nwobble = 3", "wobble"),
        ] {
            let e = setup(ORIGIN, body).unwrap_err().to_string();
            // the block's first line is line 5
            let line = 5 + body.lines().position(|l| l.contains(key)).unwrap();
            let at = format!("/tmp/f.moos:{line}:");
            assert!(e.contains(&at) && e.contains(key), "{body}: {e}");
        }
    }

    #[test]
    fn the_origin_is_required_and_unknown_keys_warn() {
        let e = setup("LatOrigin = 43\n", "").unwrap_err().to_string();
        assert!(
            e.contains("/tmp/f.moos:2") && e.contains("LongOrigin"),
            "{e}"
        );
        let e = setup("", "").unwrap_err().to_string();
        assert!(e.contains("LatOrigin"), "{e}");
        let e = setup("LatOrigin = 95\nLongOrigin = 0\n", "")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/tmp/f.moos:1") && e.contains("LatOrigin"),
            "{e}"
        );
        let s = setup(ORIGIN, "heading_gian = 2").unwrap();
        assert_eq!(s.warnings.len(), 1);
        assert!(
            s.warnings[0].contains("did you mean `heading_gain`"),
            "{:?}",
            s.warnings
        );
    }
}
