//! pGuideDCF in the water column, in a closed loop with auv-sim's simulated vehicle (the one
//! uSimAUV and the simulated front seat run), without the bus: DESIRED_DEPTH for a leg's depth
//! or altitude, rocks passed over or gone round by their tops, the limits, and the surfacing
//! that ends a dive.

mod common;

use auv_sim::{Seabed, Water};
use common::{Dive, circle, msg};
use dcf::Vec2;
use moos_lite::wire::Message;
use p_guide_dcf::GuideState;

/// A low rock (top 9 m) across the way at (20, 0), a tall one at (40, 0.5), the seabed at 15 m.
fn field() -> (Water, Vec<Message>) {
    let water = Water {
        obstacles: vec![circle(20.0, 0.0, 3.0), circle(40.0, 0.5, 2.0)],
        tops: vec![Some(9.0), None],
        seabed: Some(Seabed::Flat(15.0)),
    };
    let given = vec![
        msg("GIVEN_OBSTACLE", "x=20,y=0,radius=3,label=low,top_depth=9"),
        msg("GIVEN_OBSTACLE", "x=40,y=0.5,radius=2,label=tall"),
    ];
    (water, given)
}

#[test]
fn it_dives_passes_over_a_low_rock_goes_round_a_tall_one_and_surfaces_at_the_end() {
    let (water, given) = field();
    let mut d = Dive::new(
        "waypoints = pts={60,0}, depth=5\nactive_at_start = true\nresume = false",
        water,
        Vec2::new(0.0, 0.0),
    );
    d.run(200.0, &given);
    assert_eq!(d.core.state(), GuideState::Complete, "at {:?}", d.sim.state);
    // over the low rock's footprint at 5 m (its top at 9 m is below the band, 4 to 6 m)
    assert!(
        d.nearest(Vec2::new(20.0, 0.0)) < 3.0,
        "went round the low rock"
    );
    let over: Vec<_> = d
        .track
        .iter()
        .filter(|(_, p, _, _)| (p - Vec2::new(20.0, 0.0)).norm() < 3.0)
        .collect();
    assert!(
        over.iter()
            .all(|(_, _, z, a)| *z < 9.0 && a.is_some_and(|a| a > 2.0))
    );
    // round the tall one
    assert!(d.nearest(Vec2::new(40.0, 0.5)) > 2.0 + 0.5);
    // the depth it held between the rocks, and the end at the surface
    let mid: Vec<f64> = d
        .track
        .iter()
        .filter(|(_, p, _, _)| p.x > 25.0 && p.x < 35.0)
        .map(|(_, _, z, _)| *z)
        .collect();
    assert!(
        !mid.is_empty() && mid.iter().all(|z| (z - 5.0).abs() < 0.3),
        "{mid:?}"
    );
    let (_, _, z_end, _) = *d.track.last().unwrap();
    assert!(z_end < 0.5, "DCF_COMPLETE at {z_end} m");
    assert!(d.depth_cmds.iter().all(|c| (0.0..=100.0).contains(c)));
    assert_eq!(
        d.depth_cmds.last(),
        Some(&0.0),
        "surfacing: DESIRED_DEPTH 0"
    );
}

#[test]
fn with_every_rock_full_height_it_goes_round_the_low_one_too() {
    let (water, given) = field();
    let mut d = Dive::new(
        "waypoints = pts={60,0}, depth=5\nactive_at_start = true\nresume = false\ndepth_band = false",
        water,
        Vec2::new(0.0, 0.0),
    );
    d.run(200.0, &given);
    assert_eq!(d.core.state(), GuideState::Complete);
    assert!(
        d.nearest(Vec2::new(20.0, 0.0)) > 3.0 + 0.5,
        "over the low rock"
    );
}

/// A rock whose top (6 m) reaches the band at 5 m, with room over it for the minimum
/// altitude, across the way; the tall one behind it.
fn ledge_field() -> (Water, Vec<Message>) {
    let water = Water {
        obstacles: vec![circle(20.0, 0.0, 3.0), circle(40.0, 0.5, 2.0)],
        tops: vec![Some(6.0), None],
        seabed: Some(Seabed::Flat(15.0)),
    };
    let given = vec![
        msg(
            "GIVEN_OBSTACLE",
            "x=20,y=0,radius=3,label=ledge,top_depth=6",
        ),
        msg("GIVEN_OBSTACLE", "x=40,y=0.5,radius=2,label=tall"),
    ];
    (water, given)
}

#[test]
fn the_r3_law_climbs_over_a_rock_the_depth_band_goes_round_and_comes_back_down() {
    let (water, given) = ledge_field();
    let body = "waypoints = pts={60,0}, depth=5\nactive_at_start = true\nresume = false";
    // the depth band: the ledge reaches the band (4 to 7 m), so it is gone round
    let mut band = Dive::new(body, water.clone(), Vec2::new(0.0, 0.0));
    band.run(200.0, &given);
    assert_eq!(band.core.state(), GuideState::Complete);
    assert!(
        band.nearest(Vec2::new(20.0, 0.0)) > 3.0,
        "the band went over the ledge"
    );
    // the R³ law: over it, 2 m above its top at least, then back to 5 m and round the tall one
    let mut r3 = Dive::new(&format!("{body}\nr3 = true"), water, Vec2::new(0.0, 0.0));
    r3.run(200.0, &given);
    assert_eq!(
        r3.core.state(),
        GuideState::Complete,
        "at {:?}",
        r3.sim.state
    );
    assert!(
        r3.nearest(Vec2::new(20.0, 0.0)) < 3.0,
        "went round the ledge"
    );
    let over: Vec<_> = r3
        .track
        .iter()
        .filter(|(_, p, _, _)| (p - Vec2::new(20.0, 0.0)).norm() < 3.0)
        .collect();
    assert!(!over.is_empty());
    assert!(
        over.iter().all(|(_, _, z, _)| 6.0 - z >= 2.0),
        "least height over the top {:.2} m",
        over.iter()
            .map(|(_, _, z, _)| 6.0 - z)
            .fold(f64::INFINITY, f64::min)
    );
    assert!(
        r3.nearest(Vec2::new(40.0, 0.5)) > 2.0 + 0.5,
        "over the tall one"
    );
    let near_tall: Vec<f64> = r3
        .track
        .iter()
        .filter(|(_, p, _, _)| p.x > 36.0 && p.x < 44.0)
        .map(|(_, _, z, _)| *z)
        .collect();
    assert!(
        !near_tall.is_empty() && near_tall.iter().all(|z| (z - 5.0).abs() < 0.5),
        "back at its leg's depth: {near_tall:?}"
    );
    assert!(r3.core.r3_clamps().ceiling > 0);
    assert!(
        r3.depth_cmds
            .iter()
            .all(|c| c.is_finite() && (0.0..=100.0).contains(c))
    );
    // and sooner than going round
    let (t_band, t_r3) = (band.complete_at.unwrap(), r3.complete_at.unwrap());
    assert!(t_r3 < t_band, "{t_r3} s against {t_band} s");
}

#[test]
fn at_an_altitude_it_follows_a_sloping_seabed_and_never_comes_closer_than_its_limit() {
    // 8 m at the start, shoaling 0.1 m per metre east: 4 m deep at x = 40
    let water = Water {
        obstacles: vec![],
        tops: vec![],
        seabed: Some(Seabed::Plane {
            depth: 8.0,
            slope: Vec2::new(-0.1, 0.0),
        }),
    };
    let mut d = Dive::new(
        "waypoints = pts={40,0}, altitude=3\nactive_at_start = true\nresume = false\nmin_altitude = 2",
        water,
        Vec2::new(0.0, 0.0),
    );
    d.run(200.0, &[]);
    assert_eq!(d.core.state(), GuideState::Complete);
    let least = d
        .track
        .iter()
        .filter_map(|(_, _, _, a)| *a)
        .fold(f64::INFINITY, f64::min);
    assert!(least >= 2.0 - 0.05, "least altitude {least}");
    // once down, within 0.5 m of 3 m above the bottom along the slope
    let along: Vec<f64> = d
        .track
        .iter()
        .filter(|(_, p, _, _)| p.x > 15.0 && p.x < 35.0)
        .filter_map(|(_, _, _, a)| *a)
        .collect();
    assert!(!along.is_empty());
    assert!(along.iter().all(|a| (a - 3.0).abs() < 0.5), "{along:?}");
}

#[test]
fn the_limits_hold_and_are_counted_and_nonsense_never_reaches_the_depth_command() {
    let water = Water {
        obstacles: vec![],
        tops: vec![],
        seabed: Some(Seabed::Flat(40.0)),
    };
    let mut d = Dive::new(
        "waypoints = pts={200,0}, depth=150\nactive_at_start = true\nresume = false\nmax_depth = 20",
        water,
        Vec2::new(0.0, 0.0),
    );
    let junk = [
        msg("NAV_DEPTH", f64::NAN),
        msg("NAV_ALTITUDE", f64::INFINITY),
        msg("NAV_DEPTH", 1e9),
    ];
    for _ in 0..300 {
        d.tick(&junk);
    }
    assert!(d.depth_cmds.iter().all(|c| (0.0..=20.0).contains(c)));
    assert_eq!(d.depth_cmds.last(), Some(&20.0));
    let (_, _, clamps) = d.core.depth_command();
    assert!(clamps.max_depth >= 299, "{clamps:?}");
    // DCF_WAYPOINTS with a depth per vertex (z)
    d.core
        .handle_mail(&mut d.ctx, &msg("DCF_WAYPOINTS", "pts={50,0,3:100,0,12}"));
    for _ in 0..20 {
        d.tick(&[]);
    }
    assert_eq!(d.depth_cmds.last(), Some(&3.0));
}
