//! pAntler's job: which processes a mission runs, read from its `ANTLER` block.
//!
//! ```text
//! ProcessConfig = ANTLER
//! {
//!   MSBetweenLaunches = 200
//!   Run = MOOSDB     @ NewConsole = false
//!   Run = uSimAUV    @ NewConsole = false
//!   Run = pGuideDCF  @ NewConsole = false ~ pGuideDCF_alpha
//! }
//! ```
//!
//! Each process is started the way pAntler starts it: `App mission.moos RunName`, where RunName
//! is the `~ Alias`, else the executable's name without its directory, followed by the words of
//! the `ExtraProcessParams = NAME` launch option (`NAME = a,b,c` in the ANTLER block). With
//! `InhibitMOOSParams = true` the mission file and the run name are left out.
//!
//! A line may ask for its process to be started again when it dies, in the same `Key = value`
//! launch options (pAntler has none; the names follow its own):
//!
//! ```text
//!   Run = pLogMCAP @ NewConsole = false, Restart = true, RestartDelay = 1, RestartLimit = 10
//! ```
//!
//! - `Restart = true`: started again when it dies of a signal or exits with a code other than 0
//!   (systemd's `on-failure`). A clean exit (0) is left alone, and so is a refusal of its
//!   configuration (2, at once).
//! - `RestartDelay` (s, default 1, 0.05 to 60): the wait before the first restart. Each restart
//!   that follows a run shorter than [`RESTART_STABLE`] doubles it, up to [`RESTART_DELAY_MAX`]
//!   (the back-off); a run that lasted longer starts again from `RestartDelay`.
//! - `RestartLimit` (default 10, 0 to 1000): restarts at most, over the mission.

use std::time::Duration;

use crate::mission::{Entry, Mission, MissionError};

/// A run shorter than this counts as a crash loop: the next restart waits twice as long.
pub const RESTART_STABLE: Duration = Duration::from_secs(30);
/// The longest wait before a restart, however often the process died.
pub const RESTART_DELAY_MAX: Duration = Duration::from_secs(60);

/// How a process that dies is started again (`Restart = true` and its options).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Restart {
    /// `RestartDelay`: the wait before the first restart, and after a stable run.
    pub delay: Duration,
    /// `RestartLimit`: restarts at most over the mission.
    pub limit: u32,
}

impl Restart {
    /// The wait before the next restart: `delay` after a run of at least [`RESTART_STABLE`]
    /// (`quick` = 0), else doubled for each quick death in a row, at most [`RESTART_DELAY_MAX`].
    pub fn backoff(&self, quick: u32) -> Duration {
        let factor = 2f64.powi(quick.min(20) as i32);
        Duration::from_secs_f64(
            (self.delay.as_secs_f64() * factor).min(
                RESTART_DELAY_MAX
                    .as_secs_f64()
                    .max(self.delay.as_secs_f64()),
            ),
        )
    }

    /// Whether an exit asks for a restart: a signal, or a code other than 0.
    pub fn wanted(code: Option<i32>) -> bool {
        code != Some(0)
    }
}

/// One `Run = ...` line.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// The executable's name (`MOOSDB` for the bus itself).
    pub app: String,
    /// The run name the app takes from `~ Alias`, if given.
    pub alias: Option<String>,
    /// Launch options after `@` (`NewConsole = false`, ...), as written.
    pub options: Vec<(String, String)>,
    /// The words of the `ExtraProcessParams` option, resolved in the ANTLER block.
    pub extra_params: Vec<String>,
    /// `Restart = true` and its back-off: whether and how the process is started again when
    /// it dies.
    pub restart: Option<Restart>,
    /// Where the line is, for messages.
    pub line: usize,
}

impl RunSpec {
    /// The name the process runs under: its alias, else its executable's name without the
    /// directory (pAntler's rule: `Run = ../bin/pHelmIvP` runs as `pHelmIvP`).
    pub fn run_name(&self) -> &str {
        self.alias
            .as_deref()
            .unwrap_or_else(|| self.app.rsplit('/').next().unwrap_or(&self.app))
    }

    /// A launch option's value (option names ignore case, as pAntler's do).
    pub fn option(&self, key: &str) -> Option<&str> {
        self.options
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    }

    /// `InhibitMOOSParams = true`: start the process without the mission file and run name.
    pub fn inhibits_moos_params(&self) -> bool {
        self.option("InhibitMOOSParams").is_some_and(|v| {
            v.eq_ignore_ascii_case("true") || v.parse::<f64>().is_ok_and(|n| n > 0.0)
        })
    }

    /// The arguments pAntler gives this process: `mission RunName` (unless
    /// `InhibitMOOSParams`), then the `ExtraProcessParams` words.
    pub fn launch_args(&self, mission: &str) -> Vec<String> {
        let mut a = Vec::new();
        if !self.inhibits_moos_params() {
            a.push(mission.to_string());
            a.push(self.run_name().to_string());
        }
        a.extend(self.extra_params.iter().cloned());
        a
    }

    /// Whether this line starts the MOOSDB itself.
    pub fn is_moosdb(&self) -> bool {
        self.app.eq_ignore_ascii_case("MOOSDB")
    }

    fn parse(e: &Entry) -> Result<RunSpec, MissionError> {
        let bad = |why: &str| MissionError::BadValue {
            at: e.at.clone(),
            key: e.key.clone(),
            value: e.value.clone(),
            expected: "`App [@ Option = value, ...] [~ Alias]`".into(),
            hint: why.into(),
        };
        let (head, alias) = match e.value.split_once('~') {
            Some((h, a)) => {
                let a = a.trim();
                if a.is_empty() || a.contains(char::is_whitespace) {
                    return Err(bad("the alias after `~` must be one word"));
                }
                (h, Some(a.to_string()))
            }
            None => (e.value.as_str(), None),
        };
        let (app, opts) = match head.split_once('@') {
            Some((a, o)) => (a.trim(), o),
            None => (head.trim(), ""),
        };
        if app.is_empty() || app.contains(char::is_whitespace) {
            return Err(bad(
                "name one executable, e.g. `Run = uSimAUV @ NewConsole = false`",
            ));
        }
        let mut options = Vec::new();
        for o in opts.split(',').map(str::trim).filter(|o| !o.is_empty()) {
            let (k, v) = o
                .split_once('=')
                .ok_or_else(|| bad("launch options are `Key = value`"))?;
            options.push((k.trim().to_string(), v.trim().to_string()));
        }
        let mut spec = RunSpec {
            app: app.to_string(),
            alias,
            options,
            extra_params: Vec::new(),
            restart: None,
            line: e.at.line,
        };
        spec.restart = spec.parse_restart(e)?;
        Ok(spec)
    }

    /// `Restart`, `RestartDelay` and `RestartLimit`; the two numbers only beside `Restart =
    /// true`, so that a misspelt `Restart` is not silently a process never restarted.
    fn parse_restart(&self, e: &Entry) -> Result<Option<Restart>, MissionError> {
        let bad = |expected: &str, hint: &str| MissionError::BadValue {
            at: e.at.clone(),
            key: e.key.clone(),
            value: e.value.clone(),
            expected: expected.into(),
            hint: hint.into(),
        };
        let on = match self.option("Restart") {
            None => false,
            Some(v) if v.eq_ignore_ascii_case("true") => true,
            Some(v) if v.eq_ignore_ascii_case("false") => false,
            Some(_) => {
                return Err(bad(
                    "`Restart = true` or `Restart = false`",
                    "`Restart = true` starts the process again when it dies",
                ));
            }
        };
        let delay = self.option("RestartDelay");
        let limit = self.option("RestartLimit");
        if !on {
            if delay.is_some() || limit.is_some() {
                return Err(bad(
                    "RestartDelay and RestartLimit beside `Restart = true`",
                    "add `Restart = true` to the line, or remove them",
                ));
            }
            return Ok(None);
        }
        let delay = match delay {
            None => 1.0,
            Some(v) => v
                .parse::<f64>()
                .ok()
                .filter(|d| (0.05..=60.0).contains(d))
                .ok_or_else(|| {
                    bad(
                        "RestartDelay in seconds, 0.05 to 60",
                        "e.g. `RestartDelay = 1`: the wait before the first restart",
                    )
                })?,
        };
        let limit = match limit {
            None => 10,
            Some(v) => v
                .parse::<u32>()
                .ok()
                .filter(|n| *n <= 1000)
                .ok_or_else(|| {
                    bad(
                        "RestartLimit, a whole number of restarts from 0 to 1000",
                        "e.g. `RestartLimit = 10`",
                    )
                })?,
        };
        Ok(Some(Restart {
            delay: Duration::from_secs_f64(delay),
            limit,
        }))
    }
}

/// The whole ANTLER block.
#[derive(Debug, Clone, PartialEq)]
pub struct Antler {
    pub runs: Vec<RunSpec>,
    /// `MSBetweenLaunches`: the pause between two launches (milliseconds, 0 to 10 000, default 200).
    pub between_launches: Duration,
}

impl Antler {
    pub fn from_mission(m: &Mission) -> Result<Antler, MissionError> {
        let block = m.require_block("ANTLER")?;
        let mut runs = block
            .all("Run")
            .map(RunSpec::parse)
            .collect::<Result<Vec<_>, _>>()?;
        for (r, e) in runs.iter_mut().zip(block.all("Run")) {
            let Some(name) = r.option("ExtraProcessParams").map(str::to_string) else {
                continue;
            };
            let Some(p) = block.get(&name) else {
                return Err(e.bad_value(
                    &format!("an `{name} = ...` line in the ANTLER block for ExtraProcessParams"),
                    &format!("add `{name} = --flag,--other=1` to the ANTLER block"),
                ));
            };
            r.extra_params = p
                .value
                .split(',')
                .map(str::trim)
                .filter(|w| !w.is_empty())
                .map(str::to_string)
                .collect();
        }
        if runs.is_empty() {
            return Err(MissionError::BadValue {
                at: block.at.clone(),
                key: "Run".into(),
                value: String::new(),
                expected: "at least one `Run = App` line".into(),
                hint: "add `Run = MOOSDB @ NewConsole = false` and a line per app".into(),
            });
        }
        let mut names = std::collections::HashSet::new();
        for r in &runs {
            if !names.insert(r.run_name().to_ascii_lowercase()) {
                return Err(MissionError::BadValue {
                    at: crate::mission::Location {
                        file: m.path.clone(),
                        line: r.line,
                    },
                    key: "Run".into(),
                    value: r.app.clone(),
                    expected: "a run name not used by another line".into(),
                    hint: "give the second copy an alias: `Run = App @ NewConsole = false ~ App_2`"
                        .into(),
                });
            }
        }
        let ms = match block.get("MSBetweenLaunches") {
            Some(e) => {
                let v = e.as_f64()?;
                if !(0.0..=10_000.0).contains(&v) {
                    return Err(MissionError::BadValue {
                        at: e.at.clone(),
                        key: e.key.clone(),
                        value: e.value.clone(),
                        expected: "milliseconds between 0 and 10000".into(),
                        hint: "the usual value is 200".into(),
                    });
                }
                v
            }
            None => 200.0,
        };
        Ok(Antler {
            runs,
            between_launches: Duration::from_secs_f64(ms / 1000.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn antler(text: &str) -> Result<Antler, MissionError> {
        Antler::from_mission(&Mission::parse(text, "m.moos").unwrap())
    }

    #[test]
    fn runs_aliases_and_options() {
        let a = antler(
            "ProcessConfig = ANTLER\n{\n MSBetweenLaunches = 50\n Run = MOOSDB @ NewConsole = false\n \
             Run = uSimAUV @ NewConsole = false\n Run = pGuideDCF @ NewConsole = false ~ pGuideDCF_a\n Run = pLogMCAP\n}\n",
        )
        .unwrap();
        assert_eq!(a.between_launches, Duration::from_millis(50));
        assert_eq!(a.runs.len(), 4);
        assert!(a.runs[0].is_moosdb());
        assert_eq!(
            a.runs[1].options,
            vec![("NewConsole".to_string(), "false".to_string())]
        );
        assert_eq!(a.runs[2].app, "pGuideDCF");
        assert_eq!(a.runs[2].run_name(), "pGuideDCF_a");
        assert_eq!(a.runs[3].run_name(), "pLogMCAP");
        assert_eq!(a.runs[3].line, 7);
    }

    #[test]
    fn launch_lines_are_pantlers() {
        let a = antler(
            "ProcessConfig = ANTLER\n{\n Run = MOOSDB @ NewConsole = false, ExtraProcessParams = DbArgs\n \
             Run = ../bin/pHelmIvP @ NewConsole = false\n Run = uTimerScript @ NewConsole = false ~ uTimer_b\n \
             Run = iGPS @ inhibitmoosparams = true, ExtraProcessParams = gps\n \
             DbArgs = --moos_suicide_disable, --response=*:0\n gps = /dev/ttyS0,4800\n}\n",
        )
        .unwrap();
        let args: Vec<Vec<String>> = a.runs.iter().map(|r| r.launch_args("m.moos")).collect();
        assert_eq!(
            args,
            vec![
                vec![
                    "m.moos",
                    "MOOSDB",
                    "--moos_suicide_disable",
                    "--response=*:0"
                ],
                vec!["m.moos", "pHelmIvP"],
                vec!["m.moos", "uTimer_b"],
                vec!["/dev/ttyS0", "4800"],
            ]
            .into_iter()
            .map(|v| v.into_iter().map(String::from).collect::<Vec<_>>())
            .collect::<Vec<_>>()
        );
        assert_eq!(a.runs[1].run_name(), "pHelmIvP");
        let e = antler("ProcessConfig = ANTLER\n{\n Run = uX @ ExtraProcessParams = nope\n}\n")
            .unwrap_err();
        assert_eq!(e.location().unwrap().line, 3);
    }

    #[test]
    fn restart_options_and_their_backoff() {
        let a = antler(
            "ProcessConfig = ANTLER\n{\n Run = MOOSDB @ NewConsole = false\n \
             Run = pLogMCAP @ NewConsole = false, Restart = true\n \
             Run = iIver2 @ restart = TRUE, RestartDelay = 0.5, RestartLimit = 3\n \
             Run = uSimAUV @ Restart = false\n}\n",
        )
        .unwrap();
        assert_eq!(a.runs[0].restart, None);
        let r = a.runs[1].restart.unwrap();
        assert_eq!((r.delay, r.limit), (Duration::from_secs(1), 10));
        let r = a.runs[2].restart.unwrap();
        assert_eq!((r.delay, r.limit), (Duration::from_millis(500), 3));
        assert_eq!(a.runs[3].restart, None);
        // the back-off doubles for each quick death in a row, up to a minute
        let waits: Vec<f64> = (0..10).map(|q| r.backoff(q).as_secs_f64()).collect();
        assert_eq!(waits[..5], [0.5, 1.0, 2.0, 4.0, 8.0]);
        assert_eq!(waits[8], 60.0);
        assert_eq!(waits[9], 60.0);
        assert!(Restart::wanted(None) && Restart::wanted(Some(1)) && !Restart::wanted(Some(0)));
        // refusals name the line
        for bad in [
            "Run = uX @ Restart = yes",
            "Run = uX @ Restart = true, RestartDelay = 0",
            "Run = uX @ Restart = true, RestartDelay = x",
            "Run = uX @ Restart = true, RestartLimit = -1",
            "Run = uX @ RestartDelay = 1",
        ] {
            let e = antler(&format!("ProcessConfig = ANTLER\n{{\n {bad}\n}}\n")).unwrap_err();
            assert_eq!(e.location().unwrap().line, 3, "{bad}");
        }
    }

    #[test]
    fn errors_name_the_line() {
        let e = antler("ProcessConfig = ANTLER\n{\n Run = a b @ x = 1\n}\n").unwrap_err();
        assert_eq!(e.location().unwrap().line, 3);
        let e = antler("ProcessConfig = ANTLER\n{\n Run = uX\n Run = uX\n}\n").unwrap_err();
        assert_eq!(e.location().unwrap().line, 4);
        let e = antler("ProcessConfig = ANTLER\n{\n Run = uX @ NewConsole\n}\n").unwrap_err();
        assert_eq!(e.location().unwrap().line, 3);
        assert!(antler("ProcessConfig = ANTLER\n{\n}\n").is_err());
        assert!(matches!(
            antler("A = 1\n"),
            Err(MissionError::MissingBlock { .. })
        ));
    }
}
