//! moos-scope: watch MOOS variables, like uXMS / umm.
//!
//! Live mode registers for the named variables (or everything with `--all`) and redraws a
//! table; `--once` prints one snapshot and exits, for scripts.

#![forbid(unsafe_code)]

use std::collections::BTreeMap;
use std::io::Write;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Parser;
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::wire::{DataType, Message};

#[derive(Parser, Debug)]
#[command(
    name = "moos-scope",
    version,
    about = "Show MOOS variables (name, value, source, time, type) from a MOOSDB",
    long_about = "Show MOOS variables from a MOOSDB (ours or the C++ one).\n\n\
        Live mode subscribes to the named variables (or to every variable with --all) and \
        redraws a table once per refresh period until interrupted.\n\
        --once prints a single snapshot and exits: with --all (or no variable) it asks the DB \
        for everything with SERVER_REQUEST ALL, whose times are seconds since the DB started; \
        with named variables it registers for them and prints their current values \
        (MOOSTime), showing variables that were never written as '-'.",
    after_help = "Examples:\n  moos-scope NAV_X NAV_Y DESIRED_SPEED\n  moos-scope --all\n  \
        moos-scope --once --moos_port=9001 --all"
)]
struct Args {
    /// MOOSDB host.
    #[arg(long = "moos_host", default_value = "localhost")]
    moos_host: String,
    /// MOOSDB port.
    #[arg(long = "moos_port", default_value_t = 9000)]
    moos_port: u16,
    /// Our MOOS client name (must be unique on the DB).
    #[arg(long = "moos_name", default_value = "moos-scope")]
    moos_name: String,
    /// Show every variable (wildcard registration, or SERVER_REQUEST ALL with --once).
    #[arg(long)]
    all: bool,
    /// Print one snapshot and exit.
    #[arg(long)]
    once: bool,
    /// Live mode: seconds between redraws.
    #[arg(long, default_value_t = 1.0)]
    refresh: f64,
    /// --once: seconds to wait for the DB's answer.
    #[arg(long, default_value_t = 3.0)]
    wait: f64,
    /// Variables to show.
    vars: Vec<String>,
}

#[derive(Debug, Clone)]
struct Row {
    value: String,
    src: String,
    time: f64,
    kind: char,
}

impl Row {
    fn from_msg(m: &Message) -> Row {
        let value = match m.data_type {
            DataType::DOUBLE => format!("{}", m.dval),
            DataType::BINARY => format!("<binary, {} bytes>", m.sval.len()),
            _ => format!("\"{}\"", m.sval_str()),
        };
        Row {
            value,
            src: m.src_str().into_owned(),
            time: m.time,
            kind: m.data_type.as_char(),
        }
    }
}

fn render(rows: &BTreeMap<String, Option<Row>>, out: &mut impl Write) -> std::io::Result<()> {
    let w = rows.keys().map(String::len).max().unwrap_or(8).max(8);
    let vw = rows
        .values()
        .flatten()
        .map(|r| r.value.chars().count().min(60))
        .max()
        .unwrap_or(5)
        .max(5);
    writeln!(
        out,
        "{:<w$}  {:<vw$}  {:<16}  {:>17}  type",
        "variable", "value", "source", "time"
    )?;
    for (k, r) in rows {
        match r {
            Some(r) => {
                let mut v: String = r.value.chars().take(60).collect();
                if r.value.chars().count() > 60 {
                    v.replace_range(v.len() - 3.., "...");
                }
                writeln!(
                    out,
                    "{k:<w$}  {v:<vw$}  {:<16}  {:>17.3}  {}",
                    r.src, r.time, r.kind
                )?
            }
            None => writeln!(out, "{k:<w$}  {:<vw$}  {:<16}  {:>17}  -", "-", "-", "-")?,
        }
    }
    Ok(())
}

#[tokio::main(flavor = "current_thread")]
async fn main() -> std::process::ExitCode {
    match scope().await {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("moos-scope: {}", moos_lite::app::error_text(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}

async fn scope() -> Result<()> {
    moos_lite::app::init_stderr_logging("moos-scope", "warn", moos_lite::app::stderr_colour());
    let args = Args::parse();
    if !args.all && args.vars.is_empty() && !args.once {
        bail!("name some variables or use --all (see --help)");
    }
    let cfg = ClientConfig::new(&args.moos_name).server(&args.moos_host, args.moos_port);
    let (client, mut mail) = Client::connect(cfg)
        .await
        .with_context(|| format!("connecting to {}:{}", args.moos_host, args.moos_port))?;
    let wait = Duration::from_secs_f64(args.wait.max(0.0));
    let mut rows: BTreeMap<String, Option<Row>> =
        args.vars.iter().map(|v| (v.clone(), None)).collect();

    if args.once {
        if args.all || args.vars.is_empty() {
            let replies = client
                .server_request("ALL", wait)
                .await
                .context("SERVER_REQUEST ALL")?;
            for m in &replies {
                rows.insert(m.key_str().into_owned(), Some(Row::from_msg(m)));
            }
        } else {
            for v in &args.vars {
                client.register(v, 0.0).await?;
            }
            // The DB answers a registration with the current value of a written variable.
            let _ = tokio::time::timeout(wait, async {
                while rows.values().any(Option::is_none) {
                    match mail.recv().await {
                        Some(Event::Mail(m)) => {
                            if let Some(slot) = rows.get_mut(m.key_str().as_ref()) {
                                *slot = Some(Row::from_msg(&m));
                            }
                        }
                        Some(_) => {}
                        None => break,
                    }
                }
            })
            .await;
        }
        let mut out = std::io::stdout().lock();
        render(&rows, &mut out)?;
        out.flush()?;
        client.close().await;
        return Ok(());
    }

    if args.all {
        client.register_wildcard("*", "*", 0.0).await?;
    }
    for v in &args.vars {
        client.register(v, 0.0).await?;
    }
    let mut tick = tokio::time::interval(Duration::from_secs_f64(args.refresh.max(0.05)));
    let mut status = String::from("connected");
    loop {
        tokio::select! {
            ev = mail.recv() => match ev {
                Some(Event::Mail(m)) => {
                    let key = m.key_str().into_owned();
                    if args.all || rows.contains_key(&key) {
                        rows.insert(key, Some(Row::from_msg(&m)));
                    }
                }
                Some(Event::Connected { community, .. }) => status = format!("connected, community {community}"),
                Some(Event::Disconnected { reason }) => status = format!("disconnected ({reason}), reconnecting"),
                None => break,
            },
            _ = tick.tick() => {
                let mut out = std::io::stdout().lock();
                // Clear the screen and home the cursor, then the table.
                write!(out, "\x1b[2J\x1b[H")?;
                writeln!(out, "moos-scope {}:{}  {}  MOOSTime {:.3}\n",
                    args.moos_host, args.moos_port, status, client.moos_time())?;
                render(&rows, &mut out)?;
                out.flush()?;
            }
            _ = tokio::signal::ctrl_c() => break,
        }
    }
    client.close().await;
    Ok(())
}
