//! uSimAUV obeys the safety envelope (without the bus): from ENVELOPE_STATE = breach until ok
//! every DESIRED_* is ignored and the vehicle flies the envelope's safe state (stopped, depth
//! 0: it floats up; its climb while the envelope sends one), and with envelope_timeout the
//! envelope's silence is a breach too.

use moos_lite::app::{AppContext, MoosApp, Outgoing};
use moos_lite::mission::Mission;
use moos_lite::wire::{Message, Value};
use u_sim_auv::USimAuv;

fn msg(key: &'static str, v: impl Into<Value>) -> Message {
    Message::notify(key, v.into(), 0.0)
}

/// A rogue helm: full speed, 30 m down, turning.
fn rogue() -> Vec<Message> {
    vec![
        msg("DESIRED_SPEED", 2.0),
        msg("DESIRED_DEPTH", 30.0),
        msg("DESIRED_YAWRATE", 20.0),
    ]
}

struct Run {
    sim: USimAuv,
    ctx: AppContext,
    t: f64,
}

/// The last NAV_* of one tick.
#[derive(Debug, Default, Clone, Copy)]
struct Nav {
    speed: f64,
    depth: f64,
    heading: f64,
}

impl Run {
    fn new(extra: &str) -> Run {
        let m = Mission::parse(
            &format!(
                "ProcessConfig = uSimAUV\n{{\n start_pos = x=0, y=0, heading=90, speed=0\n water_depth = 50\n{extra}\n}}\n"
            ),
            "s.moos",
        )
        .unwrap();
        let t = 1000.0;
        let mut ctx = AppContext::new("uSimAUV", "uSimAUV", t);
        let mut sim = USimAuv::on_startup(&mut ctx, m.block("uSimAUV").unwrap(), &m).unwrap();
        sim.on_connect(&mut ctx);
        let subscribed: Vec<String> = ctx
            .take_outbox()
            .into_iter()
            .filter_map(|o| match o {
                Outgoing::Register { var, .. } => Some(var),
                _ => None,
            })
            .collect();
        for v in [
            "ENVELOPE_STATE",
            "ENVELOPE_SPEED",
            "ENVELOPE_DEPTH",
            "ENVELOPE_HEADING",
        ] {
            assert!(subscribed.iter().any(|s| s == v), "{v}: {subscribed:?}");
        }
        Run { sim, ctx, t }
    }

    /// `secs` of 0.05 s ticks with `mail` each tick; the navigation of the last.
    fn for_secs(&mut self, secs: f64, mail: impl Fn() -> Vec<Message>) -> Nav {
        let mut nav = Nav::default();
        for _ in 0..(secs / 0.05).round() as usize {
            self.t += 0.05;
            self.ctx.set_now(self.t);
            self.sim.on_new_mail(&mut self.ctx, &mail());
            self.sim.iterate(&mut self.ctx);
            for o in self.ctx.take_outbox() {
                if let Outgoing::Notify {
                    key,
                    value: Value::Double(d),
                    ..
                } = o
                {
                    match key.as_str() {
                        "NAV_SPEED" => nav.speed = d,
                        "NAV_DEPTH" => nav.depth = d,
                        "NAV_HEADING" => nav.heading = d,
                        _ => {}
                    }
                }
            }
        }
        nav
    }
}

#[test]
fn after_a_breach_every_desired_is_ignored_and_it_stops_and_floats_up() {
    let mut r = Run::new("");
    let before = r.for_secs(30.0, rogue);
    assert!(before.speed > 1.4 && before.depth > 5.0, "{before:?}");
    let breach = || {
        let mut m = rogue();
        m.push(msg("ENVELOPE_SPEED", 0.0));
        m.push(msg("ENVELOPE_DEPTH", 0.0));
        m.push(msg("ENVELOPE_STATE", "breach,reason=max_depth"));
        m
    };
    let stopped = r.for_secs(5.0, breach);
    assert!(stopped.speed < 0.05, "{stopped:?}");
    let later = r.for_secs(20.0, breach);
    assert!(later.speed < 0.01, "{later:?}");
    assert!(
        later.depth < stopped.depth - 0.3,
        "it floats up: {stopped:?} {later:?}"
    );
    // the heading is held: no turn, though the rogue asks for 20 deg/s
    let h = r.for_secs(5.0, breach).heading;
    assert!((h - later.heading).abs() < 0.5, "{h} {later:?}");
    let report = r.sim.build_report(&r.ctx).join("\n");
    assert!(
        report.contains("SAFE STATE") && report.contains("DESIRED_* ignored"),
        "{report}"
    );
    // ok: the helm's commands pass again
    let ok = || {
        let mut m = rogue();
        m.push(msg("ENVELOPE_STATE", "ok"));
        m
    };
    let free = r.for_secs(10.0, ok);
    assert!(free.speed > 1.4, "{free:?}");
}

#[test]
fn the_envelopes_climb_is_flown_while_it_is_sent() {
    let mut r = Run::new("");
    r.for_secs(20.0, rogue);
    let climb = || {
        vec![
            msg("DESIRED_SPEED", 0.2),
            msg("ENVELOPE_SPEED", 1.0),
            msg("ENVELOPE_DEPTH", 0.0),
            msg("ENVELOPE_HEADING", 0.0),
            msg("ENVELOPE_STATE", "breach,reason=min_altitude"),
        ]
    };
    let c = r.for_secs(20.0, climb);
    assert!((c.speed - 1.0).abs() < 0.05, "{c:?}");
    assert!(
        c.heading < 2.0 || c.heading > 358.0,
        "it steers to the envelope's heading: {c:?}"
    );
    // the envelope stops sending its speed: the vehicle stops
    let s = r.for_secs(5.0, || {
        vec![msg("ENVELOPE_STATE", "breach,reason=min_altitude")]
    });
    assert!(s.speed < 0.05, "{s:?}");
}

#[test]
fn a_silent_envelope_is_a_breach_with_envelope_timeout() {
    let mut r = Run::new("envelope_timeout = 1\ncommand_timeout = 0");
    let with_ok = || {
        let mut m = rogue();
        m.push(msg("ENVELOPE_STATE", "ok"));
        m
    };
    assert!(r.for_secs(10.0, with_ok).speed > 1.4);
    // the envelope dies; the rogue goes on
    let n = r.for_secs(5.0, rogue);
    assert!(n.speed < 0.05, "{n:?}");
    // off by default
    let mut r = Run::new("command_timeout = 0");
    r.for_secs(5.0, with_ok);
    assert!(r.for_secs(5.0, rogue).speed > 1.4);
}
