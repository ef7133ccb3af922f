//! moosdb-lite: a MOOSDB-compatible server (MOOS V10 wire protocol), and a drop-in for MOOSDB.
//!
//! `moosdb-lite [MISSION.moos [RUN_NAME]] [MOOSDB's flags] [--moos_bind=ADDR]
//! [--allow=ADDR[/BITS],...] [--max_clients=N] [--max_clients_per_address=N]
//! [--max_packet_size=BYTES] [--outbox_limit=N] [--outbox_bytes=BYTES]
//! [--outbox_total_bytes=BYTES] [--max_variables=N]`: command-line values win over the mission
//! file's keys (PROTOCOL.md §11). Every flag of `MOOSDB --help` is taken; those with no
//! effect here print one line at startup saying why (`no_effect_notes`).

#![forbid(unsafe_code)]

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use moos_lite::db::ResponseList;
use moos_lite::db::{
    DEFAULT_MAX_VARIABLES, DEFAULT_OUTBOX_BYTES, DEFAULT_OUTBOX_LIMIT, DEFAULT_OUTBOX_TOTAL_BYTES,
};
use moos_lite::mission::{Entry, Mission};
use moos_lite::server::{
    AllowList, AllowRule, DEFAULT_MAX_CLIENTS, DEFAULT_PORT, Server, ServerConfig,
};
use moos_lite::wire::DEFAULT_MAX_PACKET_SIZE;

#[derive(Debug, Parser)]
#[command(
    name = "moosdb-lite",
    version,
    about = "A MOOSDB-compatible server for the MOOS V10 wire protocol",
    long_about = "A MOOSDB-compatible server for the MOOS V10 wire protocol, and a drop-in for \
        MOOSDB: it takes MOOSDB's command line (`moosdb-lite mission.moos [RunName]` as pAntler \
        starts it, and every flag of `MOOSDB --help`) and reads the same mission keys.\n\n\
        Listens on 127.0.0.1 (loopback only) unless --moos_bind says otherwise. Unlike the \
        reference MOOSDB, every client's outbox is bounded, a malformed packet closes that \
        connection, and packet size and client count are limited.\n\n\
        Mission keys (global, else in `ProcessConfig = MOOSDB`): ServerPort, Community, \
        MOOSTimeWarp, ClientTimeout, WarningLatency, tcpnodelay, NoNetwork, WebServerPort. \
        The command line wins over the mission file.\n\n\
        Flags of MOOSDB that have no effect here are accepted, and each prints one line at \
        startup saying why: --moos_suicide_* (no remote-kill listener, a security decision), \
        -d/--dns, -s/--single_threaded, -b/--moos_boost, --audit_port, --webserver_port."
)]
struct Args {
    /// Mission file (MOOSDB's first free parameter); its keys are used unless overridden below.
    mission: Option<PathBuf>,
    /// The run name pAntler passes after the mission file (`MOOSDB`); the DB's settings are
    /// also read from the block of this name.
    run_name: Option<String>,
    /// Mission file, when not given as the first argument.
    #[arg(long = "moos_file", value_name = "FILE")]
    moos_file: Option<PathBuf>,
    /// Port to listen on [default: mission ServerPort, else 9000].
    #[arg(long = "moos_port", value_name = "N")]
    port: Option<u16>,
    /// Community name; the DB publishes as MOOSDB_ followed by it [default: mission Community, else #1].
    #[arg(long = "moos_community", value_name = "NAME")]
    community: Option<String>,
    /// Time warp [default: mission MOOSTimeWarp, else 1].
    #[arg(long = "moos_time_warp", value_name = "X")]
    time_warp: Option<f64>,
    /// Drop a client that sends nothing for this many seconds [default: mission ClientTimeout, else 5].
    #[arg(long = "moos_timeout", value_name = "SECONDS")]
    timeout: Option<f64>,
    /// Print the version and exit.
    #[arg(long = "moos_print_version")]
    print_version: bool,
    /// Plain log lines, no colour (also when stderr is not a terminal, or NO_COLOR is set).
    #[arg(long = "moos_no_colour")]
    no_colour: bool,
    /// Per-client write consolidation, `[client_name:]time_ms,...` (globs allowed), sent to each
    /// async client in its TIMING replies, e.g. `x_app:20,*_instrument:0`.
    #[arg(long = "response", value_name = "LIST")]
    response: Option<String>,
    /// Warn when a client's NOTIFY arrives older than this many milliseconds
    /// [default: mission WarningLatency, else 50].
    #[arg(long = "warning_latency", value_name = "MS")]
    warning_latency: Option<f64>,
    /// Nagle off on every connection (already the default; a mission `tcpnodelay = false` turns it on).
    #[arg(long = "tcpnodelay")]
    tcp_nodelay: bool,
    /// Append connects, disconnects, registrations and variable creations to this file.
    #[arg(long = "event_log", value_name = "FILE")]
    event_log: Option<PathBuf>,
    /// Print a line on stderr every second.
    #[arg(long = "print_heart_beat")]
    print_heart_beat: bool,
    /// Accepted, no effect: no remote-kill listener here (see --help).
    #[arg(long = "moos_suicide_channel", value_name = "ADDR")]
    suicide_channel: Option<String>,
    /// Accepted, no effect: no remote-kill listener here.
    #[arg(long = "moos_suicide_port", value_name = "N")]
    suicide_port: Option<String>,
    /// Accepted, no effect: no remote-kill listener here.
    #[arg(long = "moos_suicide_phrase", value_name = "TEXT")]
    suicide_phrase: Option<String>,
    /// Accepted: there is no remote-kill listener to disable.
    #[arg(long = "moos_suicide_disable")]
    suicide_disable: bool,
    /// Accepted: prints that there is no remote-kill listener.
    #[arg(long = "moos_suicide_print")]
    suicide_print: bool,
    /// Accepted, no effect: clients are never looked up in DNS.
    #[arg(short = 'd', long = "dns")]
    dns: bool,
    /// Accepted, no effect: there is one server and no legacy single-threaded mode.
    #[arg(short = 's', long = "single_threaded")]
    single_threaded: bool,
    /// Accepted, no effect: priorities are the operating system's job (chrt, nice).
    #[arg(short = 'b', long = "moos_boost")]
    boost: bool,
    /// Accepted, no effect: no UDP audit stream (DB_QOS and DB_RWSUMMARY carry the figures).
    #[arg(long = "audit_port", value_name = "N")]
    audit_port: Option<String>,
    /// Accepted, no effect: no web server (moos-scope and the DB_* variables show the DB).
    #[arg(long = "webserver_port", value_name = "N")]
    webserver_port: Option<String>,
    /// Address to listen on. Loopback (127.0.0.1) by default: pass 0.0.0.0 to serve other hosts.
    #[arg(long = "moos_bind", value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    /// Client addresses allowed to connect, comma-separated, each an address or a CIDR network
    /// (192.168.1.0/24); others are closed before the banner [default: any address].
    #[arg(long = "allow", value_name = "ADDR[/BITS],...", value_delimiter = ',')]
    allow: Vec<AllowRule>,
    /// Maximum simultaneous connections; further ones are closed at once.
    #[arg(long = "max_clients", value_name = "N", default_value_t = DEFAULT_MAX_CLIENTS)]
    max_clients: usize,
    /// Maximum simultaneous connections from one address; 0 sets no limit beyond --max_clients
    /// (every app on the vehicle connects from 127.0.0.1).
    #[arg(
        long = "max_clients_per_address",
        value_name = "N",
        default_value_t = 0
    )]
    max_clients_per_address: usize,
    /// Maximum packet size in bytes; a larger packet closes the connection that sent it.
    #[arg(long = "max_packet_size", value_name = "BYTES", default_value_t = DEFAULT_MAX_PACKET_SIZE)]
    max_packet_size: usize,
    /// Messages held per client before its oldest mail is dropped.
    #[arg(long = "outbox_limit", value_name = "N", default_value_t = DEFAULT_OUTBOX_LIMIT)]
    outbox_limit: usize,
    /// Bytes of mail per client (held, and being written) before its oldest mail is dropped.
    #[arg(long = "outbox_bytes", value_name = "BYTES", default_value_t = DEFAULT_OUTBOX_BYTES)]
    outbox_bytes: usize,
    /// Bytes of mail of all clients together (the DB's mail memory); past it the client holding
    /// the most loses its oldest mail.
    #[arg(long = "outbox_total_bytes", value_name = "BYTES", default_value_t = DEFAULT_OUTBOX_TOTAL_BYTES)]
    outbox_total_bytes: usize,
    /// Variables the DB will create; writes that would create more are refused.
    #[arg(long = "max_variables", value_name = "N", default_value_t = DEFAULT_MAX_VARIABLES)]
    max_variables: usize,
}

/// A bad command-line value (exit code 2, as clap's own errors and a bad mission file).
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// The settings a mission file may give the DB (`CMOOSDB::Run`'s mission keys).
#[derive(Debug, Default)]
struct MissionSettings {
    port: Option<u16>,
    community: Option<String>,
    time_warp: Option<f64>,
    client_timeout: Option<f64>,
    warning_latency_ms: Option<f64>,
    tcp_nodelay: Option<bool>,
    /// `NoNetwork = false` asks for DNS look-ups; `WebServerPort` for the web server.
    notes: Vec<String>,
}

/// A key of the DB's, as the reference finds it: a global line, else the DB's own block
/// (`ProcessConfig = RUN_NAME`, else `ProcessConfig = MOOSDB`). The reference takes the first
/// such line anywhere in the file; keys in other apps' blocks are not the DB's and are not read.
fn db_key<'a>(m: &'a Mission, run_name: &str, key: &str) -> Option<&'a Entry> {
    m.global(key).or_else(|| {
        m.block(run_name)
            .or_else(|| m.block("MOOSDB"))
            .and_then(|b| b.get(key))
    })
}

fn mission_settings(path: &PathBuf, run_name: &str) -> Result<MissionSettings> {
    let m = Mission::load(path)?; // its errors name the file
    let key = |k: &str| db_key(&m, run_name, k);
    let port = match key("ServerPort") {
        Some(e) => Some(
            u16::try_from(e.as_i64()?)
                .map_err(|_| e.bad_value("a TCP port (0-65535)", "use a port such as 9000"))?,
        ),
        None => None,
    };
    let positive = |e: &Entry, what: &str| -> Result<f64, moos_lite::mission::MissionError> {
        let v = e.as_f64()?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(e.bad_value(what, "write a positive number"))
        }
    };
    let time_warp = key("MOOSTimeWarp")
        .map(|e| positive(e, "a positive number"))
        .transpose()?;
    let client_timeout = key("ClientTimeout")
        .map(|e| positive(e, "a positive number of seconds"))
        .transpose()?;
    let warning_latency_ms = key("WarningLatency")
        .map(|e| positive(e, "a positive number of milliseconds"))
        .transpose()?;
    let tcp_nodelay = key("tcpnodelay").map(Entry::as_bool).transpose()?;
    let mut notes = Vec::new();
    if let Some(e) = key("NoNetwork")
        && !e.as_bool()?
    {
        notes.push(format!(
            "{}:{}: NoNetwork = {}: no effect here: clients are never looked up in DNS (a look-up can stall on a vehicle with no network)",
            e.at.file.display(),
            e.at.line,
            e.value
        ));
    }
    if let Some(e) = key("WebServerPort") {
        notes.push(format!(
            "{}:{}: WebServerPort = {}: no effect here: there is no web server (moos-scope and the DB_* variables show the DB)",
            e.at.file.display(),
            e.at.line,
            e.value
        ));
    }
    Ok(MissionSettings {
        port,
        community: key("Community").map(|e| e.value.clone()),
        time_warp,
        client_timeout,
        warning_latency_ms,
        tcp_nodelay,
        notes,
    })
}

/// One line for each MOOSDB flag given that has no effect here, saying why.
fn no_effect_notes(args: &Args) -> Vec<String> {
    let mut notes = Vec::new();
    let mut note = |given: bool, flag: &str, why: &str| {
        if given {
            notes.push(format!("{flag}: no effect here: {why}"));
        }
    };
    let suicide = "moosdb-lite has no suicide listener. The reference listens for a pass phrase \
        (multicast) and exits when it hears it: a remote-kill switch for anyone who can reach the \
        vehicle's network, so it is left out on purpose. Stop the DB with SIGINT or SIGTERM";
    note(
        args.suicide_channel.is_some(),
        "--moos_suicide_channel",
        suicide,
    );
    note(args.suicide_port.is_some(), "--moos_suicide_port", suicide);
    note(
        args.suicide_phrase.is_some(),
        "--moos_suicide_phrase",
        suicide,
    );
    note(
        args.suicide_disable,
        "--moos_suicide_disable",
        "there is no suicide listener to disable",
    );
    note(
        args.suicide_print,
        "--moos_suicide_print",
        "there is no suicide listener, so no conditions",
    );
    note(
        args.dns,
        "-d/--dns",
        "clients are never looked up in DNS (a look-up can stall on a vehicle with no network)",
    );
    note(
        args.single_threaded,
        "-s/--single_threaded",
        "one async server serves every client; there is no legacy single-threaded mode",
    );
    note(
        args.boost,
        "-b/--moos_boost",
        "thread priorities are left to the operating system (run the DB under chrt or nice)",
    );
    note(
        args.audit_port.is_some(),
        "--audit_port",
        "no UDP audit stream; DB_QOS and DB_RWSUMMARY carry the same figures on the bus",
    );
    note(
        args.webserver_port.is_some(),
        "--webserver_port",
        "there is no web server (moos-scope and the DB_* variables show the DB)",
    );
    notes
}

fn config(args: &Args) -> Result<(ServerConfig, Vec<String>)> {
    let run_name = args.run_name.as_deref().unwrap_or("MOOSDB");
    let mission_file = args.mission.as_ref().or(args.moos_file.as_ref());
    let mission = match mission_file {
        Some(p) => mission_settings(p, run_name)?,
        None => MissionSettings::default(),
    };
    let port = args.port.or(mission.port).unwrap_or(DEFAULT_PORT);
    let time_warp = args.time_warp.or(mission.time_warp).unwrap_or(1.0);
    if !(time_warp > 0.0 && time_warp.is_finite()) {
        return Err(Usage(format!(
            "--moos_time_warp must be a positive number, got {time_warp}"
        ))
        .into());
    }
    let timeout = args.timeout.or(mission.client_timeout).unwrap_or(5.0);
    if !(timeout > 0.0 && timeout.is_finite()) {
        return Err(Usage(format!(
            "--moos_timeout must be a positive number of seconds, got {timeout}"
        ))
        .into());
    }
    let latency = args
        .warning_latency
        .or(mission.warning_latency_ms)
        .unwrap_or(50.0);
    if !(latency > 0.0 && latency.is_finite()) {
        return Err(Usage(format!(
            "--warning_latency must be a positive number of milliseconds, got {latency}"
        ))
        .into());
    }
    let response = match &args.response {
        Some(r) => ResponseList::parse(r).map_err(|e| Usage(e.to_string()))?,
        None => ResponseList::default(),
    };
    let mut notes = mission.notes;
    notes.extend(no_effect_notes(args));
    let cfg = ServerConfig {
        bind: SocketAddr::new(args.bind, port),
        community: args
            .community
            .clone()
            .or(mission.community)
            .unwrap_or_else(|| "#1".into()),
        time_warp,
        client_timeout: Duration::from_secs_f64(timeout),
        max_clients: args.max_clients.max(1),
        max_clients_per_address: args.max_clients_per_address,
        max_packet_size: args.max_packet_size.max(1024),
        outbox_limit: args.outbox_limit.max(1),
        outbox_bytes: args.outbox_bytes.max(1),
        outbox_total_bytes: args.outbox_total_bytes.max(1),
        max_variables: args.max_variables,
        allow: AllowList::new(args.allow.clone()),
        response,
        warning_latency: Duration::from_secs_f64(latency / 1000.0),
        tcp_nodelay: args.tcp_nodelay || mission.tcp_nodelay.unwrap_or(true),
        event_log: args.event_log.clone(),
        print_heart_beat: args.print_heart_beat,
        ..ServerConfig::default()
    };
    Ok((cfg, notes))
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}

/// Colour only on a terminal, and never with --moos_no_colour or NO_COLOR set.
fn use_colour(args: &Args) -> bool {
    !args.no_colour && moos_lite::app::stderr_colour()
}

/// One thread: the DB is one critical section, so more threads add only wake-ups across them
/// (measured: 1 -> 10 and 10 -> 10 cost a quarter to a third less CPU per message on one).
#[tokio::main(flavor = "current_thread")]
async fn main() -> std::process::ExitCode {
    let args = Args::parse();
    if args.print_version {
        println!("--------------------------------------------------");
        println!(
            "moosdb-lite {} (MOOS V10 wire protocol)",
            env!("CARGO_PKG_VERSION")
        );
        println!("--------------------------------------------------");
        return std::process::ExitCode::SUCCESS;
    }
    // logs on stderr like the apps' (moos-launch reads both streams)
    moos_lite::app::init_stderr_logging("moosdb-lite", "info", use_colour(&args));
    match serve(&args).await {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "moosdb-lite: error: {}",
                moos_lite::app::error_text(e.as_ref())
            );
            // A bad mission file or argument is exit code 2, as for the apps and moos-launch.
            let config = e.chain().any(|c| {
                c.downcast_ref::<moos_lite::mission::MissionError>()
                    .is_some()
                    || c.downcast_ref::<Usage>().is_some()
            });
            std::process::ExitCode::from(if config { 2 } else { 1 })
        }
    }
}

async fn serve(args: &Args) -> Result<()> {
    let (cfg, notes) = config(args)?;
    for n in &notes {
        eprintln!("moosdb-lite: {n}");
    }
    if cfg.response.entries() != ResponseList::default().entries() {
        let list: Vec<String> = cfg
            .response
            .entries()
            .iter()
            .map(|(p, s)| format!("{p}:{:.0}ms", s * 1000.0))
            .collect();
        eprintln!(
            "moosdb-lite: --response: clients matched in this order: {}",
            list.join(", ")
        );
    }
    let bind = cfg.bind;
    let server = Server::bind(cfg)
        .await
        .with_context(|| format!("cannot listen on {bind}"))?;
    server.run(shutdown_signal()).await?;
    Ok(())
}
