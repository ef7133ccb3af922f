//! moosdb-lite: a MOOSDB-compatible server (MOOS V10 wire protocol).
//!
//! `moosdb-lite [MISSION.moos] [--moos_port=N] [--moos_community=C] [--moos_time_warp=W]
//! [--moos_timeout=S] [--moos_bind=ADDR] [--allow=ADDR[/BITS],...] [--max_clients=N]
//! [--max_clients_per_address=N]
//! [--max_packet_size=BYTES] [--outbox_limit=N] [--outbox_bytes=BYTES] [--outbox_total_bytes=BYTES]
//! [--max_variables=N]`: command-line values win
//! over the mission file's `ServerPort`, `Community` and `MOOSTimeWarp` (PROTOCOL.md §11).

#![forbid(unsafe_code)]

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use moos_lite::db::{
    DEFAULT_MAX_VARIABLES, DEFAULT_OUTBOX_BYTES, DEFAULT_OUTBOX_LIMIT, DEFAULT_OUTBOX_TOTAL_BYTES,
};
use moos_lite::mission::Mission;
use moos_lite::server::{
    AllowList, AllowRule, DEFAULT_MAX_CLIENTS, DEFAULT_PORT, Server, ServerConfig,
};
use moos_lite::wire::DEFAULT_MAX_PACKET_SIZE;

#[derive(Debug, Parser)]
#[command(
    name = "moosdb-lite",
    version,
    about = "A MOOSDB-compatible server for the MOOS V10 wire protocol",
    long_about = "A MOOSDB-compatible server for the MOOS V10 wire protocol.\n\n\
        Listens on 127.0.0.1 (loopback only) unless --moos_bind says otherwise. Unlike the \
        reference MOOSDB, every client's outbox is bounded, a malformed packet closes that \
        connection, and packet size and client count are limited."
)]
struct Args {
    /// Mission file; its ServerPort, Community and MOOSTimeWarp are used unless overridden below.
    mission: Option<PathBuf>,
    /// Port to listen on [default: mission ServerPort, else 9000].
    #[arg(long = "moos_port", value_name = "N")]
    port: Option<u16>,
    /// Community name; the DB publishes as MOOSDB_ followed by it [default: mission Community, else #1].
    #[arg(long = "moos_community", value_name = "NAME")]
    community: Option<String>,
    /// Time warp [default: mission MOOSTimeWarp, else 1].
    #[arg(long = "moos_time_warp", value_name = "X")]
    time_warp: Option<f64>,
    /// Drop a client that sends nothing for this many seconds.
    #[arg(long = "moos_timeout", value_name = "SECONDS", default_value_t = 5.0)]
    timeout: f64,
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

/// The settings a mission file may give the DB.
#[derive(Debug, Default)]
struct MissionSettings {
    port: Option<u16>,
    community: Option<String>,
    time_warp: Option<f64>,
}

fn mission_settings(path: &PathBuf) -> Result<MissionSettings> {
    let m =
        Mission::load(path).with_context(|| format!("reading mission file {}", path.display()))?;
    let port = match m.global("ServerPort") {
        Some(_) => Some(m.server_port()?),
        None => None,
    };
    let time_warp = match m.global("MOOSTimeWarp") {
        Some(_) => Some(m.time_warp()?),
        None => None,
    };
    Ok(MissionSettings {
        port,
        community: m.global("Community").map(|_| m.community().to_string()),
        time_warp,
    })
}

fn config(args: &Args) -> Result<ServerConfig> {
    let mission = match &args.mission {
        Some(p) => mission_settings(p)?,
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
    if !(args.timeout > 0.0 && args.timeout.is_finite()) {
        return Err(Usage(format!(
            "--moos_timeout must be a positive number of seconds, got {}",
            args.timeout
        ))
        .into());
    }
    Ok(ServerConfig {
        bind: SocketAddr::new(args.bind, port),
        community: args
            .community
            .clone()
            .or(mission.community)
            .unwrap_or_else(|| "#1".into()),
        time_warp,
        client_timeout: Duration::from_secs_f64(args.timeout),
        max_clients: args.max_clients.max(1),
        max_clients_per_address: args.max_clients_per_address,
        max_packet_size: args.max_packet_size.max(1024),
        outbox_limit: args.outbox_limit.max(1),
        outbox_bytes: args.outbox_bytes.max(1),
        outbox_total_bytes: args.outbox_total_bytes.max(1),
        max_variables: args.max_variables,
        allow: AllowList::new(args.allow.clone()),
        ..ServerConfig::default()
    })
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

#[tokio::main]
async fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        // logs on stderr like the apps' (moos-launch reads both streams)
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    match serve(&args).await {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("moosdb-lite: error: {e:#}");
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
    let cfg = config(args)?;
    let bind = cfg.bind;
    let server = Server::bind(cfg)
        .await
        .with_context(|| format!("cannot listen on {bind}"))?;
    server.run(shutdown_signal()).await?;
    Ok(())
}
