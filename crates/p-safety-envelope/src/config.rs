//! pSafetyEnvelope's block: every key with its unit and default. Every limit is 0 (off) or
//! positive; a negative value, a value that is not a finite number, a region that is not a
//! convex polygon, and a region that does not contain every start and way-point of the
//! mission are refused with the file, the line and the key.

use moos_lite::ivp::parse_kv;
use moos_lite::launch::Antler;
use moos_lite::mission::{Block, Entry, Location, Mission, MissionError};

use crate::envelope::SafeParams;
use crate::limits::Limits;
use crate::region::{ConvexRegion, parse_region};

const APP: &str = "pSafetyEnvelope";

pub const KEYS: &[&str] = &[
    "region",
    "region_exit_time",
    "predict",
    "region_margin",
    "stop_decel",
    "stop_latency",
    "max_depth",
    "min_altitude",
    "max_time",
    "nav_timeout",
    "guidance_timeout",
    "climb_altitude",
    "climb_speed",
    "front_seat_stop",
    "active_at_start",
];

pub const EXAMPLE: &str = r#"ProcessConfig = pSafetyEnvelope
{
  AppTick          = 10        // Hz of MOOS time: the check period (10 checks per second)

  // Every limit: 0 or absent = off. A breach is latched until ENVELOPE_RESET = true comes while
  // no limit is broken; meanwhile the actuators (iIver2, uSimAUV) command the safe state.
  region           = pts={-30,-40:120,-40:120,40:-30,40}   // m: a convex polygon (MOOS-IvP's
                               // pts={x,y:...}, x,y:x,y:..., or radial:: x=, y=, radius=, pts=);
                               // it must contain every start and way-point of the mission
  region_exit_time = 0.5       // s outside the region (the boundary is inside) before a breach
  predict          = false     // true: also a breach (region_predicted) when the point the vehicle
                               // would stop at, if it began stopping now, is within region_margin
                               // of the boundary or beyond it, while it heads out
  region_margin    = 0         // m
  stop_decel       = 0.25      // m/s^2: how the vehicle brakes (an assumption; the stopping
  stop_latency     = 1.0       // s      distance is v x stop_latency + v^2 / (2 x stop_decel))
  max_depth        = 0         // m: NAV_DEPTH deeper is a breach (deployed or not)
  min_altitude     = 0         // m: NAV_ALTITUDE lower is a breach, while deployed
  max_time         = 0         // s since DEPLOY became true
  nav_timeout      = 0         // s without NAV_X, NAV_Y or NAV_DEPTH (NAV_ALTITUDE too, once heard,
                               // with min_altitude) while deployed
  guidance_timeout = 0         // s without DESIRED_SPEED, DESIRED_HEADING or DESIRED_YAWRATE while
                               // deployed, from the first after DEPLOY (or a reset); paused by
                               // DCF_COMPLETE = true

  // The safe state: speed 0, depth 0, the current heading (stopped, the Iver floats up); nearer
  // the seabed than climb_altitude it climbs first, on its heading, at climb_speed
  climb_altitude   = 3         // m (default: min_altitude + 1, or 2 with min_altitude off)
  climb_speed      = 1.0       // m/s: the fins need way on to pitch the vehicle up
  front_seat_stop  = false     // true: a breach also posts IVER_MISSION = stop (iIver2 sends
                               // $OMSTOP: UVC takes the vehicle)
  active_at_start  = false     // true: deployed from the start; else from DEPLOY = true
}"#;

pub const INTERFACE: &str = r#"pSafetyEnvelope — interface

Subscribes:
  NAV_X, NAV_Y          double  m          position (x east, y north)
  NAV_DEPTH             double  m          positive down
  NAV_ALTITUDE          double  m          above the seabed (0 or less: no reading)
  NAV_HEADING           double  deg        compass heading
  NAV_SPEED             double  m/s        for the predicted stopping point
  DESIRED_SPEED, DESIRED_HEADING, DESIRED_YAWRATE   double   the guidance alive
  DEPLOY                string/double  true/false   deployed (the time limits count from it)
  DCF_COMPLETE          string  true       the guidance's mission done: max_time and
                                           guidance_timeout paused
  ENVELOPE_RESET        string/double  true   release a latched breach (refused while a limit
                                           is broken)
  ENVELOPE_STATE        string             read once at the start: a breach this envelope
                                           latched before it restarted is latched again

Publishes:
  ENVELOPE_STATE        string  ok | breach,reason=<reason>    every tick (the heartbeat)
  ENVELOPE_BREACH       string  reason=<reason>,value=<v>,limit=<l>,x=<m>,y=<m>,depth=<m>,
                                time=<MOOS s>    once per breach (x, y, depth when known)
          reasons: region, region_predicted, max_depth, min_altitude, max_time, nav_stale,
                   guidance_silent
  ENVELOPE_SPEED        double  m/s        while breached, every tick, before ENVELOPE_STATE:
                                           0, or climb_speed near the seabed
  ENVELOPE_DEPTH        double  m          while breached: 0
  ENVELOPE_HEADING      double  deg        while breached: the current heading (held in a climb)
  IVER_MISSION          string  stop       once per breach, with front_seat_stop = true
  VIEW_POLYGON          string             the region, label <community>_envelope, yellow; red
                                           while breached
  PSAFETYENVELOPE_STATUS, APPCAST"#;

/// The block, read and checked.
#[derive(Debug, Clone)]
pub struct EnvelopeConfig {
    pub limits: Limits,
    pub safe: SafeParams,
    pub active_at_start: bool,
    /// Config warnings (keys that do nothing as set).
    pub warnings: Vec<String>,
}

fn at_least_zero(block: &Block, key: &str, default: f64, what: &str) -> Result<f64, MissionError> {
    block.app_number(APP, key, default, |v| v >= 0.0, what)
}

impl EnvelopeConfig {
    pub fn from_block(block: &Block, mission: &Mission) -> Result<EnvelopeConfig, MissionError> {
        let region = match block.get("region") {
            None => None,
            Some(e) => Some(parse_region(&e.value).map_err(|err| {
                e.bad_value(
                    "a convex polygon: pts={x,y:x,y:...} or radial:: x=, y=, radius=, pts=",
                    &err.to_string(),
                )
            })?),
        };
        let limit = |key: &str, unit: &str| {
            at_least_zero(block, key, 0.0, &format!("{unit}, 0 (off) or more"))
        };
        let min_altitude = limit("min_altitude", "metres")?;
        let limits = Limits {
            region_exit_time: at_least_zero(block, "region_exit_time", 0.5, "seconds, 0 or more")?,
            predict: block.get_bool("predict")?.unwrap_or(false),
            region_margin: limit("region_margin", "metres")?,
            stop_decel: block.app_number(
                APP,
                "stop_decel",
                0.25,
                |v| v > 0.0 && v <= 100.0,
                "a deceleration in m/s^2 above 0",
            )?,
            stop_latency: block.app_number(
                APP,
                "stop_latency",
                1.0,
                |v| (0.0..=600.0).contains(&v),
                "seconds, 0 or more",
            )?,
            max_depth: limit("max_depth", "metres")?,
            min_altitude,
            max_time: limit("max_time", "seconds")?,
            nav_timeout: limit("nav_timeout", "seconds")?,
            guidance_timeout: limit("guidance_timeout", "seconds")?,
            region,
        };
        let climb_default = if min_altitude > 0.0 {
            min_altitude + 1.0
        } else {
            2.0
        };
        let safe = SafeParams {
            climb_altitude: at_least_zero(
                block,
                "climb_altitude",
                climb_default,
                "metres, 0 or more",
            )?,
            climb_speed: block.app_number(
                APP,
                "climb_speed",
                1.0,
                |v| v > 0.0 && v <= crate::gate::MAX_SAFE_SPEED,
                "a speed in m/s above 0 and at most 3",
            )?,
            front_seat_stop: block.get_bool("front_seat_stop")?.unwrap_or(false),
        };
        let mut warnings = Vec::new();
        if let Some(e) = block.get("region_margin")
            && limits.region_margin > 0.0
            && !limits.predict
        {
            warnings.push(format!(
                "{}: region_margin does nothing without predict = true",
                e.at
            ));
        }
        if let Some(e) = block.get("predict")
            && limits.predict
            && limits.region.is_none()
        {
            warnings.push(format!("{}: predict does nothing without a region", e.at));
        }
        if let (Some(r), Some(e)) = (&limits.region, block.get("region")) {
            check_starts(r, e, mission)?;
        }
        Ok(EnvelopeConfig {
            limits,
            safe,
            active_at_start: block.get_bool("active_at_start")?.unwrap_or(false),
            warnings,
        })
    }
}

/// The blocks of an app in the mission: the one named as the app, and those of its aliases
/// in the ANTLER block.
fn app_blocks<'a>(mission: &'a Mission, app: &str) -> Vec<&'a Block> {
    let mut names = vec![app.to_string()];
    if let Ok(a) = Antler::from_mission(mission) {
        for r in &a.runs {
            let exe = r.app.rsplit('/').next().unwrap_or(&r.app);
            if exe.eq_ignore_ascii_case(app) {
                names.push(r.run_name().to_string());
            }
        }
    }
    let mut blocks: Vec<&Block> = Vec::new();
    for n in names {
        if let Some(b) = mission.block(&n)
            && !blocks.iter().any(|o| std::ptr::eq(*o, b))
        {
            blocks.push(b);
        }
    }
    blocks
}

/// A point of the mission the region must contain.
struct Place {
    what: String,
    x: f64,
    y: f64,
    key: String,
    at: Location,
}

fn number(v: &str) -> Option<f64> {
    v.trim().parse::<f64>().ok().filter(|n| n.is_finite())
}

/// `x=, y=, ...` (a start_pos) or `x,y`: the point, when it reads (a block that does not read
/// is its own app's error).
fn point_of(value: &str) -> Option<(f64, f64)> {
    if value.contains('=') {
        let kv = parse_kv(value).ok()?;
        let get = |k: &str| kv.iter().find(|(key, _)| key.eq_ignore_ascii_case(k));
        let coord = |k: &str| match get(k) {
            None => Some(0.0),
            Some((_, v)) => number(v),
        };
        Some((coord("x")?, coord("y")?))
    } else {
        let (x, y) = value.split_once(',')?;
        Some((number(x)?, number(y)?))
    }
}

/// The start of a simulator's block: its `start_pos`, or the origin when it has none.
fn start_of(block: &Block, app: &str, places: &mut Vec<Place>) {
    let what = format!("{}'s start", block.name);
    match block.get("start_pos") {
        Some(e) => {
            if let Some((x, y)) = point_of(&e.value) {
                places.push(Place {
                    what,
                    x,
                    y,
                    key: e.key.clone(),
                    at: e.at.clone(),
                });
            }
        }
        None => places.push(Place {
            what: format!("{what} (no start_pos in the {app} block: the origin)"),
            x: 0.0,
            y: 0.0,
            key: "start_pos".into(),
            at: block.at.clone(),
        }),
    }
}

/// The points of a way-point list as pGuideDCF reads it (`pts={x,y:...}`, `x,y:x,y`, a
/// MOOS-IvP pattern such as `format=lawnmower, ...`, with a depth or an altitude); none when
/// it does not read (pGuideDCF refuses it itself).
fn waypoints_of(value: &str) -> Vec<(f64, f64)> {
    dcf_moos::waypoints::parse_waypoints(value)
        .map(|w| w.points.iter().map(|p| (p.x, p.y)).collect())
        .unwrap_or_default()
}

/// Every start and way-point of the mission: uSimAUV's start (unless it runs the sonar
/// only), the simulated front seat's start, pGuideDCF's way-points and return point.
fn places(mission: &Mission) -> Vec<Place> {
    let mut places = Vec::new();
    for b in app_blocks(mission, "uSimAUV") {
        let sonar_only = b
            .get_str("mode")
            .is_some_and(|m| m.eq_ignore_ascii_case("sonar_only"));
        if !sonar_only {
            start_of(b, "uSimAUV", &mut places);
        }
    }
    for b in app_blocks(mission, "iver2-frontseat") {
        start_of(b, "iver2-frontseat", &mut places);
    }
    for b in app_blocks(mission, "pGuideDCF") {
        if let Some(e) = b.get("waypoints") {
            for (i, (x, y)) in waypoints_of(&e.value).into_iter().enumerate() {
                places.push(Place {
                    what: format!("{}'s way-point {i}", b.name),
                    x,
                    y,
                    key: e.key.clone(),
                    at: e.at.clone(),
                });
            }
        }
        if let Some(e) = b.get("return_point")
            && let Some(&(x, y)) = waypoints_of(&e.value).first()
        {
            places.push(Place {
                what: format!("{}'s return point", b.name),
                x,
                y,
                key: e.key.clone(),
                at: e.at.clone(),
            });
        }
    }
    places
}

/// The region must contain every start and way-point of the mission.
fn check_starts(region: &ConvexRegion, e: &Entry, mission: &Mission) -> Result<(), MissionError> {
    for p in places(mission) {
        if !region.contains(p.x, p.y) {
            return Err(e.bad_value(
                "a region containing every start and way-point of the mission",
                &format!(
                    "{} x={}, y={} (`{}` at {}) is {:.1} m outside it: widen the region or move the point",
                    p.what,
                    p.x,
                    p.y,
                    p.key,
                    p.at,
                    -region.inside_distance(p.x, p.y)
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mission(envelope: &str, rest: &str) -> Mission {
        let text = format!(
            "ProcessConfig = ANTLER\n{{\n  Run = uSimAUV @ NewConsole = false ~ sim_a\n}}\n\
             ProcessConfig = pSafetyEnvelope\n{{\n{envelope}\n}}\n{rest}"
        );
        Mission::parse(&text, "/tmp/m.moos").unwrap()
    }

    fn read(m: &Mission) -> Result<EnvelopeConfig, MissionError> {
        EnvelopeConfig::from_block(m.block("pSafetyEnvelope").unwrap(), m)
    }

    #[test]
    fn defaults_are_off() {
        let c = read(&mission("", "")).unwrap();
        assert_eq!(c.limits, Limits::default());
        assert_eq!(c.safe.climb_altitude, 2.0);
        assert_eq!(c.safe.climb_speed, 1.0);
        assert!(!c.safe.front_seat_stop && !c.active_at_start);
        let c = read(&mission("min_altitude = 2.5\nregion_margin = 3", "")).unwrap();
        assert_eq!(c.safe.climb_altitude, 3.5);
        assert!(
            c.warnings[0].contains("without predict"),
            "{:?}",
            c.warnings
        );
    }

    #[test]
    fn bad_values_name_file_line_and_key() {
        for (body, key) in [
            ("max_depth = -1", "max_depth"),
            ("min_altitude = nan", "min_altitude"),
            ("max_time = inf", "max_time"),
            ("nav_timeout = soon", "nav_timeout"),
            ("guidance_timeout = -3", "guidance_timeout"),
            ("region_exit_time = -0.5", "region_exit_time"),
            ("region_margin = -1", "region_margin"),
            ("stop_decel = 0", "stop_decel"),
            ("stop_latency = -1", "stop_latency"),
            ("climb_speed = 0", "climb_speed"),
            ("climb_speed = 5", "climb_speed"),
            ("climb_altitude = -1", "climb_altitude"),
            ("predict = perhaps", "predict"),
            ("front_seat_stop = 2", "front_seat_stop"),
            ("region = pts={0,0:100,-50:100,0:0,-50}", "region"),
            ("region = pts={0,0:10,0}", "region"),
            ("region = radial:: x=0, y=0, radius=-5, pts=8", "region"),
        ] {
            let e = read(&mission(body, "")).unwrap_err();
            let s = e.to_string();
            assert!(
                s.contains("/tmp/m.moos:7") && s.contains(key),
                "{body}: {s}"
            );
        }
        let s = read(&mission("region = pts={0,0:100,-50:100,0:0,-50}", ""))
            .unwrap_err()
            .to_string();
        assert!(s.contains("not a convex polygon"), "{s}");
    }

    #[test]
    fn the_region_must_contain_the_starts_and_the_way_points() {
        let region = "region = pts={-10,-10:100,-10:100,20:-10,20}";
        // uSimAUV under its alias, the front seat, pGuideDCF's way-points and return point
        let ok = "ProcessConfig = sim_a\n{\n  start_pos = x=5, y=5, heading=90\n}\n\
                  ProcessConfig = iver2-frontseat\n{\n  start_pos = x=0, y=0\n}\n\
                  ProcessConfig = pGuideDCF\n{\n  waypoints = pts={40,8:80,0}, depth=3\n  return_point = 0,0\n}\n";
        read(&mission(region, ok)).unwrap();
        for (edit, key, line, what) in [
            (
                ok.replace("x=5, y=5", "x=500, y=5"),
                "start_pos",
                11,
                "sim_a's start",
            ),
            (
                ok.replace("start_pos = x=0, y=0", "start_pos = x=0, y=-30"),
                "start_pos",
                15,
                "iver2-frontseat's start",
            ),
            (ok.replace("80,0", "80,40"), "waypoints", 19, "way-point 1"),
            (
                ok.replace("return_point = 0,0", "return_point = -50,0"),
                "return_point",
                20,
                "return point",
            ),
            (
                ok.replace(
                    "ProcessConfig = sim_a\n{\n  start_pos = x=5, y=5, heading=90\n}\n",
                    "ProcessConfig = sim_a\n{\n}\n",
                )
                .replace("x=0, y=0", "x=1, y=1"),
                "start_pos",
                0,
                "",
            ),
        ] {
            let r = read(&mission(region, &edit));
            if line == 0 {
                // no start_pos: the origin, inside
                r.unwrap();
                continue;
            }
            let s = r.unwrap_err().to_string();
            assert!(
                s.starts_with("/tmp/m.moos:7: key `region`")
                    && s.contains(&format!("`{key}` at /tmp/m.moos:{line}"))
                    && s.contains(what),
                "{key}: {s}"
            );
        }
        // a pattern's way-points are checked too
        let pattern = ok.replace(
            "pts={40,8:80,0}, depth=3",
            "format=lawnmower, x=40, y=0, width=60, height=20, lane_width=10, rows=north-south, depth=3",
        );
        read(&mission(region, &pattern)).unwrap();
        let s = read(&mission(region, &pattern.replace("height=20", "height=60")))
            .unwrap_err()
            .to_string();
        assert!(
            s.contains("way-point") && s.contains("`waypoints` at /tmp/m.moos:19"),
            "{s}"
        );
        // a sonar-only uSimAUV has no start of its own; a simulator without start_pos starts at the origin
        let far = "region = pts={10,10:100,10:100,20:10,20}";
        read(&mission(
            far,
            "ProcessConfig = sim_a\n{\n  mode = sonar_only\n}\n",
        ))
        .unwrap();
        let s = read(&mission(far, "ProcessConfig = uSimAUV\n{\n}\n"))
            .unwrap_err()
            .to_string();
        assert!(s.contains("no start_pos in the uSimAUV block"), "{s}");
    }
}
