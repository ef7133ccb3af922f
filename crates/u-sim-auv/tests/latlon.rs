//! NAV_LAT/NAV_LONG are MOOS's own: the UTM pair of `CMOOSGeodesy` about the mission's
//! LatOrigin/LongOrigin, as uSimMarine publishes them.

#![allow(clippy::result_large_err)] // moos-lite's MissionError, built once

use moos_geodesy::Geodesy;
use moos_lite::app::{AppContext, MoosApp, Outgoing};
use moos_lite::mission::{Mission, MissionError};
use moos_lite::wire::Value;
use u_sim_auv::USimAuv;

fn mission(origin: &str, start: &str) -> Mission {
    Mission::parse(
        &format!("{origin}ProcessConfig = uSimAUV\n{{\n start_pos = {start}\n}}\n"),
        "s.moos",
    )
    .unwrap()
}

fn start(m: &Mission) -> Result<(USimAuv, AppContext), MissionError> {
    let mut ctx = AppContext::new("uSimAUV", "uSimAUV", 1000.0);
    let sim = USimAuv::on_startup(&mut ctx, m.block("uSimAUV").unwrap(), m)?;
    Ok((sim, ctx))
}

/// The doubles of one iterate, by name.
fn nav(sim: &mut USimAuv, ctx: &mut AppContext) -> std::collections::HashMap<String, f64> {
    sim.iterate(ctx);
    ctx.take_outbox()
        .into_iter()
        .filter_map(|o| match o {
            Outgoing::Notify {
                key,
                value: Value::Double(d),
                ..
            } => Some((key, d)),
            _ => None,
        })
        .collect()
}

#[test]
fn nav_lat_long_are_cmoosgeodesy_utm() {
    let m = mission(
        "LatOrigin = 43.8253\nLongOrigin = -70.3304\n",
        "x=100, y=0, heading=90, speed=0",
    );
    let (mut sim, mut ctx) = start(&m).unwrap();
    let n = nav(&mut sim, &mut ctx);
    // CMOOSGeodesy::UTM2LatLong(100, 0) about this origin (shared/iver2/geodesy-vectors.json).
    assert!(
        (n["NAV_LAT"] - 43.825314472653).abs() < 1e-9,
        "{}",
        n["NAV_LAT"]
    );
    assert!(
        (n["NAV_LONG"] - -70.329156694949).abs() < 1e-9,
        "{}",
        n["NAV_LONG"]
    );
    let g = Geodesy::new(43.8253, -70.3304).unwrap();
    assert_eq!(
        g.utm_to_latlon(n["NAV_X"], n["NAV_Y"]).unwrap(),
        (n["NAV_LAT"], n["NAV_LONG"])
    );
}

#[test]
fn no_origin_no_lat_long() {
    let m = mission("", "x=0, y=0, heading=0, speed=0");
    let (mut sim, mut ctx) = start(&m).unwrap();
    let n = nav(&mut sim, &mut ctx);
    assert!(n.contains_key("NAV_X"));
    assert!(!n.contains_key("NAV_LAT") && !n.contains_key("NAV_LONG"));
}

#[test]
fn a_bad_origin_is_refused_at_its_global() {
    for (origin, key) in [
        ("LatOrigin = 95\nLongOrigin = -70\n", "LatOrigin"),
        ("LatOrigin = 43\nLongOrigin = 200\n", "LongOrigin"),
    ] {
        let m = mission(origin, "x=0, y=0, heading=0, speed=0");
        let Err(e) = start(&m) else {
            panic!("{origin:?} was accepted");
        };
        let text = e.to_string();
        assert!(text.contains(key), "{text}");
        assert!(USimAuv::check_config(m.block("uSimAUV").unwrap(), &m).is_err());
    }
}
