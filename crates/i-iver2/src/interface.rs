//! The front-seat interface as plain logic, no I/O: lines from the front seat and DESIRED_*
//! from the bus in, NAV_* and IVER_* posts and lines for the front seat out. Time is MOOS time,
//! passed in.
//!
//! The state machine (`IVER_STATE`):
//!
//! | state | when |
//! |---|---|
//! | `not_connected` | the line is not open |
//! | `not_providing_data` | the line is open, but no `$OSI` or compass line came for `stale_time` |
//! | `idle` | data is fresh; mode `S` (stopped) or a mode not in the table |
//! | `front_seat_in_control` | data is fresh; mode `P` (parking), `M` (manual override) or `mP` |
//! | `accepting_commands` | data is fresh; mode `N`, `A` or `W` |
//!
//! `$OMS` goes out, at most `command_rate` times a second, while all of these hold: the line is
//! open, `MOOS_MANUAL_OVERRIDE` is not true, the last mode the front seat reported accepts
//! commands (even if its data has since gone stale: that is how a helm's stop reaches a vehicle
//! whose navigation failed), a DESIRED_HEADING and a DESIRED_SPEED have come, and the newest
//! DESIRED_* is younger than `command_timeout`. Otherwise nothing is sent, and the front seat's
//! own `$OMS` timeout takes over: a stale command is never repeated.
//!
//! Manual override (`M`, `mP`) counts as the front seat in control here, where goby counts it
//! as accepting commands: a person has the vehicle, and the backseat must not fight them.
//!
//! The safety envelope (pSafetyEnvelope) has the last word: from an `ENVELOPE_STATE` that
//! starts with `breach` (or, with `envelope_timeout`, from its silence) until `ENVELOPE_STATE =
//! ok`, every DESIRED_* is ignored (counted) and dropped, and the `$OMS` carries the
//! envelope's safe state ([`p_safety_envelope::gate`]): `ENVELOPE_SPEED`, `ENVELOPE_DEPTH` and
//! `ENVELOPE_HEADING` while they are fresh (within `command_timeout`), else speed 0, depth 0
//! and the front seat's current heading. It goes out whatever the DESIRED_* did (none yet, or
//! stale), under the same line, override and mode rules. An `IVER_MISSION = stop` during a
//! breach sends `$OMSTOP` and holds every `$OMS` until the breach is over.

use std::collections::BTreeMap;

use iver2::{Compass, Mode, OmStart, OmStop, Oms, Osd, Osi, Parsed, Sentence, SentenceError};
use moos_lite::wire::Value;
use p_safety_envelope::gate::{Change, Gate};

use crate::config::{IverConfig, Projection};

/// `$OMS` lines that may go out back to back. The line carries at most `command_rate` of
/// them a second on average; a new DESIRED_* goes out at once unless the bucket is empty, so a
/// helm posting at the command rate is never held back a period by the phase of the timer.
pub const COMMAND_BURST: f64 = 2.0;

/// `IVER_STATE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IverState {
    NotConnected,
    NotProvidingData,
    Idle,
    FrontSeatInControl,
    AcceptingCommands,
}

impl IverState {
    pub fn as_str(self) -> &'static str {
        match self {
            IverState::NotConnected => "not_connected",
            IverState::NotProvidingData => "not_providing_data",
            IverState::Idle => "idle",
            IverState::FrontSeatInControl => "front_seat_in_control",
            IverState::AcceptingCommands => "accepting_commands",
        }
    }

    /// What a mode means for the backseat (see the module's table).
    pub fn of_mode(mode: Mode) -> IverState {
        match mode {
            m if m.follows_remote_helm() => IverState::AcceptingCommands,
            Mode::Parking | Mode::ManualOverride | Mode::ManualParking => {
                IverState::FrontSeatInControl
            }
            _ => IverState::Idle,
        }
    }
}

/// The kind of a rejected line, for counts and warnings.
pub fn error_kind(e: &SentenceError) -> &'static str {
    match e {
        SentenceError::Empty => "empty line",
        SentenceError::LineTooLong { .. } => "line too long",
        SentenceError::NoLeadingDollar { .. } => "no leading $",
        SentenceError::NonAscii { .. } => "non-ASCII byte",
        SentenceError::ControlCharacter { .. } => "control character",
        SentenceError::ReservedCharacter { .. } => "reserved character",
        SentenceError::MissingChecksum => "missing checksum",
        SentenceError::MalformedChecksum { .. } => "malformed checksum",
        SentenceError::BadChecksum { .. } => "bad checksum",
        SentenceError::MissingField { .. } => "missing field",
        SentenceError::NotANumber { .. } => "not a number",
        SentenceError::BadValue { .. } => "value out of range",
    }
}

/// What one call produced: lines for the front seat, posts for the bus, run warnings and
/// AppCast events.
#[derive(Debug, Default, PartialEq)]
pub struct Output {
    pub lines: Vec<String>,
    pub posts: Vec<(&'static str, Value)>,
    pub warnings: Vec<String>,
    pub events: Vec<String>,
}

impl Output {
    fn post(&mut self, key: &'static str, v: impl Into<Value>) {
        self.posts.push((key, v.into()));
    }
}

/// A DESIRED_* value and when it came.
#[derive(Debug, Clone, Copy)]
struct Desired {
    value: f64,
    time: f64,
}

/// Counts for the AppCast.
#[derive(Debug, Default, Clone)]
pub struct Counts {
    pub lines_in: u64,
    pub osi: u64,
    pub compass: u64,
    pub rmc: u64,
    /// Well-formed sentences of other talkers.
    pub ignored: u64,
    /// Sentences that are ours to send, echoed back or looped.
    pub unexpected: u64,
    pub rejected: BTreeMap<&'static str, u64>,
    pub osd_sent: u64,
    pub oms_sent: u64,
    pub mission_sent: u64,
    /// DESIRED_* values that were not finite numbers (never sent).
    pub bad_commands: u64,
    /// `$OMS` depths held at `max_depth` (a DESIRED_DEPTH deeper).
    pub depth_clamps: u64,
    /// Valid `$GPRMC` fixes, and void ones (no fix: under water).
    pub gps_fixes: u64,
    pub gps_void: u64,
    /// `$OMS` sent with the envelope's safe state.
    pub safe_sent: u64,
}

impl Counts {
    pub fn rejected_total(&self) -> u64 {
        self.rejected.values().sum()
    }
}

/// The interface's state.
#[derive(Debug)]
pub struct Interface {
    cfg: IverConfig,
    link_up: bool,
    /// MOOS time of the last `$OSI` or compass line.
    last_data: Option<f64>,
    /// When GPS_UPDATE_RECEIVED was last posted.
    last_fix: Option<f64>,
    mode: Option<Mode>,
    /// (time, true heading) of the last `$OSI`, for NAV_YAW_RATE.
    last_heading: Option<(f64, f64)>,
    heading: Option<Desired>,
    speed: Option<Desired>,
    depth: Option<Desired>,
    manual_override: bool,
    pending_mission: Option<Sentence>,
    last_osd: Option<f64>,
    last_oms: Option<f64>,
    last_command: Option<(f64, String)>,
    /// Whether the last poll was commanding (to say when it stops, and why).
    commanding: bool,
    /// The newest DESIRED_* not yet sent: it goes out when the rate allows.
    unsent: bool,
    /// The rate limit of `$OMS`: a bucket of [`COMMAND_BURST`] sends, refilled at
    /// `command_rate`, and the time it was last refilled.
    tokens: f64,
    refilled: f64,
    /// When the next poll should come (MOOS time), if sooner than the tick: a new value
    /// waiting for the rate limit.
    next_due: Option<f64>,
    state: Option<IverState>,
    /// The safety envelope's state, obeyed.
    gate: Gate,
    /// An `IVER_MISSION = stop` came during a breach: no `$OMS` until it is over.
    front_seat_stopped: bool,
    /// The safe state last computed, rounded as the line carries it (to send a change at once).
    last_safe: Option<(i64, i64, i64)>,
    pub counts: Counts,
}

impl Interface {
    pub fn new(cfg: IverConfig) -> Interface {
        let cfg_envelope_timeout = cfg.envelope_timeout;
        Interface {
            cfg,
            link_up: false,
            last_data: None,
            last_fix: None,
            mode: None,
            last_heading: None,
            heading: None,
            speed: None,
            depth: None,
            manual_override: false,
            pending_mission: None,
            last_osd: None,
            last_oms: None,
            last_command: None,
            commanding: false,
            unsent: false,
            tokens: COMMAND_BURST,
            refilled: f64::NEG_INFINITY,
            next_due: None,
            state: None,
            gate: Gate::new(cfg_envelope_timeout),
            front_seat_stopped: false,
            last_safe: None,
            counts: Counts::default(),
        }
    }

    pub fn config(&self) -> &IverConfig {
        &self.cfg
    }

    pub fn link_up(&self) -> bool {
        self.link_up
    }

    pub fn mode(&self) -> Option<Mode> {
        self.mode
    }

    /// Seconds since the last `$OSI` or compass line.
    pub fn data_age(&self, now: f64) -> Option<f64> {
        self.last_data.map(|t| now - t)
    }

    /// The last `$OMS` sent and when.
    pub fn last_command(&self) -> Option<&(f64, String)> {
        self.last_command.as_ref()
    }

    pub fn state(&self) -> Option<IverState> {
        self.state
    }

    /// The line opened or closed.
    pub fn set_link(&mut self, up: bool, now: f64, out: &mut Output) {
        if self.link_up != up {
            self.link_up = up;
            if !up {
                // a new line may lead to a front seat that restarted: nothing it said holds
                self.last_data = None;
                self.last_heading = None;
            }
            self.update_state(now, out);
        }
    }

    /// A line from the front seat.
    pub fn on_line(&mut self, line: &[u8], now: f64, out: &mut Output) {
        self.counts.lines_in += 1;
        if self.cfg.raw_traffic {
            out.post("IVER_RAW_IN", String::from_utf8_lossy(line).into_owned());
        }
        match iver2::parse(line) {
            Ok(Parsed::Sentence(Sentence::Osi(osi))) => {
                self.counts.osi += 1;
                self.on_osi(&osi, now, out);
            }
            Ok(Parsed::Sentence(Sentence::Compass(c))) => {
                self.counts.compass += 1;
                self.on_compass(&c, now, out);
            }
            Ok(Parsed::Sentence(Sentence::Rmc(rmc))) => {
                self.counts.rmc += 1;
                self.on_rmc(&rmc, now, out);
            }
            Ok(Parsed::Sentence(_)) => self.counts.unexpected += 1,
            Ok(Parsed::Ignored { .. }) => self.counts.ignored += 1,
            Err(e) => self.on_rejected(&e, out),
        }
        self.update_state(now, out);
    }

    /// \[m\]: no `$OMS` deeper.
    pub fn max_depth(&self) -> f64 {
        self.cfg.max_depth
    }

    /// A line the reader could not even cut (too long): counted like a bad line.
    pub fn on_rejected(&mut self, e: &SentenceError, out: &mut Output) {
        let kind = error_kind(e);
        *self.counts.rejected.entry(kind).or_insert(0) += 1;
        out.warnings.push(format!(
            "front seat lines rejected ({kind}); never published, counted in the AppCast"
        ));
    }

    fn on_osi(&mut self, osi: &Osi, now: f64, out: &mut Output) {
        self.last_data = Some(now);
        let mode = osi.mode();
        if self.mode != Some(mode) {
            out.events.push(format!(
                "front seat mode {} ({})",
                mode.field(),
                mode.name()
            ));
            out.post("IVER_MODE", format!("{},{}", mode.field(), mode.name()));
            self.mode = Some(mode);
        }
        let g = &self.cfg.geodesy;
        let local = match self.cfg.projection {
            Projection::Utm => g.latlon_to_local_utm(osi.lat_deg, osi.lon_deg),
            Projection::Grid => g.latlon_to_local_grid(osi.lat_deg, osi.lon_deg),
        };
        match local {
            Ok((x, y)) => {
                out.post("NAV_X", x);
                out.post("NAV_Y", y);
            }
            Err(e) => out.warnings.push(format!(
                "front seat position not converted to NAV_X/NAV_Y: {e}"
            )),
        }
        out.post("NAV_LAT", osi.lat_deg);
        out.post("NAV_LONG", osi.lon_deg);
        let heading = osi.true_heading_deg.rem_euclid(360.0);
        out.post("NAV_HEADING", heading);
        out.post("NAV_SPEED", osi.speed_mps);
        out.post("NAV_DEPTH", osi.depth_m);
        out.post("NAV_Z", -osi.depth_m);
        out.post("NAV_ALTITUDE", osi.altimeter_m);
        if let Some((t0, h0)) = self.last_heading {
            let dt = now - t0;
            if dt > 1e-6 && dt <= self.cfg.stale_time {
                // through north: the shortest turn between the two headings
                let dh = (heading - h0 + 540.0).rem_euclid(360.0) - 180.0;
                out.post("NAV_YAW_RATE", dh / dt);
            }
        }
        self.last_heading = Some((now, heading));
    }

    fn on_compass(&mut self, c: &Compass, now: f64, out: &mut Output) {
        self.last_data = Some(now);
        out.post("NAV_PITCH", c.pitch_deg.to_radians());
        out.post("NAV_ROLL", c.roll_deg.to_radians());
    }

    /// A `$GPRMC`: a valid one is a GPS fix (posted as GPS_UPDATE_RECEIVED at most once a
    /// second, the mark BHV_PeriodicSurface waits for); a void one, no fix (under water).
    fn on_rmc(&mut self, rmc: &iver2::Rmc, now: f64, out: &mut Output) {
        if rmc.status == iver2::RmcStatus::Active && rmc.lat_deg.is_some() {
            self.counts.gps_fixes += 1;
            if self.last_fix.is_none_or(|t| now - t >= 1.0) {
                self.last_fix = Some(now);
                out.post("GPS_UPDATE_RECEIVED", now);
            }
        } else {
            self.counts.gps_void += 1;
        }
    }

    /// DESIRED_HEADING, DESIRED_SPEED or DESIRED_DEPTH from the bus. A value that is not a
    /// finite number is refused (counted, warned): it never reaches the front seat.
    pub fn set_desired(&mut self, key: &str, value: f64, now: f64, out: &mut Output) -> bool {
        if !value.is_finite() {
            self.counts.bad_commands += 1;
            out.warnings.push(format!(
                "{key} is not a finite number: not sent to the front seat"
            ));
            return false;
        }
        if self.gate.is_safe() {
            self.gate.ignore();
            return false;
        }
        let d = Some(Desired { value, time: now });
        match key {
            "DESIRED_HEADING" => self.heading = d,
            "DESIRED_SPEED" => self.speed = d,
            "DESIRED_DEPTH" => self.depth = d,
            _ => return false,
        }
        self.unsent = true;
        true
    }

    /// MOOS_MANUAL_OVERRIDE.
    pub fn set_manual_override(&mut self, on: bool, now: f64, out: &mut Output) {
        if on != self.manual_override {
            self.manual_override = on;
            out.events.push(format!(
                "MOOS_MANUAL_OVERRIDE = {on}: {}",
                if on {
                    "no command is sent"
                } else {
                    "commands may go out again"
                }
            ));
            self.update_state(now, out);
        }
    }

    /// The safety envelope's gate.
    pub fn gate(&self) -> &Gate {
        &self.gate
    }

    /// The gate changed: closed, the guidance's commands are dropped (none is sent after the
    /// breach is over unless it comes again); opened, commands pass again.
    fn gate_changed(&mut self, change: Change, out: &mut Output) {
        out.events.push(change.event());
        match change {
            Change::Closed(_) | Change::Silent(_) => {
                self.heading = None;
                self.speed = None;
                self.depth = None;
                self.unsent = true;
            }
            Change::Opened => {
                self.front_seat_stopped = false;
                self.last_safe = None;
                self.unsent = false;
            }
        }
    }

    /// `ENVELOPE_STATE` from pSafetyEnvelope.
    pub fn set_envelope_state(&mut self, text: &str, now: f64, out: &mut Output) {
        match self.gate.on_state(text, now) {
            Ok(Some(c)) => self.gate_changed(c, out),
            Ok(None) => {}
            Err(w) => out.warnings.push(w),
        }
    }

    /// `ENVELOPE_SPEED`, `ENVELOPE_DEPTH` or `ENVELOPE_HEADING` (None: not a number).
    pub fn set_envelope_value(
        &mut self,
        key: &str,
        value: Option<f64>,
        now: f64,
        out: &mut Output,
    ) {
        if let Err(w) = self.gate.on_value(key, value, now) {
            out.warnings.push(w);
        }
    }

    /// The safe state now: the envelope's values while fresh, else speed 0, depth 0 and the
    /// front seat's current heading.
    fn safe_command(&self, now: f64) -> p_safety_envelope::gate::SafeCommand {
        self.gate.command(
            now,
            self.cfg.command_timeout,
            self.last_heading.map(|(_, h)| h),
        )
    }

    /// `IVER_MISSION = start,name=<mission>` or `stop`: queued for the next poll.
    pub fn mission_command(&mut self, text: &str, out: &mut Output) {
        let t = text.trim();
        if t.eq_ignore_ascii_case("stop") && self.gate.is_safe() && !self.front_seat_stopped {
            self.front_seat_stopped = true;
            out.events.push(
                "IVER_MISSION = stop during a breach: $OMSTOP, and no $OMS until ENVELOPE_STATE = ok"
                    .into(),
            );
        }
        let s = if t.eq_ignore_ascii_case("stop") {
            Some(Sentence::OmStop(OmStop::default()))
        } else if let Some(rest) = t.strip_prefix("start") {
            let name = rest
                .trim_start_matches([',', ' '])
                .strip_prefix("name=")
                .map(str::trim)
                .unwrap_or("");
            (!name.is_empty()).then(|| Sentence::OmStart(OmStart::new(name)))
        } else {
            None
        };
        match s.map(|s| s.to_line().map(|_| s)) {
            Some(Ok(s)) => self.pending_mission = Some(s),
            Some(Err(e)) => out
                .warnings
                .push(format!("IVER_MISSION `{t}` cannot be sent: {e}")),
            None => out.warnings.push(format!(
                "IVER_MISSION `{t}` not understood: write start,name=<mission> or stop"
            )),
        }
    }

    fn fresh_data(&self, now: f64) -> bool {
        self.last_data
            .is_some_and(|t| now - t <= self.cfg.stale_time)
    }

    fn compute_state(&self, now: f64) -> IverState {
        if !self.link_up {
            IverState::NotConnected
        } else if !self.fresh_data(now) {
            IverState::NotProvidingData
        } else {
            self.mode.map_or(IverState::Idle, IverState::of_mode)
        }
    }

    fn update_state(&mut self, now: f64, out: &mut Output) {
        let s = self.compute_state(now);
        if self.state != Some(s) {
            self.state = Some(s);
            out.post("IVER_STATE", s.as_str());
            out.events.push(format!("IVER_STATE = {}", s.as_str()));
        }
    }

    /// Why no command may go out now, or `None` if one may.
    fn hold_reason(&self, now: f64) -> Option<&'static str> {
        if !self.link_up {
            return Some("the line is not open");
        }
        if self.manual_override {
            return Some("MOOS_MANUAL_OVERRIDE is true");
        }
        match self.mode {
            None => return Some("the front seat has not reported its mode"),
            Some(m) if IverState::of_mode(m) != IverState::AcceptingCommands => {
                return Some("the front seat's mode does not accept commands");
            }
            _ => {}
        }
        if self.gate.is_safe() {
            if self.front_seat_stopped {
                return Some("the front seat was stopped ($OMSTOP) on a breach of the envelope");
            }
            return None;
        }
        let (Some(h), Some(s)) = (self.heading, self.speed) else {
            return Some("no DESIRED_HEADING and DESIRED_SPEED yet");
        };
        let newest = [Some(h), Some(s), self.depth]
            .into_iter()
            .flatten()
            .map(|d| d.time)
            .fold(f64::NEG_INFINITY, f64::max);
        if now - newest > self.cfg.command_timeout {
            return Some("the DESIRED_* commands are stale");
        }
        None
    }

    /// When the next poll is due (MOOS time) if sooner than the app's tick: a new DESIRED_*
    /// that the rate limit holds back goes out at the end of the period, not a tick later.
    pub fn next_due(&self) -> Option<f64> {
        self.next_due
    }

    /// The timers: the data request, a queued mission command, the state, and the command.
    pub fn poll(&mut self, now: f64, out: &mut Output) {
        self.next_due = None;
        if let Some(c) = self.gate.poll(now) {
            self.gate_changed(c, out);
        }
        if self.gate.is_safe() {
            // a change of the safe state goes out at once, like a new DESIRED_*
            let c = self.safe_command(now);
            let key = (
                (c.speed * 10.0).round() as i64,
                (c.depth * 10.0).round() as i64,
                (c.heading.unwrap_or(0.0) * 10.0).round() as i64,
            );
            if self.last_safe != Some(key) {
                self.last_safe = Some(key);
                self.unsent = true;
            }
        }
        self.update_state(now, out);
        if !self.link_up {
            self.commanding = false;
            return;
        }
        let eps = 1e-9;
        if self
            .last_osd
            .is_none_or(|t| now - t >= 1.0 / self.cfg.request_rate - eps)
        {
            self.last_osd = Some(now);
            if let Ok(l) = Osd::new(&self.cfg.request).to_line() {
                self.counts.osd_sent += 1;
                out.lines.push(l);
            }
        }
        if let Some(s) = self.pending_mission.take()
            && let Ok(l) = s.to_line()
        {
            self.counts.mission_sent += 1;
            out.events.push(format!("sent {}", l.trim_end()));
            out.lines.push(l);
        }
        match self.hold_reason(now) {
            Some(why) => {
                if self.commanding {
                    out.events.push(format!(
                        "commands stopped: {why} (the front seat's own timeout takes over)"
                    ));
                }
                self.commanding = false;
            }
            None => {
                let period = 1.0 / self.cfg.command_rate;
                if self.refilled.is_finite() {
                    self.tokens = (self.tokens
                        + (now - self.refilled).max(0.0) * self.cfg.command_rate)
                        .min(COMMAND_BURST);
                }
                self.refilled = now;
                // a new value when the bucket holds a send; the same value again once a
                // period (it keeps the front seat's own timeout from running out), but only
                // from a full bucket, so that a refresh never holds back the next new value
                let refresh = self.last_oms.is_none_or(|t| now - t >= period - eps)
                    && self.tokens >= COMMAND_BURST - eps;
                let due = self.tokens >= 1.0 - eps && (self.unsent || refresh);
                if !due && self.unsent {
                    self.next_due = Some(now + (1.0 - self.tokens) / self.cfg.command_rate);
                }
                if due {
                    let safe = self.gate.is_safe();
                    let (heading, speed, wanted) = if safe {
                        let c = self.safe_command(now);
                        // no heading known at all: speed 0, and a stopped Iver does not turn
                        (c.heading.unwrap_or(0.0), c.speed, c.depth.max(0.0))
                    } else {
                        let (h, s) = (self.heading.expect("checked"), self.speed.expect("checked"));
                        (
                            h.value,
                            s.value,
                            self.depth.map_or(self.cfg.depth, |d| d.value).max(0.0),
                        )
                    };
                    if wanted > self.cfg.max_depth {
                        self.counts.depth_clamps += 1;
                        out.warnings.push(format!(
                            "DESIRED_DEPTH beyond max_depth ({} m): {} m sent",
                            self.cfg.max_depth, self.cfg.max_depth
                        ));
                    }
                    let oms = Oms {
                        heading_deg: heading,
                        depth_m: wanted.min(self.cfg.max_depth),
                        max_pitch_deg: self.cfg.max_pitch,
                        speed_mps: speed.max(0.0),
                        timeout_s: self.cfg.oms_timeout,
                    };
                    let finite = [oms.heading_deg, oms.depth_m, oms.speed_mps]
                        .iter()
                        .all(|v| v.is_finite());
                    match oms.to_line() {
                        Ok(_) if !finite => out
                            .warnings
                            .push("command not sent: a field is not a finite number".into()),
                        Err(e) => out
                            .warnings
                            .push(format!("command not sent, it cannot be written: {e}")),
                        Ok(l) => {
                            if safe {
                                self.counts.safe_sent += 1;
                            }
                            if !self.commanding {
                                out.events.push("commanding the front seat".into());
                            }
                            self.commanding = true;
                            self.unsent = false;
                            self.tokens -= 1.0;
                            self.last_oms = Some(now);
                            self.counts.oms_sent += 1;
                            self.last_command = Some((now, l.trim_end().to_string()));
                            out.lines.push(l);
                        }
                    }
                }
            }
        }
        if self.cfg.raw_traffic {
            for l in &out.lines {
                out.posts
                    .push(("IVER_RAW_OUT", Value::from(l.trim_end().to_string())));
            }
        }
    }
}

#[cfg(test)]
mod tests;
