//! The reference Python MCAP reader (PyPI `mcap`, pinned 1.6.0, in `<repo>/.venv` from
//! scripts/setup-python.sh, or `$MOOS_LITE_PYTHON`), for the tests of moos-mcap and the
//! end-to-end tests. A missing one fails the test.

use std::path::{Path, PathBuf};
use std::process::Command;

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

/// What the Python reader finds in a file (crates/moos-mcap/tests/read_mcap.py's JSON).
pub fn python_read(path: &Path) -> serde_json::Value {
    let out = Command::new(python())
        .arg(repo().join("crates/moos-mcap/tests/read_mcap.py"))
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the Python reader failed on {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
