//! moos-mcap: the offline tool for MOOS logs in MCAP — info, cat, recover, alog conversion,
//! replay into a live MOOSDB. The guidance regression replay is pGuideDCF's (`pGuideDCF --replay`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use moos_lite::db::filter::wild_cmp;
use moos_mcap::reader::LogFile;
use moos_mcap::{alog, recover, replay, writer};

#[derive(Parser)]
#[command(
    name = "moos-mcap",
    version,
    about = "MOOS logs in MCAP: info, cat, recover, alog conversion, replay (the guidance regression replay is pGuideDCF --replay)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Duration, channels, message counts and sources of a log.
    Info {
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// One line: messages, duration, channels.
        #[arg(long)]
        short: bool,
    },
    /// The messages as text: time (s after the first), key, source, type, value.
    Cat {
        file: PathBuf,
        /// Only these variables (globs; repeatable).
        #[arg(long = "var")]
        vars: Vec<String>,
        /// Only from these sources (globs; repeatable).
        #[arg(long = "source")]
        sources: Vec<String>,
        /// From this many seconds after the first message.
        #[arg(long)]
        start: Option<f64>,
        /// Up to this many seconds after the first message.
        #[arg(long)]
        end: Option<f64>,
        /// One JSON record per line (the file's own encoding) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Rewrites a truncated or damaged file as a complete one, keeping every whole message.
    Recover { input: PathBuf, output: PathBuf },
    /// Writes pLogger's .alog text (header included) from a log.
    ToAlog { input: PathBuf, output: PathBuf },
    /// Reads pLogger's .alog text into a log; types are inferred as the MOOS-IvP alog tools do.
    FromAlog {
        input: PathBuf,
        output: PathBuf,
        /// The community to record (an alog does not say).
        #[arg(long, default_value = "")]
        community: String,
    },
    /// Republishes a log into a running MOOSDB under the original source names.
    Replay {
        file: PathBuf,
        /// Time warp over the recorded MOOS time, 0.1 to 100.
        #[arg(long, default_value_t = 1.0)]
        warp: f64,
        /// As fast as the bus takes (ignores --warp).
        #[arg(long)]
        fast: bool,
        #[arg(long)]
        start: Option<f64>,
        #[arg(long)]
        end: Option<f64>,
        #[arg(long = "include-var")]
        include_vars: Vec<String>,
        #[arg(long = "exclude-var")]
        exclude_vars: Vec<String>,
        #[arg(long = "include-source")]
        include_sources: Vec<String>,
        #[arg(long = "exclude-source")]
        exclude_sources: Vec<String>,
        #[arg(long = "moos_host", default_value = "localhost")]
        host: String,
        #[arg(long = "moos_port", default_value_t = 9000)]
        port: u16,
        /// The replaying client's name.
        #[arg(long, default_value = "uPlayback")]
        name: String,
        /// Print the throughput as JSON at the end.
        #[arg(long)]
        json: bool,
    },
}

fn open(p: &PathBuf) -> Result<LogFile> {
    let f = LogFile::open(p)?; // its errors name the file
    if let Some(d) = &f.damage {
        eprintln!(
            "moos-mcap: {}: {d}; read up to the last whole message (moos-mcap recover makes a complete file)",
            p.display()
        );
    }
    Ok(f)
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("moos-mcap: {}", moos_lite::app::error_text(e.as_ref()));
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.cmd {
        Cmd::Info { file, json, short } => info(&file, json, short),
        Cmd::Cat {
            file,
            vars,
            sources,
            start,
            end,
            json,
        } => cat(&file, &vars, &sources, start, end, json),
        Cmd::Recover { input, output } => {
            let f = open(&input)?;
            let w = std::io::BufWriter::new(
                std::fs::File::create(&output)
                    .with_context(|| format!("writing {}", output.display()))?,
            );
            let n = recover::rewrite(&f, w)?;
            println!(
                "{}: {n} messages, {} channels{}",
                output.display(),
                f.channels.len(),
                if f.complete {
                    " (the input was complete)"
                } else {
                    ""
                }
            );
            Ok(ExitCode::SUCCESS)
        }
        Cmd::ToAlog { input, output } => to_alog(&input, &output),
        Cmd::FromAlog {
            input,
            output,
            community,
        } => from_alog(&input, &output, &community),
        Cmd::Replay {
            file,
            warp,
            fast,
            start,
            end,
            include_vars,
            exclude_vars,
            include_sources,
            exclude_sources,
            host,
            port,
            name,
            json,
        } => {
            let f = open(&file)?;
            let filters = replay::Filters {
                include_vars,
                exclude_vars,
                include_sources,
                exclude_sources,
            };
            let (_, msgs) = replay::select(&f, &filters, &replay::Window { start, end })?;
            let opts = replay::ReplayOptions {
                warp: (!fast).then_some(warp),
                host,
                port,
                name,
                progress: true,
            };
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()?;
            let st = rt.block_on(replay::replay(&msgs, &opts))?;
            let rate = st.messages as f64 / st.seconds.max(1e-9);
            if json {
                println!(
                    "{}",
                    serde_json::json!({"messages": st.messages, "seconds": st.seconds, "log_seconds": st.log_seconds, "messages_per_s": rate, "dropped": st.dropped})
                );
            } else {
                println!(
                    "replayed {} messages ({:.1} s of log) in {:.2} s: {:.0} messages/s",
                    st.messages, st.log_seconds, st.seconds, rate
                );
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn info(file: &PathBuf, json: bool, short: bool) -> Result<ExitCode> {
    let f = open(file)?;
    let mut counts: BTreeMap<String, (u64, String)> = BTreeMap::new();
    let mut sources: BTreeMap<String, u64> = BTreeMap::new();
    let (mut tmin, mut tmax) = (u64::MAX, 0u64);
    for m in &f.messages {
        tmin = tmin.min(m.log_time);
        tmax = tmax.max(m.log_time);
        let c = f.channels.get(&m.channel);
        let ty = c
            .and_then(|c| c.metadata.get("moos.type").cloned())
            .unwrap_or_else(|| {
                c.and_then(|c| f.schemas.get(&c.schema_id))
                    .map(|s| s.name.clone())
                    .unwrap_or_default()
            });
        counts.entry(m.topic.to_string()).or_insert((0, ty)).0 += 1;
    }
    for (_, m) in f.moos_messages() {
        if let Ok(m) = m {
            *sources.entry(m.src_str().into_owned()).or_default() += 1;
        }
    }
    let dur = if tmax >= tmin {
        (tmax - tmin) as f64 / 1e9
    } else {
        0.0
    };
    let moos = f.moos_messages().count();
    if short {
        println!(
            "{moos} messages over {dur:.1} s in {} channels{}",
            f.channels.len(),
            if f.complete { "" } else { ", incomplete" }
        );
        return Ok(ExitCode::SUCCESS);
    }
    if json {
        println!(
            "{}",
            serde_json::json!({
                "complete": f.complete, "damage": f.damage, "bytes": f.bytes, "duration_s": dur,
                "messages": f.messages.len(), "moos_messages": moos, "channels": f.channels.len(),
                "topics": counts.iter().map(|(k, (n, t))| (k.clone(), serde_json::json!({"count": n, "type": t}))).collect::<serde_json::Map<_, _>>(),
                "sources": sources, "metadata": f.metadata.iter().map(|(n, m)| (n.clone(), serde_json::json!(m))).collect::<serde_json::Map<_, _>>(),
                "attachments": f.attachments.iter().map(|a| a.name.clone()).collect::<Vec<_>>(),
            })
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "file       {} ({} bytes, {})",
        file.display(),
        f.bytes,
        if f.complete { "complete" } else { "incomplete" }
    );
    println!("duration   {dur:.3} s (log time)");
    println!(
        "messages   {} ({} MOOS, {} derived) in {} channels",
        f.messages.len(),
        moos,
        f.messages.len() - moos,
        f.channels.len()
    );
    for (n, m) in &f.metadata {
        println!(
            "metadata   {n}: {}",
            m.iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for a in &f.attachments {
        println!(
            "attachment {} ({}, {} bytes)",
            a.name,
            a.media_type,
            a.data.len()
        );
    }
    println!(
        "sources    {}",
        sources
            .iter()
            .map(|(s, n)| format!("{s} ({n})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("channels");
    for (t, (n, ty)) in &counts {
        println!("  {t:<28} {ty:<22} {n}");
    }
    Ok(ExitCode::SUCCESS)
}

fn matches(pats: &[String], s: &[u8]) -> bool {
    pats.is_empty() || pats.iter().any(|p| wild_cmp(p.as_bytes(), s))
}

fn cat(
    file: &PathBuf,
    vars: &[String],
    sources: &[String],
    start: Option<f64>,
    end: Option<f64>,
    json: bool,
) -> Result<ExitCode> {
    use std::io::Write;
    let f = open(file)?;
    let t0 = f
        .moos_messages()
        .find_map(|(_, m)| m.ok().map(|m| m.time))
        .unwrap_or(0.0);
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    for (lm, m) in f.moos_messages() {
        let m = m.with_context(|| format!("channel {}", lm.topic))?;
        let rel = m.time - t0;
        if start.is_some_and(|s| rel < s) || end.is_some_and(|e| rel > e) {
            continue;
        }
        if !matches(vars, &m.key) || !matches(sources, &m.src) {
            continue;
        }
        let r = if json {
            writeln!(out, "{}", String::from_utf8_lossy(&lm.data))
        } else {
            writeln!(
                out,
                "{rel:<10.3} {:<20} {:<16} {} {}",
                m.key_str(),
                m.src_str(),
                m.data_type.as_char(),
                alog::value_text(&m)
            )
        };
        if r.is_err() {
            break; // a closed pipe (| head)
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn to_alog(input: &PathBuf, output: &PathBuf) -> Result<ExitCode> {
    let f = open(input)?;
    let meta = f.moos_metadata().cloned().unwrap_or_default();
    let mut msgs = Vec::new();
    for (lm, m) in f.moos_messages() {
        msgs.push(m.with_context(|| format!("channel {}", lm.topic))?);
    }
    // LOGSTART: the alog's own (a file made by from-alog), else the logger's start in MOOS time,
    // else the first message's time
    let logstart_text = meta
        .get("alog.logstart")
        .or_else(|| meta.get(moos_mcap::logger::APP_START_KEY))
        .cloned()
        .unwrap_or_else(|| alog::logstart_text(msgs.first().map_or(0.0, |m| m.time)));
    let logstart: f64 = logstart_text.trim().parse().context("LOGSTART")?;
    // FILE OPENED ON: the alog's own, else the wall-clock date the log was opened, else (a file
    // from before that was recorded) LOGSTART taken back out of warped MOOS time
    let opened_on = match meta.get("alog.opened_on") {
        Some(t) => t.clone(),
        None => {
            let unix = match meta.get(moos_mcap::logger::OPENED_UNIX_KEY) {
                Some(t) => t.parse::<f64>().context("opened_unix")?,
                None => {
                    let warp = meta
                        .get("time_warp")
                        .and_then(|w| w.parse::<f64>().ok())
                        .filter(|w| *w > 0.0)
                        .unwrap_or(1.0);
                    logstart / warp
                }
            };
            moos_lite::local_time::ctime(unix.floor() as i64)
        }
    };
    let h = alog::Header {
        logfile: meta
            .get("alog.logfile")
            .cloned()
            .unwrap_or_else(|| output.display().to_string()),
        opened_on,
        logstart_text,
        logstart,
    };
    let mut text = String::new();
    alog::write_header(&mut text, &h);
    for m in &msgs {
        alog::write_line(&mut text, m, logstart);
    }
    std::fs::write(output, text).with_context(|| format!("writing {}", output.display()))?;
    println!("{}: {} lines", output.display(), msgs.len());
    Ok(ExitCode::SUCCESS)
}

fn from_alog(input: &PathBuf, output: &PathBuf, community: &str) -> Result<ExitCode> {
    let text =
        std::fs::read_to_string(input).with_context(|| format!("reading {}", input.display()))?;
    let (h, entries) = alog::parse(&text).with_context(|| input.display().to_string())?;
    let start_ns = moos_mcap::time::moos_time_ns(h.logstart);
    let run = writer::RunInfo {
        community: community.to_string(),
        time_warp: 1.0,
        mission_path: String::new(),
        writer: format!("moos-mcap {} from-alog", env!("CARGO_PKG_VERSION")),
        start_ns,
        extra: [
            ("alog.logfile".to_string(), h.logfile.clone()),
            ("alog.opened_on".to_string(), h.opened_on.clone()),
            ("alog.logstart".to_string(), h.logstart_text.clone()),
            ("alog.source".to_string(), input.display().to_string()),
            ("alog.types".to_string(), "inferred as MOOS-IvP's alog tools do: a number (sign, digits, one point, no exponent) is a double, anything else a string".to_string()),
        ].into(),
        ..Default::default()
    };
    let file = std::io::BufWriter::new(
        std::fs::File::create(output).with_context(|| format!("writing {}", output.display()))?,
    );
    let mut w = writer::LogWriter::new(file, &run, Default::default())?;
    let mut last = 0u64;
    let mut doubles = 0;
    let mut keys = BTreeSet::new();
    for e in &entries {
        let m = e.to_message(&h, community);
        doubles += m.is_double() as usize;
        keys.insert(e.key.clone());
        let ns = moos_mcap::time::moos_time_ns(m.time).max(last + 1);
        last = ns;
        w.write_moos(&m, ns)?;
    }
    w.finish()?;
    println!(
        "{}: {} messages, {} variables; types inferred as MOOS-IvP does (a number is a double, anything else a string): {} doubles, {} strings",
        output.display(),
        entries.len(),
        keys.len(),
        doubles,
        entries.len() - doubles
    );
    if entries.is_empty() {
        bail!("{}: no entries", input.display());
    }
    Ok(ExitCode::SUCCESS)
}
