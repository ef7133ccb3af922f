//! pGuideDCF's configuration block -> [`dcf::GuidanceParams`] and the app's own settings.

use dcf::frames::{KNOT, deg_to_rad};
use dcf::{DepthLimits, GuidanceParams, Occlusion, Profile, SpeedCmd, YawLaw};
pub use dcf_moos::waypoints::{Waypoints, parse_waypoints};
use moos_lite::mission::{Block, MissionError};

use crate::phases::{DrModel, PhaseConfig};

pub const KEYS: &[&str] = &[
    "waypoints",
    "profile",
    "active_at_start",
    "resume",
    "vehicle_name",
    "stale_nav_timeout",
    "contact_timeout",
    "node_report_timeout",
    "comms_timeout",
    "peer_max_speed",
    "peer_lead_time",
    "tick_marks",
    "heading_loop_gain",
    "plan_route",
    "given_obstacle",
    "a_s",
    "a_r",
    "a_minus",
    "r",
    "d0",
    "capture_radius",
    "sensor_range",
    "occlusion",
    "yaw_law",
    "speed_cmd",
    "rotor_cutoff",
    "anti_windup",
    "turn_in_place",
    "agent_radius",
    "d_floor",
    "a_cap",
    "max_speed",
    "max_accel",
    "max_yaw_rate",
    "max_yaw_accel",
    "margin",
    "k_heading",
    "yaw_brake_frac",
    "speed_brake_frac",
    "lag_time",
    "turn_exponent",
    "stall_time",
    "progress_min",
    "escape_time",
    "field_margin",
    "look_ahead",
    "heading_step",
    "repulsion_length",
    "clearance_buffer",
    "side_hysteresis",
    "estimate_current",
    "drift_time",
    "nav_filter_gain",
    "heading_filter_gain",
    "margin_sigmas",
    "steerage_speed",
    "depth_band",
    "depth_margin",
    "max_depth",
    "min_altitude",
    "seabed_filter",
    "depth_rate_limit",
    "depth_lead_time",
    "surface_depth",
    "column_contact_hold",
    "r3",
    "r3_max_rate",
    "r3_max_pitch",
    "r3_surface_margin",
    "r3_vertical_margin",
    "r3_max_climb",
    "ascent_speed",
    "lead",
    "lead_damper",
    "repeat",
    "return_point",
    "time_limit",
    "surface_period",
    "max_time_at_surface",
    "max_dr_error",
    "dr_drift_rate",
    "dr_distance_fraction",
    "dr_fix_error",
    "dive_tolerance",
    "hold_radius",
    "hold_outer_radius",
    "hold_speed",
    "resume_lane",
];

pub const EXAMPLE: &str = r#"ProcessConfig = pGuideDCF
{
  AppTick   = 10                  // Hz of MOOS time; the guidance sample time T is 1/AppTick
  waypoints = pts={20,0:40,10}    // m, x east, y north; DCF_WAYPOINTS replaces them. Depth: a list-wide
                                  //   depth=5 or altitude=3 (m), or a depth per vertex as its z
                                  //   (pts={20,0,5:40,10,8}); without any the depth is left to the front seat
  profile   = robust              // robust (default) | paper (the paper's law, as printed but eq 8's sign)
  active_at_start = false         // true: guide at once; else wait for DEPLOY=true or DCF_ACTIVE=true
  resume    = true                // on start, continue from the DCF_WPT_INDEX on the bus
  vehicle_name = auv1             // own NAME in NODE_REPORTs, ignored (default: the community)

  stale_nav_timeout   = 2.0       // s of MOOS time without NAV_X/NAV_Y/NAV_HEADING -> speed 0
  contact_timeout     = 5.0       // s a SONAR_CONTACT without expires= is kept
  node_report_timeout = 5.0       // s a NODE_REPORT is kept (comms_timeout = 0)
  comms_timeout  = 0              // s: > 0 in a fleet: hearing no other vehicle this long -> speed 0,
                                  //    and an unheard vehicle's region is kept, not forgotten
  peer_max_speed = 3.0            // kt another vehicle can go: its last report grows by this x its age
  peer_lead_time = 1.0            // s: another vehicle's region also covers where it goes relative to this
                                  //    vehicle this far ahead (SPD along HDG less own velocity); 0: where it was reported
  tick_marks = true               // post DCF_TICK (what each tick used) before its commands, and DCF_SUBSCRIBED
  heading_loop_gain = 1.0         // 1/s of the heading loop that follows DESIRED_HEADING (uSimAUV's heading_gain,
                                  //   the front seat's): DESIRED_HEADING = heading + yaw-rate command / gain, so
                                  //   that loop turns at the commanded rate; 0: DESIRED_HEADING = phi_c itself
  given_obstacle = pts={14,2:16,2:16,4:14,4},label=rock1   // an obstacle known in advance, as pObstacleMgr's
                                  //   given_obstacle (or x=,y=,radius=,label=); repeat the line for each one; the same
                                  //   as a GIVEN_OBSTACLE on the bus
  plan_route = true               // robust profile: plan the shortest way to each way-point through the GIVEN_OBSTACLEs
                                  //   (margin + clearance_buffer + 0.75 m clear where the field allows) and steer along
                                  //   it, posting it as VIEW_SEGLIST <name>_route; false: they are only sensed in range

  // The control functions (eqs 6-16)
  a_s = 2.1389                    // A_s+ [m], stator repulsion (default: 2.1389 paper, 0.25 robust)
  a_r = 2.1389                    // A_r+ [m], rotor repulsion (default: 2.1389 paper, 0.25 robust)
  a_minus = 1.0                   // A- [m/s^2], way-point attraction
  r = 3.0                         // [m], way-point quadratic zone
  d0 = 1.5                        // [m], way-point potential offset (does not change the motion)
  capture_radius = 1.0            // [m], way-point arrival radius
  sensor_range = 10               // [m], to an obstacle's boundary
  occlusion = cover               // cover | wider | none
  agent_radius = 1.0              // [m], other vehicles are circles of this radius
  d_floor = 0.001                 // [m], eq 12 guard
  a_cap = 1e6                     // [m/s^2], eq 12 guard

  // Paper law options (eqs 19-21 and the paper's future work)
  yaw_law = hfb                   // hfb (heading feedback) | literal (eq 21 as printed)
  speed_cmd = norm                // norm |v_c| | proj (v_c along the heading)
  rotor_cutoff = false            // no rotor term past an obstacle's midpoint (robust: true)
  anti_windup = false             // clamp commands to the limits below
  turn_in_place = false           // speed 0 while v_c points behind

  // The vehicle's limits (Table III), used by the robust law and anti_windup
  max_speed = 3.0                 // kt
  max_accel = 1.5                 // kt/s
  max_yaw_rate = 38               // deg/s
  max_yaw_accel = 16              // deg/s^2

  // The robust law (docs/guidance.md)
  margin = 1.0                    // m added to every obstacle
  k_heading = 1.0                 // 1/s
  yaw_brake_frac = 0.8
  speed_brake_frac = 0.5
  lag_time = 0.6                  // s
  turn_exponent = 2.0
  stall_time = 15                 // s without progress_min m of progress starts an escape
  progress_min = 1.0              // m
  escape_time = 60                // s before trying the other side
  field_margin = 0.5              // m, margin inside the control functions
  look_ahead = 8.0                // m of free water a heading needs to be admissible
  heading_step = 3                // deg, step of the admissible-heading search
  repulsion_length = 2.0          // m, an obstacle's push equals the way-point's pull at this distance
  clearance_buffer = 0.15         // m the heading filter keeps beyond margin, for the turn's overshoot
  side_hysteresis = 15            // deg nearer the preferred heading the other side of an obstacle must be
  estimate_current = true         // estimate the water current from the navigated track; steer and check along the ground track
  drift_time = 1.0                // s: in a current, obstacles down-current keep current x drift_time more, and a heading
                                  //   reached by a slow turn is checked from where the drift over the turn leaves the vehicle
  nav_filter_gain = 0.1           // (0, 1]: the position the law uses is dead-reckoned over the time between ticks and
                                  //   moved this fraction toward each new fix (white noise of 0.3 m -> 0.07 m); 1 takes
                                  //   NAV_X/NAV_Y as they are
  heading_filter_gain = 0.2       // (0, 1]: the heading the law uses is predicted by NAV_YAW_RATE between ticks and moved
                                  //   this fraction toward each NAV_HEADING (white noise of 1 deg -> 0.33 deg); 1 takes
                                  //   NAV_HEADING as it is
  margin_sigmas = 1.0             // the margin is kept this many sigma of the navigation filter's own error farther
                                  //   (estimated from NAV_X/NAV_Y's scatter about the dead reckoning): 0.07 m at 0.3 m of noise
  steerage_speed = 0              // m/s: the least speed the vehicle turns at (fins or a rudder turn it only while it makes
                                  //   way); the law does not slow below it to turn. 0: it turns on the spot, as the paper's
                                  //   model does. Beside uSimMarineV22: 1.5 (mission/usimmarine.moos)

  // The water column (docs/water-column.md)
  depth_band     = true           // only obstacles whose top_depth reaches the vehicle's depth band count in the
                                  //   horizontal field (a rock deeper than the band is passed over); false: every rock
                                  //   is full height
  depth_margin   = 1.0            // m: the band reaches this far above and below the vehicle's depth and its target
  max_depth      = 100            // m: DESIRED_DEPTH never deeper (the Iver 2's rated depth)
  min_altitude   = 2.0            // m: DESIRED_DEPTH never closer to the seabed (from NAV_ALTITUDE as measured)
  seabed_filter  = 2.0            // s: altitude mode's low-pass of the seabed under the vehicle (depth + altitude)
  depth_rate_limit = 0.5          // m/s: the fastest altitude mode's depth target moves
  depth_lead_time = 3.0           // s: altitude mode leads the seabed's change by this (the front seat's depth
                                  //   loop lags a moving command by about its time constant)
  surface_depth  = 0.5            // m: after the last way-point of a list with a depth the vehicle surfaces, and
                                  //   DCF_COMPLETE=true comes once NAV_DEPTH is shallower than this
  ascent_speed   = 1.0            // m/s under way while surfacing (at the end, and for a fix; 0: stop and float up
                                  //   at the buoyancy's rate); beside an obstacle reaching its depth it turns away first
  column_contact_hold = 5.0       // s a SONAR_CONTACT with a top_depth is held after it came, and as long after the
                                  //   vehicle is within sensor_range of it (a rock below leaves the sonar's vertical
                                  //   beam as the vehicle closes on it, and must not be forgotten before it is passed)
  r3             = false          // the R3 law (docs/guidance.md, "In three dimensions"): a rock on the way whose top
                                  //   leaves room is passed over, DESIRED_DEPTH is the field's vertical channel, with
                                  //   a ceiling over each rock passed over; needs depth_band = true
  r3_max_rate    = 0.4            // m/s: the vertical rate the R3 law plans a climb with (the depth loop's, with spare)
  r3_max_pitch   = 16             // deg: the pitch it plans with
  r3_surface_margin = 1.0         // m: no pass over a rock shallower than this
  r3_vertical_margin = 0.5        // m: kept over a rock's top beyond min_altitude
  r3_max_climb   = 3.0            // m: the most a pass over climbs, from the deeper of the vehicle and its leg (a taller rock is gone round)

  // A survey (docs/survey.md): the pattern, its phases, surfacing for a fix
  //   waypoints also takes MOOS-IvP's patterns: format=lawnmower, x=, y=, width=, height=, lane_width=,
  //   rows=north-south|east-west, degs=, startx=, starty= (or format=bowtie, ...), with depth= or altitude=
  lead           = 0              // m: > 0 flies every leg after the first as a line, steering at the point this far
                                  //   ahead of the vehicle's foot on it (BHV_Waypoint's lead); DCF_XTRACK is posted
  lead_damper    = 0              // m: within this of the line the lead grows, up to 3x on it (BHV_Waypoint's)
  repeat         = 0              // the pattern is flown repeat + 1 times (BHV_Waypoint's repeat)
  return_point   = 0,0            // x,y [, depth=D | altitude=A], start (where the mission began) or none: where
                                  //   RETURN=true, the end of the pattern or the time limit sends the vehicle (at the
                                  //   surface unless a depth is given); without it the vehicle surfaces and holds where it is
  time_limit     = 0              // s after DEPLOY: return (0: none)
  surface_period = 0              // s since the last GPS fix (GPS_UPDATE_RECEIVED) before surfacing for one (0: never)
  max_time_at_surface = 300       // s the longest wait at the surface for a fix, then down again
  resume_lane    = true           // after the fix, back to where the ascent left the lane (false: on from
                                  //   wherever the surfacing ended, as BHV_PeriodicSurface leaves it)
  max_dr_error   = 0              // m: also surface when the dead reckoning's estimated error passes this (0: never)
  dr_drift_rate  = 0.05           // m/sqrt(s) per axis: the error estimate's random walk (95 %: 2.45 x this x sqrt(t))
  dr_distance_fraction = 0.01     // the estimate's part that grows with the distance travelled submerged
  dr_fix_error   = 0              // m: the estimate's part that a fix leaves
  dive_tolerance = 1.0            // m: a dive ends when the vehicle is this close to its commanded depth
  hold_radius    = 0              // m: 0 stops at the surface at the end; > 0 keeps station there (BHV_StationKeep's
                                  //   inner_radius): speed 0 inside, hold_speed x (d - inner) / (outer - inner) up to
  hold_outer_radius = 15          //   the outer radius, and the guidance's own speed beyond
  hold_speed     = 1.2            // m/s (BHV_StationKeep's outer_speed)
}"#;

pub const INTERFACE: &str = r#"pGuideDCF — interface

Subscribes:
  NAV_X, NAV_Y       double  m       position (x east, y north)
  NAV_HEADING        double  deg     compass heading (0 = north, clockwise)
  NAV_SPEED          double  m/s     surge speed
  NAV_YAW_RATE       double  deg/s   clockwise positive (estimated from NAV_HEADING when absent)
  NAV_DEPTH          double  m       positive down (the depth band; the depth goal's start)
  NAV_ALTITUDE       double  m       above the seabed (altitude mode; min_altitude)
  SONAR_CONTACT      string          x=,y=,radius=,label=[,expires=]  or  pts={x,y:..},label=[,expires=]
  GIVEN_OBSTACLE     string          an XYPolygon (or circle) known in advance, kept until replaced; the robust
                                     profile plans its way through them (plan_route = true)
  NODE_REPORT        string          NAME=,X=,Y=,SPD=,HDG=,... another vehicle: a circle of agent_radius that
                                     grows by peer_max_speed x the report's age, swept along its course
                                     relative to this vehicle for peer_lead_time (docs/fleet.md)
  DCF_WAYPOINTS      string          pts={x,y:x,y:...} or a pattern (format=lawnmower, ...) [,depth=D | ,altitude=A]:
                                     replaces the way-point list
  DEPLOY, DCF_ACTIVE string/double   true/false: start or stop guiding
  RETURN             string/double   true: to the return point (false: back to the survey, if RETURN sent it)
  MOOS_MANUAL_OVERRIDE string        true: nothing is commanded (after one stop); false: on again
  GPS_UPDATE_RECEIVED any            a change is a GPS fix: the surfacing's wait ends, the DR estimate resets
  ENVELOPE_STATE     string          ok | breach,...: on a breach the guidance stops commanding, until the
                                     envelope is reset and a new DEPLOY comes
  DCF_WPT_INDEX      double          read once at start to resume (resume = true)

Publishes:
  DESIRED_SPEED      double  m/s     surge-speed command (0 when stopped or nav is stale)
  DESIRED_YAWRATE    double  deg/s   yaw-rate command, clockwise positive
  DESIRED_HEADING    double  deg     compass heading for pMarinePID / the Iver 2 front seat / uSimAUV's heading loop:
                                     heading + DESIRED_YAWRATE / heading_loop_gain (0: phi_c itself)
  DESIRED_DEPTH      double  m       the leg's depth, or seabed - altitude (filtered, rate-limited), within
                                     [0, max_depth] and min_altitude off the seabed (only when the list has a depth)
  DCF_WPT_INDEX      double          index of the active way-point
  DCF_STATUS         string          state=,wpt=,of=,dist=,speed_cmd=,contacts=,escaping=,profile=,phase=
  DCF_PHASE          string          <phase>, reason=<why> at every change: idle, dive, survey, ascend, at_surface,
                                     return, surface, hold, manual, halted (docs/survey.md)
  DCF_XTRACK         double  m       cross-track error on a leg flown as a line (lead > 0), + right of the leg
  DCF_CYCLE_INDEX    double          the pass of the pattern (repeat > 0), from 0
  PENDING_SURFACE    double  s       until the period asks for a surfacing (surface_period > 0), as BHV_PeriodicSurface
  DCF_DR_ERROR       double  m       the dead reckoning's estimated error (while submerged)
  DCF_COMPLETE       string          "true" once the last way-point is reached (and, with a depth, the vehicle
                                     is back at the surface)
  VIEW_POINT         string          the active way-point, for pMarineViewer
  VIEW_SEGLIST       string          the way-point list (label <name>_waypoints), and the route planned through the
                                     given obstacles to the active way-point (label <name>_route), for pMarineViewer
  DCF_TICK           string          every tick, before its commands: time=,mails=[,last=KEY@TIME][,resume_until=]
                                     (the tick's MOOS time, the inputs taken since the last tick; tick_marks = true)
  DCF_SUBSCRIBED     string          at each connection, right after subscribing: the variables, in that order
                                     (the MOOSDB answers each with its current value; tick_marks = true)
  PGUIDEDCF_STATUS, APPCAST"#;

/// Settings of the app itself (not of the guidance law).
#[derive(Debug, Clone)]
pub struct GuideConfig {
    pub params: GuidanceParams,
    pub profile: Profile,
    pub waypoints: Waypoints,
    pub active_at_start: bool,
    pub resume: bool,
    pub vehicle_name: Option<String>,
    pub stale_nav_timeout: f64,
    pub contact_timeout: f64,
    pub node_report_timeout: f64,
    /// Seconds without a NODE_REPORT from any other vehicle after which the vehicle stops (0:
    /// off). In a fleet every vehicle runs the same rule, which bounds how far one that has
    /// gone silent can have moved (docs/fleet.md, "When reports stop").
    pub comms_timeout: f64,
    /// How fast another vehicle can move \[m/s\]: a report of age `a` is a circle of
    /// `agent_radius + peer_max_speed * a`.
    pub peer_max_speed: f64,
    /// How far ahead \[s\] another vehicle's region covers where it goes relative to this one:
    /// its reported velocity (`SPD` along `HDG`) less this vehicle's, times this (docs/fleet.md,
    /// "A vehicle moves").
    pub peer_lead_time: f64,
    /// Post a `DCF_TICK` marker every tick (what the tick used), for an exact replay.
    pub tick_marks: bool,
    /// Gain \[1/s\] of the heading loop that follows DESIRED_HEADING: with `k > 0`,
    /// DESIRED_HEADING is the feed-forward heading `φ + ω_c/k` (dcf::command::feedforward_heading),
    /// with 0 the commanded heading φ_c itself.
    pub heading_loop_gain: f64,
    /// Plan the way to each way-point through the GIVEN_OBSTACLEs (dcf::Guidance::set_map).
    pub plan_route: bool,
    /// The `given_obstacle` lines: label (`given_K` for the K-th line without one), obstacle
    /// and its top depth.
    pub given: Vec<(String, dcf::Obstacle, Option<f64>)>,
    /// Only obstacles reaching the vehicle's depth band count (false: every rock full height).
    pub depth_band: bool,
    /// \[m\]: the band's margin either way.
    pub depth_margin: f64,
    /// The depth command's limits and smoothing.
    pub depth_limits: DepthLimits,
    /// \[m\]: shallower than this the vehicle is at the surface (DCF_COMPLETE after a dive).
    pub surface_depth: f64,
    /// \[s\]: a SONAR_CONTACT with a top is held at least this long after it came.
    pub column_contact_hold: f64,
    /// The R³ law's vertical channel (`r3 = true`); None: the leg's depth as it is.
    pub r3: Option<dcf::r3::R3Params>,
    /// \[m/s\]: the speed while surfacing after the last way-point (0: stopped).
    pub ascent_speed: f64,
    pub survey: SurveyConfig,
}

/// How a survey is flown: its lanes, its phases, its surfacings (docs/survey.md).
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyConfig {
    /// Legs after the first flown as lines.
    pub lane: Option<dcf::LaneFollowing>,
    /// The pattern is flown `repeat + 1` times.
    pub repeat: usize,
    /// Where the return goes (None: no return; the vehicle surfaces and holds where it is),
    /// and at what depth (None: at the surface when the survey dives, else the front seat's).
    pub return_point: Option<ReturnPoint>,
    pub return_goal: Option<dcf::DepthGoal>,
    pub time_limit: f64,
    pub surface_period: f64,
    pub max_time_at_surface: f64,
    pub max_dr_error: f64,
    pub dr: DrModel,
    pub dive_tolerance: f64,
    /// After a surfacing, back to where it left the lane.
    pub resume_lane: bool,
    /// BHV_StationKeep's inner and outer radius and outer speed (inner 0: stop).
    pub hold_radius: f64,
    pub hold_outer_radius: f64,
    pub hold_speed: f64,
}

impl SurveyConfig {
    /// The phase machine's settings for a list that dives or not.
    pub fn phases(&self, dives: bool, surface_depth: f64) -> PhaseConfig {
        PhaseConfig {
            dives,
            has_return: self.return_point.is_some(),
            return_at_surface: matches!(self.return_goal, None | Some(dcf::DepthGoal::Depth(0.0))),
            time_limit: self.time_limit,
            surface_period: self.surface_period,
            max_time_at_surface: self.max_time_at_surface,
            max_dr_error: self.max_dr_error,
            dr: self.dr,
            surface_depth,
        }
    }
}

/// Where a return goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReturnPoint {
    At(dcf::Vec2),
    /// Where the vehicle was when the mission began (BHV_Waypoint's `point = start`).
    Start,
}

/// `w` flown `repeat + 1` times (the closing leg from its last way-point to its first between
/// passes), at most `max` way-points.
pub fn repeated(w: &Waypoints, repeat: usize, max: usize) -> Result<Waypoints, String> {
    let n = w.len().saturating_mul(repeat.saturating_add(1));
    if n > max {
        return Err(format!(
            "{} way-points flown {} times is more than {max}",
            w.len(),
            repeat + 1
        ));
    }
    let mut out = Waypoints::default();
    for _ in 0..=repeat {
        out.points.extend_from_slice(&w.points);
        out.goals.extend_from_slice(&w.goals);
    }
    Ok(out)
}

fn survey_of(block: &Block) -> Result<SurveyConfig, MissionError> {
    let lead = nonneg(block, "lead", 0.0)?;
    let damper = nonneg(block, "lead_damper", 0.0)?;
    let repeat = block.app_number(
        "pGuideDCF",
        "repeat",
        0.0,
        |v| v >= 0.0 && v.fract() == 0.0 && v <= 10_000.0,
        "a whole number >= 0 (the pattern is flown repeat + 1 times)",
    )? as usize;
    let (return_point, return_goal) = match block.get("return_point") {
        None => (None, None),
        Some(e) if e.value.trim().eq_ignore_ascii_case("none") => (None, None),
        Some(e) if e.value.trim().eq_ignore_ascii_case("start") => (Some(ReturnPoint::Start), None),
        Some(e) => {
            let w = parse_waypoints(&e.value)
                .map_err(|why| e.bad_value("x,y [, depth=D | altitude=A]", &why))?;
            if w.len() != 1 {
                return Err(e.bad_value(
                    "one point: x,y [, depth=D | altitude=A]",
                    &format!("{} points given", w.len()),
                ));
            }
            (Some(ReturnPoint::At(w.points[0])), w.goals[0])
        }
    };
    let dr = DrModel {
        drift_rate: nonneg(block, "dr_drift_rate", 0.05)?,
        distance_fraction: nonneg(block, "dr_distance_fraction", 0.01)?,
        fix_error: nonneg(block, "dr_fix_error", 0.0)?,
    };
    let hold_radius = nonneg(block, "hold_radius", 0.0)?;
    let hold_outer_radius = positive(block, "hold_outer_radius", 15.0)?;
    if hold_radius > 0.0
        && hold_outer_radius <= hold_radius
        && let Some(e) = block.get("hold_outer_radius").or(block.get("hold_radius"))
    {
        return Err(e.bad_value(
            "hold_outer_radius greater than hold_radius",
            "the speed grows from 0 at hold_radius to hold_speed at hold_outer_radius",
        ));
    }
    Ok(SurveyConfig {
        lane: (lead > 0.0).then_some(dcf::LaneFollowing { lead, damper }),
        repeat,
        return_point,
        return_goal,
        time_limit: nonneg(block, "time_limit", 0.0)?,
        surface_period: nonneg(block, "surface_period", 0.0)?,
        max_time_at_surface: nonneg(block, "max_time_at_surface", 300.0)?,
        max_dr_error: nonneg(block, "max_dr_error", 0.0)?,
        dr,
        dive_tolerance: positive(block, "dive_tolerance", 1.0)?,
        resume_lane: block.get_bool("resume_lane")?.unwrap_or(true),
        hold_radius,
        hold_outer_radius,
        hold_speed: positive(block, "hold_speed", 1.2)?,
    })
}

fn positive(block: &Block, key: &str, default: f64) -> Result<f64, MissionError> {
    block.app_number("pGuideDCF", key, default, |v| v > 0.0, "a positive number")
}

fn nonneg(block: &Block, key: &str, default: f64) -> Result<f64, MissionError> {
    block.app_number("pGuideDCF", key, default, |v| v >= 0.0, "a number >= 0")
}

fn choice<T: Copy>(
    block: &Block,
    key: &str,
    default: T,
    options: &[(&str, T)],
) -> Result<T, MissionError> {
    match block.get(key) {
        None => Ok(default),
        Some(e) => options
            .iter()
            .find(|(n, _)| e.value.eq_ignore_ascii_case(n))
            .map(|(_, v)| *v)
            .ok_or_else(|| {
                let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
                e.bad_value(
                    &format!("one of {}", names.join(", ")),
                    &format!("write {key} = {}", names[0]),
                )
            }),
    }
}

impl GuideConfig {
    /// Reads the block. `app_tick` sets the sample time T = 1/AppTick.
    pub fn from_block(block: &Block, app_tick: f64) -> Result<GuideConfig, MissionError> {
        let profile = choice(
            block,
            "profile",
            Profile::Robust,
            &[("robust", Profile::Robust), ("paper", Profile::Paper)],
        )?;
        let mut p = GuidanceParams::for_profile(profile);
        p.dt = 1.0 / app_tick;
        p.a_s = block.app_number("pGuideDCF", "a_s", p.a_s, f64::is_finite, "a number")?;
        p.a_r = block.app_number("pGuideDCF", "a_r", p.a_r, f64::is_finite, "a number")?;
        p.a_minus = block.app_number(
            "pGuideDCF",
            "a_minus",
            p.a_minus,
            |v| v > 0.0,
            "a positive number",
        )?;
        p.r = positive(block, "r", p.r)?;
        p.d0 = block.app_number("pGuideDCF", "d0", p.d0, f64::is_finite, "a number")?;
        p.capture_radius = positive(block, "capture_radius", p.capture_radius)?;
        p.sensor_range = positive(block, "sensor_range", p.sensor_range)?;
        p.occlusion = choice(
            block,
            "occlusion",
            p.occlusion,
            &[
                ("cover", Occlusion::Cover),
                ("wider", Occlusion::Wider),
                ("none", Occlusion::None),
            ],
        )?;
        p.yaw_law = choice(
            block,
            "yaw_law",
            p.yaw_law,
            &[("hfb", YawLaw::Hfb), ("literal", YawLaw::Literal)],
        )?;
        p.speed_cmd = choice(
            block,
            "speed_cmd",
            p.speed_cmd,
            &[("norm", SpeedCmd::Norm), ("proj", SpeedCmd::Proj)],
        )?;
        p.rotor_cutoff = block.get_bool("rotor_cutoff")?.unwrap_or(p.rotor_cutoff);
        p.anti_windup = block.get_bool("anti_windup")?.unwrap_or(p.anti_windup);
        p.turn_in_place = block.get_bool("turn_in_place")?.unwrap_or(p.turn_in_place);
        p.agent_radius = nonneg(block, "agent_radius", p.agent_radius)?;
        p.guard.d_floor = positive(block, "d_floor", p.guard.d_floor)?;
        p.guard.a_cap = positive(block, "a_cap", p.guard.a_cap)?;
        p.limits.v_max = positive(block, "max_speed", p.limits.v_max / KNOT)? * KNOT;
        p.limits.a_max = positive(block, "max_accel", p.limits.a_max / KNOT)? * KNOT;
        p.limits.w_max = deg_to_rad(positive(
            block,
            "max_yaw_rate",
            p.limits.w_max.to_degrees(),
        )?);
        p.limits.alpha_max = deg_to_rad(positive(
            block,
            "max_yaw_accel",
            p.limits.alpha_max.to_degrees(),
        )?);
        let rp = &mut p.robust;
        rp.margin = nonneg(block, "margin", rp.margin)?;
        rp.k_heading = positive(block, "k_heading", rp.k_heading)?;
        rp.yaw_brake_frac = positive(block, "yaw_brake_frac", rp.yaw_brake_frac)?;
        rp.speed_brake_frac = positive(block, "speed_brake_frac", rp.speed_brake_frac)?;
        rp.lag_time = nonneg(block, "lag_time", rp.lag_time)?;
        rp.turn_exponent = nonneg(block, "turn_exponent", rp.turn_exponent)?;
        rp.stall_time = positive(block, "stall_time", rp.stall_time)?;
        rp.progress_min = nonneg(block, "progress_min", rp.progress_min)?;
        rp.escape_time = positive(block, "escape_time", rp.escape_time)?;
        rp.field_margin = nonneg(block, "field_margin", rp.field_margin)?;
        rp.look_ahead = positive(block, "look_ahead", rp.look_ahead)?;
        rp.heading_step = deg_to_rad(positive(
            block,
            "heading_step",
            rp.heading_step.to_degrees(),
        )?);
        rp.repulsion_length = positive(block, "repulsion_length", rp.repulsion_length)?;
        rp.clearance_buffer = nonneg(block, "clearance_buffer", rp.clearance_buffer)?;
        rp.estimate_current = block
            .get_bool("estimate_current")?
            .unwrap_or(rp.estimate_current);
        rp.side_hysteresis = deg_to_rad(nonneg(
            block,
            "side_hysteresis",
            rp.side_hysteresis.to_degrees(),
        )?);
        rp.drift_time = nonneg(block, "drift_time", rp.drift_time)?;
        rp.nav_filter_gain = block.app_number(
            "pGuideDCF",
            "nav_filter_gain",
            rp.nav_filter_gain,
            |v| v > 0.0 && v <= 1.0,
            "a number in (0, 1] (1 takes every fix as it is)",
        )?;
        rp.heading_filter_gain = block.app_number(
            "pGuideDCF",
            "heading_filter_gain",
            rp.heading_filter_gain,
            |v| v > 0.0 && v <= 1.0,
            "a number in (0, 1] (1 takes every heading as it is)",
        )?;
        rp.margin_sigmas = nonneg(block, "margin_sigmas", rp.margin_sigmas)?;
        rp.steerage_speed = nonneg(block, "steerage_speed", rp.steerage_speed)?;
        if rp.steerage_speed > p.limits.v_max
            && let Some(e) = block.get("steerage_speed")
        {
            return Err(e.bad_value(
                &format!("at most max_speed ({:.2} m/s)", p.limits.v_max),
                "the least speed the vehicle still turns at, in m/s",
            ));
        }
        if let Err(e) = p.validate() {
            return Err(MissionError::BadValue {
                at: block.at.clone(),
                key: "guidance parameters".into(),
                value: String::new(),
                expected: "a valid parameter set".into(),
                hint: e.to_string(),
            });
        }
        let waypoints = match block.get("waypoints") {
            None => Waypoints::default(),
            Some(e) => parse_waypoints(&e.value)
                .map_err(|why| e.bad_value("pts={x,y:x,y:...}[, depth=D | altitude=A]", &why))?,
        };
        let survey = survey_of(block)?;
        if let Err(why) = repeated(&waypoints, survey.repeat, crate::guide::MAX_WAYPOINTS)
            && let Some(e) = block.get("repeat")
        {
            return Err(e.bad_value("fewer passes", &why));
        }
        let mut given = Vec::new();
        for (k, e) in block.all("given_obstacle").enumerate() {
            let c = dcf_moos::parse_contact(&e.value).map_err(|why| {
                e.bad_value(
                    "an obstacle: pts={x,y:x,y:...},label=NAME or x=,y=,radius=,label=NAME",
                    &why.to_string(),
                )
            })?;
            given.push((
                c.label.unwrap_or_else(|| format!("given_{k}")),
                c.obstacle,
                c.top_depth,
            ));
        }
        let r3 = if block.get_bool("r3")?.unwrap_or(false) {
            let d = dcf::r3::R3Params::default();
            let pitch = block.app_number(
                "pGuideDCF",
                "r3_max_pitch",
                d.max_pitch.to_degrees(),
                |v| v > 0.0 && v < 90.0,
                "a number of degrees in (0, 90)",
            )?;
            Some(dcf::r3::R3Params {
                max_rate: positive(block, "r3_max_rate", d.max_rate)?,
                max_pitch: pitch.to_radians(),
                surface_margin: nonneg(block, "r3_surface_margin", d.surface_margin)?,
                vertical_margin: nonneg(block, "r3_vertical_margin", d.vertical_margin)?,
                max_climb: positive(block, "r3_max_climb", d.max_climb)?,
                v_max: p.limits.v_max,
                lead_time: nonneg(block, "depth_lead_time", DepthLimits::default().lead_time)?,
                margin: p.robust.margin,
                look_ahead: p.sensor_range.max(d.look_ahead),
                ..d
            })
        } else {
            None
        };
        Ok(GuideConfig {
            params: p,
            profile,
            waypoints,
            active_at_start: block.get_bool("active_at_start")?.unwrap_or(false),
            resume: block.get_bool("resume")?.unwrap_or(true),
            vehicle_name: block.get_str("vehicle_name").map(str::to_string),
            stale_nav_timeout: positive(block, "stale_nav_timeout", 2.0)?,
            contact_timeout: positive(block, "contact_timeout", 5.0)?,
            node_report_timeout: positive(block, "node_report_timeout", 5.0)?,
            comms_timeout: nonneg(block, "comms_timeout", 0.0)?,
            peer_max_speed: nonneg(block, "peer_max_speed", p.limits.v_max / KNOT)? * KNOT,
            peer_lead_time: nonneg(block, "peer_lead_time", 1.0)?,
            tick_marks: block.get_bool("tick_marks")?.unwrap_or(true),
            heading_loop_gain: nonneg(block, "heading_loop_gain", 1.0)?,
            plan_route: block.get_bool("plan_route")?.unwrap_or(true),
            given,
            depth_band: block.get_bool("depth_band")?.unwrap_or(true),
            depth_margin: nonneg(block, "depth_margin", 1.0)?,
            depth_limits: {
                let d = DepthLimits::default();
                DepthLimits {
                    max_depth: positive(block, "max_depth", d.max_depth)?,
                    min_altitude: nonneg(block, "min_altitude", d.min_altitude)?,
                    seabed_filter: positive(block, "seabed_filter", d.seabed_filter)?,
                    rate_limit: positive(block, "depth_rate_limit", d.rate_limit)?,
                    lead_time: nonneg(block, "depth_lead_time", d.lead_time)?,
                }
            },
            surface_depth: positive(block, "surface_depth", 0.5)?,
            column_contact_hold: nonneg(block, "column_contact_hold", 5.0)?,
            r3,
            ascent_speed: nonneg(block, "ascent_speed", 1.0)?,
            survey,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcf::Vec2;
    use moos_lite::mission::Mission;

    fn cfg(body: &str) -> Result<GuideConfig, MissionError> {
        let m = Mission::parse(
            &format!("ProcessConfig = pGuideDCF\n{{\n{body}\n}}\n"),
            "g.moos",
        )
        .unwrap();
        GuideConfig::from_block(m.block("pGuideDCF").unwrap(), 10.0)
    }

    #[test]
    fn defaults_and_profile() {
        let c = cfg("waypoints = pts={10,0:20,5}").unwrap();
        assert_eq!(c.profile, Profile::Robust);
        assert_eq!(c.params.dt, 0.1);
        assert_eq!(
            c.waypoints.points,
            vec![Vec2::new(10.0, 0.0), Vec2::new(20.0, 5.0)]
        );
        assert!(!c.waypoints.has_depth());
        let c = cfg("profile = paper\na_s = 5\nyaw_law = literal\nmax_speed = 2").unwrap();
        assert_eq!(c.params.law, dcf::Law::Paper);
        assert_eq!(c.params.a_s, 5.0);
        assert_eq!(c.params.yaw_law, YawLaw::Literal);
        assert!((c.params.limits.v_max - 2.0 * KNOT).abs() < 1e-12);
        assert!(c.waypoints.is_empty());
        assert!(c.tick_marks);
        assert!(!cfg("tick_marks = false").unwrap().tick_marks);
        assert!(c.plan_route);
        assert!(!cfg("plan_route = false").unwrap().plan_route);
        let g =
            cfg("given_obstacle = x=5,y=1,radius=2,label=a\ngiven_obstacle = pts={0,0:1,0:1,1}")
                .unwrap()
                .given;
        assert_eq!(g.len(), 2);
        assert_eq!((g[0].0.as_str(), g[1].0.as_str()), ("a", "given_1"));
    }

    #[test]
    fn errors_name_line_and_key() {
        for (body, key) in [
            ("waypoints = pts={1,x}", "waypoints"),
            ("profile = fast", "profile"),
            ("r = 0", "r"),
            ("occlusion = fog", "occlusion"),
            ("stale_nav_timeout = -1", "stale_nav_timeout"),
            ("rotor_cutoff = sometimes", "rotor_cutoff"),
            ("a_s = nan", "a_s"),
            ("given_obstacle = pts={0,0:1,1}", "given_obstacle"),
        ] {
            let s = cfg(body).unwrap_err().to_string();
            assert!(s.contains("g.moos:3") && s.contains(key), "{body}: {s}");
        }
    }
}
