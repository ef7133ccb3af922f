//! The envelope: a breach of the limits latched, the safe state it commands while latched,
//! and the operator's reset. Pure: the app hands it the inputs and the time, and posts what
//! it returns.
//!
//! - A breach is latched until `ENVELOPE_RESET = true` comes while no limit is broken (a
//!   reset while one is, is refused with a run warning and the breach stays).
//! - Once per breach: `ENVELOPE_BREACH = reason=..,value=..,limit=..,x=..,y=..,depth=..,time=..`
//!   (x, y and depth left out while unknown), an event and a run warning; `IVER_MISSION =
//!   stop` with `front_seat_stop`; the region drawn red.
//! - Every tick: `ENVELOPE_STATE = ok` or `breach,reason=<reason>`, and while latched, before
//!   it, the safe state: `ENVELOPE_SPEED`, `ENVELOPE_DEPTH`, `ENVELOPE_HEADING` (and after it,
//!   on the breach's tick, `IVER_MISSION = stop`).
//! - The safe state is speed 0, depth 0 and the current heading: stopped, the positively
//!   buoyant vehicle floats up. Nearer the seabed than `climb_altitude` (with a fresh
//!   altitude) it climbs first: `climb_speed`, depth 0, the heading it had when the climb
//!   began, until the altitude is above `climb_altitude` or is no longer fresh.

use moos_lite::ivp::format_num;
use moos_lite::wire::Value;

use crate::limits::{Breach, Input, Monitor, Reason};

pub const STATE: &str = "ENVELOPE_STATE";
pub const BREACH: &str = "ENVELOPE_BREACH";
pub const SPEED: &str = "ENVELOPE_SPEED";
pub const DEPTH: &str = "ENVELOPE_DEPTH";
pub const HEADING: &str = "ENVELOPE_HEADING";
pub const RESET: &str = "ENVELOPE_RESET";

/// How the safe state is flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeParams {
    /// \[m\]: below this altitude the safe state climbs first.
    pub climb_altitude: f64,
    /// \[m/s\]: the climb's speed (the fins need way on to pitch the vehicle up).
    pub climb_speed: f64,
    /// Whether a breach also posts `IVER_MISSION = stop`.
    pub front_seat_stop: bool,
}

/// A latched breach.
#[derive(Debug, Clone, PartialEq)]
pub struct Latch {
    /// What broke (value and limit NaN when restored from the bus).
    pub breach: Breach,
    /// MOOS time of the breach (or of its restoring).
    pub since: f64,
    /// Whether it was read back from the bus at the start (the process restarted).
    pub restored: bool,
    climb_heading: Option<f64>,
}

/// The safe state's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeCommand {
    /// \[m/s\].
    pub speed: f64,
    /// \[m\].
    pub depth: f64,
    /// Compass deg, when known.
    pub heading: Option<f64>,
    pub climbing: bool,
}

/// What a call produced.
#[derive(Debug, Default, PartialEq)]
pub struct Output {
    pub posts: Vec<(&'static str, Value)>,
    pub events: Vec<String>,
    pub warnings: Vec<String>,
    /// Run warnings that no longer hold.
    pub retract: Vec<String>,
    /// The region's drawing changes (breached or not).
    pub view: bool,
}

impl Output {
    fn post(&mut self, key: &'static str, v: impl Into<Value>) {
        self.posts.push((key, v.into()));
    }
}

/// The run warning of a latched breach.
pub fn breach_warning(reason: Reason) -> String {
    format!("breach: {reason}: the safe state is commanded until ENVELOPE_RESET = true")
}

fn num(v: f64) -> String {
    format_num(v, 2)
}

/// The envelope's state.
#[derive(Debug, Clone)]
pub struct Envelope {
    monitor: Monitor,
    safe: SafeParams,
    latched: Option<Latch>,
    last: Option<SafeCommand>,
    pub breaches: u64,
    pub resets: u64,
    pub resets_refused: u64,
}

impl Envelope {
    pub fn new(monitor: Monitor, safe: SafeParams) -> Envelope {
        Envelope {
            monitor,
            safe,
            latched: None,
            last: None,
            breaches: 0,
            resets: 0,
            resets_refused: 0,
        }
    }

    pub fn monitor(&self) -> &Monitor {
        &self.monitor
    }

    pub fn safe_params(&self) -> &SafeParams {
        &self.safe
    }

    /// An input sampled at `t` (false: not taken, not finite).
    pub fn input(&mut self, input: Input, t: f64) -> bool {
        self.monitor.input(input, t)
    }

    pub fn latched(&self) -> Option<&Latch> {
        self.latched.as_ref()
    }

    /// `ok`, or `breach,reason=<reason>`.
    pub fn state_text(&self) -> String {
        match &self.latched {
            None => "ok".into(),
            Some(l) => format!("breach,reason={}", l.breach.reason),
        }
    }

    /// `reason=..,value=..,limit=..,x=..,y=..,depth=..,time=..`.
    pub fn breach_text(&self, b: &Breach, now: f64) -> String {
        let mut s = format!(
            "reason={},value={},limit={}",
            b.reason,
            num(b.value),
            num(b.limit)
        );
        if let Some((x, y)) = self.monitor.position() {
            s.push_str(&format!(",x={},y={}", num(x), num(y)));
        }
        if let Some(d) = self.monitor.depth() {
            s.push_str(&format!(",depth={}", num(d)));
        }
        s + &format!(",time={}", num(now))
    }

    fn latch(&mut self, b: Breach, now: f64, out: &mut Output) {
        self.breaches += 1;
        self.latched = Some(Latch {
            breach: b,
            since: now,
            restored: false,
            climb_heading: None,
        });
        let text = self.breach_text(&b, now);
        out.post(BREACH, text.clone());
        out.events.push(format!("BREACH {text}"));
        out.warnings.push(breach_warning(b.reason));
        if self.safe.front_seat_stop {
            out.events
                .push("IVER_MISSION = stop: the front seat takes the vehicle".into());
        }
        out.view = true;
    }

    /// The safe state now (while latched): the climb near the seabed, else stopped.
    fn safe_command(&mut self, now: f64) -> SafeCommand {
        let heading = self.monitor.heading();
        let low = self
            .monitor
            .fresh_altitude(now)
            .is_some_and(|a| a < self.safe.climb_altitude);
        let was_climbing = self.last.is_some_and(|c| c.climbing);
        let latch = self.latched.as_mut().expect("latched");
        if low {
            if !was_climbing {
                latch.climb_heading = heading;
            }
            SafeCommand {
                speed: self.safe.climb_speed,
                depth: 0.0,
                heading: latch.climb_heading.or(heading),
                climbing: true,
            }
        } else {
            SafeCommand {
                speed: 0.0,
                depth: 0.0,
                heading,
                climbing: false,
            }
        }
    }

    /// One check: a new breach is latched; while latched the safe state is posted; then the
    /// state. With `announce` false, `ENVELOPE_STATE = ok` is not posted (the start's wait for
    /// a breach latched before a restart); a breach always is.
    pub fn tick(&mut self, now: f64, announce: bool) -> Output {
        let mut out = Output::default();
        let breach = self.monitor.check(now);
        let mut new_breach = false;
        if self.latched.is_none()
            && let Some(b) = breach
        {
            self.latch(b, now, &mut out);
            new_breach = true;
        }
        if self.latched.is_some() {
            let c = self.safe_command(now);
            match (self.last.map(|l| l.climbing), c.climbing) {
                (Some(false) | None, true) => out.events.push(format!(
                    "climbing at {} m/s: the altitude is below {} m",
                    self.safe.climb_speed, self.safe.climb_altitude
                )),
                (Some(true), false) => out
                    .events
                    .push("climb over: stopped, the vehicle floats up".into()),
                _ => {}
            }
            self.last = Some(c);
            out.post(SPEED, c.speed);
            out.post(DEPTH, c.depth);
            if let Some(h) = c.heading {
                out.post(HEADING, h);
            }
        } else {
            self.last = None;
        }
        if announce || self.latched.is_some() {
            out.post(STATE, self.state_text());
        }
        if new_breach && self.safe.front_seat_stop {
            // after the state, so that iIver2 has closed its gate when the stop comes
            out.post("IVER_MISSION", "stop");
        }
        out
    }

    /// `ENVELOPE_RESET = true`: the breach released if no limit is broken now, else refused.
    pub fn reset(&mut self, now: f64) -> Output {
        let mut out = Output::default();
        let Some(l) = &self.latched else {
            out.events
                .push("ENVELOPE_RESET: nothing latched, nothing to reset".into());
            return out;
        };
        let reason = l.breach.reason;
        match self.monitor.holding(now) {
            Some(b) => {
                self.resets_refused += 1;
                out.warnings.push(format!(
                    "ENVELOPE_RESET refused: {} still holds (value {}, limit {}); the breach ({reason}) stays",
                    b.reason,
                    num(b.value),
                    num(b.limit)
                ));
            }
            None => {
                self.resets += 1;
                self.latched = None;
                self.last = None;
                self.monitor.restart(now);
                out.retract.push(breach_warning(reason));
                out.events.push(format!(
                    "ENVELOPE_RESET accepted: the breach ({reason}) is released, commands pass again"
                ));
                out.view = true;
            }
        }
        out
    }

    /// A breach latched by this envelope before it restarted (`ENVELOPE_STATE =
    /// breach,reason=..` on the bus from its earlier run): latched again.
    pub fn restore(&mut self, state: &str, now: f64) -> Output {
        let mut out = Output::default();
        let Some(rest) = state.trim().strip_prefix("breach") else {
            return out;
        };
        if self.latched.is_some() {
            return out;
        }
        let reason = rest
            .split(',')
            .find_map(|f| f.trim().strip_prefix("reason="))
            .and_then(Reason::parse)
            .unwrap_or(Reason::Region);
        self.latched = Some(Latch {
            breach: Breach {
                reason,
                value: f64::NAN,
                limit: f64::NAN,
            },
            since: now,
            restored: true,
            climb_heading: None,
        });
        out.events.push(format!(
            "a breach ({reason}) latched before this process started is restored from the bus"
        ));
        out.warnings.push(breach_warning(reason));
        out.view = true;
        out
    }

    /// The region as VIEW_POLYGON: yellow, red while breached.
    pub fn view_polygon(&self, label: &str) -> Option<String> {
        let r = self.monitor.limits().region.as_ref()?;
        let colour = if self.latched.is_some() {
            "red"
        } else {
            "yellow"
        };
        Some(format!(
            "{},label={label},edge_color={colour},vertex_color={colour},edge_size=2,vertex_size=1",
            r.spec()
        ))
    }

    /// The AppCast's lines.
    pub fn report(&self, now: f64) -> Vec<String> {
        let mut v = vec![match &self.latched {
            None => "state: ok".to_string(),
            Some(l) => format!(
                "state: BREACH, reason={} (value {}, limit {}), {:.1} s ago{}",
                l.breach.reason,
                num(l.breach.value),
                num(l.breach.limit),
                now - l.since,
                if l.restored {
                    " (restored from the bus)"
                } else {
                    ""
                }
            ),
        }];
        v.push(format!(
            "deployed: {}",
            match self.monitor.deployed_since() {
                Some(t) => format!("yes, for {:.1} s", now - t),
                None => "no (DEPLOY not true)".into(),
            }
        ));
        v.extend(self.monitor.margins(now));
        v.push(match (&self.latched, self.last) {
            (Some(_), Some(c)) => format!(
                "safe state: speed {} m/s, depth {} m, heading {}{}",
                num(c.speed),
                num(c.depth),
                c.heading.map_or("unknown".into(), |h| format!("{h:.1}")),
                if c.climbing {
                    " (climbing off the seabed)"
                } else {
                    ""
                }
            ),
            _ => format!(
                "safe state: speed 0, depth 0, the current heading; climb at {} m/s below {} m altitude{}",
                self.safe.climb_speed,
                self.safe.climb_altitude,
                if self.safe.front_seat_stop {
                    "; IVER_MISSION = stop"
                } else {
                    ""
                }
            ),
        });
        v.push(format!(
            "breaches: {}; resets: {} accepted, {} refused",
            self.breaches, self.resets, self.resets_refused
        ));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::{Limits, NavVar};
    use crate::region::parse_region;

    fn posts(out: &Output, key: &str) -> Vec<Value> {
        out.posts
            .iter()
            .filter(|(k, _)| *k == key)
            .map(|(_, v)| v.clone())
            .collect()
    }

    fn text(v: &Value) -> String {
        match v {
            Value::String(s) => String::from_utf8_lossy(s).into_owned(),
            other => panic!("{other:?}"),
        }
    }

    fn envelope(limits: Limits, front_seat_stop: bool) -> Envelope {
        let mut e = Envelope::new(
            Monitor::new(limits),
            SafeParams {
                climb_altitude: 3.0,
                climb_speed: 1.0,
                front_seat_stop,
            },
        );
        e.input(Input::Deploy(true), 0.0);
        e
    }

    fn nav(e: &mut Envelope, t: f64, vals: &[(NavVar, f64)]) {
        for &(k, v) in vals {
            e.input(Input::Nav(k, v), t);
        }
    }

    #[test]
    fn a_breach_is_latched_posted_once_and_commands_the_safe_state_every_tick() {
        let mut e = envelope(
            Limits {
                max_depth: 5.0,
                ..Limits::default()
            },
            true,
        );
        use NavVar::*;
        nav(
            &mut e,
            0.0,
            &[(X, 1.0), (Y, 2.0), (Depth, 4.0), (Heading, 90.0)],
        );
        let out = e.tick(0.1, true);
        assert_eq!(posts(&out, STATE), vec![Value::from("ok")]);
        assert!(posts(&out, SPEED).is_empty() && posts(&out, BREACH).is_empty());
        nav(&mut e, 0.2, &[(Depth, 5.5), (Heading, 93.0)]);
        let out = e.tick(0.3, true);
        assert_eq!(
            text(&posts(&out, BREACH)[0]),
            "reason=max_depth,value=5.5,limit=5,x=1,y=2,depth=5.5,time=0.3"
        );
        assert_eq!(posts(&out, "IVER_MISSION"), vec![Value::from("stop")]);
        let keys: Vec<&str> = out.posts.iter().map(|(k, _)| *k).collect();
        assert_eq!(
            keys.last(),
            Some(&"IVER_MISSION"),
            "the stop after the state"
        );
        assert_eq!(posts(&out, SPEED), vec![Value::Double(0.0)]);
        assert_eq!(posts(&out, DEPTH), vec![Value::Double(0.0)]);
        assert_eq!(posts(&out, HEADING), vec![Value::Double(93.0)]);
        // the commands come before the state, so an actuator has them when it latches
        let keys: Vec<&str> = out.posts.iter().map(|(k, _)| *k).collect();
        assert!(keys.iter().position(|k| *k == SPEED) < keys.iter().position(|k| *k == STATE));
        assert_eq!(
            posts(&out, STATE),
            vec![Value::from("breach,reason=max_depth")]
        );
        assert!(out.view && out.warnings[0].contains("max_depth"));
        assert!(e.view_polygon("auv1_envelope").is_none());
        // latched: the condition clears, the breach stays, posted once
        nav(&mut e, 0.4, &[(Depth, 1.0), (Heading, 95.0)]);
        let out = e.tick(0.5, false);
        assert!(posts(&out, BREACH).is_empty() && posts(&out, "IVER_MISSION").is_empty());
        assert_eq!(posts(&out, HEADING), vec![Value::Double(95.0)]);
        assert_eq!(
            posts(&out, STATE),
            vec![Value::from("breach,reason=max_depth")]
        );
        assert_eq!(e.breaches, 1);
    }

    #[test]
    fn near_the_seabed_it_climbs_first_on_its_heading_then_stops() {
        let mut e = envelope(
            Limits {
                min_altitude: 2.0,
                nav_timeout: 2.0,
                ..Limits::default()
            },
            false,
        );
        use NavVar::*;
        let all = |alt: f64, h: f64| {
            vec![
                (X, 0.0),
                (Y, 0.0),
                (Depth, 4.0),
                (Altitude, alt),
                (Heading, h),
            ]
        };
        nav(&mut e, 0.0, &all(1.8, 45.0));
        let out = e.tick(0.0, true);
        assert_eq!(
            posts(&out, STATE),
            vec![Value::from("breach,reason=min_altitude")]
        );
        assert_eq!(posts(&out, SPEED), vec![Value::Double(1.0)]);
        assert_eq!(posts(&out, DEPTH), vec![Value::Double(0.0)]);
        assert_eq!(posts(&out, HEADING), vec![Value::Double(45.0)]);
        // the heading is held through the climb
        nav(&mut e, 1.0, &all(2.5, 60.0));
        let out = e.tick(1.0, true);
        assert_eq!(posts(&out, SPEED), vec![Value::Double(1.0)]);
        assert_eq!(posts(&out, HEADING), vec![Value::Double(45.0)]);
        // above the climb altitude: stopped on the current heading
        nav(&mut e, 2.0, &all(3.2, 61.0));
        let out = e.tick(2.0, true);
        assert_eq!(posts(&out, SPEED), vec![Value::Double(0.0)]);
        assert_eq!(posts(&out, HEADING), vec![Value::Double(61.0)]);
        assert!(out.events.iter().any(|e| e.contains("climb over")));
        // low again, but the altitude goes stale: stopped
        nav(&mut e, 3.0, &all(2.0, 61.0));
        assert_eq!(posts(&e.tick(3.0, true), SPEED), vec![Value::Double(1.0)]);
        assert_eq!(posts(&e.tick(5.1, true), SPEED), vec![Value::Double(0.0)]);
    }

    #[test]
    fn a_reset_is_refused_while_the_condition_holds_and_releases_once_it_has_cleared() {
        let mut e = envelope(
            Limits {
                region: Some(parse_region("pts={0,0:100,0:100,50:0,50}").unwrap()),
                ..Limits::default()
            },
            false,
        );
        assert!(
            e.view_polygon("a_envelope")
                .unwrap()
                .contains("edge_color=yellow")
        );
        let out = e.reset(0.0);
        assert!(out.events[0].contains("nothing latched"));
        use NavVar::*;
        nav(&mut e, 1.0, &[(X, 50.0), (Y, 51.0)]);
        e.tick(1.0, true);
        let out = e.tick(1.5, true);
        assert_eq!(
            posts(&out, STATE),
            vec![Value::from("breach,reason=region")]
        );
        assert!(
            e.view_polygon("a_envelope")
                .unwrap()
                .contains("edge_color=red")
        );
        let out = e.reset(2.0);
        assert!(out.warnings[0].starts_with("ENVELOPE_RESET refused: region still holds"));
        assert_eq!(e.state_text(), "breach,reason=region");
        nav(&mut e, 3.0, &[(X, 50.0), (Y, 50.0)]);
        let out = e.reset(3.0);
        assert!(out.events[0].contains("accepted"), "{out:?}");
        assert_eq!(out.retract, vec![breach_warning(Reason::Region)]);
        let out = e.tick(3.1, true);
        assert_eq!(posts(&out, STATE), vec![Value::from("ok")]);
        assert!(posts(&out, SPEED).is_empty());
        assert_eq!((e.resets, e.resets_refused), (1, 1));
    }

    #[test]
    fn a_breach_on_the_bus_from_before_a_restart_is_latched_again() {
        let mut e = envelope(Limits::default(), false);
        assert!(e.restore("ok", 0.0).events.is_empty());
        let out = e.restore("breach,reason=nav_stale", 0.0);
        assert!(out.events[0].contains("restored"));
        assert_eq!(e.state_text(), "breach,reason=nav_stale");
        // nothing holds: a reset releases it
        assert!(e.reset(1.0).events[0].contains("accepted"));
        assert_eq!(e.state_text(), "ok");
        // the state is held back while the start waits, but not a breach
        assert!(posts(&e.tick(1.1, false), STATE).is_empty());
    }
}
