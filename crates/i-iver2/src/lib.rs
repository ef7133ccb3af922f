//! iIver2: the Iver 2's front seat (OceanServer UVC, "Remote Helm" over serial) as a MOOS app.
//! It polls the front seat with `$OSD`, publishes its `$OSI` and compass lines as NAV_* in MOOS
//! units (NAV_X/NAV_Y through MOOS's own geodesy), and sends the helm's DESIRED_HEADING,
//! DESIRED_SPEED and DESIRED_DEPTH as `$OMS` while the front seat accepts them
//! (`docs/iver2.md`), unless the safety envelope (pSafetyEnvelope) is breached: then it sends
//! the envelope's safe state, whatever any DESIRED_* says (`docs/envelope.md`).
//!
//! - [`config`]: the block;
//! - [`interface`]: the state machine and the translation, plain logic;
//! - [`link`]: the serial or TCP line, reopened with back-off.

pub mod config;
pub mod interface;
pub mod link;

use std::sync::atomic::Ordering;
use std::time::Duration;

use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::{Message, Value};

pub use config::IverConfig;
pub use interface::{Interface, IverState, Output};
use link::{Link, LinkEvent};

/// Events taken from the line in one iterate at most (the rest wait for the next).
const EVENTS_PER_ITERATE: usize = 1024;

pub struct IIver2 {
    iface: Interface,
    link: Link,
    /// The line's description while open, or why it is not.
    link_text: String,
    reported_drops: u64,
    /// The MOOS time a wake is already asked for.
    wake_at: Option<f64>,
}

impl IIver2 {
    /// A new command held back by the rate limit is sent when the period ends: a wake then.
    fn schedule_wake(&mut self, ctx: &AppContext, now: f64) {
        if let Some(t) = self.iface.next_due()
            && t > now
            && self.wake_at != Some(t)
        {
            self.wake_at = Some(t);
            let wake = ctx.wake_handle();
            let wall = Duration::from_secs_f64((t - now) / ctx.time_warp());
            tokio::spawn(async move {
                tokio::time::sleep(wall).await;
                wake.notify_one();
            });
        }
    }

    fn apply(&mut self, ctx: &mut AppContext, out: Output) {
        for l in out.lines {
            if !self.link.send(l) {
                ctx.run_warning(
                    "the line to the front seat is not taking what is written: lines dropped",
                );
            }
        }
        for (k, v) in out.posts {
            ctx.notify(k, v);
        }
        for w in out.warnings {
            ctx.run_warning(w);
        }
        for e in out.events {
            ctx.event(e);
        }
    }
}

impl MoosApp for IIver2 {
    fn info() -> AppInfo {
        AppInfo {
            name: "iIver2",
            about: "The Iver 2 front seat over serial: $OSI/compass in as NAV_*, DESIRED_* out as $OMS",
            version: env!("CARGO_PKG_VERSION"),
            example: config::EXAMPLE,
            interface: config::INTERFACE,
            keys: config::KEYS,
            default_app_tick: 20.0,
        }
    }

    fn check_config(block: &Block, mission: &Mission) -> Result<(), MissionError> {
        IverConfig::from_block(block, mission).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError> {
        let cfg = IverConfig::from_block(block, mission)?;
        ctx.event(format!(
            "front seat on {} ({} baud), $OSD at {} Hz, $OMS at {} Hz",
            cfg.port, cfg.baud, cfg.request_rate, cfg.command_rate
        ));
        let link = Link::start(
            cfg.port.clone(),
            cfg.baud,
            Duration::from_secs_f64(cfg.reconnect_max),
            ctx.wake_handle(),
        );
        let mut me = IIver2 {
            link_text: format!("{}: not open yet", cfg.port),
            iface: Interface::new(cfg),
            link,
            reported_drops: 0,
            wake_at: None,
        };
        let mut out = Output::default();
        me.iface.poll(ctx.moos_time(), &mut out);
        me.apply(ctx, out);
        Ok(me)
    }

    fn iterate_on_mail(&self) -> bool {
        // a new DESIRED_* goes to the line at once, not at the next AppTick
        true
    }

    fn default_max_app_tick(&self) -> f64 {
        // mail and lines from the front seat are each answered at once, 1 ms apart at most;
        // what is sent is bounded by the line's own rates (request_rate, command_rate)
        1000.0
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        for k in [
            "DESIRED_HEADING",
            "DESIRED_SPEED",
            "DESIRED_DEPTH",
            "MOOS_MANUAL_OVERRIDE",
            "IVER_MISSION",
        ]
        .into_iter()
        .chain(p_safety_envelope::gate::SUBSCRIPTIONS)
        {
            ctx.register(k, 0.0);
        }
        // the state again for a DB that restarted
        if let Some(s) = self.iface.state() {
            ctx.notify("IVER_STATE", s.as_str());
        }
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        let now = ctx.moos_time();
        let mut out = Output::default();
        for m in mail {
            let key = m.key_str();
            match key.as_ref() {
                "DESIRED_HEADING" | "DESIRED_SPEED" | "DESIRED_DEPTH" => match m.value() {
                    Some(Value::Double(v)) => {
                        self.iface.set_desired(&key, v, now, &mut out);
                    }
                    _ => out.warnings.push(format!("{key} is not a number: ignored")),
                },
                "MOOS_MANUAL_OVERRIDE" => {
                    let on = match m.value() {
                        Some(Value::Double(v)) => v != 0.0,
                        _ => m.sval_str().trim().eq_ignore_ascii_case("true"),
                    };
                    self.iface.set_manual_override(on, now, &mut out);
                }
                "IVER_MISSION" => self.iface.mission_command(&m.sval_str(), &mut out),
                "ENVELOPE_STATE" => {
                    if m.is_double() {
                        out.warnings
                            .push("ENVELOPE_STATE is not a string: ignored".into());
                    } else {
                        self.iface.set_envelope_state(&m.sval_str(), now, &mut out);
                    }
                }
                "ENVELOPE_SPEED" | "ENVELOPE_DEPTH" | "ENVELOPE_HEADING" => {
                    let v = m.is_double().then_some(m.dval);
                    self.iface.set_envelope_value(&key, v, now, &mut out);
                }
                _ => {}
            }
        }
        self.apply(ctx, out);
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        let now = ctx.moos_time();
        let mut out = Output::default();
        for _ in 0..EVENTS_PER_ITERATE {
            let Ok(ev) = self.link.events.try_recv() else {
                break;
            };
            match ev {
                LinkEvent::Up(what) => {
                    ctx.retract_run_warning(&format!(
                        "the line to the front seat is down: {}",
                        self.link_text
                    ));
                    ctx.event(format!("line open: {what}"));
                    self.link_text = what;
                    self.iface.set_link(true, now, &mut out);
                }
                LinkEvent::Down(why) => {
                    if self.iface.link_up() {
                        ctx.event(format!("line lost: {why}; reopening"));
                    }
                    self.link_text = why;
                    ctx.run_warning(format!(
                        "the line to the front seat is down: {}",
                        self.link_text
                    ));
                    self.iface.set_link(false, now, &mut out);
                }
                LinkEvent::Line(l) => self.iface.on_line(&l, now, &mut out),
                LinkEvent::Rejected(e) => self.iface.on_rejected(&e, &mut out),
            }
        }
        self.iface.poll(now, &mut out);
        self.apply(ctx, out);
        self.schedule_wake(ctx, now);
        let drops = self.link.dropped_events.load(Ordering::Relaxed);
        if drops > self.reported_drops {
            self.reported_drops = drops;
            ctx.run_warning(
                "lines from the front seat came faster than the app read them: some were dropped",
            );
        }
    }

    fn build_report(&self, ctx: &AppContext) -> Vec<String> {
        let i = &self.iface;
        let c = &i.counts;
        let now = ctx.moos_time();
        let mut v = vec![
            format!(
                "line:   {} ({})",
                if i.link_up() { "open" } else { "closed" },
                self.link_text
            ),
            format!("state:  {}", i.state().map_or("-", |s| s.as_str())),
            format!(
                "mode:   {}",
                i.mode().map_or("not reported".to_string(), |m| format!(
                    "{} ({})",
                    m.field(),
                    m.name()
                ))
            ),
            format!(
                "data:   {}",
                i.data_age(now)
                    .map_or("none yet".to_string(), |a| format!("{a:.2} s old"))
            ),
            match i.last_command() {
                Some((t, l)) => format!("command: {l} ({:.2} s ago)", now - t),
                None => "command: none sent".into(),
            },
            format!(
                "in:     {} lines: {} $OSI, {} compass, {} $GPRMC, {} ignored, {} unexpected, {} rejected",
                c.lines_in,
                c.osi,
                c.compass,
                c.rmc,
                c.ignored,
                c.unexpected,
                c.rejected_total()
            ),
        ];
        for (k, n) in &c.rejected {
            v.push(format!("        rejected: {n} {k}"));
        }
        v.push(format!(
            "out:    {} $OSD, {} $OMS, {} mission; {} bad DESIRED_* refused; {} lines dropped",
            c.osd_sent,
            c.oms_sent,
            c.mission_sent,
            c.bad_commands,
            self.link.dropped_lines.load(Ordering::Relaxed)
        ));
        v.push(format!(
            "{}; {} $OMS of the safe state",
            i.gate().describe(now),
            c.safe_sent
        ));
        v.push(format!(
            "depth:  {} $OMS depths held at max_depth {} m; GPS {} fixes, {} void (under water)",
            c.depth_clamps,
            i.max_depth(),
            c.gps_fixes,
            c.gps_void
        ));
        v
    }
}
