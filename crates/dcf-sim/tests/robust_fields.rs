//! The robust profile on 300 seeded random cluttered fields: at least 99 % of
//! the solvable fields reached, zero collisions, no sustained oscillation of
//! the yaw-rate command at the sample rate. The paper profile on the same
//! fields shows that they are hard.
use dcf::Profile;
use dcf_sim::fields::{evaluate, field, solvable};

const FIELDS: usize = 300;
const SEED: u64 = 1;
/// Stated threshold: success rate over the solvable fields.
const MIN_SUCCESS: f64 = 0.99;

#[test]
fn robust_profile_clears_random_cluttered_fields() {
    let robust = evaluate(FIELDS, SEED, Profile::Robust, |_| {}).unwrap();
    eprintln!("{robust}");
    assert!(
        robust.solvable >= FIELDS * 9 / 10,
        "the generator should make mostly solvable fields"
    );
    assert_eq!(robust.collided, 0, "robust collided: {robust}");
    assert!(
        robust.success_rate() >= MIN_SUCCESS,
        "robust success below {MIN_SUCCESS}: {robust}"
    );
    assert!(
        robust.max_chatter_run <= 3,
        "yaw-rate command oscillates at the sample rate: {robust}"
    );

    let paper = evaluate(FIELDS, SEED, Profile::Paper, |_| {}).unwrap();
    eprintln!("{paper}");
    assert!(paper.collided > 0 && paper.success_rate() < robust.success_rate());
}

#[test]
fn fields_are_seeded_and_varied() {
    assert_eq!(field(SEED, 7), field(SEED, 7));
    assert_ne!(field(SEED, 7), field(SEED, 8));
    assert_ne!(field(SEED, 7), field(SEED + 1, 7));
    // A wall across the whole water-space is not solvable.
    let mut wall = field(SEED, 0);
    wall.obstacles = (0..40)
        .map(|k| dcf_sim::scenario::ObstacleSpec {
            obstacle: dcf::Obstacle::Circle(
                dcf::Circle::new(dcf::Vec2::new(40.0, -20.0 + 2.5 * k as f64), 2.0).unwrap(),
            ),
            label: None,
            top_depth: None,
        })
        .collect();
    assert!(!solvable(&wall));
    assert!(solvable(&field(SEED, 0)) || solvable(&field(SEED, 1)));
}

/// The lower bound and the smoothness figures on a few fields: every success takes at least
/// the drive the bound says (a strict bound), the ratio to the full bound (turn, then drive)
/// stays near or above 1, and the smoothness figures are counted.
#[test]
fn lower_bound_ratios_and_smoothness_are_measured() {
    use dcf_sim::fields::{FieldOptions, evaluate_with};
    let opts = FieldOptions {
        margin: None,
        lower_bound: true,
        ..Default::default()
    };
    let st = evaluate_with(12, SEED, Profile::Robust, opts, |_| {}).unwrap();
    eprintln!("{st}");
    assert_eq!(st.succeeded, st.solvable, "{st}");
    assert!(st.mean_drive_ratio >= 1.0, "{st}");
    assert!(
        st.mean_lb_ratio > 1.0 && st.mean_lb_ratio < st.mean_drive_ratio,
        "{st}"
    );
    assert!(
        st.lb_ratio_range.0 > 0.9 && st.lb_ratio_range.1 < 4.0,
        "{st}"
    );
    assert!(
        st.mean_yaw_change_per_m > 0.0 && st.mean_sign_changes > 0.0,
        "{st}"
    );
    assert!(st.min_clearance > 0.0 && st.margin == 1.0, "{st}");
    // a wider margin is kept (to within the turn's overshoot) and counted
    let wide = evaluate_with(
        12,
        SEED,
        Profile::Robust,
        FieldOptions {
            margin: Some(2.0),
            ..Default::default()
        },
        |_| {},
    )
    .unwrap();
    assert!(wide.min_clearance > 1.8, "{wide}");
    assert_eq!(wide.mean_lb_ratio, 0.0, "no bound computed: {wide}");
}

/// The dense family: 25 to 40 obstacles, at least 2.5 m apart (bounding circles), seeded; the
/// robust profile crosses its first fields without collision and keeps the margin.
#[test]
fn dense_family_is_dense_and_crossed() {
    use dcf_sim::fields::{
        DENSE_MIN_GAP, Family, FieldOptions, dense_field, evaluate_with, field_of,
    };
    for i in 0..50 {
        let f = dense_field(SEED, i);
        assert!(
            (25..=40).contains(&f.obstacles.len()),
            "field {i}: {}",
            f.obstacles.len()
        );
        for (a, oa) in f.obstacles.iter().enumerate() {
            for ob in &f.obstacles[a + 1..] {
                let (p, q) = (&oa.obstacle, &ob.obstacle);
                let gap = (p.location() - q.location()).norm()
                    - p.bounding_radius()
                    - q.bounding_radius();
                assert!(gap >= DENSE_MIN_GAP - 1e-9, "field {i}: gap {gap}");
            }
        }
    }
    assert_eq!(field_of(Family::Dense, SEED, 3), dense_field(SEED, 3));
    assert_ne!(dense_field(SEED, 3), dense_field(SEED, 4));
    let opts = FieldOptions {
        family: Family::Dense,
        ..Default::default()
    };
    let st = evaluate_with(12, SEED, Profile::Robust, opts, |_| {}).unwrap();
    eprintln!("{st}");
    assert!(st.solvable >= 10, "{st}");
    assert_eq!(st.collided, 0, "{st}");
    assert_eq!(st.succeeded, st.solvable, "{st}");
    assert!(
        st.below_margin.is_empty() && st.min_clearance >= 1.0,
        "{st}"
    );
}

/// The heading interface: the vehicle's own heading loop follows the heading command. With the
/// feed-forward of the planned turn and exact navigation, the loop turns at exactly the
/// commanded yaw rate, so the runs are the yaw-rate runs (to rounding); without it, the loop steers to φ_c
/// and the runs differ, still without collision.
#[test]
fn heading_interface_through_a_heading_loop() {
    use dcf_sim::fields::{FieldOptions, evaluate_with};
    let run = |heading_gain, no_feedforward| {
        let opts = FieldOptions {
            heading_gain,
            no_feedforward,
            ..Default::default()
        };
        evaluate_with(8, SEED, Profile::Robust, opts, |_| {}).unwrap()
    };
    let (yaw, ff, plain) = (
        run(None, false),
        run(Some(1.0), false),
        run(Some(1.0), true),
    );
    eprintln!("{yaw}\n{ff}\n{plain}");
    assert_eq!(ff.mean_t_reach, yaw.mean_t_reach, "{ff}");
    // the same runs up to rounding (φ + ω/k, wrapped, then k·wrap(· − φ))
    assert!((ff.min_clearance - yaw.min_clearance).abs() < 1e-6, "{ff}");
    assert!(ff.interface.starts_with("heading"), "{ff}");
    assert_ne!(plain.mean_t_reach, yaw.mean_t_reach, "{plain}");
    assert_eq!(plain.collided, 0, "{plain}");
    assert_eq!(plain.succeeded, plain.solvable, "{plain}");
}

/// Every obstacle given in advance (a map, as pHelmIvP is given them): on dense fields in a
/// current of 0.2 m/s with navigation noise, the robust law follows its planned route to the
/// way-point, arrives sooner than with its sonar alone, and still collides nowhere.
#[test]
fn a_given_map_is_planned_through() {
    use dcf_sim::fields::{Family, FieldOptions, evaluate_with};
    let run = |given_map| {
        let opts = FieldOptions {
            family: Family::Dense,
            lower_bound: true,
            given_map,
            disturbance: auv_sim::DisturbanceParams {
                current: dcf::Vec2::new(0.2, 0.0),
                current_sigma: 0.05,
                position_sigma: 0.3,
                heading_sigma_deg: 1.0,
                seed: 5,
                ..Default::default()
            },
            ..Default::default()
        };
        evaluate_with(24, SEED, Profile::Robust, opts, |_| {}).unwrap()
    };
    let (sonar, map) = (run(false), run(true));
    eprintln!("{sonar}\n{map}");
    assert!(map.interface.ends_with("map given"), "{map}");
    assert_eq!(map.collided, 0, "{map}");
    assert_eq!(map.succeeded, map.solvable, "{map}");
    assert!(
        map.mean_lb_ratio < 0.97 * sonar.mean_lb_ratio,
        "{map}\nagainst\n{sonar}"
    );
}

/// In a current of 0.3 m/s across the way with navigation noise, the robust law estimates the
/// current (dcf::current) and steers and checks its rays along the ground track: no collision.
#[test]
fn robust_profile_keeps_clear_in_a_current() {
    use dcf_sim::fields::{FieldOptions, evaluate_with};
    let opts = FieldOptions {
        disturbance: auv_sim::DisturbanceParams {
            current: dcf::Vec2::new(0.0, 0.3),
            current_sigma: 0.05,
            position_sigma: 0.3,
            heading_sigma_deg: 1.0,
            seed: 11,
            ..Default::default()
        },
        ..Default::default()
    };
    let st = evaluate_with(20, SEED, Profile::Robust, opts, |_| {}).unwrap();
    eprintln!("{st}");
    assert_eq!(st.collided, 0, "{st}");
    assert!(st.succeeded + 1 >= st.solvable, "{st}");
}

/// One obstacle beside the way and a current of 0.4 m/s across it, toward the obstacle: with
/// the current estimated the vehicle crabs along its way and keeps its margin; told to ignore
/// the current (`guidance.estimate_current = false`), it is set off its way, keeps re-aiming,
/// and arrives more than 10 % later on a longer path.
#[test]
fn the_current_estimate_crabs_along_the_way() {
    let run = |estimate: bool| {
        let text = format!(
            r#"{{"name": "cross-current", "profile": "robust", "t_max": 80,
              "obstacles": [{{"type": "circle", "center": [25, -3.2], "radius": 2}}],
              "vehicles": [{{"start": [0, 0], "heading_deg": 90, "waypoints": [[50, 0]]}}],
              "guidance": {{"estimate_current": {estimate}}},
              "disturbance": {{"current_north": -0.4}}}}"#
        );
        first_vehicle(&text)
    };
    let (with, without) = (run(true), run(false));
    assert!(with.reached && !with.collided, "{with:?}");
    assert!(with.min_clearance.unwrap() >= 1.0, "{with:?}");
    assert!(without.reached, "{without:?}");
    assert!(
        with.t_reach.unwrap() < 0.9 * without.t_reach.unwrap()
            && with.path_length < without.path_length,
        "{with:?} {without:?}"
    );
}

/// The noisy sonar reaches the guidance, and the guidance holds its contacts as pGuideDCF does:
/// an obstacle dead ahead on the way, a sonar that misses every sweep lets the vehicle drive
/// into it; one that misses half of them (each contact held 1 s) does not; nor does range noise
/// and false contacts, which only cost time.
#[test]
fn the_noisy_sonar_reaches_the_guidance() {
    let run = |sonar: &str| {
        let text = format!(
            r#"{{"name": "noisy-sonar", "profile": "robust", "t_max": 80,
              "obstacles": [{{"type": "circle", "center": [25, 0], "radius": 2}}],
              "vehicles": [{{"start": [0, 0], "heading_deg": 90, "waypoints": [[50, 0]]}}],
              "disturbance": {{{sonar}, "seed": 4}}}}"#
        );
        first_vehicle(&text)
    };
    let blind = run(r#""sonar_miss_prob": 1"#);
    assert!(blind.collided, "{blind:?}");
    let clean = run(r#""sonar_miss_prob": 0"#);
    let half = run(r#""sonar_miss_prob": 0.5"#);
    let noisy = run(r#""sonar_range_sigma": 0.3, "sonar_false_rate": 1.0, "sonar_miss_prob": 0.2"#);
    for v in [&clean, &half, &noisy] {
        assert!(v.reached && !v.collided, "{v:?}");
        assert!(v.min_clearance.unwrap() >= 0.9, "{v:?}");
    }
    assert_ne!(noisy.t_reach, clean.t_reach, "{noisy:?} {clean:?}");
}

/// The outcome of a scenario's first vehicle (a one-vehicle scenario in JSON), robust profile.
fn first_vehicle(text: &str) -> dcf_sim::sim::VehicleOutcome {
    let scn = dcf_sim::scenario::Scenario::from_json(text).unwrap();
    let opts = dcf_sim::batch::BatchOptions {
        csv: false,
        csv_t_max: 0.0,
        paths: false,
    };
    let res = dcf_sim::batch::run_batch(&scn, Profile::Robust, opts, |_, _| {}).unwrap();
    res.summary.runs[0].vehicles[0].clone()
}

/// One robust run through a 3.6 m gap between two rocks, with the `guidance` and `disturbance`
/// keys given (the inside of their JSON objects): the vehicle's outcome and the run's figures.
fn noisy_gap(
    guidance: &str,
    disturbance: &str,
) -> (dcf_sim::sim::VehicleOutcome, dcf_sim::sim::RunStats) {
    let text = format!(
        r#"{{"name": "noisy-gap", "profile": "robust", "t_max": 80,
          "obstacles": [{{"type": "circle", "center": [25, 3.8], "radius": 2}},
                        {{"type": "circle", "center": [25, -3.8], "radius": 2}}],
          "vehicles": [{{"start": [0, 0.5], "heading_deg": 90, "waypoints": [[50, 0]]}}],
          "guidance": {{{guidance}}},
          "disturbance": {{{disturbance}}}}}"#
    );
    let scn = dcf_sim::scenario::Scenario::from_json(&text).unwrap();
    let opts = dcf_sim::batch::BatchOptions {
        csv: false,
        csv_t_max: 0.0,
        paths: false,
    };
    let res = dcf_sim::batch::run_batch(&scn, Profile::Robust, opts, |_, _| {}).unwrap();
    (res.summary.runs[0].vehicles[0].clone(), res.stats[0])
}

/// Position noise of 0.3 m through a 3.6 m gap between two rocks: with the navigation filter
/// (`nav_filter_gain = 0.1`, the default) the law steers through with a steadier yaw command
/// (less than half the change per metre) and fewer heading-error sign changes than with every
/// fix taken as it is (`nav_filter_gain = 1`), and keeps its margin.
#[test]
fn the_navigation_filter_steadies_the_law_under_noise() {
    let run = |gain: f64| {
        noisy_gap(
            &format!(r#""nav_filter_gain": {gain}"#),
            r#""position_sigma": 0.3, "seed": 3"#,
        )
    };
    let ((filtered, fs), (raw, rs)) = (run(0.1), run(1.0));
    let per_m = |s: &dcf_sim::sim::RunStats, v: &dcf_sim::sim::VehicleOutcome| {
        s.yaw_cmd_change_deg_s / v.path_length
    };
    eprintln!(
        "figures: filtered {:.2} deg/s per m, {} sign changes, clearance {:.2} m; raw {:.2} deg/s per m, {} sign changes, clearance {:.2} m",
        per_m(&fs, &filtered),
        fs.heading_error_sign_changes,
        filtered.min_clearance.unwrap(),
        per_m(&rs, &raw),
        rs.heading_error_sign_changes,
        raw.min_clearance.unwrap()
    );
    for v in [&filtered, &raw] {
        assert!(v.reached && !v.collided, "{v:?}");
    }
    assert!(filtered.min_clearance.unwrap() >= 1.0, "{filtered:?}");
    assert!(per_m(&fs, &filtered) < 0.5 * per_m(&rs, &raw));
    assert!(fs.heading_error_sign_changes < rs.heading_error_sign_changes);
}

/// Heading noise of 1° (and position noise of 0.3 m) through the same gap: with the heading
/// filter (`heading_filter_gain = 0.2`, the default) the yaw command changes less than half as
/// much per metre as with every heading taken as it is (`heading_filter_gain = 1`), and the law
/// keeps its margin with either.
#[test]
fn the_heading_filter_steadies_the_yaw_command_under_noise() {
    let run = |gain: f64| {
        noisy_gap(
            &format!(r#""heading_filter_gain": {gain}"#),
            r#""position_sigma": 0.3, "heading_sigma_deg": 1.0, "seed": 5"#,
        )
    };
    let ((filtered, fs), (raw, rs)) = (run(0.2), run(1.0));
    let per_m = |s: &dcf_sim::sim::RunStats, v: &dcf_sim::sim::VehicleOutcome| {
        s.yaw_cmd_change_deg_s / v.path_length
    };
    eprintln!(
        "figures: filtered {:.2} deg/s per m, clearance {:.2} m; raw {:.2} deg/s per m, clearance {:.2} m",
        per_m(&fs, &filtered),
        filtered.min_clearance.unwrap(),
        per_m(&rs, &raw),
        raw.min_clearance.unwrap()
    );
    for v in [&filtered, &raw] {
        assert!(v.reached && !v.collided, "{v:?}");
        assert!(v.min_clearance.unwrap() >= 1.0, "{v:?}");
    }
    assert!(per_m(&fs, &filtered) < 0.5 * per_m(&rs, &raw));
}

/// Dense fields of seed 2, the map given, for a vehicle whose whole yaw rate comes at 0.3 m/s
/// (`dynamics.steerage_speed`), guided by a law told `law` of it (`guidance.steerage_speed`).
fn steered_under_way(
    count: usize,
    law: Option<f64>,
    disturbance: auv_sim::DisturbanceParams,
) -> dcf_sim::fields::FieldStats {
    use dcf_sim::fields::{Family, FieldOptions, evaluate_with};
    let opts = FieldOptions {
        family: Family::Dense,
        given_map: true,
        steerage_speed: Some(0.3),
        law_steerage_speed: law,
        disturbance,
        ..Default::default()
    };
    evaluate_with(count, 2, Profile::Robust, opts, |_| {}).unwrap()
}

/// A vehicle steered by fins or a rudder turns only while it makes way
/// (`dynamics.steerage_speed`). The law that slows to turn on the spot, as the paper's vehicle
/// can, stalls it on some dense fields; told the steerage speed (`guidance.steerage_speed`), it
/// keeps it through turns whose arcs keep the margin, and reaches them all with the margin kept.
#[test]
fn a_vehicle_that_turns_only_under_way_is_kept_under_way() {
    // fields 13 and 45 of seed 2 stall the law that turns on the spot
    let run = |law| steered_under_way(46, law, Default::default());
    let (on_the_spot, under_way) = (run(None), run(Some(0.3)));
    eprintln!("{on_the_spot}\n{under_way}");
    assert!(
        under_way
            .interface
            .ends_with("steerage 0.3 m/s (law 0.3 m/s)"),
        "{under_way}"
    );
    assert_eq!(on_the_spot.collided, 0, "{on_the_spot}");
    assert!(on_the_spot.not_reached >= 2, "{on_the_spot}");
    assert_eq!(under_way.collided, 0, "{under_way}");
    assert_eq!(under_way.succeeded, under_way.solvable, "{under_way}");
    assert!(
        under_way.below_margin.is_empty() && under_way.min_clearance >= 1.0,
        "{under_way}"
    );
}

/// The same vehicle in a current of 0.2 m/s with navigation noise (σ 0.3 m, 1°): stopped to
/// turn, it cannot, and the water carries it onto the rocks; the law told its steerage speed
/// keeps it under way, and steering.
#[test]
fn a_vehicle_that_turns_only_under_way_is_kept_steering_in_a_current() {
    // the law that turns on the spot collides on field 58 of seed 2 and comes within the margin
    // on six more (before it held its ground against the current while it turned, it collided
    // on fields 22, 58 and 61)
    let run = |law| {
        steered_under_way(
            62,
            law,
            auv_sim::DisturbanceParams {
                current: dcf::Vec2::new(0.2, 0.0),
                current_sigma: 0.05,
                position_sigma: 0.3,
                heading_sigma_deg: 1.0,
                seed: 2u64.wrapping_mul(1_000_003),
                ..Default::default()
            },
        )
    };
    let (on_the_spot, under_way) = (run(None), run(Some(0.3)));
    eprintln!("{on_the_spot}\n{under_way}");
    assert!(on_the_spot.collided >= 1, "{on_the_spot}");
    assert!(
        on_the_spot.below_margin.len() >= under_way.below_margin.len() + 4,
        "{on_the_spot}\n{under_way}"
    );
    assert_eq!(under_way.collided, 0, "{under_way}");
    assert_eq!(under_way.succeeded, under_way.solvable, "{under_way}");
}
