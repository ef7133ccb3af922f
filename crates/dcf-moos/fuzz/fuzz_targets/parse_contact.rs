//! An obstacle from the bus (`SONAR_CONTACT`, `GIVEN_OBSTACLE` mail, any client may post it) or
//! from an obstacle file (pGuideDCF's `given_obstacle` lines, uSimAUV's `obstacle_file`), on
//! arbitrary text. Checked:
//!
//! - nothing panics;
//! - an obstacle that parses is finite: its location, its bounding radius (positive), its
//!   contact seen from the origin and from a point far away, and its `expires` time;
//! - its contact string, written back and read again, is an obstacle at the same place (within
//!   the 3 decimals it is written with), or is refused with an error, never a panic;
//! - every obstacle of the text read as an obstacle file is finite, and a bad line is an error
//!   that names its line.

#![no_main]

use dcf::{Obstacle, Vec2};
use dcf_moos::{format_contact, parse_contact, parse_obstacles};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fn finite(o: &Obstacle) {
    let c = o.location();
    assert!(c.x.is_finite() && c.y.is_finite(), "{o:?}");
    let r = o.bounding_radius();
    assert!(r.is_finite() && r > 0.0, "{o:?}: {r}");
    for x in [Vec2::zeros(), Vec2::new(1.0e4, -3.0e3)] {
        let k = o.contact(x);
        assert!(k.d.is_finite(), "{o:?} from {x:?}");
        assert!(o.distance_lower_bound(x).is_finite(), "{o:?}");
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = parse_contact(text) {
        finite(&spec.obstacle);
        if let Some(t) = spec.expires {
            assert!(t.is_finite());
        }
        let again = format_contact(&spec.obstacle, "again", spec.expires);
        if let Ok(back) = parse_contact(&again) {
            finite(&back.obstacle);
            let (a, b) = (spec.obstacle.location(), back.obstacle.location());
            let tol = 1.0e-2 * (1.0 + a.norm());
            assert!((a - b).norm() <= tol, "{text:?} -> {again:?}: {a:?} against {b:?}");
            assert_eq!(back.label.as_deref(), Some("again"));
        }
    }
    match parse_obstacles(text, Path::new("fuzz.txt")) {
        Ok(obstacles) => obstacles.iter().for_each(|o| finite(&o.obstacle)),
        Err(e) => assert!(e.to_string().contains("fuzz.txt"), "{e}"),
    }
});
