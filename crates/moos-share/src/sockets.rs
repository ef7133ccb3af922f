//! The share app's UDP I/O, and nothing else: one send socket, one listening socket per input
//! address, host names resolved off the app's loop. What the datagrams mean is
//! [`crate::share`]'s.
//!
//! - Inputs bind `0.0.0.0:port` as the reference does (`127.0.0.1:port` with
//!   `bind_loopback`); a multicast input binds the port with `SO_REUSEADDR` (so several apps
//!   on one host can listen on a channel) and joins the group (on 127.0.0.1 with
//!   `bind_loopback`). A unicast input does not share its port: a second listener is an
//!   error, reported and retried, instead of a silent thief of half the datagrams.
//! - The send socket has multicast TTL 1 and loopback on. Each address is sent to on its own;
//!   a failed send is reported for that address only, and the next datagram is tried.
//! - Received datagrams wait in a bounded queue for the app (the newest are dropped and
//!   counted when it is full); each arrival wakes the app. An input's state changes (bound,
//!   cannot bind) come on a queue of their own, so a flood of datagrams cannot hide them.

use std::collections::BTreeMap;
use std::io;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, SocketAddrV4};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, TrySendError, channel, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use socket2::{Domain, Protocol, Socket, Type};
use tokio::net::UdpSocket;
use tokio::sync::{Notify, mpsc};

use crate::route::Endpoint;

/// Received datagrams waiting for the app at most.
pub const RECEIVE_QUEUE: usize = 4096;
/// Batches of datagrams waiting for the send task at most (one batch per address and
/// iterate); past it a batch is dropped and counted on its address.
pub const SEND_QUEUE: usize = 1024;
/// A listening socket that cannot be bound is tried again this often.
pub const REBIND_PERIOD: Duration = Duration::from_secs(2);
/// A host name that does not resolve is looked up again after this long.
pub const RESOLVE_RETRY: Duration = Duration::from_secs(5);

/// A received datagram: its sender and its bytes (at most the limit + 1: one more than the
/// limit means it was longer).
pub type Datagram = (IpAddr, Vec<u8>);

/// An input's state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InputState {
    /// Listening on this local address.
    Listening(Endpoint, SocketAddr),
    /// Cannot listen (why); tried again every [`REBIND_PERIOD`], reported again only when
    /// the reason changes.
    ListenFailed(Endpoint, String),
}

/// How the sends to one address went since the last report.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SendReport {
    pub sent: u64,
    pub failed: u64,
    pub last_error: Option<String>,
}

/// Settings of the sockets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SocketOptions {
    pub bind_loopback: bool,
    /// Largest datagram read, bytes.
    pub max_datagram: usize,
}

/// The app's end of the sockets.
pub struct Sockets {
    pub received: Receiver<Datagram>,
    pub states: Receiver<InputState>,
    /// Datagrams dropped because [`Sockets::received`] was full.
    pub dropped_in: Arc<AtomicU64>,
    in_tx: SyncSender<Datagram>,
    state_tx: Sender<InputState>,
    out_tx: mpsc::Sender<(Endpoint, Vec<Vec<u8>>)>,
    reports: Arc<Mutex<BTreeMap<Endpoint, SendReport>>>,
    wake: Arc<Notify>,
    opts: SocketOptions,
}

impl Sockets {
    /// Starts the send task on the current tokio runtime; `wake` is notified whenever a
    /// datagram or an input's state is queued. The send socket is opened by the task (should
    /// that fail, each send fails with the reason, and it is tried again).
    pub fn start(opts: SocketOptions, wake: Arc<Notify>) -> Sockets {
        let (in_tx, received) = sync_channel(RECEIVE_QUEUE);
        let (state_tx, states) = channel();
        let (out_tx, out_rx) = mpsc::channel(SEND_QUEUE);
        let reports = Arc::new(Mutex::new(BTreeMap::new()));
        tokio::spawn(send_task(opts.bind_loopback, out_rx, reports.clone()));
        Sockets {
            received,
            states,
            dropped_in: Arc::new(AtomicU64::new(0)),
            in_tx,
            state_tx,
            out_tx,
            reports,
            wake,
            opts,
        }
    }

    /// Starts listening on `endpoint`. The first bind is tried now, so an input given at
    /// start listens before the app connects; a failure is reported on [`Sockets::states`]
    /// and retried by the task.
    pub fn listen(&self, endpoint: Endpoint, group: Option<Ipv4Addr>) {
        let first = listen_socket(endpoint.port, group, self.opts.bind_loopback);
        let task = Listener {
            endpoint,
            group,
            opts: self.opts,
            tx: self.in_tx.clone(),
            states: self.state_tx.clone(),
            dropped: self.dropped_in.clone(),
            wake: self.wake.clone(),
        };
        tokio::spawn(task.run(first));
    }

    /// Queues datagrams for `endpoint`; false when the send task's queue is full (the batch
    /// is dropped: count it).
    pub fn send(&self, endpoint: Endpoint, datagrams: Vec<Vec<u8>>) -> bool {
        self.out_tx.try_send((endpoint, datagrams)).is_ok()
    }

    /// What the send task did since the last call, per address.
    pub fn take_reports(&self) -> BTreeMap<Endpoint, SendReport> {
        std::mem::take(&mut *self.reports.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

fn send_socket(bind_loopback: bool) -> io::Result<UdpSocket> {
    let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
    s.set_multicast_ttl_v4(1)?;
    s.set_multicast_loop_v4(true)?;
    if bind_loopback {
        // multicast out of the loopback interface (a test's network namespace)
        s.set_multicast_if_v4(&Ipv4Addr::LOCALHOST)?;
    }
    s.set_nonblocking(true)?;
    s.bind(&SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)).into())?;
    UdpSocket::from_std(s.into())
}

/// A listening socket: `0.0.0.0:port` (127.0.0.1 with `bind_loopback`), or for a group the
/// port shared with `SO_REUSEADDR` and the group joined.
fn listen_socket(port: u16, group: Option<Ipv4Addr>, bind_loopback: bool) -> io::Result<UdpSocket> {
    let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
    // best effort: a burst of shares must not overflow the kernel's default buffer
    let _ = s.set_recv_buffer_size(1 << 20);
    let iface = if bind_loopback {
        Ipv4Addr::LOCALHOST
    } else {
        Ipv4Addr::UNSPECIFIED
    };
    let bind = match group {
        Some(g) => {
            s.set_reuse_address(true)?;
            // with bind_loopback, only the group's datagrams (not unicast to the port)
            if bind_loopback {
                g
            } else {
                Ipv4Addr::UNSPECIFIED
            }
        }
        None => iface,
    };
    s.set_nonblocking(true)?;
    s.bind(&SocketAddr::V4(SocketAddrV4::new(bind, port)).into())?;
    if let Some(g) = group {
        s.join_multicast_v4(&g, &iface)?;
    }
    UdpSocket::from_std(s.into())
}

struct Listener {
    endpoint: Endpoint,
    group: Option<Ipv4Addr>,
    opts: SocketOptions,
    tx: SyncSender<Datagram>,
    states: Sender<InputState>,
    dropped: Arc<AtomicU64>,
    wake: Arc<Notify>,
}

impl Listener {
    /// Reports a state change; false when the app is gone.
    fn state(&self, ev: InputState) -> bool {
        let ok = self.states.send(ev).is_ok();
        self.wake.notify_one();
        ok
    }

    async fn run(self, first: io::Result<UdpSocket>) {
        let mut next = Some(first);
        let mut last_error = None;
        let socket = loop {
            let attempt = match next.take() {
                Some(a) => a,
                None => {
                    tokio::time::sleep(REBIND_PERIOD).await;
                    listen_socket(self.endpoint.port, self.group, self.opts.bind_loopback)
                }
            };
            match attempt {
                Ok(s) => break s,
                Err(e) => {
                    let text = e.to_string();
                    if last_error.as_ref() != Some(&text) {
                        let ev = InputState::ListenFailed(self.endpoint.clone(), text.clone());
                        if !self.state(ev) {
                            return;
                        }
                        last_error = Some(text);
                    }
                }
            }
        };
        let local = socket
            .local_addr()
            .unwrap_or_else(|_| SocketAddr::from((Ipv4Addr::UNSPECIFIED, self.endpoint.port)));
        if !self.state(InputState::Listening(self.endpoint.clone(), local)) {
            return;
        }
        // one byte more than the limit: a longer datagram shows as over the limit
        let mut buf = vec![0u8; self.opts.max_datagram + 1];
        loop {
            match socket.recv_from(&mut buf).await {
                Ok((n, from)) => {
                    match self.tx.try_send((from.ip(), buf[..n].to_vec())) {
                        Ok(()) => {}
                        Err(TrySendError::Full(_)) => {
                            self.dropped.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(TrySendError::Disconnected(_)) => return,
                    }
                    self.wake.notify_one();
                }
                Err(e) => {
                    // an error queued on the socket (ICMP); nothing to do but go on
                    tracing::debug!("{}: receive error: {e}", self.endpoint.summary());
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            }
        }
    }
}

/// Where an address points, as far as the send task knows.
enum Resolved {
    At(SocketAddr),
    /// A name not looked up yet.
    Unknown,
    Looking,
    Failed(String, tokio::time::Instant),
}

async fn lookup(e: Endpoint) -> (Endpoint, Result<SocketAddr, String>) {
    let r = match tokio::net::lookup_host((e.host.as_str(), e.port)).await {
        Ok(mut addrs) => addrs
            .find(SocketAddr::is_ipv4)
            .ok_or_else(|| format!("{} has no IPv4 address", e.host)),
        Err(err) => Err(format!("cannot resolve {}: {err}", e.host)),
    };
    (e, r)
}

async fn send_task(
    bind_loopback: bool,
    mut rx: mpsc::Receiver<(Endpoint, Vec<Vec<u8>>)>,
    reports: Arc<Mutex<BTreeMap<Endpoint, SendReport>>>,
) {
    let mut table: BTreeMap<Endpoint, Resolved> = BTreeMap::new();
    let (found_tx, mut found_rx) = mpsc::unbounded_channel();
    let mut socket: Result<UdpSocket, (String, tokio::time::Instant)> =
        send_socket(bind_loopback).map_err(|e| (e.to_string(), tokio::time::Instant::now()));
    loop {
        let (endpoint, batch) = tokio::select! {
            Some((e, r)) = found_rx.recv() => {
                let state = match r {
                    Ok(a) => Resolved::At(a),
                    Err(why) => Resolved::Failed(why, tokio::time::Instant::now()),
                };
                table.insert(e, state);
                continue;
            }
            b = rx.recv() => match b {
                Some(b) => b,
                None => return,
            },
        };
        let state = table.entry(endpoint.clone()).or_insert_with(|| {
            match endpoint.host.parse::<Ipv4Addr>() {
                Ok(ip) => Resolved::At(SocketAddr::from((ip, endpoint.port))),
                Err(_) => Resolved::Unknown,
            }
        });
        let look = match state {
            Resolved::Unknown => true,
            Resolved::Failed(_, at) => at.elapsed() >= RESOLVE_RETRY,
            Resolved::At(_) | Resolved::Looking => false,
        };
        if look {
            *state = Resolved::Looking;
            let tx = found_tx.clone();
            let e = endpoint.clone();
            // names resolve off this task: a slow lookup holds back no other address
            tokio::spawn(async move {
                let _ = tx.send(lookup(e).await);
            });
        }
        if let Err((_, at)) = &socket
            && at.elapsed() >= REBIND_PERIOD
        {
            socket = send_socket(bind_loopback)
                .map_err(|e| (e.to_string(), tokio::time::Instant::now()));
        }
        let mut report = SendReport::default();
        match (state, &socket) {
            (_, Err((why, _))) => {
                report.failed = batch.len() as u64;
                report.last_error = Some(format!("cannot open the send socket: {why}"));
            }
            (Resolved::At(addr), Ok(socket)) => {
                for d in &batch {
                    match send_one(socket, d, *addr).await {
                        Ok(()) => report.sent += 1,
                        Err(e) => {
                            report.failed += 1;
                            report.last_error = Some(e.to_string());
                        }
                    }
                }
            }
            (Resolved::Looking | Resolved::Unknown, _) => {
                report.failed = batch.len() as u64;
                report.last_error = Some(format!("resolving {}", endpoint.host));
            }
            (Resolved::Failed(why, _), _) => {
                report.failed = batch.len() as u64;
                report.last_error = Some(why.clone());
            }
        }
        let mut all = reports.lock().unwrap_or_else(|e| e.into_inner());
        let r = all.entry(endpoint).or_default();
        r.sent += report.sent;
        r.failed += report.failed;
        if report.last_error.is_some() {
            r.last_error = report.last_error;
        }
    }
}

/// One datagram to `addr`. A refused connection reported here belongs to an earlier datagram
/// (to another address, perhaps): this one is tried once more.
async fn send_one(socket: &UdpSocket, d: &[u8], addr: SocketAddr) -> io::Result<()> {
    match socket.send_to(d, addr).await {
        Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {
            socket.send_to(d, addr).await.map(|_| ())
        }
        r => r.map(|_| ()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(host: &str, port: u16) -> Endpoint {
        Endpoint {
            host: host.into(),
            port,
            channel: None,
        }
    }

    async fn next<T>(r: &Receiver<T>) -> T {
        for _ in 0..500 {
            if let Ok(ev) = r.try_recv() {
                return ev;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("nothing received in 5 s");
    }

    /// The reports until `e` accounts for `total` datagrams, kept in `acc` across calls.
    async fn reports_until(
        s: &Sockets,
        acc: &mut BTreeMap<Endpoint, SendReport>,
        e: &Endpoint,
        total: u64,
    ) -> SendReport {
        for _ in 0..500 {
            for (k, r) in s.take_reports() {
                let a = acc.entry(k).or_default();
                a.sent += r.sent;
                a.failed += r.failed;
                a.last_error = r.last_error.or(a.last_error.take());
            }
            if let Some(a) = acc.get(e)
                && a.sent + a.failed >= total
            {
                return a.clone();
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("no report for {e:?} in 5 s: {acc:?}");
    }

    #[tokio::test]
    async fn a_failing_address_is_counted_and_the_next_still_gets_its_datagrams() {
        let opts = SocketOptions {
            bind_loopback: true,
            max_datagram: 16,
        };
        let s = Sockets::start(opts, Arc::default());
        let port = std::net::UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        s.listen(ep("127.0.0.1", port), None);
        match next(&s.states).await {
            InputState::Listening(e, at) => {
                assert_eq!((e.port, at.ip()), (port, IpAddr::V4(Ipv4Addr::LOCALHOST)));
            }
            other => panic!("{other:?}"),
        }
        // Port 0 cannot be sent to: the kernel refuses at once.
        let bad = ep("127.0.0.1", 0);
        let good = ep("127.0.0.1", port);
        assert!(s.send(bad.clone(), vec![b"x".to_vec(), b"y".to_vec()]));
        assert!(s.send(good.clone(), vec![b"hello".to_vec(), vec![7u8; 40]]));
        let mut acc = BTreeMap::new();
        let r = reports_until(&s, &mut acc, &bad, 2).await;
        assert_eq!((r.sent, r.failed), (0, 2));
        assert!(r.last_error.is_some());
        let r = reports_until(&s, &mut acc, &good, 2).await;
        assert_eq!((r.sent, r.failed), (2, 0));
        let from = IpAddr::V4(Ipv4Addr::LOCALHOST);
        assert_eq!(next(&s.received).await, (from, b"hello".to_vec()));
        // Longer than the limit: cut at the limit + 1, so it reads as too long.
        assert_eq!(next(&s.received).await, (from, vec![7u8; 17]));
        // A second listener on a unicast port is refused, and said so.
        s.listen(ep("localhost", port), None);
        assert!(
            matches!(next(&s.states).await, InputState::ListenFailed(e, _) if e.host == "localhost")
        );
    }
}
