//! The connect / run / reconnect loop of one client.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use tokio::net::TcpStream;
use tokio_util::codec::FramedRead;
use tracing::{debug, info, warn};

use crate::client::handle::{ConnState, Inner};
use crate::client::handshake::{Welcome, handshake, is_own_host};
use crate::client::subscriptions::is_subscription_msg;
use crate::client::{ClientError, Event, connection};
use crate::wire::PacketCodec;

type Halves = (
    FramedRead<tokio::net::tcp::OwnedReadHalf, PacketCodec>,
    tokio::net::tcp::OwnedWriteHalf,
    Welcome,
);

async fn connect_once(inner: &Inner) -> Result<Halves, ClientError> {
    let cfg = &inner.cfg;
    let attempt = async {
        let addr = format!("{}:{}", cfg.host, cfg.port);
        let stream = TcpStream::connect((cfg.host.as_str(), cfg.port))
            .await
            .map_err(|source| ClientError::Connect { addr, source })?;
        // libMOOS is built with Nagle off (§9).
        stream.set_nodelay(true)?;
        let (r, mut w) = stream.into_split();
        // a pausing reader takes what piled up in one read
        let capacity = if cfg.read_pause.is_zero() {
            8 << 10
        } else {
            256 << 10
        };
        let mut reader =
            FramedRead::with_capacity(r, PacketCodec::new(cfg.max_packet_size), capacity);
        let welcome = handshake(
            &cfg.name,
            &inner.clock,
            cfg.time_correction,
            &mut reader,
            &mut w,
        )
        .await?;
        Ok((reader, w, welcome))
    };
    match tokio::time::timeout(cfg.handshake_timeout, attempt).await {
        Ok(r) => r,
        Err(_) => Err(ClientError::Timeout),
    }
}

/// Puts every subscription at the front of the outbox, replacing any subscription messages
/// still queued (they are superseded by the kept state), so the DB hears them first.
fn requeue_subscriptions(inner: &Inner) {
    let subs = inner.subs();
    let msgs = subs.messages(&inner.cfg.name, inner.clock.moos_time());
    inner
        .outbox
        .replace_front(|m| !is_subscription_msg(m), msgs);
}

pub async fn supervise(
    inner: Arc<Inner>,
    mut first: Option<tokio::sync::oneshot::Sender<Result<(), ClientError>>>,
) {
    let mut shutdown = inner.shutdown.subscribe();
    let mut failures: u32 = 0;
    loop {
        if *shutdown.borrow() {
            break;
        }
        let attempt = tokio::select! {
            r = connect_once(&inner) => r,
            _ = shutdown.changed() => break,
        };
        match attempt {
            Ok((reader, writer, welcome)) => {
                failures = 0;
                inner.stats.connections.fetch_add(1, Ordering::Relaxed);
                info!(
                    name = %inner.cfg.name,
                    community = %welcome.community,
                    db_host = %welcome.db_host,
                    skew = inner.clock.skew(),
                    "connected to the MOOSDB"
                );
                requeue_subscriptions(&inner);
                inner.state.send_replace(ConnState::Connected {
                    community: welcome.community.clone(),
                    db_host: welcome.db_host.clone(),
                });
                inner.inbox.push(Event::Connected {
                    community: welcome.community.clone(),
                    db_host: welcome.db_host.clone(),
                });
                if let Some(tx) = first.take() {
                    let _ = tx.send(Ok(()));
                }
                let correct = inner.cfg.time_correction && !is_own_host(&welcome.db_host);
                let reason = connection::run(
                    &inner,
                    reader,
                    writer,
                    correct,
                    welcome.db_is_async,
                    &mut shutdown,
                )
                .await;
                inner.state.send_replace(ConnState::Connecting);
                match reason {
                    None => break,
                    Some(reason) => {
                        warn!(name = %inner.cfg.name, %reason, "lost the MOOSDB; reconnecting");
                        inner.inbox.push(Event::Disconnected { reason });
                    }
                }
            }
            Err(e) => {
                if let Some(tx) = first.take() {
                    let _ = tx.send(Err(e));
                    break;
                }
                failures = failures.saturating_add(1);
                match &e {
                    ClientError::Poisoned(why) => {
                        warn!(name = %inner.cfg.name, %why, "the MOOSDB refused us; retrying")
                    }
                    _ => debug!(name = %inner.cfg.name, error = %e, "connect attempt failed"),
                }
            }
        }
        let wait = inner.cfg.backoff.delay(failures.max(1));
        tokio::select! {
            _ = tokio::time::sleep(wait) => {}
            _ = shutdown.changed() => break,
        }
    }
    inner.state.send_replace(ConnState::Closed);
    inner.inbox.close();
    inner.outbox.close();
}
