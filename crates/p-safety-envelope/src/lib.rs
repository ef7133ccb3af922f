//! pSafetyEnvelope: the vehicle's safety envelope, a process of its own beside the guidance,
//! so that no fault of the guidance can switch it off. It watches the navigation and the
//! guidance's commands against its limits (an operating region, with a predicted stopping
//! point; a maximum depth; a minimum altitude; a mission time; stale navigation; a silent
//! guidance), latches a breach until an operator resets it, and posts the safe state that
//! the actuators (iIver2, uSimAUV) then command instead of any DESIRED_* (`docs/envelope.md`).
//!
//! - [`region`]: the operating region, a convex polygon in MOOS-IvP's syntax;
//! - [`limits`]: the limits as pure code (inputs and a time in, a breach out);
//! - [`envelope`]: the latch, the safe state and the reset, pure;
//! - [`gate`]: what an actuator obeys, pure (iIver2 and uSimAUV use it);
//! - [`config`]: the block.

pub mod config;
pub mod envelope;
pub mod gate;
pub mod limits;
pub mod region;

use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::Message;

use config::EnvelopeConfig;
use envelope::{Envelope, Output};
use limits::{Input, Monitor, NavVar};

/// MOOS seconds the start waits for the bus's `ENVELOPE_STATE` (a breach latched before a
/// restart) before it announces `ok`.
pub const RESTORE_WAIT: f64 = 1.0;

/// The navigation read, with the bound beyond which a value is refused.
const NAV: &[(&str, NavVar, f64)] = &[
    ("NAV_X", NavVar::X, 1e7),
    ("NAV_Y", NavVar::Y, 1e7),
    ("NAV_DEPTH", NavVar::Depth, 11_000.0),
    ("NAV_ALTITUDE", NavVar::Altitude, 11_000.0),
    ("NAV_HEADING", NavVar::Heading, 36_000.0),
    ("NAV_SPEED", NavVar::Speed, 50.0),
];

const GUIDANCE: &[&str] = &["DESIRED_SPEED", "DESIRED_HEADING", "DESIRED_YAWRATE"];

pub struct SafetyEnvelope {
    env: Envelope,
    /// The start's wait for a breach latched before a restart, until this MOOS time.
    restore_until: Option<f64>,
    started: f64,
}

/// A true/false value as MOOS apps post it: a string or a double.
fn boolean(m: &Message) -> Option<bool> {
    if m.is_double() {
        return m.dval.is_finite().then_some(m.dval != 0.0);
    }
    match m.sval_str().trim().to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" | "on" => Some(true),
        "false" | "0" | "no" | "off" => Some(false),
        _ => None,
    }
}

impl SafetyEnvelope {
    fn apply(&mut self, ctx: &mut AppContext, out: Output) {
        for (k, v) in out.posts {
            ctx.notify(k, v);
        }
        for e in out.events {
            ctx.event(e);
        }
        for w in out.warnings {
            ctx.run_warning(w);
        }
        for r in out.retract {
            ctx.retract_run_warning(&r);
        }
        if out.view {
            self.post_view(ctx);
        }
    }

    fn post_view(&self, ctx: &mut AppContext) {
        let label = format!("{}_envelope", ctx.community());
        if let Some(v) = self.env.view_polygon(&label) {
            ctx.notify("VIEW_POLYGON", v);
        }
    }

    /// The sample's time: the writer's, not later than now.
    fn sample_time(m: &Message, now: f64) -> f64 {
        if m.time.is_finite() {
            m.time.min(now)
        } else {
            now
        }
    }

    fn end_restore_wait(&mut self, ctx: &mut AppContext) {
        if self.restore_until.take().is_some() {
            ctx.unregister(envelope::STATE);
        }
    }
}

impl MoosApp for SafetyEnvelope {
    fn info() -> AppInfo {
        AppInfo {
            name: "pSafetyEnvelope",
            about: "The safety envelope: region, depth, altitude, time, navigation and guidance limits; a latched safe state the actuators obey",
            version: env!("CARGO_PKG_VERSION"),
            example: config::EXAMPLE,
            interface: config::INTERFACE,
            keys: config::KEYS,
            default_app_tick: 10.0,
        }
    }

    fn check_config(block: &Block, mission: &Mission) -> Result<(), MissionError> {
        EnvelopeConfig::from_block(block, mission).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError> {
        let cfg = EnvelopeConfig::from_block(block, mission)?;
        for w in &cfg.warnings {
            ctx.config_warning(w.clone());
        }
        let now = ctx.moos_time();
        let l = &cfg.limits;
        let show = |v: f64, unit: &str| {
            if v > 0.0 {
                format!("{v} {unit}")
            } else {
                "off".into()
            }
        };
        ctx.event(format!(
            "limits: region {}{}, max_depth {}, min_altitude {}, max_time {}, nav_timeout {}, guidance_timeout {}",
            if l.region.is_some() { "on" } else { "off" },
            if l.predict {
                format!(" (predicted, margin {} m)", l.region_margin)
            } else {
                String::new()
            },
            show(l.max_depth, "m"),
            show(l.min_altitude, "m"),
            show(l.max_time, "s"),
            show(l.nav_timeout, "s"),
            show(l.guidance_timeout, "s"),
        ));
        let mut env = Envelope::new(Monitor::new(cfg.limits), cfg.safe);
        if cfg.active_at_start {
            env.input(Input::Deploy(true), now);
            ctx.event("deployed from the start (active_at_start)");
        }
        Ok(SafetyEnvelope {
            env,
            restore_until: Some(now + RESTORE_WAIT),
            started: now,
        })
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        for (k, _, _) in NAV {
            ctx.register(k, 0.0);
        }
        for k in GUIDANCE
            .iter()
            .chain(&["DEPLOY", "DCF_COMPLETE", envelope::RESET])
        {
            ctx.register(k, 0.0);
        }
        if self.restore_until.is_some() {
            ctx.register(envelope::STATE, 0.0);
        }
        self.post_view(ctx);
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        let now = ctx.moos_time();
        for m in mail {
            let key = m.key_str();
            let t = Self::sample_time(m, now);
            if let Some((_, var, max)) = NAV.iter().find(|(k, _, _)| *k == key) {
                if m.is_double() && m.dval.is_finite() && m.dval.abs() <= *max {
                    self.env.input(Input::Nav(*var, m.dval), t);
                } else {
                    ctx.run_warning(format!("{key} rejected: not a finite number within ±{max}"));
                }
                continue;
            }
            if let Some(g) = GUIDANCE.iter().find(|k| **k == key) {
                if m.is_double() && m.dval.is_finite() {
                    self.env.input(Input::Guidance(g, m.dval), t);
                } else {
                    ctx.run_warning(format!(
                        "{key} is not a finite number: it does not count as the guidance alive"
                    ));
                }
                continue;
            }
            match key.as_ref() {
                "DEPLOY" => match boolean(m) {
                    Some(on) => {
                        let was = self.env.monitor().deployed_since().is_some();
                        self.env.input(Input::Deploy(on), t);
                        if on != was {
                            ctx.event(if on {
                                "DEPLOY = true"
                            } else {
                                "DEPLOY = false"
                            });
                        }
                    }
                    None => ctx.run_warning("DEPLOY not understood (true or false): ignored"),
                },
                "DCF_COMPLETE" if boolean(m) == Some(true) && !self.env.monitor().paused() => {
                    self.env.input(Input::Complete, t);
                    ctx.event("DCF_COMPLETE: max_time and guidance_timeout paused");
                }
                "ENVELOPE_RESET" => match boolean(m) {
                    Some(true) => {
                        let out = self.env.reset(now);
                        self.apply(ctx, out);
                    }
                    Some(false) => {}
                    None => ctx.run_warning("ENVELOPE_RESET not understood (true): ignored"),
                },
                "ENVELOPE_STATE" if self.restore_until.is_some() => {
                    if m.src_str() == ctx.run_name() && m.time < self.started && !m.is_double() {
                        let out = self.env.restore(&m.sval_str(), now);
                        self.apply(ctx, out);
                    }
                    self.end_restore_wait(ctx);
                }
                _ => {}
            }
        }
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        let now = ctx.moos_time();
        if self.restore_until.is_some_and(|t| now >= t) {
            self.end_restore_wait(ctx);
        }
        let out = self.env.tick(now, self.restore_until.is_none());
        self.apply(ctx, out);
    }

    fn build_report(&self, ctx: &AppContext) -> Vec<String> {
        let now = ctx.moos_time();
        let mut v = self.env.report(now);
        if let Some(t) = self.restore_until {
            v.push(format!(
                "start: waiting {:.1} s more for a breach latched before a restart",
                t - now
            ));
        }
        v
    }

    fn on_shutdown(&mut self, ctx: &mut AppContext) {
        ctx.event(format!("stopped: {}", self.env.state_text()));
    }
}
