//! The share app's logic without sockets or a bus: mail in, datagrams out per address (in
//! bounded queues that count what they drop), datagrams in, messages to post out, run-time
//! `<APP>_CMD` requests, the summaries once a second and the AppCast lines. The app around it
//! only moves bytes.

use std::collections::{BTreeMap, VecDeque};
use std::net::IpAddr;

use moos_lite::wire::{DataType, Message, MsgType};

use crate::config::{QUEUE_BYTES, ShareConfig};
use crate::datagram::{self, DatagramError};
use crate::route::{Command, Endpoint, RouteError, parse_command};
use crate::router::{Registration, RouteId, Router};

/// What is waiting for, and happened to, one output address.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutQueue {
    pub waiting: VecDeque<Vec<u8>>,
    /// Bytes in `waiting`.
    pub waiting_bytes: usize,
    pub sent: u64,
    /// Datagrams dropped because the queue was full.
    pub dropped: u64,
    /// Datagrams dropped on purpose (`simulated_loss`).
    pub lost: u64,
    /// Sends that failed (the address stays; later sends are tried).
    pub failed: u64,
    pub last_error: Option<String>,
}

/// Counts of the receiving side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InputStats {
    pub received: u64,
    pub posted: u64,
    /// From a sender not in the allow list.
    pub not_allowed: u64,
    /// Not one MOOS message.
    pub malformed: u64,
    /// Not a notification of a double, string or binary value.
    pub not_notify: u64,
    /// A key this app subscribes to itself (posting it would send it straight back).
    pub own_keys: u64,
}

/// Why a received datagram is not posted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejected {
    #[error("sender {0} is not in the allow list")]
    NotAllowed(IpAddr),
    #[error("from {from}: {error}")]
    Malformed { from: IpAddr, error: DatagramError },
    #[error("from {0}: not a notification")]
    NotNotify(IpAddr),
    #[error("`{0}` is a key this app subscribes to: not posted")]
    OwnKey(String),
}

/// What a `<APP>_CMD` request did.
#[derive(Debug, Clone, PartialEq)]
pub enum CommandOutcome {
    /// The table changed: register again, open new addresses.
    Changed,
    Unchanged,
    /// Older than the app (the reference ignores those too).
    Stale,
    Refused(RouteError),
}

pub struct Share {
    cfg: ShareConfig,
    cmd_var: String,
    start_time: f64,
    queues: BTreeMap<Endpoint, OutQueue>,
    route_sent: BTreeMap<RouteId, u64>,
    too_large: u64,
    last_error: Option<String>,
    input: InputStats,
    last_summary: Option<f64>,
    /// The state of the `simulated_loss` draws (splitmix64).
    loss_state: u64,
}

/// A uniform draw in [0, 1) (splitmix64), for `simulated_loss`.
fn unit_draw(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl Share {
    /// The logic for an app running as `run_name` since MOOS time `start_time`.
    pub fn new(cfg: ShareConfig, run_name: &str, start_time: f64) -> Share {
        let mut s = Share {
            cfg,
            cmd_var: format!("{}_CMD", run_name.to_ascii_uppercase()),
            start_time,
            queues: BTreeMap::new(),
            route_sent: BTreeMap::new(),
            too_large: 0,
            last_error: None,
            input: InputStats::default(),
            last_summary: None,
            loss_state: 0,
        };
        s.loss_state = s.cfg.loss_seed;
        s.open_queues();
        s
    }

    fn open_queues(&mut self) {
        for e in self.cfg.router.output_endpoints() {
            self.queues.entry(e).or_default();
        }
    }

    pub fn router(&self) -> &Router {
        &self.cfg.router
    }

    pub fn config(&self) -> &ShareConfig {
        &self.cfg
    }

    /// `PSHARE_CMD`, or `<ALIAS>_CMD` under an alias.
    pub fn command_var(&self) -> &str {
        &self.cmd_var
    }

    /// What to subscribe to: the routes' variables and the command variable.
    pub fn registrations(&self) -> Vec<Registration> {
        let mut r = self.cfg.router.registrations();
        r.push(Registration::Exact(self.cmd_var.clone()));
        r
    }

    /// One message of mail at MOOS time `now`: a command, or a share to queue.
    pub fn on_mail(&mut self, msg: &Message, now: f64) -> Option<CommandOutcome> {
        if msg.key.as_ref() == self.cmd_var.as_bytes() {
            return Some(self.on_command(msg));
        }
        let key = msg.key_str();
        for d in self.cfg.router.route(&key, &msg.src_str(), now) {
            match datagram::encode(&datagram::renamed(msg, &d.dest_name)) {
                Ok(bytes) => {
                    *self.route_sent.entry(d.route).or_default() += 1;
                    let lose = self.cfg.simulated_loss > 0.0
                        && unit_draw(&mut self.loss_state) < self.cfg.simulated_loss;
                    let q = self.queues.entry(d.endpoint).or_default();
                    if lose {
                        q.lost += 1;
                    } else if q.waiting.len() >= self.cfg.queue_length
                        || q.waiting_bytes + bytes.len() > QUEUE_BYTES
                    {
                        q.dropped += 1;
                    } else {
                        q.waiting_bytes += bytes.len();
                        q.waiting.push_back(bytes);
                    }
                }
                Err(e) => {
                    self.too_large += 1;
                    self.last_error = Some(e.to_string());
                }
            }
        }
        None
    }

    fn on_command(&mut self, msg: &Message) -> CommandOutcome {
        if msg.time < self.start_time {
            return CommandOutcome::Stale;
        }
        let result = match parse_command(&msg.sval_str()) {
            Ok(Command::Output(o)) => self.cfg.router.add_output(&o),
            Ok(Command::Input(i)) => self.cfg.router.add_input(&i).map(|n| !n.is_empty()),
            Err(e) => Err(e),
        };
        match result {
            Ok(true) => {
                self.open_queues();
                CommandOutcome::Changed
            }
            Ok(false) => CommandOutcome::Unchanged,
            Err(e) => CommandOutcome::Refused(e),
        }
    }

    /// The datagrams waiting for each address, taken out of their queues.
    pub fn take_datagrams(&mut self) -> Vec<(Endpoint, Vec<Vec<u8>>)> {
        self.queues
            .iter_mut()
            .filter(|(_, q)| !q.waiting.is_empty())
            .map(|(e, q)| {
                q.waiting_bytes = 0;
                (e.clone(), q.waiting.drain(..).collect())
            })
            .collect()
    }

    /// How sending `n` datagrams to `endpoint` went.
    pub fn sent(&mut self, endpoint: &Endpoint, n: u64, result: Result<(), String>) {
        let q = self.queues.entry(endpoint.clone()).or_default();
        match result {
            Ok(()) => q.sent += n,
            Err(e) => {
                q.failed += n;
                q.last_error = Some(e);
            }
        }
    }

    /// Counts `n` datagrams dropped for `endpoint` outside the queue (the socket's own queue
    /// was full).
    pub fn dropped(&mut self, endpoint: &Endpoint, n: u64) {
        self.queues.entry(endpoint.clone()).or_default().dropped += n;
    }

    /// A datagram from `from`: the message to post keeping its source, or why not.
    pub fn on_datagram(&mut self, from: IpAddr, bytes: &[u8]) -> Result<Message, Rejected> {
        self.input.received += 1;
        if !self.cfg.allow.is_empty() && !self.cfg.allow.allows(from) {
            self.input.not_allowed += 1;
            return Err(Rejected::NotAllowed(from));
        }
        let msg = datagram::decode_limited(bytes, self.cfg.max_datagram).map_err(|error| {
            self.input.malformed += 1;
            Rejected::Malformed { from, error }
        })?;
        let value_type = matches!(
            msg.data_type,
            DataType::DOUBLE | DataType::STRING | DataType::BINARY
        );
        if msg.msg_type != MsgType::NOTIFY || !value_type {
            self.input.not_notify += 1;
            return Err(Rejected::NotNotify(from));
        }
        let key = msg.key_str();
        if key == self.cmd_var || self.cfg.router.is_subscribed(&key, &msg.src_str()) {
            self.input.own_keys += 1;
            return Err(Rejected::OwnKey(key.into_owned()));
        }
        self.input.posted += 1;
        Ok(msg)
    }

    pub fn input_stats(&self) -> InputStats {
        self.input
    }

    pub fn queue(&self, endpoint: &Endpoint) -> Option<&OutQueue> {
        self.queues.get(endpoint)
    }

    /// `(PSHARE_OUTPUT_SUMMARY, PSHARE_INPUT_SUMMARY)` when a second has passed since the last.
    pub fn summaries(&mut self, now: f64) -> Option<(String, String)> {
        if self.last_summary.is_some_and(|t| now - t < 1.0) {
            return None;
        }
        self.last_summary = Some(now);
        Some((
            self.cfg.router.output_summary(),
            self.cfg.router.input_summary(),
        ))
    }

    /// The AppCast: every route with what it sent, every address with its queue, the inputs.
    pub fn report(&self) -> Vec<String> {
        let mut lines = vec!["Routes (key -> name @ address, rate limit, sent):".to_string()];
        let mut any = false;
        for (id, r) in self.cfg.router.routes() {
            any = true;
            let rate = if r.frequency > 0.0 {
                format!("{} Hz", r.frequency)
            } else {
                "every message".into()
            };
            let from = r
                .wildcard
                .as_ref()
                .map(|w| format!(" (from {w})"))
                .unwrap_or_default();
            lines.push(format!(
                "  {} -> {} @ {}, {rate}, {} sent{from}",
                r.key,
                r.dest_name,
                r.endpoint.summary(),
                self.route_sent.get(&id).copied().unwrap_or(0)
            ));
        }
        for (pat, dest, e, f) in self.cfg.router.wildcard_routes() {
            any = true;
            lines.push(format!(
                "  {pat} -> {dest}<key> @ {}, {}",
                e.summary(),
                if f > 0.0 {
                    format!("{f} Hz")
                } else {
                    "every message".into()
                }
            ));
        }
        if !any {
            lines.push("  none".into());
        }
        lines.push("Addresses (sent, dropped, failed, waiting):".into());
        for (e, q) in &self.queues {
            lines.push(format!(
                "  {}: {} sent, {} dropped, {} failed, {} waiting{}{}",
                e.summary(),
                q.sent,
                q.dropped,
                q.failed,
                q.waiting.len(),
                if self.cfg.simulated_loss > 0.0 {
                    format!(", {} lost on purpose (simulated_loss)", q.lost)
                } else {
                    String::new()
                },
                q.last_error
                    .as_ref()
                    .map(|x| format!(" (last error: {x})"))
                    .unwrap_or_default()
            ));
        }
        if self.too_large > 0 {
            lines.push(format!(
                "  {} messages over 48 KiB not sent{}",
                self.too_large,
                self.last_error
                    .as_ref()
                    .map(|x| format!(" (last: {x})"))
                    .unwrap_or_default()
            ));
        }
        let i = self.input;
        let listening: Vec<String> = self.cfg.router.inputs().map(Endpoint::summary).collect();
        lines.push(format!(
            "Inputs: {}",
            if listening.is_empty() {
                "none".into()
            } else {
                listening.join(", ")
            }
        ));
        lines.push(format!(
            "  {} received, {} posted, {} not allowed, {} malformed, {} not notifications, {} own keys",
            i.received, i.posted, i.not_allowed, i.malformed, i.not_notify, i.own_keys
        ));
        lines
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CommandLine;
    use bytes::Bytes;
    use moos_lite::mission::Mission;

    fn share(body: &str) -> Share {
        let text = format!("ProcessConfig = pShare\n{{\n{body}\n}}\n");
        let m = Mission::parse(&text, "t.moos").unwrap();
        let cfg =
            ShareConfig::from_block(m.block("pShare").unwrap(), &CommandLine::default()).unwrap();
        Share::new(cfg, "pShare", 100.0)
    }

    fn mail(key: &str, v: f64, src: &str, t: f64) -> Message {
        let mut m = Message::notify(key.to_string(), v, t);
        m.src = Bytes::copy_from_slice(src.as_bytes());
        m.community = Bytes::from_static(b"alpha");
        m
    }

    const LOCAL: IpAddr = IpAddr::V4(std::net::Ipv4Addr::LOCALHOST);

    #[test]
    fn mail_becomes_renamed_datagrams_per_address() {
        let mut s = share(
            "output = src_name = NAV_X, dest_name = X_A, route = 127.0.0.1:9301 & multicast_3",
        );
        assert_eq!(
            s.registrations(),
            [
                Registration::Exact("NAV_X".into()),
                Registration::Exact("PSHARE_CMD".into())
            ]
        );
        assert_eq!(
            s.on_mail(&mail("NAV_X", 5.0, "uSimAUV", 101.0), 101.0),
            None
        );
        let out = s.take_datagrams();
        assert_eq!(out.len(), 2);
        for (_, ds) in &out {
            let m = datagram::decode(&ds[0]).unwrap();
            assert_eq!(
                (m.key.as_ref(), m.src.as_ref(), m.dval),
                (&b"X_A"[..], &b"uSimAUV"[..], 5.0)
            );
        }
        assert!(s.take_datagrams().is_empty());
        let e = out[0].0.clone();
        s.sent(&e, 1, Ok(()));
        s.sent(&e, 1, Err("unreachable".into()));
        let q = s.queue(&e).unwrap();
        assert_eq!((q.sent, q.failed), (1, 1));
    }

    #[test]
    fn a_full_queue_drops_and_counts() {
        let mut s = share("queue_length = 2\noutput = src_name = X, route = 127.0.0.1:9301");
        for i in 0..5 {
            s.on_mail(&mail("X", i as f64, "a", 101.0), 101.0);
        }
        let e = s.router().output_endpoints().into_iter().next().unwrap();
        assert_eq!(s.queue(&e).unwrap().dropped, 3);
        assert_eq!(s.take_datagrams()[0].1.len(), 2);
        assert!(
            s.report().iter().any(|l| l.contains("3 dropped")),
            "{:?}",
            s.report()
        );
    }

    #[test]
    fn a_queue_holds_at_most_its_bytes() {
        let mut s = share("output = src_name = X, route = 127.0.0.1:9301");
        let big = "x".repeat(40_000);
        for _ in 0..200 {
            let m = Message::notify(Bytes::from_static(b"X"), big.as_str(), 101.0);
            s.on_mail(&m, 101.0);
        }
        let e = s.router().output_endpoints().into_iter().next().unwrap();
        let q = s.queue(&e).unwrap();
        assert!(q.waiting_bytes <= QUEUE_BYTES, "{}", q.waiting_bytes);
        assert!(
            q.waiting.len() > 90 && q.waiting.len() < 110,
            "{}",
            q.waiting.len()
        );
        assert_eq!(q.dropped as usize + q.waiting.len(), 200);
        assert_eq!(s.take_datagrams()[0].1.len() + q_dropped(&s, &e), 200);
        assert_eq!(s.queue(&e).unwrap().waiting_bytes, 0);
    }

    fn q_dropped(s: &Share, e: &Endpoint) -> usize {
        s.queue(e).unwrap().dropped as usize
    }

    #[test]
    fn simulated_loss_drops_that_fraction_repeatably() {
        let run = |seed: u64| {
            let mut s = share(&format!(
                "simulated_loss = 0.2\nloss_seed = {seed}\nqueue_length = 100000\n\
                 output = src_name = X, route = 127.0.0.1:9301"
            ));
            for i in 0..10_000 {
                s.on_mail(&mail("X", i as f64, "a", 101.0), 101.0);
            }
            let e = s.router().output_endpoints().into_iter().next().unwrap();
            let sent: Vec<f64> = s.take_datagrams()[0]
                .1
                .iter()
                .map(|d| datagram::decode(d).unwrap().dval)
                .collect();
            let lost = s.queue(&e).unwrap().lost;
            assert_eq!(lost + sent.len() as u64, 10_000);
            assert!(
                s.report()
                    .iter()
                    .any(|l| l.contains(&format!("{lost} lost")))
            );
            (lost, sent)
        };
        let (lost, sent) = run(1);
        assert!((1800..2200).contains(&lost), "{lost} of 10 000 lost");
        assert_eq!(
            run(1),
            (lost, sent.clone()),
            "the same seed, the same drops"
        );
        assert_ne!(run(2).1, sent, "another seed, other drops");
    }

    #[test]
    fn received_shares_keep_their_source_unless_they_are_ours() {
        let mut s = share("output = src_name = DEPLOY, route = 127.0.0.1:9301\nallow = 127.0.0.1");
        let d = datagram::encode(&mail("NAV_X", 1.5, "uSimAUV", 101.0)).unwrap();
        let m = s.on_datagram(LOCAL, &d).unwrap();
        assert_eq!(
            (m.key_str().as_ref(), m.src_str().as_ref()),
            ("NAV_X", "uSimAUV")
        );
        let own = datagram::encode(&mail("DEPLOY", 1.0, "x", 1.0)).unwrap();
        assert_eq!(
            s.on_datagram(LOCAL, &own),
            Err(Rejected::OwnKey("DEPLOY".into()))
        );
        let cmd = datagram::encode(&mail("PSHARE_CMD", 1.0, "x", 1.0)).unwrap();
        assert!(matches!(
            s.on_datagram(LOCAL, &cmd),
            Err(Rejected::OwnKey(_))
        ));
        let other: IpAddr = "10.0.0.9".parse().unwrap();
        assert_eq!(s.on_datagram(other, &d), Err(Rejected::NotAllowed(other)));
        assert!(matches!(
            s.on_datagram(LOCAL, &d[..20]),
            Err(Rejected::Malformed { .. })
        ));
        let mut reg = mail("X", 0.0, "x", 1.0);
        reg.msg_type = MsgType::REGISTER;
        let reg = datagram::encode(&reg).unwrap();
        assert_eq!(s.on_datagram(LOCAL, &reg), Err(Rejected::NotNotify(LOCAL)));
        let i = s.input_stats();
        assert_eq!(
            (
                i.received,
                i.posted,
                i.own_keys,
                i.not_allowed,
                i.malformed,
                i.not_notify
            ),
            (6, 1, 2, 1, 1, 1)
        );
    }

    #[test]
    fn commands_add_routes_at_run_time() {
        let mut s = share("");
        let mut cmd = Message::notify(
            "PSHARE_CMD",
            "cmd=output,src_name=P,dest_name=H,route=127.0.0.1:9400,frequency=10.0",
            101.0,
        );
        assert_eq!(s.on_mail(&cmd, 101.0), Some(CommandOutcome::Changed));
        assert_eq!(s.on_mail(&cmd, 101.0), Some(CommandOutcome::Unchanged));
        assert!(s.registrations().contains(&Registration::Exact("P".into())));
        cmd.time = 99.0;
        assert_eq!(s.on_mail(&cmd, 101.0), Some(CommandOutcome::Stale));
        let bad = Message::notify("PSHARE_CMD", "cmd=output,src_name=P,route=h:x", 101.0);
        assert!(matches!(
            s.on_mail(&bad, 101.0),
            Some(CommandOutcome::Refused(RouteError::BadPort(_)))
        ));
        let inp = Message::notify("PSHARE_CMD", "cmd=input,route=127.0.0.1:9500", 101.0);
        assert_eq!(s.on_mail(&inp, 101.0), Some(CommandOutcome::Changed));
        s.on_mail(&mail("P", 1.0, "a", 101.0), 101.0);
        assert_eq!(s.take_datagrams().len(), 1);
        let (o, i) = s.summaries(101.0).unwrap();
        assert_eq!(o, "P->H:127.0.0.1:9400");
        assert_eq!(i, "127.0.0.1:9500");
        assert_eq!(s.summaries(101.5), None);
        assert!(s.summaries(102.0).is_some());
    }

    #[test]
    fn an_alias_has_its_own_command_variable() {
        let text = "ProcessConfig = pShare_B\n{\n}\n";
        let m = Mission::parse(text, "t.moos").unwrap();
        let cfg =
            ShareConfig::from_block(m.block("pShare_B").unwrap(), &CommandLine::default()).unwrap();
        assert_eq!(
            Share::new(cfg, "pShare_B", 0.0).command_var(),
            "PSHARE_B_CMD"
        );
    }

    #[test]
    fn the_report_lists_every_route() {
        let mut s = share(
            "output = src_name = X, route = 127.0.0.1:9301, frequency = 2\noutput = src_name = NAV_*, dest_name = V_, route = multicast_1",
        );
        s.on_mail(&mail("NAV_Y", 1.0, "a", 101.0), 101.0);
        let r = s.report().join("\n");
        assert!(r.contains("X -> X @ 127.0.0.1:9301, 2 Hz, 0 sent"), "{r}");
        assert!(r.contains("NAV_Y -> V_NAV_Y @ 224.1.1.11:24461:multicast_1, every message, 1 sent (from NAV_*:*)"), "{r}");
        assert!(r.contains("NAV_*:* -> V_<key>"), "{r}");
        assert!(r.contains("Inputs: none"), "{r}");
    }
}
