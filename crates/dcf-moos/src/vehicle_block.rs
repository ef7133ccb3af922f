//! The keys of a simulator's block that describe the simulated Iver 2 itself — start pose,
//! dynamics, sample time, obstacle and trajectory files, the water it is in and how wrong its
//! navigation is. Every simulator of the vehicle (uSimAUV, the simulated front seat
//! `iver2-frontseat`) reads them here, so that both take the same keys with the same defaults;
//! the trajectory file they write is `auv_sim::trajectory`'s.

use std::path::{Path, PathBuf};

use auv_sim::trajectory::TrajectoryWriter;
use auv_sim::{DynamicsParams, VehicleState};
use dcf::Vec2;
use moos_geodesy::{Geodesy, GeodesyError};
use moos_lite::ivp::parse_kv;
use moos_lite::mission::{Block, Entry, Mission, MissionError};

use crate::LabeledObstacle;
use crate::nav::compass_deg_to_paper;

/// The keys read here (each simulator adds its own).
pub const VEHICLE_KEYS: &[&str] = &[
    "start_pos",
    "sample_time",
    "t_v",
    "zeta_v",
    "t_w",
    "zeta_w",
    "max_speed",
    "max_accel",
    "max_yaw_rate",
    "max_yaw_accel",
    "steerage_speed",
    "obstacle_file",
    "trajectory_file",
    "current_east",
    "current_north",
    "current_sigma",
    "current_tau",
    "position_sigma",
    "drift_rate",
    "heading_sigma_deg",
    "disturbance_seed",
    "max_pitch",
    "max_depth_rate",
    "depth_time_constant",
    "buoyancy_rate",
    "water_depth",
    "seabed_slope",
    "bathymetry",
    "gps_depth",
    "gps_fix_time",
    "altitude_sigma",
];

/// The GPS antenna is above water shallower than this \[m\] (the default `gps_depth`).
pub const DEFAULT_GPS_DEPTH: f64 = 0.5;

/// The largest current the keys take \[m/s\]: far beyond any an Iver 2 could make way in.
pub const MAX_CURRENT: f64 = 10.0;

/// The default `sample_time` \[s\]: the paper's.
pub const DEFAULT_SAMPLE_TIME: f64 = 0.1;

/// Where the vehicle starts: `start_pos = x=, y=, heading=, speed=, depth=`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartPos {
    /// \[m\], x east, y north.
    pub position: Vec2,
    /// Compass degrees, as written.
    pub heading_deg: f64,
    /// φ in the paper's frame \[rad\].
    pub heading: f64,
    /// Surge speed \[m/s\].
    pub speed: f64,
    /// \[m, positive down\].
    pub depth: f64,
}

impl StartPos {
    /// The vehicle state it describes: at the pose, at the speed, not turning.
    pub fn state(&self) -> VehicleState {
        let mut s = VehicleState::at_rest(self.position, self.heading);
        s.surge.y = self.speed;
        s
    }
}

/// A positive finite number, or the default.
pub fn positive(block: &Block, key: &str, default: f64) -> Result<f64, MissionError> {
    match block.get(key) {
        None => Ok(default),
        Some(e) => {
            let v = e.as_f64()?;
            if v > 0.0 {
                Ok(v)
            } else {
                Err(e.bad_value("a positive number", "use a value greater than 0"))
            }
        }
    }
}

/// A finite number `>= 0`, or the default.
pub fn non_negative(block: &Block, key: &str, default: f64) -> Result<f64, MissionError> {
    match block.get(key) {
        None => Ok(default),
        Some(e) => {
            let v = e.as_f64()?;
            if v >= 0.0 && v.is_finite() {
                Ok(v)
            } else {
                Err(e.bad_value("a number >= 0", "0 turns it off"))
            }
        }
    }
}

/// The water and the navigation (auv-sim's disturbances; every key 0 by default, a perfect
/// simulator):
/// - `current_east`, `current_north` \[m/s\]: the current's constant part, moving the vehicle
///   over the ground;
/// - `current_sigma` \[m/s\], `current_tau` \[s; 0 means 60 s\]: its slow random variation per axis;
/// - `position_sigma` \[m\]: white noise on the published position (GPS-like);
/// - `drift_rate` \[m/√s\]: a dead-reckoning drift of the published position;
/// - `heading_sigma_deg` \[deg\]: white noise on the published heading;
/// - `gps_depth` \[m, default 0.5\]: shallower, the GPS works and a fix (after `gps_fix_time`
///   \[s, default 1\] at the surface) resets the drift; deeper, the drift walks;
/// - `altitude_sigma` \[m\]: white noise on the altimeter;
/// - `disturbance_seed` (default 1): their draws.
///
/// The published navigation is disturbed; the trajectory file and the clearance keep the
/// truth.
pub fn read_disturbance(block: &Block) -> Result<auv_sim::DisturbanceParams, MissionError> {
    let current = |key: &str| -> Result<f64, MissionError> {
        match block.get(key) {
            None => Ok(0.0),
            Some(e) => {
                let v = e.as_f64()?;
                if v.is_finite() && v.abs() <= MAX_CURRENT {
                    Ok(v)
                } else {
                    Err(e.bad_value(
                        &format!("m/s within ±{MAX_CURRENT}"),
                        "x east, y north: current_east = 0.2 sets 0.2 m/s towards the east",
                    ))
                }
            }
        }
    };
    let seed =
        match block.get("disturbance_seed") {
            None => 1,
            Some(e) => e.value.trim().parse::<u64>().map_err(|_| {
                e.bad_value("a whole number >= 0", "the same seed repeats the draws")
            })?,
        };
    Ok(auv_sim::DisturbanceParams {
        current: Vec2::new(current("current_east")?, current("current_north")?),
        current_sigma: non_negative(block, "current_sigma", 0.0)?,
        current_tau: non_negative(block, "current_tau", 0.0)?,
        position_sigma: non_negative(block, "position_sigma", 0.0)?,
        drift_rate: non_negative(block, "drift_rate", 0.0)?,
        heading_sigma_deg: non_negative(block, "heading_sigma_deg", 0.0)?,
        gps_depth: non_negative(block, "gps_depth", DEFAULT_GPS_DEPTH)?,
        gps_fix_time: non_negative(block, "gps_fix_time", 1.0)?,
        altitude_sigma: non_negative(block, "altitude_sigma", 0.0)?,
        sonar: auv_sim::SonarNoise::default(),
        seed,
    })
}

/// The dynamics keys (Table I and III defaults): `t_v`, `zeta_v`, `t_w`, `zeta_w` (dampings
/// below 1), `max_speed` \[kt\], `max_accel` \[kt/s\], `max_yaw_rate` \[deg/s\],
/// `max_yaw_accel` \[deg/s²\], and `steerage_speed` \[m/s\] (0: the paper's vehicle, which
/// turns on the spot).
pub fn read_dynamics(block: &Block) -> Result<DynamicsParams, MissionError> {
    let d = DynamicsParams::default();
    let dynamics = DynamicsParams {
        t_v: positive(block, "t_v", d.t_v)?,
        zeta_v: positive(block, "zeta_v", d.zeta_v)?,
        t_w: positive(block, "t_w", d.t_w)?,
        zeta_w: positive(block, "zeta_w", d.zeta_w)?,
        v_max_kts: positive(block, "max_speed", d.v_max_kts)?,
        a_max_kts_s: positive(block, "max_accel", d.a_max_kts_s)?,
        w_max_deg_s: positive(block, "max_yaw_rate", d.w_max_deg_s)?,
        alpha_max_deg_s2: positive(block, "max_yaw_accel", d.alpha_max_deg_s2)?,
        steerage_speed: non_negative(block, "steerage_speed", d.steerage_speed)?,
    };
    for key in ["zeta_v", "zeta_w"] {
        if let Some(e) = block.get(key)
            && e.as_f64()? >= 1.0
        {
            return Err(e.bad_value(
                "a damping below 1 (the dynamics are underdamped)",
                "Table I gives 0.622 and 0.470",
            ));
        }
    }
    Ok(dynamics)
}

/// `sample_time` \[s\], in (0, 1].
pub fn read_sample_time(block: &Block) -> Result<f64, MissionError> {
    let sample_time = positive(block, "sample_time", DEFAULT_SAMPLE_TIME)?;
    if sample_time > 1.0 {
        return Err(block
            .get("sample_time")
            .expect("a sample time other than the default came from the block")
            .bad_value("at most 1 s", "the paper's dynamics want 0.1 s"));
    }
    Ok(sample_time)
}

/// `start_pos` (default all zero: at the origin, heading north, at rest); the speed must be
/// within `[0, max_speed]` of `dynamics`.
pub fn read_start_pos(block: &Block, dynamics: &DynamicsParams) -> Result<StartPos, MissionError> {
    let (mut x, mut y, mut hdg, mut spd, mut depth) = (0.0, 0.0, 0.0, 0.0, 0.0);
    if let Some(e) = block.get("start_pos") {
        let kv = parse_kv(&e.value)
            .map_err(|err| e.bad_value("x=,y=,heading=,speed=,depth=", &err.to_string()))?;
        for (k, v) in kv {
            let n = v
                .parse::<f64>()
                .ok()
                .filter(|n| n.is_finite())
                .ok_or_else(|| {
                    e.bad_value(
                        "x=,y=,heading=,speed=,depth= with numbers",
                        &format!("`{k}={v}` is not a number"),
                    )
                })?;
            match k.to_ascii_lowercase().as_str() {
                "x" => x = n,
                "y" => y = n,
                "heading" | "hdg" => hdg = n,
                "speed" | "spd" => spd = n,
                "depth" | "dep" if n >= 0.0 => depth = n,
                "depth" | "dep" => {
                    return Err(e.bad_value(
                        "x=,y=,heading=,speed=,depth= (depth >= 0, positive down)",
                        "depth=0 starts at the surface",
                    ));
                }
                other => {
                    return Err(e.bad_value(
                        "x=,y=,heading=,speed=,depth=",
                        &format!("unknown field `{other}`"),
                    ));
                }
            }
        }
    }
    let v_max = dynamics.limits().v_max;
    if !(0.0..=v_max).contains(&spd) {
        let e = block.get("start_pos").expect("speed came from start_pos");
        return Err(e.bad_value(
            &format!("a start speed in [0, {v_max:.3}] m/s"),
            "speed=0 starts at rest",
        ));
    }
    Ok(StartPos {
        position: Vec2::new(x, y),
        heading_deg: hdg,
        heading: compass_deg_to_paper(hdg),
        speed: spd,
        depth,
    })
}

/// The depth loop's keys (assumptions, `auv_sim::DepthParams`): `max_pitch` \[deg\],
/// `max_depth_rate` \[m/s\], `depth_time_constant` \[s\], `buoyancy_rate` \[m/s, rising\].
pub fn read_depth(block: &Block) -> Result<auv_sim::DepthParams, MissionError> {
    let d = auv_sim::DepthParams::default();
    let p = auv_sim::DepthParams {
        max_pitch_deg: positive(block, "max_pitch", d.max_pitch_deg)?,
        max_depth_rate: positive(block, "max_depth_rate", d.max_depth_rate)?,
        time_constant: positive(block, "depth_time_constant", d.time_constant)?,
        buoyancy_rate: non_negative(block, "buoyancy_rate", d.buoyancy_rate)?,
    };
    if let Some(e) = block.get("max_pitch")
        && p.max_pitch_deg >= 90.0
    {
        return Err(e.bad_value("a pitch below 90 degrees", "the Iver 2 dives at 15 to 30"));
    }
    if let Err(e) = p.check() {
        return Err(MissionError::BadValue {
            at: block.at.clone(),
            key: "max_pitch/max_depth_rate/depth_time_constant/buoyancy_rate".into(),
            value: String::new(),
            expected: "a depth loop the simulator can run".into(),
            hint: e.to_string(),
        });
    }
    Ok(p)
}

/// The seabed, or None (the water's depth unknown: no altitude is measured):
/// - `water_depth = 30`: flat, 30 m;
/// - with `seabed_slope = x=0.05, y=0`: a plane through `water_depth` at the origin, deeper by
///   0.05 m per metre east;
/// - `bathymetry = seabed.asc`: an ESRI ASCII grid of depths (mission-relative), read here;
///   a malformed grid is an error at its key that names the grid's line.
pub fn read_seabed(
    block: &Block,
    mission: &Mission,
) -> Result<Option<auv_sim::Seabed>, MissionError> {
    if let Some(e) = block.get("bathymetry") {
        for k in ["water_depth", "seabed_slope"] {
            if let Some(other) = block.get(k) {
                return Err(other.bad_value(
                    "no water_depth or seabed_slope beside a bathymetry grid",
                    "the grid gives the depth everywhere; remove this line or the grid",
                ));
            }
        }
        let path = mission.relative_path(&e.value);
        let text = std::fs::read_to_string(&path).map_err(|err| {
            e.bad_value(
                "a readable ESRI ASCII grid (.asc)",
                &format!("{}: {err}", path.display()),
            )
        })?;
        let grid = auv_sim::parse_asc(&text).map_err(|err| {
            e.bad_value("an ESRI ASCII grid", &format!("{}: {err}", path.display()))
        })?;
        return Ok(Some(auv_sim::Seabed::Grid(grid)));
    }
    let depth = match block.get("water_depth") {
        None => None,
        Some(e) => {
            let v = e.as_f64()?;
            if !(v > 0.0 && v.is_finite()) {
                return Err(e.bad_value("a depth in metres above 0", "water_depth = 30"));
            }
            Some(v)
        }
    };
    match (block.get("seabed_slope"), depth) {
        (None, None) => Ok(None),
        (None, Some(d)) => Ok(Some(auv_sim::Seabed::Flat(d))),
        (Some(e), None) => Err(e.bad_value(
            "a slope beside water_depth (the depth at the origin)",
            "water_depth = 20 with seabed_slope = x=0.05, y=0",
        )),
        (Some(e), Some(d)) => {
            let (mut sx, mut sy) = (0.0, 0.0);
            let kv = parse_kv(&e.value).map_err(|err| e.bad_value("x=,y=", &err.to_string()))?;
            for (k, v) in kv {
                let n = v
                    .parse::<f64>()
                    .ok()
                    .filter(|n| n.is_finite() && n.abs() <= 10.0);
                match (k.to_ascii_lowercase().as_str(), n) {
                    ("x", Some(n)) => sx = n,
                    ("y", Some(n)) => sy = n,
                    _ => {
                        return Err(e.bad_value(
                            "x=,y= in metres of depth per metre east and north, within ±10",
                            &format!("`{k}={v}`"),
                        ));
                    }
                }
            }
            Ok(Some(auv_sim::Seabed::Plane {
                depth: d,
                slope: Vec2::new(sx, sy),
            }))
        }
    }
}

/// The seabed must be known at every point of the mission area: a point off the grid is an
/// error at `bathymetry`, never a silent zero.
pub fn check_seabed_covers<'a>(
    seabed: Option<&auv_sim::Seabed>,
    points: impl IntoIterator<Item = &'a Vec2>,
    block: &Block,
    what: &str,
) -> Result<(), MissionError> {
    let Some(s) = seabed else { return Ok(()) };
    match s.first_unknown(points) {
        None => Ok(()),
        Some(p) => {
            let at = block.get("bathymetry").or_else(|| block.get("water_depth"));
            let hint = format!(
                "{what} at x={:.1}, y={:.1} is off the grid or on a NODATA cell; extend the grid",
                p.x, p.y
            );
            Err(match at {
                Some(e) => e.bad_value("a grid that covers the mission area", &hint),
                None => MissionError::BadValue {
                    at: block.at.clone(),
                    key: "bathymetry".into(),
                    value: String::new(),
                    expected: "a grid that covers the mission area".into(),
                    hint,
                },
            })
        }
    }
}

/// The error of dynamics that the lags cannot discretise, at the block.
pub fn dynamics_error(block: &Block, e: auv_sim::SimError) -> MissionError {
    MissionError::BadValue {
        at: block.at.clone(),
        key: "t_v/zeta_v/t_w/zeta_w".into(),
        value: String::new(),
        expected: "dynamics the simulator can discretise".into(),
        hint: e.to_string(),
    }
}

/// `obstacle_file`: the path (mission-relative) and its entry, if the block names one.
pub fn obstacle_file(block: &Block, mission: &Mission) -> Option<(PathBuf, Entry)> {
    block
        .get("obstacle_file")
        .map(|e| (mission.relative_path(&e.value), e.clone()))
}

/// `trajectory_file`, mission-relative, if the block names one.
pub fn trajectory_file(block: &Block, mission: &Mission) -> Option<PathBuf> {
    block
        .get_str("trajectory_file")
        .map(|v| mission.relative_path(v))
}

/// Reads the obstacle file (dcf-moos's format, docs/obstacles.md); an unreadable or malformed
/// one is an error at its entry.
pub fn load_obstacle_file(
    file: Option<&(PathBuf, Entry)>,
) -> Result<Vec<LabeledObstacle>, MissionError> {
    match file {
        Some((path, entry)) => crate::load_obstacles(path).map_err(|e| MissionError::BadValue {
            at: entry.at.clone(),
            key: entry.key.clone(),
            value: entry.value.clone(),
            expected: "a readable obstacle file".into(),
            hint: e.to_string(),
        }),
        None => Ok(Vec::new()),
    }
}

/// MOOS's geodesy about `origin` (the mission's LatOrigin/LongOrigin); a bad origin is an
/// error at the global that holds it.
pub fn geodesy_about(
    origin: Option<(f64, f64)>,
    block: &Block,
    mission: &Mission,
) -> Result<Option<Geodesy>, MissionError> {
    let Some((lat0, lon0)) = origin else {
        return Ok(None);
    };
    Geodesy::new(lat0, lon0).map(Some).map_err(|e| {
        let key = match e {
            GeodesyError::BadOriginLongitude(_) => "LongOrigin",
            _ => "LatOrigin",
        };
        let expected = "a latitude strictly between -90 and 90, a longitude within -180..180";
        match mission.global(key) {
            Some(entry) => entry.bad_value(expected, &e.to_string()),
            None => MissionError::BadValue {
                at: block.at.clone(),
                key: key.into(),
                value: String::new(),
                expected: expected.into(),
                hint: e.to_string(),
            },
        }
    })
}

/// The mission's `LatOrigin` and `LongOrigin`, when it has both.
pub fn mission_origin(mission: &Mission) -> Result<Option<(f64, f64)>, MissionError> {
    Ok(
        match (
            mission.global_f64("LatOrigin")?,
            mission.global_f64("LongOrigin")?,
        ) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        },
    )
}

/// [`TrajectoryWriter::create`], its failure an error at the block's `trajectory_file`.
pub fn create_trajectory(path: &Path, block: &Block) -> Result<TrajectoryWriter, MissionError> {
    TrajectoryWriter::create(path).map_err(|e| MissionError::BadValue {
        at: block
            .get("trajectory_file")
            .map(|e| e.at.clone())
            .unwrap_or(block.at.clone()),
        key: "trajectory_file".into(),
        value: path.display().to_string(),
        expected: "a writable file".into(),
        hint: e.to_string(),
    })
}
