//! `pShareLite`: [`Share`] wired to the app runtime and to [`Sockets`]. Mail goes through
//! the router into per-address queues, the queues to the send task; datagrams from the
//! listening sockets go through [`Share::on_datagram`] and are posted under their original
//! source ([`AppContext::post_keep_source`]).

// `MissionError` is the config error of every app in the workspace: big, and rare.
#![allow(clippy::result_large_err)]

use std::collections::BTreeMap;
use std::net::Ipv4Addr;
use std::sync::OnceLock;
use std::sync::atomic::Ordering;

use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::Message;

use crate::config::{CommandLine, KEYS, ShareConfig};
use crate::route::Endpoint;
use crate::router::Registration;
use crate::share::{CommandOutcome, Rejected, Share};
use crate::sockets::{InputState, SocketOptions, Sockets};

/// Datagrams read from the sockets in one iterate at most (the rest wait for the next, which
/// is asked for at once).
const DATAGRAMS_PER_ITERATE: usize = 4096;

/// The executable's name; run under it (no alias), the app answers `PSHARE_CMD` as the
/// reference does under its own name.
pub const APP_NAME: &str = "pShareLite";

static COMMAND_LINE: OnceLock<CommandLine> = OnceLock::new();

/// The share options of the command line (`-o=`, `-i=`, ...), taken out by `main` before the
/// runtime reads the rest; the runtime's callbacks read them here.
pub fn set_command_line(cl: CommandLine) {
    let _ = COMMAND_LINE.set(cl);
}

fn command_line() -> CommandLine {
    COMMAND_LINE.get().cloned().unwrap_or_default()
}

/// The name `<NAME>_CMD` is made of: `pShare` under the executable's own name, else the alias.
pub fn command_name(run_name: &str) -> &str {
    if run_name == APP_NAME {
        "pShare"
    } else {
        run_name
    }
}

pub const EXAMPLE: &str = r#"ProcessConfig = pShare      // Run = pShareLite @ NewConsole = false ~ pShare
{
  AppTick   = 20            // Hz; mail is also forwarded as it comes (at most MaxAppTick Hz)

  // What to send: src_name (a name, or var_pattern:app_pattern with * and ?), dest_name
  // (default src_name; a prefix for a wildcard source, ^ for the part * matched), route (one
  // or more of host:port and multicast_N joined by &), frequency (Hz, 0 = every message).
  output = src_name = NODE_REPORT_LOCAL, dest_name = NODE_REPORT, route = 127.0.0.1:9300
  output = src_name = DEPLOY_ALL, route = multicast_7, frequency = 2
  output = src_name = NAV_*:uSim*, dest_name = V1_, route = 10.0.0.5:9301
  output = NAV_HEADING->HDG:10.0.0.5:9301 & multicast_8@4      // the -o= shorthand

  // Where to listen: host:port listens on every address at that port (the host is not
  // used, as in the reference); multicast_N joins the group.
  input = route = localhost:9301 & multicast_7

  multicast_address   = 224.1.1.11  // the group of multicast_N
  multicast_base_port = 24460       // multicast_N is this port + N

  // Beyond the reference:
  bind_loopback = false     // listen on 127.0.0.1 only (and join groups on it)
  allow         = 10.0.0.0/8, 127.0.0.1   // read datagrams from these senders only (default: all)
  max_datagram  = 131072    // bytes; a longer datagram is dropped and counted
  queue_length  = 4096      // datagrams waiting per address (and 4 MiB at most); past it new ones are dropped and counted
  verbose       = false     // log each share received and each send error
  simulated_loss = 0        // bench only: drop this fraction of outgoing datagrams (0.2: one in five)
  loss_seed      = 1        // the seed of those drops
}

// Command line (as pShare): -o='VAR1->Var2:host:port@4.0, VAR3->multicast_8'
//   -i='localhost:9067 & multicast_9' --multicast_base_port=N --multicast_address=A --verbose
// At run time: PSHARE_CMD (<ALIAS>_CMD under an alias) =
//   cmd=output,src_name=X,dest_name=Y,route=multicast_9,frequency=10.0   or   cmd=input,route=...
"#;

pub const INTERFACE: &str = r#"pShareLite: MOOS variables shared between communities over UDP, as pShare

Subscribes to:
  every src_name of an output (exact names, or var_pattern:app_pattern as a wildcard
      subscription), forwarded as the route says
  PSHARE_CMD (<ALIAS>_CMD under an alias)   string   cmd=output,... or cmd=input,...
  APPCAST_REQ                                string   AppCast requests

Publishes:
  each dest_name received on an input     as it came (number, string or binary), under its
                                           original source, community and time
  PSHARE_OUTPUT_SUMMARY   string   once a second: src->dest:host:port[:multicast_N] & ..., ...
  PSHARE_INPUT_SUMMARY    string   once a second: host:port[:multicast_N],...
  <RUNNAME>_STATUS, APPCAST

UDP: one datagram = one MOOS message (the wire layout of a message in a MOOS packet).
"#;

/// The app.
pub struct PShareLite {
    share: Share,
    sockets: Sockets,
    /// Each input listened on: where, or why not.
    inputs: BTreeMap<Endpoint, Result<String, String>>,
    reported_in_drops: u64,
    last_rejected: Option<String>,
}

fn socket_options(cfg: &ShareConfig) -> SocketOptions {
    SocketOptions {
        bind_loopback: cfg.bind_loopback,
        max_datagram: cfg.max_datagram,
    }
}

impl PShareLite {
    /// Listens on every input not listened on yet.
    fn open_inputs(&mut self, ctx: &mut AppContext) {
        let new: Vec<Endpoint> = self
            .share
            .router()
            .inputs()
            .filter(|e| !self.inputs.contains_key(*e))
            .cloned()
            .collect();
        for e in new {
            let group = if e.is_multicast() {
                match e.host.parse::<Ipv4Addr>() {
                    Ok(g) => Some(g),
                    Err(_) => {
                        ctx.run_warning(format!("{}: not an IPv4 group", e.summary()));
                        continue;
                    }
                }
            } else {
                None
            };
            self.inputs
                .insert(e.clone(), Err("not bound yet".to_string()));
            self.sockets.listen(e, group);
        }
    }

    fn register(&self, ctx: &mut AppContext) {
        for r in self.share.registrations() {
            match r {
                Registration::Exact(k) => ctx.register(&k, 0.0),
                Registration::Wildcard {
                    var_pattern,
                    app_pattern,
                } => ctx.register_wildcard(&var_pattern, &app_pattern, 0.0),
            }
        }
    }

    fn input_states(&mut self, ctx: &mut AppContext) {
        while let Ok(s) = self.sockets.states.try_recv() {
            match s {
                InputState::Listening(e, at) => {
                    ctx.retract_run_warning(&listen_warning(&e));
                    ctx.event(format!("listening for {} on {at}", e.summary()));
                    self.inputs.insert(e, Ok(at.to_string()));
                }
                InputState::ListenFailed(e, why) => {
                    ctx.run_warning(listen_warning(&e));
                    ctx.event(format!("cannot listen for {}: {why}", e.summary()));
                    self.inputs.insert(e, Err(why));
                }
            }
        }
    }

    fn receive(&mut self, ctx: &mut AppContext) {
        let verbose = self.share.config().verbose;
        for i in 0..DATAGRAMS_PER_ITERATE {
            let Ok((from, bytes)) = self.sockets.received.try_recv() else {
                break;
            };
            match self.share.on_datagram(from, &bytes) {
                Ok(msg) => {
                    if verbose {
                        tracing::info!(
                            "from {from}: {} by {} of {}",
                            msg.key_str(),
                            msg.src_str(),
                            String::from_utf8_lossy(&msg.community)
                        );
                    }
                    ctx.post_keep_source(msg);
                }
                Err(r) => {
                    ctx.run_warning(rejected_warning(&r));
                    if verbose {
                        tracing::info!("{r}");
                    }
                    self.last_rejected = Some(r.to_string());
                }
            }
            if i + 1 == DATAGRAMS_PER_ITERATE {
                // more may wait: the next iterate at once
                ctx.wake_handle().notify_one();
            }
        }
        let drops = self.sockets.dropped_in.load(Ordering::Relaxed);
        if drops > self.reported_in_drops {
            self.reported_in_drops = drops;
            ctx.run_warning("datagrams came faster than the app read them: some were dropped");
        }
    }

    fn send(&mut self, ctx: &mut AppContext) {
        for (e, r) in self.sockets.take_reports() {
            if r.sent > 0 {
                self.share.sent(&e, r.sent, Ok(()));
            }
            if r.failed > 0 {
                let why = r.last_error.unwrap_or_else(|| "send failed".into());
                if self.share.config().verbose {
                    tracing::info!("{}: {} sends failed: {why}", e.summary(), r.failed);
                }
                ctx.run_warning(format!("sends to {} fail", e.summary()));
                self.share.sent(&e, r.failed, Err(why));
            }
        }
        for (e, batch) in self.share.take_datagrams() {
            let n = batch.len() as u64;
            if !self.sockets.send(e.clone(), batch) {
                self.share.dropped(&e, n);
                ctx.run_warning("shares came faster than the socket sends them: some were dropped");
            }
        }
    }
}

fn listen_warning(e: &Endpoint) -> String {
    format!("cannot listen for {}", e.summary())
}

/// One warning per kind of rejection (the AppCast counts them; the details of the last one
/// are in the report).
fn rejected_warning(r: &Rejected) -> &'static str {
    match r {
        Rejected::NotAllowed(_) => "datagrams from senders not in the allow list: dropped",
        Rejected::Malformed { .. } => "datagrams that are not one MOOS message: dropped",
        Rejected::NotNotify(_) => "datagrams that are not notifications: dropped",
        Rejected::OwnKey(_) => "shares of keys this app sends itself: not posted",
    }
}

impl MoosApp for PShareLite {
    fn info() -> AppInfo {
        AppInfo {
            name: APP_NAME,
            about: "Shares MOOS variables between communities over UDP, as pShare (datagram-compatible)",
            version: env!("CARGO_PKG_VERSION"),
            example: EXAMPLE,
            interface: INTERFACE,
            keys: KEYS,
            default_app_tick: 20.0,
        }
    }

    fn check_config(block: &Block, _mission: &Mission) -> Result<(), MissionError> {
        ShareConfig::from_block(block, &command_line()).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        _mission: &Mission,
    ) -> Result<Self, MissionError> {
        let cfg = ShareConfig::from_block(block, &command_line())?;
        let opts = socket_options(&cfg);
        let share = Share::new(cfg, command_name(ctx.run_name()), ctx.moos_time());
        let outputs = share.router().output_endpoints().len();
        ctx.event(format!(
            "{} routes to {outputs} addresses, {} inputs; run-time commands on {}",
            share.router().routes().count() + share.router().wildcard_routes().len(),
            share.router().inputs().count(),
            share.command_var()
        ));
        let mut me = PShareLite {
            share,
            sockets: Sockets::start(opts, ctx.wake_handle()),
            inputs: BTreeMap::new(),
            reported_in_drops: 0,
            last_rejected: None,
        };
        me.open_inputs(ctx);
        Ok(me)
    }

    fn iterate_on_mail(&self) -> bool {
        // a share goes out when it comes, not at the next AppTick
        true
    }

    fn default_max_app_tick(&self) -> f64 {
        // each iterate takes everything waiting: 200 Hz bounds the delay at 5 ms
        200.0
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        self.register(ctx);
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        let now = ctx.moos_time();
        for m in mail {
            match self.share.on_mail(m, now) {
                None | Some(CommandOutcome::Unchanged) => {}
                Some(CommandOutcome::Changed) => {
                    ctx.event(format!("{}: {}", self.share.command_var(), m.sval_str()));
                    self.register(ctx);
                    self.open_inputs(ctx);
                }
                Some(CommandOutcome::Stale) => ctx.event(format!(
                    "{} older than the app: ignored",
                    self.share.command_var()
                )),
                Some(CommandOutcome::Refused(e)) => {
                    ctx.run_warning(format!("{} refused: {e}", self.share.command_var()));
                }
            }
        }
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        self.input_states(ctx);
        self.receive(ctx);
        self.send(ctx);
        if let Some((out, inp)) = self.share.summaries(ctx.moos_time()) {
            ctx.notify("PSHARE_OUTPUT_SUMMARY", out);
            ctx.notify("PSHARE_INPUT_SUMMARY", inp);
        }
    }

    fn build_report(&self, ctx: &AppContext) -> Vec<String> {
        let mut v = self.share.report();
        for (e, state) in &self.inputs {
            v.push(match state {
                Ok(at) => format!("  {} on {at}", e.summary()),
                Err(why) => format!("  {} not listening: {why}", e.summary()),
            });
        }
        v.push(format!(
            "  {} dropped for a full receive queue, {} dropped while disconnected from the MOOSDB",
            self.reported_in_drops,
            ctx.keep_source_dropped()
        ));
        if let Some(r) = &self.last_rejected {
            v.push(format!("  last dropped: {r}"));
        }
        v
    }

    fn on_shutdown(&mut self, ctx: &mut AppContext) {
        // what the last mail queued still goes
        self.send(ctx);
    }
}
