//! pSafetyEnvelope's app without the bus: hostile mail (NaN, infinities, absurd values, strings
//! for numbers, numbers for strings, bytes that are not UTF-8) on every variable it reads
//! never panics it, never breaches it, and never makes it post a number that is not finite;
//! the same navigation made good then breaches it, and a reset releases it.

use moos_lite::app::{AppContext, MoosApp, Outgoing};
use moos_lite::mission::Mission;
use moos_lite::wire::{Message, Value};
use p_safety_envelope::SafetyEnvelope;

const READ: &[&str] = &[
    "NAV_X",
    "NAV_Y",
    "NAV_DEPTH",
    "NAV_ALTITUDE",
    "NAV_HEADING",
    "NAV_SPEED",
    "DESIRED_SPEED",
    "DESIRED_HEADING",
    "DESIRED_YAWRATE",
    "DEPLOY",
    "DCF_COMPLETE",
    "ENVELOPE_RESET",
    "ENVELOPE_STATE",
];

fn hostile() -> Vec<Message> {
    let mut v = Vec::new();
    for &key in READ {
        for d in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308] {
            v.push(Message::notify(key, Value::Double(d), 0.0));
        }
        v.push(Message::notify(key, Value::from("12"), 0.0));
        v.push(Message::notify(
            key,
            Value::String(b"\xff\xfebreach".to_vec().into()),
            0.0,
        ));
        v.push(Message::notify(
            key,
            Value::from("breach,reason=x"),
            f64::NAN,
        ));
    }
    v
}

struct Run {
    app: SafetyEnvelope,
    ctx: AppContext,
    t: f64,
}

impl Run {
    fn new() -> Run {
        let m = Mission::parse(
            "ProcessConfig = pSafetyEnvelope\n{\n  region = pts={-50,-50:50,-50:50,50:-50,50}\n  predict = true\n  \
             region_margin = 2\n  max_depth = 10\n  min_altitude = 2\n  max_time = 1000\n  nav_timeout = 5\n  \
             guidance_timeout = 5\n  active_at_start = true\n}\n",
            "e.moos",
        )
        .unwrap();
        let t = 1000.0;
        let mut ctx = AppContext::new("pSafetyEnvelope", "pSafetyEnvelope", t);
        let mut app =
            SafetyEnvelope::on_startup(&mut ctx, m.block("pSafetyEnvelope").unwrap(), &m).unwrap();
        app.on_connect(&mut ctx);
        Run { app, ctx, t }
    }

    /// One tick of 0.1 s with this mail: the ENVELOPE_STATE posted, if any.
    fn tick(&mut self, mail: &[Message]) -> Option<String> {
        self.t += 0.1;
        self.ctx.set_now(self.t);
        let mail: Vec<Message> = mail
            .iter()
            .map(|m| {
                let mut m = m.clone();
                if m.time == 0.0 {
                    m.time = self.t;
                }
                m
            })
            .collect();
        self.app.on_new_mail(&mut self.ctx, &mail);
        self.app.iterate(&mut self.ctx);
        let _ = self.app.build_report(&self.ctx);
        let mut state = None;
        for o in self.ctx.take_outbox() {
            if let Outgoing::Notify { key, value, .. } = o {
                match value {
                    Value::Double(d) => assert!(d.is_finite(), "{key} = {d}"),
                    Value::String(s) if key == "ENVELOPE_STATE" => {
                        state = Some(String::from_utf8_lossy(&s).into_owned())
                    }
                    _ => {}
                }
            }
        }
        state
    }
}

fn good(depth: f64) -> Vec<Message> {
    [
        ("NAV_X", 0.0),
        ("NAV_Y", 0.0),
        ("NAV_DEPTH", depth),
        ("NAV_ALTITUDE", 20.0),
        ("NAV_HEADING", 90.0),
        ("NAV_SPEED", 1.0),
        ("DESIRED_SPEED", 1.0),
    ]
    .into_iter()
    .map(|(k, v)| Message::notify(k, Value::Double(v), 0.0))
    .collect()
}

#[test]
fn hostile_mail_never_panics_breaches_or_posts_a_non_finite_number() {
    let mut r = Run::new();
    // the start's wait for a breach latched before a restart: no state yet
    assert_eq!(r.tick(&good(1.0)), None);
    for _ in 0..20 {
        let mut mail = good(1.0);
        mail.extend(hostile());
        if let Some(s) = r.tick(&mail) {
            assert_eq!(s, "ok");
        }
    }
    assert_eq!(r.tick(&good(1.0)).as_deref(), Some("ok"));
    let warned = r.ctx.run_warnings().len();
    assert!(warned >= 5, "{:?}", r.ctx.run_warnings());
    // the same navigation, made good: a breach, latched
    assert_eq!(
        r.tick(&good(12.0)).as_deref(),
        Some("breach,reason=max_depth")
    );
    let reset = Message::notify("ENVELOPE_RESET", Value::from("true"), 0.0);
    let mut mail = good(11.0);
    mail.push(reset.clone());
    assert_eq!(r.tick(&mail).as_deref(), Some("breach,reason=max_depth"));
    assert!(
        r.ctx
            .run_warnings()
            .iter()
            .any(|(_, w)| w.starts_with("ENVELOPE_RESET refused: max_depth still holds"))
    );
    let mut mail = good(3.0);
    mail.push(reset);
    assert_eq!(r.tick(&mail).as_deref(), Some("ok"));
}
