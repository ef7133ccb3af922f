//! Any mail at all, between good navigation: pGuideDCF never panics, and everything it
//! publishes stays a finite command within the vehicle's limits.

use bytes::Bytes;
use moos_lite::app::{AppContext, Outgoing};
use moos_lite::mission::Mission;
use moos_lite::wire::{Message, Value};
use p_guide_dcf::{GuideConfig, GuideCore};
use proptest::prelude::*;

/// Every variable pGuideDCF subscribes to, and the one it reads while resuming.
fn keys() -> Vec<&'static str> {
    p_guide_dcf::guide::SUBSCRIPTIONS
        .iter()
        .copied()
        .chain(["DCF_WPT_INDEX"])
        .collect()
}

/// Boxed strategies: the nested value trees of unboxed ones overflow a test thread's stack in
/// a debug build.
fn number() -> BoxedStrategy<f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(0.0),
        Just(-0.0),
        -1e12..1e12f64,
        -100.0..100.0f64,
    ]
    .boxed()
}

fn text() -> BoxedStrategy<Vec<u8>> {
    let n = || number().prop_map(|v| format!("{v}")).boxed();
    prop_oneof![
        (n(), n(), n())
            .prop_map(|(x, y, r)| format!("x={x},y={y},radius={r},label=p").into_bytes()),
        (n(), n(), n(), n(), n(), n()).prop_map(|(a, b, c, d, e, f)| {
            format!("pts={{{a},{b}:{c},{d}:{e},{f}}},label=q").into_bytes()
        }),
        (n(), n()).prop_map(|(x, y)| format!("NAME=other,X={x},Y={y},SPD=1,HDG=0").into_bytes()),
        (n(), n(), n(), n())
            .prop_map(|(a, b, c, d)| format!("pts={{{a},{b}:{c},{d}}}").into_bytes()),
        prop::collection::vec(any::<u8>(), 0..64),
        "[a-z=,{}:.0-9-]{0,40}".prop_map(String::into_bytes),
        Just(b"true".to_vec()),
        Just(b"false".to_vec()),
    ]
    .boxed()
}

fn mail() -> BoxedStrategy<Message> {
    let value = prop_oneof![
        number().prop_map(Value::Double),
        text().prop_map(|t| Value::String(Bytes::from(t))),
    ];
    (prop::sample::select(keys()), value)
        .prop_map(|(k, v)| Message::notify(Bytes::from_static(k.as_bytes()), v, 0.0))
        .boxed()
}

fn good_nav(t: f64) -> Vec<Message> {
    let x = 2.0 * t;
    [
        ("NAV_X", x),
        ("NAV_Y", 0.5),
        ("NAV_HEADING", 90.0),
        ("NAV_SPEED", 1.2),
        ("NAV_YAW_RATE", 0.0),
    ]
    .into_iter()
    .map(|(k, v)| Message::notify(Bytes::from_static(k.as_bytes()), v, 0.0))
    .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn any_mail_gives_only_finite_commands_within_limits(
        batches in prop::collection::vec(prop::collection::vec(mail(), 0..12), 1..40),
    ) {
        let m = Mission::parse(
            "ProcessConfig = pGuideDCF\n{\n waypoints = pts={40,8:80,0}\n active_at_start = true\n}\n",
            "p.moos",
        )
        .unwrap();
        let cfg = GuideConfig::from_block(m.block("pGuideDCF").unwrap(), 10.0).unwrap();
        let v_max = cfg.params.limits.v_max;
        let w_max_deg = cfg.params.limits.w_max.to_degrees();
        let mut t = 1000.0;
        let mut ctx = AppContext::new("pGuideDCF", "pGuideDCF", t);
        let mut core = GuideCore::new(cfg, "auv1".into(), t);
        core.register(&mut ctx);
        for batch in &batches {
            ctx.set_now(t);
            for msg in good_nav(t - 1000.0).iter().chain(batch) {
                core.handle_mail(&mut ctx, msg);
            }
            core.tick(&mut ctx);
            for o in ctx.take_outbox() {
                let Outgoing::Notify { key, value: Value::Double(d), .. } = o else { continue };
                prop_assert!(d.is_finite(), "{} = {}", key, d);
                match key.as_str() {
                    "DESIRED_SPEED" => prop_assert!((0.0..=v_max * 1.0001).contains(&d), "speed {}", d),
                    "DESIRED_HEADING" => prop_assert!((0.0..=360.0).contains(&d), "heading {}", d),
                    "DESIRED_YAWRATE" => prop_assert!(d.abs() <= w_max_deg * 1.0001, "yaw rate {}", d),
                    "DCF_WPT_INDEX" => prop_assert!(d >= 0.0 && d.fract() == 0.0, "index {}", d),
                    _ => {}
                }
            }
            prop_assert!(ctx.run_warnings().len() <= 64);
            t += 0.1;
        }
    }
}
