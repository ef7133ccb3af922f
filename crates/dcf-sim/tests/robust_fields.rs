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
