//! The front seat itself, as plain state: lines in, lines out, time passed in. No I/O.

use auv_sim::trajectory::Vertical;
use auv_sim::{Hit, SimVehicle, VehicleState, Water, heading_control};
use dcf_moos::LabeledObstacle;
use dcf_moos::nav::{compass_deg_to_paper, paper_to_compass_deg};
use iver2::{
    Compass, Mode, Oms, Osd, Osi, Parsed, Rmc, RmcDate, RmcStatus, Sentence, SentenceError, UtcTime,
};
use moos_geodesy::Geodesy;

use crate::config::{FrontSeatConfig, OnTimeout, Setup};
use crate::faults::{self, Damage, FaultKind, Rng, ScheduledFault};

/// Steps taken in one [`FrontSeat::step`] at most: beyond this the clock jumped (a stopped
/// process) and the simulation jumps with it, logged.
const MAX_CATCH_UP_STEPS: u64 = 100_000;

/// The compass line's temperature \[°C\]: no water model, a constant.
pub const TEMPERATURE_C: f64 = 20.0;

/// The deepest an `$OMS` may send the vehicle \[m\]: the Iver 2's rated depth.
pub const RATED_DEPTH: f64 = 100.0;

/// Unreadable lines from the backseat logged one by one; after these, one in a hundred.
const LOGGED_BAD_LINES: u64 = 5;

/// What the link must do, in the order the fault schedule says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkChange {
    /// Close the link (pty: close the master and remove the symlink; tcp: drop the client).
    Down,
    /// Open it again (pty: a new pair, the symlink made again).
    Up,
}

/// The helm a remote-helm command sets, in the paper's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Helm {
    /// φ \[rad\].
    pub heading: f64,
    /// \[m/s\], within `[0, max_speed]`.
    pub speed: f64,
    /// \[m\], positive down, within `[0, RATED_DEPTH]`.
    pub depth: f64,
    /// \[deg\].
    pub max_pitch_deg: f64,
}

/// One dynamics sample, for the trajectory file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The front seat's clock \[s\].
    pub t: f64,
    pub state: VehicleState,
    /// The vertical channel (depth, altitude, the commanded depth, pitch).
    pub vertical: Vertical,
    /// \[m\], to the nearest obstacle (infinite without obstacles).
    pub clearance: f64,
}

/// What the front seat has seen and done.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Lines read from the backseat.
    pub lines: u64,
    pub osd: u64,
    /// `$OMS` followed.
    pub oms: u64,
    /// `$OMS` ignored because the mode does not let the backseat command.
    pub oms_ignored: u64,
    pub omstart: u64,
    pub omstop: u64,
    /// `$OMS` timeouts that ran out (each once).
    pub oms_timeouts: u64,
    /// Lines that are not sentences (framing, checksum, fields, length).
    pub bad_lines: u64,
    /// Well-formed sentences of other talkers.
    pub ignored: u64,
    /// Front-seat sentences (`$OSI`, `$C`, `$GPRMC`) sent by the backseat.
    pub unexpected: u64,
    /// Sentences sent (damaged ones included).
    pub sent: u64,
    /// Sentences not sent because of a silence.
    pub silenced: u64,
    pub garbled: u64,
    pub bad_checksums: u64,
    /// Obstacles (and the seabed) entered.
    pub collisions: u64,
    /// GPS fixes taken at the surface.
    pub gps_fixes: u64,
}

/// A point of the fault timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Edge {
    Begin(usize),
    End(usize),
}

/// The simulated Iver 2 front seat: the vehicle, its inner loops (heading, speed, depth), the
/// mode, the `$OMS` watchdog, the answers to `$OSD`, and the faults.
///
/// Time is the front seat's clock in seconds (the wall clock times MOOSTimeWarp, as MOOS time
/// is); fault times are counted from the `now` given to [`FrontSeat::new`].
#[derive(Debug, Clone)]
pub struct FrontSeat {
    cfg: FrontSeatConfig,
    /// The vehicle in its water (dynamics, depth loop, navigation's errors, collisions).
    sim: SimVehicle,
    water: Water,
    geodesy: Geodesy,
    obstacles: Vec<LabeledObstacle>,
    start: f64,
    steps: u64,
    /// Where the step count starts (moved forward by a jump of the clock).
    step_origin: f64,
    mode: String,
    mission: String,
    helm: Option<Helm>,
    /// When the last `$OMS` runs out, and its timeout \[s\].
    deadline: Option<(f64, u32)>,
    schedule: Vec<ScheduledFault>,
    timeline: Vec<(f64, Edge)>,
    next_edge: usize,
    rng: Rng,
    counters: Counters,
    log: Vec<String>,
    samples: Vec<Sample>,
    no_latlon_logged: bool,
}

impl FrontSeat {
    /// The front seat of `setup`, started at `now`: at the start pose, in the configured
    /// mode, without a command.
    pub fn new(setup: &Setup, now: f64) -> FrontSeat {
        let cfg = setup.config.clone();
        let water = Water {
            obstacles: setup.obstacles.iter().map(|o| o.obstacle.clone()).collect(),
            tops: setup.obstacles.iter().map(|o| o.top_depth).collect(),
            seabed: Some(cfg.seabed.clone()),
        };
        let sim = SimVehicle::new(
            setup.vehicle,
            setup.depth_channel,
            cfg.start.state(),
            cfg.start.depth,
            cfg.disturbance,
            0,
            &water,
        );
        let mut timeline = Vec::new();
        for (i, f) in cfg.faults.iter().enumerate() {
            timeline.push((now + f.at, Edge::Begin(i)));
            if let FaultKind::Silence { duration } | FaultKind::DropLink { duration } = f.kind {
                timeline.push((now + f.at + duration, Edge::End(i)));
            }
        }
        // stable: a fault that ends when the next begins ends first
        timeline.sort_by(|a, b| a.0.total_cmp(&b.0));
        FrontSeat {
            sim,
            water,
            geodesy: setup.geodesy,
            obstacles: setup.obstacles.clone(),
            start: now,
            steps: 0,
            step_origin: now,
            mode: cfg.mode.clone(),
            mission: String::new(),
            helm: None,
            deadline: None,
            schedule: cfg.faults.clone(),
            timeline,
            next_edge: 0,
            rng: Rng::new(cfg.seed),
            counters: Counters::default(),
            log: Vec::new(),
            samples: Vec::new(),
            no_latlon_logged: false,
            cfg,
        }
    }

    /// One line from the backseat (its line end may be there or not), read at `now`; returns
    /// the lines to send back, each with its `\r\n` (faults applied: none in a silence, some
    /// damaged).
    ///
    /// `$OSD` is answered with `$OSI` (S), the compass line (C) and `$GPRMC` (G), those it
    /// asks for, in that order. `$OMS` sets the helm until its timeout, unless the mode does
    /// not let the backseat command (S, P and unknown modes: ignored, counted). `$OMSTART`
    /// makes the mode N, `$OMSTOP` S. Anything else is counted.
    pub fn on_line(&mut self, line: &[u8], now: f64) -> Vec<String> {
        self.counters.lines += 1;
        let sentence = match iver2::parse(line) {
            Ok(Parsed::Sentence(s)) => s,
            Ok(Parsed::Ignored { .. }) => {
                self.counters.ignored += 1;
                return Vec::new();
            }
            Err(e) => {
                self.on_unreadable(&e, now);
                return Vec::new();
            }
        };
        match sentence {
            Sentence::Osd(osd) => {
                self.counters.osd += 1;
                return self.answer(&osd, now);
            }
            Sentence::Oms(oms) => self.on_oms(&oms, now),
            Sentence::OmStart(s) => {
                self.counters.omstart += 1;
                self.mission = s.mission.clone();
                self.set_mode("N", &format!("$OMSTART of mission {}", s.mission), now);
            }
            Sentence::OmStop(_) => {
                self.counters.omstop += 1;
                self.set_mode("S", "$OMSTOP", now);
            }
            Sentence::Osi(_) | Sentence::Compass(_) | Sentence::Rmc(_) => {
                self.counters.unexpected += 1;
            }
        }
        Vec::new()
    }

    /// A line from the backseat that is not a sentence (also what the line reader refuses,
    /// such as an overlong line): counted, and logged while rare.
    pub fn on_unreadable(&mut self, e: &SentenceError, now: f64) {
        self.counters.bad_lines += 1;
        let n = self.counters.bad_lines;
        if n <= LOGGED_BAD_LINES || n.rem_euclid(100) == 0 {
            self.log(
                now,
                format!("unreadable line from the backseat ({n} so far): {e}"),
            );
        }
    }

    /// Advances the vehicle to `now` in whole samples of `sample_time` (the inner loops and
    /// the `$OMS` watchdog at every sample), and fires the faults that are due; returns what
    /// the link must do, in order.
    pub fn step(&mut self, now: f64) -> Vec<LinkChange> {
        let dt = self.cfg.sample_time;
        let behind = ((now - self.sim_time()) / dt + 1e-9).floor();
        if behind.is_finite() && behind > MAX_CATCH_UP_STEPS as f64 {
            self.log(
                now,
                format!(
                    "clock jumped {:.1} s ahead: the vehicle jumps with it",
                    now - self.sim_time()
                ),
            );
            self.step_origin = now;
            self.steps = 0;
        } else if behind >= 1.0 {
            for _ in 0..behind as u64 {
                self.sample();
            }
        }
        let mut changes = Vec::new();
        while let Some(&(t, edge)) = self.timeline.get(self.next_edge) {
            if t > now {
                break;
            }
            self.next_edge += 1;
            if let Some(c) = self.fault_edge(edge, t) {
                changes.push(c);
            }
        }
        changes
    }

    /// The lines a `$OSD` asking for `requests` gets at `now`, undamaged (also in a silence).
    pub fn reports(&mut self, requests: &Osd, now: f64) -> Vec<String> {
        // What the navigation says: the truth, or the truth with its errors (one draw for all
        // the lines of one answer): dead reckoning under water, GPS at the surface.
        let nav = self.sim.navigate(&self.water);
        let (position, heading) = (nav.position, nav.heading);
        let heading_deg = paper_to_compass_deg(heading);
        let speed = self.sim.state.surge.y;
        let depth = self.sim.vertical.depth;
        let latlon = self.geodesy.utm_to_latlon(position.x, position.y).ok();
        if latlon.is_none() && !self.no_latlon_logged {
            self.no_latlon_logged = true;
            let (x, y) = (position.x, position.y);
            self.log(
                now,
                format!("no latitude/longitude for x={x:.1} y={y:.1}: no $OSI or $GPRMC"),
            );
        }
        let mut sentences: Vec<Sentence> = Vec::new();
        if let (true, Some((lat, lon))) = (requests.requests('S'), latlon) {
            sentences.push(
                Osi {
                    fin_motor: String::new(),
                    mode_letters: self.mode.clone(),
                    next_waypoint: None,
                    lat_deg: lat,
                    lon_deg: lon,
                    speed_mps: speed,
                    distance_to_next_waypoint: None,
                    error_code: String::new(),
                    // no bottom in the altimeter's view: 0, as UVC sends it
                    altimeter_m: nav.altitude.unwrap_or(0.0),
                    park_time: None,
                    magnetic_declination_deg: Some(0.0),
                    mission_name: self.mission.clone(),
                    remaining_mission_time: None,
                    true_heading_deg: heading_deg,
                    depth_m: depth,
                    srp_active: Some(false),
                }
                .into(),
            );
        }
        if requests.requests('C') {
            sentences.push(
                Compass {
                    heading_deg,
                    pitch_deg: self.pitch_deg(),
                    roll_deg: 0.0,
                    temperature_c: TEMPERATURE_C,
                    depth_m: depth,
                }
                .into(),
            );
        }
        if let (true, Some((lat, lon))) = (requests.requests('G'), latlon) {
            let wall = now / self.cfg.time_warp;
            // Under water the antenna has no sky: a void sentence with no position, as a GPS
            // receiver sends it without a fix.
            let fix = nav.gps;
            sentences.push(
                Rmc {
                    talker: *b"GP",
                    time: UtcTime::from_seconds_of_day(wall),
                    status: if fix {
                        RmcStatus::Active
                    } else {
                        RmcStatus::Void
                    },
                    lat_deg: fix.then_some(lat),
                    lon_deg: fix.then_some(lon),
                    speed_mps: fix.then_some(speed),
                    course_deg: fix.then_some(heading_deg),
                    date: utc_date(wall),
                    magnetic_variation_deg: None,
                    mode_indicator: Some(if fix { 'A' } else { 'N' }),
                    nav_status: None,
                }
                .into(),
            );
        }
        let mut lines = Vec::new();
        for s in sentences {
            match s.to_line() {
                Ok(l) => lines.push(l),
                Err(e) => self.log(now, format!("cannot write ${}: {e}", s.name())),
            }
        }
        lines
    }

    /// The mode field `$OSI` sends.
    pub fn mode(&self) -> &str {
        &self.mode
    }

    pub fn state(&self) -> &VehicleState {
        &self.sim.state
    }

    /// \[m\], positive down.
    pub fn depth(&self) -> f64 {
        self.sim.vertical.depth
    }

    /// The true altitude \[m\] above the seabed or a rock's top below, if known.
    pub fn altitude(&self) -> Option<f64> {
        self.sim.altitude(&self.water)
    }

    /// Whether the GPS has a fix (at the surface).
    pub fn has_gps(&self) -> bool {
        self.sim.disturbance.has_fix()
    }

    /// The helm being followed: the last `$OMS`, or `None` (speed 0, no turn, rising).
    pub fn helm(&self) -> Option<&Helm> {
        self.helm.as_ref()
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// When the front seat started, on its clock.
    pub fn start_time(&self) -> f64 {
        self.start
    }

    /// The time of the last dynamics sample.
    pub fn sim_time(&self) -> f64 {
        self.step_origin + self.steps as f64 * self.cfg.sample_time
    }

    /// Is `now` inside a scheduled silence?
    pub fn is_silent(&self, now: f64) -> bool {
        self.in_window(now, |k| matches!(k, FaultKind::Silence { .. }))
    }

    /// Is `now` inside a scheduled drop of the link?
    pub fn link_dropped(&self, now: f64) -> bool {
        self.in_window(now, |k| matches!(k, FaultKind::DropLink { .. }))
    }

    /// The pitch the compass reports \[deg, nose up positive\]: the depth loop's, nose down
    /// when diving, within the command's maximum pitch; 0 when stopped. Roll is always 0.
    pub fn pitch_deg(&self) -> f64 {
        let max = self
            .helm
            .map_or(Oms::DEFAULT_MAX_PITCH_DEG, |h| h.max_pitch_deg)
            .abs();
        self.sim.vertical.pitch.to_degrees().clamp(-max, max)
    }

    /// The log lines since the last call, each `[t=<s since start> s] <what happened>`.
    pub fn take_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.log)
    }

    /// The dynamics samples since the last call (for the trajectory file).
    pub fn take_samples(&mut self) -> Vec<Sample> {
        std::mem::take(&mut self.samples)
    }

    fn in_window(&self, now: f64, kind: impl Fn(&FaultKind) -> bool) -> bool {
        let t = now - self.start;
        self.schedule.iter().any(|f| kind(&f.kind) && f.covers(t))
    }

    fn log(&mut self, now: f64, text: String) {
        self.log
            .push(format!("[t={:.2} s] {text}", now - self.start));
    }

    fn answer(&mut self, osd: &Osd, now: f64) -> Vec<String> {
        let mut lines = self.reports(osd, now);
        if self.is_silent(now) {
            self.counters.silenced += lines.len() as u64;
            return Vec::new();
        }
        let (g, b) = (self.cfg.garble_fraction, self.cfg.bad_checksum_fraction);
        for line in &mut lines {
            if g + b > 0.0 {
                let what = talker_of(line);
                let u = self.rng.unit();
                let damage = if u < g {
                    faults::garble(line, &mut self.rng)
                } else if u < g + b {
                    faults::bad_checksum(line, &mut self.rng)
                } else {
                    None
                };
                match damage {
                    Some(Damage::Garbled { index, from, to }) => {
                        self.counters.garbled += 1;
                        self.log(
                            now,
                            format!(
                                "garbled {what}: byte {index} '{}' -> '{}'",
                                char::from(from),
                                char::from(to)
                            ),
                        );
                    }
                    Some(Damage::BadChecksum { from, to }) => {
                        self.counters.bad_checksums += 1;
                        self.log(
                            now,
                            format!("bad checksum on {what}: {to:02X} sent for {from:02X}"),
                        );
                    }
                    None => {}
                }
            }
            self.counters.sent += 1;
        }
        lines
    }

    fn on_oms(&mut self, oms: &Oms, now: f64) {
        let mode = Mode::from_field(&self.mode);
        if !mode.follows_remote_helm() {
            self.counters.oms_ignored += 1;
            let n = self.counters.oms_ignored;
            if n == 1 || n.rem_euclid(100) == 0 {
                self.log(
                    now,
                    format!(
                        "$OMS ignored in mode {} ({}): {n} so far",
                        self.mode,
                        mode.name()
                    ),
                );
            }
            return;
        }
        self.counters.oms += 1;
        let v_max = self.cfg.dynamics.limits().v_max;
        let helm = Helm {
            heading: compass_deg_to_paper(oms.heading_deg),
            speed: oms.speed_mps.clamp(0.0, v_max),
            depth: oms.depth_m.clamp(0.0, RATED_DEPTH),
            max_pitch_deg: oms.max_pitch_deg,
        };
        if self.helm.is_none() || self.deadline.is_none() {
            self.log(
                now,
                format!(
                    "following $OMS: heading {:.1} deg, speed {:.2} m/s, depth {:.1} m, timeout {} s",
                    oms.heading_deg, helm.speed, helm.depth, oms.timeout_s
                ),
            );
        }
        self.helm = Some(helm);
        self.deadline = Some((now + f64::from(oms.timeout_s), oms.timeout_s));
    }

    /// A new mode; a mode in which the backseat may not command drops the helm (speed 0).
    fn set_mode(&mut self, letters: &str, why: &str, now: f64) {
        if self.mode != letters {
            self.log(now, format!("mode {} -> {letters} ({why})", self.mode));
        }
        self.mode = letters.to_string();
        if !Mode::from_field(letters).follows_remote_helm() {
            self.helm = None;
            self.deadline = None;
        }
    }

    fn fault_edge(&mut self, edge: Edge, t: f64) -> Option<LinkChange> {
        let (i, begin) = match edge {
            Edge::Begin(i) => (i, true),
            Edge::End(i) => (i, false),
        };
        match (self.schedule[i].kind.clone(), begin) {
            (FaultKind::Silence { duration }, true) => {
                self.log(t, format!("fault: silence for {duration} s begins"));
                None
            }
            (FaultKind::Silence { .. }, false) => {
                self.log(t, "fault: silence ends".into());
                None
            }
            (FaultKind::ModeChange { mode }, _) => {
                self.set_mode(&mode, "fault: mode_change", t);
                None
            }
            (FaultKind::DropLink { duration }, true) => {
                self.log(t, format!("fault: link dropped for {duration} s"));
                Some(LinkChange::Down)
            }
            (FaultKind::DropLink { .. }, false) => {
                self.log(t, "fault: link up again".into());
                Some(LinkChange::Up)
            }
        }
    }

    /// One sample of `sample_time`: the watchdog, the inner loops, the lags.
    fn sample(&mut self) {
        let dt = self.cfg.sample_time;
        let t = self.sim_time() + dt;
        if let Some((deadline, timeout)) = self.deadline
            && t >= deadline
        {
            self.counters.oms_timeouts += 1;
            self.deadline = None;
            let what = match self.cfg.on_oms_timeout {
                OnTimeout::Stop => {
                    self.helm = None;
                    "stop: speed 0, rising to the surface"
                }
                OnTimeout::Hold => "hold: keeping the last heading, speed and depth",
            };
            self.log(
                t,
                format!("$OMS timeout ({timeout} s) ran out without a new $OMS: {what}"),
            );
        }
        let w_max = self.cfg.dynamics.limits().w_max;
        let heading = self.sim.state.heading;
        let (speed_cmd, yaw_rate_cmd, depth_cmd, max_pitch) = match self.helm {
            Some(h) => (
                h.speed,
                heading_control(self.cfg.heading_gain, h.heading, heading, w_max),
                h.depth,
                h.max_pitch_deg,
            ),
            // no command: the thruster stops and the vehicle floats up
            None => (0.0, 0.0, 0.0, Oms::DEFAULT_MAX_PITCH_DEG),
        };
        let events = self
            .sim
            .step(&self.water, speed_cmd, yaw_rate_cmd, depth_cmd, max_pitch);
        self.steps += 1;
        if events.fix {
            self.counters.gps_fixes += 1;
        }
        for hit in events.hits {
            self.counters.collisions += 1;
            let what = match hit {
                Hit::Obstacle(i) => format!("entered obstacle {}", self.obstacles[i].label),
                Hit::Seabed => format!("touched the seabed at {:.1} m", self.sim.vertical.depth),
            };
            self.log(t, format!("the vehicle {what}"));
        }
        self.samples.push(Sample {
            t,
            state: self.sim.state,
            vertical: Vertical {
                depth: self.sim.vertical.depth,
                altitude: self.sim.altitude(&self.water),
                depth_cmd,
                pitch: self.sim.vertical.pitch,
            },
            clearance: self.sim.clearance(&self.water),
        });
    }
}

/// `$OSI`, `$GPRMC`, `$C` (the compass line has no comma after its talker): for the log.
fn talker_of(line: &str) -> String {
    let body = line.strip_prefix('$').unwrap_or(line);
    if body.starts_with('C') && body[1..].starts_with(|c: char| c.is_ascii_digit() || c == '-') {
        return "$C".into();
    }
    let end = body.find([',', '*']).unwrap_or(body.len());
    format!("${}", &body[..end])
}

/// The UTC date of a Unix time \[s\] (proleptic Gregorian, as `date -u`).
pub fn utc_date(unix: f64) -> Option<RmcDate> {
    if !unix.is_finite() {
        return None;
    }
    // Howard Hinnant's civil_from_days
    let z = (unix / 86_400.0).floor() as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u8;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u8;
    let year = yoe + era * 400 + i64::from(month <= 2);
    Some(RmcDate {
        day,
        month,
        year: year.rem_euclid(100) as u8,
    })
}

#[cfg(test)]
mod tests;
