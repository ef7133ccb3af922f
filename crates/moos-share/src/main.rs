use moos_lite::app::{AppArgs, MoosApp, run_with_args};
use moos_share::app::{PShareLite, set_command_line};
use moos_share::config::CommandLine;

fn main() -> std::process::ExitCode {
    let (cl, rest) = CommandLine::extract(std::env::args().collect());
    set_command_line(cl);
    match AppArgs::from_command_line(&PShareLite::info(), rest) {
        Ok(args) => run_with_args::<PShareLite>(args),
        Err(code) => code,
    }
}
