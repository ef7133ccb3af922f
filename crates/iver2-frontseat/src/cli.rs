//! The command line: `iver2-frontseat mission.moos [RunName]`, as moos-launch starts every
//! process, with `-e`, `--check` and `--help`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use iver2_frontseat::config::{EXAMPLE, NAME};
use iver2_frontseat::{FrontSeatError, Setup};

#[derive(Parser, Debug)]
#[command(
    name = "iver2-frontseat",
    version,
    about = "A simulated Iver 2 front seat (OceanServer Remote Helm) at the far end of a pty, serial or TCP line",
    long_about = "A simulated Iver 2 front seat: the vehicle's dynamics (uSimAUV's), its heading, speed and \
depth loops, the modes, the $OMS timeout and scheduled faults, behind the serial protocol of the \
OceanServer front seat. It has no MOOS connection: the backseat (iIver2) talks to it over the line, \
so it can run on a second computer at the far end of a real serial cable.\n\n\
Reads `ProcessConfig = <RunName>` (default iver2-frontseat) and the globals LatOrigin, LongOrigin \
(required) and MOOSTimeWarp of the mission. `-e` prints the block with every key, its unit and \
default. Logs on stderr; SIGINT or SIGTERM stops it cleanly (the pty symlink removed).\n\n\
Exit codes: 0 stopped by a signal, or --check found the block good; 2 a bad mission file, block \
or command line; 1 the link could not be opened."
)]
struct Args {
    /// The .moos mission file.
    mission: Option<PathBuf>,
    /// The block to read, `ProcessConfig = <RunName>`.
    run_name: Option<String>,
    /// The same as the free RunName.
    #[arg(long, value_name = "NAME")]
    alias: Option<String>,
    /// Print an example configuration block with every key, its unit and default, and exit.
    #[arg(short = 'e', long)]
    example: bool,
    /// Check the configuration block (values, unknown keys, the obstacle file) without opening
    /// the link or creating any file, and exit: 0 when it is good, 2 when it is not.
    #[arg(long)]
    check: bool,
}

pub fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    if args.example {
        println!("{EXAMPLE}");
        return ExitCode::SUCCESS;
    }
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{NAME}: {}", moos_lite::app::error_text(e.as_ref()));
            match e.downcast_ref::<FrontSeatError>() {
                Some(FrontSeatError::Link { .. } | FrontSeatError::Runtime(_)) => ExitCode::FAILURE,
                _ => ExitCode::from(2),
            }
        }
    }
}

fn run(args: Args) -> Result<ExitCode> {
    let Some(mission) = args.mission else {
        eprintln!(
            "{NAME}: no mission file given (usage: {NAME} mission.moos [RunName]; -e prints an example block)"
        );
        return Ok(ExitCode::from(2));
    };
    let run_name = match (args.alias, args.run_name) {
        (Some(a), Some(b)) if a != b => {
            eprintln!("{NAME}: two different names: --alias={a} and {b}");
            return Ok(ExitCode::from(2));
        }
        (Some(a), _) | (None, Some(a)) => a,
        (None, None) => NAME.to_string(),
    };
    let setup = Setup::load(&mission, &run_name).map_err(FrontSeatError::from)?;
    if args.check {
        for w in &setup.warnings {
            eprintln!("{NAME}: config warning: {w}");
        }
        eprintln!(
            "{NAME}: configuration of {run_name} OK ({} warnings)",
            setup.warnings.len()
        );
        return Ok(ExitCode::SUCCESS);
    }
    iver2_frontseat::run(setup)?;
    Ok(ExitCode::SUCCESS)
}
