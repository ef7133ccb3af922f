//! `moos-launch mission.moos`: starts a mission's processes as pAntler does, from its ANTLER
//! block (`App mission.moos RunName [ExtraProcessParams...]`), with each child's output prefixed
//! by its run name. Ctrl-C stops them all: the apps first, then the MOOSDB.
//!
//! `--until VAR=VALUE` and `--timeout SECONDS` (MOOS time) end the mission when a condition
//! holds on the bus, as pMissionEval and uMayFinish do; the exit code says whether it passed.
//!
//! Several mission files start several communities at once, as MOOS-IvP's launch.sh does: each
//! file's processes as for one file, output prefixed `[community:RunName]`, `--until` held on
//! every community's bus, and a clean end that stops every community's apps before any DB.

use std::path::{Path, PathBuf};
use std::process::{ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::launch::{Antler, RESTART_STABLE, Restart, RunSpec};
use moos_lite::mission::Mission;
use moos_lite::wire::Value;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

#[derive(Parser, Debug)]
#[command(
    name = "moos-launch",
    version,
    about = "Start a MOOS mission from its ANTLER block (pAntler's job)",
    long_about = "Starts the processes listed by the `Run = App @ ... ~ Alias` lines of the mission's \
ANTLER block, each as `App mission.moos [Alias]`, with its output prefixed by its run name. \
`Run = MOOSDB` starts moosdb-lite (unless --external-db). Executables are looked up in --bin-dir, \
then beside moos-launch itself, then on PATH. Ctrl-C stops every child.\n\n\
Exit codes: 0 mission passed (--until held), ended by Ctrl-C without a condition, or --check passed; \
1 the condition did not hold before --timeout, or a child could not start; 2 bad mission file or \
arguments, or an app refused its configuration.\n\n\
Before anything starts, every app whose --help offers --check is asked to check its block \
(`App --check mission.moos [Alias]`); a refusal stops the launch with nothing started. An app that \
was not asked and exits with 2 within 10 s of its start stops the whole mission the same way.\n\n\
Every child's exit is reported. A MOOSDB that dies is started again (--db-restarts times at most): \
the apps reconnect and re-register by themselves. An app is started again only when its line \
asks for it: `Run = pLogMCAP @ NewConsole = false, Restart = true, RestartDelay = 1, RestartLimit = 10` \
starts it again when it dies of a signal or exits with a code other than 0, after RestartDelay \
seconds (default 1), doubled after each run shorter than 30 s up to 60 s, at most RestartLimit \
times (default 10). The others stay up meanwhile.\n\n\
Several mission files (`moos-launch a.moos b.moos ...`) start one community per file, as \
MOOS-IvP's launch.sh does: each file's ANTLER block and MOOSDB on its own ServerPort, every \
file checked before anything starts, output prefixed `[community:RunName]` (the file's \
Community, else its name), --until watched on every community's bus (one watcher client each) \
and passed only once it has held on all of them, --timeout ending all (MOOS time at the \
smallest MOOSTimeWarp), and a clean end that stops every community's apps first, then every \
MOOSDB."
)]
struct Args {
    /// The mission file, or several: one community each.
    #[arg(required = true, num_args = 1.., value_name = "MISSION")]
    missions: Vec<PathBuf>,
    /// End the mission with success once VAR equals VALUE on the bus (number or text); with
    /// several mission files, once it has held on every community's bus.
    #[arg(long, value_name = "VAR=VALUE")]
    until: Option<String>,
    /// Give up after this many seconds of MOOS time (wall time is this divided by MOOSTimeWarp).
    #[arg(long, value_name = "SECONDS")]
    timeout: Option<f64>,
    /// Do not start a DB for `Run = MOOSDB`: use the one already listening at ServerHost:ServerPort.
    #[arg(long)]
    external_db: bool,
    /// Where to find the apps' executables first.
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Print this variable whenever it changes (repeatable), e.g. --watch DCF_STATUS.
    #[arg(long, value_name = "VAR")]
    watch: Vec<String>,
    /// Restart the MOOSDB this many times at most when it dies during the mission (0: never).
    #[arg(long, value_name = "N", default_value_t = 3)]
    db_restarts: u32,
    /// Wall seconds between --until holding and the first stop signal, so that every app
    /// (a logger above all) takes the mail that ended the mission.
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    drain: f64,
    /// Wall seconds each process has to exit after SIGTERM before it is killed.
    #[arg(long, value_name = "SECONDS", default_value_t = 5.0)]
    stop_grace: f64,
    /// Check the mission and start nothing: every file read, every executable found, every
    /// app that offers --check asked to check its block. Exit 0 when all pass, 2 when one
    /// refuses (its file, line and hint printed).
    #[arg(long)]
    check: bool,
}

/// An app that exits with code 2 this soon after its start refused its configuration: the
/// launcher then stops the whole mission and exits with 2 too.
const CONFIG_REFUSAL_WINDOW: Duration = Duration::from_secs(10);

struct Running {
    name: String,
    /// Index of its community (mission file).
    comm: usize,
    child: Child,
    started: Instant,
    /// Index in the launch plan, to start it again.
    plan: usize,
    /// Whether it has exited (and been reported).
    exited: bool,
    /// The tasks that copy its stdout and stderr, line by line, to the launcher's.
    output: Vec<tokio::task::JoinHandle<()>>,
    /// Restarts so far (`Restart = true`), and deaths in a row after runs shorter than
    /// RESTART_STABLE (the back-off's exponent).
    restarts: u32,
    quick: u32,
    /// When it is to be started again, once it has died.
    restart_at: Option<Instant>,
}

/// How long the launcher waits, once a process has exited, for the last lines it wrote (a
/// process it started and left running could hold the pipes open for ever).
const OUTPUT_DRAIN: Duration = Duration::from_secs(2);

fn find_exe(app: &str, bin_dir: Option<&Path>) -> Option<PathBuf> {
    if app.contains('/') {
        let p = PathBuf::from(app);
        return p.is_file().then_some(p);
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(d) = bin_dir {
        dirs.push(d.to_path_buf());
    }
    if let Some(d) = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
    {
        dirs.push(d);
    }
    if let Some(path) = std::env::var_os("PATH") {
        dirs.extend(std::env::split_paths(&path));
    }
    dirs.into_iter().map(|d| d.join(app)).find(|p| p.is_file())
}

fn spawn(spec_name: &str, exe: &Path, args: &[String]) -> Result<Running> {
    let mut cmd = Command::new(exe);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .kill_on_drop(true);
    // Own process group: Ctrl-C reaches the launcher alone, which then stops the children in order.
    cmd.process_group(0);
    let mut child = cmd
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))?;
    let mut output = Vec::with_capacity(2);
    for (pipe, is_err) in [
        (
            child
                .stdout
                .take()
                .map(|p| Box::new(p) as Box<dyn tokio::io::AsyncRead + Unpin + Send>),
            false,
        ),
        (
            child
                .stderr
                .take()
                .map(|p| Box::new(p) as Box<dyn tokio::io::AsyncRead + Unpin + Send>),
            true,
        ),
    ] {
        let Some(pipe) = pipe else { continue };
        let prefix = format!("[{spec_name}]");
        output.push(tokio::spawn(async move {
            let mut lines = BufReader::new(pipe).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                if is_err {
                    eprintln!("{prefix} {line}")
                } else {
                    println!("{prefix} {line}")
                }
            }
        }));
    }
    Ok(Running {
        name: spec_name.to_string(),
        comm: 0,
        child,
        started: Instant::now(),
        plan: 0,
        exited: false,
        output,
        restarts: 0,
        quick: 0,
        restart_at: None,
    })
}

async fn wait_for_port(host: &str, port: u16, limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if tokio::net::TcpStream::connect((host, port)).await.is_ok() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    false
}

/// A bad command line (exit code 2, as clap's own errors).
#[derive(Debug)]
struct Usage(&'static str);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0)
    }
}

impl std::error::Error for Usage {}

/// An app refused its configuration when asked with `--check`.
#[derive(Debug)]
struct Refused(String);

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} refused its configuration: nothing started", self.0)
    }
}

impl std::error::Error for Refused {}

/// Asks an app to check its block (`App --check mission [Alias]`) when its `--help` offers
/// `--check` (the apps of this workspace do). A foreign MOOS app is never asked: a CMOOSApp
/// given an unknown flag just runs. A refusal (exit code 2) stops the launch before anything
/// starts; the app's own lines (file, line, hint) are printed under its run name.
async fn preflight(name: &str, exe: &Path, args: &[String]) -> Result<bool> {
    let run = |extra: &[&str]| {
        let mut c = Command::new(exe);
        c.args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true);
        c
    };
    let help = tokio::time::timeout(Duration::from_secs(5), run(&["--help"]).output()).await;
    let Ok(Ok(help)) = help else {
        return Ok(false);
    };
    if !String::from_utf8_lossy(&help.stdout).contains("--check") {
        return Ok(false);
    }
    let mut cmd = run(&["--check"]);
    cmd.args(args);
    match tokio::time::timeout(Duration::from_secs(10), cmd.output()).await {
        Ok(Ok(out)) => {
            // Warnings of a good block the app prints itself when it starts.
            if out.status.code() == Some(2) {
                for line in String::from_utf8_lossy(&out.stderr).lines() {
                    eprintln!("[{name}] {line}");
                }
                return Err(Refused(name.to_string()).into());
            }
            Ok(true)
        }
        _ => {
            eprintln!("moos-launch: {name} --check did not answer within 10 s: not checked");
            Ok(false)
        }
    }
}

/// Stops the children in two rounds: every app (last started first), then the MOOSDB, so no app
/// loses its DB while it runs. Each round sends SIGTERM to all of its processes, then waits for
/// each at most `grace` before killing it.
async fn stop_all(children: &mut [Running], comms: &[Community], grace: Duration) {
    let is_db = |r: &Running| {
        comms[r.comm]
            .plan
            .get(r.plan)
            .is_some_and(|(s, _, _)| s.is_moosdb())
    };
    for db_round in [false, true] {
        let round: Vec<usize> = (0..children.len())
            .rev()
            .filter(|&i| is_db(&children[i]) == db_round)
            .collect();
        for &i in &round {
            if let Some(pid) = children[i].child.id() {
                let _ = kill(Pid::from_raw(pid as i32), Signal::SIGTERM);
            }
        }
        for &i in &round {
            let r = &mut children[i];
            if tokio::time::timeout(grace, r.child.wait()).await.is_err() {
                eprintln!(
                    "moos-launch: {} ignored SIGTERM for {:.1} s: killing it",
                    r.name,
                    grace.as_secs_f64()
                );
                let _ = r.child.kill().await;
            }
            // its last lines (a DB's "shutting down") are still in the pipe: copy them before
            // the launcher says every process stopped
            for task in r.output.drain(..) {
                let _ = tokio::time::timeout(OUTPUT_DRAIN, task).await;
            }
        }
    }
}

fn value_matches(v: &Value, want: &str) -> bool {
    match v {
        Value::Double(d) => want.trim().parse::<f64>().is_ok_and(|w| w == *d),
        Value::String(s) | Value::Binary(s) => String::from_utf8_lossy(s).trim() == want.trim(),
    }
}

fn show(v: &Value) -> String {
    match v {
        Value::Double(d) => format!("{d}"),
        Value::String(s) => String::from_utf8_lossy(s).into_owned(),
        Value::Binary(b) => format!("<{} bytes>", b.len()),
    }
}

#[derive(Debug, PartialEq)]
enum Outcome {
    Passed,
    TimedOut,
    Interrupted,
    /// An app refused its configuration (exit code 2) right after its start.
    ConfigRefused,
    /// `--check`: everything checked, nothing started.
    Checked,
}

/// How a child ended, in words.
fn describe(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => format!("signal {s}"),
        _ => "unknown status".into(),
    }
}

/// One community: a mission file, its bus and its launch plan.
struct Community {
    /// The label of its output lines: empty for a single mission file (lines as `[RunName]`).
    label: String,
    file: PathBuf,
    host: String,
    port: u16,
    warp: f64,
    between_launches: Duration,
    plan: Vec<(RunSpec, PathBuf, Vec<String>)>,
}

impl Community {
    fn prefix(&self, run_name: &str) -> String {
        if self.label.is_empty() {
            run_name.to_string()
        } else {
            format!("{}:{run_name}", self.label)
        }
    }
}

async fn run(args: Args) -> Result<Outcome> {
    let until = match &args.until {
        Some(u) => {
            let (k, v) = u.split_once('=').ok_or(Usage(
                "--until takes VAR=VALUE, e.g. --until DCF_COMPLETE=true",
            ))?;
            Some((k.trim().to_string(), v.trim().to_string()))
        }
        None => None,
    };
    if let Some(t) = args.timeout
        && !(t.is_finite() && t > 0.0)
    {
        return Err(Usage("--timeout must be a positive number of seconds of MOOS time").into());
    }
    for (what, v) in [("--drain", args.drain), ("--stop-grace", args.stop_grace)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Usage(if what == "--drain" {
                "--drain must be a number of seconds, 0 or more"
            } else {
                "--stop-grace must be a number of seconds, 0 or more"
            })
            .into());
        }
    }
    let grace = Duration::from_secs_f64(args.stop_grace);
    let several = args.missions.len() > 1;

    // Read every file and resolve every executable before starting anything: no partial start.
    let mut comms: Vec<Community> = Vec::new();
    for file in &args.missions {
        let mission = Mission::load(file)?;
        let antler = Antler::from_mission(&mission)?;
        let port = mission.server_port()?;
        let host = mission.server_host().to_string();
        let warp = mission.time_warp()?;
        let mission_arg = file.to_string_lossy().into_owned();
        let label = if several {
            let c = mission.community().trim();
            if c.is_empty() {
                file.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            } else {
                c.to_string()
            }
        } else {
            String::new()
        };
        if let Some(other) = comms.iter().find(|c| c.port == port && c.host == host) {
            bail!(
                "{} and {} both use ServerPort {port}: each community needs its own",
                other.file.display(),
                file.display()
            );
        }
        let mut plan: Vec<(RunSpec, PathBuf, Vec<String>)> = Vec::new();
        for spec in &antler.runs {
            if spec.is_moosdb() && args.external_db {
                continue;
            }
            let exe_name = if spec.is_moosdb() {
                "moosdb-lite"
            } else {
                spec.app.as_str()
            };
            let exe = find_exe(exe_name, args.bin_dir.as_deref()).with_context(|| {
                format!(
                    "{}:{}: no executable `{exe_name}` in --bin-dir, beside moos-launch or on PATH (build it with `cargo build --release --workspace`)",
                    file.display(),
                    spec.line
                )
            })?;
            plan.push((spec.clone(), exe, spec.launch_args(&mission_arg)));
        }
        comms.push(Community {
            label,
            file: file.clone(),
            host,
            port,
            warp,
            between_launches: antler.between_launches,
            plan,
        });
    }

    // Every app that can check its block does so before anything starts.
    for c in &comms {
        let mut unchecked = Vec::new();
        for (spec, exe, a) in c.plan.iter().filter(|(spec, _, _)| !spec.is_moosdb()) {
            let name = c.prefix(spec.run_name());
            if !preflight(&name, exe, a).await? {
                unchecked.push(name);
            }
        }
        if args.check {
            eprintln!(
                "moos-launch: {}: {} processes, every executable found, {} blocks checked{}",
                c.file.display(),
                c.plan.len(),
                c.plan.iter().filter(|(s, _, _)| !s.is_moosdb()).count() - unchecked.len(),
                if unchecked.is_empty() {
                    String::new()
                } else {
                    format!(" ({} offer no --check)", unchecked.join(", "))
                }
            );
        }
    }
    if args.check {
        eprintln!("moos-launch: check passed: nothing started");
        return Ok(Outcome::Checked);
    }

    let mut children: Vec<Running> = Vec::new();
    let started = Instant::now();
    for (ci, c) in comms.iter().enumerate() {
        let first = children.len();
        for (i, (spec, exe, a)) in c.plan.iter().enumerate() {
            if i > 0 {
                tokio::time::sleep(c.between_launches).await;
            }
            let name = c.prefix(spec.run_name());
            match spawn(&name, exe, a) {
                Ok(mut r) => {
                    eprintln!(
                        "moos-launch: started {name} (pid {})",
                        r.child.id().unwrap_or(0)
                    );
                    r.plan = i;
                    r.comm = ci;
                    children.push(r)
                }
                Err(e) => {
                    stop_all(&mut children, &comms, grace).await;
                    return Err(e);
                }
            }
            if spec.is_moosdb() && !wait_for_port(&c.host, c.port, Duration::from_secs(10)).await {
                stop_all(&mut children, &comms, grace).await;
                bail!(
                    "the MOOSDB did not listen on {}:{} within 10 s",
                    c.host,
                    c.port
                );
            }
        }
        eprintln!(
            "moos-launch: started {} processes from {}",
            children.len() - first,
            c.file.display()
        );
    }
    if several {
        eprintln!(
            "moos-launch: started {} communities ({} processes)",
            comms.len(),
            children.len()
        );
    }

    // Watch every bus for --until and --watch: one client per community.
    let (tx, mut rx) = tokio::sync::mpsc::channel::<usize>(comms.len().max(1));
    let mut watch_vars = args.watch.clone();
    if let Some((k, _)) = &until {
        watch_vars.push(k.clone());
    }
    let mut watchers = Vec::new();
    if !watch_vars.is_empty() {
        for (ci, c) in comms.iter().enumerate() {
            let client_name = if several {
                format!("moos-launch_{}_{ci}", std::process::id())
            } else {
                format!("moos-launch_{}", std::process::id())
            };
            let cfg = ClientConfig::new(client_name)
                .server(c.host.clone(), c.port)
                .time_warp(c.warp);
            let until = until.clone();
            let watch = args.watch.clone();
            let watch_vars = watch_vars.clone();
            let tx = tx.clone();
            let label = if several {
                format!("{}: ", c.label)
            } else {
                String::new()
            };
            watchers.push(tokio::spawn(async move {
                let Ok((client, mut events)) = Client::start(cfg) else {
                    return;
                };
                for v in &watch_vars {
                    let _ = client.register(v, 0.0).await;
                }
                let mut last: std::collections::HashMap<String, String> = Default::default();
                while let Some(ev) = events.recv().await {
                    let Event::Mail(m) = ev else { continue };
                    let key = m.key_str().into_owned();
                    let Some(v) = m.value() else { continue };
                    if watch.contains(&key) {
                        let s = show(&v);
                        if last.get(&key) != Some(&s) {
                            eprintln!("moos-launch: {label}{key} = {s}");
                            last.insert(key.clone(), s);
                        }
                    }
                    if let Some((k, want)) = &until
                        && *k == key
                        && value_matches(&v, want)
                    {
                        let _ = tx.send(ci).await;
                        // one file: done, as before; several: go on printing --watch
                        if !several || watch.is_empty() {
                            return;
                        }
                    }
                }
            }));
        }
    }
    drop(tx);
    let n_comms = comms.len();
    let mut held = vec![false; n_comms];
    let all_held = async {
        while let Some(ci) = rx.recv().await {
            if several && !held[ci] {
                eprintln!(
                    "moos-launch: {} held on {}",
                    args.until.as_deref().unwrap_or(""),
                    comms[ci].label
                );
            }
            held[ci] = true;
            if held.iter().all(|h| *h) {
                return;
            }
        }
        std::future::pending::<()>().await
    };

    // MOOS time: the smallest warp gives the longest wall time.
    let warp = comms.iter().map(|c| c.warp).fold(f64::INFINITY, f64::min);
    let deadline = args.timeout.map(|t| Duration::from_secs_f64(t / warp));
    let timeout = async {
        match deadline {
            Some(d) => tokio::time::sleep(d).await,
            None => std::future::pending().await,
        }
    };
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
    let supervisor = supervise(&mut children, &comms, args.db_restarts);
    let outcome = tokio::select! {
        _ = tokio::signal::ctrl_c() => Outcome::Interrupted,
        _ = term.recv() => Outcome::Interrupted,
        () = all_held => Outcome::Passed,
        _ = timeout => Outcome::TimedOut,
        o = supervisor => o,
    };
    for w in watchers {
        w.abort();
    }
    let wall = started.elapsed().as_secs_f64();
    match (&outcome, &until) {
        (Outcome::Passed, Some((k, v))) => eprintln!(
            "moos-launch: PASSED: {k}={v}{} after {wall:.1} s wall ({:.0} s MOOS time at warp {warp})",
            if several {
                format!(" on all {n_comms} communities")
            } else {
                String::new()
            },
            wall * warp
        ),
        (Outcome::TimedOut, _) => {
            let missing: Vec<&str> = comms
                .iter()
                .zip(&held)
                .filter(|(_, h)| !**h)
                .map(|(c, _)| c.label.as_str())
                .collect();
            eprintln!(
                "moos-launch: FAILED: {} not reached within {} s of MOOS time{}",
                args.until.as_deref().unwrap_or("the mission"),
                args.timeout.unwrap_or_default(),
                if several && until.is_some() {
                    format!(" on {}", missing.join(", "))
                } else {
                    String::new()
                }
            )
        }
        (Outcome::ConfigRefused, _) => {
            eprintln!("moos-launch: stopping the mission: an app refused its configuration")
        }
        _ => eprintln!("moos-launch: stopping"),
    }
    if outcome == Outcome::Passed && args.drain > 0.0 {
        // the apps are still running: let each take the mail that made --until hold
        tokio::time::sleep(Duration::from_secs_f64(args.drain)).await;
    }
    stop_all(&mut children, &comms, grace).await;
    eprintln!("moos-launch: every process stopped (the apps first, then the MOOSDB)");
    Ok(outcome)
}

/// Watches the children: reports every exit, restarts the MOOSDB (at most `db_restarts`
/// times) and every app whose line has `Restart = true` (after its back-off, at most its
/// RestartLimit times), and ends the mission when an app refuses its configuration. Returns
/// only for that.
async fn supervise(children: &mut [Running], comms: &[Community], db_restarts: u32) -> Outcome {
    // per community
    let mut restart_counts = vec![0u32; comms.len()];
    let mut poll = tokio::time::interval(Duration::from_millis(50));
    loop {
        poll.tick().await;
        restart_due(children, comms);
        for r in children.iter_mut().filter(|r| !r.exited) {
            let Ok(Some(status)) = r.child.try_wait() else {
                continue;
            };
            r.exited = true;
            let c = &comms[r.comm];
            let (spec, exe, a) = &c.plan[r.plan];
            let restarts = &mut restart_counts[r.comm];
            eprintln!(
                "moos-launch: {} exited ({}) after {:.1} s",
                r.name,
                describe(status),
                r.started.elapsed().as_secs_f64()
            );
            if status.code() == Some(2) && r.started.elapsed() < CONFIG_REFUSAL_WINDOW {
                return Outcome::ConfigRefused;
            }
            if !spec.is_moosdb() {
                schedule_restart(r, spec.restart, status.code());
                continue;
            }
            if *restarts >= db_restarts {
                eprintln!(
                    "moos-launch: the MOOSDB is not restarted again ({db_restarts} restarts allowed, --db-restarts)"
                );
                continue;
            }
            *restarts += 1;
            let restarts = *restarts;
            let t0 = Instant::now();
            match spawn(&r.name, exe, a) {
                Ok(mut new) => {
                    new.plan = r.plan;
                    new.comm = r.comm;
                    let listening = wait_for_port(&c.host, c.port, Duration::from_secs(10)).await;
                    eprintln!(
                        "moos-launch: restarted {} (pid {}, restart {restarts} of {db_restarts}){}",
                        new.name,
                        new.child.id().unwrap_or(0),
                        if listening {
                            format!(
                                ", listening after {:.0} ms",
                                t0.elapsed().as_secs_f64() * 1000.0
                            )
                        } else {
                            ", not listening after 10 s".to_string()
                        }
                    );
                    *r = new;
                }
                Err(e) => eprintln!(
                    "moos-launch: cannot restart the MOOSDB: {}",
                    moos_lite::app::error_text(e.as_ref())
                ),
            }
        }
    }
}

/// After an app's exit: when its line asks for a restart and the exit was a failure, sets the
/// time of its restart (its back-off) and says so; else says why it stays down.
fn schedule_restart(r: &mut Running, policy: Option<Restart>, code: Option<i32>) {
    let Some(policy) = policy else { return };
    if !Restart::wanted(code) {
        eprintln!("moos-launch: {} exited cleanly: not restarted", r.name);
        return;
    }
    if r.restarts >= policy.limit {
        eprintln!(
            "moos-launch: {} is not restarted again ({} restarts allowed, RestartLimit)",
            r.name, policy.limit
        );
        return;
    }
    if r.started.elapsed() >= RESTART_STABLE {
        r.quick = 0;
    }
    let wait = policy.backoff(r.quick);
    r.quick += 1;
    r.restart_at = Some(Instant::now() + wait);
    eprintln!(
        "moos-launch: restarting {} in {:.2} s (restart {} of {})",
        r.name,
        wait.as_secs_f64(),
        r.restarts + 1,
        policy.limit
    );
}

/// Starts again every app whose restart time has come, keeping its counts.
fn restart_due(children: &mut [Running], comms: &[Community]) {
    let now = Instant::now();
    for r in children
        .iter_mut()
        .filter(|r| r.exited && r.restart_at.is_some_and(|t| t <= now))
    {
        r.restart_at = None;
        let (_, exe, a) = &comms[r.comm].plan[r.plan];
        match spawn(&r.name, exe, a) {
            Ok(mut new) => {
                new.plan = r.plan;
                new.comm = r.comm;
                new.restarts = r.restarts + 1;
                new.quick = r.quick;
                eprintln!(
                    "moos-launch: restarted {} (pid {}, restart {})",
                    new.name,
                    new.child.id().unwrap_or(0),
                    new.restarts
                );
                *r = new;
            }
            Err(e) => eprintln!(
                "moos-launch: cannot restart {}: {}",
                r.name,
                moos_lite::app::error_text(e.as_ref())
            ),
        }
    }
}

#[tokio::main(flavor = "current_thread")]
async fn main() -> ExitCode {
    let args = Args::parse();
    let has_until = args.until.is_some();
    match run(args).await {
        Ok(Outcome::Passed | Outcome::Checked) => ExitCode::SUCCESS,
        Ok(Outcome::Interrupted) => {
            if has_until {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Ok(Outcome::TimedOut) => ExitCode::from(1),
        Ok(Outcome::ConfigRefused) => ExitCode::from(2),
        Err(e) => {
            eprintln!(
                "moos-launch: error: {}",
                moos_lite::app::error_text(e.as_ref())
            );
            let is_config = e.chain().any(|c| {
                c.downcast_ref::<moos_lite::mission::MissionError>()
                    .is_some()
                    || c.downcast_ref::<Refused>().is_some()
                    || c.downcast_ref::<Usage>().is_some()
            });
            ExitCode::from(if is_config { 2 } else { 1 })
        }
    }
}
