//! The `.moos` mission file, read with MOOS's own rules.
//!
//! - `//` starts a comment, except inside double quotes;
//! - `key = value` splits at the first `=`; keys are case-insensitive, values are trimmed;
//! - `key = value` lines outside any block are global parameters (`ServerHost`, `ServerPort`,
//!   `Community`, `MOOSTimeWarp`, `LatOrigin`, `LongOrigin`, ...);
//! - `ProcessConfig = NAME` followed by `{ ... }` (the brace on the same or a later line) is the
//!   configuration block of the app whose *run name* (its alias, when given) is NAME;
//! - `define: NAME = value` defines a macro; `${NAME}` anywhere after it expands to the value,
//!   or to the environment variable NAME when no define gives one;
//! - `#include "file"` (or `#include file`) reads another file in place, relative to the
//!   including file's folder.
//!
//! Every error names the file, the line and, where there is one, the key.

mod error;
mod parse;
mod suggest;

use std::path::{Path, PathBuf};

pub use error::MissionError;
pub use suggest::{closest, unknown_key_hint};

/// Where a line came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub file: PathBuf,
    pub line: usize,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.file.display(), self.line)
    }
}

/// One `key = value` line.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The key as written (compare with [`Entry::is`], which ignores case).
    pub key: String,
    /// The value, trimmed, with macros expanded.
    pub value: String,
    pub at: Location,
}

impl Entry {
    /// Whether this entry's key is `key`, ignoring case (as MOOS does).
    pub fn is(&self, key: &str) -> bool {
        self.key.eq_ignore_ascii_case(key)
    }

    /// The error for this entry's value: what was expected, and a one-line fix.
    pub fn bad_value(&self, expected: &str, hint: &str) -> MissionError {
        MissionError::BadValue {
            at: self.at.clone(),
            key: self.key.clone(),
            value: self.value.clone(),
            expected: expected.to_string(),
            hint: hint.to_string(),
        }
    }

    /// The value as a finite number.
    pub fn as_f64(&self) -> Result<f64, MissionError> {
        match self.value.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad_value("a finite number", "write a plain number such as 1.5")),
        }
    }

    /// The value as a boolean: true/false, yes/no, on/off, 1/0 (any case).
    pub fn as_bool(&self) -> Result<bool, MissionError> {
        match self.value.to_ascii_lowercase().as_str() {
            "true" | "yes" | "on" | "1" => Ok(true),
            "false" | "no" | "off" | "0" => Ok(false),
            _ => Err(self.bad_value("true or false", "write true or false")),
        }
    }

    /// The value as a whole number.
    pub fn as_i64(&self) -> Result<i64, MissionError> {
        self.value
            .parse::<i64>()
            .map_err(|_| self.bad_value("a whole number", "write a whole number such as 9000"))
    }
}

/// A `ProcessConfig = NAME { ... }` block.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub name: String,
    pub at: Location,
    pub entries: Vec<Entry>,
}

impl Block {
    /// The first entry with this key (case-insensitive), as MOOS's config reader takes it.
    pub fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.is(key))
    }

    /// Every entry with this key, in file order (for repeated keys such as ANTLER's `Run`).
    pub fn all<'a>(&'a self, key: &'a str) -> impl Iterator<Item = &'a Entry> + 'a {
        self.entries.iter().filter(move |e| e.is(key))
    }

    pub fn get_str(&self, key: &str) -> Option<&str> {
        self.get(key).map(|e| e.value.as_str())
    }

    pub fn get_f64(&self, key: &str) -> Result<Option<f64>, MissionError> {
        self.get(key).map(Entry::as_f64).transpose()
    }

    /// A number under `key` that must pass `ok`, or `default` when the key is absent; a value
    /// that fails is an error naming the line, what was `expected` and a `hint`.
    pub fn number(
        &self,
        key: &str,
        default: f64,
        ok: impl Fn(f64) -> bool,
        expected: &str,
        hint: &str,
    ) -> Result<f64, MissionError> {
        match self.get(key) {
            None => Ok(default),
            Some(e) => {
                let v = e.as_f64()?;
                if ok(v) {
                    Ok(v)
                } else {
                    Err(e.bad_value(expected, hint))
                }
            }
        }
    }

    /// [`Block::number`] with the hint an app gives for its own keys: where to read about
    /// the key (`see `app -e` for key`).
    pub fn app_number(
        &self,
        app: &str,
        key: &str,
        default: f64,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, MissionError> {
        self.number(
            key,
            default,
            ok,
            expected,
            &format!("see `{app} -e` for {key}"),
        )
    }

    pub fn get_bool(&self, key: &str) -> Result<Option<bool>, MissionError> {
        self.get(key).map(Entry::as_bool).transpose()
    }

    /// The unknown keys of the block (not in `known`, case-insensitive) as `app` reports them:
    /// under `strict` the first is the error, otherwise each is a warning's text.
    pub fn check_keys(
        &self,
        known: &[&str],
        app: &str,
        strict: bool,
    ) -> Result<Vec<String>, MissionError> {
        let mut warnings = Vec::new();
        for e in self.unknown_keys(known) {
            let err = MissionError::UnknownKey {
                at: e.at.clone(),
                key: e.key.clone(),
                block: self.name.clone(),
                hint: unknown_key_hint(&e.key, known, app),
            };
            if strict {
                return Err(err);
            }
            warnings.push(format!(
                "{err} [a warning; StrictConfig = true refuses it instead]"
            ));
        }
        Ok(warnings)
    }

    /// Entries whose key is not in `known` (case-insensitive): the app reports these as
    /// config warnings.
    pub fn unknown_keys<'a>(&'a self, known: &'a [&str]) -> impl Iterator<Item = &'a Entry> + 'a {
        self.entries
            .iter()
            .filter(move |e| !known.iter().any(|k| e.is(k)))
    }
}

/// A whole mission file: its global parameters and its blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub path: PathBuf,
    pub globals: Vec<Entry>,
    pub blocks: Vec<Block>,
}

impl Mission {
    /// Reads and parses a mission file (and whatever it includes).
    pub fn load(path: impl AsRef<Path>) -> Result<Mission, MissionError> {
        let path = path.as_ref();
        let text = parse::read_text(path).map_err(|source| MissionError::Io {
            path: path.to_path_buf(),
            source,
        })??;
        Self::parse(&text, path)
    }

    /// Parses mission text; `path` names it in errors and anchors relative includes.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<Mission, MissionError> {
        parse::parse(text, path.as_ref(), |p| std::env::var(p).ok())
    }

    /// A path written in the mission (a log folder, an obstacle file), relative to the mission
    /// file's folder unless it is absolute.
    pub fn relative_path(&self, value: &str) -> PathBuf {
        let p = PathBuf::from(value);
        if p.is_absolute() {
            p
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(p)
        }
    }

    /// `StrictConfig` of `block`, else the mission's global (default false): whether unknown
    /// keys are errors rather than warnings.
    pub fn strict_config(&self, block: &Block) -> Result<bool, MissionError> {
        match block
            .get("StrictConfig")
            .or_else(|| self.global("StrictConfig"))
        {
            Some(e) => e.as_bool(),
            None => Ok(false),
        }
    }

    /// The first global parameter with this key (case-insensitive).
    pub fn global(&self, key: &str) -> Option<&Entry> {
        self.globals.iter().find(|e| e.is(key))
    }

    pub fn global_str(&self, key: &str) -> Option<&str> {
        self.global(key).map(|e| e.value.as_str())
    }

    pub fn global_f64(&self, key: &str) -> Result<Option<f64>, MissionError> {
        self.global(key).map(Entry::as_f64).transpose()
    }

    /// The block for an app's run name (case-insensitive, as MOOS compares names).
    pub fn block(&self, name: &str) -> Option<&Block> {
        self.blocks
            .iter()
            .find(|b| b.name.eq_ignore_ascii_case(name))
    }

    /// The block for an app's run name, or an error that names the file and says how to fix it.
    pub fn require_block(&self, name: &str) -> Result<&Block, MissionError> {
        self.block(name).ok_or_else(|| MissionError::MissingBlock {
            path: self.path.clone(),
            name: name.to_string(),
        })
    }

    /// `ServerHost`, defaulting to `localhost`.
    pub fn server_host(&self) -> &str {
        self.global_str("ServerHost").unwrap_or("localhost")
    }

    /// `ServerPort`, defaulting to 9000; an out-of-range value is an error.
    pub fn server_port(&self) -> Result<u16, MissionError> {
        match self.global("ServerPort") {
            None => Ok(9000),
            Some(e) => {
                let v = e.as_i64()?;
                u16::try_from(v)
                    .map_err(|_| e.bad_value("a TCP port (0-65535)", "use a port such as 9000"))
            }
        }
    }

    /// `MOOSTimeWarp`, defaulting to 1; it must be positive.
    pub fn time_warp(&self) -> Result<f64, MissionError> {
        match self.global("MOOSTimeWarp") {
            None => Ok(1.0),
            Some(e) => {
                let v = e.as_f64()?;
                if v > 0.0 {
                    Ok(v)
                } else {
                    Err(e.bad_value("a positive number", "MOOSTimeWarp = 1 runs in real time"))
                }
            }
        }
    }

    /// `Community`, defaulting to `#1` as the MOOSDB does.
    pub fn community(&self) -> &str {
        self.global_str("Community").unwrap_or("#1")
    }
}

#[cfg(test)]
mod tests;
