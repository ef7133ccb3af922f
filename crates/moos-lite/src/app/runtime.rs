//! The app loop: command line, mission block, connection, ticks, status and AppCast.

use std::process::ExitCode;
use std::time::Duration;

use crate::app::cli::{AppArgs, command};
use crate::app::context::{AppContext, Outgoing};
use crate::app::held::HeldPosts;
use crate::app::status::{ProcessStats, status_string};
use crate::client::{Client, ClientConfig, Event, NotifyOptions, wall_clock};
use crate::ivp::{AppCast, AppCastRequest};
use crate::mission::{Block, Mission, MissionError};
use crate::wire::Message;

/// Keys every app's block may hold besides its own (CMOOSApp's).
pub const STANDARD_KEYS: &[&str] = &[
    "StrictConfig",
    "AppTick",
    "CommsTick",
    "MaxAppTick",
    "IterateMode",
    "TermReportInterval",
];

/// How often `<RUNNAME>_STATUS` is posted, in MOOS seconds (CMOOSApp).
const STATUS_PERIOD: f64 = 2.0;
/// Mail events taken from the client in one wake of the loop at most.
const MAX_MAIL_PER_WAKE: usize = 4096;
/// Mail held for the next tick at most; past it, new mail is dropped and counted.
const MAX_PENDING_MAIL: usize = 100_000;
/// AppTick bounds: MOOS apps run between these rates.
const MIN_APP_TICK: f64 = 0.01;
const MAX_APP_TICK: f64 = 1000.0;

/// What an app says about itself, for the command line and the AppCast.
#[derive(Debug, Clone)]
pub struct AppInfo {
    /// The executable's name, e.g. `pGuideDCF`.
    pub name: &'static str,
    /// One line for `--help`.
    pub about: &'static str,
    pub version: &'static str,
    /// A documented configuration block, printed by `-e`.
    pub example: &'static str,
    /// Subscriptions and publications with units, printed by `-i`.
    pub interface: &'static str,
    /// The keys of the app's own block (besides [`STANDARD_KEYS`]); others are config warnings.
    pub keys: &'static [&'static str],
    /// AppTick when the block gives none.
    pub default_app_tick: f64,
}

/// A MOOS app. The runtime calls these in order: `on_startup` once, `on_connect` after every
/// (re)connection, then per tick `on_new_mail` (if mail came) and `iterate`, and
/// `on_shutdown` when stopped.
pub trait MoosApp: Sized {
    fn info() -> AppInfo;

    /// Reads the configuration block; a bad value is an error naming file, line and key.
    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError>;

    /// Checks the configuration block without side effects (no file created, no thread
    /// started), for `--check` and the launcher's check before a mission starts. The default
    /// checks nothing beyond what the runtime checks itself (the block, `AppTick`, unknown
    /// keys under `StrictConfig`); apps whose `on_startup` only reads should call it here.
    fn check_config(_block: &Block, _mission: &Mission) -> Result<(), MissionError> {
        Ok(())
    }

    /// Registers for mail. Called at every connection, so subscriptions survive reconnects.
    fn on_connect(&mut self, ctx: &mut AppContext);

    /// The mail that arrived since the previous tick, in arrival order.
    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]);

    /// The same mail, handed over: what the runtime calls. An app that keeps the messages (a
    /// logger) takes them here instead of copying each; the default lends them to
    /// `on_new_mail`.
    fn take_new_mail(&mut self, ctx: &mut AppContext, mail: Vec<Message>) {
        self.on_new_mail(ctx, &mail);
    }

    /// The app's work, `AppTick` times per MOOS second.
    fn iterate(&mut self, ctx: &mut AppContext);

    /// Lines of the AppCast report.
    fn build_report(&self, _ctx: &AppContext) -> Vec<String> {
        Vec::new()
    }

    /// Whether new mail makes the runtime iterate at once (CMOOSApp's `IterateMode = 1`,
    /// comms-driven), besides every AppTick, at most `MaxAppTick` times a second. The block's
    /// `IterateMode` overrides this default. An app whose commands must reach the hardware
    /// without waiting for its tick (a front-seat driver) says yes.
    fn iterate_on_mail(&self) -> bool {
        false
    }

    /// `MaxAppTick` when the block gives none: the most iterates per MOOS second that mail
    /// and wakes may drive (40, as CMOOSApp).
    fn default_max_app_tick(&self) -> f64 {
        40.0
    }

    /// Adjusts the connection's settings before it is made (called once, after `on_startup`):
    /// a logger, say, reads in bigger gulps (`read_pause`) and keeps a bigger inbox.
    fn client_config(&self, cfg: ClientConfig) -> ClientConfig {
        cfg
    }

    /// The connection to the DB was lost (the client is reconnecting).
    fn on_disconnect(&mut self, _ctx: &mut AppContext) {}

    /// Last chance to post or write files before the process exits.
    fn on_shutdown(&mut self, _ctx: &mut AppContext) {}
}

/// Runs the app with the process's command line; returns its exit code (2 for bad
/// configuration or arguments, as MOOS users expect from a refused start).
pub fn run<A: MoosApp>() -> ExitCode {
    match AppArgs::from_command_line(&A::info(), std::env::args_os()) {
        Ok(args) => run_with_args::<A>(args),
        Err(code) => code,
    }
}

impl AppArgs {
    /// Parses an app's command line (the first item is the program name) as [`run`] does:
    /// `-h` and `-v` print and give `Err(0)`, a bad command line is printed and gives
    /// `Err(2)`. An app with options of its own takes them out first, then passes the rest
    /// here and the result to [`run_with_args`].
    pub fn from_command_line<I, T>(info: &AppInfo, args: I) -> Result<AppArgs, ExitCode>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        let m = match command(info.name, info.about, info.version).try_get_matches_from(args) {
            Ok(m) => m,
            Err(e) => {
                let _ = e.print();
                return Err(if e.use_stderr() {
                    ExitCode::from(2)
                } else {
                    ExitCode::SUCCESS
                });
            }
        };
        AppArgs::from_matches(&m).map_err(|e| {
            eprintln!("{}: {e}", info.name);
            ExitCode::from(2)
        })
    }
}

fn init_logging(name: &str) {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let _ = tracing_subscriber::registry()
        .with(crate::app::log_filter(name, "info"))
        .with(
            tracing_subscriber::fmt::layer()
                .with_target(false)
                .with_ansi(crate::app::stderr_colour())
                .with_writer(std::io::stderr),
        )
        .with(crate::app::log_count::CountLayer)
        .try_init();
}

/// Runs the app with parsed arguments.
pub fn run_with_args<A: MoosApp>(args: AppArgs) -> ExitCode {
    let info = A::info();
    if args.example {
        println!("{}", info.example.trim_end());
        return ExitCode::SUCCESS;
    }
    if args.interface {
        println!("{}", info.interface.trim_end());
        return ExitCode::SUCCESS;
    }
    init_logging(info.name);
    let Some(path) = args.mission.clone() else {
        eprintln!(
            "{}: no mission file given (usage: {} mission.moos [--alias=NAME]; -e prints an example block)",
            info.name, info.name
        );
        return ExitCode::from(2);
    };
    if args.check {
        return check::<A>(&info, &args, &path);
    }
    let rt = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{}: cannot start the runtime: {e}", info.name);
            return ExitCode::FAILURE;
        }
    };
    match rt.block_on(run_app::<A>(&info, &args, &path)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(RunError::Config(e)) => {
            eprintln!("{}: {e}", info.name);
            ExitCode::from(2)
        }
        Err(RunError::Other(e)) => {
            eprintln!("{}: {}", info.name, super::error_text(e.as_ref()));
            ExitCode::FAILURE
        }
    }
}

enum RunError {
    Config(MissionError),
    Other(anyhow::Error),
}

impl From<MissionError> for RunError {
    fn from(e: MissionError) -> Self {
        RunError::Config(e)
    }
}

/// The AppTick of a block, checked.
fn app_tick(block: &Block, default: f64) -> Result<f64, MissionError> {
    match block.get("AppTick") {
        None => Ok(default),
        Some(e) => {
            let v = e.as_f64()?;
            if (MIN_APP_TICK..=MAX_APP_TICK).contains(&v) {
                Ok(v)
            } else {
                Err(MissionError::BadValue {
                    at: e.at.clone(),
                    key: e.key.clone(),
                    value: e.value.clone(),
                    expected: format!("a rate between {MIN_APP_TICK} and {MAX_APP_TICK} Hz"),
                    hint: "AppTick = 10 iterates ten times a second".into(),
                })
            }
        }
    }
}

/// Passes the app's posts to the client. While the DB is unreachable, notifies are held
/// instead (the newest per variable, see [`HeldPosts`]), keep-source posts are dropped and
/// counted (see [`AppContext::post_keep_source`]); subscriptions go to the client, which
/// sends them again at every connection.
async fn send(client: &Client, out: Vec<Outgoing>, held: &mut HeldPosts, ctx: &mut AppContext) {
    for o in out {
        if ctx.is_connected() {
            post(client, o, None).await;
        } else if matches!(o, Outgoing::KeepSource(_)) {
            ctx.drop_keep_source();
        } else if let Some(o) = held.hold(ctx.moos_time(), o) {
            post(client, o, None).await;
        }
    }
}

/// Sends what was held while disconnected, each with the time it was posted.
async fn flush_held(client: &Client, held: &mut HeldPosts, ctx: &mut AppContext) {
    let (posts, superseded) = held.take();
    if superseded > 0 {
        ctx.event(format!(
            "{superseded} posts made while disconnected were superseded by newer values and not sent"
        ));
    }
    for (t, o) in posts {
        post(client, o, Some(t)).await;
    }
}

async fn post(client: &Client, o: Outgoing, time: Option<f64>) {
    {
        let r = match o {
            Outgoing::Notify {
                key,
                value,
                src_aux,
            } => {
                let mut opts = match src_aux {
                    Some(a) => NotifyOptions::default().src_aux(a),
                    None => NotifyOptions::default(),
                };
                if let Some(t) = time {
                    opts = opts.time(t);
                }
                client.notify_with(&key, value, opts).await
            }
            Outgoing::Register { var, interval } => client.register(&var, interval).await,
            Outgoing::Unregister { var } => client.unregister(&var).await,
            Outgoing::RegisterWildcard {
                var_pattern,
                app_pattern,
                interval,
            } => {
                client
                    .register_wildcard(&var_pattern, &app_pattern, interval)
                    .await
            }
            Outgoing::KeepSource(m) => client.post_keep_source(m).await,
        };
        if let Err(e) = r {
            tracing::warn!("cannot post: {e}");
        }
    }
}

/// What the runtime reads and checks before an app may start.
struct Prepared {
    mission: Mission,
    run_name: String,
    block: Block,
    warp: f64,
    host: String,
    port: u16,
    tick: f64,
    /// `IterateMode` from the block (0 regular, 1 comms-driven), when given.
    iterate_mode: Option<u8>,
    /// `MaxAppTick`: most iterates per MOOS second driven by mail or wakes (0: no bound;
    /// negative: not given, the app's default).
    max_tick: f64,
    /// Unknown keys as warnings (empty under `StrictConfig`, where they are errors).
    warnings: Vec<String>,
}

fn prepare(
    info: &AppInfo,
    args: &AppArgs,
    path: &std::path::Path,
) -> Result<Prepared, MissionError> {
    let mission = Mission::load(path)?;
    let run_name = args.alias.clone().unwrap_or_else(|| info.name.to_string());
    let block = mission.require_block(&run_name)?.clone();
    let warp = match args.time_warp {
        Some(w) => w,
        None => mission.time_warp()?,
    };
    let host = args
        .moos_host
        .clone()
        .unwrap_or_else(|| mission.server_host().to_string());
    let port = match args.moos_port {
        Some(p) => p,
        None => mission.server_port()?,
    };
    let tick = app_tick(&block, info.default_app_tick)?;
    let iterate_mode = match block.get("IterateMode") {
        None => None,
        Some(e) => match e.as_i64() {
            Ok(0) => Some(0),
            Ok(1) => Some(1),
            _ => {
                return Err(e.bad_value(
                    "0 (iterate every AppTick) or 1 (also iterate when mail arrives)",
                    "IterateMode = 1 makes the app answer mail at once",
                ));
            }
        },
    };
    let max_tick = match block.get("MaxAppTick") {
        None => -1.0,
        Some(e) => {
            let v = e.as_f64()?;
            if v < 0.0 {
                return Err(e.bad_value("a rate in Hz, 0 or more (0: no bound)", "MaxAppTick = 40"));
            }
            v
        }
    };
    let strict = mission.strict_config(&block)?;
    let known: Vec<&str> = info.keys.iter().chain(STANDARD_KEYS).copied().collect();
    let warnings = block.check_keys(&known, info.name, strict)?;
    Ok(Prepared {
        mission,
        run_name,
        block,
        warp,
        host,
        port,
        tick,
        iterate_mode,
        max_tick,
        warnings,
    })
}

/// `--check`: the configuration checked without side effects; exit code 0 or 2.
fn check<A: MoosApp>(info: &AppInfo, args: &AppArgs, path: &std::path::Path) -> ExitCode {
    let r = prepare(info, args, path).and_then(|p| {
        A::check_config(&p.block, &p.mission)?;
        Ok(p)
    });
    match r {
        Ok(p) => {
            for w in &p.warnings {
                eprintln!("{}: config warning: {w}", info.name);
            }
            eprintln!(
                "{}: configuration of {} OK ({} warnings)",
                info.name,
                p.run_name,
                p.warnings.len()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{}: {e}", info.name);
            ExitCode::from(2)
        }
    }
}

async fn run_app<A: MoosApp>(
    info: &AppInfo,
    args: &AppArgs,
    path: &std::path::Path,
) -> Result<(), RunError> {
    // Everything in the block is checked before the app touches the bus: a refused
    // configuration never connects (no partial start).
    let p = prepare(info, args, path)?;
    let (warp, tick, port) = (p.warp, p.tick, p.port);
    let (host, run_name) = (p.host.as_str(), p.run_name.as_str());
    let mut ctx = AppContext::new(info.name, run_name, wall_clock() * warp);
    ctx.set_start(wall_clock() * warp, warp);
    for w in &p.warnings {
        ctx.config_warning(w.clone());
    }
    let mut app = A::on_startup(&mut ctx, &p.block, &p.mission)?;

    let cfg = app.client_config(
        ClientConfig::new(run_name.to_string())
            .server(host.to_string(), port)
            .time_warp(warp),
    );
    let (client, mut mail) = Client::start(cfg).map_err(|e| RunError::Other(e.into()))?;
    ctx.set_start(client.moos_time(), warp);
    tracing::info!(
        "{run_name} started: AppTick {tick} Hz, MOOSTimeWarp {warp}, MOOSDB {host}:{port}"
    );
    let status_key = format!("{}_STATUS", run_name.to_ascii_uppercase());

    let period = Duration::from_secs_f64(1.0 / (tick * warp));
    let mut ticker = super::ticker::AppTicker::new(period);
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .map_err(|e| RunError::Other(e.into()))?;
    // Made once: a fresh ctrl_c() future on every pass of the loop registers a new listener.
    let mut int = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())
        .map_err(|e| RunError::Other(e.into()))?;
    let mut pending: Vec<Message> = Vec::new();
    let mut woken: Vec<Event> = Vec::new();
    let mut last_status = f64::NEG_INFINITY;
    let mut appcast_until = f64::NEG_INFINITY;
    let mut last_appcast = f64::NEG_INFINITY;
    let mut stats = ProcessStats::default();
    stats.cpu_load(wall_clock());
    let mut held = HeldPosts::default();
    let mut pending_dropped: u64 = 0;
    let comms_driven = p
        .iterate_mode
        .map_or_else(|| app.iterate_on_mail(), |m| m == 1);
    let max_tick = if p.max_tick < 0.0 {
        app.default_max_app_tick()
    } else {
        p.max_tick
    };
    let wake = ctx.wake_handle();
    // iterates driven by mail or wakes come at most this often (wall time)
    let min_gap = if max_tick > 0.0 {
        Duration::from_secs_f64(1.0 / (max_tick * warp))
    } else {
        Duration::ZERO
    };
    let mut last_driven = tokio::time::Instant::now()
        .checked_sub(min_gap)
        .unwrap_or_else(tokio::time::Instant::now);
    // a wake or mail inside the gap is served when the gap ends
    let mut driven_due = false;

    loop {
        let gap_end = last_driven + min_gap;
        tokio::select! {
            _ = wake.notified() => {
                driven_due = true;
            }
            _ = tokio::time::sleep_until(gap_end), if driven_due => {}
            _ = int.recv() => break,
            _ = term.recv() => break,
            ev = mail.recv() => {
                let Some(ev) = ev else { break };
                ctx.set_now(client.moos_time());
                // Take what else is waiting in the same wake, in one step (bounded, so ticks
                // stay on time): one pass of select! per message costs more than the message.
                woken.push(ev);
                mail.drain_into(&mut woken, MAX_MAIL_PER_WAKE - 1);
                for ev in woken.drain(..) {
                    match ev {
                        Event::Connected { community, .. } => {
                            ctx.set_connected(true, Some(&community));
                            ctx.retract_run_warning("lost the connection to the MOOSDB");
                            ctx.event(format!("connected to the MOOSDB at {host}:{port} (community {community})"));
                            flush_held(&client, &mut held, &mut ctx).await;
                            ctx.register("APPCAST_REQ", 0.0);
                            app.on_connect(&mut ctx);
                        }
                        Event::Disconnected { reason } => {
                            ctx.set_connected(false, None);
                            ctx.event(format!("disconnected: {reason}"));
                            ctx.run_warning("lost the connection to the MOOSDB");
                            app.on_disconnect(&mut ctx);
                        }
                        Event::Mail(m) => {
                            if m.key.as_ref() == b"APPCAST_REQ" {
                                match AppCastRequest::parse(&m.sval_str())
                                    .filter(|_| !m.is_double() && std::str::from_utf8(&m.sval).is_ok()) {
                                    Some(r) if r.is_for(ctx.community(), run_name) => {
                                        appcast_until = ctx.moos_time() + r.duration;
                                        last_appcast = f64::NEG_INFINITY;
                                    }
                                    Some(_) => {}
                                    None => ctx.run_warning(
                                        "APPCAST_REQ not understood (node=,app=,duration=,key=): ignored",
                                    ),
                                }
                            } else if pending.len() < MAX_PENDING_MAIL {
                                pending.push(m);
                            } else {
                                pending_dropped += 1;
                            }
                        }
                    }
                }
                if comms_driven && !pending.is_empty() {
                    driven_due = true;
                }
                send(&client, ctx.take_outbox(), &mut held, &mut ctx).await;
            }
            _ = ticker.tick() => {
                let now = client.moos_time();
                ctx.set_now(now);
                let dropped = mail.dropped() + pending_dropped;
                if dropped > ctx.mail_dropped {
                    ctx.mail_dropped = dropped;
                    ctx.run_warning("mail arrived faster than the app reads it: the oldest was dropped");
                }
                if !pending.is_empty() {
                    let batch = std::mem::take(&mut pending);
                    app.take_new_mail(&mut ctx, batch);
                }
                app.iterate(&mut ctx);
                ctx.bump_iteration();
                driven_due = false;
                if ctx.is_connected() && now - last_status >= STATUS_PERIOD {
                    last_status = now;
                    ctx.published.insert(status_key.clone());
                    let load = stats.cpu_load(wall_clock());
                    let s = status_string(ctx.uptime(), load, run_name, &ctx.published, &ctx.subscribed);
                    ctx.notify(&status_key, s);
                }
                if now <= appcast_until && now - last_appcast >= 1.0 {
                    last_appcast = now;
                    let cast = AppCast {
                        proc: run_name.to_string(),
                        iter: ctx.iteration(),
                        node: ctx.community().to_string(),
                        messages: app.build_report(&ctx),
                        config_warnings: ctx.config_warnings.clone(),
                        events: ctx.events.iter().cloned().collect(),
                        run_warnings: ctx.run_warnings.clone(),
                    };
                    ctx.notify("APPCAST", cast.spec());
                }
                send(&client, ctx.take_outbox(), &mut held, &mut ctx).await;
            }
        }
        // An iterate asked for by mail (IterateMode 1) or by the app's wake handle, within
        // MaxAppTick.
        if driven_due && tokio::time::Instant::now() >= last_driven + min_gap {
            driven_due = false;
            last_driven = tokio::time::Instant::now();
            ctx.set_now(client.moos_time());
            if !pending.is_empty() {
                let batch = std::mem::take(&mut pending);
                app.take_new_mail(&mut ctx, batch);
            }
            app.iterate(&mut ctx);
            ctx.bump_iteration();
            send(&client, ctx.take_outbox(), &mut held, &mut ctx).await;
        }
    }
    // The mail that came before the stop still reaches the app (a logger must not lose the
    // last messages): what the client has read, and what arrives within the next 20 ms (at
    // most 100 ms in all, for a busy bus).
    let drain_until = tokio::time::Instant::now() + Duration::from_millis(100);
    while let Ok(Some(ev)) = tokio::time::timeout_at(
        drain_until.min(tokio::time::Instant::now() + Duration::from_millis(20)),
        mail.recv(),
    )
    .await
    {
        if let Event::Mail(m) = ev
            && m.key.as_ref() != b"APPCAST_REQ"
            && pending.len() < MAX_PENDING_MAIL
        {
            pending.push(m);
        }
    }
    ctx.set_now(client.moos_time());
    if !pending.is_empty() {
        let batch = std::mem::take(&mut pending);
        app.take_new_mail(&mut ctx, batch);
    }
    app.on_shutdown(&mut ctx);
    send(&client, ctx.take_outbox(), &mut held, &mut ctx).await;
    let _ = tokio::time::timeout(Duration::from_secs(1), client.close()).await;
    tracing::info!("{run_name} stopped");
    Ok(())
}
