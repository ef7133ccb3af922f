//! The logger's disk budget: at most so many bytes of logs in its folder, and a floor of free
//! space on its file system. What is over either is taken from the oldest closed logs, never
//! from the file being written. The logs are the files of the folder that the logger's
//! `file_pattern` could have named (`{community}` as the community, `{date}` and `{time}` as
//! any text, and the `_2`, `_3`... a name taken already gets): nothing else is ever deleted.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use moos_lite::db::filter::wild_cmp;

/// Limits of the logs' folder (0: no limit).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DiskBudget {
    pub dir: PathBuf,
    /// The glob of the logger's file names (its `file_pattern` with `*` for `{date}` and `{time}`).
    pub glob: String,
    /// Bytes of logs kept at most, the current one included (`max_log_space`).
    pub max_total: u64,
    /// Bytes free on the file system kept at least (`min_free_space`).
    pub min_free: u64,
}

/// What one check found and did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Enforced {
    /// Closed logs deleted, oldest first.
    pub deleted: Vec<PathBuf>,
    /// Bytes of logs left, the current one included.
    pub total: u64,
    /// Bytes free on the file system afterwards (None: it could not be read).
    pub free: Option<u64>,
    /// Whether a limit is still passed with no closed log left to delete.
    pub short: bool,
}

/// What `{community}` stands for in a log's name: the community, `moos` when it has none.
pub fn community_in_name(community: &str) -> &str {
    if community.is_empty() {
        "moos"
    } else {
        community
    }
}

/// Bytes free to an unprivileged writer on the file system that holds `dir`.
pub fn free_bytes(dir: &Path) -> std::io::Result<u64> {
    let s = nix::sys::statvfs::statvfs(dir).map_err(std::io::Error::from)?;
    Ok((s.blocks_available() as u64).saturating_mul(s.fragment_size() as u64))
}

impl DiskBudget {
    /// The glob of a `file_pattern` for this community.
    pub fn glob_of(pattern: &str, community: &str) -> String {
        pattern
            .replace("{community}", community_in_name(community))
            .replace("{date}", "*")
            .replace("{time}", "*")
    }

    /// Whether a file name is one of the logger's: the glob, with or without the `_N` that a
    /// name already taken gets before its extension.
    pub fn is_log(&self, name: &str) -> bool {
        if wild_cmp(self.glob.as_bytes(), name.as_bytes()) {
            return true;
        }
        let (stem, ext) = name.rsplit_once('.').unwrap_or((name, ""));
        let Some((base, n)) = stem.rsplit_once('_') else {
            return false;
        };
        if n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
            return false;
        }
        let plain = if ext.is_empty() {
            base.to_string()
        } else {
            format!("{base}.{ext}")
        };
        wild_cmp(self.glob.as_bytes(), plain.as_bytes())
    }

    /// The logs of the folder other than `current`, oldest first (by modification time, then
    /// name), with their sizes.
    pub fn closed_logs(&self, current: &Path) -> Vec<(PathBuf, u64)> {
        let Ok(rd) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let mut logs: Vec<(SystemTime, PathBuf, u64)> = rd
            .filter_map(|e| {
                let e = e.ok()?;
                let name = e.file_name().into_string().ok()?;
                let meta = e.metadata().ok()?;
                (meta.is_file() && self.is_log(&name) && !same_file(&e.path(), current)).then(
                    || {
                        (
                            meta.modified().unwrap_or(SystemTime::UNIX_EPOCH),
                            e.path(),
                            meta.len(),
                        )
                    },
                )
            })
            .collect();
        logs.sort();
        logs.into_iter().map(|(_, p, n)| (p, n)).collect()
    }

    /// Deletes the oldest closed logs while the logs pass `max_total` or the free space is
    /// under `min_free`; never `current`.
    pub fn enforce(&self, current: &Path) -> Enforced {
        let closed = self.closed_logs(current);
        let current_len = std::fs::metadata(current).map(|m| m.len()).unwrap_or(0);
        let mut total = current_len + closed.iter().map(|(_, n)| n).sum::<u64>();
        let mut free = free_bytes(&self.dir).ok();
        let mut out = Enforced::default();
        let over = |total: u64, free: Option<u64>| {
            (self.max_total > 0 && total > self.max_total)
                || (self.min_free > 0 && free.is_some_and(|f| f < self.min_free))
        };
        for (p, n) in closed {
            if !over(total, free) {
                break;
            }
            if std::fs::remove_file(&p).is_ok() {
                total -= n;
                free = free_bytes(&self.dir).ok();
                out.deleted.push(p);
            }
        }
        out.short = over(total, free);
        out.total = total;
        out.free = free;
        out
    }
}

/// A path that does not exist yet: `name`, else `name` with `_2`, `_3`... before the extension.
pub fn fresh_path(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    if !p.exists() {
        return p;
    }
    let (stem, ext) = match name.rsplit_once('.') {
        Some((s, e)) => (s.to_string(), format!(".{e}")),
        None => (name.to_string(), String::new()),
    };
    (2..)
        .map(|i| dir.join(format!("{stem}_{i}{ext}")))
        .find(|p| !p.exists())
        .expect("some suffix is free")
}

/// Whether a file of the folder is `current` (which is in the same folder).
fn same_file(a: &Path, current: &Path) -> bool {
    a.file_name() == current.file_name()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn budget(dir: &Path, max_total: u64, min_free: u64) -> DiskBudget {
        DiskBudget {
            dir: dir.to_path_buf(),
            glob: DiskBudget::glob_of("{community}_{date}_{time}.mcap", "auv1"),
            max_total,
            min_free,
        }
    }

    #[test]
    fn only_the_loggers_own_names_are_logs() {
        let b = budget(Path::new("."), 0, 0);
        assert_eq!(b.glob, "auv1_*_*.mcap");
        for yes in ["auv1_20261224_120000.mcap", "auv1_20261224_120000_2.mcap"] {
            assert!(b.is_log(yes), "{yes}");
        }
        for no in [
            "auv2_20261224_120000.mcap",
            "notes.txt",
            "auv1_x.mcap.recovered",
            "auv1.mcap",
        ] {
            assert!(!b.is_log(no), "{no}");
        }
        let plain = DiskBudget {
            glob: DiskBudget::glob_of("bench.mcap", "auv1"),
            ..b
        };
        assert!(plain.is_log("bench.mcap") && plain.is_log("bench_3.mcap"));
        assert!(!plain.is_log("benchmark.mcap") && !plain.is_log("bench_x.mcap"));
    }

    #[test]
    fn the_oldest_closed_logs_go_first_and_never_the_current_one() {
        let dir = scratch::Scratch::new("disk-budget");
        let names = [
            "auv1_20260101_000000.mcap",
            "auv1_20260101_000001.mcap",
            "auv1_20260101_000002.mcap",
            "auv1_20260101_000003.mcap",
        ];
        for (i, n) in names.iter().enumerate() {
            std::fs::write(dir.join(n), vec![0u8; 1000]).unwrap();
            let t = SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000 + i as u64);
            std::fs::File::options()
                .write(true)
                .open(dir.join(n))
                .unwrap()
                .set_modified(t)
                .unwrap();
        }
        std::fs::write(dir.join("keep.txt"), vec![0u8; 5000]).unwrap();
        let current = dir.join(names[0]); // the oldest by time, but the one being written
        let e = budget(&dir, 2500, 0).enforce(&current);
        assert_eq!(
            e.deleted,
            vec![dir.join(names[1]), dir.join(names[2])],
            "the two oldest closed"
        );
        assert_eq!(e.total, 2000);
        assert!(!e.short);
        assert!(dir.join("keep.txt").exists() && current.exists());
        // a cap that only the current file could meet: every closed log goes, and it says so
        let e = budget(&dir, 500, 0).enforce(&current);
        assert_eq!(e.deleted, vec![dir.join(names[3])]);
        assert!(e.short && current.exists());
        // a floor no deletion can reach: nothing left to delete, short
        let e = budget(&dir, 0, u64::MAX).enforce(&current);
        assert!(e.deleted.is_empty() && e.short && e.free.is_some());
    }
}
