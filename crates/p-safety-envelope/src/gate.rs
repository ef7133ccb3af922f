//! What an actuator (iIver2, uSimAUV) obeys: the envelope's state, pure. Once
//! `ENVELOPE_STATE` starts with `breach` the gate is closed: the actuator ignores every
//! DESIRED_* (and counts them) and commands the safe state, the envelope's `ENVELOPE_SPEED`,
//! `ENVELOPE_DEPTH` and `ENVELOPE_HEADING` while they are fresh, else speed 0, depth 0 and the
//! vehicle's current heading, until `ENVELOPE_STATE = ok` is heard again.
//!
//! With `envelope_timeout` > 0, once an `ENVELOPE_STATE` has been heard, its silence for that
//! long (the envelope's process died, or the bus between them) closes the gate too, until an
//! `ENVELOPE_STATE = ok` is heard again.

use crate::envelope::{DEPTH, HEADING, SPEED, STATE};

/// The variables an actuator subscribes to.
pub const SUBSCRIPTIONS: [&str; 4] = [STATE, SPEED, DEPTH, HEADING];

/// The fastest `ENVELOPE_SPEED` taken \[m/s\]: the climb's speed is at most this.
pub const MAX_SAFE_SPEED: f64 = 3.0;
/// The deepest `ENVELOPE_DEPTH` taken \[m\].
pub const MAX_SAFE_DEPTH: f64 = 11_000.0;

/// Whether the actuator obeys the guidance or the envelope.
#[derive(Debug, Clone, PartialEq)]
pub enum GateState {
    /// DESIRED_* pass.
    Open,
    /// `ENVELOPE_STATE = breach,reason=<reason>`: the text after `breach`.
    Breach(String),
    /// No `ENVELOPE_STATE` for `envelope_timeout`.
    Silent,
}

/// A change of the gate.
#[derive(Debug, Clone, PartialEq)]
pub enum Change {
    /// Closed by a breach (its text).
    Closed(String),
    /// Closed: the envelope is silent (seconds since its last state).
    Silent(f64),
    /// `ENVELOPE_STATE = ok`: DESIRED_* pass again.
    Opened,
}

impl Change {
    /// A line for the actuator's AppCast events.
    pub fn event(&self) -> String {
        match self {
            Change::Closed(t) => format!(
                "ENVELOPE_STATE = {t}: DESIRED_* ignored, the envelope's safe state commanded"
            ),
            Change::Silent(age) => format!(
                "no ENVELOPE_STATE for {age:.1} s (envelope_timeout): the safe state commanded"
            ),
            Change::Opened => "ENVELOPE_STATE = ok: DESIRED_* pass again".into(),
        }
    }
}

/// The safe state an actuator commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeCommand {
    /// \[m/s\].
    pub speed: f64,
    /// \[m\], positive down.
    pub depth: f64,
    /// Compass deg, when known.
    pub heading: Option<f64>,
}

/// The gate's state.
#[derive(Debug, Clone)]
pub struct Gate {
    envelope_timeout: f64,
    state: GateState,
    /// When an ENVELOPE_STATE was last heard.
    heard: Option<f64>,
    /// When the gate closed.
    since: Option<f64>,
    speed: Option<(f64, f64)>,
    depth: Option<(f64, f64)>,
    heading: Option<(f64, f64)>,
    /// DESIRED_* ignored while closed.
    pub ignored: u64,
    /// ENVELOPE_* values refused (not numbers, not finite, out of range).
    pub refused: u64,
    /// Times the gate closed.
    pub closings: u64,
}

impl Gate {
    /// `envelope_timeout` \[s\], 0 = off.
    pub fn new(envelope_timeout: f64) -> Gate {
        Gate {
            envelope_timeout: if envelope_timeout.is_finite() {
                envelope_timeout.max(0.0)
            } else {
                0.0
            },
            state: GateState::Open,
            heard: None,
            since: None,
            speed: None,
            depth: None,
            heading: None,
            ignored: 0,
            refused: 0,
            closings: 0,
        }
    }

    pub fn state(&self) -> &GateState {
        &self.state
    }

    /// Whether the actuator must command the safe state (and ignore DESIRED_*).
    pub fn is_safe(&self) -> bool {
        self.state != GateState::Open
    }

    pub fn envelope_timeout(&self) -> f64 {
        self.envelope_timeout
    }

    fn close(&mut self, state: GateState, now: f64) {
        if !self.is_safe() {
            self.since = Some(now);
            self.closings += 1;
        }
        self.state = state;
    }

    /// `ENVELOPE_STATE`; Err is a run warning's text (the value not understood).
    pub fn on_state(&mut self, text: &str, now: f64) -> Result<Option<Change>, String> {
        let t = text.trim();
        if t.get(..6).is_some_and(|h| h.eq_ignore_ascii_case("breach")) {
            self.heard = Some(now);
            let what = t.to_string();
            if self.state == GateState::Breach(what.clone()) {
                return Ok(None);
            }
            self.close(GateState::Breach(what.clone()), now);
            Ok(Some(Change::Closed(what)))
        } else if t.eq_ignore_ascii_case("ok") {
            self.heard = Some(now);
            if self.is_safe() {
                self.state = GateState::Open;
                self.since = None;
                Ok(Some(Change::Opened))
            } else {
                Ok(None)
            }
        } else {
            Err("ENVELOPE_STATE not understood (ok or breach,reason=...): ignored".into())
        }
    }

    /// `ENVELOPE_SPEED`, `ENVELOPE_DEPTH` or `ENVELOPE_HEADING` (None: not a number); Err is a
    /// run warning's text.
    pub fn on_value(&mut self, key: &str, value: Option<f64>, now: f64) -> Result<(), String> {
        let bad = |g: &mut Gate, rule: &str| {
            g.refused += 1;
            Err(format!("{key} refused: {rule}"))
        };
        let Some(v) = value.filter(|v| v.is_finite()) else {
            return bad(self, "not a finite number");
        };
        match key {
            SPEED if (0.0..=MAX_SAFE_SPEED).contains(&v) => self.speed = Some((v, now)),
            SPEED => return bad(self, "beyond [0, 3] m/s"),
            DEPTH if (0.0..=MAX_SAFE_DEPTH).contains(&v) => self.depth = Some((v, now)),
            DEPTH => return bad(self, "beyond [0, 11000] m"),
            HEADING if v.abs() <= 36_000.0 => self.heading = Some((v.rem_euclid(360.0), now)),
            HEADING => return bad(self, "beyond ±36000 deg"),
            _ => {}
        }
        Ok(())
    }

    /// The envelope's silence: closes the gate after `envelope_timeout` without an
    /// `ENVELOPE_STATE`, once one has been heard.
    pub fn poll(&mut self, now: f64) -> Option<Change> {
        let heard = self.heard?;
        if self.envelope_timeout > 0.0 && now - heard > self.envelope_timeout && !self.is_safe() {
            self.close(GateState::Silent, now);
            return Some(Change::Silent(now - heard));
        }
        None
    }

    /// A DESIRED_* came while the gate is closed: counted, not obeyed.
    pub fn ignore(&mut self) {
        self.ignored += 1;
    }

    /// The safe state now: the envelope's values younger than `fresh_for` \[s\], else speed 0,
    /// depth 0 and `current_heading` (the vehicle's heading, when known). A climb's speed is
    /// never held longer than the envelope keeps sending it.
    pub fn command(&self, now: f64, fresh_for: f64, current_heading: Option<f64>) -> SafeCommand {
        let fresh = |v: Option<(f64, f64)>| v.filter(|(_, t)| now - t <= fresh_for).map(|v| v.0);
        SafeCommand {
            speed: fresh(self.speed).unwrap_or(0.0),
            depth: fresh(self.depth).unwrap_or(0.0),
            heading: fresh(self.heading).or(current_heading.filter(|h| h.is_finite())),
        }
    }

    /// A line for the actuator's AppCast.
    pub fn describe(&self, now: f64) -> String {
        let heard = self.heard.map_or("never heard".to_string(), |t| {
            format!("heard {:.1} s ago", now - t)
        });
        let timeout = if self.envelope_timeout > 0.0 {
            format!("envelope_timeout {} s", self.envelope_timeout)
        } else {
            "envelope_timeout off".into()
        };
        match &self.state {
            GateState::Open => format!(
                "envelope: ok ({heard}, {timeout}); {} DESIRED_* ignored in {} breaches",
                self.ignored, self.closings
            ),
            GateState::Breach(t) => format!(
                "envelope: {t} for {:.1} s: SAFE STATE, {} DESIRED_* ignored ({heard})",
                self.since.map_or(0.0, |s| now - s),
                self.ignored
            ),
            GateState::Silent => format!(
                "envelope: SILENT ({heard}, {timeout}): SAFE STATE, {} DESIRED_* ignored",
                self.ignored
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_breach_closes_the_gate_until_ok() {
        let mut g = Gate::new(0.0);
        assert!(!g.is_safe());
        assert_eq!(g.on_state("ok", 0.0), Ok(None));
        assert_eq!(
            g.on_state("breach,reason=region", 1.0),
            Ok(Some(Change::Closed("breach,reason=region".into())))
        );
        assert!(g.is_safe());
        assert_eq!(g.on_state("breach,reason=region", 1.1), Ok(None));
        assert!(g.on_state("maybe", 1.2).is_err());
        assert!(g.is_safe());
        // nothing heard from the envelope: stopped, at the surface, on the current heading
        assert_eq!(
            g.command(1.2, 1.0, Some(80.0)),
            SafeCommand {
                speed: 0.0,
                depth: 0.0,
                heading: Some(80.0)
            }
        );
        g.on_value(SPEED, Some(1.0), 1.3).unwrap();
        g.on_value(DEPTH, Some(0.0), 1.3).unwrap();
        g.on_value(HEADING, Some(-90.0), 1.3).unwrap();
        assert_eq!(
            g.command(1.4, 1.0, Some(80.0)),
            SafeCommand {
                speed: 1.0,
                depth: 0.0,
                heading: Some(270.0)
            }
        );
        // a climb's speed is not held once the envelope stops sending it
        assert_eq!(g.command(2.5, 1.0, Some(80.0)).speed, 0.0);
        assert_eq!(g.command(2.5, 1.0, None).heading, None);
        for (k, v) in [
            (SPEED, Some(f64::NAN)),
            (SPEED, Some(30.0)),
            (SPEED, Some(-1.0)),
            (DEPTH, Some(-1.0)),
            (DEPTH, None),
            (HEADING, Some(f64::INFINITY)),
        ] {
            assert!(g.on_value(k, v, 2.0).is_err(), "{k} {v:?}");
        }
        assert_eq!(g.refused, 6);
        g.ignore();
        assert!(g.describe(3.0).contains("SAFE STATE, 1 DESIRED_* ignored"));
        assert_eq!(g.on_state("OK", 4.0), Ok(Some(Change::Opened)));
        assert!(!g.is_safe());
        assert_eq!(g.closings, 1);
    }

    #[test]
    fn a_silent_envelope_closes_the_gate_once_it_has_been_heard() {
        let mut g = Gate::new(2.0);
        assert_eq!(g.poll(100.0), None, "never heard: nothing to miss");
        g.on_state("ok", 100.0).unwrap();
        assert_eq!(g.poll(102.0), None);
        assert_eq!(g.poll(102.5), Some(Change::Silent(2.5)));
        assert_eq!(*g.state(), GateState::Silent);
        assert_eq!(g.poll(103.0), None);
        assert_eq!(g.on_state("ok", 104.0), Ok(Some(Change::Opened)));
        // off: never
        let mut g = Gate::new(0.0);
        g.on_state("ok", 0.0).unwrap();
        assert_eq!(g.poll(1e6), None);
    }
}
