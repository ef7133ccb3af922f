//! A test's own temporary folder: `std::env::temp_dir()/<name>-<pid>-<n>`, emptied when made,
//! removed when dropped, and kept when it is dropped while the thread panics (a failing test),
//! with its path on stderr, so that its logs can be read. Set `KEEP_SCRATCH=1` to keep them all.
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh temporary folder, removed on drop unless the thread is panicking.
#[derive(Debug)]
pub struct Scratch {
    path: PathBuf,
}

impl Scratch {
    /// A fresh empty folder named after `name`, this process and a count (so two tests, or two
    /// folders of one test, never share one). Panics when it cannot be made: a test cannot go on.
    pub fn new(name: &str) -> Scratch {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("{name}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path)
            .unwrap_or_else(|e| panic!("cannot make {}: {e}", path.display()));
        Scratch { path }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.path.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() || std::env::var_os("KEEP_SCRATCH").is_some() {
            eprintln!("kept {}", self.path.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_removed_after_a_pass_and_kept_after_a_failure() {
        let passed = {
            let d = Scratch::new("scratch-pass");
            std::fs::write(d.join("log"), "x").unwrap();
            assert!(d.join("log").is_file());
            d.to_path_buf()
        };
        assert!(!passed.exists(), "{}", passed.display());

        let failed = std::thread::spawn(|| {
            let d = Scratch::new("scratch-fail");
            std::fs::write(d.join("log"), "x").unwrap();
            let p = d.to_path_buf();
            std::panic::panic_any(p);
        })
        .join()
        .unwrap_err();
        let failed = failed.downcast::<PathBuf>().unwrap();
        assert!(failed.join("log").is_file(), "{}", failed.display());
        std::fs::remove_dir_all(*failed).unwrap();

        let (a, b) = (Scratch::new("scratch-two"), Scratch::new("scratch-two"));
        assert_ne!(a.path(), b.path());
    }
}
