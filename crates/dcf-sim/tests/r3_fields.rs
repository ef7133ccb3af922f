//! The R³ profile (dcf::r3) on the water column's fields: its 2D special case bit for bit,
//! and over or round rocks with 0 collisions and the minimum altitude kept.
use dcf::{DepthGoal, Profile};
use dcf_sim::fields::{COLUMN_DEPTH, Family, FieldOptions, evaluate_with, r3_exactness};

const SEED: u64 = 1;

/// Every rock made to span the water column and the vehicle at the leg's depth: the R³
/// profile's horizontal commands are the 2D profile's on every step of every run.
#[test]
fn where_every_feature_spans_the_column_the_r3_law_is_the_2d_law_bit_for_bit() {
    let e = r3_exactness(300, SEED).unwrap();
    eprintln!("{e}");
    assert_eq!(e.fields, 300);
    assert!(e.steps > 300 * 200, "{e}");
    assert_eq!(e.differing_lengths, 0, "{e}");
    assert_eq!(e.differing_steps, 0, "{e}");
    assert_eq!(e.max_diff, 0.0);
}

/// On the column families, the R³ profile reaches what the depth band reaches, with no
/// collision with a rock or the seabed, and is never slower: on the column family (no rock
/// with room over it reaches the band) as fast, on the uniform family (tops anywhere) faster,
/// passing over rocks the band goes round.
#[test]
fn the_r3_profile_goes_over_or_round_without_touching_rock_or_seabed() {
    for (family, faster) in [(Family::Column, false), (Family::ColumnUniform, true)] {
        let base = FieldOptions {
            family,
            lower_bound: false,
            depth_goal: Some(DepthGoal::Depth(COLUMN_DEPTH)),
            ..Default::default()
        };
        let count = 200;
        let band = evaluate_with(count, SEED, Profile::Robust, base, |_| {}).unwrap();
        let r3 = evaluate_with(
            count,
            SEED,
            Profile::Robust,
            FieldOptions { r3: true, ..base },
            |_| {},
        )
        .unwrap();
        eprintln!("{band}\n{r3}");
        assert_eq!(r3.rock_collided, 0, "{r3}");
        assert_eq!(r3.seabed_collided, 0, "{r3}");
        assert!(r3.succeeded >= band.succeeded, "{r3}\n{band}");
        assert!(r3.least_altitude >= band.least_altitude, "{r3}\n{band}");
        if faster {
            assert!(
                r3.mean_t_reach < band.mean_t_reach - 0.2,
                "{} s against the band's {} s",
                r3.mean_t_reach,
                band.mean_t_reach
            );
        } else {
            assert!(
                r3.mean_t_reach <= band.mean_t_reach + 0.05,
                "{} s against the band's {} s",
                r3.mean_t_reach,
                band.mean_t_reach
            );
        }
    }
}
