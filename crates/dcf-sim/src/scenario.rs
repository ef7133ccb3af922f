//! Scenario files (`shared/dcf/scenario.schema.json`): parsed and validated by
//! hand so that every error names the offending field.

use auv_sim::{DepthParams, DynamicsParams, Seabed};
use dcf::frames::compass_deg_to_paper;
use dcf::{
    Circle, DepthGoal, DepthLimits, GuidanceParams, Obstacle, Occlusion, Polygon, Profile,
    SpeedCmd, Vec2, YawLaw,
};
use serde_json::{Map, Value};
use thiserror::Error;

/// A scenario that does not follow the schema; `field` is a JSON path.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("scenario field `{field}`: {message}")]
pub struct ScenarioError {
    pub field: String,
    pub message: String,
}

fn err<T>(field: impl Into<String>, message: impl Into<String>) -> Result<T, ScenarioError> {
    Err(ScenarioError {
        field: field.into(),
        message: message.into(),
    })
}

/// An obstacle, its optional label and its top.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleSpec {
    pub obstacle: Obstacle,
    pub label: Option<String>,
    /// `top_depth` \[m, positive down\]: a rock from the seabed up to there; None: it spans
    /// the water column (the paper's obstacles).
    pub top_depth: Option<f64>,
}

/// The scenario's seabed: given, or an ESRI ASCII grid file to read (relative to the
/// scenario file).
#[derive(Debug, Clone, PartialEq)]
pub enum SeabedSpec {
    Given(Seabed),
    File(std::path::PathBuf),
}

/// A vehicle: start, compass heading, way-points.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpec {
    pub name: Option<String>,
    pub start: Vec2,
    pub heading_deg: f64,
    pub waypoints: Vec<Vec2>,
    /// What the vertical channel holds on every leg (`depth` or `altitude`); None: the
    /// surface, as in the paper.
    pub depth_goal: Option<DepthGoal>,
    /// \[m, positive down\].
    pub start_depth: f64,
}

impl VehicleSpec {
    /// φ(0) = (90 − heading_deg)·(π/180).
    pub fn initial_heading(&self) -> f64 {
        compass_deg_to_paper(self.heading_deg)
    }

    /// The vehicle's name, or its index when it has none.
    pub fn display_name(&self, index: usize) -> String {
        self.name.clone().unwrap_or_else(|| index.to_string())
    }
}

/// A value a scenario sets on top of the profile's defaults.
#[derive(Debug, Clone, PartialEq)]
pub enum Setting {
    Number(f64),
    Occlusion(Occlusion),
    YawLaw(YawLaw),
    SpeedCmd(SpeedCmd),
    Bool(bool),
}

/// One parameter swept over values, run by run.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub parameter: String,
    pub values: Vec<f64>,
}

/// A parsed scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: Option<String>,
    pub profile: Profile,
    pub dt: Option<f64>,
    pub t_max: Option<f64>,
    pub obstacles: Vec<ObstacleSpec>,
    pub vehicles: Vec<VehicleSpec>,
    /// `guidance.*` and `dynamics.*` keys set by the file, in file order.
    pub settings: Vec<(String, Setting)>,
    pub sweep: Option<Sweep>,
    /// None: the water's depth unknown (no altitude).
    pub seabed: Option<SeabedSpec>,
}

/// The water column of a run (this project's extension; the defaults leave a 2D scenario
/// as the paper's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnConfig {
    /// The depth loop (`dynamics.max_pitch_deg`, `max_depth_rate`, `depth_time_constant`,
    /// `buoyancy_rate`).
    pub depth: DepthParams,
    /// Only obstacles whose top reaches the vehicle's depth band count in the horizontal
    /// field (`guidance.depth_band`, default true); false: every rock full height.
    pub depth_band: bool,
    /// \[m\]: the band's margin either way (`guidance.depth_margin`, default 1).
    pub depth_margin: f64,
    /// `guidance.max_depth`, `min_altitude`, `seabed_filter`, `depth_rate_limit`.
    pub limits: DepthLimits,
    /// \[deg\]: the sonar beam's full height (`guidance.sonar_vertical_beam`, default 20).
    pub beam_deg: f64,
    /// \[deg\]: the beam's tilt below the horizontal (`guidance.sonar_tilt`, default 10).
    pub tilt_deg: f64,
    /// The R³ profile (`guidance.r3`, default false; dcf::r3): rocks on the way are passed
    /// over where the vertical channel can, and the depth set-point is the vertical component
    /// of the field. It needs the depth band (it passes over what the band leaves out too).
    pub r3: bool,
}

impl Default for ColumnConfig {
    fn default() -> Self {
        ColumnConfig {
            depth: DepthParams::default(),
            depth_band: true,
            depth_margin: 1.0,
            limits: DepthLimits::default(),
            beam_deg: 20.0,
            tilt_deg: 10.0,
            r3: false,
        }
    }
}

/// Everything one run needs: guidance and dynamics parameters, the water's and the
/// navigation's disturbances, T, t_max.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunConfig {
    pub guidance: GuidanceParams,
    pub dynamics: DynamicsParams,
    pub disturbance: auv_sim::DisturbanceParams,
    pub dt: f64,
    pub t_max: f64,
    /// The heading interface (`dynamics.heading_gain` > 0): the vehicle follows the guidance's
    /// heading command with a heading loop of this gain \[1/s\] on its own (true) heading, as
    /// uSimAUV's `heading_control` and the Iver 2 front seat do. None: yaw-rate commands.
    pub heading_gain: Option<f64>,
    /// With the heading interface, command the heading with the feed-forward of the planned turn
    /// (`dcf::command::feedforward_heading`, `guidance.heading_feedforward`, default true), or
    /// else the heading φ_c itself.
    pub heading_feedforward: bool,
    /// Every obstacle of the scenario is given to the guidance in advance (a map, as
    /// pObstacleMgr's given obstacles), and the robust law plans its way through them
    /// (`dcf::Guidance::set_map`); it still reacts to what its sonar senses.
    /// (`guidance.given_map`, default false.)
    pub given_map: bool,
    /// The water column.
    pub column: ColumnConfig,
}

const GUIDANCE_NUMBERS: &[&str] = &[
    "a_s",
    "a_r",
    "a_minus",
    "r",
    "d0",
    "capture_radius",
    "sensor_range",
    "d_floor",
    "a_cap",
    "agent_radius",
    "margin",
    "drift_time",
    "nav_filter_gain",
    "heading_filter_gain",
    "margin_sigmas",
    "steerage_speed",
    "depth_margin",
    "max_depth",
    "min_altitude",
    "seabed_filter",
    "depth_rate_limit",
    "depth_lead_time",
    "sonar_vertical_beam",
    "sonar_tilt",
];
/// Keys of the `disturbance` section (auv_sim::DisturbanceParams).
const DISTURBANCE_NUMBERS: &[&str] = &[
    "current_east",
    "current_north",
    "current_sigma",
    "current_tau",
    "position_sigma",
    "drift_rate",
    "heading_sigma_deg",
    "sonar_range_sigma",
    "sonar_miss_prob",
    "sonar_false_rate",
    "sonar_false_radius",
    "gps_depth",
    "gps_fix_time",
    "altitude_sigma",
    "seed",
];
const DYNAMICS_NUMBERS: &[&str] = &[
    "t_v",
    "zeta_v",
    "t_w",
    "zeta_w",
    "v_max_kts",
    "a_max_kts_s",
    "w_max_deg_s",
    "alpha_max_deg_s2",
    "heading_gain",
    "steerage_speed",
    "max_pitch_deg",
    "max_depth_rate",
    "depth_time_constant",
    "buoyancy_rate",
];

fn number(v: &Value, field: &str) -> Result<f64, ScenarioError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => err(field, format!("expected a number, got {v}")),
    }
}

fn string(v: &Value, field: &str) -> Result<String, ScenarioError> {
    v.as_str().map(str::to_owned).ok_or_else(|| ScenarioError {
        field: field.into(),
        message: format!("expected a string, got {v}"),
    })
}

fn point(v: &Value, field: &str) -> Result<Vec2, ScenarioError> {
    match v.as_array() {
        Some(a) if a.len() == 2 => Ok(Vec2::new(
            number(&a[0], &format!("{field}[0]"))?,
            number(&a[1], &format!("{field}[1]"))?,
        )),
        _ => err(field, format!("expected a point [x, y], got {v}")),
    }
}

fn object<'a>(v: &'a Value, field: &str) -> Result<&'a Map<String, Value>, ScenarioError> {
    v.as_object().ok_or_else(|| ScenarioError {
        field: field.into(),
        message: format!("expected an object, got {v}"),
    })
}

fn array<'a>(v: &'a Value, field: &str) -> Result<&'a Vec<Value>, ScenarioError> {
    v.as_array().ok_or_else(|| ScenarioError {
        field: field.into(),
        message: format!("expected an array, got {v}"),
    })
}

fn only_keys(m: &Map<String, Value>, allowed: &[&str], field: &str) -> Result<(), ScenarioError> {
    for k in m.keys() {
        if !allowed.contains(&k.as_str()) {
            let at = if field.is_empty() {
                k.clone()
            } else {
                format!("{field}.{k}")
            };
            return err(
                at,
                format!("unknown field (allowed: {})", allowed.join(", ")),
            );
        }
    }
    Ok(())
}

fn required<'a>(
    m: &'a Map<String, Value>,
    key: &str,
    field: &str,
) -> Result<&'a Value, ScenarioError> {
    m.get(key).ok_or_else(|| ScenarioError {
        field: if field.is_empty() {
            key.into()
        } else {
            format!("{field}.{key}")
        },
        message: "required field is missing".into(),
    })
}

fn positive(x: f64, field: &str) -> Result<f64, ScenarioError> {
    if x > 0.0 {
        Ok(x)
    } else {
        err(field, format!("must be > 0, got {x}"))
    }
}

fn obstacle(v: &Value, field: &str) -> Result<ObstacleSpec, ScenarioError> {
    let m = object(v, field)?;
    let ty = string(required(m, "type", field)?, &format!("{field}.type"))?;
    let label = match m.get("label") {
        Some(l) => Some(string(l, &format!("{field}.label"))?),
        None => None,
    };
    let top_depth = match m.get("top_depth") {
        Some(t) => {
            let f = format!("{field}.top_depth");
            let t = number(t, &f)?;
            if t < 0.0 {
                return err(f, format!("a depth, positive down, >= 0; got {t}"));
            }
            Some(t)
        }
        None => None,
    };
    let obstacle = match ty.as_str() {
        "circle" => {
            only_keys(
                m,
                &["type", "center", "radius", "label", "top_depth"],
                field,
            )?;
            let c = point(required(m, "center", field)?, &format!("{field}.center"))?;
            let f = format!("{field}.radius");
            let r = positive(number(required(m, "radius", field)?, &f)?, &f)?;
            Obstacle::Circle(Circle::new(c, r).map_err(|e| ScenarioError {
                field: field.into(),
                message: e.to_string(),
            })?)
        }
        "polygon" => {
            only_keys(m, &["type", "vertices", "label", "top_depth"], field)?;
            let f = format!("{field}.vertices");
            let vs = array(required(m, "vertices", field)?, &f)?;
            if vs.len() < 3 {
                return err(f, format!("needs at least 3 vertices, got {}", vs.len()));
            }
            let pts = vs
                .iter()
                .enumerate()
                .map(|(i, p)| point(p, &format!("{f}[{i}]")))
                .collect::<Result<Vec<_>, _>>()?;
            Obstacle::Polygon(Polygon::new(pts).map_err(|e| ScenarioError {
                field: f.clone(),
                message: e.to_string(),
            })?)
        }
        other => {
            return err(
                format!("{field}.type"),
                format!("expected \"circle\" or \"polygon\", got {other:?}"),
            );
        }
    };
    Ok(ObstacleSpec {
        obstacle,
        label,
        top_depth,
    })
}

fn vehicle(v: &Value, field: &str) -> Result<VehicleSpec, ScenarioError> {
    let m = object(v, field)?;
    only_keys(
        m,
        &[
            "name",
            "start",
            "heading_deg",
            "waypoints",
            "depth",
            "altitude",
            "start_depth",
        ],
        field,
    )?;
    let name = match m.get("name") {
        Some(n) => Some(string(n, &format!("{field}.name"))?),
        None => None,
    };
    let start = point(required(m, "start", field)?, &format!("{field}.start"))?;
    let heading_deg = number(
        required(m, "heading_deg", field)?,
        &format!("{field}.heading_deg"),
    )?;
    let f = format!("{field}.waypoints");
    let ws = array(required(m, "waypoints", field)?, &f)?;
    if ws.is_empty() {
        return err(f, "needs at least one way-point");
    }
    let waypoints = ws
        .iter()
        .enumerate()
        .map(|(i, p)| point(p, &format!("{f}[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    let nonneg = |key: &str| -> Result<Option<f64>, ScenarioError> {
        match m.get(key) {
            None => Ok(None),
            Some(v) => {
                let f = format!("{field}.{key}");
                let x = number(v, &f)?;
                if x < 0.0 {
                    return err(f, format!("must be >= 0 m, got {x}"));
                }
                Ok(Some(x))
            }
        }
    };
    let depth_goal = match (nonneg("depth")?, nonneg("altitude")?) {
        (Some(_), Some(_)) => {
            return err(
                format!("{field}.altitude"),
                "a vehicle holds a depth or an altitude, not both",
            );
        }
        (Some(d), None) => Some(DepthGoal::Depth(d)),
        (None, Some(a)) => Some(DepthGoal::Altitude(a)),
        (None, None) => None,
    };
    Ok(VehicleSpec {
        name,
        start,
        heading_deg,
        waypoints,
        depth_goal,
        start_depth: nonneg("start_depth")?.unwrap_or(0.0),
    })
}

/// `seabed`: `{"depth": 30}`, `{"depth": 20, "slope": [0.05, 0]}` (deeper by 0.05 m per metre
/// east) or `{"file": "seabed.asc"}`.
fn seabed(v: &Value) -> Result<SeabedSpec, ScenarioError> {
    let m = object(v, "seabed")?;
    only_keys(m, &["depth", "slope", "file"], "seabed")?;
    if let Some(f) = m.get("file") {
        if m.len() > 1 {
            return err(
                "seabed.file",
                "a grid file stands alone (no depth or slope beside it)",
            );
        }
        return Ok(SeabedSpec::File(string(f, "seabed.file")?.into()));
    }
    let depth = positive(
        number(required(m, "depth", "seabed")?, "seabed.depth")?,
        "seabed.depth",
    )?;
    Ok(SeabedSpec::Given(match m.get("slope") {
        None => Seabed::Flat(depth),
        Some(s) => Seabed::Plane {
            depth,
            slope: point(s, "seabed.slope")?,
        },
    }))
}

fn setting(section: &str, key: &str, v: &Value) -> Result<Setting, ScenarioError> {
    let field = format!("{section}.{key}");
    let enum_of = |allowed: &[&str]| -> Result<String, ScenarioError> {
        let s = string(v, &field)?;
        if allowed.contains(&s.as_str()) {
            Ok(s)
        } else {
            err(&field, format!("expected one of {allowed:?}, got {s:?}"))
        }
    };
    Ok(match (section, key) {
        ("guidance", "occlusion") => {
            Setting::Occlusion(match enum_of(&["cover", "wider", "none"])?.as_str() {
                "cover" => Occlusion::Cover,
                "wider" => Occlusion::Wider,
                _ => Occlusion::None,
            })
        }
        ("guidance", "yaw_law") => Setting::YawLaw(match enum_of(&["hfb", "literal"])?.as_str() {
            "hfb" => YawLaw::Hfb,
            _ => YawLaw::Literal,
        }),
        ("guidance", "speed_cmd") => {
            Setting::SpeedCmd(match enum_of(&["norm", "proj"])?.as_str() {
                "norm" => SpeedCmd::Norm,
                _ => SpeedCmd::Proj,
            })
        }
        (
            "guidance",
            "rotor_cutoff"
            | "heading_feedforward"
            | "estimate_current"
            | "given_map"
            | "depth_band"
            | "r3",
        ) => match v.as_bool() {
            Some(b) => Setting::Bool(b),
            None => return err(field, format!("expected true or false, got {v}")),
        },
        ("guidance", k) if GUIDANCE_NUMBERS.contains(&k) => Setting::Number(number(v, &field)?),
        ("dynamics", k) if DYNAMICS_NUMBERS.contains(&k) => Setting::Number(number(v, &field)?),
        ("disturbance", k) if DISTURBANCE_NUMBERS.contains(&k) => {
            Setting::Number(number(v, &field)?)
        }
        _ => {
            let allowed: Vec<&str> = match section {
                "guidance" => GUIDANCE_NUMBERS
                    .iter()
                    .copied()
                    .chain([
                        "occlusion",
                        "yaw_law",
                        "speed_cmd",
                        "rotor_cutoff",
                        "heading_feedforward",
                        "estimate_current",
                        "given_map",
                        "depth_band",
                        "r3",
                    ])
                    .collect(),
                "disturbance" => DISTURBANCE_NUMBERS.to_vec(),
                _ => DYNAMICS_NUMBERS.to_vec(),
            };
            return err(
                field,
                format!("unknown field (allowed: {})", allowed.join(", ")),
            );
        }
    })
}

/// Sets one `guidance.*`, `dynamics.*` or `dt` key on a run configuration.
pub fn apply(cfg: &mut RunConfig, key: &str, s: &Setting) -> Result<(), ScenarioError> {
    let g = &mut cfg.guidance;
    let d = &mut cfg.dynamics;
    match (key, s) {
        ("dt", Setting::Number(x)) => cfg.dt = positive(*x, key)?,
        ("guidance.a_s", Setting::Number(x)) => g.a_s = *x,
        ("guidance.a_r", Setting::Number(x)) => g.a_r = *x,
        ("guidance.a_minus", Setting::Number(x)) => g.a_minus = *x,
        ("guidance.r", Setting::Number(x)) => g.r = positive(*x, key)?,
        ("guidance.d0", Setting::Number(x)) => g.d0 = *x,
        ("guidance.capture_radius", Setting::Number(x)) => g.capture_radius = *x,
        ("guidance.sensor_range", Setting::Number(x)) => g.sensor_range = *x,
        ("guidance.d_floor", Setting::Number(x)) => g.guard.d_floor = positive(*x, key)?,
        ("guidance.a_cap", Setting::Number(x)) => g.guard.a_cap = positive(*x, key)?,
        ("guidance.agent_radius", Setting::Number(x)) => g.agent_radius = *x,
        ("guidance.margin", Setting::Number(x)) => g.robust.margin = *x,
        ("guidance.drift_time", Setting::Number(x)) => g.robust.drift_time = *x,
        ("guidance.nav_filter_gain", Setting::Number(x)) => g.robust.nav_filter_gain = *x,
        ("guidance.heading_filter_gain", Setting::Number(x)) => g.robust.heading_filter_gain = *x,
        ("guidance.steerage_speed", Setting::Number(x)) => g.robust.steerage_speed = *x,
        ("guidance.margin_sigmas", Setting::Number(x)) => g.robust.margin_sigmas = *x,
        ("guidance.occlusion", Setting::Occlusion(o)) => g.occlusion = *o,
        ("guidance.yaw_law", Setting::YawLaw(y)) => g.yaw_law = *y,
        ("guidance.speed_cmd", Setting::SpeedCmd(c)) => g.speed_cmd = *c,
        ("guidance.rotor_cutoff", Setting::Bool(b)) => g.rotor_cutoff = *b,
        ("guidance.heading_feedforward", Setting::Bool(b)) => cfg.heading_feedforward = *b,
        ("guidance.given_map", Setting::Bool(b)) => cfg.given_map = *b,
        ("guidance.estimate_current", Setting::Bool(b)) => g.robust.estimate_current = *b,
        ("guidance.depth_band", Setting::Bool(b)) => cfg.column.depth_band = *b,
        ("guidance.r3", Setting::Bool(b)) => cfg.column.r3 = *b,
        ("guidance.depth_margin", Setting::Number(x)) => {
            cfg.column.depth_margin = if *x >= 0.0 {
                *x
            } else {
                return err(key, format!("must be >= 0 m, got {x}"));
            }
        }
        ("guidance.max_depth", Setting::Number(x)) => {
            cfg.column.limits.max_depth = positive(*x, key)?
        }
        ("guidance.min_altitude", Setting::Number(x)) => {
            cfg.column.limits.min_altitude = if *x >= 0.0 {
                *x
            } else {
                return err(key, format!("must be >= 0 m, got {x}"));
            }
        }
        ("guidance.seabed_filter", Setting::Number(x)) => {
            cfg.column.limits.seabed_filter = positive(*x, key)?
        }
        ("guidance.depth_rate_limit", Setting::Number(x)) => {
            cfg.column.limits.rate_limit = positive(*x, key)?
        }
        ("guidance.depth_lead_time", Setting::Number(x)) => {
            cfg.column.limits.lead_time = if *x >= 0.0 {
                *x
            } else {
                return err(key, format!("must be >= 0 s, got {x}"));
            }
        }
        ("guidance.sonar_vertical_beam", Setting::Number(x)) if *x > 0.0 && *x < 180.0 => {
            cfg.column.beam_deg = *x
        }
        ("guidance.sonar_vertical_beam", Setting::Number(x)) => {
            return err(key, format!("degrees in (0, 180), got {x}"));
        }
        ("guidance.sonar_tilt", Setting::Number(x)) if x.abs() < 80.0 => cfg.column.tilt_deg = *x,
        ("guidance.sonar_tilt", Setting::Number(x)) => {
            return err(key, format!("degrees down within ±80, got {x}"));
        }
        ("dynamics.max_pitch_deg", Setting::Number(x)) => {
            cfg.column.depth.max_pitch_deg = positive(*x, key)?
        }
        ("dynamics.max_depth_rate", Setting::Number(x)) => {
            cfg.column.depth.max_depth_rate = positive(*x, key)?
        }
        ("dynamics.depth_time_constant", Setting::Number(x)) => {
            cfg.column.depth.time_constant = positive(*x, key)?
        }
        ("dynamics.buoyancy_rate", Setting::Number(x)) => {
            cfg.column.depth.buoyancy_rate = if *x >= 0.0 {
                *x
            } else {
                return err(key, format!("must be >= 0 m/s, got {x}"));
            }
        }
        ("dynamics.heading_gain", Setting::Number(x)) => {
            cfg.heading_gain = match *x {
                0.0 => None,
                k if k > 0.0 => Some(k),
                _ => return err(key, format!("must be >= 0 (0: yaw-rate commands), got {x}")),
            }
        }
        ("dynamics.t_v", Setting::Number(x)) => d.t_v = positive(*x, key)?,
        ("dynamics.zeta_v", Setting::Number(x)) => d.zeta_v = *x,
        ("dynamics.t_w", Setting::Number(x)) => d.t_w = positive(*x, key)?,
        ("dynamics.zeta_w", Setting::Number(x)) => d.zeta_w = *x,
        ("dynamics.v_max_kts", Setting::Number(x)) => d.v_max_kts = positive(*x, key)?,
        ("dynamics.a_max_kts_s", Setting::Number(x)) => d.a_max_kts_s = positive(*x, key)?,
        ("dynamics.w_max_deg_s", Setting::Number(x)) => d.w_max_deg_s = positive(*x, key)?,
        ("dynamics.alpha_max_deg_s2", Setting::Number(x)) => {
            d.alpha_max_deg_s2 = positive(*x, key)?
        }
        ("dynamics.steerage_speed", Setting::Number(x)) => {
            d.steerage_speed = match *x {
                v if v >= 0.0 => v,
                _ => {
                    return err(
                        key,
                        format!("must be >= 0 m/s (0: turns at any speed), got {x}"),
                    );
                }
            }
        }
        (k, Setting::Number(x)) if k.starts_with("disturbance.") => {
            let w = &mut cfg.disturbance;
            let nonneg = |x: f64| {
                if x >= 0.0 {
                    Ok(x)
                } else {
                    err(key, format!("must be >= 0, got {x}"))
                }
            };
            match &k["disturbance.".len()..] {
                "current_east" => w.current.x = *x,
                "current_north" => w.current.y = *x,
                "current_sigma" => w.current_sigma = nonneg(*x)?,
                "current_tau" => w.current_tau = nonneg(*x)?,
                "position_sigma" => w.position_sigma = nonneg(*x)?,
                "drift_rate" => w.drift_rate = nonneg(*x)?,
                "heading_sigma_deg" => w.heading_sigma_deg = nonneg(*x)?,
                "sonar_range_sigma" => w.sonar.range_sigma = nonneg(*x)?,
                "sonar_miss_prob" if (0.0..=1.0).contains(x) => w.sonar.miss_prob = *x,
                "sonar_miss_prob" => return err(key, format!("must be in [0, 1], got {x}")),
                "sonar_false_rate" => w.sonar.false_rate = nonneg(*x)?,
                "sonar_false_radius" => w.sonar.false_radius = nonneg(*x)?,
                "gps_depth" => w.gps_depth = nonneg(*x)?,
                "gps_fix_time" => w.gps_fix_time = nonneg(*x)?,
                "altitude_sigma" => w.altitude_sigma = nonneg(*x)?,
                "seed" if *x >= 0.0 && x.fract() == 0.0 => w.seed = *x as u64,
                _ => return err(key, "cannot be set to this value"),
            }
        }
        _ => return err(key, "cannot be set to this value"),
    }
    Ok(())
}

impl Scenario {
    /// Parses and validates a scenario's JSON text.
    pub fn from_json(text: &str) -> Result<Scenario, ScenarioError> {
        let v: Value = serde_json::from_str(text).map_err(|e| ScenarioError {
            field: "(document)".into(),
            message: format!("not valid JSON: {e}"),
        })?;
        Self::from_value(&v)
    }

    /// Validates a JSON value against the scenario schema.
    pub fn from_value(v: &Value) -> Result<Scenario, ScenarioError> {
        let m = object(v, "(document)")?;
        only_keys(
            m,
            &[
                "name",
                "profile",
                "dt",
                "t_max",
                "obstacles",
                "vehicles",
                "guidance",
                "dynamics",
                "disturbance",
                "sweep",
                "seabed",
            ],
            "",
        )?;
        let name = match m.get("name") {
            Some(n) => Some(string(n, "name")?),
            None => None,
        };
        let profile = match m.get("profile") {
            None => Profile::Paper,
            Some(p) => match p.as_str() {
                Some("paper") => Profile::Paper,
                Some("robust") => Profile::Robust,
                _ => {
                    return err(
                        "profile",
                        format!("expected \"paper\" or \"robust\", got {p}"),
                    );
                }
            },
        };
        let dt = match m.get("dt") {
            Some(x) => Some(positive(number(x, "dt")?, "dt")?),
            None => None,
        };
        let t_max = match m.get("t_max") {
            Some(x) => Some(positive(number(x, "t_max")?, "t_max")?),
            None => None,
        };
        let obstacles = array(required(m, "obstacles", "")?, "obstacles")?
            .iter()
            .enumerate()
            .map(|(i, o)| obstacle(o, &format!("obstacles[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let vs = array(required(m, "vehicles", "")?, "vehicles")?;
        if vs.is_empty() {
            return err("vehicles", "needs at least one vehicle");
        }
        let vehicles = vs
            .iter()
            .enumerate()
            .map(|(i, o)| vehicle(o, &format!("vehicles[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let mut settings = Vec::new();
        for section in ["guidance", "dynamics", "disturbance"] {
            if let Some(s) = m.get(section) {
                for (k, val) in object(s, section)? {
                    settings.push((format!("{section}.{k}"), setting(section, k, val)?));
                }
            }
        }
        let sweep = match m.get("sweep") {
            None => None,
            Some(s) => {
                let sm = object(s, "sweep")?;
                only_keys(sm, &["parameter", "values"], "sweep")?;
                let parameter = string(required(sm, "parameter", "sweep")?, "sweep.parameter")?;
                let numeric = parameter == "dt"
                    || parameter
                        .strip_prefix("guidance.")
                        .is_some_and(|k| GUIDANCE_NUMBERS.contains(&k))
                    || parameter
                        .strip_prefix("dynamics.")
                        .is_some_and(|k| DYNAMICS_NUMBERS.contains(&k));
                if !numeric {
                    return err(
                        "sweep.parameter",
                        format!("{parameter:?} is not a numeric guidance.*, dynamics.* or dt key"),
                    );
                }
                let vals = array(required(sm, "values", "sweep")?, "sweep.values")?;
                if vals.is_empty() {
                    return err("sweep.values", "needs at least one value");
                }
                let values = vals
                    .iter()
                    .enumerate()
                    .map(|(i, x)| number(x, &format!("sweep.values[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                Some(Sweep { parameter, values })
            }
        };
        let seabed = m.get("seabed").map(seabed).transpose()?;
        Ok(Scenario {
            name,
            profile,
            dt,
            t_max,
            obstacles,
            vehicles,
            settings,
            sweep,
            seabed,
        })
    }

    /// [`Scenario::from_json`] of a file; a seabed grid it names is read relative to it.
    pub fn load(path: &std::path::Path) -> anyhow::Result<Scenario> {
        use anyhow::Context as _;
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let mut scn = Scenario::from_json(&text).with_context(|| path.display().to_string())?;
        if let Some(SeabedSpec::File(f)) = &scn.seabed {
            let file = path.parent().unwrap_or(std::path::Path::new(".")).join(f);
            let grid = std::fs::read_to_string(&file)
                .with_context(|| format!("{}: seabed.file", path.display()))
                .and_then(|t| {
                    auv_sim::parse_asc(&t).with_context(|| format!("{}", file.display()))
                })?;
            scn.seabed = Some(SeabedSpec::Given(Seabed::Grid(grid)));
        }
        Ok(scn)
    }

    /// Whether anything here has a depth: a seabed, an obstacle with a top, a vehicle that
    /// holds a depth or an altitude or starts below the surface.
    pub fn has_water_column(&self) -> bool {
        self.seabed.is_some()
            || self.obstacles.iter().any(|o| o.top_depth.is_some())
            || self
                .vehicles
                .iter()
                .any(|v| v.depth_goal.is_some() || v.start_depth > 0.0)
    }

    /// The water of a run: the obstacles with their tops, and the seabed (an error when a
    /// seabed file was not read: [`Scenario::load`] reads it). The seabed must be known under
    /// every start and way-point.
    pub fn water(&self) -> anyhow::Result<auv_sim::Water> {
        let seabed = match &self.seabed {
            None => None,
            Some(SeabedSpec::Given(s)) => Some(s.clone()),
            Some(SeabedSpec::File(f)) => {
                anyhow::bail!(
                    "seabed.file {}: not read (load the scenario from its file)",
                    f.display()
                )
            }
        };
        if let Some(s) = &seabed {
            let points = self
                .vehicles
                .iter()
                .flat_map(|v| std::iter::once(&v.start).chain(&v.waypoints));
            if let Some(p) = s.first_unknown(points) {
                anyhow::bail!(
                    "the seabed is not known at x={:.1}, y={:.1} (off the grid or NODATA): the mission area must be on it",
                    p.x,
                    p.y
                );
            }
        }
        Ok(auv_sim::Water {
            obstacles: self.obstacle_list(),
            tops: self.obstacles.iter().map(|o| o.top_depth).collect(),
            seabed,
        })
    }

    /// The static obstacles.
    pub fn obstacle_list(&self) -> Vec<Obstacle> {
        self.obstacles.iter().map(|o| o.obstacle.clone()).collect()
    }

    /// The configuration of one run: the profile's defaults, the file's
    /// settings, then the sweep value (if any).
    pub fn run_config(
        &self,
        profile: Profile,
        sweep_value: Option<f64>,
    ) -> Result<RunConfig, ScenarioError> {
        let mut cfg = RunConfig {
            guidance: GuidanceParams::for_profile(profile),
            dynamics: DynamicsParams::default(),
            disturbance: auv_sim::DisturbanceParams::default(),
            dt: self.dt.unwrap_or(0.1),
            t_max: self.t_max.unwrap_or(150.0),
            heading_gain: None,
            heading_feedforward: true,
            given_map: false,
            column: ColumnConfig::default(),
        };
        for (k, s) in &self.settings {
            apply(&mut cfg, k, s)?;
        }
        if let (Some(sw), Some(x)) = (&self.sweep, sweep_value) {
            apply(&mut cfg, &sw.parameter, &Setting::Number(x)).map_err(|e| ScenarioError {
                field: "sweep.parameter".into(),
                message: e.to_string(),
            })?;
        }
        cfg.guidance.dt = cfg.dt;
        cfg.guidance.limits = cfg.dynamics.limits();
        cfg.guidance.validate().map_err(|e| ScenarioError {
            field: "guidance".into(),
            message: e.to_string(),
        })?;
        Ok(cfg)
    }

    /// The sweep values, or a single `None` run.
    pub fn runs(&self) -> Vec<Option<f64>> {
        match &self.sweep {
            Some(s) => s.values.iter().copied().map(Some).collect(),
            None => vec![None],
        }
    }
}
