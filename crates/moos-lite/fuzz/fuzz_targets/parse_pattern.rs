//! MOOS-IvP's seglist (pattern) and polygon strings (`string_to_seglist`, `string_to_polygon`),
//! on arbitrary text (bytes read as UTF-8, lossily). Checked:
//!
//! - nothing panics or runs away (a pattern of a million lanes is refused before it is built);
//! - what reads has at most `MAX_VERTICES` vertices, every one finite, and no vertex only when
//!   it says `active=false`;
//! - a `pts={}` seglist reads back from its own spec, to its printed precision;
//! - a polygon is convex by MOOS-IvP's rule and contains its vertices, and its signed distance
//!   agrees with `contains`.

#![no_main]

use libfuzzer_sys::fuzz_target;
use moos_lite::ivp::{
    MAX_VERTICES, PatternError, SegFormat, Vertex, is_convex, string_to_polygon, string_to_seglist,
};

fn finite(vertices: &[Vertex]) -> bool {
    vertices
        .iter()
        .all(|v| v.x.is_finite() && v.y.is_finite() && v.z.is_none_or(f64::is_finite))
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(1.0)
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(s) = string_to_seglist(&text) {
        assert!(
            s.vertices.len() <= MAX_VERTICES,
            "{} vertices",
            s.vertices.len()
        );
        assert!(finite(&s.vertices), "{:?}", s.vertices);
        assert!(!s.vertices.is_empty() || !s.active, "no vertex, and active");
        if s.format == SegFormat::Points && !s.vertices.is_empty() {
            let spec = s.spec(6);
            match string_to_seglist(&spec) {
                Ok(again) => {
                    assert_eq!(again.vertices.len(), s.vertices.len(), "{spec}");
                    for (a, b) in again.vertices.iter().zip(&s.vertices) {
                        assert!(near(a.x, b.x) && near(a.y, b.y), "{spec}: {a:?} {b:?}");
                    }
                }
                Err(PatternError::TooLong { .. }) => {}
                Err(e) => panic!("{spec} does not read back: {e}"),
            }
        }
    }
    if let Ok(p) = string_to_polygon(&text) {
        let n = p.vertices().len();
        assert!((3..=MAX_VERTICES).contains(&n), "{n} vertices");
        assert!(finite(p.vertices()), "{:?}", p.vertices());
        assert!(is_convex(&p.points()));
        for v in p.vertices().iter().take(64) {
            assert!(p.contains(v.x, v.y), "a vertex outside: {v:?}");
        }
        let (cx, cy) = p.points().iter().fold((0.0, 0.0), |(x, y), q| {
            (x + q.0 / n as f64, y + q.1 / n as f64)
        });
        let d = p.signed_distance(cx, cy);
        assert!(!d.is_nan(), "{cx},{cy}");
        assert_eq!(d < 0.0, p.contains(cx, cy) && d != 0.0, "{cx},{cy}: {d}");
    }
});
