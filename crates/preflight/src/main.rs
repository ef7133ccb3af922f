//! `iver2-preflight mission.moos`: everything the vehicle's mission depends on, checked before
//! it goes in the water (docs/vehicle-computer.md, "Preflight").

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use moos_lite::launch::Antler;
use moos_lite::mission::Mission;
use preflight::plan::{Envelope, Plan};
use preflight::{Check, probe, render};

#[derive(Parser, Debug)]
#[command(
    name = "iver2-preflight",
    version,
    about = "Check the vehicle, its front seat and its mission before it goes in the water",
    long_about = "Checks, without starting the mission or commanding the vehicle:\n\
  apps        every process of the ANTLER block found, every app's block accepted (moos-launch --check)\n\
  port        the MOOSDB's ServerPort free\n\
  serial      iIver2's device there and open at its baud\n\
  front seat  an $OSI in answer to $OSD within --listen seconds (silence and noise told apart)\n\
  gps         a valid $GPRMC fix\n\
  compass     a compass line (or $OSI's heading)\n\
  mode        a front-seat mode that follows the backseat's $OMS (N, A or W)\n\
  clock       the system clock within --clock-tolerance of the GPS time\n\
  disk        free space on pLogMCAP's log_dir for the planned time at the rate its earlier logs were written\n\
  region      every way-point and the return point inside pSafetyEnvelope's region\n\
  depth       every leg's depth within its max_depth\n\
  duration    the planned duration within its max_time\n\n\
One line per check, green or red with the cause and the fix. Exit code 0 when every check \
passes, 1 when one fails, 2 when the mission file cannot be read."
)]
struct Args {
    /// The vehicle's mission (e.g. /etc/iver2-dcf/vehicle.moos).
    mission: PathBuf,
    /// Where the executables are (else beside iver2-preflight, then PATH).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Wall seconds to wait for the front seat's answers.
    #[arg(long, value_name = "SECONDS", default_value_t = 3.0)]
    listen: f64,
    /// Seconds the system clock may be off the GPS time.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0)]
    clock_tolerance: f64,
    /// The mission's planned time for the disk check, in seconds of MOOS time (default: the
    /// envelope's max_time, else the planned duration).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Colours: auto (when the output is a terminal), always or never.
    #[arg(long, default_value = "auto", value_parser = ["auto", "always", "never"])]
    color: String,
}

/// Bytes a second of MOOS time pLogMCAP writes for the vehicle's mission (measured on the HIL
/// bench with config/iver2, the raw serial traffic included: 10.9 kB/s, rounded up), for a
/// log folder with no earlier log to measure.
const ASSUMED_RATE: f64 = 12_000.0;

fn find_exe(name: &str, bin_dir: Option<&Path>) -> Option<PathBuf> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    dirs.extend(bin_dir.map(Path::to_path_buf));
    dirs.extend(
        std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf)),
    );
    if let Some(p) = std::env::var_os("PATH") {
        dirs.extend(std::env::split_paths(&p));
    }
    dirs.into_iter().map(|d| d.join(name)).find(|p| p.is_file())
}

/// `moos-launch --check`: every executable and every block.
fn check_apps(mission: &Path, bin_dir: Option<&Path>) -> Check {
    let Some(launch) = find_exe("moos-launch", bin_dir) else {
        return Check::fail(
            "apps",
            "no moos-launch in --bin-dir, beside iver2-preflight or on PATH",
            "install the package (apt install ./iver2-dcf_*.deb) or pass --bin-dir",
        );
    };
    let mut cmd = std::process::Command::new(launch);
    cmd.arg("--check").arg(mission);
    if let Some(d) = bin_dir {
        cmd.arg("--bin-dir").arg(d);
    }
    match cmd.output() {
        Ok(out) => {
            let text = String::from_utf8_lossy(&out.stderr).into_owned();
            let lines: Vec<&str> = text
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect();
            if out.status.success() {
                let summary = lines
                    .iter()
                    .find(|l| l.contains("every executable found"))
                    .map(|l| l.rsplit(": ").next().unwrap_or(l).to_string())
                    .unwrap_or_else(|| "checked".into());
                Check::pass("apps", summary)
            } else {
                let why = lines
                    .iter()
                    .rfind(|l| !l.starts_with("moos-launch: error"))
                    .or(lines.last())
                    .copied()
                    .unwrap_or("moos-launch --check failed");
                Check::fail(
                    "apps",
                    why.to_string(),
                    "correct the line it names (each app's -e prints an example block)",
                )
            }
        }
        Err(e) => Check::fail("apps", format!("cannot run moos-launch: {e}"), "reinstall"),
    }
}

fn check_port(mission: &Mission) -> Check {
    let Ok(port) = mission.server_port() else {
        return Check::fail("port", "no ServerPort", "set ServerPort in the mission");
    };
    let host = match mission.server_host() {
        "localhost" | "" => "127.0.0.1",
        h => h,
    };
    match std::net::TcpListener::bind((host, port)) {
        Ok(_) => Check::pass("port", format!("ServerPort {port} on {host} is free")),
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => Check::fail(
            "port",
            format!("ServerPort {port} on {host} is in use"),
            format!(
                "another MOOSDB or mission runs (systemctl stop iver2-dcf; ss -ltnp 'sport = :{port}')"
            ),
        ),
        Err(e) => Check::fail(
            "port",
            format!("cannot bind {host}:{port}: {e}"),
            "check ServerHost",
        ),
    }
}

/// The block of the ANTLER line whose executable is `app` (its run name may be an alias).
fn block_of<'m>(
    mission: &'m Mission,
    antler: &Antler,
    app: &str,
) -> Option<&'m moos_lite::mission::Block> {
    let run = antler
        .runs
        .iter()
        .find(|r| r.app.rsplit('/').next() == Some(app))?;
    mission.block(run.run_name())
}

/// Bytes per second of MOOS time of the newest logs in the folder (at most 3, each at most
/// 64 MB): the message rates are MOOS time's, so a log written at MOOSTimeWarp 10 counts its
/// wall time ten times.
fn measured_rate(dir: &Path) -> Option<(f64, usize)> {
    let mut logs: Vec<(std::time::SystemTime, PathBuf, u64)> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| {
            let e = e.ok()?;
            let m = e.metadata().ok()?;
            let p = e.path();
            if !(p.extension().is_some_and(|x| x == "mcap") && m.len() <= 64 << 20) {
                return None;
            }
            Some((m.modified().ok()?, p, m.len()))
        })
        .collect();
    logs.sort();
    let (mut bytes, mut secs, mut n) = (0u64, 0.0f64, 0usize);
    for (_, p, len) in logs.iter().rev().take(3) {
        let Ok(f) = moos_mcap::reader::LogFile::open(p) else {
            continue;
        };
        let (lo, hi) = f.messages.iter().fold((u64::MAX, 0u64), |(a, b), m| {
            (a.min(m.log_time), b.max(m.log_time))
        });
        let warp = f
            .moos_metadata()
            .and_then(|m| m.get("time_warp"))
            .and_then(|w| w.parse::<f64>().ok())
            .filter(|w| *w > 0.0)
            .unwrap_or(1.0);
        if hi > lo {
            bytes += len;
            secs += (hi - lo) as f64 / 1e9 * warp;
            n += 1;
        }
    }
    (secs > 1.0).then(|| (bytes as f64 / secs, n))
}

fn check_disk(mission: &Mission, antler: &Antler, planned_moos_s: f64) -> Check {
    let Some(block) = block_of(mission, antler, "pLogMCAP") else {
        return Check::pass("disk", "no pLogMCAP in the launch list: nothing logged");
    };
    let cfg = match moos_mcap::logger::LoggerConfig::from_block(block, mission) {
        Ok(c) => c,
        Err(e) => return Check::fail("disk", e.to_string(), "correct pLogMCAP's block"),
    };
    let (rate, how) = match measured_rate(&cfg.dir) {
        Some((r, n)) => (
            r,
            format!(
                "{:.1} kB/s of MOOS time measured on its {n} newest logs",
                r / 1e3
            ),
        ),
        None => (
            ASSUMED_RATE,
            format!(
                "{:.0} kB/s of MOOS time assumed: no earlier log to measure",
                ASSUMED_RATE / 1e3
            ),
        ),
    };
    let need = rate * planned_moos_s;
    // the folder may not be made yet: its nearest existing parent
    let mut at = cfg.dir.clone();
    while !at.exists() {
        if !at.pop() {
            break;
        }
    }
    let free = match moos_mcap::disk::free_bytes(if at.as_os_str().is_empty() {
        Path::new(".")
    } else {
        &at
    }) {
        Ok(f) => f,
        Err(e) => {
            return Check::fail(
                "disk",
                format!("cannot read the free space of {}: {e}", cfg.dir.display()),
                "check log_dir",
            );
        }
    };
    let usable = free.saturating_sub(cfg.min_free_space);
    let detail = format!(
        "{:.1} MB needed for {planned_moos_s:.0} s ({how}), {:.1} MB free on {} (floor {:.0} MB)",
        need / 1e6,
        free as f64 / 1e6,
        cfg.dir.display(),
        cfg.min_free_space as f64 / 1e6
    );
    if (usable as f64) >= need {
        Check::pass("disk", detail)
    } else {
        Check::fail(
            "disk",
            detail,
            "free space in log_dir (old logs: moos-mcap info, then delete), or lower LOG_MIN_FREE_MB",
        )
    }
}

/// The plan and the envelope, from pGuideDCF's and pSafetyEnvelope's blocks.
fn plan_and_envelope(
    mission: &Mission,
    antler: &Antler,
) -> Result<Option<(Plan, Envelope)>, Check> {
    let Some(guide) = block_of(mission, antler, "pGuideDCF") else {
        return Ok(None);
    };
    let g = p_guide_dcf::config::GuideConfig::from_block(guide, 10.0)
        .map_err(|e| Check::fail("region", e.to_string(), "correct pGuideDCF's block"))?;
    let home = match g.survey.return_point {
        Some(p_guide_dcf::config::ReturnPoint::At(p)) => Some(p),
        Some(_) => g.waypoints.points.first().copied(),
        None => None,
    };
    let plan = Plan {
        points: g.waypoints.points.clone(),
        goals: g.waypoints.goals.clone(),
        home,
        speed: g.params.limits.v_max,
        surface_period: g.survey.surface_period,
        max_time_at_surface: g.survey.max_time_at_surface,
        ascent_speed: g.ascent_speed.max(0.1),
    };
    let env = match block_of(mission, antler, "pSafetyEnvelope") {
        Some(b) => {
            let e =
                p_safety_envelope::config::EnvelopeConfig::from_block(b, mission).map_err(|e| {
                    Check::fail("region", e.to_string(), "correct pSafetyEnvelope's block")
                })?;
            Envelope {
                region: e.limits.region.clone(),
                max_depth: e.limits.max_depth,
                max_time: e.limits.max_time,
            }
        }
        None => Envelope {
            region: None,
            max_depth: 0.0,
            max_time: 0.0,
        },
    };
    Ok(Some((plan, env)))
}

async fn run(args: &Args) -> Result<Vec<Check>> {
    let mission = Mission::load(&args.mission)
        .with_context(|| format!("cannot read {}", args.mission.display()))?;
    let antler = Antler::from_mission(&mission)?;
    let mut checks = vec![
        check_apps(&args.mission, args.bin_dir.as_deref()),
        check_port(&mission),
    ];

    // the front seat
    let listen = Duration::from_secs_f64(args.listen.max(0.1));
    match block_of(&mission, &antler, "iIver2") {
        None => checks.push(Check::pass(
            "serial",
            "no iIver2 in the launch list: no front seat to check",
        )),
        Some(block) => match i_iver2::config::IverConfig::from_block(block, &mission) {
            Err(e) => checks.push(Check::fail(
                "serial",
                e.to_string(),
                "correct iIver2's block",
            )),
            Ok(cfg) => {
                let missing = matches!(&cfg.port, i_iver2::config::Port::Serial(p) if !p.exists());
                if missing {
                    checks.push(Check::fail(
                        "serial",
                        format!("no {}", cfg.port),
                        "plug the front seat's cable (ls -l /dev/serial/by-id) or correct iIver2's port",
                    ));
                } else {
                    match probe::open(&cfg.port, cfg.baud).await {
                        Err(e) => checks.push(Check::fail(
                            "serial",
                            format!("cannot open {} at {} baud: {e}", cfg.port, cfg.baud),
                            "is another program holding it (iIver2 running: systemctl stop iver2-dcf)? are you in the dialout group?",
                        )),
                        Ok(mut line) => {
                            checks.push(Check::pass(
                                "serial",
                                format!("{} opens at {} baud, 8N1", cfg.port, cfg.baud),
                            ));
                            let heard = probe::listen(&mut line, &cfg.request, listen).await;
                            drop(line);
                            // silent or noise: does it answer at another speed?
                            let answers_at = if heard.sentences == 0 {
                                probe::answering_baud(&cfg.port, cfg.baud, &cfg.request).await
                            } else {
                                None
                            };
                            checks.extend(probe::checks(
                                &heard,
                                cfg.baud,
                                answers_at,
                                listen,
                                args.clock_tolerance,
                            ));
                        }
                    }
                }
            }
        },
    }

    // the mission against the envelope, and the disk for its time
    let mut planned = args.duration;
    match plan_and_envelope(&mission, &antler) {
        Ok(Some((plan, env))) => {
            if planned.is_none() {
                planned = Some(if env.max_time > 0.0 {
                    env.max_time
                } else {
                    plan.duration().seconds
                });
            }
            let plan_checks = preflight::plan::check(&plan, &env);
            checks.push(check_disk(&mission, &antler, planned.unwrap_or(3600.0)));
            checks.extend(plan_checks);
        }
        Ok(None) => {
            checks.push(check_disk(&mission, &antler, planned.unwrap_or(3600.0)));
            checks.push(Check::pass(
                "region",
                "no pGuideDCF in the launch list: no plan to check",
            ));
        }
        Err(c) => {
            checks.push(check_disk(&mission, &antler, planned.unwrap_or(3600.0)));
            checks.push(c);
        }
    }
    Ok(checks)
}

#[tokio::main(flavor = "current_thread")]
async fn main() -> ExitCode {
    let args = Args::parse();
    let color = match args.color.as_str() {
        "always" => true,
        "never" => false,
        _ => std::io::stdout().is_terminal(),
    };
    match run(&args).await {
        Ok(checks) => {
            print!("{}", render(&checks, color));
            if checks.iter().all(|c| c.ok) {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!(
                "iver2-preflight: {}",
                moos_lite::app::error_text(e.as_ref())
            );
            ExitCode::from(2)
        }
    }
}
