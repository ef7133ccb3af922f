//! A bathymetry grid (`bathymetry = file.asc` in uSimAUV's and the front seat's blocks, a
//! dcf-sim scenario's `seabed.file`) on arbitrary text. Checked:
//!
//! - nothing panics, and no grid is larger than `MAX_CELLS`;
//! - a grid that reads has a positive finite cell size, exactly `ncols × nrows` depths, each
//!   finite or NODATA (NaN), and a finite extent;
//! - the depth anywhere on or off it is a finite number or unknown (`None`), never NaN;
//! - written back (`write_asc`) and read again, it is the same grid;
//! - a refusal names a line wherever the reason is on one.

#![no_main]

use auv_sim::asc::{AscError, MAX_CELLS, parse_asc, write_asc};
use dcf::Vec2;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_asc(text) {
        Ok(g) => {
            assert!(g.cell.is_finite() && g.cell > 0.0, "{}", g.cell);
            assert!(g.cols * g.rows <= MAX_CELLS);
            assert_eq!(g.depths.len(), g.cols * g.rows);
            assert!(g.depths.iter().all(|d| d.is_finite() || d.is_nan()));
            let (lo, hi) = g.extent();
            assert!(lo.x.is_finite() && lo.y.is_finite() && hi.x.is_finite() && hi.y.is_finite());
            let mid = (lo + hi) / 2.0;
            for p in [lo, hi, mid, Vec2::new(lo.x - 1.0, mid.y), Vec2::new(mid.x, hi.y + 1.0)] {
                if let Some(d) = g.depth_at(p) {
                    assert!(d.is_finite(), "{p:?}: {d}");
                }
            }
            let back = parse_asc(&write_asc(&g)).expect("a grid written reads back");
            assert_eq!((back.cols, back.rows), (g.cols, g.rows));
            for (a, b) in back.depths.iter().zip(&g.depths) {
                assert!(a == b || (a.is_nan() && b.is_nan()), "{a} against {b}");
            }
        }
        Err(e) => {
            let s = e.to_string();
            let on_a_line = !matches!(
                e,
                AscError::MissingHeader(_) | AscError::TooLarge { .. } | AscError::MissingRows { .. }
            );
            assert!(!on_a_line || s.starts_with("line "), "{s}");
        }
    }
});
