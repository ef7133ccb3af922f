//! `pGuideDCF --replay LOG`: the guidance regression replay's command line ([`crate::replay`]).

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use moos_mcap::reader::LogFile;

use crate::replay;

#[derive(Parser, Debug)]
#[command(
    name = "pGuideDCF --replay",
    version,
    about = "Feeds a log's NAV_* and contacts through pGuideDCF's code with the recorded configuration, tick by tick as its DCF_TICK markers say, and compares with the recorded DESIRED_*",
    long_about = "Feeds a log's NAV_* and contacts through pGuideDCF's code with the recorded \
configuration (the log's mission attachment), tick by tick as its DCF_TICK markers say, and \
compares the commands with the recorded DESIRED_*.\n\n\
Exit codes: 0 reproduced exactly; 1 the commands differ or a tick's inputs are not where its \
marker says; 2 the log or the command line could not be used."
)]
struct ReplayArgs {
    /// The MCAP log (pLogMCAP's, or a regression log written by --record).
    #[arg(long = "replay", value_name = "LOG")]
    file: PathBuf,
    /// The guidance's run name (block and source).
    #[arg(long, default_value = "pGuideDCF")]
    name: String,
    /// Overrides a parameter of the recorded block (key=value; repeatable).
    #[arg(long = "set")]
    sets: Vec<String>,
    /// Writes the replay as a regression log (per tick: inputs, DCF_TICK, commands).
    #[arg(long)]
    record: Option<PathBuf>,
    /// How many differences to list.
    #[arg(long, default_value_t = 10)]
    show: usize,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// Whether a command line asks for the replay rather than the app.
pub fn wants_replay(args: &[OsString]) -> bool {
    args.iter()
        .skip(1)
        .any(|a| a == "--replay" || a.to_string_lossy().starts_with("--replay="))
}

/// Runs the replay of a command line that [`wants_replay`].
pub fn main(args: Vec<OsString>) -> ExitCode {
    let args = match ReplayArgs::try_parse_from(args) {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("pGuideDCF: {}", moos_lite::app::error_text(e.as_ref()));
            ExitCode::from(2)
        }
    }
}

fn open(p: &PathBuf) -> Result<LogFile> {
    let f = LogFile::open(p)?; // its errors name the file
    if let Some(d) = &f.damage {
        eprintln!(
            "pGuideDCF: {}: {d}; read up to the last whole message (moos-mcap recover makes a complete file)",
            p.display()
        );
    }
    Ok(f)
}

fn run(args: ReplayArgs) -> Result<ExitCode> {
    let ReplayArgs {
        file,
        name,
        sets,
        record,
        show,
        json,
    } = args;
    let f = open(&file)?;
    let rep = replay::replay_guidance(&f, &name, &sets, show)?;
    if let Some(out) = record {
        let text = replay::edited_mission(&f.mission_text().unwrap_or_default(), &name, &sets)?;
        replay::write_record(&f, &rep, &name, text, &out)?;
    }
    if json {
        let diffs: Vec<_> = rep.diffs.iter().map(|d| serde_json::json!({"time": d.time, "key": d.key, "recorded": d.recorded, "replayed": d.replayed})).collect();
        println!(
            "{}",
            serde_json::json!({"ticks": rep.ticks, "ticks_from": rep.ticks_from, "inputs": rep.inputs, "mark_mismatches": rep.mark_mismatches, "marks_not_found": rep.marks_not_found, "connections": rep.connections, "divergent_ticks": rep.divergent_ticks, "exact": rep.exact(), "max_abs": rep.max_abs, "first_diffs": diffs})
        );
    } else {
        println!(
            "{} ticks (from {}), {} inputs delivered, {} ticks differ",
            rep.ticks, rep.ticks_from, rep.inputs, rep.divergent_ticks
        );
        if rep.mark_mismatches > 0 {
            println!(
                "  {} ticks did not get the inputs their {} names (resynchronised; {} of those inputs not in the log)",
                rep.mark_mismatches,
                replay::TICK_MARK,
                rep.marks_not_found
            );
        }
        for (k, v) in &rep.max_abs {
            println!("  {k:<16} max |recorded - replayed| = {v:.3e}");
        }
        let t0 = rep.trace.first().map_or(0.0, |t| t.0);
        for d in &rep.diffs {
            println!(
                "  t={:>9.3} s  {:<16} recorded {:>12}  replayed {:>12}",
                d.time - t0,
                d.key,
                fmt(d.recorded),
                fmt(d.replayed)
            );
        }
        if rep.exact() {
            println!("reproduced exactly");
        }
    }
    Ok(if rep.exact() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.6}"))
}
