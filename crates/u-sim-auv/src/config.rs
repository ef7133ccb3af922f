//! uSimAUV's configuration block.

use std::path::PathBuf;

use auv_sim::{DepthParams, DynamicsParams, Seabed};
use dcf::{Occlusion, Vec2};
use moos_lite::mission::{Block, Entry, Mission, MissionError};

use dcf_moos::vehicle_block::{
    VEHICLE_KEYS, mission_origin, non_negative, obstacle_file, positive, read_depth,
    read_disturbance, read_dynamics, read_sample_time, read_seabed, read_start_pos,
    trajectory_file,
};

/// uSimAUV's own keys; the vehicle's ([`VEHICLE_KEYS`]) are added in [`KEYS`].
const OWN_KEYS: &[&str] = &[
    "mode",
    "sonar_range",
    "sonar_period",
    "occlusion",
    "contact_lifetime",
    "heading_control",
    "heading_gain",
    "node_report",
    "vehicle_name",
    "vehicle_type",
    "command_timeout",
    "sonar_range_sigma",
    "sonar_miss_prob",
    "sonar_false_rate",
    "sonar_false_radius",
    "sonar_vertical_beam",
    "sonar_tilt",
    "vehicle_length",
    "envelope_timeout",
];

/// Every key the block may hold: uSimAUV's own and the vehicle's.
pub static KEYS: std::sync::LazyLock<Vec<&'static str>> =
    std::sync::LazyLock::new(|| VEHICLE_KEYS.iter().chain(OWN_KEYS).copied().collect());

pub const EXAMPLE: &str = r#"ProcessConfig = uSimAUV
{
  AppTick   = 20               // Hz of MOOS time; publications per second
  mode      = dynamics         // dynamics: simulate the vehicle and its sonar (the bench);
                               // sonar_only: the sonar alone, from NAV_X/NAV_Y/NAV_HEADING on the
                               // bus (hardware in the loop); no dynamics, no NAV_*, no trajectory
  start_pos = x=0, y=0, heading=90, speed=0, depth=0   // m, m, compass deg, m/s, m

  sample_time = 0.1            // s of MOOS time per dynamics step (exact ZOH)
  // Second-order lags (eqs 17-18, Table I): T_n [s] and damping
  t_v = 0.288                  // surge-speed lag time constant
  zeta_v = 0.622
  t_w = 0.341                  // yaw-rate lag time constant
  zeta_w = 0.470
  // Saturation (Table III)
  max_speed     = 3.0          // kt (0 .. max; no backing up)
  max_accel     = 1.5          // kt/s
  max_yaw_rate  = 38           // deg/s
  max_yaw_accel = 16           // deg/s^2
  steerage_speed = 0           // m/s: below it the yaw rate is bounded by max_yaw_rate x speed / steerage_speed
                               // (fins or a rudder turn the vehicle only while it makes way); 0: it turns
                               // on the spot, as the paper's model does

  // The vertical channel: the front seat's depth loop follows DESIRED_DEPTH (assumptions:
  // the paper and the Iver 2's published figures give none; see docs/water-column.md)
  max_pitch           = 20     // deg: the steepest pitch the loop uses
  max_depth_rate      = 0.5    // m/s: the fastest vertical rate (and speed x sin(max_pitch))
  depth_time_constant = 3      // s: the loop's approach to the commanded depth
  buoyancy_rate       = 0.025  // m/s: a stopped vehicle rises this fast (positive buoyancy)
  // The seabed (none by default: the water's depth unknown, no NAV_ALTITUDE), one of:
  //   water_depth = 30                                  flat, 30 m
  //   water_depth = 20 with seabed_slope = x=0.05, y=0  a plane: 20 m at the origin, 0.05 m
  //                                                     deeper per metre east
  //   bathymetry = seabed.asc                           an ESRI ASCII grid of depths (m,
  //                                                     positive down), bilinear; the start and
  //                                                     every obstacle must be on it
  // Navigation under water: GPS only shallower than gps_depth; deeper, NAV_X/NAV_Y dead-
  // reckon with drift_rate (below), reset by a fix gps_fix_time after coming up
  gps_depth      = 0.5         // m
  gps_fix_time   = 1           // s at the surface before the fix (GPS_UPDATE_RECEIVED)
  altitude_sigma = 0           // m: white noise on NAV_ALTITUDE (the altimeter)

  obstacle_file = obstacles.txt   // circles and convex polygons, see docs/obstacles.md; a
                                  // top_depth= makes a rock from the seabed up to that depth
  sonar_range   = 10           // m, to the obstacle's boundary
  sonar_vertical_beam = 20     // deg, the beam's full height: an obstacle is seen only where
                               // part of it is within the beam at the vehicle's depth
  sonar_tilt    = 10           // deg the beam is tilted down (it sees the bottom ahead)
  sonar_period  = 0.2          // s of MOOS time between SONAR_CONTACT sweeps (sonar_only: none
                               // while the NAV_* are older than 2 s)
  occlusion     = cover        // cover | wider | none
  contact_lifetime = 1.0       // s: the expires= stamped on each contact

  command_timeout = 2.0        // s of MOOS time: without a new DESIRED_* the vehicle stops, as the
                               // Iver 2 front seat does when the back seat falls silent (0 = never)
  envelope_timeout = 0         // s: once an ENVELOPE_STATE has been heard, no new one for this long
                               // (pSafetyEnvelope died) is a breach: the safe state (0 = off)
  // Real water (all 0 by default: a perfect simulator). The published NAV_* are disturbed; the
  // trajectory file, the clearance and OBSTACLE_HIT keep the truth.
  current_east  = 0            // m/s: the current's constant part, moving the vehicle over
  current_north = 0            //   the ground
  current_sigma = 0            // m/s per axis: its slow random variation (Gauss-Markov)
  current_tau   = 60           // s: the variation's correlation time
  position_sigma    = 0        // m per axis: white noise on NAV_X/NAV_Y (GPS-like)
  drift_rate        = 0        // m/sqrt(s) per axis: dead-reckoning drift of NAV_X/NAV_Y
  heading_sigma_deg = 0        // deg: white noise on NAV_HEADING
  sonar_range_sigma  = 0       // m: each contact moved along its line of sight
  sonar_miss_prob    = 0       // 0..1: the chance a sweep misses an obstacle in range
  sonar_false_rate   = 0       // false contacts per second, on average (label false_contact_N)
  sonar_false_radius = 0.5     // m: a false contact's radius
  disturbance_seed   = 1       // the draws of all the above: the same seed repeats them

  heading_control = false      // true: follow DESIRED_HEADING with a P loop instead of DESIRED_YAWRATE
  heading_gain    = 1.0        // 1/s, of that loop
  node_report     = false      // true: publish NODE_REPORT_LOCAL (pNodeReporter's fields)
  vehicle_name    = auv1       // NAME in the node report (default: the community)
  vehicle_type    = UUV
  vehicle_length  = 1.6        // m: LENGTH in the node report (pMarineViewer draws it so)
  trajectory_file = out/trajectory.csv  // optional: t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance
}"#;

pub const INTERFACE: &str = r#"uSimAUV — interface

mode = dynamics (the default):

Subscribes:
  DESIRED_SPEED     double  m/s        surge-speed command
  DESIRED_YAWRATE   double  deg/s      yaw-rate command, clockwise positive
  DESIRED_HEADING   double  deg        compass heading command (only with heading_control = true)
  DESIRED_DEPTH     double  m          depth command, positive down (the front seat's depth loop)
  DEPLOY, DCF_PHASE, IVPHELM_ALLSTOP     the node report's MODE and ALLSTOP (with node_report)
  ENVELOPE_STATE    string             pSafetyEnvelope's ok | breach,reason=<r>: from a breach
                                       until ok, every DESIRED_* is ignored (counted) and the
                                       envelope's safe state is flown; with envelope_timeout,
                                       its silence is a breach too
  ENVELOPE_SPEED    double  m/s        the safe state's speed (while fresh; else 0)
  ENVELOPE_DEPTH    double  m          the safe state's depth (while fresh; else 0)
  ENVELOPE_HEADING  double  deg        the safe state's heading (while fresh; else the heading
                                       held: yaw rate 0)

Publishes:
  NAV_X, NAV_Y      double  m          position (x east, y north), with position_sigma and
                                       drift_rate added
  NAV_HEADING       double  deg        compass heading (0 = north, clockwise), in [0, 360), with
                                       heading_sigma_deg added
  NAV_SPEED         double  m/s        surge speed
  NAV_YAW_RATE      double  deg/s      yaw rate, clockwise positive
  NAV_DEPTH         double  m          depth, positive down (the pressure sensor: the truth)
  NAV_Z             double  m          -NAV_DEPTH
  NAV_PITCH         double  rad        nose up positive (MOOS-IvP's)
  NAV_ALTITUDE      double  m          above the seabed or a rock's top below (with a seabed),
                                       with altitude_sigma added
  GPS_UPDATE_RECEIVED double s         MOOS time of each surface fix (it resets the drift)
  NAV_LAT, NAV_LONG double  deg        when LatOrigin and LongOrigin are set
  SONAR_CONTACT     string             x=,y=,radius=,label=,expires= or pts={..},label=,expires=, where the
                                       navigation places it (moved by the dead reckoning's drift, as a sonar
                                       that measures from the vehicle sees it)
  OBSTACLE_HIT      string             label of an obstacle the vehicle entered, or seabed
  VIEW_POLYGON      string             the obstacles, for pMarineViewer
  NODE_REPORT_LOCAL string             with node_report = true: NAME,X,Y,SPD,HDG,DEP,LAT,LON,TYPE,
                                       MODE,ALLSTOP,INDEX,YAW,TIME,LENGTH (pNodeReporter's order)
  USIMAUV_STATUS, APPCAST

mode = sonar_only (hardware in the loop: iIver2 publishes the navigation):

Subscribes:
  NAV_X, NAV_Y      double  m          position (x east, y north)
  NAV_HEADING       double  deg        compass heading; with NAV_X and NAV_Y, fresh within 2 s
  NAV_DEPTH         double  m          the depth the sonar's beam looks from (0 until heard)

Publishes:
  SONAR_CONTACT     string             as above, from the latest NAV_X/NAV_Y; none while stale
  VIEW_POLYGON      string             the obstacles, for pMarineViewer
  USIMAUV_STATUS, APPCAST"#;

/// What uSimAUV simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimMode {
    /// The vehicle's dynamics and the sonar (the bench).
    Dynamics,
    /// The sonar only, from NAV_X/NAV_Y/NAV_HEADING on the bus (hardware in the loop: the
    /// front seat, real or simulated, moves the vehicle).
    SonarOnly,
}

/// The block, read and checked.
#[derive(Debug, Clone)]
pub struct SimConfig {
    pub mode: SimMode,
    pub start_position: Vec2,
    pub start_heading: f64,
    pub start_speed: f64,
    /// \[m, positive down\].
    pub start_depth: f64,
    pub depth: DepthParams,
    /// None: the water's depth is not known (no NAV_ALTITUDE).
    pub seabed: Option<Seabed>,
    /// \[deg\]: the sonar beam's full height.
    pub sonar_vertical_beam: f64,
    /// \[deg\], down: the beam's tilt.
    pub sonar_tilt: f64,
    /// \[m\]: LENGTH in the node report.
    pub vehicle_length: f64,
    pub sample_time: f64,
    pub dynamics: DynamicsParams,
    pub obstacle_file: Option<(PathBuf, Entry)>,
    pub sonar_range: f64,
    pub sonar_period: f64,
    pub occlusion: Occlusion,
    pub contact_lifetime: f64,
    pub heading_control: bool,
    pub heading_gain: f64,
    pub node_report: bool,
    pub vehicle_name: Option<String>,
    pub vehicle_type: String,
    pub trajectory_file: Option<PathBuf>,
    pub command_timeout: f64,
    /// \[s\]: the envelope's silence that is a breach (0: off).
    pub envelope_timeout: f64,
    pub origin: Option<(f64, f64)>,
    /// The water, the navigation and the sonar (all zero: perfect).
    pub disturbance: auv_sim::DisturbanceParams,
}

impl SimConfig {
    pub fn from_block(block: &Block, mission: &Mission) -> Result<SimConfig, MissionError> {
        let mode = match block.get("mode") {
            None => SimMode::Dynamics,
            Some(e) => match e.value.to_ascii_lowercase().as_str() {
                "dynamics" => SimMode::Dynamics,
                "sonar_only" => SimMode::SonarOnly,
                _ => {
                    return Err(e.bad_value(
                        "dynamics or sonar_only",
                        "sonar_only takes the position from NAV_X/NAV_Y/NAV_HEADING on the bus",
                    ));
                }
            },
        };
        let dynamics = read_dynamics(block)?;
        let start = read_start_pos(block, &dynamics)?;
        let occlusion = match block.get("occlusion") {
            None => Occlusion::Cover,
            Some(e) => match e.value.to_ascii_lowercase().as_str() {
                "cover" => Occlusion::Cover,
                "wider" => Occlusion::Wider,
                "none" => Occlusion::None,
                _ => return Err(e.bad_value("cover, wider or none", "cover is the paper's rule")),
            },
        };
        let sample_time = read_sample_time(block)?;
        Ok(SimConfig {
            mode,
            start_position: start.position,
            start_heading: start.heading,
            start_speed: start.speed,
            start_depth: start.depth,
            depth: read_depth(block)?,
            seabed: read_seabed(block, mission)?,
            sonar_vertical_beam: {
                let v = positive(block, "sonar_vertical_beam", 20.0)?;
                if v >= 180.0 {
                    return Err(block
                        .get("sonar_vertical_beam")
                        .expect("a value other than the default")
                        .bad_value("degrees below 180 (the beam's full height)", "20"));
                }
                v
            },
            sonar_tilt: match block.get("sonar_tilt") {
                None => 10.0,
                Some(e) => {
                    let v = e.as_f64()?;
                    if v.abs() >= 80.0 {
                        return Err(e.bad_value("degrees down within ±80", "10"));
                    }
                    v
                }
            },
            vehicle_length: positive(block, "vehicle_length", 1.6)?,
            sample_time,
            dynamics,
            obstacle_file: obstacle_file(block, mission),
            sonar_range: positive(block, "sonar_range", 10.0)?,
            sonar_period: positive(block, "sonar_period", 0.2)?,
            occlusion,
            contact_lifetime: positive(block, "contact_lifetime", 1.0)?,
            heading_control: block.get_bool("heading_control")?.unwrap_or(false),
            heading_gain: positive(block, "heading_gain", 1.0)?,
            node_report: block.get_bool("node_report")?.unwrap_or(false),
            vehicle_name: block.get_str("vehicle_name").map(str::to_string),
            vehicle_type: block.get_str("vehicle_type").unwrap_or("UUV").to_string(),
            trajectory_file: trajectory_file(block, mission),
            command_timeout: match block.get("command_timeout") {
                None => 2.0,
                Some(e) => {
                    let v = e.as_f64()?;
                    if v >= 0.0 {
                        v
                    } else {
                        return Err(e.bad_value("seconds >= 0", "0 turns the timeout off"));
                    }
                }
            },
            envelope_timeout: non_negative(block, "envelope_timeout", 0.0)?,
            origin: mission_origin(mission)?,
            disturbance: {
                let mut d = read_disturbance(block)?;
                d.sonar = read_sonar_noise(block)?;
                d
            },
        })
    }
}

/// The sonar's noise: `sonar_range_sigma` \[m\], `sonar_miss_prob` (0..1), `sonar_false_rate`
/// (per second), `sonar_false_radius` \[m\].
fn read_sonar_noise(block: &Block) -> Result<auv_sim::SonarNoise, MissionError> {
    let miss_prob = non_negative(block, "sonar_miss_prob", 0.0)?;
    if miss_prob > 1.0 {
        let e = block
            .get("sonar_miss_prob")
            .expect("a value other than 0 came from it");
        return Err(e.bad_value("a probability in [0, 1]", "0.1 misses one sweep in ten"));
    }
    Ok(auv_sim::SonarNoise {
        range_sigma: non_negative(block, "sonar_range_sigma", 0.0)?,
        miss_prob,
        false_rate: non_negative(block, "sonar_false_rate", 0.0)?,
        false_radius: positive(
            block,
            "sonar_false_radius",
            auv_sim::sonar_noise::DEFAULT_FALSE_RADIUS,
        )?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(body: &str) -> Result<SimConfig, MissionError> {
        let text =
            format!("LatOrigin = 43\nLongOrigin = -70\nProcessConfig = uSimAUV\n{{\n{body}\n}}\n");
        let m = Mission::parse(&text, "/tmp/m.moos").unwrap();
        SimConfig::from_block(m.block("uSimAUV").unwrap(), &m)
    }

    #[test]
    fn defaults_are_the_papers() {
        let c = cfg("").unwrap();
        assert_eq!(c.dynamics, DynamicsParams::default());
        assert_eq!(c.sample_time, 0.1);
        assert_eq!(c.sonar_range, 10.0);
        assert_eq!(c.origin, Some((43.0, -70.0)));
        assert!((c.start_heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(c.mode, SimMode::Dynamics);
        assert_eq!(cfg("mode = Sonar_Only").unwrap().mode, SimMode::SonarOnly);
    }

    #[test]
    fn start_pos_and_files() {
        let c = cfg("start_pos = x=5, y=-3, heading=90, speed=1\nobstacle_file = obs.txt\ntrajectory_file = out/t.csv").unwrap();
        assert_eq!(c.start_position, Vec2::new(5.0, -3.0));
        assert!(c.start_heading.abs() < 1e-12);
        assert_eq!(c.start_speed, 1.0);
        assert_eq!(c.obstacle_file.unwrap().0, PathBuf::from("/tmp/obs.txt"));
        assert_eq!(c.trajectory_file, Some(PathBuf::from("/tmp/out/t.csv")));
    }

    #[test]
    fn disturbances_are_off_by_default_and_read_when_set() {
        let c = cfg("").unwrap();
        assert!(!c.disturbance.is_active() && !c.disturbance.sonar.is_active());
        let c = cfg(
            "current_east = 0.2\ncurrent_north = -0.1\ncurrent_sigma = 0.05\n\
                     position_sigma = 0.3\nheading_sigma_deg = 1\ndrift_rate = 0.01\n\
                     sonar_range_sigma = 0.2\nsonar_miss_prob = 0.1\nsonar_false_rate = 0.05\n\
                     disturbance_seed = 42",
        )
        .unwrap();
        let d = c.disturbance;
        assert_eq!(d.current, Vec2::new(0.2, -0.1));
        assert_eq!(
            (
                d.current_sigma,
                d.position_sigma,
                d.heading_sigma_deg,
                d.drift_rate
            ),
            (0.05, 0.3, 1.0, 0.01)
        );
        assert_eq!(
            (
                d.sonar.range_sigma,
                d.sonar.miss_prob,
                d.sonar.false_rate,
                d.sonar.false_radius
            ),
            (0.2, 0.1, 0.05, 0.5)
        );
        assert_eq!(d.seed, 42);
    }

    #[test]
    fn bad_values_name_line_and_key() {
        for (body, key) in [
            ("start_pos = x=1,y=zz", "start_pos"),
            ("start_pos = x=1,q=2", "start_pos"),
            ("start_pos = speed=9", "start_pos"),
            ("t_v = -1", "t_v"),
            ("zeta_w = 1.5", "zeta_w"),
            ("occlusion = fog", "occlusion"),
            ("sample_time = 5", "sample_time"),
            ("node_report = maybe", "node_report"),
            ("command_timeout = -2", "command_timeout"),
            ("mode = hover", "mode"),
            ("current_east = 11", "current_east"),
            ("current_north = nan", "current_north"),
            ("position_sigma = -0.3", "position_sigma"),
            ("heading_sigma_deg = x", "heading_sigma_deg"),
            ("disturbance_seed = -1", "disturbance_seed"),
            ("sonar_miss_prob = 1.5", "sonar_miss_prob"),
            ("sonar_false_radius = 0", "sonar_false_radius"),
            ("envelope_timeout = -1", "envelope_timeout"),
        ] {
            let e = cfg(body).unwrap_err();
            let s = e.to_string();
            assert!(
                s.contains("/tmp/m.moos:5") && s.contains(key),
                "{body}: {s}"
            );
        }
    }
}
