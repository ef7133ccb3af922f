//! A mission's phases, as a plain state machine: no bus, no clock (time is a number passed in).
//!
//! ```text
//!   idle --DEPLOY--> dive --at depth--> survey --pattern done--> return --at the point--> surface --up--> hold
//!                     ^                   |  (RETURN=true, time_limit: from dive, survey,
//!                     |                   |   ascend or at_surface to return)
//!                     |     period or     v
//!                     +--- fix or ---- ascend --up--> at_surface
//!                          timeout
//!   any --MOOS_MANUAL_OVERRIDE=true--> manual --false--> back where it was
//!   any --ENVELOPE_STATE=breach--> halted --envelope ok--> idle (a new DEPLOY goes on)
//!   any --DEPLOY=false--> idle
//! ```
//!
//! Each change has a reason (`deploy`, `at_depth`, `pattern_done`, `return_requested`,
//! `return_cancelled`, `time_limit`, `period`, `new_waypoints`, `dr_error`, `at_surface`, `gps_fix`,
//! `surface_timeout`, `at_return_point`, `manual_override`, `manual_release`,
//! `envelope_breach`, `envelope_reset`, `undeployed`), posted as
//! `DCF_PHASE = <phase>, reason=<reason>`. Without a depth, a return point, a period or a DR
//! bound, a mission is what a way-point list always was: idle, survey, then hold at the end
//! (where pGuideDCF posts DCF_COMPLETE).

/// Where a mission is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Not deployed.
    Idle,
    /// Going down to the leg's depth or altitude (the vehicle makes way toward its way-point).
    Dive,
    /// Flying the way-point list (the pattern).
    Survey,
    /// Up for a fix: the lane on at `ascent_speed`, DESIRED_DEPTH 0.
    Ascend,
    /// At the surface waiting for a GPS fix: speed 0.
    AtSurface,
    /// To the return point.
    Return,
    /// The last ascent, at the end.
    Surface,
    /// At the surface at the end: speed 0, or station keeping; DCF_COMPLETE.
    Hold,
    /// MOOS_MANUAL_OVERRIDE=true: nothing is commanded.
    Manual,
    /// The safety envelope was breached: nothing is commanded.
    Halted,
}

impl Phase {
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Dive => "dive",
            Phase::Survey => "survey",
            Phase::Ascend => "ascend",
            Phase::AtSurface => "at_surface",
            Phase::Return => "return",
            Phase::Surface => "surface",
            Phase::Hold => "hold",
            Phase::Manual => "manual",
            Phase::Halted => "halted",
        }
    }

    /// Phases in which the vehicle is on its way (the guidance commands it).
    pub fn under_way(self) -> bool {
        matches!(
            self,
            Phase::Dive | Phase::Survey | Phase::Ascend | Phase::Return | Phase::Surface
        )
    }

    /// Phases a periodic surfacing, a RETURN or the time limit interrupts.
    fn interruptible(self) -> bool {
        matches!(
            self,
            Phase::Dive | Phase::Survey | Phase::Ascend | Phase::AtSurface
        )
    }
}

/// How the dead-reckoning position's error is estimated while there is no fix: it grows with
/// the time and the distance since the last one. A random walk of `drift_rate` m/√s per axis
/// has a 95 % radius of 2.45 · drift_rate · √t (the chi-square quantile of two degrees of
/// freedom, √5.99); a compass and speed log wrong by a fraction of the distance travelled add
/// `distance_fraction` · distance. The estimate is their sum plus the fix's own error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrModel {
    /// \[m/√s\] per axis.
    pub drift_rate: f64,
    /// Of the distance travelled since the fix.
    pub distance_fraction: f64,
    /// \[m\] of the fix itself.
    pub fix_error: f64,
}

/// The 95 % radius of a 2D normal's per-axis σ: √(−2 ln 0.05).
pub const RADIUS_95: f64 = 2.447_746_830_680_816;

impl DrModel {
    /// The estimated error \[m\] after `seconds` and `metres` without a fix.
    pub fn error(&self, seconds: f64, metres: f64) -> f64 {
        self.fix_error
            + RADIUS_95 * self.drift_rate * seconds.max(0.0).sqrt()
            + self.distance_fraction * metres.max(0.0)
    }
}

/// The phases' settings (pGuideDCF's keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseConfig {
    /// The list has a depth (the vehicle dives).
    pub dives: bool,
    /// A return point is configured.
    pub has_return: bool,
    /// The return goes to the surface (no surfacing for a fix on the way: it is going up).
    pub return_at_surface: bool,
    /// \[s\] after deploying: return (0: no limit).
    pub time_limit: f64,
    /// \[s\] since the last fix (or the deploy) before surfacing for one (0: never).
    pub surface_period: f64,
    /// \[s\] the longest wait for a fix at the surface.
    pub max_time_at_surface: f64,
    /// \[m\]: surface for a fix when the estimated DR error passes this (0: never).
    pub max_dr_error: f64,
    pub dr: DrModel,
    /// \[m\]: shallower than this the vehicle is at the surface.
    pub surface_depth: f64,
}

/// What a tick knows.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhaseInput {
    pub now: f64,
    pub deployed: bool,
    pub return_requested: bool,
    pub manual: bool,
    /// The envelope says breach.
    pub breached: bool,
    /// \[m\]: the navigated depth (None: not known, taken as the surface).
    pub depth: Option<f64>,
    /// The vehicle is at its leg's depth or altitude (within the dive's tolerance).
    pub at_leg_depth: bool,
    /// The survey's list is done.
    pub list_done: bool,
    /// The return point is reached.
    pub at_return_point: bool,
    /// A GPS fix came since the last tick (GPS_UPDATE_RECEIVED changed).
    pub gps_mark: bool,
    /// \[m\] travelled since the last tick.
    pub moved: f64,
    /// \[s\] since the last tick.
    pub dt: f64,
}

/// A change of phase and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseChange {
    pub from: Phase,
    pub to: Phase,
    pub reason: &'static str,
}

impl PhaseChange {
    /// DCF_PHASE's value: `<phase>, reason=<reason>`.
    pub fn post(&self) -> String {
        format!("{}, reason={}", self.to.as_str(), self.reason)
    }
}

/// The phases of one mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Phases {
    phase: Phase,
    /// When the phase began.
    since: f64,
    /// When DEPLOY began the mission.
    deployed_at: Option<f64>,
    /// Where a dive goes on to once at depth (survey, or return after a surfacing).
    after_dive: Phase,
    /// Where manual override goes back to.
    before_manual: Phase,
    /// The return was asked for (RETURN=true), not the end or the time limit.
    returning_on_request: bool,
    /// When the last fix came (or the deploy).
    last_mark: f64,
    /// \[s\] and \[m\] submerged since the last fix.
    dr_seconds: f64,
    dr_metres: f64,
    /// Fixes taken.
    fixes: u64,
    /// Why the next start from idle happens: a DEPLOY, or a new way-point list.
    start_reason: &'static str,
}

impl Default for Phases {
    fn default() -> Self {
        Phases::new()
    }
}

impl Phases {
    pub fn new() -> Phases {
        Phases {
            phase: Phase::Idle,
            since: 0.0,
            deployed_at: None,
            after_dive: Phase::Survey,
            before_manual: Phase::Idle,
            returning_on_request: false,
            last_mark: 0.0,
            dr_seconds: 0.0,
            dr_metres: 0.0,
            fixes: 0,
            start_reason: "deploy",
        }
    }

    /// A new way-point list: back to idle, so that it starts (`new_waypoints`) on the next
    /// step while deployed. The dead reckoning's estimate is kept.
    pub fn restart(&mut self, now: f64) {
        if !matches!(self.phase, Phase::Manual | Phase::Halted) {
            self.phase = Phase::Idle;
            self.since = now;
            self.start_reason = "new_waypoints";
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// When the phase began.
    pub fn since(&self) -> f64 {
        self.since
    }

    /// The estimated dead-reckoning error now \[m\].
    pub fn dr_error(&self, cfg: &PhaseConfig) -> f64 {
        if self.dr_seconds > 0.0 || self.dr_metres > 0.0 {
            cfg.dr.error(self.dr_seconds, self.dr_metres)
        } else {
            0.0
        }
    }

    /// \[s\] submerged since the last fix.
    pub fn submerged_for(&self) -> f64 {
        self.dr_seconds
    }

    /// \[s\] until the period asks for a surfacing (None: no period).
    pub fn until_surfacing(&self, cfg: &PhaseConfig, now: f64) -> Option<f64> {
        (cfg.surface_period > 0.0).then_some(cfg.surface_period - (now - self.last_mark))
    }

    /// Fixes taken since the start.
    pub fn fixes(&self) -> u64 {
        self.fixes
    }

    fn go(&mut self, to: Phase, reason: &'static str, now: f64) -> PhaseChange {
        let from = self.phase;
        self.phase = to;
        self.since = now;
        PhaseChange { from, to, reason }
    }

    /// One tick: the dead reckoning's estimate, then at most a few changes (a list without a
    /// depth goes from its end to hold in one tick). Returns the changes in order.
    pub fn step(&mut self, cfg: &PhaseConfig, i: &PhaseInput) -> Vec<PhaseChange> {
        let submerged = i.depth.is_some_and(|d| d >= cfg.surface_depth);
        if i.gps_mark {
            self.last_mark = i.now;
            self.dr_seconds = 0.0;
            self.dr_metres = 0.0;
            self.fixes += 1;
        } else if submerged {
            if i.moved.is_finite() {
                self.dr_metres += i.moved.max(0.0);
            }
            if i.dt.is_finite() {
                self.dr_seconds += i.dt.max(0.0);
            }
        }
        let mut out = Vec::new();
        for _ in 0..4 {
            match self.next(cfg, i, submerged) {
                Some(c) => out.push(c),
                None => break,
            }
        }
        out
    }

    fn next(&mut self, cfg: &PhaseConfig, i: &PhaseInput, submerged: bool) -> Option<PhaseChange> {
        let now = i.now;
        let p = self.phase;
        // the envelope first: nothing else is commanded once it is breached
        if i.breached {
            return (p != Phase::Halted).then(|| self.go(Phase::Halted, "envelope_breach", now));
        }
        if p == Phase::Halted {
            // the operator reset the envelope: a new DEPLOY goes on
            self.deployed_at = None;
            return Some(self.go(Phase::Idle, "envelope_reset", now));
        }
        if i.manual {
            if p == Phase::Manual {
                return None;
            }
            self.before_manual = p;
            return Some(self.go(Phase::Manual, "manual_override", now));
        }
        if p == Phase::Manual {
            let back = self.before_manual;
            return Some(self.go(back, "manual_release", now));
        }
        if !i.deployed {
            return (p != Phase::Idle).then(|| self.go(Phase::Idle, "undeployed", now));
        }
        let deployed_at = *self.deployed_at.get_or_insert(now);
        match p {
            Phase::Idle => {
                let reason = std::mem::replace(&mut self.start_reason, "deploy");
                // as BHV_PeriodicSurface, the first iteration counts as a mark
                self.last_mark = now;
                self.after_dive = Phase::Survey;
                if i.list_done {
                    return Some(self.end_of_pattern(cfg, now, reason));
                }
                let to = if cfg.dives && !i.at_leg_depth {
                    Phase::Dive
                } else {
                    Phase::Survey
                };
                return Some(self.go(to, reason, now));
            }
            Phase::Hold => return None,
            _ => {}
        }
        if p.interruptible() {
            if cfg.time_limit > 0.0 && now - deployed_at >= cfg.time_limit {
                self.returning_on_request = false;
                return Some(self.go_home(cfg, now, "time_limit"));
            }
            if i.return_requested {
                self.returning_on_request = true;
                return Some(self.go_home(cfg, now, "return_requested"));
            }
        }
        if p == Phase::Return && self.returning_on_request && !i.return_requested {
            self.returning_on_request = false;
            return Some(self.go(Phase::Survey, "return_cancelled", now));
        }
        match p {
            Phase::Dive if i.at_leg_depth => {
                let to = self.after_dive;
                return Some(self.go(to, "at_depth", now));
            }
            Phase::Survey if i.list_done => {
                return Some(self.end_of_pattern(cfg, now, "pattern_done"));
            }
            // (a dive that cannot reach its depth still ends with its list)
            Phase::Dive if i.list_done && self.after_dive == Phase::Survey => {
                return Some(self.end_of_pattern(cfg, now, "pattern_done"));
            }
            Phase::Dive if i.at_return_point && self.after_dive == Phase::Return => {
                return Some(self.go(Phase::Surface, "at_return_point", now));
            }
            Phase::Return if i.at_return_point => {
                return Some(self.go(Phase::Surface, "at_return_point", now));
            }
            Phase::Ascend if !submerged => {
                return Some(self.go(Phase::AtSurface, "at_surface", now));
            }
            Phase::AtSurface if i.gps_mark => {
                return Some(self.go(Phase::Dive, "gps_fix", now));
            }
            Phase::AtSurface if now - self.since >= cfg.max_time_at_surface => {
                // as BHV_PeriodicSurface: the period starts again without a fix
                self.last_mark = now;
                return Some(self.go(Phase::Dive, "surface_timeout", now));
            }
            Phase::Surface if !submerged => return Some(self.go(Phase::Hold, "at_surface", now)),
            _ => {}
        }
        // a fix is due: the period, or the DR error's bound
        let returning =
            p == Phase::Return || (p == Phase::Dive && self.after_dive == Phase::Return);
        if matches!(p, Phase::Dive | Phase::Survey | Phase::Return)
            && cfg.dives
            && submerged
            && !(returning && cfg.return_at_surface)
        {
            let reason = if cfg.surface_period > 0.0 && now - self.last_mark >= cfg.surface_period {
                Some("period")
            } else if cfg.max_dr_error > 0.0 && self.dr_error(cfg) >= cfg.max_dr_error {
                Some("dr_error")
            } else {
                None
            };
            if let Some(reason) = reason {
                self.after_dive = if p == Phase::Dive { self.after_dive } else { p };
                return Some(self.go(Phase::Ascend, reason, now));
            }
        }
        None
    }

    fn go_home(&mut self, cfg: &PhaseConfig, now: f64, reason: &'static str) -> PhaseChange {
        self.after_dive = Phase::Return;
        if cfg.has_return {
            self.go(Phase::Return, reason, now)
        } else {
            self.go(Phase::Surface, reason, now)
        }
    }

    fn end_of_pattern(&mut self, cfg: &PhaseConfig, now: f64, reason: &'static str) -> PhaseChange {
        self.returning_on_request = false;
        self.go_home(cfg, now, reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> PhaseConfig {
        PhaseConfig {
            dives: true,
            has_return: true,
            return_at_surface: false,
            time_limit: 0.0,
            surface_period: 0.0,
            max_time_at_surface: 60.0,
            max_dr_error: 0.0,
            dr: DrModel {
                drift_rate: 0.05,
                distance_fraction: 0.01,
                fix_error: 1.0,
            },
            surface_depth: 0.5,
        }
    }

    /// Runs `steps` through the machine: each a (time, input) with `now` filled in.
    fn run(
        cfg: &PhaseConfig,
        ph: &mut Phases,
        t: f64,
        i: PhaseInput,
    ) -> Vec<(Phase, &'static str)> {
        ph.step(cfg, &PhaseInput { now: t, ..i })
            .into_iter()
            .map(|c| (c.to, c.reason))
            .collect()
    }

    fn deployed(depth: f64) -> PhaseInput {
        PhaseInput {
            deployed: true,
            depth: Some(depth),
            ..PhaseInput::default()
        }
    }

    /// Deployed at 0 s, at the leg's depth (5 m) and surveying from 10 s: the phases, and
    /// the input that keeps it so.
    fn surveying(c: &PhaseConfig) -> (Phases, PhaseInput) {
        let mut ph = Phases::new();
        run(c, &mut ph, 0.0, deployed(0.0));
        let down = PhaseInput {
            at_leg_depth: true,
            ..deployed(5.0)
        };
        run(c, &mut ph, 10.0, down);
        (ph, down)
    }

    #[test]
    fn a_survey_goes_through_every_phase_in_order() {
        let c = cfg();
        let mut ph = Phases::new();
        assert_eq!(run(&c, &mut ph, 0.0, PhaseInput::default()), vec![]);
        assert_eq!(
            run(&c, &mut ph, 1.0, deployed(0.0)),
            vec![(Phase::Dive, "deploy")]
        );
        assert_eq!(run(&c, &mut ph, 2.0, deployed(2.0)), vec![]);
        let at_depth = PhaseInput {
            at_leg_depth: true,
            ..deployed(5.0)
        };
        assert_eq!(
            run(&c, &mut ph, 9.0, at_depth),
            vec![(Phase::Survey, "at_depth")]
        );
        let done = PhaseInput {
            list_done: true,
            ..at_depth
        };
        assert_eq!(
            run(&c, &mut ph, 90.0, done),
            vec![(Phase::Return, "pattern_done")]
        );
        let home = PhaseInput {
            at_return_point: true,
            ..deployed(5.0)
        };
        assert_eq!(
            run(&c, &mut ph, 120.0, home),
            vec![(Phase::Surface, "at_return_point")]
        );
        assert_eq!(run(&c, &mut ph, 121.0, deployed(3.0)), vec![]);
        assert_eq!(
            run(&c, &mut ph, 130.0, deployed(0.3)),
            vec![(Phase::Hold, "at_surface")]
        );
        assert_eq!(run(&c, &mut ph, 131.0, deployed(0.3)), vec![]);
        assert_eq!(ph.phase(), Phase::Hold);
        assert_eq!(
            run(&c, &mut ph, 140.0, PhaseInput::default()),
            vec![(Phase::Idle, "undeployed")]
        );
    }

    #[test]
    fn a_list_without_depth_or_return_point_ends_in_hold_the_tick_it_is_done() {
        let c = PhaseConfig {
            dives: false,
            has_return: false,
            ..cfg()
        };
        let mut ph = Phases::new();
        let surface = PhaseInput {
            deployed: true,
            ..PhaseInput::default()
        };
        assert_eq!(
            run(&c, &mut ph, 0.0, surface),
            vec![(Phase::Survey, "deploy")]
        );
        let done = PhaseInput {
            list_done: true,
            ..surface
        };
        assert_eq!(
            run(&c, &mut ph, 50.0, done),
            vec![
                (Phase::Surface, "pattern_done"),
                (Phase::Hold, "at_surface")
            ]
        );
    }

    #[test]
    fn the_period_brings_it_up_and_a_fix_or_the_timeout_sends_it_down_again() {
        let c = PhaseConfig {
            surface_period: 100.0,
            max_time_at_surface: 30.0,
            ..cfg()
        };
        let mut ph = Phases::new();
        run(&c, &mut ph, 0.0, deployed(0.0));
        let down = PhaseInput {
            at_leg_depth: true,
            ..deployed(5.0)
        };
        assert_eq!(
            run(&c, &mut ph, 10.0, down),
            vec![(Phase::Survey, "at_depth")]
        );
        assert_eq!(run(&c, &mut ph, 99.0, down), vec![]);
        assert_eq!(
            run(&c, &mut ph, 100.0, down),
            vec![(Phase::Ascend, "period")]
        );
        assert_eq!(run(&c, &mut ph, 105.0, deployed(2.0)), vec![]);
        assert_eq!(
            run(&c, &mut ph, 110.0, deployed(0.4)),
            vec![(Phase::AtSurface, "at_surface")]
        );
        let fix = PhaseInput {
            gps_mark: true,
            ..deployed(0.2)
        };
        assert_eq!(run(&c, &mut ph, 115.0, fix), vec![(Phase::Dive, "gps_fix")]);
        assert_eq!(ph.fixes(), 1);
        assert_eq!(
            run(&c, &mut ph, 125.0, down),
            vec![(Phase::Survey, "at_depth")]
        );
        // the period counts from the fix
        assert_eq!(run(&c, &mut ph, 214.0, down), vec![]);
        assert_eq!(
            run(&c, &mut ph, 215.0, down),
            vec![(Phase::Ascend, "period")]
        );
        run(&c, &mut ph, 220.0, deployed(0.1));
        assert_eq!(ph.phase(), Phase::AtSurface);
        // no fix: down again after max_time_at_surface, and the period counts from then
        assert_eq!(run(&c, &mut ph, 249.0, deployed(0.1)), vec![]);
        assert_eq!(
            run(&c, &mut ph, 250.0, deployed(0.1)),
            vec![(Phase::Dive, "surface_timeout")]
        );
        assert_eq!(
            run(&c, &mut ph, 255.0, down),
            vec![(Phase::Survey, "at_depth")]
        );
        assert_eq!(run(&c, &mut ph, 349.0, down), vec![]);
        assert_eq!(
            run(&c, &mut ph, 350.0, down),
            vec![(Phase::Ascend, "period")]
        );
    }

    #[test]
    fn the_dead_reckoning_bound_brings_it_up_before_the_period() {
        let c = PhaseConfig {
            surface_period: 1000.0,
            max_dr_error: 5.0,
            ..cfg()
        };
        let mut ph = Phases::new();
        run(&c, &mut ph, 0.0, deployed(0.0));
        let mut t = 0.0;
        let mut up = None;
        while t < 1000.0 {
            t += 1.0;
            let i = PhaseInput {
                at_leg_depth: true,
                moved: 1.5,
                dt: 1.0,
                ..deployed(5.0)
            };
            if run(&c, &mut ph, t, i).contains(&(Phase::Ascend, "dr_error")) {
                up = Some(t);
                break;
            }
        }
        // 1 + 2.45 * 0.05 * sqrt(t) + 0.01 * 1.5 t = 5 at t = 162.6 s
        let t = up.expect("it surfaced for the DR error");
        assert_eq!(t, 163.0);
        assert!(ph.dr_error(&c) >= 5.0);
        // a fix takes the error away
        run(&c, &mut ph, t + 20.0, deployed(0.2));
        run(
            &c,
            &mut ph,
            t + 21.0,
            PhaseInput {
                gps_mark: true,
                ..deployed(0.2)
            },
        );
        assert_eq!(ph.dr_error(&c), 0.0);
    }

    #[test]
    fn return_on_request_or_at_the_time_limit_and_a_cancelled_return_goes_back() {
        let c = PhaseConfig {
            time_limit: 300.0,
            ..cfg()
        };
        let (mut ph, down) = surveying(&c);
        let ret = PhaseInput {
            return_requested: true,
            ..down
        };
        assert_eq!(
            run(&c, &mut ph, 20.0, ret),
            vec![(Phase::Return, "return_requested")]
        );
        assert_eq!(
            run(&c, &mut ph, 30.0, down),
            vec![(Phase::Survey, "return_cancelled")]
        );
        assert_eq!(run(&c, &mut ph, 299.0, down), vec![]);
        assert_eq!(
            run(&c, &mut ph, 300.0, down),
            vec![(Phase::Return, "time_limit")]
        );
        // a time-limit return is not cancelled by RETURN=false
        assert_eq!(run(&c, &mut ph, 310.0, down), vec![]);
        // without a return point: up and hold where it is
        let c = PhaseConfig {
            has_return: false,
            ..c
        };
        let mut ph = Phases::new();
        run(&c, &mut ph, 0.0, deployed(0.0));
        assert_eq!(
            run(&c, &mut ph, 5.0, ret),
            vec![(Phase::Surface, "return_requested")]
        );
    }

    #[test]
    fn a_return_to_the_surface_does_not_stop_to_surface_for_a_fix() {
        let c = PhaseConfig {
            surface_period: 100.0,
            return_at_surface: true,
            ..cfg()
        };
        let (mut ph, down) = surveying(&c);
        let done = PhaseInput {
            list_done: true,
            ..down
        };
        assert_eq!(
            run(&c, &mut ph, 95.0, done),
            vec![(Phase::Return, "pattern_done")]
        );
        assert_eq!(run(&c, &mut ph, 150.0, deployed(3.0)), vec![]);
        // at a depth, it does
        let c = PhaseConfig {
            return_at_surface: false,
            ..c
        };
        assert_eq!(
            run(&c, &mut ph, 151.0, deployed(3.0)),
            vec![(Phase::Ascend, "period")]
        );
    }

    #[test]
    fn manual_override_and_the_envelope_take_over_from_any_phase() {
        let c = cfg();
        let (mut ph, down) = surveying(&c);
        let manual = PhaseInput {
            manual: true,
            ..down
        };
        assert_eq!(
            run(&c, &mut ph, 20.0, manual),
            vec![(Phase::Manual, "manual_override")]
        );
        assert_eq!(run(&c, &mut ph, 21.0, manual), vec![]);
        assert_eq!(
            run(&c, &mut ph, 30.0, down),
            vec![(Phase::Survey, "manual_release")]
        );
        let breach = PhaseInput {
            breached: true,
            ..manual
        };
        assert_eq!(
            run(&c, &mut ph, 40.0, breach),
            vec![(Phase::Halted, "envelope_breach")]
        );
        assert_eq!(run(&c, &mut ph, 41.0, breach), vec![]);
        // reset: idle, and the still-true DEPLOY of the caller starts it again (the caller
        // clears its DEPLOY when the envelope halts it, so that a new one is needed)
        let undeployed = PhaseInput {
            deployed: false,
            ..down
        };
        assert_eq!(
            run(&c, &mut ph, 50.0, undeployed),
            vec![(Phase::Idle, "envelope_reset")]
        );
        assert_eq!(
            run(&c, &mut ph, 60.0, down),
            vec![(Phase::Survey, "deploy")]
        );
    }
}
