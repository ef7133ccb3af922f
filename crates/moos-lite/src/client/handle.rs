//! The application's side: [`Client`] (cheap to clone) and [`MailReceiver`].

use std::collections::VecDeque;
use std::sync::atomic::{AtomicI32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::Bytes;
use tokio::sync::{oneshot, watch};
use tokio::task::JoinHandle;

use crate::client::clock::MoosClock;
use crate::client::queue::DropOldest;
use crate::client::subscriptions::{
    Subscriptions, is_subscription_msg, register_msg, unregister_msg, wildcard_msg,
};
use crate::client::{ClientConfig, ClientError, Event, supervisor};
use crate::wire::{DataType, Message, MsgType, Value};

/// Connection state as the application sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum ConnState {
    Connecting,
    Connected { community: String, db_host: String },
    Closed,
}

#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub packets_sent: AtomicU64,
    pub messages_sent: AtomicU64,
    pub packets_received: AtomicU64,
    pub messages_received: AtomicU64,
    pub connections: AtomicU64,
}

/// Counters of one client.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ClientStats {
    pub packets_sent: u64,
    /// Messages sent, TIMING heart-beats included.
    pub messages_sent: u64,
    pub packets_received: u64,
    pub messages_received: u64,
    /// Completed handshakes (1 + reconnects).
    pub connections: u64,
    /// Posted messages dropped because the outbox was full.
    pub outbox_dropped: u64,
    /// Events dropped because the application did not read them in time.
    pub inbox_dropped: u64,
}

pub(crate) struct Inner {
    pub cfg: ClientConfig,
    pub clock: MoosClock,
    pub outbox: DropOldest<Message>,
    pub inbox: DropOldest<Event>,
    pub subs: Mutex<Subscriptions>,
    pub next_id: AtomicI32,
    pub write_delay: AtomicU64,
    pub stats: Counters,
    pub state: watch::Sender<ConnState>,
    pub shutdown: watch::Sender<bool>,
    requests: Mutex<VecDeque<oneshot::Sender<Vec<Message>>>>,
    name: Bytes,
}

impl Inner {
    fn new(cfg: ClientConfig) -> Self {
        Inner {
            clock: MoosClock::new(cfg.time_warp),
            // A dropped subscription would leave the DB and our kept state disagreeing; a
            // dropped Connected/Disconnected would hide a reconnect from the application.
            outbox: DropOldest::with_protected(cfg.outbox_limit, is_subscription_msg),
            inbox: DropOldest::with_protected(cfg.inbox_limit, |e| !matches!(e, Event::Mail(_))),
            subs: Mutex::new(Subscriptions::default()),
            next_id: AtomicI32::new(0),
            write_delay: AtomicU64::new(0f64.to_bits()),
            stats: Counters::default(),
            state: watch::Sender::new(ConnState::Connecting),
            shutdown: watch::Sender::new(false),
            requests: Mutex::new(VecDeque::new()),
            name: Bytes::copy_from_slice(cfg.name.as_bytes()),
            cfg,
        }
    }

    pub fn subs(&self) -> std::sync::MutexGuard<'_, Subscriptions> {
        self.subs.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The oldest `server_request` still waiting for its reply packet.
    pub fn take_request_waiter(&self) -> Option<oneshot::Sender<Vec<Message>>> {
        let mut q = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        while let Some(w) = q.pop_front() {
            if !w.is_closed() {
                return Some(w);
            }
        }
        None
    }

    fn post(&self, mut m: Message) -> Result<(), ClientError> {
        if *self.shutdown.borrow() {
            return Err(ClientError::Closed);
        }
        // `CMOOSCommClient::Post` stamps our name as the source of everything posted.
        m.src = self.name.clone();
        self.outbox.push(m);
        Ok(())
    }

    /// Like [`Inner::post`] but keeps a non-empty `src`.
    fn post_keep_source(&self, mut m: Message) -> Result<(), ClientError> {
        if *self.shutdown.borrow() {
            return Err(ClientError::Closed);
        }
        if m.src.is_empty() {
            m.src = self.name.clone();
        }
        self.outbox.push(m);
        Ok(())
    }
}

/// Options of [`Client::notify_with`].
#[derive(Debug, Clone, Default)]
pub struct NotifyOptions {
    /// Free-form extra source info, carried through by the DB (`SetSourceAux`).
    pub src_aux: Option<String>,
    /// The message time; default our MOOSTime now.
    pub time: Option<f64>,
}

impl NotifyOptions {
    pub fn src_aux(mut self, aux: impl Into<String>) -> Self {
        self.src_aux = Some(aux.into());
        self
    }
    pub fn time(mut self, t: f64) -> Self {
        self.time = Some(t);
        self
    }
}

/// Stops the client when the last [`Client`] clone is dropped.
struct Guard(Arc<Inner>);

impl Drop for Guard {
    fn drop(&mut self) {
        self.0.shutdown.send_replace(true);
    }
}

/// An asynchronous MOOS client. Clone it freely; the connection closes when the last clone is
/// dropped or [`Client::close`] is called.
///
/// ```no_run
/// # async fn f() -> Result<(), moos_lite::client::ClientError> {
/// use moos_lite::client::{Client, ClientConfig, Event};
/// let (client, mut mail) = Client::connect(ClientConfig::new("pHelm")).await?;
/// client.register("NAV_X", 0.0).await?;
/// client.notify("DESIRED_SPEED", 1.5).await?;
/// while let Some(ev) = mail.recv().await {
///     if let Event::Mail(m) = ev {
///         println!("{} = {:?}", m.key_str(), m.value());
///     }
/// }
/// # Ok(()) }
/// ```
#[derive(Clone)]
pub struct Client {
    inner: Arc<Inner>,
    _guard: Arc<Guard>,
    task: Arc<Mutex<Option<JoinHandle<()>>>>,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("name", &self.inner.cfg.name)
            .field("state", &*self.inner.state.borrow())
            .finish()
    }
}

impl Client {
    /// Connects and handshakes once; fails if that first attempt fails (refused, timed out or
    /// poisoned). After that the client reconnects on its own.
    pub async fn connect(cfg: ClientConfig) -> Result<(Client, MailReceiver), ClientError> {
        let (tx, rx) = oneshot::channel();
        let (client, mail) = Self::spawn(cfg, Some(tx))?;
        match rx.await {
            Ok(Ok(())) => Ok((client, mail)),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(ClientError::Closed),
        }
    }

    /// Returns at once and connects in the background, retrying with backoff until a DB
    /// answers (like libMOOS, which waits for its DB). Watch for [`Event::Connected`].
    pub fn start(cfg: ClientConfig) -> Result<(Client, MailReceiver), ClientError> {
        Self::spawn(cfg, None)
    }

    fn spawn(
        cfg: ClientConfig,
        first: Option<oneshot::Sender<Result<(), ClientError>>>,
    ) -> Result<(Client, MailReceiver), ClientError> {
        if cfg.name.is_empty() {
            // A client with an empty name cannot subscribe (§7).
            return Err(ClientError::InvalidArgument("the client name is empty"));
        }
        if !(cfg.time_warp > 0.0 && cfg.time_warp.is_finite()) {
            return Err(ClientError::InvalidArgument(
                "the time warp must be positive",
            ));
        }
        let inner = Arc::new(Inner::new(cfg));
        let task = tokio::spawn(supervisor::supervise(inner.clone(), first));
        let client = Client {
            _guard: Arc::new(Guard(inner.clone())),
            inner: inner.clone(),
            task: Arc::new(Mutex::new(Some(task))),
        };
        Ok((client, MailReceiver { inner }))
    }

    /// Our MOOS name.
    pub fn name(&self) -> &str {
        &self.inner.cfg.name
    }

    /// MOOSTime: local clock x warp + skew (PROTOCOL.md §10).
    pub fn moos_time(&self) -> f64 {
        self.inner.clock.moos_time()
    }

    /// MOOSLocalTime: local clock x warp.
    pub fn local_time(&self) -> f64 {
        self.inner.clock.local_time()
    }

    /// The current skew estimate against the DB's clock.
    pub fn skew(&self) -> f64 {
        self.inner.clock.skew()
    }

    pub fn time_warp(&self) -> f64 {
        self.inner.clock.warp()
    }

    pub fn state(&self) -> ConnState {
        self.inner.state.borrow().clone()
    }

    pub fn is_connected(&self) -> bool {
        matches!(*self.inner.state.borrow(), ConnState::Connected { .. })
    }

    /// The DB's community while connected.
    pub fn community(&self) -> Option<String> {
        match &*self.inner.state.borrow() {
            ConnState::Connected { community, .. } => Some(community.clone()),
            _ => None,
        }
    }

    /// Waits until connected (returns at once if already), or fails when closed.
    pub async fn wait_connected(&self) -> Result<(), ClientError> {
        let mut rx = self.inner.state.subscribe();
        let s = rx
            .wait_for(|s| !matches!(s, ConnState::Connecting))
            .await
            .map_err(|_| ClientError::Closed)?;
        match &*s {
            ConnState::Connected { .. } => Ok(()),
            _ => Err(ClientError::Closed),
        }
    }

    /// Messages posted but not yet written to the socket.
    pub fn unsent(&self) -> usize {
        self.inner.outbox.len()
    }

    pub fn stats(&self) -> ClientStats {
        let c = &self.inner.stats;
        ClientStats {
            packets_sent: c.packets_sent.load(Ordering::Relaxed),
            messages_sent: c.messages_sent.load(Ordering::Relaxed),
            packets_received: c.packets_received.load(Ordering::Relaxed),
            messages_received: c.messages_received.load(Ordering::Relaxed),
            connections: c.connections.load(Ordering::Relaxed),
            outbox_dropped: self.inner.outbox.dropped(),
            inbox_dropped: self.inner.inbox.dropped(),
        }
    }

    /// Subscribes to `var`; `interval` is the minimum time between deliveries in seconds
    /// (0 = every write, §7). Registering again replaces the interval. Kept and sent again
    /// after every reconnect.
    pub async fn register(&self, var: &str, interval: f64) -> Result<(), ClientError> {
        check_name(var)?;
        check_interval(interval)?;
        let mut subs = self.inner.subs();
        self.inner
            .post(register_msg("", var, interval, self.moos_time()))?;
        subs.add(var, interval);
        Ok(())
    }

    /// Ends a subscription made with [`Client::register`].
    pub async fn unregister(&self, var: &str) -> Result<(), ClientError> {
        check_name(var)?;
        let mut subs = self.inner.subs();
        self.inner.post(unregister_msg("", var, self.moos_time()))?;
        subs.remove(var);
        Ok(())
    }

    /// Subscribes to every variable whose name matches `var_pattern` and whose first writer
    /// matches `app_pattern` (glob: `*`, `?`; §7).
    pub async fn register_wildcard(
        &self,
        var_pattern: &str,
        app_pattern: &str,
        interval: f64,
    ) -> Result<(), ClientError> {
        check_pattern(var_pattern)?;
        check_pattern(app_pattern)?;
        check_interval(interval)?;
        let mut subs = self.inner.subs();
        self.inner.post(wildcard_msg(
            MsgType::WILDCARD_REGISTER,
            self.name(),
            var_pattern,
            app_pattern,
            interval,
            self.moos_time(),
        ))?;
        subs.add_wildcard(var_pattern, app_pattern, interval);
        Ok(())
    }

    /// Ends a wildcard subscription. Unlike libMOOS the message is sent even when we hold no
    /// plain registration (§7, client quirk).
    pub async fn unregister_wildcard(
        &self,
        var_pattern: &str,
        app_pattern: &str,
    ) -> Result<(), ClientError> {
        check_pattern(var_pattern)?;
        check_pattern(app_pattern)?;
        let mut subs = self.inner.subs();
        self.inner.post(wildcard_msg(
            MsgType::WILDCARD_UNREGISTER,
            self.name(),
            var_pattern,
            app_pattern,
            0.0,
            self.moos_time(),
        ))?;
        subs.remove_wildcard(var_pattern, app_pattern);
        Ok(())
    }

    /// Publishes `value` (f64, `&str`, `String` or [`Value`]) with time = our MOOSTime.
    pub async fn notify(&self, key: &str, value: impl Into<Value>) -> Result<(), ClientError> {
        self.notify_with(key, value, NotifyOptions::default()).await
    }

    /// Publishes binary data (data type `B`).
    pub async fn notify_binary(
        &self,
        key: &str,
        data: impl Into<Bytes>,
    ) -> Result<(), ClientError> {
        self.notify(key, Value::Binary(data.into())).await
    }

    /// Publishes with an explicit `src_aux` and/or time.
    pub async fn notify_with(
        &self,
        key: &str,
        value: impl Into<Value>,
        opts: NotifyOptions,
    ) -> Result<(), ClientError> {
        check_name(key)?;
        let time = opts.time.unwrap_or_else(|| self.moos_time());
        let mut m = Message::notify(Bytes::copy_from_slice(key.as_bytes()), value, time);
        if let Some(aux) = opts.src_aux {
            m.src_aux = Bytes::from(aux);
        }
        self.inner.post(m)
    }

    /// Sends a SERVER_REQUEST (`ALL`, `VAR_SUMMARY`, `PROC_SUMMARY`, `DB_CLEAR`, §7) and waits
    /// up to `timeout` for the reply packet; returns its id -2 messages. `DB_CLEAR` gets no
    /// reply: use [`Client::post_server_request`] for it.
    pub async fn server_request(
        &self,
        what: &str,
        timeout: Duration,
    ) -> Result<Vec<Message>, ClientError> {
        let (tx, rx) = oneshot::channel();
        self.inner
            .requests
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push_back(tx);
        self.post_server_request(what).await?;
        match tokio::time::timeout(timeout, rx).await {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(_)) => Err(ClientError::Closed),
            Err(_) => Err(ClientError::Timeout),
        }
    }

    /// Sends a SERVER_REQUEST without waiting; any reply arrives as [`Event::Mail`] with id -2.
    pub async fn post_server_request(&self, what: &str) -> Result<(), ClientError> {
        check_name(what)?;
        // `CMOOSMsg(MOOS_SERVER_REQUEST, what, "")`: data type S, empty sval, id -2.
        let m = Message {
            data_type: DataType::STRING,
            time: self.moos_time(),
            ..Message::new(
                MsgType::SERVER_REQUEST,
                Bytes::copy_from_slice(what.as_bytes()),
            )
        };
        self.inner.post(m)
    }

    /// Posts a message as it is (type, key, value), stamped with our name as source.
    pub async fn post(&self, msg: Message) -> Result<(), ClientError> {
        self.inner.post(msg)
    }

    /// Posts a message as it is, keeping its `src` (an empty one gets our name): libMOOS's
    /// `Post(msg, bKeepMsgSourceName = true)`, which uPlayback uses to republish a log under
    /// the original source names over one connection (so the order is kept). The DB (the C++
    /// MOOSDB and ours) records the source a message carries.
    pub async fn post_keep_source(&self, msg: Message) -> Result<(), ClientError> {
        self.inner.post_keep_source(msg)
    }

    /// Sends what is still in the outbox, closes the connection and waits for the client task.
    pub async fn close(self) {
        self.inner.shutdown.send_replace(true);
        let task = self.task.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(t) = task {
            let _ = t.await;
        }
    }
}

fn check_name(s: &str) -> Result<(), ClientError> {
    if s.is_empty() {
        // libMOOS: "Cannot register for \"\" (empty string)".
        Err(ClientError::InvalidArgument("empty variable name"))
    } else {
        Ok(())
    }
}

fn check_pattern(s: &str) -> Result<(), ClientError> {
    if s.is_empty() {
        Err(ClientError::InvalidArgument("empty pattern"))
    } else if s.contains(',') {
        // The DB splits the spec at commas (§7): a comma would corrupt it.
        Err(ClientError::InvalidArgument("a pattern cannot contain ','"))
    } else {
        Ok(())
    }
}

fn check_interval(i: f64) -> Result<(), ClientError> {
    if i.is_finite() && i >= 0.0 {
        Ok(())
    } else {
        Err(ClientError::InvalidArgument(
            "the interval must be a finite number of seconds >= 0",
        ))
    }
}

/// The mail stream of a client: [`Event`]s in arrival order. Bounded
/// ([`ClientConfig::inbox_limit`]): when the application falls behind, the oldest events are
/// dropped and counted. Ends (`None`) once the client is closed and everything was read.
pub struct MailReceiver {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for MailReceiver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MailReceiver")
            .field("pending", &self.inner.inbox.len())
            .finish()
    }
}

impl MailReceiver {
    /// The next event, waiting for it.
    pub async fn recv(&mut self) -> Option<Event> {
        self.inner.inbox.recv().await
    }

    /// The next event if one is waiting.
    pub fn try_recv(&mut self) -> Option<Event> {
        self.inner.inbox.pop()
    }

    /// Moves up to `max` waiting events to the end of `out`, oldest first, in one step.
    pub fn drain_into(&mut self, out: &mut Vec<Event>, max: usize) {
        self.inner.inbox.drain_up_to(out, max);
    }

    /// Events waiting to be read.
    pub fn len(&self) -> usize {
        self.inner.inbox.len()
    }

    pub fn is_empty(&self) -> bool {
        self.inner.inbox.is_empty()
    }

    /// Events dropped because they were not read in time.
    pub fn dropped(&self) -> u64 {
        self.inner.inbox.dropped()
    }

    /// The same events as a [`futures::Stream`].
    pub fn into_stream(self) -> impl futures::Stream<Item = Event> + Send + 'static {
        futures::stream::unfold(self, |mut rx| async move {
            let ev = rx.recv().await?;
            Some((ev, rx))
        })
    }
}
