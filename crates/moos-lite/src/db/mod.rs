//! The variable store and subscription rules of a MOOSDB, as pure state (no sockets, no clock).
//!
//! Every entry point takes `now`, the DB's MOOSTime, so that the rules of PROTOCOL.md §6–§9 are
//! plain data transformations: a packet goes in, replies and mail come out. The server owns the
//! sockets and the clock and asks [`Db::take_outgoing`] what to write to whom.
//!
//! Outbound state per client lives here, under the server's single lock:
//! - the *mailbox*: held mail, FIFO in write order (`m_HeldMailMap`), bounded per client in
//!   messages and in bytes (the bytes count the mail held and the mail handed to the client's
//!   writer until it is written), and across all clients in bytes: when a bound is reached the
//!   oldest mail is dropped and counted (the reference never bounds it), see [`Clients::post`];
//! - the *replies*: packets answering the client's own packets (NULL- or TIMING-first, §6);
//! - *push due*: set for an asynchronous client with held mail after any packet with a NOTIFY (§6).

mod builtins;
pub mod filter;
pub mod format;
mod mail;
pub mod qos;
mod request;
pub mod response;
pub mod var;

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::hash::{BuildHasherDefault, Hasher};

use bytes::Bytes;

use crate::wire::{DataType, Message, MessageView, MsgType, Value};

pub use filter::MsgFilter;
pub use qos::Qos;
pub use response::{ResponseError, ResponseList};
pub use var::{RegisterInfo, Var};

/// Default bound of a client's held mail, in messages.
pub const DEFAULT_OUTBOX_LIMIT: usize = 1 << 20;
/// Default bound of a client's mail in bytes: held, and handed to its writer but not yet written.
/// About 0.6 s of a 100 000 msg/s stream of small messages: a healthy client that stalls for a
/// moment loses nothing, one that stops reading loses its oldest mail.
pub const DEFAULT_OUTBOX_BYTES: usize = 16 << 20;
/// Default bound of all clients' mail together, in bytes: the DB's mail memory whatever its
/// clients do. Past it the client holding the most mail loses its oldest.
pub const DEFAULT_OUTBOX_TOTAL_BYTES: usize = 256 << 20;
/// What one message of mail is charged: its wire size plus what holding it costs (the shared
/// allocation's two reference counts and its queue slot). Conservative: subscribers share one
/// copy.
pub fn mail_charge(m: &Mail) -> usize {
    m.wire().len() + 2 * std::mem::size_of::<usize>() + std::mem::size_of::<Mail>()
}
/// Default bound of the number of variables (clients can create them at will).
pub const DEFAULT_MAX_VARIABLES: usize = 100_000;
/// Wildcard filters one client may hold.
pub const MAX_FILTERS_PER_CLIENT: usize = 256;

/// One message on its way out, as wire bytes: a write fans out to every subscriber as the same
/// allocation, one reference count per delivery, and queues move pointers, not whole messages.
pub use mail::Mail;

/// FNV-1a with a final avalanche for client names: short keys, hashed on every delivery.
/// (Without the final mix, names that differ only in their last character share their top bits,
/// which the hash table uses as its tag.)
#[derive(Default)]
struct NameHasher(u64);

impl Hasher for NameHasher {
    fn finish(&self) -> u64 {
        let mut h = self.0;
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        h ^ (h >> 33)
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut h = if self.0 == 0 {
            0xcbf2_9ce4_8422_2325
        } else {
            self.0
        };
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self.0 = h;
    }
}

type NameMap<V> = HashMap<Bytes, V, BuildHasherDefault<NameHasher>>;

/// Why a client may not join.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConnectError {
    /// PROTOCOL.md §5 step 4: the exact text the reference DB poisons a duplicate with.
    #[error("A client of this name (\"{0}\") already exists")]
    DuplicateName(String),
}

/// A packet's reply while its messages are processed.
struct PacketReply {
    /// The echo of a leading TIMING.
    timing: Option<Message>,
    /// Replies to requests, in order.
    tx: VecDeque<Mail>,
    /// Anything besides a leading TIMING.
    had_content: bool,
    /// A NOTIFY among the messages.
    is_notification: bool,
}

impl PacketReply {
    fn saw(&mut self, t: MsgType) {
        self.had_content = true;
        self.is_notification |= t == MsgType::NOTIFY;
    }
}

/// Counters of what the DB dropped or held.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DbStats {
    /// Mail dropped because a client's mailbox was full (oldest first).
    pub mail_dropped: u64,
    /// Clients that lost mail at least once.
    pub slow_clients: u64,
    /// The longest any mailbox has been, in messages.
    pub peak_mailbox: usize,
    /// The most mail any one client has had charged (held and unwritten), in bytes.
    pub peak_client_bytes: usize,
    /// The most mail all clients together have had charged, in bytes.
    pub peak_total_bytes: usize,
    /// NOTIFYs refused because their data type differs from the variable's.
    pub type_mismatches: u64,
    /// NOTIFYs and REGISTERs refused because they would create a variable beyond the limit.
    pub vars_refused: u64,
    /// Wildcard registrations refused because the client holds too many filters.
    pub filters_refused: u64,
}

/// One connected client as the DB sees it.
#[derive(Debug)]
pub struct Client {
    pub name: Bytes,
    pub asynchronous: bool,
    mailbox: VecDeque<Mail>,
    /// Charge of the mail in `mailbox`.
    held_bytes: usize,
    /// Charge of mail moved into `replies` (spliced before request replies).
    queued_bytes: usize,
    /// Charge of mail handed to the writer and not yet reported written.
    writing_bytes: usize,
    replies: VecDeque<Vec<Mail>>,
    push_due: bool,
    /// In `Clients::with_mail` (async clients only).
    listed: bool,
    pub filters: Vec<MsgFilter>,
    pub qos: Qos,
    pub lost_mail: u64,
    /// Write-consolidation period (s) from `--response`, sent in this client's TIMING replies.
    pub response_period: f64,
}

impl Client {
    fn new(name: Bytes, asynchronous: bool) -> Self {
        Client {
            name,
            asynchronous,
            mailbox: VecDeque::new(),
            held_bytes: 0,
            queued_bytes: 0,
            writing_bytes: 0,
            replies: VecDeque::new(),
            push_due: false,
            listed: false,
            filters: Vec::new(),
            qos: Qos::default(),
            lost_mail: 0,
            response_period: 0.0,
        }
    }

    /// All the mail memory charged to this client.
    fn charged(&self) -> usize {
        self.held_bytes + self.queued_bytes + self.writing_bytes
    }

    /// Bytes of mail charged to this client (held, and handed to its writer but not written).
    pub fn outbox_bytes(&self) -> usize {
        self.charged()
    }
}

/// The connected clients and their mailboxes. Clients live in slots; a subscription remembers its
/// client's slot (`RegisterInfo::slot`), so delivering a message needs no name lookup.
#[derive(Debug)]
struct Clients {
    index: NameMap<usize>,
    slots: Vec<Option<Client>>,
    free: Vec<usize>,
    /// Names in connect order (oldest first).
    order: Vec<Bytes>,
    /// Slots of asynchronous clients that got mail since the last push.
    with_mail: Vec<usize>,
    limit: usize,
    byte_limit: usize,
    total_limit: usize,
    /// Sum of every client's `charged()`.
    total_bytes: usize,
    stats: DbStats,
}

impl Clients {
    fn new(limit: usize) -> Self {
        Clients {
            index: NameMap::default(),
            slots: Vec::new(),
            free: Vec::new(),
            order: Vec::new(),
            with_mail: Vec::new(),
            limit,
            byte_limit: DEFAULT_OUTBOX_BYTES,
            total_limit: DEFAULT_OUTBOX_TOTAL_BYTES,
            total_bytes: 0,
            stats: DbStats::default(),
        }
    }

    fn slot(&self, name: &[u8]) -> Option<usize> {
        self.index.get(name).copied()
    }

    fn get(&self, name: &[u8]) -> Option<&Client> {
        self.slots[self.slot(name)?].as_ref()
    }

    fn get_mut(&mut self, name: &[u8]) -> Option<&mut Client> {
        let i = self.slot(name)?;
        self.slots[i].as_mut()
    }

    fn contains(&self, name: &[u8]) -> bool {
        self.index.contains_key(name)
    }

    fn insert(&mut self, client: Client) -> usize {
        let name = client.name.clone();
        let i = match self.free.pop() {
            Some(i) => {
                self.slots[i] = Some(client);
                i
            }
            None => {
                self.slots.push(Some(client));
                self.slots.len() - 1
            }
        };
        self.index.insert(name.clone(), i);
        self.order.push(name);
        i
    }

    fn remove(&mut self, name: &[u8]) -> Option<Client> {
        let i = self.index.remove(name)?;
        let c = self.slots[i].take();
        if let Some(c) = &c {
            self.total_bytes -= c.charged();
        }
        self.free.push(i);
        self.order.retain(|n| n.as_ref() != name);
        c
    }

    fn iter(&self) -> impl Iterator<Item = (usize, &Client)> {
        self.slots
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.as_ref().map(|c| (i, c)))
    }

    /// `AddMessageToClientBox`: FIFO, bounded. The client's oldest mail is dropped while it holds
    /// `limit` messages or the new one would take its charge past `byte_limit`; then, while all
    /// clients' charge would pass `total_limit`, the client holding the most loses its oldest.
    /// Mail already handed to a writer cannot be dropped: if what is left cannot make room, the
    /// new message itself is dropped. A message larger than a bound on its own still goes to an
    /// empty outbox (so the bounds are exceeded by at most one message, never refuse it forever).
    /// Every drop is counted against the client that lost it.
    fn post(&mut self, slot: usize, msg: Mail) {
        let charge = mail_charge(&msg);
        let Some(c) = self.slots.get_mut(slot).and_then(Option::as_mut) else {
            return;
        };
        let mut dropped = 0u64;
        while !c.mailbox.is_empty()
            && (c.mailbox.len() >= self.limit || c.charged() + charge > self.byte_limit)
        {
            let old = c.mailbox.pop_front().expect("not empty");
            let b = mail_charge(&old);
            c.held_bytes -= b;
            self.total_bytes -= b;
            dropped += 1;
        }
        // a message larger than the bound itself is still delivered to an empty outbox
        let fits = c.charged() == 0 || c.charged() + charge <= self.byte_limit;
        if dropped > 0 || !fits {
            self.lost(slot, dropped + u64::from(!fits));
        }
        if !fits {
            return;
        }
        while self.total_bytes > 0 && self.total_bytes + charge > self.total_limit {
            let Some(victim) = self.largest_holder(slot) else {
                self.lost(slot, 1);
                return;
            };
            let v = self.slots[victim].as_mut().expect("occupied");
            let old = v.mailbox.pop_front().expect("holds mail");
            let b = mail_charge(&old);
            v.held_bytes -= b;
            self.total_bytes -= b;
            self.lost(victim, 1);
        }
        let c = self.slots[slot].as_mut().expect("occupied");
        c.mailbox.push_back(msg);
        c.held_bytes += charge;
        self.total_bytes += charge;
        self.stats.peak_mailbox = self.stats.peak_mailbox.max(c.mailbox.len());
        self.stats.peak_client_bytes = self.stats.peak_client_bytes.max(c.charged());
        self.stats.peak_total_bytes = self.stats.peak_total_bytes.max(self.total_bytes);
        if c.asynchronous && !c.listed {
            c.listed = true;
            self.with_mail.push(slot);
        }
    }

    /// The client to lose mail when all clients together are at `total_limit`: the poster itself
    /// if it holds at least its fair share (cheap, and the usual case when many clients stall),
    /// else the client holding the most. None if nobody holds droppable mail.
    fn largest_holder(&self, poster: usize) -> Option<usize> {
        let clients = self.index.len().max(1);
        if let Some(c) = self.slots[poster].as_ref()
            && !c.mailbox.is_empty()
            && c.held_bytes >= self.total_limit / clients
        {
            return Some(poster);
        }
        self.iter()
            .filter(|(_, c)| !c.mailbox.is_empty())
            .max_by_key(|(_, c)| c.held_bytes)
            .map(|(i, _)| i)
    }

    /// Counts `n` messages lost by the client in `slot`, and says so the first time.
    fn lost(&mut self, slot: usize, n: u64) {
        let Some(c) = self.slots[slot].as_mut() else {
            return;
        };
        let first = c.lost_mail == 0;
        c.lost_mail += n;
        self.stats.mail_dropped += n;
        if first {
            self.stats.slow_clients += 1;
            tracing::warn!(
                client = %String::from_utf8_lossy(&c.name),
                limit = self.limit,
                byte_limit = self.byte_limit,
                "client is not reading its mail fast enough: its outbox is full, dropping the oldest mail"
            );
        }
    }

    /// Empties a client's mailbox (DB_CLEAR): its charge goes with it.
    fn clear_mailbox(&mut self, slot: usize) {
        if let Some(c) = self.slots[slot].as_mut() {
            c.mailbox.clear();
            self.total_bytes -= c.held_bytes;
            c.held_bytes = 0;
        }
    }

    /// Names newest first, as the reference lists them (`GetClientNames` pushes to the front).
    fn names_newest_first(&self) -> impl Iterator<Item = &Bytes> {
        self.order.iter().rev()
    }
}

/// The MOOSDB state: variables, clients, their subscriptions and mail.
#[derive(Debug)]
pub struct Db {
    community: Bytes,
    /// `MOOSDB_<community>`: src of everything the DB publishes itself.
    name: Bytes,
    vars: BTreeMap<Bytes, Var>,
    clients: Clients,
    start_time: f64,
    summary_time: f64,
    /// `--response`: each client's write-consolidation period, sent in its TIMING replies (dval2).
    response: ResponseList,
    var_limit: usize,
    /// `--event_log`: connects, registrations and creations waiting to be written (None: off).
    events: Option<EventQueue>,
    /// Where a message whose community must be filled is encoded before it becomes mail.
    scratch: Vec<u8>,
}

/// src of the placeholder built-ins made before the DB knows its community (§8).
const PLACEHOLDER_SRC: &[u8] = b"MOOSDB#1";

impl Db {
    /// A fresh DB started at `now` with the built-in placeholders of `CMOOSDB::CMOOSDB` (§8).
    pub fn new(community: &str, now: f64) -> Db {
        let community = Bytes::copy_from_slice(community.as_bytes());
        let name = Bytes::from(format!("MOOSDB_{}", String::from_utf8_lossy(&community)));
        let mut db = Db {
            community: community.clone(),
            name,
            vars: BTreeMap::new(),
            clients: Clients::new(DEFAULT_OUTBOX_LIMIT),
            start_time: now,
            summary_time: now,
            response: ResponseList::default(),
            var_limit: DEFAULT_MAX_VARIABLES,
            events: None,
            scratch: Vec::new(),
        };
        for (key, data_type, dval) in [
            ("DB_TIME", DataType::DOUBLE, now),
            ("DB_UPTIME", DataType::DOUBLE, 0.0),
            ("DB_CLIENTS", DataType::DOUBLE, now),
            ("DB_EVENT", DataType::STRING, now),
            ("DB_VARSUMMARY", DataType::STRING, now),
            ("DB_QOS", DataType::STRING, now),
            ("DB_RWSUMMARY", DataType::STRING, now),
        ] {
            let k = Bytes::from_static(key.as_bytes());
            let mut v = Var::new(k.clone(), data_type);
            v.dval = dval;
            v.set_placeholder(Bytes::from_static(PLACEHOLDER_SRC), community.clone());
            v.written_time = now;
            db.vars.insert(k, v);
        }
        db
    }

    /// Bounds every client's held mail to `limit` messages (at least 1).
    pub fn set_outbox_limit(&mut self, limit: usize) {
        self.clients.limit = limit.max(1);
    }

    /// Bounds every client's mail (held, and handed to its writer but not yet written) to
    /// `per_client` bytes and all clients' mail together to `total` bytes (see [`mail_charge`]).
    pub fn set_outbox_bytes(&mut self, per_client: usize, total: usize) {
        self.clients.byte_limit = per_client.max(1);
        self.clients.total_limit = total.max(1);
    }

    /// Bytes of mail charged to all clients together right now.
    pub fn outbox_total_bytes(&self) -> usize {
        self.clients.total_bytes
    }

    /// Bounds the number of variables; writes and registrations that would create more are
    /// refused and counted (the built-ins always exist).
    pub fn set_max_variables(&mut self, limit: usize) {
        self.var_limit = limit;
    }

    /// The write-consolidation periods reported to async clients (`--response`), looked up by
    /// name when a client connects.
    pub fn set_response(&mut self, list: ResponseList) {
        self.response = list;
    }

    /// Starts keeping the events of `--event_log` (at most [`EVENT_QUEUE_LIMIT`] between two
    /// [`Db::take_events`]; more are counted, not kept).
    pub fn enable_event_log(&mut self) {
        self.events.get_or_insert_with(EventQueue::default);
    }

    /// The events since the last call, and how many were dropped because too many waited.
    pub fn take_events(&mut self, into: &mut Vec<DbEvent>) -> u64 {
        match self.events.as_mut() {
            Some(q) => {
                into.extend(q.events.drain(..));
                std::mem::take(&mut q.dropped)
            }
            None => 0,
        }
    }

    fn event(&mut self, kind: DbEventKind, client: &[u8], detail: impl FnOnce() -> String) {
        if let Some(q) = self.events.as_mut() {
            if q.events.len() >= EVENT_QUEUE_LIMIT {
                q.dropped += 1;
            } else {
                q.events.push_back(DbEvent {
                    kind,
                    client: String::from_utf8_lossy(client).into_owned(),
                    detail: detail(),
                });
            }
        }
    }

    pub fn community(&self) -> &Bytes {
        &self.community
    }

    /// `MOOSDB_<community>`.
    pub fn db_name(&self) -> &Bytes {
        &self.name
    }

    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    pub fn stats(&self) -> DbStats {
        self.clients.stats
    }

    pub fn var(&self, name: &[u8]) -> Option<&Var> {
        self.vars.get(name)
    }

    /// All variables in name order.
    pub fn vars(&self) -> impl Iterator<Item = &Var> {
        self.vars.values()
    }

    pub fn client(&self, name: &[u8]) -> Option<&Client> {
        self.clients.get(name)
    }

    pub fn is_connected(&self, name: &[u8]) -> bool {
        self.clients.contains(name)
    }

    /// Connected client names, newest first (the order of DB_CLIENTS).
    pub fn client_names(&self) -> impl Iterator<Item = &Bytes> {
        self.clients.names_newest_first()
    }

    /// Messages held for a client.
    pub fn mailbox_len(&self, name: &[u8]) -> usize {
        self.clients.get(name).map_or(0, |c| c.mailbox.len())
    }

    /// Bytes of mail charged to a client: held, and handed to its writer but not yet written.
    pub fn outbox_bytes(&self, name: &[u8]) -> usize {
        self.clients.get(name).map_or(0, Client::charged)
    }

    /// Reply packets built for a client and not yet taken by its writer.
    pub fn pending_replies(&self, name: &[u8]) -> usize {
        self.clients.get(name).map_or(0, |c| c.replies.len())
    }

    /// A client completed the handshake (§5 step 6): names are unique (case-sensitive), and the DB
    /// publishes `DB_EVENT = connected=<name>`.
    pub fn connect(
        &mut self,
        name: Bytes,
        asynchronous: bool,
        now: f64,
    ) -> Result<(), ConnectError> {
        if self.clients.contains(&name) {
            return Err(ConnectError::DuplicateName(
                String::from_utf8_lossy(&name).into_owned(),
            ));
        }
        let mut client = Client::new(name.clone(), asynchronous);
        client.response_period = self.response.period_for(&name);
        self.clients.insert(client);
        self.event(DbEventKind::Connect, &name, || "client connects".into());
        let mut event = b"connected=".to_vec();
        event.extend_from_slice(&name);
        self.publish(b"DB_EVENT", Value::String(event.into()), now);
        Ok(())
    }

    /// A client left (EOF, error, timeout, malformed input; §9): its subscriptions, filters and
    /// held mail go, and the DB publishes `DB_EVENT = disconnected=<name>`. False if unknown.
    pub fn disconnect(&mut self, name: &[u8], now: f64) -> bool {
        let Some(Client { name, .. }) = self.clients.remove(name) else {
            return false;
        };
        for v in self.vars.values_mut() {
            v.subscribers.remove(&name);
        }
        self.event(DbEventKind::Disconnect, &name, || {
            "client disconnects".into()
        });
        let mut event = b"disconnected=".to_vec();
        event.extend_from_slice(&name);
        self.publish(b"DB_EVENT", Value::String(event.into()), now);
        true
    }

    /// Handles one packet from client `name` (§6 "Mail order inside one reply", §7, §8):
    /// processes its messages in order, refreshes the built-ins if 2 s have passed, queues the
    /// reply for the sender (NULL-first for a sync client; TIMING echo first for an async one,
    /// nothing if the reply would be empty) and, if the packet held a NOTIFY, marks every async
    /// client with held mail for a push. The names whose writers must wake are appended to `wake`.
    /// What the DB keeps of a message is copied out of it.
    pub fn on_packet(
        &mut self,
        name: &[u8],
        messages: Vec<Message>,
        now: f64,
        wake: &mut Vec<Bytes>,
    ) {
        let mut it = messages.into_iter().peekable();
        let timing = it.next_if(|m| m.msg_type == MsgType::TIMING);
        let Some((name, mut packet)) = self.packet_start(name, timing, now) else {
            return;
        };
        for mut m in it {
            packet.saw(m.msg_type);
            if m.msg_type == MsgType::NOTIFY {
                self.notify_view(&m.view(), None, now);
            } else {
                // a registration keeps its key
                m.detach();
                self.process(&name, m, &mut packet.tx, now);
            }
        }
        self.packet_end(&name, packet, now, wake);
    }

    /// [`Db::on_packet`] for a packet's bytes, checked by [`crate::wire::check_packet`] (as
    /// [`crate::wire::CheckedPacketCodec`] reads them), read in place: a NOTIFY is copied once,
    /// as the mail it is forwarded as.
    pub fn on_frame(&mut self, name: &[u8], frame: &[u8], now: f64, wake: &mut Vec<Bytes>) {
        let mut it = crate::wire::packet_views(frame).peekable();
        let timing = it
            .next_if(|(v, _)| v.msg_type == MsgType::TIMING)
            .map(|(v, _)| v.to_message());
        let Some((name, mut packet)) = self.packet_start(name, timing, now) else {
            return;
        };
        for (v, wire) in it {
            packet.saw(v.msg_type);
            if v.msg_type == MsgType::NOTIFY {
                self.notify_view(&v, Some(wire), now);
            } else {
                self.process(&name, v.to_message(), &mut packet.tx, now);
            }
        }
        self.packet_end(&name, packet, now, wake);
    }

    /// The sender's name as the DB holds it, and the packet's reply begun: a leading TIMING
    /// (QoS, §8) is taken in and becomes the echo. None if the sender is unknown.
    fn packet_start(
        &mut self,
        name: &[u8],
        timing: Option<Message>,
        now: f64,
    ) -> Option<(Bytes, PacketReply)> {
        let c = self.clients.get_mut(name)?;
        let name = c.name.clone();
        let timing = timing.map(|mut t| {
            c.qos.add(t.time, now);
            t.dval = now;
            t.dval2 = c.response_period;
            t
        });
        Some((
            name,
            PacketReply {
                timing,
                tx: VecDeque::new(),
                had_content: false,
                is_notification: false,
            },
        ))
    }

    fn packet_end(&mut self, name: &Bytes, packet: PacketReply, now: f64, wake: &mut Vec<Bytes>) {
        let PacketReply {
            timing,
            mut tx,
            had_content,
            is_notification,
        } = packet;
        self.refresh_builtins(now);

        let Some(c) = self.clients.get_mut(name) else {
            return;
        };
        if had_content && !c.mailbox.is_empty() {
            // held mail goes before the request replies (`OnRxPkt` splices at the list head)
            let mut mail = std::mem::take(&mut c.mailbox);
            c.queued_bytes += std::mem::take(&mut c.held_bytes);
            mail.extend(tx);
            tx = mail;
        }
        if !c.asynchronous {
            tx.push_front(Mail::new(&Message {
                dval: now,
                ..Message::default()
            }));
        } else if let Some(t) = timing {
            tx.push_front(Mail::new(&t));
        }
        let sender_woken = !tx.is_empty();
        if sender_woken {
            c.replies.push_back(Vec::from(tx));
            wake.push(name.clone());
        }
        if is_notification {
            for slot in std::mem::take(&mut self.clients.with_mail) {
                if let Some(c) = self.clients.slots[slot].as_mut() {
                    c.listed = false;
                    if c.asynchronous && !c.mailbox.is_empty() {
                        c.push_due = true;
                        if !(sender_woken && c.name == *name) {
                            wake.push(c.name.clone());
                        }
                    }
                }
            }
        }
    }

    /// What to write to `name` now, in order: its pending replies, then (if a push is due) all its
    /// held mail as one packet. Each inner `Vec` is one packet. Returns the bytes of mail handed
    /// over, which stay charged to the client until the writer reports them written with
    /// [`Db::mail_written`]; None if the client is unknown.
    pub fn take_outgoing(&mut self, name: &[u8], out: &mut Vec<Vec<Mail>>) -> Option<usize> {
        let c = self.clients.get_mut(name)?;
        out.extend(c.replies.drain(..));
        let mut handed = std::mem::take(&mut c.queued_bytes);
        if c.push_due {
            c.push_due = false;
            if !c.mailbox.is_empty() {
                out.push(c.mailbox.drain(..).collect());
                handed += std::mem::take(&mut c.held_bytes);
            }
        }
        c.writing_bytes += handed;
        Some(handed)
    }

    /// The writer of `name` wrote mail worth `bytes` (as returned by [`Db::take_outgoing`]): it
    /// no longer counts against the client's or the DB's bounds.
    pub fn mail_written(&mut self, name: &[u8], bytes: usize) {
        if let Some(c) = self.clients.get_mut(name) {
            let b = bytes.min(c.writing_bytes);
            c.writing_bytes -= b;
            self.clients.total_bytes -= b;
        }
    }

    /// `CMOOSDB::ProcessMsg`: one message of a packet. Subscriptions belong to the connection's
    /// name (not to the message's src field).
    fn process(&mut self, name: &Bytes, msg: Message, tx: &mut VecDeque<Mail>, now: f64) {
        match msg.msg_type {
            MsgType::NOTIFY => self.notify(msg, now),
            MsgType::REGISTER => self.register(name, &msg.key, msg.dval, now),
            MsgType::UNREGISTER => self.unregister(name, &msg.key),
            MsgType::WILDCARD_REGISTER => self.wildcard_register(name, &msg.sval, now),
            MsgType::WILDCARD_UNREGISTER => self.wildcard_unregister(name, &msg.sval),
            MsgType::SERVER_REQUEST => self.server_request(&msg, tx, now),
            _ => {} // NULL, COMMAND, a TIMING not at the front and unknown types are ignored
        }
    }

    /// `CMOOSDB::OnNotify` (§7 NOTIFY): type fixed by the first write, mismatches dropped,
    /// community filled, a copy for every subscriber whose interval expired.
    pub fn notify(&mut self, msg: Message, now: f64) {
        self.notify_view(&msg.view(), None, now);
    }

    /// [`Db::notify`] of a message read in place; `wire` is its encoding if it has one (the mail
    /// is then a copy of it, unless the community must be filled).
    fn notify_view(&mut self, msg: &MessageView<'_>, wire: Option<&[u8]>, now: f64) {
        if !self.admit(msg.key) {
            return;
        }
        if self.events.is_some() && !self.vars.contains_key(msg.key) {
            let key = String::from_utf8_lossy(msg.key).into_owned();
            self.event(DbEventKind::Create, msg.src, || key);
        }
        let Db {
            vars,
            clients,
            community,
            scratch,
            ..
        } = self;
        // looked up by reference first: the name is copied only for a new variable
        let var = match vars.get_mut(msg.key) {
            Some(v) => v,
            None => {
                let key = Bytes::copy_from_slice(msg.key);
                vars.entry(key.clone())
                    .or_insert_with(|| Var::new(key, msg.data_type))
            }
        };
        if var.written_to == 0 {
            var.data_type = msg.data_type;
            // a wildcard filter is tested only on a variable's first write, against that writer
            for (slot, c) in clients.iter() {
                for f in &c.filters {
                    if f.matches(msg.key, msg.src) {
                        var.subscribers
                            .insert(c.name.clone(), RegisterInfo::new(f.interval, slot));
                    }
                }
            }
        }
        if var.data_type != msg.data_type {
            clients.stats.type_mismatches += 1;
            tracing::debug!(
                var = %String::from_utf8_lossy(msg.key),
                var_type = %var.data_type.as_char(),
                msg_type = %msg.data_type.as_char(),
                src = %String::from_utf8_lossy(msg.src),
                "write with a different data type dropped"
            );
            return;
        }
        debug_assert_eq!(msg.msg_type, MsgType::NOTIFY);
        let fill = msg.community.is_empty().then_some(&community[..]);
        // the variable keeps the very mail its subscribers get
        let mail = Mail::from_view(msg, wire, fill, scratch);
        var.store(&mail, msg, now);
        for info in var.subscribers.values_mut() {
            if info.expired(now) {
                clients.post(info.slot, mail.clone());
                info.last_sent = now;
            }
        }
    }

    /// `CMOOSDB::OnRegister` (§7 REGISTER): adds or replaces the subscription; if the variable
    /// exists and was written, its current value is queued at once (id -1).
    pub fn register(&mut self, name: &Bytes, key: &Bytes, interval: f64, now: f64) {
        if name.is_empty() || !self.admit(key) {
            return;
        }
        // only a connected client can subscribe: mail needs a mailbox
        let Some(slot) = self.clients.slot(name) else {
            return;
        };
        let already = self.vars.contains_key(key);
        if !already {
            self.event(DbEventKind::Create, name, || {
                String::from_utf8_lossy(key).into_owned()
            });
        }
        self.event(DbEventKind::Register, name, || {
            format!("{}@{interval:.1}", String::from_utf8_lossy(key))
        });
        let var = self
            .vars
            .entry(key.clone())
            .or_insert_with(|| Var::new(key.clone(), DataType::NOT_SET));
        let mut info = RegisterInfo::new(interval, slot);
        if already && var.written_to != 0 {
            self.clients.post(slot, Mail::new(&var.to_msg()));
            info.last_sent = now;
        }
        var.subscribers.insert(name.clone(), info);
    }

    /// `CMOOSDB::OnUnRegister` (§7 UNREGISTER).
    pub fn unregister(&mut self, name: &Bytes, key: &[u8]) {
        if let Some(v) = self.vars.get_mut(key) {
            v.subscribers.remove(name);
        }
    }

    /// §7 WILDCARD_REGISTER: keeps the filter and turns every existing match into a registration.
    pub fn wildcard_register(&mut self, name: &Bytes, spec: &[u8], now: f64) {
        if name.is_empty() {
            return;
        }
        self.event(DbEventKind::Wildcard, name, || {
            String::from_utf8_lossy(spec).into_owned()
        });
        let filter = MsgFilter::parse(spec);
        let matching: Vec<Bytes> = self
            .vars
            .values()
            .filter(|v| filter.matches(&v.name, v.writer()))
            .map(|v| v.name.clone())
            .collect();
        let interval = filter.interval;
        if let Some(c) = self.clients.get_mut(name)
            && !c.filters.contains(&filter)
        {
            if c.filters.len() >= MAX_FILTERS_PER_CLIENT {
                self.clients.stats.filters_refused += 1;
                tracing::warn!(
                    client = %String::from_utf8_lossy(name),
                    "wildcard registration refused: {MAX_FILTERS_PER_CLIENT} filters already held"
                );
                return;
            }
            c.filters.push(filter);
        }
        for key in matching {
            self.register(name, &key, interval, now);
        }
    }

    /// §7 WILDCARD_UNREGISTER: drops the subscriptions of current matches; the filter stays.
    pub fn wildcard_unregister(&mut self, name: &Bytes, spec: &[u8]) {
        let filter = MsgFilter::parse(spec);
        for v in self.vars.values_mut() {
            if filter.matches(&v.name, v.writer()) {
                v.subscribers.remove(name);
            }
        }
    }

    /// True if `key` exists or may be created under the variable limit.
    fn admit(&mut self, key: &[u8]) -> bool {
        if self.vars.len() < self.var_limit || self.vars.contains_key(key) {
            return true;
        }
        let stats = &mut self.clients.stats;
        stats.vars_refused += 1;
        if stats.vars_refused == 1 {
            tracing::warn!(
                limit = self.var_limit,
                var = %String::from_utf8_lossy(key),
                "variable limit reached: refusing to create more variables"
            );
        }
        false
    }

    /// A NOTIFY made by the DB itself: src `MOOSDB_<community>`, community set, time now.
    fn publish(&mut self, key: &'static [u8], value: Value, now: f64) {
        let mut m = Message::notify(Bytes::from_static(key), value, now);
        m.src = self.name.clone();
        m.community = self.community.clone();
        self.notify(m, now);
    }
}

/// Events kept for `--event_log` between two takes; past it they are counted, not kept.
pub const EVENT_QUEUE_LIMIT: usize = 65_536;

/// What `--event_log` records (`MOOSDBLogger`'s events).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DbEventKind {
    Connect,
    Disconnect,
    Register,
    Wildcard,
    Create,
}

impl DbEventKind {
    /// The event's name as the reference writes it (upper case).
    pub fn name(self) -> &'static str {
        match self {
            DbEventKind::Connect => "CONNECT",
            DbEventKind::Disconnect => "DISCONNECT",
            DbEventKind::Register => "REGISTER",
            DbEventKind::Wildcard => "WILDCARD",
            DbEventKind::Create => "CREATE",
        }
    }
}

/// One event: what happened, the client it concerns, details (`NAV_X@0.0` for a registration).
#[derive(Debug, Clone, PartialEq)]
pub struct DbEvent {
    pub kind: DbEventKind,
    pub client: String,
    pub detail: String,
}

#[derive(Debug, Default)]
struct EventQueue {
    events: VecDeque<DbEvent>,
    dropped: u64,
}

#[cfg(test)]
mod tests;
