//! MOOS-IvP's own answers for seglist (pattern) and polygon strings
//! (`shared/dive/seglist-vectors.jsonl`: one JSON object a line, `kind` seglist or polygon,
//! `spec`, and the `points` MOOS-IvP's `string2SegList` / `string2Poly` gave, empty when it
//! refused): every vector is read, and each must give the same points to 1e-6 m, or be refused.

use moos_lite::ivp::{string_to_polygon, string_to_seglist};
use std::path::PathBuf;

const TOLERANCE: f64 = 1e-6;

/// `shared/dive/seglist-vectors.jsonl` beside the repository (or any parent of it). Panics with a
/// clear message if absent: the test must not pass silently without its data.
fn vectors_file() -> PathBuf {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        let cand = dir.join("shared/dive/seglist-vectors.jsonl");
        if cand.is_file() {
            return cand;
        }
        if !dir.pop() {
            panic!(
                "shared/dive/seglist-vectors.jsonl not found beside the repository or any parent"
            );
        }
    }
}

#[test]
fn every_vector_matches_moos_ivp() {
    let path = vectors_file();
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (mut count, mut refusals, mut worst) = (0, 0, (0.0f64, String::new()));
    let mut failures = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let v: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("line {}: {e}", n + 1));
        let (kind, spec) = (v["kind"].as_str().unwrap(), v["spec"].as_str().unwrap());
        let expected: Vec<(f64, f64)> = v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        count += 1;
        let got = match kind {
            "seglist" => string_to_seglist(spec).map(|s| s.points()),
            "polygon" => string_to_polygon(spec).map(|p| p.points()),
            other => panic!("line {}: unknown kind {other}", n + 1),
        };
        match (got, expected.is_empty()) {
            (Err(e), true) => {
                refusals += 1;
                println!("refused, as MOOS-IvP does: {kind} `{spec}`: {e}");
            }
            (Err(e), false) => failures.push(format!("{kind} `{spec}`: refused ({e})")),
            (Ok(pts), true) => failures.push(format!(
                "{kind} `{spec}`: MOOS-IvP refuses it, we read {pts:?}"
            )),
            (Ok(pts), false) if pts.len() != expected.len() => failures.push(format!(
                "{kind} `{spec}`: {} vertices, MOOS-IvP {}",
                pts.len(),
                expected.len()
            )),
            (Ok(pts), false) => {
                let diff = pts
                    .iter()
                    .zip(&expected)
                    .map(|(a, b)| (a.0 - b.0).abs().max((a.1 - b.1).abs()))
                    .fold(0.0, f64::max);
                if diff > worst.0 {
                    worst = (diff, format!("{kind} `{spec}`"));
                }
                if diff > TOLERANCE {
                    failures.push(format!("{kind} `{spec}`: off by {diff:e} m"));
                }
            }
        }
    }
    println!(
        "{count} vectors ({refusals} refusals); the worst difference {:e} m, in {}",
        worst.0, worst.1
    );
    assert!(
        count >= 23,
        "only {count} vectors in {}: expected 23 or more",
        path.display()
    );
    assert!(refusals >= 1, "no refusal among the vectors");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
