//! pFoxglove: the bus as a Foxglove WebSocket server, and the map page.
//!
//! Every variable that passes the patterns is a channel `/KEY` carrying pLogMCAP's JSON
//! records ([`moos_mcap::record`]), advertised when the variable first comes and closed when
//! the DB no longer lists it and it has had no mail for a summary's period (`DB_VARSUMMARY`,
//! after a DB restart). The derived channels are
//! [`moos_mcap::derive`]'s, the same code as the log's. A client may post to the allow-list
//! only ([`crate::publish`]).
//!
//! The WebSocket server and the page's HTTP server run on a runtime of their own (one worker
//! thread), so a viewer never holds up the app's connection to the bus: logging a message to
//! a channel only puts it on each subscribed client's queue of `message_backlog_size`, which
//! drops its oldest when full.

use std::collections::{HashMap, HashSet, VecDeque};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use bytes::Bytes;
use foxglove::websocket::{Capability, Client, ClientChannel, ServerListener, Status, StatusLevel};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::{DataType, Message, Value};
use moos_mcap::derive::{DeriveOptions, Derived, Deriver, Topic};
use moos_mcap::logger::{AppCastPoll, RunWarnings};
use moos_mcap::{foxglove as fx, record};

use crate::config::{EXAMPLE, INTERFACE, KEYS, LiveConfig};
use crate::http::{Pages, serve};
use crate::publish::{AllowList, parse_payload};

/// Posts from viewers waiting for the app's next iterate (a client that floods is cut at this).
pub const MAX_PENDING_POSTS: usize = 256;

/// What the listener shares with the app.
#[derive(Default)]
pub struct Shared {
    pub pending: Mutex<VecDeque<(String, Value)>>,
    pub accepted: AtomicU64,
    pub refused: AtomicU64,
    pub overflow: AtomicU64,
    pub last_refusal: Mutex<String>,
    pub connects: AtomicU64,
    pub disconnects: AtomicU64,
    pub subscribes: AtomicU64,
    /// A viewer subscribed to `/scene`: send the whole scene now, not at the next period.
    pub scene_wanted: std::sync::atomic::AtomicBool,
}

struct Listener {
    allow: AllowList,
    shared: Arc<Shared>,
    wake: Arc<tokio::sync::Notify>,
}

impl Listener {
    fn refuse(&self, client: &Client, why: String) {
        tracing::warn!("refused a post from viewer {}: {why}", client.id());
        self.shared.refused.fetch_add(1, Ordering::Relaxed);
        *self
            .shared
            .last_refusal
            .lock()
            .unwrap_or_else(|e| e.into_inner()) = why.clone();
        client.send_status(Status::new(StatusLevel::Error, format!("pFoxglove: {why}")));
    }
}

impl ServerListener for Listener {
    fn on_client_advertise(&self, client: Client, channel: &ClientChannel) {
        if let Err(e) = self.allow.key_for(&channel.topic) {
            client.send_status(Status::new(
                StatusLevel::Warning,
                format!("pFoxglove: posts on {} will be refused: {e}", channel.topic),
            ));
        }
    }

    fn on_message_data(&self, client: Client, channel: &ClientChannel, payload: &[u8]) {
        let key = match self.allow.key_for(&channel.topic) {
            Ok(k) => k,
            Err(e) => return self.refuse(&client, e.to_string()),
        };
        if channel.encoding != "json" {
            return self.refuse(
                &client,
                format!("{key}: encoding `{}` (json only)", channel.encoding),
            );
        }
        match parse_payload(key, payload) {
            Ok(v) => {
                let mut q = self
                    .shared
                    .pending
                    .lock()
                    .unwrap_or_else(|e| e.into_inner());
                if q.len() >= MAX_PENDING_POSTS {
                    self.shared.overflow.fetch_add(1, Ordering::Relaxed);
                    drop(q);
                    return self.refuse(&client, format!("{key}: too many posts waiting"));
                }
                q.push_back((key.to_string(), v));
                self.shared.accepted.fetch_add(1, Ordering::Relaxed);
                drop(q);
                self.wake.notify_one();
            }
            Err(e) => self.refuse(&client, format!("{key}: {e}")),
        }
    }

    fn on_subscribe(&self, _client: Client, channel: foxglove::websocket::ChannelView) {
        self.shared.subscribes.fetch_add(1, Ordering::Relaxed);
        if channel.topic() == fx::SCENE_TOPIC {
            self.shared.scene_wanted.store(true, Ordering::Relaxed);
            self.wake.notify_one();
        }
    }

    fn on_client_connect(&self) {
        self.shared.connects.fetch_add(1, Ordering::Relaxed);
    }

    fn on_client_disconnect(&self) {
        self.shared.disconnects.fetch_add(1, Ordering::Relaxed);
    }
}

/// The servers, on their own runtime.
struct Servers {
    runtime: tokio::runtime::Runtime,
    ws: foxglove::WebSocketServerHandle,
    ws_addr: SocketAddr,
    map_addr: Option<SocketAddr>,
}

/// A `/KEY` channel and the data type it was made for.
struct VarChannel {
    channel: Arc<RawChannel>,
    data_type: u8,
    /// Mail came since the last `DB_VARSUMMARY`: a summary the DB wrote before that mail does
    /// not list the variable yet, and must not close its channel.
    fresh: bool,
}

pub struct Foxglove {
    cfg: LiveConfig,
    fctx: Arc<Context>,
    servers: Option<Servers>,
    shared: Arc<Shared>,
    vars: HashMap<Bytes, VarChannel>,
    derived: Option<(Deriver, [Arc<RawChannel>; Topic::ALL.len()])>,
    out: Vec<Derived>,
    buf: Vec<u8>,
    warnings: RunWarnings,
    sent: u64,
    last_ns: u64,
    appcast_poll: AppCastPoll,
    /// The SDK's "outbox for client … full" log lines (at most one per 30 s).
    outbox_full: Arc<AtomicU64>,
    closed: u64,
}

fn type_byte(t: DataType) -> u8 {
    match t {
        DataType::DOUBLE | DataType::BINARY => t.0,
        _ => DataType::STRING.0,
    }
}

fn json_channel(
    fctx: &Arc<Context>,
    topic: &str,
    (name, schema): (&str, String),
) -> Arc<RawChannel> {
    ChannelBuilder::new(topic)
        .context(fctx)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.into_bytes()))
        .build_raw()
        .expect("a JSON channel with a JSON schema builds")
}

/// The variables among `keys` that a `DB_VARSUMMARY` (a line per variable, its name first) no
/// longer lists; none when the summary lists nothing (not a summary to go by).
pub fn forgotten<'a>(summary: &str, keys: impl Iterator<Item = &'a Bytes>) -> Vec<Bytes> {
    let listed: HashSet<&[u8]> = summary
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::as_bytes)
        .collect();
    if listed.is_empty() {
        return Vec::new();
    }
    keys.filter(|k| !listed.contains(k.as_ref()))
        .cloned()
        .collect()
}

/// The page's settings, as `/config.json` serves them.
fn page_config(cfg: &LiveConfig, ws: SocketAddr, community: &str) -> String {
    serde_json::json!({
        "ws_port": ws.port(),
        "community": community,
        "allow_publish": cfg.allow.names(),
        "subprotocol": "foxglove.sdk.v1",
    })
    .to_string()
}

fn start_servers(
    cfg: &LiveConfig,
    fctx: &Arc<Context>,
    listener: Arc<Listener>,
    community: &str,
) -> Result<Servers, String> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .thread_name("pFoxglove-ws")
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the server runtime: {e}"))?;
    let server = WebSocketServer::new()
        .name(format!("pFoxglove {community}"))
        .bind(cfg.bind.ip().to_string(), cfg.bind.port())
        .capabilities([Capability::ClientPublish])
        .supported_encodings(["json"])
        .message_backlog_size(cfg.backlog)
        .listener(listener)
        .context(fctx)
        .tokio_runtime(runtime.handle());
    let map_bind = cfg.map_bind;
    let cfg2 = cfg.clone();
    let community = community.to_string();
    // the app's own runtime is running on this thread: start the servers from another
    let handle = runtime.handle().clone();
    std::thread::scope(|s| {
        s.spawn(move || {
            handle.block_on(async move {
                let ws = server
                    .start()
                    .await
                    .map_err(|e| format!("cannot serve ws://{}: {e}", cfg2.bind))?;
                let ws_addr = SocketAddr::new(cfg2.bind.ip(), ws.port());
                let map_addr = match map_bind {
                    None => None,
                    Some(a) => {
                        let l = tokio::net::TcpListener::bind(a)
                            .await
                            .map_err(|e| format!("cannot serve the map page on http://{a}: {e}"))?;
                        let local = l.local_addr().map_err(|e| e.to_string())?;
                        let pages = Arc::new(Pages {
                            index_html: crate::MAP_PAGE.to_string(),
                            config_json: page_config(&cfg2, ws_addr, &community),
                        });
                        tokio::spawn(serve(l, pages));
                        Some(local)
                    }
                };
                Ok::<_, String>((ws, ws_addr, map_addr))
            })
        })
        .join()
        .map_err(|_| "the server thread panicked".to_string())?
    })
    .map(|(ws, ws_addr, map_addr)| Servers {
        runtime,
        ws,
        ws_addr,
        map_addr,
    })
}

impl Foxglove {
    fn log_ns(&mut self) -> u64 {
        let ns = moos_mcap::unix_ns().max(self.last_ns + 1);
        self.last_ns = ns;
        ns
    }

    fn var_channel(&mut self, m: &Message) -> &Arc<RawChannel> {
        let t = type_byte(m.data_type);
        let stale = self.vars.get(&m.key).is_some_and(|v| v.data_type != t);
        if stale {
            // one topic per variable: a variable that changes type gets a new channel
            if let Some(v) = self.vars.remove(&m.key) {
                v.channel.close();
                self.closed += 1;
            }
        }
        let fctx = self.fctx.clone();
        let v = self.vars.entry(m.key.clone()).or_insert_with(|| {
            let key = String::from_utf8_lossy(&m.key);
            VarChannel {
                channel: json_channel(&fctx, &format!("/{key}"), record::schema(DataType(t))),
                data_type: t,
                fresh: true,
            }
        });
        v.fresh = true;
        &v.channel
    }

    /// Closes the channels of variables the DB no longer has: absent from this summary and
    /// without mail since the one before (a variable that first came just now may be missing
    /// from a summary the DB wrote before it; closing its channel then would leave a viewer
    /// that subscribed to it with nothing).
    fn prune(&mut self, summary: &str) {
        for k in forgotten(summary, self.vars.keys()) {
            if self.vars.get(&k).is_some_and(|v| !v.fresh)
                && let Some(v) = self.vars.remove(&k)
            {
                v.channel.close();
                self.closed += 1;
            }
        }
        for v in self.vars.values_mut() {
            v.fresh = false;
        }
    }

    fn put_log(&mut self, ns: u64, level: u8, name: &str, text: &str) {
        if let Some((_, ch)) = &self.derived {
            let data = fx::log(ns, level, name, text).to_string();
            ch[Topic::Log as usize]
                .log_with_meta(data.as_bytes(), PartialMetadata::with_log_time(ns));
        }
    }
}

impl MoosApp for Foxglove {
    fn info() -> AppInfo {
        AppInfo {
            name: "pFoxglove",
            about: "The bus live in Foxglove (WebSocket) and a map page in the browser",
            version: env!("CARGO_PKG_VERSION"),
            example: EXAMPLE,
            interface: INTERFACE,
            keys: KEYS,
            default_app_tick: 20.0,
        }
    }

    fn check_config(block: &Block, mission: &Mission) -> Result<(), MissionError> {
        LiveConfig::from_block(block, mission).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError> {
        let cfg = LiveConfig::from_block(block, mission)?;
        let fctx = Context::new();
        let shared = Arc::new(Shared::default());
        let listener = Arc::new(Listener {
            allow: cfg.allow.clone(),
            shared: shared.clone(),
            wake: ctx.wake_handle(),
        });
        let outbox_full = moos_lite::app::log_count::watch("foxglove", "outbox for client");
        let servers = start_servers(&cfg, &fctx, listener, mission.community()).map_err(|why| {
            let e = block.get("bind").cloned();
            MissionError::BadValue {
                at: e
                    .as_ref()
                    .map(|e| e.at.clone())
                    .unwrap_or_else(|| block.at.clone()),
                key: "bind".into(),
                value: cfg.bind.to_string(),
                expected: "an address and port this machine can serve".into(),
                hint: why,
            }
        })?;
        let ws_url = format!("ws://{}", servers.ws_addr);
        ctx.event(format!("Foxglove WebSocket at {ws_url}"));
        if let Some(a) = servers.map_addr {
            let url = format!("http://{a}/");
            eprintln!("pFoxglove: map page at {url}, Foxglove WebSocket at {ws_url}");
            ctx.event(format!("map page at {url}"));
        } else {
            eprintln!("pFoxglove: Foxglove WebSocket at {ws_url}");
        }
        let derived = if cfg.derived {
            let mut outlines = Vec::new();
            if let Some(p) = &cfg.obstacle_file {
                match moos_mcap::derive::load_outlines(p) {
                    Ok(o) => outlines = o,
                    Err(e) => ctx.run_warning(format!("/scene without the obstacle file: {e}")),
                }
            }
            let deriver =
                Deriver::new(DeriveOptions::default()).with_water(&outlines, cfg.seabed.clone());
            let ch = Topic::ALL.map(|t| json_channel(&fctx, t.name(), t.schema()));
            Some((deriver, ch))
        } else {
            None
        };
        Ok(Foxglove {
            cfg,
            fctx,
            servers: Some(servers),
            shared,
            vars: HashMap::new(),
            derived,
            out: Vec::new(),
            buf: Vec::with_capacity(256),
            warnings: RunWarnings::default(),
            sent: 0,
            last_ns: 0,
            appcast_poll: AppCastPoll::default(),
            outbox_full,
            closed: 0,
        })
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        ctx.register_wildcard("*", "*", 0.0);
    }

    fn iterate_on_mail(&self) -> bool {
        // a viewer sees a message as soon as it comes, not at the next tick
        true
    }

    fn default_max_app_tick(&self) -> f64 {
        0.0
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        self.take_new_mail(ctx, mail.to_vec());
    }

    fn take_new_mail(&mut self, _ctx: &mut AppContext, mail: Vec<Message>) {
        for m in mail {
            let ns = self.log_ns();
            if m.key.as_ref() == b"DB_VARSUMMARY" && !m.is_double() {
                self.prune(&m.sval_str());
            }
            if let Some((d, ch)) = &mut self.derived {
                d.on_message(&m, ns, &mut self.out);
                for x in self.out.drain(..) {
                    ch[x.topic as usize]
                        .log_with_meta(x.json.as_bytes(), PartialMetadata::with_log_time(x.log_ns));
                }
                if m.key.as_ref() == b"APPCAST" {
                    for (app, text) in self.warnings.new_warnings(&m) {
                        self.put_log(ns, fx::LEVEL_WARNING, &app, &text);
                    }
                }
            }
            if !self.cfg.wants(&m.key) {
                continue;
            }
            let mut data = std::mem::take(&mut self.buf);
            let ch = self.var_channel(&m).clone();
            if ch.has_sinks() {
                data.clear();
                record::write_into(&m, &mut data);
                ch.log_with_meta(&data, PartialMetadata::with_log_time(ns));
                self.sent += 1;
            }
            self.buf = data;
        }
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        let posts: Vec<(String, Value)> = {
            let mut q = self
                .shared
                .pending
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            q.drain(..).collect()
        };
        for (key, value) in posts {
            tracing::info!("a viewer posts {key}");
            ctx.notify(&key, value);
        }
        if self.shared.scene_wanted.swap(false, Ordering::Relaxed) {
            let ns = self.log_ns();
            if let Some((d, ch)) = &mut self.derived
                && let Some(x) = d.full_scene(ns)
            {
                ch[Topic::Scene as usize]
                    .log_with_meta(x.json.as_bytes(), PartialMetadata::with_log_time(ns));
            }
        }
        if self.cfg.appcast_request {
            self.appcast_poll.poll(ctx);
        }
    }

    fn build_report(&self, _ctx: &AppContext) -> Vec<String> {
        let s = &self.shared;
        let l = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let mut r = Vec::new();
        if let Some(sv) = &self.servers {
            r.push(format!("Foxglove: ws://{}", sv.ws_addr));
            if let Some(a) = sv.map_addr {
                r.push(format!("map page: http://{a}/"));
            }
            r.push(format!(
                "viewers: {} now ({} connected, {} left), {} subscriptions made",
                sv.ws.client_count(),
                l(&s.connects),
                l(&s.disconnects),
                l(&s.subscribes)
            ));
        }
        r.push(format!(
            "channels: {} variables, {} closed; {} messages sent to viewers",
            self.vars.len(),
            self.closed,
            self.sent
        ));
        r.push(format!(
            "backlog: {} messages per viewer; 'outbox full' reported {} times (the SDK logs it at most once per 30 s and does not count what it drops)",
            self.cfg.backlog,
            l(&self.outbox_full)
        ));
        r.push(format!(
            "posts: {} accepted, {} refused (allowed: {})",
            l(&s.accepted),
            l(&s.refused),
            self.cfg.allow.names().join(", ")
        ));
        let last = s.last_refusal.lock().unwrap_or_else(|e| e.into_inner());
        if !last.is_empty() {
            r.push(format!("last refused: {last}"));
        }
        r
    }

    fn on_shutdown(&mut self, _ctx: &mut AppContext) {
        if let Some(s) = self.servers.take() {
            let _ = s.ws.stop();
            s.runtime.shutdown_background();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_variable_the_db_no_longer_lists_is_forgotten() {
        let keys = [Bytes::from_static(b"NAV_X"), Bytes::from_static(b"OLD")];
        let summary = "NAV_X                21:00:01.000         uSimAUV              20.0Hz D  3.0\n\
                       DB_TIME              21:00:01.000         MOOSDB_auv1          1.0Hz  D  1.0\n";
        assert_eq!(
            forgotten(summary, keys.iter()),
            vec![Bytes::from_static(b"OLD")]
        );
        assert!(
            forgotten("", keys.iter()).is_empty(),
            "an empty summary forgets nothing"
        );
    }
}
