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

use std::time::Duration;

use crate::mission::{Entry, Mission, MissionError};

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
        Ok(RunSpec {
            app: app.to_string(),
            alias,
            options,
            extra_params: Vec::new(),
            line: e.at.line,
        })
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
