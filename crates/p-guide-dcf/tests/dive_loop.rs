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
