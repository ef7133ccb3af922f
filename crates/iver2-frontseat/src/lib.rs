//! `iver2-frontseat`: a simulated Iver 2 front seat (OceanServer's UVC as the public backseat
//! drivers see it, `shared/iver2/FRONTSEAT.md`) at the far end of a line — a pseudo-terminal,
//! a real serial device or TCP — with no MOOS connection, so it runs on a second computer of a
//! hardware-in-the-loop bench as well as beside the backseat.
//!
//! - [`config`]: the block, every key with units and a default, errors with file:line;
//! - [`FrontSeat`]: the logic as plain state — lines in, lines out, time passed in — with the
//!   vehicle of `auv-sim`, the Iver's inner loops, the mode, the `$OMS` watchdog and the faults;
//! - [`link`]: the bytes (pty pair behind a symlink, serial device, TCP listener);
//! - [`serve`]: the loop that joins them, until SIGINT or SIGTERM.

// Config errors are moos-lite's `MissionError`, large because it carries the file, line, key
// and texts; it is built once, at startup, so its size costs nothing.
#![allow(clippy::result_large_err)]

pub mod config;
pub mod faults;
pub mod frontseat;
pub mod link;

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use dcf_moos::vehicle_block::create_trajectory;
use iver2::LineReader;
use moos_lite::mission::MissionError;
use tokio::signal::unix::{SignalKind, signal};

pub use config::{FrontSeatConfig, LinkSpec, OnTimeout, Setup};
pub use frontseat::{Counters, FrontSeat, Helm, LinkChange, Sample};
pub use link::Link;

/// Why the front seat could not run.
#[derive(Debug, thiserror::Error)]
pub enum FrontSeatError {
    #[error(transparent)]
    Config(#[from] MissionError),
    #[error("cannot open the link {link}: {source}")]
    Link {
        link: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot start the runtime: {0}")]
    Runtime(#[source] std::io::Error),
}

/// The front seat's clock: the wall clock times MOOSTimeWarp (as MOOS time is), in seconds.
pub fn clock(warp: f64) -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
        * warp
}

fn say(line: &str) {
    eprintln!("{}: {line}", config::NAME);
}

/// Runs the front seat of `setup` until SIGINT or SIGTERM, on a runtime of its own; writes the
/// trajectory file if the block names one. Returns what it counted.
pub fn run(setup: Setup) -> Result<Counters, FrontSeatError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(FrontSeatError::Runtime)?;
    rt.block_on(serve(setup))
}

/// The front seat's loop: reads lines from the link and answers them, steps the vehicle at
/// its sample time, applies the fault schedule to the link, and logs on stderr.
pub async fn serve(setup: Setup) -> Result<Counters, FrontSeatError> {
    let cfg = &setup.config;
    let warp = cfg.time_warp;
    let link_error = |source| FrontSeatError::Link {
        link: cfg.link.to_string(),
        source,
    };
    let mut trajectory = match &cfg.trajectory_file {
        Some(p) => Some(create_trajectory(p, &setup.block)?),
        None => None,
    };
    let mut sigint = signal(SignalKind::interrupt()).map_err(FrontSeatError::Runtime)?;
    let mut sigterm = signal(SignalKind::terminate()).map_err(FrontSeatError::Runtime)?;
    let mut link = Link::open(&cfg.link, cfg.baud).await.map_err(link_error)?;
    for w in &setup.warnings {
        say(&format!("config warning: {w}"));
    }
    say(&link.describe());
    let s = &cfg.start;
    say(&format!(
        "mode {}, start x={} y={} m, heading {} deg, speed {} m/s, about LatOrigin {} LongOrigin {}, MOOSTimeWarp {warp}",
        cfg.mode, s.position.x, s.position.y, s.heading_deg, s.speed, cfg.origin.0, cfg.origin.1
    ));
    if !cfg.faults.is_empty() || cfg.garble_fraction > 0.0 || cfg.bad_checksum_fraction > 0.0 {
        say(&format!(
            "faults: {} scheduled, garble_fraction {}, bad_checksum_fraction {}, seed {}",
            cfg.faults.len(),
            cfg.garble_fraction,
            cfg.bad_checksum_fraction,
            cfg.seed
        ));
    }
    let mut fs = FrontSeat::new(&setup, clock(warp));
    let mut reader = LineReader::new();
    let mut buf = vec![0u8; 4096];
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(cfg.sample_time / warp));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut last_flush = clock(warp);
    let mut lost_writes = 0u64;
    loop {
        let mut out = Vec::new();
        tokio::select! {
            ev = link.next(&mut buf) => match ev {
                Ok(link::LinkEvent::Data(n)) => {
                    let now = clock(warp);
                    let mut input = &buf[..n];
                    while let Some(line) = reader.next_line(&mut input) {
                        match line {
                            Ok(line) => {
                                let line = line.to_vec();
                                out.extend(fs.on_line(&line, now));
                            }
                            Err(e) => fs.on_unreadable(&e, now),
                        }
                    }
                }
                Ok(link::LinkEvent::Note(note)) => {
                    say(&note);
                    reader = LineReader::new();
                }
                Err(e) => {
                    say(&format!("link read error: {e}"));
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            },
            _ = ticker.tick() => {
                let now = clock(warp);
                for change in fs.step(now) {
                    match change {
                        LinkChange::Down => say(&link.drop_link()),
                        LinkChange::Up => match link.restore() {
                            Ok(what) => say(&what),
                            Err(e) => say(&format!("cannot reopen the link: {e}")),
                        },
                    }
                    reader = LineReader::new();
                }
                if let Some(w) = trajectory.as_mut() {
                    for s in fs.take_samples() {
                        let _ = w.row(s.t, &s.state, s.clearance, &s.vertical);
                    }
                    if now - last_flush >= 1.0 {
                        last_flush = now;
                        let _ = w.flush();
                    }
                } else {
                    fs.take_samples();
                }
            }
            _ = sigint.recv() => break,
            _ = sigterm.recv() => break,
        }
        for line in fs.take_log() {
            say(&line);
        }
        for line in out {
            if let Err(e) = link.send(line.as_bytes()).await {
                lost_writes += 1;
                if lost_writes == 1 || lost_writes.rem_euclid(100) == 0 {
                    say(&format!(
                        "a line to the backseat was lost ({lost_writes} so far): {e}"
                    ));
                }
            }
        }
    }
    link.close();
    if let Some(w) = trajectory.as_mut() {
        for s in fs.take_samples() {
            let _ = w.row(s.t, &s.state, s.clearance, &s.vertical);
        }
        let _ = w.flush();
    }
    let c = fs.counters().clone();
    say(&format!(
        "stopped: {} lines read ({} $OSD, {} $OMS followed, {} ignored, {} timeouts, {} unreadable), {} sentences sent ({} garbled, {} bad checksums, {} silenced)",
        c.lines,
        c.osd,
        c.oms,
        c.oms_ignored,
        c.oms_timeouts,
        c.bad_lines,
        c.sent,
        c.garbled,
        c.bad_checksums,
        c.silenced
    ));
    Ok(c)
}
