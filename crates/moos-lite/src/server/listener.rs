//! The accept loop (mini-redis style): a connection limit, one task per connection, graceful
//! shutdown that stops accepting, tells every session to end and waits for them.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::net::TcpListener;
use tokio::sync::oneshot;
use tokio::task::{JoinHandle, JoinSet};
use tokio_util::sync::CancellationToken;
use tracing::info;

use crate::server::log_limit::limited;
use crate::server::{Counters, ServerConfig, ServerStats, Shared, session};

/// How long shutdown waits for sessions before aborting them.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// Open connections per peer address, for `max_clients_per_address`.
#[derive(Default)]
struct PerAddress(Mutex<HashMap<IpAddr, usize>>);

impl PerAddress {
    /// Counts one more connection from `ip` unless it has `limit` open (0: no limit).
    fn admit(self: &Arc<Self>, ip: IpAddr, limit: usize) -> Option<AddressSlot> {
        let mut m = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let n = m.entry(ip).or_insert(0);
        if limit > 0 && *n >= limit {
            return None;
        }
        *n += 1;
        Some(AddressSlot(self.clone(), ip))
    }
}

/// One open connection's place in its address's count, given back when the session ends
/// (however it ends: aborted tasks drop it too).
struct AddressSlot(Arc<PerAddress>, IpAddr);

impl Drop for AddressSlot {
    fn drop(&mut self) {
        let mut m = (self.0).0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = m.get_mut(&self.1) {
            *n -= 1;
            if *n == 0 {
                m.remove(&self.1);
            }
        }
    }
}

/// `--print_heart_beat`: one line a second on stderr, as the reference's server loop prints.
async fn heart_beat(stop: CancellationToken) {
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            _ = stop.cancelled() => return,
            _ = tick.tick() => {
                let t = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs());
                eprintln!("DB::ServerLoop ticks at {t}");
            }
        }
    }
}

/// `--event_log`: every half second, the DB's new events appended to the file in the
/// reference's layout (`MOOSDBLogger`): local time, event, client, details.
async fn event_log(file: std::fs::File, shared: Arc<Shared>, port: u16, stop: CancellationToken) {
    use std::io::Write;
    let mut out = io::BufWriter::new(file);
    let mut events = Vec::new();
    let line = |out: &mut io::BufWriter<std::fs::File>, name: &str, client: &str, detail: &str| {
        let _ = writeln!(
            out,
            "{:<20} {:<20} {:<15} {} ",
            crate::local_time::event_stamp(),
            name,
            client,
            detail
        );
    };
    line(&mut out, "DBSTART", "MOOSDB", &format!("Port={port}"));
    let _ = out.flush();
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    loop {
        let stopping = tokio::select! {
            _ = stop.cancelled() => true,
            _ = tick.tick() => false,
        };
        if stopping {
            // sessions are ending: give their disconnects a moment to reach the DB
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        events.clear();
        let dropped = shared.lock().db.take_events(&mut events);
        for e in &events {
            line(&mut out, e.kind.name(), &e.client, &e.detail);
        }
        if dropped > 0 {
            line(
                &mut out,
                "DROPPED",
                "MOOSDB",
                &format!("{dropped} events not logged: too many at once"),
            );
        }
        if out.flush().is_err() || stopping {
            return;
        }
    }
}

/// A bound MOOSDB server, not yet running.
pub struct Server {
    listener: TcpListener,
    local_addr: SocketAddr,
    shared: Arc<Shared>,
}

impl Server {
    /// Binds the listening socket (port 0 picks a free port); the DB clock starts now.
    pub async fn bind(config: ServerConfig) -> io::Result<Server> {
        let listener = TcpListener::bind(config.bind).await?;
        let local_addr = listener.local_addr()?;
        Ok(Server {
            listener,
            local_addr,
            shared: Arc::new(Shared::new(config)),
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    pub fn stats(&self) -> ServerStats {
        self.shared.stats()
    }

    /// Serves until `shutdown` completes, then closes every connection and returns.
    pub async fn run(self, shutdown: impl Future<Output = ()>) -> io::Result<()> {
        let Server {
            listener,
            local_addr,
            shared,
        } = self;
        info!(
            addr = %local_addr,
            community = %shared.config.community,
            allow = %shared.config.allow,
            max_clients = shared.config.max_clients,
            max_clients_per_address = shared.config.max_clients_per_address,
            max_packet_size = shared.config.max_packet_size,
            outbox_limit = shared.config.outbox_limit,
            outbox_bytes = shared.config.outbox_bytes,
            outbox_total_bytes = shared.config.outbox_total_bytes,
            "MOOSDB listening"
        );
        let stop = CancellationToken::new();
        let mut sessions = JoinSet::new();
        let mut background = JoinSet::new();
        if shared.config.print_heart_beat {
            background.spawn(heart_beat(stop.clone()));
        }
        if let Some(path) = shared.config.event_log.clone() {
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(|e| {
                    io::Error::new(e.kind(), format!("--event_log {}: {e}", path.display()))
                })?;
            background.spawn(event_log(
                file,
                shared.clone(),
                local_addr.port(),
                stop.clone(),
            ));
        }
        let per_address = Arc::new(PerAddress::default());
        tokio::pin!(shutdown);
        loop {
            tokio::select! {
                _ = &mut shutdown => break,
                Some(_) = sessions.join_next(), if !sessions.is_empty() => {}
                accepted = listener.accept() => match accepted {
                    Ok((stream, peer)) => {
                        if !shared.config.allow.allows(peer.ip()) {
                            // closed before the banner is read: the peer learns nothing
                            Counters::bump(&shared.counters.not_allowed);
                            limited!(shared.log, "not allowed", warn, %peer, "address not in the allow-list: closing the connection");
                            drop(stream);
                            continue;
                        }
                        if sessions.len() >= shared.config.max_clients {
                            Counters::bump(&shared.counters.refused);
                            limited!(shared.log, "limit", warn, %peer, max = shared.config.max_clients, "connection limit reached: closing the new connection");
                            drop(stream);
                            continue;
                        }
                        let Some(slot) = per_address.admit(peer.ip(), shared.config.max_clients_per_address) else {
                            Counters::bump(&shared.counters.refused_per_address);
                            limited!(shared.log, "address limit", warn, %peer, max = shared.config.max_clients_per_address, "connection limit of this address reached: closing the new connection");
                            drop(stream);
                            continue;
                        };
                        Counters::bump(&shared.counters.accepted);
                        let session = session::run(stream, peer, shared.clone(), stop.child_token());
                        sessions.spawn(async move {
                            session.await;
                            drop(slot);
                        });
                    }
                    Err(e) => {
                        // e.g. out of file descriptors: back off instead of spinning
                        limited!(shared.log, "accept", error, error = %e, "accept failed");
                        tokio::time::sleep(Duration::from_millis(100)).await;
                    }
                },
            }
        }
        info!("MOOSDB shutting down");
        drop(listener);
        stop.cancel();
        let drain = async { while sessions.join_next().await.is_some() {} };
        if tokio::time::timeout(SHUTDOWN_GRACE, drain).await.is_err() {
            sessions.abort_all();
        }
        // the event log writes the last disconnects before it ends
        while background.join_next().await.is_some() {}
        Ok(())
    }

    /// Runs the server on its own task; dropping the handle shuts it down too.
    pub fn spawn(self) -> ServerHandle {
        let local_addr = self.local_addr;
        let shared = self.shared.clone();
        let (tx, rx) = oneshot::channel::<()>();
        let join = tokio::spawn(self.run(async move {
            let _ = rx.await;
        }));
        ServerHandle {
            local_addr,
            shared,
            stop: Some(tx),
            join: Some(join),
        }
    }
}

/// A running server.
pub struct ServerHandle {
    local_addr: SocketAddr,
    shared: Arc<Shared>,
    stop: Option<oneshot::Sender<()>>,
    join: Option<JoinHandle<io::Result<()>>>,
}

impl ServerHandle {
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    pub fn stats(&self) -> ServerStats {
        self.shared.stats()
    }

    /// Messages held right now for the client of this name (0 if unknown).
    pub fn outbox_len(&self, client: &str) -> usize {
        self.shared.outbox_len(client)
    }

    /// Stops accepting, closes every connection and waits for the server task.
    pub async fn shutdown(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(join) = self.join.take() {
            let _ = join.await;
        }
    }
}

impl Drop for ServerHandle {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}
