//! The app's logic without the bus: mail in, commands out, one tick at a time.

use std::collections::BTreeMap;

use dcf::column::reaches;
use dcf::frames::{heading_vector, wrap};
use dcf::{
    Command, DepthBand, DepthCommander, DepthGoal, Guidance, MeasuredState, Obstacle, Sensor, Vec2,
};
use dcf_moos::nav::{
    compass_deg_to_paper, compass_deg_to_paper_near, compass_rate_deg_s_to_paper,
    paper_rate_to_compass_deg_s, paper_to_compass_deg,
};
use dcf_moos::parse_contact;
use moos_lite::app::AppContext;
use moos_lite::ivp::{KvError, NodeReport, XYPoint, XYSegList};
use moos_lite::wire::{DataType, Message};

use crate::config::{GuideConfig, Waypoints, parse_waypoints, repeated};
use crate::phases::{Phase, PhaseChange, PhaseConfig, PhaseInput, Phases};

/// Positions beyond this many metres from the origin are absurd input.
const MAX_ABS_POSITION: f64 = dcf_moos::contact::MAX_EXTENT;
const MAX_ABS_SPEED: f64 = 50.0;
const MAX_ABS_YAW_RATE_DEG: f64 = 720.0;
/// Depths and altitudes beyond this are absurd input \[m\]: deeper than any sea.
const MAX_ABS_DEPTH: f64 = 11_000.0;
/// What pGuideDCF subscribes to at every connection (DCF_WPT_INDEX only while resuming).
pub const SUBSCRIPTIONS: &[&str] = &[
    "NAV_X",
    "NAV_Y",
    "NAV_HEADING",
    "NAV_SPEED",
    "NAV_YAW_RATE",
    "NAV_DEPTH",
    "NAV_ALTITUDE",
    "SONAR_CONTACT",
    "GIVEN_OBSTACLE",
    "NODE_REPORT",
    "DCF_WAYPOINTS",
    "DEPLOY",
    "DCF_ACTIVE",
    "RETURN",
    "MOOS_MANUAL_OVERRIDE",
    "GPS_UPDATE_RECEIVED",
    "ENVELOPE_STATE",
];
const NO_COMMS_WARNING: &str = "no other vehicle heard: commanding speed 0";
/// How long to wait at start for the bus's DCF_WPT_INDEX before starting from 0.
const RESUME_WAIT: f64 = 1.0;
/// The variable of the tick marker (`tick_marks = true`), posted before the tick's commands.
pub const TICK_VAR: &str = "DCF_TICK";
/// Posted (`tick_marks = true`) right after the subscriptions of a connection, naming them in
/// the order made: the MOOSDB answers each with the variable's current value, so a log shows
/// where those first mails came from.
pub const SUBSCRIBED_VAR: &str = "DCF_SUBSCRIBED";
/// A heading beyond this many degrees is absurd (it is wrapped to [0, 360) otherwise).
const MAX_ABS_HEADING_DEG: f64 = 36_000.0;
/// Way-points in one list at most.
pub const MAX_WAYPOINTS: usize = 10_000;
/// Obstacles held at most (sonar contacts, given obstacles and other vehicles each): a flood
/// of distinct labels must not grow memory or the guidance step without bound.
pub const MAX_OBSTACLES: usize = 1_000;

/// Changes to the given obstacles reach the route planner at most this often \[s of MOOS time\].
pub const MAP_PERIOD: f64 = 1.0;

/// Most steps another vehicle's region is swept in ([`GuideCore::peer_sweep`]): at most this
/// + 1 circles for each.
pub const MAX_SWEEP: usize = 16;

/// The step \[m\] of that sweep when `agent_radius` is below twice this.
const MIN_SWEEP_STEP: f64 = 0.25;

/// Another vehicle as its last `NODE_REPORT` gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peer {
    /// Reported position \[m\].
    pub position: Vec2,
    /// Reported velocity (SPD along HDG, SPD at most `peer_max_speed`), paper frame \[m/s\].
    pub velocity: Vec2,
    /// MOOS time the report arrived.
    pub heard: f64,
}

/// What one tick used, as `DCF_TICK` says it: the tick's MOOS time (the `now` the core saw,
/// also the time of every sample taken in that tick), how many inputs (mail of
/// [`SUBSCRIPTIONS`]) were handed to the core since the previous tick, the last of them (key
/// and MOOS time), and, while the start waits for the bus's DCF_WPT_INDEX, until when.
/// Times are written with Rust's shortest round-trip text, so they read back bit for bit:
/// `time=1765630000.125,mails=3,last=NAV_HEADING@1765630000.0912,resume_until=1765630000.9`.
#[derive(Debug, Clone, PartialEq)]
pub struct TickMark {
    pub time: f64,
    pub mails: u64,
    pub last: Option<(String, f64)>,
    pub resume_until: Option<f64>,
}

impl std::fmt::Display for TickMark {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "time={},mails={}", self.time, self.mails)?;
        if let Some((k, t)) = &self.last {
            write!(f, ",last={k}@{t}")?;
        }
        if let Some(d) = self.resume_until {
            write!(f, ",resume_until={d}")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for TickMark {
    type Err = String;

    /// Reads what [`Display`](std::fmt::Display) writes; unknown fields are refused (a
    /// marker of another format must not be half understood).
    fn from_str(s: &str) -> Result<TickMark, String> {
        let num = |k: &str, v: &str| {
            v.parse::<f64>()
                .map_err(|_| format!("`{k}={v}` is not a number"))
        };
        let (mut time, mut mails) = (None, None);
        let mut mark = TickMark {
            time: 0.0,
            mails: 0,
            last: None,
            resume_until: None,
        };
        for field in s.split(',') {
            let (k, v) = field
                .split_once('=')
                .ok_or_else(|| format!("`{field}` is not key=value"))?;
            match k {
                "time" => time = Some(num(k, v)?),
                "mails" => {
                    mails = Some(
                        v.parse::<u64>()
                            .map_err(|_| format!("`mails={v}` is not a count"))?,
                    )
                }
                "last" => {
                    let (key, t) = v
                        .rsplit_once('@')
                        .ok_or_else(|| format!("`last={v}` is not KEY@TIME"))?;
                    mark.last = Some((key.to_string(), num(k, t)?));
                }
                "resume_until" => mark.resume_until = Some(num(k, v)?),
                _ => return Err(format!("unknown field `{k}`")),
            }
        }
        mark.time = time.ok_or("no `time=`")?;
        mark.mails = mails.ok_or("no `mails=`")?;
        if (mark.mails == 0) != mark.last.is_none() {
            return Err("`last=` must come with mails > 0, and only then".into());
        }
        Ok(mark)
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    value: f64,
    time: f64,
}

#[derive(Debug, Default)]
struct Nav {
    x: Option<Sample>,
    y: Option<Sample>,
    heading_deg: Option<Sample>,
    speed: Option<Sample>,
    yaw_rate_deg: Option<Sample>,
    depth: Option<Sample>,
    altitude: Option<Sample>,
}

/// What the guidance is doing, for DCF_STATUS and the AppCast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GuideState {
    Idle,
    WaitingResume,
    NoWaypoints,
    NoNav,
    StaleNav,
    /// `comms_timeout` set and no other vehicle heard for that long (or yet): speed 0.
    NoComms,
    Running,
    /// The last way-point reached: speed 0 and depth 0 until the vehicle is at the surface.
    Surfacing,
    Complete,
    /// MOOS_MANUAL_OVERRIDE=true: nothing commanded.
    Manual,
    /// The safety envelope breached: nothing commanded.
    Halted,
}

impl GuideState {
    pub fn as_str(self) -> &'static str {
        match self {
            GuideState::Idle => "idle",
            GuideState::WaitingResume => "resuming",
            GuideState::NoWaypoints => "no_waypoints",
            GuideState::NoNav => "no_nav",
            GuideState::StaleNav => "stale_nav",
            GuideState::NoComms => "no_comms",
            GuideState::Running => "running",
            GuideState::Surfacing => "surfacing",
            GuideState::Complete => "complete",
            GuideState::Manual => "manual",
            GuideState::Halted => "halted",
        }
    }
}

/// Which list the guidance flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leg {
    /// The way-point list (the pattern, `repeat + 1` times).
    Survey,
    /// To the return point.
    Return,
    /// Keeping station at the end.
    Hold,
}

/// pGuideDCF's state between ticks.
pub struct GuideCore {
    cfg: GuideConfig,
    own_name: String,
    /// The pattern as written (VIEW_SEGLIST); `waypoints` is it flown `repeat + 1` times.
    pattern: Vec<Vec2>,
    waypoints: Waypoints,
    phases: Phases,
    phase_cfg: PhaseConfig,
    leg: Leg,
    /// The survey's active way-point when the return (or the hold) took over.
    survey_index: usize,
    /// Where station is kept at the end.
    station: Option<Vec2>,
    /// Where the return goes: the return point, or (`return_point = start`) where the mission
    /// began.
    home: Option<Vec2>,
    return_requested: bool,
    manual: bool,
    /// The envelope's breach (ENVELOPE_STATE), if any.
    envelope: Option<String>,
    /// GPS_UPDATE_RECEIVED's last value, and whether it changed since the last tick.
    gps_last: Option<String>,
    gps_mark: bool,
    /// The time and position of the last tick's phase step (the DR estimate's distance).
    phase_tick_at: Option<(f64, Option<Vec2>)>,
    /// The last cross-track error posted \[m\].
    cross_track: Option<f64>,
    /// Where a surfacing for a fix left the survey: the active way-point then, and the
    /// position (`resume_lane`).
    left_lane: Option<(usize, Vec2)>,
    /// The point the survey's guidance goes back to first, after a surfacing (before the
    /// list's way-points from `offset`).
    resume_from: Option<Vec2>,
    /// The last change of phase, and when.
    last_change: Option<(PhaseChange, f64)>,
    /// PENDING_SURFACE's last value.
    pending_posted: Option<i64>,

    /// Index in `waypoints` of the guidance's first way-point (after a resume).
    offset: usize,
    guidance: Option<Guidance>,
    active: bool,
    state: GuideState,
    nav: Nav,
    phi: Option<f64>,
    prev_tick: Option<(f64, f64, f64)>, // (time, phi, speed)
    /// When the guidance last stepped (MOOS time): the law is told the time between its
    /// samples, which ticks keep only on average.
    last_step: Option<f64>,
    accel: f64,
    /// Sonar contacts: the obstacle, its top depth, when it expires.
    contacts: BTreeMap<String, (Obstacle, Option<f64>, f64)>,
    /// Given obstacles: the obstacle and its top depth.
    given: BTreeMap<String, (Obstacle, Option<f64>)>,
    /// The map the route is planned through: every given obstacle (GIVEN_OBSTACLE without
    /// `expires=`, or a `given_obstacle` line), kept when a contact of the same label replaces it
    /// among the obstacles sensed, until a GIVEN_OBSTACLE of that label replaces it.
    map: BTreeMap<String, (Obstacle, Option<f64>)>,
    /// The depth band the route's map was last filtered for.
    map_band: Option<DepthBand>,
    /// The depth command (a list with a depth).
    depth: DepthCommander,
    /// The last DESIRED_DEPTH posted.
    depth_cmd: Option<f64>,
    /// The R³ law's vertical channel (`r3 = true`).
    vertical: dcf::r3::VerticalChannel,
    /// The leg's depth the R³ law counts a climb from (this tick's depth command).
    r3_leg: f64,
    /// The map changed since the guidance's map was set.
    map_dirty: bool,
    /// When the guidance's map was last set (MOOS time).
    map_set_at: f64,
    /// The route last posted as VIEW_SEGLIST.
    published_route: Vec<Vec2>,
    /// Other vehicles: what the last report said and when it arrived.
    others: BTreeMap<String, Peer>,
    /// When the last NODE_REPORT of another vehicle arrived.
    heard_at: Option<f64>,
    /// This vehicle's velocity at the last guidance sample \[m/s\] (paper frame): the other
    /// vehicles' regions are swept relative to it.
    own_velocity: Vec2,
    /// The other vehicles as the regions they can be in (built each tick).
    regions: Vec<Obstacle>,
    anon: u64,
    sensor: Sensor,
    scratch: Vec<Obstacle>,
    sensed: Vec<usize>,
    resume_deadline: Option<f64>,
    last_cmd: Option<Command>,
    published_wpt: Option<usize>,
    seglist_dirty: bool,
    last_status: f64,
    stop_published: bool,
    /// Inputs handed to the core since the last tick, and the last of them (for DCF_TICK).
    mails: u64,
    last_mail: Option<(&'static str, f64)>,
}

fn stop_heading(nav: &Nav) -> f64 {
    nav.heading_deg.map(|s| s.value).unwrap_or(0.0)
}

impl GuideCore {
    pub fn new(cfg: GuideConfig, own_name: String, now: f64) -> GuideCore {
        let resume_deadline = cfg.resume.then_some(now + RESUME_WAIT);
        let given: BTreeMap<String, (Obstacle, Option<f64>)> = cfg
            .given
            .iter()
            .map(|(l, o, t)| (l.clone(), (o.clone(), *t)))
            .collect();
        let map = given.clone();
        let depth_limits = cfg.depth_limits;
        let waypoints = repeated(&cfg.waypoints, cfg.survey.repeat, MAX_WAYPOINTS)
            .unwrap_or_else(|_| cfg.waypoints.clone());
        let phase_cfg = Self::phase_config(&cfg, &waypoints);
        GuideCore {
            pattern: cfg.waypoints.points.clone(),
            waypoints,
            phases: Phases::new(),
            phase_cfg,
            leg: Leg::Survey,
            survey_index: 0,
            station: None,
            home: match cfg.survey.return_point {
                Some(crate::config::ReturnPoint::At(p)) => Some(p),
                _ => None,
            },
            return_requested: false,
            manual: false,
            envelope: None,
            gps_last: None,
            gps_mark: false,
            phase_tick_at: None,
            cross_track: None,
            left_lane: None,
            resume_from: None,
            last_change: None,
            pending_posted: None,
            active: cfg.active_at_start,
            sensor: Sensor::new(cfg.params.sensor_range, cfg.params.occlusion),
            cfg,
            own_name,
            offset: 0,
            guidance: None,
            state: GuideState::Idle,
            nav: Nav::default(),
            phi: None,
            prev_tick: None,
            last_step: None,
            accel: 0.0,
            contacts: BTreeMap::new(),
            given,
            map,
            map_band: None,
            depth: DepthCommander::new(depth_limits),
            depth_cmd: None,
            vertical: dcf::r3::VerticalChannel::new(),
            r3_leg: f64::NAN,
            map_dirty: false,
            map_set_at: f64::NEG_INFINITY,
            published_route: Vec::new(),
            others: BTreeMap::new(),
            heard_at: None,
            own_velocity: Vec2::zeros(),
            regions: Vec::new(),
            anon: 0,
            scratch: Vec::new(),
            sensed: Vec::new(),
            resume_deadline,
            last_cmd: None,
            published_wpt: None,
            seglist_dirty: true,
            last_status: f64::NEG_INFINITY,
            stop_published: false,
            mails: 0,
            last_mail: None,
        }
    }

    /// Until when the start waits for the bus's DCF_WPT_INDEX (`None`: not, or no more).
    pub fn resume_deadline(&self) -> Option<f64> {
        self.resume_deadline
    }

    /// Sets that wait's end: a replay starts the core where the recorded app's wait ended.
    pub fn set_resume_deadline(&mut self, deadline: Option<f64>) {
        self.resume_deadline = deadline;
    }

    pub fn state(&self) -> GuideState {
        self.state
    }

    pub fn waypoints(&self) -> &[Vec2] {
        &self.waypoints.points
    }

    /// The leg's depth goal (of the active way-point; the last one's once done), if the list
    /// has a depth.
    pub fn depth_goal(&self) -> Option<DepthGoal> {
        match self.leg {
            Leg::Survey => {
                let i = self
                    .active_index()
                    .min(self.waypoints.len().saturating_sub(1));
                self.waypoints.goals.get(i).copied().flatten()
            }
            Leg::Return => self.return_goal(),
            Leg::Hold => self.phase_cfg.dives.then_some(DepthGoal::SURFACE),
        }
    }

    /// The return leg's depth: the return point's own, or at the surface when the survey dives.
    fn return_goal(&self) -> Option<DepthGoal> {
        match self.cfg.survey.return_goal {
            Some(g) => Some(g),
            None => self.phase_cfg.dives.then_some(DepthGoal::SURFACE),
        }
    }

    /// The phases' settings for `cfg` flying `waypoints`.
    fn phase_config(cfg: &GuideConfig, waypoints: &Waypoints) -> PhaseConfig {
        let dives = waypoints.has_depth() || cfg.survey.return_goal.is_some();
        cfg.survey.phases(dives, cfg.surface_depth)
    }

    /// The mission's phase.
    pub fn phase(&self) -> Phase {
        self.phases.phase()
    }

    /// The phases (the dead reckoning's estimate, the fixes).
    pub fn phases(&self) -> (&Phases, &PhaseConfig) {
        (&self.phases, &self.phase_cfg)
    }

    /// The last change of phase, and its MOOS time.
    pub fn last_phase_change(&self) -> Option<(PhaseChange, f64)> {
        self.last_change
    }

    /// Which list the guidance flies.
    pub fn leg(&self) -> Leg {
        self.leg
    }

    /// The last cross-track error on a leg flown as a line \[m\] (+ right of the leg).
    pub fn cross_track(&self) -> Option<f64> {
        self.cross_track
    }

    /// The points the guidance flies on its leg.
    fn leg_points(&self) -> Vec<Vec2> {
        match self.leg {
            Leg::Survey => self
                .resume_from
                .into_iter()
                .chain(
                    self.waypoints.points[self.offset.min(self.waypoints.len())..]
                        .iter()
                        .copied(),
                )
                .collect(),
            Leg::Return => self.home.into_iter().collect(),
            Leg::Hold => self.station.into_iter().collect(),
        }
    }

    /// The configuration it runs with.
    pub fn config(&self) -> &GuideConfig {
        &self.cfg
    }

    /// The clamps of the R³ law's vertical channel (all 0 without `r3`).
    pub fn r3_clamps(&self) -> dcf::r3::R3Clamps {
        self.vertical.clamps
    }

    /// Whether the rock `o` with its `top` is passed over from `x` at `depth`: below `band`,
    /// or with the R³ law over it too (dcf::r3::passes_over, toward the active way-point).
    /// The horizontal field keeps the others.
    fn passed_over(
        &self,
        o: &Obstacle,
        top: Option<f64>,
        band: DepthBand,
        x: Vec2,
        depth: f64,
    ) -> bool {
        match (
            self.cfg.r3.as_ref(),
            self.guidance.as_ref().and_then(Guidance::active_waypoint),
        ) {
            (Some(r3), Some(goal)) => dcf::r3::passes_over(
                r3,
                &self.cfg.depth_limits,
                o,
                top,
                band,
                x,
                goal,
                depth,
                self.r3_leg,
            ),
            _ => !reaches(top, band),
        }
    }

    /// The last DESIRED_DEPTH, the seabed under the vehicle as the depth command sees it, and
    /// the clamps of its limits.
    pub fn depth_command(&self) -> (Option<f64>, Option<f64>, dcf::depth_command::DepthClamps) {
        (self.depth_cmd, self.depth.seabed(), self.depth.clamps)
    }

    /// The navigated depth and altitude, as last heard.
    pub fn nav_depth(&self) -> (Option<f64>, Option<f64>) {
        (
            self.nav.depth.map(|s| s.value),
            self.nav.altitude.map(|s| s.value),
        )
    }

    /// Index of the active way-point in the full list (== len once complete).
    pub fn active_index(&self) -> usize {
        match (&self.guidance, self.leg) {
            (_, Leg::Return | Leg::Hold) => self.survey_index,
            (Some(g), Leg::Survey) => {
                let i = g.active_index().unwrap_or(g.waypoints().len());
                self.offset + i.saturating_sub(self.resume_from.is_some() as usize)
            }
            (None, Leg::Survey) => self.offset,
        }
    }

    pub fn last_command(&self) -> Option<&Command> {
        self.last_cmd.as_ref()
    }

    pub fn contact_count(&self) -> usize {
        self.contacts.len() + self.given.len()
    }

    /// The subscriptions, made at every connection.
    pub fn register(&mut self, ctx: &mut AppContext) {
        for v in SUBSCRIPTIONS {
            ctx.register(v, 0.0);
        }
        if self.resume_deadline.is_some() {
            ctx.register("DCF_WPT_INDEX", 0.0);
        }
        if self.cfg.tick_marks {
            let mut list = SUBSCRIPTIONS.join(",");
            if self.resume_deadline.is_some() {
                list.push_str(",DCF_WPT_INDEX");
            }
            ctx.notify(SUBSCRIBED_VAR, list);
        }
        self.seglist_dirty = true;
        self.published_wpt = None;
    }

    /// The warning names the variable and the rule, never the value, so a stream of
    /// different bad values is one counted warning.
    fn number(ctx: &mut AppContext, m: &Message, max_abs: f64) -> Option<f64> {
        let key = m.key_str();
        if m.data_type != DataType::DOUBLE {
            ctx.run_warning(format!("{key} is not a number: ignored"));
            return None;
        }
        if !m.dval.is_finite() || m.dval.abs() > max_abs {
            ctx.run_warning(format!("{key} rejected: not finite or beyond ±{max_abs}"));
            return None;
        }
        Some(m.dval)
    }

    fn boolean(ctx: &mut AppContext, m: &Message) -> Option<bool> {
        let r = if m.data_type == DataType::DOUBLE {
            if m.dval.is_finite() {
                Some(m.dval != 0.0)
            } else {
                None
            }
        } else {
            match m.sval_str().trim().to_ascii_lowercase().as_str() {
                "true" | "1" | "yes" | "on" => Some(true),
                "false" | "0" | "no" | "off" => Some(false),
                _ => None,
            }
        };
        if r.is_none() {
            ctx.run_warning(format!("{} is not true/false: ignored", m.key_str()));
        }
        r
    }

    /// Takes one message.
    pub fn handle_mail(&mut self, ctx: &mut AppContext, m: &Message) {
        if let Some(k) = SUBSCRIPTIONS
            .iter()
            .find(|k| m.key.as_ref() == k.as_bytes())
        {
            self.mails += 1;
            self.last_mail = Some((k, m.time));
        }
        // MOOS-IvP strings are text: bytes that are not UTF-8 are refused, not read lossily
        // (a lossy node report would still place a vehicle).
        if !m.is_double() && std::str::from_utf8(&m.sval).is_err() {
            ctx.run_warning(format!("{} is not UTF-8 text: ignored", m.key_str()));
            return;
        }
        let now = ctx.moos_time();
        let sample = |v| {
            Some(Sample {
                value: v,
                time: now,
            })
        };
        match m.key.as_ref() {
            b"NAV_X" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_POSITION) {
                    self.nav.x = sample(v)
                }
            }
            b"NAV_Y" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_POSITION) {
                    self.nav.y = sample(v)
                }
            }
            b"NAV_HEADING" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_HEADING_DEG) {
                    self.nav.heading_deg = sample(v.rem_euclid(360.0))
                }
            }
            b"NAV_SPEED" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_SPEED) {
                    self.nav.speed = sample(v)
                }
            }
            b"NAV_YAW_RATE" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_YAW_RATE_DEG) {
                    self.nav.yaw_rate_deg = sample(v)
                }
            }
            b"NAV_DEPTH" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_DEPTH) {
                    self.nav.depth = sample(v)
                }
            }
            b"NAV_ALTITUDE" => {
                if let Some(v) = Self::number(ctx, m, MAX_ABS_DEPTH) {
                    self.nav.altitude = sample(v)
                }
            }
            b"SONAR_CONTACT" | b"GIVEN_OBSTACLE" => {
                let given = m.key.as_ref() == b"GIVEN_OBSTACLE";
                if m.is_double() {
                    ctx.run_warning(format!(
                        "{} is a number, not a contact: ignored",
                        m.key_str()
                    ));
                    return;
                }
                // (parse_contact refuses coordinates beyond ±MAX_EXTENT, the NAV_* bound here too)
                match parse_contact(&m.sval_str()) {
                    Err(e @ KvError::OutOfRange { .. }) => {
                        ctx.run_warning(format!("{} rejected: {e}", m.key_str()))
                    }
                    Ok(c) => {
                        let label = c.label.unwrap_or_else(|| {
                            self.anon += 1;
                            format!("_anon{}", self.anon)
                        });
                        let full = |n: usize, has: bool| n >= MAX_OBSTACLES && !has;
                        if given && c.expires.is_none() {
                            // every given label is in the map too: its bound bounds both
                            if full(self.map.len(), self.map.contains_key(&label)) {
                                ctx.run_warning(format!(
                                    "more than {MAX_OBSTACLES} given obstacles: ignored"
                                ));
                                return;
                            }
                            let entry = (c.obstacle, c.top_depth);
                            if self.map.get(&label) != Some(&entry) {
                                self.map.insert(label.clone(), entry.clone());
                                self.map_dirty = true;
                            }
                            self.given.insert(label, entry);
                        } else {
                            if full(self.contacts.len(), self.contacts.contains_key(&label)) {
                                ctx.run_warning(format!(
                                    "more than {MAX_OBSTACLES} contacts: ignored"
                                ));
                                return;
                            }
                            let mut expires = c.expires.unwrap_or(now + self.cfg.contact_timeout);
                            if c.top_depth.is_some() {
                                // a rock below leaves the sonar's vertical beam as the vehicle
                                // closes on it: held until it is passed
                                expires = expires.max(now + self.cfg.column_contact_hold);
                            }
                            self.given.remove(&label);
                            self.contacts
                                .insert(label, (c.obstacle, c.top_depth, expires));
                        }
                    }
                    Err(e) => ctx.run_warning(format!("bad {}: {e}", m.key_str())),
                }
            }
            b"NODE_REPORT" => match NodeReport::parse(&m.sval_str()) {
                Ok(r) if r.name.eq_ignore_ascii_case(&self.own_name) => {}
                Ok(r)
                    if self.others.len() >= MAX_OBSTACLES && !self.others.contains_key(&r.name) =>
                {
                    ctx.run_warning(format!(
                        "more than {MAX_OBSTACLES} other vehicles: NODE_REPORT ignored"
                    ))
                }
                Ok(r) if r.x.abs() <= MAX_ABS_POSITION && r.y.abs() <= MAX_ABS_POSITION => {
                    // SPD and HDG are finite (NodeReport::parse); a speed beyond what a vehicle
                    // can do is taken as that
                    let speed = r.spd.clamp(0.0, self.cfg.peer_max_speed);
                    let course = heading_vector(compass_deg_to_paper(r.hdg));
                    let peer = Peer {
                        position: Vec2::new(r.x, r.y),
                        velocity: course * speed,
                        heard: now,
                    };
                    self.others.insert(r.name, peer);
                    self.heard_at = Some(now);
                }
                Ok(r) => ctx.run_warning(format!(
                    "NODE_REPORT of {} rejected: position out of range",
                    r.name
                )),
                Err(e) => ctx.run_warning(format!("bad NODE_REPORT: {e}")),
            },
            b"DCF_WAYPOINTS" if m.is_double() => {
                ctx.run_warning("DCF_WAYPOINTS is a number, not pts={x,y:...}: ignored")
            }
            b"DCF_WAYPOINTS" => match parse_waypoints(&m.sval_str()) {
                Ok(w) if w.len() > MAX_WAYPOINTS => ctx.run_warning(format!(
                    "DCF_WAYPOINTS rejected: more than {MAX_WAYPOINTS} way-points"
                )),
                Ok(w)
                    if w.points
                        .iter()
                        .any(|p| p.x.abs() > MAX_ABS_POSITION || p.y.abs() > MAX_ABS_POSITION) =>
                {
                    ctx.run_warning(format!(
                        "DCF_WAYPOINTS rejected: a way-point beyond ±{MAX_ABS_POSITION} m"
                    ))
                }
                Ok(w) => match repeated(&w, self.cfg.survey.repeat, MAX_WAYPOINTS) {
                    Err(why) => ctx.run_warning(format!("DCF_WAYPOINTS rejected: {why}")),
                    Ok(flown) => {
                        ctx.event(format!("new way-point list of {}", w.len()));
                        for note in &w.notes {
                            ctx.run_warning(format!("DCF_WAYPOINTS: {note}"));
                        }
                        self.pattern = w.points.clone();
                        self.waypoints = flown;
                        self.phase_cfg = Self::phase_config(&self.cfg, &self.waypoints);
                        self.offset = 0;
                        self.switch_leg(Leg::Survey);
                        self.left_lane = None;
                        self.seglist_dirty = true;
                        self.published_wpt = None;
                        self.map_band = None;
                        if matches!(self.state, GuideState::Complete | GuideState::Surfacing) {
                            self.state = GuideState::Idle;
                        }
                        self.phases.restart(now);
                    }
                },
                Err(e) => ctx.run_warning(format!("DCF_WAYPOINTS rejected: {e}")),
            },
            b"RETURN" => {
                if let Some(on) = Self::boolean(ctx, m) {
                    self.return_requested = on;
                }
            }
            b"MOOS_MANUAL_OVERRIDE" => {
                if let Some(on) = Self::boolean(ctx, m) {
                    self.manual = on;
                }
            }
            b"GPS_UPDATE_RECEIVED" => {
                // as BHV_PeriodicSurface's mark: any change of the value, the first one too
                let v = if m.is_double() {
                    format!("{}", m.dval)
                } else {
                    m.sval_str().into_owned()
                };
                if self.gps_last.as_deref() != Some(v.as_str()) {
                    self.gps_last = Some(v);
                    self.gps_mark = true;
                }
            }
            b"ENVELOPE_STATE" if !m.is_double() => {
                let v = m.sval_str();
                let v = v.trim();
                if v.eq_ignore_ascii_case("ok") {
                    self.envelope = None;
                } else if v.to_ascii_lowercase().starts_with("breach") {
                    self.envelope = Some(v.to_string());
                } else {
                    ctx.run_warning("ENVELOPE_STATE is neither ok nor breach,...: ignored");
                }
            }
            b"DEPLOY" | b"DCF_ACTIVE" => {
                if let Some(on) = Self::boolean(ctx, m) {
                    if on != self.active {
                        ctx.event(if on {
                            "guidance started"
                        } else {
                            "guidance stopped"
                        });
                    }
                    self.active = on;
                }
            }
            b"DCF_WPT_INDEX"
                // Only the value on the bus from before this process started: resume there.
                if self.resume_deadline.take().is_some() => {
                    ctx.unregister("DCF_WPT_INDEX");
                    let v = m.dval;
                    let valid = m.is_double()
                        && v.is_finite()
                        && v >= 0.0
                        && v.fract() == 0.0
                        && v < self.waypoints.len() as f64;
                    if valid {
                        let i = v as usize;
                        self.offset = i;
                        self.guidance = None;
                        ctx.event(format!("resumed at way-point {i} from the bus"));
                    } else {
                        ctx.run_warning(format!(
                            "DCF_WPT_INDEX on the bus is not a way-point index of this list (0..{}): starting from way-point 0",
                            self.waypoints.len()
                        ));
                    }
                }
            _ => {}
        }
    }

    fn publish_stop(&mut self, ctx: &mut AppContext, always: bool) {
        if always || !self.stop_published {
            ctx.notify("DESIRED_SPEED", 0.0);
            ctx.notify("DESIRED_YAWRATE", 0.0);
            ctx.notify("DESIRED_HEADING", stop_heading(&self.nav));
            if self.waypoints.has_depth() {
                // stopped, the vehicle floats up: the depth command says the same
                ctx.notify("DESIRED_DEPTH", 0.0);
                self.depth_cmd = Some(0.0);
            }
            self.vertical.reset();
            self.stop_published = true;
        }
    }

    /// The vertical channel of this tick: the leg's goal through the depth command, posted as
    /// DESIRED_DEPTH when the list has a depth; the depth the band is taken about.
    fn depth_step(&mut self, ctx: &mut AppContext, elapsed: f64) -> (f64, f64) {
        let now = ctx.moos_time();
        let fresh = |s: Option<Sample>| {
            s.filter(|s| now - s.time <= self.cfg.stale_nav_timeout)
                .map(|s| s.value)
        };
        let depth = fresh(self.nav.depth);
        let altitude = fresh(self.nav.altitude);
        let here = depth.unwrap_or(0.0);
        match self.depth_goal() {
            Some(goal) => {
                let mut cmd = self.depth.step(goal, depth, altitude, elapsed);
                let leg = cmd;
                if let (Some(r3), Some(d), Some(x), Some(y)) =
                    (self.cfg.r3, depth, self.nav.x, self.nav.y)
                {
                    // the R³ law: the leg's depth is the way-point's in R³; the set-point is
                    // the field's vertical channel, under a ceiling over every rock passed over
                    // (below the leg's band, or over it by dcf::r3::pass_of)
                    let x = Vec2::new(x.value, y.value);
                    self.r3_leg = dcf::r3::leg_depth(&r3, goal, cmd);
                    let band = DepthBand::for_vehicle(
                        d,
                        cmd,
                        self.cfg.depth_margin,
                        self.cfg.depth_limits.min_altitude,
                    );
                    let wp = self
                        .guidance
                        .as_ref()
                        .and_then(Guidance::active_waypoint)
                        .unwrap_or(x);
                    let rocks: Vec<dcf::r3::OverRock> = self
                        .given
                        .values()
                        .map(|(o, t)| (o, *t))
                        .chain(self.contacts.values().map(|(o, t, _)| (o, *t)))
                        .filter_map(|(o, t)| {
                            let top = t?;
                            self.passed_over(o, t, band, x, d)
                                .then(|| dcf::r3::OverRock::new(o, top, x, wp))
                        })
                        .collect();
                    cmd = self.vertical.step(
                        &r3,
                        &self.cfg.depth_limits,
                        depth,
                        altitude,
                        self.r3_leg,
                        rocks,
                        elapsed,
                    );
                }
                ctx.notify("DESIRED_DEPTH", cmd);
                self.depth_cmd = Some(cmd);
                // the band is taken about the leg's depth (with r3 too: the rocks it leaves
                // out are the ones the vertical channel passes over)
                (here, leg)
            }
            None => (here, here),
        }
    }

    fn set_state(&mut self, ctx: &mut AppContext, s: GuideState) {
        if s != self.state {
            match self.state {
                GuideState::StaleNav => {
                    ctx.retract_run_warning("stale navigation: commanding speed 0")
                }
                GuideState::NoNav => {
                    ctx.retract_run_warning("no navigation yet: commanding speed 0")
                }
                GuideState::NoComms => ctx.retract_run_warning(NO_COMMS_WARNING),
                _ => {}
            }
            self.state = s;
        }
    }

    fn measured(&mut self, now: f64) -> Option<MeasuredState> {
        let (x, y, h) = (self.nav.x?, self.nav.y?, self.nav.heading_deg?);
        let phi = match self.phi {
            Some(prev) => compass_deg_to_paper_near(h.value, prev),
            None => dcf_moos::nav::compass_deg_to_paper(h.value),
        };
        self.phi = Some(phi);
        let speed = self.nav.speed.map(|s| s.value).unwrap_or(0.0);
        let yaw_rate = match (self.nav.yaw_rate_deg, self.prev_tick) {
            (Some(r), _) => compass_rate_deg_s_to_paper(r.value),
            (None, Some((t0, phi0, _))) if now > t0 => wrap(phi - phi0) / (now - t0),
            _ => 0.0,
        };
        if let Some((t0, _, v0)) = self.prev_tick
            && now > t0
        {
            let a_max = 2.0 * self.cfg.params.limits.a_max;
            self.accel = ((speed - v0) / (now - t0)).clamp(-a_max, a_max);
        }
        self.prev_tick = Some((now, phi, speed));
        Some(MeasuredState {
            position: Vec2::new(x.value, y.value),
            heading: phi,
            speed,
            accel: self.accel,
            yaw_rate,
        })
    }

    fn nav_age(&self, now: f64) -> Option<f64> {
        let t = [self.nav.x?, self.nav.y?, self.nav.heading_deg?]
            .iter()
            .map(|s| s.time)
            .fold(f64::INFINITY, f64::min);
        Some(now - t)
    }

    fn publish_views(&mut self, ctx: &mut AppContext) {
        let route = self
            .guidance
            .as_ref()
            .and_then(|g| g.route())
            .unwrap_or(&[]);
        if route != self.published_route.as_slice() {
            self.published_route = route.to_vec();
            let seg = XYSegList {
                pts: route.iter().map(|w| (w.x, w.y)).collect(),
                label: Some(format!("{}_route", self.own_name)),
                extras: if route.is_empty() {
                    vec![("active".into(), "false".into())]
                } else {
                    vec![]
                },
            };
            ctx.notify("VIEW_SEGLIST", seg.spec());
        }
        if self.seglist_dirty && !self.pattern.is_empty() {
            // as BHV_Waypoint posts its list: `<vehicle>_<behaviour>`, the pattern once
            let seg = XYSegList {
                pts: self.pattern.iter().map(|w| (w.x, w.y)).collect(),
                label: Some(format!("{}_waypoints", self.own_name)),
                extras: vec![],
            };
            ctx.notify("VIEW_SEGLIST", seg.spec());
            self.seglist_dirty = false;
        }
        let i = self.active_index();
        if self.published_wpt != Some(i) {
            self.published_wpt = Some(i);
            ctx.notify("DCF_WPT_INDEX", i as f64);
            if self.cfg.survey.repeat > 0 && !self.pattern.is_empty() {
                ctx.notify("DCF_CYCLE_INDEX", (i / self.pattern.len()) as f64);
            }
            let point = match self.leg {
                Leg::Survey => self.waypoints.points.get(i).copied(),
                Leg::Return => self.home,
                Leg::Hold => self.station,
            };
            if let Some(w) = point.as_ref() {
                let p = XYPoint {
                    x: w.x,
                    y: w.y,
                    label: Some(format!("{}_wpt", self.own_name)),
                    extras: vec![],
                };
                ctx.notify("VIEW_POINT", p.spec());
            }
        }
    }

    fn publish_status(&mut self, ctx: &mut AppContext, dist: Option<f64>) {
        let now = ctx.moos_time();
        if now - self.last_status < 1.0 {
            return;
        }
        self.last_status = now;
        let cmd = self.last_cmd.as_ref();
        ctx.notify(
            "DCF_STATUS",
            format!(
                "state={},wpt={},of={},dist={},speed_cmd={},contacts={},escaping={},profile={},phase={}",
                self.state.as_str(),
                self.active_index(),
                self.waypoints.len(),
                dist.map(|d| format!("{d:.2}"))
                    .unwrap_or_else(|| "nan".into()),
                cmd.map(|c| format!("{:.2}", c.speed))
                    .unwrap_or_else(|| "0".into()),
                self.contact_count(),
                cmd.is_some_and(|c| c.escaping),
                match self.cfg.profile {
                    dcf::Profile::Paper => "paper",
                    dcf::Profile::Robust => "robust",
                },
                self.phases.phase().as_str()
            ),
        );
        if self.phases.submerged_for() > 0.0 {
            ctx.notify("DCF_DR_ERROR", self.phases.dr_error(&self.phase_cfg));
        }
    }

    /// How far (m) another vehicle can have gone `age` seconds after its last report:
    /// `peer_max_speed * age`, no further than the fleet rule allows. With the rule
    /// (`comms_timeout` > 0) a vehicle that hears no one stops: it goes on for at most
    /// `comms_timeout` after the last report it sent got through (both directions of a link
    /// fail together when a share app, a link or a vehicle dies), plus a second for the report
    /// period and the tick, then brakes (`v²/2a`). Without the rule there is no bound.
    fn peer_reach(&self, age: f64) -> f64 {
        let v = self.cfg.peer_max_speed;
        let reach = v * age.max(0.0);
        if self.cfg.comms_timeout > 0.0 {
            let a = self.cfg.params.limits.a_max;
            reach.min(v * (self.cfg.comms_timeout + 1.0) + v * v / (2.0 * a))
        } else {
            reach
        }
    }

    /// The radius of another vehicle's region, its report `age` seconds old.
    fn region_radius(&self, age: f64) -> f64 {
        self.cfg.params.agent_radius + self.peer_reach(age)
    }

    /// Other vehicles: (name, last position, age of the report, radius of its region).
    pub fn peer_regions(&self, now: f64) -> Vec<(String, Vec2, f64, f64)> {
        self.others
            .iter()
            .map(|(n, peer)| {
                let age = (now - peer.heard).max(0.0);
                (n.clone(), peer.position, age, self.region_radius(age))
            })
            .collect()
    }

    /// How far and which way another vehicle's region is swept ([`Self::peer_sweep`]) for this
    /// vehicle's velocity at the last guidance sample.
    pub fn peer_lead(&self, name: &str) -> Option<Vec2> {
        Some(self.lead_of(self.others.get(name)?, self.own_velocity))
    }

    /// Where another vehicle goes relative to one moving at `own` \[m/s\] over
    /// `peer_lead_time`: its reported velocity less `own`, times that.
    fn lead_of(&self, peer: &Peer, own: Vec2) -> Vec2 {
        (peer.velocity - own) * self.cfg.peer_lead_time
    }

    /// The centres of another vehicle's region for a vehicle moving at `own` \[m/s\]: its
    /// reported position, and the way it goes relative to this vehicle over `peer_lead_time`
    /// (its reported velocity less `own`: a vehicle closing in is met sooner, one that keeps
    /// pace is where it is), at most half `agent_radius` apart (so the circles' union is at
    /// least 0.97 of `agent_radius` wide between centres; at most [`MIN_SWEEP_STEP`] apart), and
    /// at most [`MAX_SWEEP`] + 1 of them. Each circle is an obstacle of its own, so the field
    /// weighs a vehicle closing in more than one standing still; one polygon for the whole
    /// sweep, weighed once, let two vehicles of the fleet come within 1.70 m (docs/fleet.md).
    pub fn peer_sweep(&self, peer: &Peer, own: Vec2) -> impl Iterator<Item = Vec2> + use<> {
        let lead = self.lead_of(peer, own);
        let step = (0.5 * self.cfg.params.agent_radius).max(MIN_SWEEP_STEP);
        let n = ((lead.norm() / step).ceil() as usize).min(MAX_SWEEP);
        let p = peer.position;
        (0..=n).map(move |k| p + lead * (k as f64 / n.max(1) as f64))
    }

    /// The end (the last way-point, or the return point, reached after a dive): up to the surface. Under way at
    /// `ascent_speed` on the heading it has, DESIRED_DEPTH 0 (the fins bring it up at the depth
    /// loop's rate, not the buoyancy's); with an obstacle that reaches its depth band within
    /// `margin + 3 m`, turned away from it first (in place while it points at it). Stopped,
    /// floating up, when the navigation is stale or the guidance is not deployed. At the surface the phases go on to hold (DCF_COMPLETE).
    fn surface(&mut self, ctx: &mut AppContext, now: f64) {
        let fresh = self
            .nav_age(now)
            .is_some_and(|a| a <= self.cfg.stale_nav_timeout);
        let position = match (self.nav.x, self.nav.y) {
            (Some(x), Some(y)) => Vec2::new(x.value, y.value),
            _ => Vec2::zeros(),
        };
        let depth = self.nav.depth.map_or(0.0, |d| d.value);
        let band = if self.cfg.depth_band {
            DepthBand::for_vehicle(
                depth,
                0.0,
                self.cfg.depth_margin,
                self.cfg.depth_limits.min_altitude,
            )
        } else {
            DepthBand::whole_column()
        };
        let keep = self.cfg.params.robust.margin + 3.0;
        // the nearest obstacle reaching the band within `keep`: its contact
        let near = self
            .given
            .values()
            .map(|(o, t)| (o, *t))
            .chain(self.contacts.values().map(|(o, t, _)| (o, *t)))
            .filter(|(_, t)| reaches(*t, band))
            .map(|(o, _)| o.contact(position))
            .filter(|c| c.d < keep)
            .min_by(|a, b| a.d.total_cmp(&b.d));
        if !self.active || !fresh || self.cfg.ascent_speed <= 0.0 {
            self.publish_stop(ctx, true);
            self.publish_status(ctx, None);
            return;
        }
        let heading = stop_heading(&self.nav);
        let (speed, yaw_rate, toward) = match near {
            None => (self.cfg.ascent_speed, 0.0, heading),
            Some(c) => {
                // up beside a rock: turned away from it (in place while the bow points at it),
                // then on at the ascent's speed; the fins need way to bring the vehicle up
                let away = dcf::frames::bearing(-c.a_hat);
                let phi = compass_deg_to_paper(heading);
                let e = wrap(away - phi);
                let w_max = self.cfg.params.limits.w_max;
                let w = (self.cfg.params.robust.k_heading * e).clamp(-w_max, w_max);
                let pointed_at = heading_vector(phi).dot(&c.a_hat) > 0.0;
                let v = if pointed_at {
                    0.0
                } else {
                    self.cfg.ascent_speed
                };
                (v, w, paper_to_compass_deg(away))
            }
        };
        ctx.notify("DESIRED_SPEED", speed);
        ctx.notify("DESIRED_YAWRATE", paper_rate_to_compass_deg_s(yaw_rate));
        ctx.notify("DESIRED_HEADING", toward);
        ctx.notify("DESIRED_DEPTH", 0.0);
        self.depth_cmd = Some(0.0);
        self.stop_published = false;
        self.publish_status(ctx, None);
    }

    /// BHV_StationKeep's speed at `d` metres from the station: 0 inside `hold_radius`, up to
    /// `hold_speed` at `hold_outer_radius`, and the guidance's own beyond it.
    fn station_speed(&self, d: f64) -> f64 {
        let sv = &self.cfg.survey;
        let (inner, outer) = (sv.hold_radius, sv.hold_outer_radius);
        if d <= inner {
            0.0
        } else if d < outer {
            sv.hold_speed * (d - inner) / (outer - inner)
        } else {
            f64::INFINITY
        }
    }

    /// The phases' tick: the arrival on the leg, then what the phases make of it
    /// ([`Phases::step`]), each change posted as DCF_PHASE and acted on.
    fn step_phases(&mut self, ctx: &mut AppContext, now: f64) -> Vec<PhaseChange> {
        let fresh = self
            .nav_age(now)
            .is_some_and(|a| a <= self.cfg.stale_nav_timeout);
        let pos = match (self.nav.x, self.nav.y) {
            (Some(x), Some(y)) => Some(Vec2::new(x.value, y.value)),
            _ => None,
        };
        if fresh
            && self.phases.phase().under_way()
            && self.leg != Leg::Hold
            && let (Some(g), Some(p)) = (self.guidance.as_mut(), pos)
            && let Some(i) = g.check_arrival(p)
        {
            match self.leg {
                Leg::Survey if self.resume_from.is_some() && i == 0 => {
                    ctx.event("back where the surfacing left the lane")
                }
                Leg::Survey => ctx.event(format!(
                    "reached way-point {}",
                    self.offset + i - self.resume_from.is_some() as usize
                )),
                _ => ctx.event("reached the return point"),
            }
        }
        let done = self.guidance.as_ref().is_some_and(Guidance::is_done);
        let depth = self.nav.depth.map(|d| d.value);
        let at_leg_depth = match (self.leg_target(), depth) {
            (Some(target), Some(d)) => (d - target).abs() <= self.cfg.survey.dive_tolerance,
            (Some(_), None) => false,
            (None, _) => self.depth_goal().is_none(),
        };
        let (dt, moved) = match self.phase_tick_at {
            Some((t, p0)) => (
                now - t,
                match (p0, pos) {
                    (Some(a), Some(b)) => (b - a).norm(),
                    _ => 0.0,
                },
            ),
            None => (0.0, 0.0),
        };
        self.phase_tick_at = Some((now, pos));
        let input = PhaseInput {
            now,
            deployed: self.active,
            return_requested: self.return_requested,
            manual: self.manual,
            breached: self.envelope.is_some(),
            depth,
            at_leg_depth,
            // (a surfacing that left the lane flies the rest of it after the fix)
            list_done: self.leg == Leg::Survey && done && self.left_lane.is_none(),
            at_return_point: self.leg == Leg::Return && done,
            gps_mark: std::mem::take(&mut self.gps_mark),
            moved,
            dt,
        };
        let changes = self.phases.step(&self.phase_cfg, &input);
        for c in &changes {
            if c.from == Phase::Idle
                && self.home.is_none()
                && self.cfg.survey.return_point == Some(crate::config::ReturnPoint::Start)
            {
                self.home = pos;
                if let Some(p) = pos {
                    ctx.event(format!(
                        "the return point is the start: ({:.1}, {:.1})",
                        p.x, p.y
                    ));
                }
            }
            self.enter(ctx, c, now, pos);
        }
        if let Some(left) = self.phases.until_surfacing(&self.phase_cfg, now) {
            // as BHV_PeriodicSurface's PENDING_SURFACE (on change: whole seconds)
            let v = (left + 0.5).floor() as i64;
            if self.pending_posted != Some(v) && self.phases.phase().under_way() {
                self.pending_posted = Some(v);
                ctx.notify("PENDING_SURFACE", v as f64);
            }
        }
        changes
    }

    /// The depth the leg's goal asks for now, within the limits (before the depth command's
    /// smoothing): where a dive ends. None: no goal, or an altitude without an altimeter.
    fn leg_target(&self) -> Option<f64> {
        let lim = &self.cfg.depth_limits;
        let depth = self.nav.depth.map(|d| d.value);
        let floor = match (depth, self.nav.altitude) {
            (Some(d), Some(a)) => Some(d + a.value - lim.min_altitude),
            _ => None,
        };
        let target = match self.depth_goal()? {
            DepthGoal::Depth(d) => d,
            DepthGoal::Altitude(a) => depth? + self.nav.altitude?.value - a,
        };
        let target = floor.map_or(target, |f| target.min(f));
        Some(target.clamp(0.0, lim.max_depth))
    }

    /// What a change of phase does on the way in.
    fn enter(&mut self, ctx: &mut AppContext, c: &PhaseChange, now: f64, pos: Option<Vec2>) {
        ctx.notify("DCF_PHASE", c.post());
        ctx.event(format!(
            "phase {} -> {} ({})",
            c.from.as_str(),
            c.to.as_str(),
            c.reason
        ));
        self.last_change = Some((*c, now));
        self.last_status = f64::NEG_INFINITY;
        match c.to {
            Phase::Return => {
                if self.leg == Leg::Survey {
                    self.survey_index = self.active_index();
                }
                self.switch_leg(Leg::Return);
            }
            Phase::Survey if c.reason == "return_cancelled" => {
                self.offset = self.survey_index;
                self.switch_leg(Leg::Survey);
            }
            Phase::AtSurface => self.publish_stop(ctx, true),
            Phase::Surface => {
                self.set_state(ctx, GuideState::Surfacing);
                self.publish_stop(ctx, true);
            }
            Phase::Hold => {
                if self.cfg.survey.hold_radius > 0.0 {
                    self.station = match (self.leg, self.home) {
                        (Leg::Return, Some(p)) => Some(p),
                        _ => pos,
                    };
                    if self.leg == Leg::Survey {
                        self.survey_index = self.active_index();
                    }
                    if self.station.is_some() {
                        self.switch_leg(Leg::Hold);
                    }
                }
                self.complete(ctx);
            }
            Phase::Manual => {
                self.set_state(ctx, GuideState::Manual);
                self.publish_stop(ctx, true);
            }
            Phase::Halted => {
                ctx.event(format!(
                    "the safety envelope: {}: commanding nothing until it is reset and DEPLOY comes again",
                    self.envelope.as_deref().unwrap_or("breach")
                ));
                self.set_state(ctx, GuideState::Halted);
                self.publish_stop(ctx, true);
                self.active = false;
            }
            Phase::Ascend => {
                // where the lane is taken up again after the fix: far enough back along it that
                // the vehicle is down again where it left it
                if self.leg == Leg::Survey && self.cfg.survey.resume_lane {
                    self.left_lane = pos.map(|p| (self.active_index(), self.lead_in(p)));
                }
            }
            Phase::Dive if matches!(c.reason, "gps_fix" | "surface_timeout") => {
                if let Some((i, p)) = self.left_lane.take()
                    && self.leg == Leg::Survey
                {
                    self.offset = i;
                    self.switch_leg(Leg::Survey);
                    self.resume_from = Some(p);
                }
            }
            Phase::Idle | Phase::Dive | Phase::Survey => {}
        }
    }

    /// Where the survey is taken up again after a surfacing that left it at `p`: on the active
    /// lane (from the way-point before the active one), back from `p`'s foot on it by the
    /// distance a dive to the depth here takes (speed × depth / `depth_rate_limit`), no further
    /// back than the lane's start. The first leg (no lane yet): `p`.
    fn lead_in(&self, p: Vec2) -> Vec2 {
        let i = self.active_index();
        let (Some(&from), Some(&to)) = (
            i.checked_sub(1).and_then(|k| self.waypoints.points.get(k)),
            self.waypoints.points.get(i),
        ) else {
            return p;
        };
        let foot = dcf::route::segment_foot(p, from, to);
        let back = from - foot;
        let depth = self.nav.depth.map_or(0.0, |d| d.value);
        let speed = self.nav.speed.map_or(0.0, |v| v.value).max(0.5);
        let dive = speed * depth / self.cfg.depth_limits.rate_limit;
        if back.norm() <= dive {
            from
        } else {
            foot + back * (dive / back.norm())
        }
    }

    /// The guidance flies `leg` from the next tick.
    fn switch_leg(&mut self, leg: Leg) {
        self.leg = leg;
        self.resume_from = None;
        self.guidance = None;
        self.map_band = None;
        self.published_wpt = None;
        self.cross_track = None;
    }

    /// The list done (at the surface, after a dive): stopped, DCF_COMPLETE.
    fn complete(&mut self, ctx: &mut AppContext) {
        self.set_state(ctx, GuideState::Complete);
        self.publish_stop(ctx, true);
        self.publish_views(ctx);
        ctx.notify("DCF_COMPLETE", "true");
        ctx.event("all way-points reached");
        self.last_status = f64::NEG_INFINITY;
        self.publish_status(ctx, None);
    }

    /// One guidance sample.
    pub fn tick(&mut self, ctx: &mut AppContext) {
        let now = ctx.moos_time();
        let mails = std::mem::take(&mut self.mails);
        let last = self.last_mail.take();
        if self.cfg.tick_marks {
            let mark = TickMark {
                time: now,
                mails,
                last: last.map(|(k, t)| (k.to_string(), t)),
                resume_until: self.resume_deadline,
            };
            ctx.notify(TICK_VAR, mark.to_string());
        }
        // a rock with a top within sensor range is held while it is (it leaves the sonar's
        // vertical beam as the vehicle closes on it)
        if let (Some(x), Some(y)) = (self.nav.x, self.nav.y) {
            let here = Vec2::new(x.value, y.value);
            let (range, hold) = (self.cfg.params.sensor_range, self.cfg.column_contact_hold);
            for (o, top, exp) in self.contacts.values_mut() {
                if top.is_some() && o.signed_distance(here) <= range {
                    *exp = exp.max(now + hold);
                }
            }
        }
        self.contacts.retain(|_, (_, _, exp)| *exp >= now);
        // Without the fleet rule (comms_timeout = 0) an unheard vehicle is forgotten after
        // node_report_timeout; with it, its region is kept until it is heard again.
        if self.cfg.comms_timeout == 0.0 {
            let keep = self.cfg.node_report_timeout;
            self.others.retain(|_, peer| now - peer.heard <= keep);
        }

        if let Some(deadline) = self.resume_deadline {
            if now < deadline {
                self.set_state(ctx, GuideState::WaitingResume);
                return;
            }
            self.resume_deadline = None;
            ctx.unregister("DCF_WPT_INDEX");
        }
        if self.waypoints.is_empty() {
            self.set_state(ctx, GuideState::NoWaypoints);
            self.publish_status(ctx, None);
            return;
        }
        self.publish_views(ctx);
        let changes = self.step_phases(ctx, now);
        let phase = self.phases.phase();
        match phase {
            Phase::Idle => {
                if matches!(
                    self.state,
                    GuideState::Running
                        | GuideState::StaleNav
                        | GuideState::NoComms
                        | GuideState::Surfacing
                ) {
                    self.publish_stop(ctx, false);
                }
                self.set_state(ctx, GuideState::Idle);
                self.publish_status(ctx, None);
                return;
            }
            // (the stop was posted on the way in)
            Phase::Manual | Phase::Halted => {
                self.publish_status(ctx, None);
                return;
            }
            Phase::Hold if self.leg != Leg::Hold => {
                self.publish_status(ctx, None);
                return;
            }
            Phase::Surface => {
                // the tick it begins posts the stop; the ascent from the next
                if !changes.iter().any(|c| c.to == Phase::Surface) {
                    self.surface(ctx, now);
                }
                return;
            }
            Phase::AtSurface => {
                // commanded all along, so that the front seat keeps the backseat in control
                self.publish_stop(ctx, true);
                self.prev_tick = None;
                self.publish_status(ctx, None);
                return;
            }
            _ => {}
        }
        match self.nav_age(now) {
            None => {
                self.set_state(ctx, GuideState::NoNav);
                ctx.run_warning("no navigation yet: commanding speed 0");
                self.publish_stop(ctx, true);
                self.publish_status(ctx, None);
                return;
            }
            Some(age) if age > self.cfg.stale_nav_timeout => {
                if self.state != GuideState::StaleNav {
                    ctx.event(format!("navigation {age:.1} s old: commanding speed 0"));
                }
                self.set_state(ctx, GuideState::StaleNav);
                ctx.run_warning("stale navigation: commanding speed 0");
                self.publish_stop(ctx, true);
                self.prev_tick = None;
                self.publish_status(ctx, None);
                return;
            }
            Some(_) => {}
        }
        if self.cfg.comms_timeout > 0.0 {
            let silent = self.heard_at.map(|t| now - t);
            if silent.is_none_or(|s| s > self.cfg.comms_timeout) {
                if self.state != GuideState::NoComms {
                    ctx.event(match silent {
                        Some(s) => {
                            format!("no other vehicle heard for {s:.1} s: commanding speed 0")
                        }
                        None => "no other vehicle heard yet: commanding speed 0".to_string(),
                    });
                }
                self.set_state(ctx, GuideState::NoComms);
                ctx.run_warning(NO_COMMS_WARNING);
                self.publish_stop(ctx, true);
                self.prev_tick = None;
                self.publish_status(ctx, None);
                return;
            }
        }
        let Some(state) = self.measured(now) else {
            return;
        };
        if self.guidance.is_none() {
            match Guidance::new(self.cfg.params, self.leg_points(), state.heading) {
                Ok(mut g) => {
                    if self.leg == Leg::Survey {
                        g.set_lane(self.cfg.survey.lane);
                    }
                    self.guidance = Some(g);
                    self.map_dirty = true;
                    self.map_set_at = f64::NEG_INFINITY;
                }
                Err(e) => {
                    ctx.run_warning(format!("cannot start guidance: {e}"));
                    self.publish_stop(ctx, true);
                    return;
                }
            }
        }
        self.regions.clear();
        let mut points = Vec::new();
        let own = heading_vector(state.heading) * state.speed.max(0.0);
        self.own_velocity = own;
        for peer in self.others.values() {
            // where it can be now, and where it is going (docs/fleet.md, "A vehicle moves")
            let r = self.region_radius(now - peer.heard);
            for p in self.peer_sweep(peer, own) {
                match dcf::Circle::new(p, r) {
                    Ok(c) => self.regions.push(Obstacle::Circle(c)),
                    Err(_) => points.push(p), // radius 0: a point, as agent_radius = 0 asks
                }
            }
        }
        let elapsed = self.last_step.map_or(self.cfg.params.dt, |t| now - t);
        if self.guidance.as_ref().is_some_and(Guidance::is_done) && phase == Phase::Ascend {
            // the list ran out on the way up: up on the heading it has (the fix's resume flies
            // what the ascent left of the lane)
            self.surface(ctx, now);
            return;
        }
        if self.guidance.as_ref().is_some_and(Guidance::is_done) {
            // (the phases leave a leg the tick it is done: this is a list of no way-points)
            self.publish_stop(ctx, true);
            self.publish_status(ctx, None);
            return;
        }
        // the vertical channel, and the depths that count in the horizontal field
        let (depth_now, depth_target) = match phase {
            Phase::Ascend | Phase::Hold => {
                let here = self.nav.depth.map_or(0.0, |d| d.value);
                if self.phase_cfg.dives {
                    ctx.notify("DESIRED_DEPTH", 0.0);
                    self.depth_cmd = Some(0.0);
                }
                self.vertical.reset();
                (here, 0.0)
            }
            _ => self.depth_step(ctx, elapsed),
        };
        let band = if self.cfg.depth_band {
            DepthBand::for_vehicle(
                depth_now,
                depth_target,
                self.cfg.depth_margin,
                self.cfg.depth_limits.min_altitude,
            )
        } else {
            DepthBand::whole_column()
        };
        // the route's map: the given obstacles that reach the leg's band (every one where the
        // depth is not the guidance's or follows the seabed)
        let map_band = match self.depth_goal() {
            Some(DepthGoal::Depth(d)) if self.cfg.depth_band => DepthBand::for_vehicle(
                d,
                d,
                self.cfg.depth_margin,
                self.cfg.depth_limits.min_altitude,
            ),
            _ => DepthBand::whole_column(),
        };
        if self.map_band != Some(map_band) {
            self.map_band = Some(map_band);
            self.map_dirty = true;
        }
        let g = self.guidance.as_mut().expect("built above");
        // (a new map plans the route again: at most every MAP_PERIOD, whatever a peer posts)
        if self.map_dirty && self.cfg.plan_route && now - self.map_set_at >= MAP_PERIOD {
            // (with r3, not the rocks with room over them: the law passes over those it can
            // climb over in time, and goes round the others as it senses them)
            let r3 = self.cfg.r3;
            let min_altitude = self.cfg.depth_limits.min_altitude;
            let room_over = |t: Option<f64>| match (r3, t) {
                (Some(r3), Some(t)) => r3.room_over(t, min_altitude),
                _ => false,
            };
            g.set_map(
                self.map
                    .values()
                    .filter(|(_, t)| reaches(*t, map_band) && !room_over(*t))
                    .map(|(o, _)| o.clone())
                    .collect(),
            );
            self.map_dirty = false;
            self.map_set_at = now;
        }
        self.scratch.clear();
        // (the rocks passed over are left out: below the band, and with the R³ law those it
        // climbs over, whose rotor is vertical)
        let mut scratch = std::mem::take(&mut self.scratch);
        let r3_from = (state.position, depth_now);
        scratch.extend(
            self.given
                .values()
                .filter(|(o, t)| !self.passed_over(o, *t, band, r3_from.0, r3_from.1))
                .map(|(o, _)| o.clone()),
        );
        scratch.extend(
            self.contacts
                .values()
                .filter(|(o, t, _)| !self.passed_over(o, *t, band, r3_from.0, r3_from.1))
                .map(|(o, _, _)| o.clone()),
        );
        self.scratch = scratch;
        let g = self.guidance.as_mut().expect("built above");
        self.sensor
            .sense(state.position, &self.scratch, &mut self.sensed);
        // Other vehicles are not sensed: each is where its last report put it, give or take
        // how far it can have gone since (docs/fleet.md, "When reports stop").
        let sensed = self.sensed.iter().map(|&i| &self.scratch[i]);
        self.last_step = Some(now);
        let mut cmd = g.step_after(elapsed, &state, sensed.chain(self.regions.iter()), points);
        let dist = g.active_waypoint().map(|w| (w - state.position).norm());
        let heading_used = g.heading_used().unwrap_or(state.heading);
        let on_lane = g.on_lane(state.position);
        match phase {
            // up for a fix: the lane on, no faster than the ascent
            Phase::Ascend => cmd.speed = cmd.speed.min(self.cfg.ascent_speed),
            Phase::Hold => {
                let v = self.station_speed(dist.unwrap_or(0.0));
                cmd.speed = cmd.speed.min(v);
                if v == 0.0 {
                    cmd.yaw_rate = 0.0;
                }
            }
            _ => {}
        }
        self.cross_track = on_lane.map(|o| o.cross_track_signed);
        if let Some(e) = self.cross_track {
            ctx.notify("DCF_XTRACK", e);
        }
        if !(cmd.speed.is_finite() && cmd.yaw_rate.is_finite() && cmd.heading.is_finite()) {
            ctx.run_warning("guidance gave a non-finite command: commanding speed 0");
            self.publish_stop(ctx, true);
            return;
        }
        self.set_state(ctx, GuideState::Running);
        self.stop_published = false;
        ctx.notify("DESIRED_SPEED", cmd.speed);
        ctx.notify("DESIRED_YAWRATE", paper_rate_to_compass_deg_s(cmd.yaw_rate));
        // A heading loop of gain k fed φ + ω_c/k turns at ω_c (the turn's feed-forward).
        let heading = match self.cfg.heading_loop_gain {
            k if k > 0.0 => dcf::command::feedforward_heading(heading_used, cmd.yaw_rate, k),
            _ => cmd.heading,
        };
        ctx.notify("DESIRED_HEADING", paper_to_compass_deg(heading));
        self.last_cmd = Some(cmd);
        self.publish_views(ctx);
        self.publish_status(ctx, dist);
    }
}
