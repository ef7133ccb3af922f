//! The command line every MOOS app takes.

use std::path::PathBuf;

use clap::{Arg, ArgAction, ArgMatches, Command};

/// What the command line said.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AppArgs {
    pub mission: Option<PathBuf>,
    /// `--alias=NAME` or the free second argument.
    pub alias: Option<String>,
    pub moos_host: Option<String>,
    pub moos_port: Option<u16>,
    pub time_warp: Option<f64>,
    pub example: bool,
    pub interface: bool,
    /// `--check`: check the mission's block for this app and exit (0 or 2), touching nothing.
    pub check: bool,
}

pub(crate) fn command(name: &'static str, about: &'static str, version: &'static str) -> Command {
    Command::new(name)
        .about(about)
        .version(version)
        .disable_version_flag(true)
        .arg(Arg::new("version").short('v').long("version").action(ArgAction::Version).help("Print the version and exit"))
        .override_usage(format!("{name} mission.moos [--alias=NAME | NAME] [OPTIONS]"))
        .arg(Arg::new("mission").value_name("MISSION").value_parser(clap::value_parser!(PathBuf)).help("The .moos mission file"))
        .arg(Arg::new("alias_pos").value_name("NAME").help("Run under this name (same as --alias)"))
        .arg(Arg::new("alias").long("alias").value_name("NAME").help("Run under this name: the block `ProcessConfig = NAME` is read and NAME is the MOOS client name"))
        .arg(Arg::new("moos_host").long("moos_host").value_name("HOST").help("MOOSDB host (default: ServerHost of the mission, else localhost)"))
        .arg(Arg::new("moos_port").long("moos_port").value_name("PORT").value_parser(clap::value_parser!(u16)).help("MOOSDB port (default: ServerPort of the mission, else 9000)"))
        .arg(Arg::new("moos_time_warp").long("moos_time_warp").value_name("WARP").value_parser(clap::value_parser!(f64)).help("MOOSTimeWarp (default: MOOSTimeWarp of the mission, else 1)"))
        .arg(Arg::new("example").short('e').long("example").action(ArgAction::SetTrue).help("Print an example configuration block with every parameter explained, and exit"))
        .arg(Arg::new("check").long("check").action(ArgAction::SetTrue).help("Check the configuration block (values, unknown keys) without connecting or creating anything, and exit: 0 when it is good, 2 when it is not"))
        .arg(Arg::new("interface").short('i').long("interface").action(ArgAction::SetTrue).help("Print the variables this app subscribes to and publishes, with units, and exit"))
}

impl AppArgs {
    pub(crate) fn from_matches(m: &ArgMatches) -> Result<AppArgs, String> {
        let alias = match (
            m.get_one::<String>("alias"),
            m.get_one::<String>("alias_pos"),
        ) {
            (Some(a), Some(b)) if a != b => {
                return Err(format!("two different names: --alias={a} and {b}"));
            }
            (Some(a), _) | (None, Some(a)) => Some(a.clone()),
            (None, None) => None,
        };
        let time_warp = m.get_one::<f64>("moos_time_warp").copied();
        if let Some(w) = time_warp
            && !(w.is_finite() && w > 0.0)
        {
            return Err(format!(
                "--moos_time_warp={w}: the warp must be a positive number"
            ));
        }
        Ok(AppArgs {
            mission: m.get_one::<PathBuf>("mission").cloned(),
            alias,
            moos_host: m.get_one::<String>("moos_host").cloned(),
            moos_port: m.get_one::<u16>("moos_port").copied(),
            time_warp,
            example: m.get_flag("example"),
            interface: m.get_flag("interface"),
            check: m.get_flag("check"),
        })
    }

    /// Parses a command line (the first item is the program name).
    pub fn parse_from<I, T>(name: &'static str, args: I) -> Result<AppArgs, String>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        let m = command(name, "", "0")
            .try_get_matches_from(args)
            .map_err(|e| e.to_string())?;
        AppArgs::from_matches(&m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moos_style_command_lines() {
        let a = AppArgs::parse_from("pX", ["pX", "m.moos", "pX_2"]).unwrap();
        assert_eq!(a.mission, Some(PathBuf::from("m.moos")));
        assert_eq!(a.alias.as_deref(), Some("pX_2"));
        let a = AppArgs::parse_from(
            "pX",
            [
                "pX",
                "m.moos",
                "--alias=pX_3",
                "--moos_port=9100",
                "--moos_time_warp=10",
            ],
        )
        .unwrap();
        assert_eq!(a.alias.as_deref(), Some("pX_3"));
        assert_eq!(a.moos_port, Some(9100));
        assert_eq!(a.time_warp, Some(10.0));
        assert!(AppArgs::parse_from("pX", ["pX", "-e"]).unwrap().example);
        assert!(
            AppArgs::parse_from("pX", ["pX", "m.moos", "--check"])
                .unwrap()
                .check
        );
        assert!(
            AppArgs::parse_from("pX", ["pX", "--interface"])
                .unwrap()
                .interface
        );
        assert!(AppArgs::parse_from("pX", ["pX", "m.moos", "a", "--alias=b"]).is_err());
        assert!(AppArgs::parse_from("pX", ["pX", "m.moos", "--moos_time_warp=-1"]).is_err());
        assert!(AppArgs::parse_from("pX", ["pX", "m.moos", "--moos_port=99999"]).is_err());
    }
}
