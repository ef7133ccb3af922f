//! The two independent MCAP readers the tests check our files with, for the tests of moos-mcap
//! and the end-to-end tests. A missing one fails the test.
//!
//! - The reference Python reader (PyPI `mcap`, pinned 1.6.0, in `<repo>/.venv` from
//!   scripts/setup-python.sh, or `$MOOS_LITE_PYTHON`): crates/moos-mcap/tests/read_mcap.py.
//! - The reader of the Foxglove app (npm `@mcap/core` with `@foxglove/wasm-zstd`, and
//!   Foxglove's own JSON schemas from `@foxglove/schemas`, checked with `ajv`; pinned in
//!   crates/moos-mcap/tests/js/package-lock.json, installed by scripts/setup-node.sh; Node.js
//!   from `$MOOS_LITE_NODE` or `node` on the PATH): crates/moos-mcap/tests/js/read_mcap.mjs.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// The repository root: the first folder above this crate that holds the reader script.
fn repo() -> PathBuf {
    let mut d = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    while !d.join("crates/moos-mcap/tests/read_mcap.py").exists() {
        assert!(
            d.pop(),
            "the repository root is not above {}",
            env!("CARGO_MANIFEST_DIR")
        );
    }
    d
}

fn python() -> PathBuf {
    let p = std::env::var("MOOS_LITE_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|_| repo().join(".venv/bin/python"));
    let ok = Command::new(&p)
        .args(["-c", "import mcap"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(
        ok,
        "Python with mcap not found at {}: run scripts/setup-python.sh (or set MOOS_LITE_PYTHON)",
        p.display()
    );
    p
}

pub fn node() -> PathBuf {
    let p = std::env::var("MOOS_LITE_NODE").unwrap_or_else(|_| "node".into());
    let installed = repo().join("crates/moos-mcap/tests/js/node_modules/@mcap/core/package.json");
    let ok = Command::new(&p)
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok && installed.exists(),
        "Node.js with @mcap/core not found (node: {p}, {}): run scripts/setup-node.sh \
         (or set MOOS_LITE_NODE)",
        if installed.exists() {
            "@mcap/core installed"
        } else {
            "@mcap/core not installed"
        }
    );
    PathBuf::from(p)
}

fn run_reader(program: PathBuf, script: &str, path: &Path, name: &str) -> Value {
    let out = Command::new(program)
        .arg(repo().join(script))
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the {name} reader failed on {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// What the Python reader finds in a file (read_mcap.py's JSON): the summary, channels, every
/// message in file order, attachments and metadata records.
pub fn python_read(path: &Path) -> Value {
    run_reader(
        python(),
        "crates/moos-mcap/tests/read_mcap.py",
        path,
        "Python",
    )
}

/// What the Foxglove app's reader finds (read_mcap.mjs's JSON): the same fields as
/// [`python_read`], plus `indexed_messages`, as its indexed reader gives them;
/// `json_errors`, the JSON messages and schemas that JSON.parse rejects; `foxglove_errors`,
/// what does not match Foxglove's schemas, and `foxglove_checked`, messages checked per schema.
pub fn foxglove_read(path: &Path) -> Value {
    run_reader(
        node(),
        "crates/moos-mcap/tests/js/read_mcap.mjs",
        path,
        "@mcap/core",
    )
}

/// Reads a file with both readers and asserts they find the same file: the same summary,
/// channels, messages (in file order), attachments and metadata; the indexed reader the same
/// messages, in log-time order; every JSON message and schema parses as the app parses it; every
/// `foxglove.*` schema and message matches Foxglove's own schema. Returns what they found, with
/// `foxglove_checked` added.
pub fn reference_read(path: &Path) -> Value {
    let py = python_read(path);
    let js = foxglove_read(path);
    assert_eq!(
        js["json_errors"],
        serde_json::json!([]),
        "{}: JSON the Foxglove app cannot parse",
        path.display()
    );
    assert_eq!(
        js["foxglove_errors"],
        serde_json::json!([]),
        "{}: not as Foxglove's schemas say",
        path.display()
    );
    for field in ["summary", "channels", "attachments", "metadata"] {
        assert_eq!(
            py[field],
            js[field],
            "{}: the Python and @mcap/core readers disagree on the {field}",
            path.display()
        );
    }
    let (pm, jm) = (
        py["messages"].as_array().unwrap(),
        js["messages"].as_array().unwrap(),
    );
    assert_eq!(pm.len(), jm.len(), "{}: message counts", path.display());
    if let Some(i) = (0..pm.len()).find(|&i| pm[i] != jm[i]) {
        panic!(
            "{}: message {i} differs: Python {} against @mcap/core {}",
            path.display(),
            pm[i],
            jm[i]
        );
    }
    // Through the summary and the message indexes: every message once, in log-time order.
    let indexed = js["indexed_messages"].as_array().unwrap();
    let log_time = |m: &Value| m[2].as_u64().unwrap();
    assert!(
        indexed
            .windows(2)
            .all(|w| log_time(&w[0]) <= log_time(&w[1])),
        "{}: the indexed reader's messages are not in log-time order",
        path.display()
    );
    let key = |m: &&Value| m.to_string();
    let mut a: Vec<&Value> = pm.iter().collect();
    let mut b: Vec<&Value> = indexed.iter().collect();
    a.sort_by_cached_key(key);
    b.sort_by_cached_key(key);
    assert!(
        a == b,
        "{}: the indexed reader found other messages ({} of {})",
        path.display(),
        b.len(),
        a.len()
    );
    let mut found = py;
    found["foxglove_checked"] = js["foxglove_checked"].clone();
    found
}

/// Each derived channel: (topic, its Foxglove schema, messages of `file` on it, messages the
/// Foxglove check of [`reference_read`] validated against that schema).
pub fn derived_checked(
    found: &Value,
    file: &moos_mcap::reader::LogFile,
) -> Vec<(&'static str, &'static str, u64, u64)> {
    use moos_mcap::foxglove::*;
    [
        (POSE_TOPIC, pose_in_frame_schema().0),
        (PATH_TOPIC, poses_in_frame_schema().0),
        (FIX_TOPIC, location_fix_schema().0),
        (LOG_TOPIC, log_schema().0),
        (SCENE_TOPIC, scene_update_schema().0),
    ]
    .into_iter()
    .map(|(topic, schema)| {
        let n = file.messages.iter().filter(|m| &*m.topic == topic).count() as u64;
        let checked = found["foxglove_checked"][schema].as_u64().unwrap_or(0);
        (topic, schema, n, checked)
    })
    .collect()
}
