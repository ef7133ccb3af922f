//! `pGuideDCF --replay LOG`: the recorded navigation and contacts fed through pGuideDCF's own code
//! ([`GuideCore`]) with the recorded configuration (the mission attachment), tick
//! by tick, and the commands compared with the recorded `DESIRED_*`.
//!
//! The inputs are the variables pGuideDCF subscribes to, from any other source, in log order.
//! The MOOSDB sends every message to all its subscribers in one order, so the logger's order
//! of these inputs is the order in which pGuideDCF received them; what a log cannot show by
//! itself is where each tick of the app began. pGuideDCF says so: every tick it posts
//! `DCF_TICK` ([`TickMark`]) before its commands — the tick's MOOS time as
//! the core saw it, how many inputs it had taken since the previous tick, and the key and MOOS
//! time of the last of them. Its first inputs after a connection are the MOOSDB's answers to
//! its subscriptions (each variable's current value), which the log holds earlier, as they were
//! posted: pGuideDCF posts `DCF_SUBSCRIBED` (the variables, in order) right after subscribing,
//! and the replay inserts there the latest logged value of each (the inputs logged before it
//! that no tick took never reached this connection). With the markers, tick i runs
//! at its marker's time and gets exactly the next `mails` inputs; when the last of them is not
//! the marker's (the logger started late, or one of the two missed mail) the replay
//! resynchronises at the marker's last input and counts the tick in `mark_mismatches` (and in
//! `marks_not_found` when the log does not hold that input at all, so nothing is delivered to
//! that tick). A tick that
//! commanded nothing is compared as such. The commands logged after a marker and before the
//! next are that tick's; a group of `DESIRED_*` without `DESIRED_HEADING` is the stop
//! pGuideDCF posts when it shuts down, not a tick's. A recorded wait for the bus's
//! `DCF_WPT_INDEX` (`resume`) is replayed to the marker's `resume_until`; a resume that the bus
//! did answer is not (the replay starts from the first way-point).
//!
//! Exactness: with markers, the replay gives the core the same inputs, in the same order, at
//! the same times as the recorded app, so an unchanged configuration reproduces every command
//! bit for bit, whether the log was recorded live (pLogMCAP) or written by `--record` (which
//! writes per tick the inputs, then the replayed core's own `DCF_TICK` and commands). That
//! holds as long as the log has every input and the DB's answers to the subscriptions came
//! before any other mail; otherwise the mismatch counts say where it did not.
//!
//! A log without markers (an app with `tick_marks = false`, or older) is replayed as before:
//! every `DESIRED_SPEED` the guidance posted starts a tick at that message's MOOS time and gets
//! the inputs logged before it (an older regression log marks its ticks with `DCF_REPLAY_TICK`
//! instead). That is approximate: the logger's order of inputs and commands is not the app's,
//! and the app stamps its commands a moment after its tick began.

use std::collections::{BTreeMap, HashMap};

use bytes::Bytes;
use moos_lite::app::{AppContext, Outgoing};
use moos_lite::mission::{Mission, MissionError};
use moos_lite::wire::{Message, Value};
use moos_mcap::reader::LogFile;

use crate::guide::TickMark;
use crate::{GuideConfig, GuideCore};

/// The guidance's inputs: exactly what pGuideDCF subscribes to.
pub const INPUTS: &[&str] = crate::guide::SUBSCRIPTIONS;

pub const COMMANDS: &[&str] = &["DESIRED_SPEED", "DESIRED_YAWRATE", "DESIRED_HEADING"];

/// The variable pGuideDCF marks each tick with (what the tick used).
pub const TICK_MARK: &str = crate::guide::TICK_VAR;

/// The variable pGuideDCF posts right after subscribing (the variables, in that order).
pub const SUBSCRIBED_MARK: &str = crate::guide::SUBSCRIBED_VAR;

/// The variable an older regression log marks each tick with (the tick's index, at its time).
pub const LEGACY_TICK_MARK: &str = "DCF_REPLAY_TICK";

#[derive(Debug, thiserror::Error)]
pub enum GuidanceError {
    #[error("the log has no mission attachment (mission.moos)")]
    NoMission,
    #[error("the recorded mission: {0}")]
    Mission(Box<MissionError>),
    #[error("--set `{0}`: write key=value")]
    Set(String),
    #[error("the log holds no DESIRED_SPEED from `{0}`: nothing to compare")]
    NoTicks(String),
    #[error("record {index}: a {TICK_MARK} that does not read ({why}): {text:?}")]
    BadMark {
        index: usize,
        text: String,
        why: String,
    },
    #[error("record {index}: {source}")]
    Record {
        index: usize,
        source: moos_mcap::record::RecordError,
    },
}

impl From<MissionError> for GuidanceError {
    fn from(e: MissionError) -> Self {
        GuidanceError::Mission(Box::new(e))
    }
}

/// One replayed tick: its time, the inputs delivered to it, everything the guidance posted.
pub type TickTrace = (f64, Vec<Message>, Vec<(String, Value)>);

/// One tick's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct TickDiff {
    pub time: f64,
    pub key: &'static str,
    pub recorded: Option<f64>,
    pub replayed: Option<f64>,
}

/// What the replay found.
#[derive(Debug, Default)]
pub struct GuidanceReport {
    pub ticks: usize,
    pub inputs: usize,
    pub divergent_ticks: usize,
    /// Every differing command (at most `max_diffs` kept).
    pub diffs: Vec<TickDiff>,
    /// Largest absolute difference per command.
    pub max_abs: BTreeMap<&'static str, f64>,
    /// The replayed ticks: time, the inputs delivered, everything posted (for `--record`).
    pub trace: Vec<TickTrace>,
    /// What the ticks were taken from: `DCF_TICK` markers, `DCF_REPLAY_TICK` markers (an older
    /// regression log) or each `DESIRED_SPEED` (a log without markers).
    pub ticks_from: &'static str,
    /// Marked ticks whose inputs in the log did not end at the marker's last input (the
    /// replay resynchronised there).
    pub mark_mismatches: usize,
    /// Of those, the ticks whose last input the log does not hold at all.
    pub marks_not_found: usize,
    /// The guidance's connections the log shows (`DCF_SUBSCRIBED`).
    pub connections: usize,
}

impl GuidanceReport {
    /// Every command reproduced, and every marked tick given exactly the inputs it had.
    pub fn exact(&self) -> bool {
        self.divergent_ticks == 0 && self.mark_mismatches == 0
    }
}

/// One recorded tick: where it starts in the log, its time, its marker, its commands.
struct RecordedTick {
    at: usize,
    time: f64,
    mark: Option<TickMark>,
    commands: BTreeMap<&'static str, f64>,
}

/// The recorded mission with `key=value` overrides applied to the guidance block's text (a
/// key the block has is replaced, another is added).
pub fn edited_mission(text: &str, block: &str, sets: &[String]) -> Result<String, GuidanceError> {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for s in sets {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| GuidanceError::Set(s.clone()))?;
        let (k, v) = (k.trim(), v.trim());
        let mut in_block = false;
        let mut seen_open = false;
        let mut done = false;
        let mut close_at = None;
        for (i, l) in lines.iter_mut().enumerate() {
            let t = l.trim();
            if let Some((a, b)) = t.split_once('=')
                && a.trim().eq_ignore_ascii_case("ProcessConfig")
            {
                in_block = b.trim().eq_ignore_ascii_case(block);
                seen_open = false;
                continue;
            }
            if !in_block {
                continue;
            }
            if t.starts_with('{') {
                seen_open = true;
                continue;
            }
            if t.starts_with('}') && seen_open {
                close_at = Some(i);
                in_block = false;
                continue;
            }
            if let Some((a, _)) = t.split_once('=')
                && a.trim().eq_ignore_ascii_case(k)
            {
                *l = format!("  {k} = {v}");
                done = true;
            }
        }
        if !done {
            let i =
                close_at.ok_or_else(|| GuidanceError::Set(format!("{s} (no `{block}` block)")))?;
            lines.insert(i, format!("  {k} = {v}"));
        }
    }
    Ok(lines.join("\n") + "\n")
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Double(d) => Some(*d),
        _ => None,
    }
}

/// Replays the guidance of `run_name` (the pGuideDCF block and source name) over a log.
pub fn replay_guidance(
    f: &LogFile,
    run_name: &str,
    sets: &[String],
    max_diffs: usize,
) -> Result<GuidanceReport, GuidanceError> {
    let text = f.mission_text().ok_or(GuidanceError::NoMission)?;
    let text = edited_mission(&text, run_name, sets)?;
    let mission = Mission::parse(&text, "recorded-mission.moos")?;
    let block = mission.require_block(run_name)?;
    let tick = match block.get_f64("AppTick")? {
        Some(t) if t > 0.0 => t,
        _ => 10.0,
    };
    let mut cfg = GuideConfig::from_block(block, tick)?;
    // The replay marks its ticks whatever the recorded app did: `--record` writes them.
    cfg.tick_marks = true;
    let own = cfg
        .vehicle_name
        .clone()
        .unwrap_or_else(|| mission.community().to_string());

    let mut msgs = Vec::new();
    for (index, (_, m)) in f.moos_messages().enumerate() {
        msgs.push(m.map_err(|source| GuidanceError::Record { index, source })?);
    }
    let me = run_name.as_bytes();
    let mine = |m: &Message, key: &str| m.src.as_ref() == me && m.key.as_ref() == key.as_bytes();
    let ticks_from = [TICK_MARK, LEGACY_TICK_MARK]
        .into_iter()
        .find(|k| msgs.iter().any(|m| mine(m, k)))
        .unwrap_or("DESIRED_SPEED");
    let marked = ticks_from == TICK_MARK;
    let mut rep = GuidanceReport {
        ticks_from,
        ..Default::default()
    };
    let mut ticks: Vec<RecordedTick> = Vec::new();
    for (i, m) in msgs.iter().enumerate() {
        if mine(m, ticks_from) {
            let mark = if marked {
                let text = m.sval_str().into_owned();
                let mark = if m.is_double() {
                    Err("a number, not a string".to_string())
                } else {
                    text.parse::<TickMark>()
                };
                Some(mark.map_err(|why| GuidanceError::BadMark {
                    index: i,
                    text,
                    why,
                })?)
            } else {
                None
            };
            let time = mark.as_ref().map_or(m.time, |k| k.time);
            ticks.push(RecordedTick {
                at: i,
                time,
                mark,
                commands: BTreeMap::new(),
            });
        }
        if m.src.as_ref() == me
            && let Some(k) = COMMANDS.iter().find(|k| m.key.as_ref() == k.as_bytes())
            && let Some(t) = ticks.last_mut()
        {
            t.commands.entry(k).or_insert(m.dval);
        }
    }
    // A group without DESIRED_HEADING is the stop of a shutdown, not a tick's commands.
    if ticks_from == "DESIRED_SPEED" {
        ticks.retain(|t| t.commands.contains_key("DESIRED_HEADING"));
    } else {
        for t in &mut ticks {
            if !t.commands.contains_key("DESIRED_HEADING") {
                t.commands.clear();
            }
        }
    }
    if ticks.is_empty() {
        return Err(GuidanceError::NoTicks(run_name.into()));
    }
    // The inputs, in log order (indices in `msgs`). With markers, where the guidance says it
    // subscribed, the DB's answers come first: the current value of each variable, in the
    // order subscribed (the latest logged before that point).
    let mut inputs: Vec<usize> = Vec::new();
    let mut latest: HashMap<&[u8], usize> = HashMap::new();
    // The subscriptions: where in `msgs`, and where their answers start in `inputs`.
    let mut connections: Vec<(usize, usize)> = Vec::new();
    for (i, m) in msgs.iter().enumerate() {
        if marked && mine(m, SUBSCRIBED_MARK) {
            connections.push((i, inputs.len()));
            for k in m.sval_str().split(',') {
                if let Some(&j) = latest.get(k.as_bytes()) {
                    inputs.push(j);
                }
            }
        } else if m.src.as_ref() != me && INPUTS.iter().any(|k| m.key.as_ref() == k.as_bytes()) {
            inputs.push(i);
            latest.insert(m.key.as_ref(), i);
        }
    }
    // Where each (key, time) occurs among the inputs.
    let mut seen: HashMap<(&[u8], u64), Vec<usize>> = HashMap::new();
    if marked {
        for (j, &i) in inputs.iter().enumerate() {
            let m = &msgs[i];
            seen.entry((m.key.as_ref(), m.time.to_bits()))
                .or_default()
                .push(j);
        }
    }

    let first = ticks[0].time;
    let mut ctx = AppContext::new("pGuideDCF", run_name, first);
    // Started long before: a `resume` wait (the app's first second) is over by the first
    // recorded tick, unless the first marker says when it ends.
    let mut core = GuideCore::new(cfg, own, f64::NEG_INFINITY);
    if let Some(m) = &ticks[0].mark {
        core.set_resume_deadline(m.resume_until);
    }
    core.register(&mut ctx);
    ctx.take_outbox();

    rep.connections = connections.len();
    let mut connections = connections.into_iter().peekable();
    let mut next = 0usize; // the first input not yet delivered (an index in `inputs`)
    for t in &ticks {
        // The inputs logged before a connection that no tick took never reached this one.
        while let Some((_, s)) = connections.next_if(|c| c.0 < t.at) {
            next = next.max(s);
        }
        // The inputs of this tick: inputs[next..end].
        let end = match &t.mark {
            None => next + inputs[next..].partition_point(|&i| i < t.at),
            Some(TickMark { mails: 0, .. }) => next,
            Some(TickMark {
                mails,
                last: Some((key, time)),
                ..
            }) => {
                let is_last = |j: usize| {
                    let m = &msgs[inputs[j]];
                    m.key.as_ref() == key.as_bytes() && m.time.to_bits() == time.to_bits()
                };
                let n = usize::try_from(*mails).unwrap_or(usize::MAX);
                match next.checked_add(n) {
                    Some(e) if e <= inputs.len() && is_last(e - 1) => e,
                    _ => {
                        rep.mark_mismatches += 1;
                        let at = seen
                            .get(&(key.as_bytes(), time.to_bits()))
                            .and_then(|js| js.get(js.partition_point(|&j| j < next)));
                        match at {
                            Some(&j) => j + 1,
                            None => {
                                rep.marks_not_found += 1;
                                next
                            }
                        }
                    }
                }
            }
            Some(TickMark { last: None, .. }) => unreachable!("a marker with mails has a last"),
        };
        ctx.set_now(t.time);
        let mut delivered = Vec::with_capacity(end - next);
        for &i in &inputs[next..end] {
            core.handle_mail(&mut ctx, &msgs[i]);
            delivered.push(msgs[i].clone());
        }
        next = end;
        rep.inputs += delivered.len();
        core.tick(&mut ctx);
        let posted: Vec<(String, Value)> = ctx
            .take_outbox()
            .into_iter()
            .filter_map(|o| match o {
                Outgoing::Notify { key, value, .. } => Some((key, value)),
                _ => None,
            })
            .collect();
        let mut diverged = false;
        for k in COMMANDS {
            let replayed = posted
                .iter()
                .find(|(pk, _)| pk == k)
                .and_then(|(_, v)| number(v));
            let rec = t.commands.get(k).copied();
            let same = match (rec, replayed) {
                (Some(a), Some(b)) => a.to_bits() == b.to_bits(),
                (None, None) => true,
                _ => false,
            };
            if let (Some(a), Some(b)) = (rec, replayed) {
                let d = (a - b).abs();
                let e = rep.max_abs.entry(k).or_insert(0.0);
                if d > *e || d.is_nan() {
                    *e = d;
                }
            }
            if !same {
                diverged = true;
                if rep.diffs.len() < max_diffs {
                    rep.diffs.push(TickDiff {
                        time: t.time,
                        key: k,
                        recorded: rec,
                        replayed,
                    });
                }
            }
        }
        rep.divergent_ticks += diverged as usize;
        rep.ticks += 1;
        rep.trace.push((t.time, delivered, posted));
    }
    Ok(rep)
}

/// A regression log of the replay: per tick, its inputs (as recorded) and then everything the
/// guidance posted (its `DCF_TICK` first), stamped with the tick's time and the guidance's
/// name.
pub fn write_record(
    f: &LogFile,
    rep: &GuidanceReport,
    run_name: &str,
    mission_text: String,
    path: &std::path::Path,
) -> Result<(), moos_mcap::writer::WriteError> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let meta = f.moos_metadata().cloned().unwrap_or_default();
    let community = meta.get("community").cloned().unwrap_or_default();
    let run = moos_mcap::writer::RunInfo {
        community: community.clone(),
        time_warp: meta
            .get("time_warp")
            .and_then(|v| v.parse().ok())
            .unwrap_or(1.0),
        lat_origin: meta.get("lat_origin").and_then(|v| v.parse().ok()),
        long_origin: meta.get("long_origin").and_then(|v| v.parse().ok()),
        mission_path: meta.get("mission_file").cloned().unwrap_or_default(),
        mission_text: Some(mission_text),
        writer: format!("moos-mcap {} replay-guidance", env!("CARGO_PKG_VERSION")),
        start_ns: moos_mcap::time::moos_time_ns(rep.trace.first().map_or(0.0, |t| t.0)),
        extra: Default::default(),
    };
    let mut w = moos_mcap::writer::LogWriter::new(file, &run, Default::default())?;
    let mut last = 0u64;
    let mut stamp = |t: f64| {
        let ns = moos_mcap::time::moos_time_ns(t).max(last + 1);
        last = ns;
        ns
    };
    for (time, inputs, posted) in &rep.trace {
        for m in inputs {
            let ns = stamp(m.time.min(*time));
            w.write_moos(m, ns)?;
        }
        // The replay marks every tick: its DCF_TICK comes first, then its commands.
        for (k, v) in posted {
            let mut m = Message::notify(Bytes::from(k.clone()), v.clone(), *time);
            m.src = Bytes::from(run_name.to_string());
            m.community = Bytes::from(community.clone());
            let ns = stamp(*time);
            w.write_moos(&m, ns)?;
        }
    }
    w.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use moos_mcap::writer::{LayoutOptions, LogWriter, RunInfo};

    const MISSION: &str = "Community = auv1\n\nProcessConfig = pGuideDCF\n{\n  AppTick = 10\n  waypoints = pts={40,8:80,0}\n  active_at_start = true\n  vehicle_name = auv1\n}\n";
    const T0: f64 = 1_765_630_000.0;

    fn msg(key: &str, v: impl Into<Value>, time: f64, src: &str) -> Message {
        let mut m = Message::notify(Bytes::copy_from_slice(key.as_bytes()), v, time);
        m.src = Bytes::copy_from_slice(src.as_bytes());
        m.community = Bytes::from_static(b"auv1");
        m
    }

    /// A live run as a logger sees it: pGuideDCF's core ticks every 0.1 s (and waits 1 s for
    /// the bus's DCF_WPT_INDEX first), the simulator posts navigation at 20 Hz, and the logger
    /// gets each tick's marker and commands after the navigation that came just after the
    /// tick (which the app takes at its next tick).
    fn live_log() -> Vec<Message> {
        let m = Mission::parse(MISSION, "m.moos").unwrap();
        let cfg = GuideConfig::from_block(m.block("pGuideDCF").unwrap(), 10.0).unwrap();
        let mut ctx = AppContext::new("pGuideDCF", "pGuideDCF", T0);
        let mut core = GuideCore::new(cfg, "auv1".into(), T0);
        let mut log = Vec::new();
        let mut pending: Vec<Message> = Vec::new();
        let nav = |t: f64| {
            let x = (t - T0) * 0.8;
            [
                msg("NAV_X", x, t, "uSimAUV"),
                msg("NAV_Y", 0.1 * x, t, "uSimAUV"),
                msg("NAV_HEADING", 80.0 + 0.3 * x, t, "uSimAUV"),
                msg("NAV_SPEED", 0.8, t, "uSimAUV"),
            ]
        };
        // The simulator ran before the guidance connected; at its subscriptions the DB sends
        // it the current values, in the order subscribed.
        log.extend(nav(T0 - 0.04));
        log.extend(nav(T0 - 0.015));
        core.register(&mut ctx);
        for o in ctx.take_outbox() {
            if let Outgoing::Notify { key, value, .. } = o {
                log.push(msg(&key, value, T0, "pGuideDCF"));
            }
        }
        pending.extend(nav(T0 - 0.015));
        for k in 0..60 {
            // Navigation at 20 Hz: the first sample of each tick period reaches the app before
            // its tick; the second reaches the logger before the tick's posts, the app after.
            let early = T0 + 0.1 * k as f64 + 0.013;
            let late = early + 0.05;
            let tick = T0 + 0.1 * (k + 1) as f64 + 0.0004 * (k % 7) as f64;
            for n in nav(early) {
                log.push(n.clone());
                pending.push(n);
            }
            ctx.set_now(tick);
            for n in pending.drain(..) {
                core.handle_mail(&mut ctx, &n);
            }
            let late = nav(late);
            log.extend(late.iter().cloned());
            core.tick(&mut ctx);
            // The app stamps its posts a moment after its tick began.
            for o in ctx.take_outbox() {
                if let Outgoing::Notify { key, value, .. } = o {
                    log.push(msg(&key, value, tick + 0.0021, "pGuideDCF"));
                }
            }
            pending.extend(late);
        }
        // The stop of a shutdown.
        log.push(msg("DESIRED_SPEED", 0.0, T0 + 7.0, "pGuideDCF"));
        log.push(msg("DESIRED_YAWRATE", 0.0, T0 + 7.0, "pGuideDCF"));
        log
    }

    fn file(msgs: &[Message]) -> LogFile {
        let run = RunInfo {
            community: "auv1".into(),
            time_warp: 1.0,
            mission_text: Some(MISSION.into()),
            writer: "test".into(),
            start_ns: moos_mcap::time::moos_time_ns(T0),
            ..Default::default()
        };
        let mut w = LogWriter::new(
            std::io::Cursor::new(Vec::new()),
            &run,
            LayoutOptions::default(),
        )
        .unwrap();
        for (i, m) in msgs.iter().enumerate() {
            w.write_moos(m, moos_mcap::time::moos_time_ns(T0) + i as u64)
                .unwrap();
        }
        LogFile::parse(&w.finish_into_inner().unwrap().into_inner()).unwrap()
    }

    #[test]
    fn a_marked_live_log_reproduces_exactly() {
        let log = live_log();
        let marks = log.iter().filter(|m| m.key.as_ref() == b"DCF_TICK").count();
        assert_eq!(marks, 60);
        let rep = replay_guidance(&file(&log), "pGuideDCF", &[], 10).unwrap();
        assert_eq!(rep.ticks_from, TICK_MARK);
        assert_eq!(rep.ticks, 60);
        assert_eq!(rep.connections, 1);
        assert_eq!(rep.trace[0].1.len(), 8, "the DB's 4 current values, 4 new");
        assert_eq!(rep.inputs, 4 + 60 * 8 - 4);
        assert_eq!((rep.mark_mismatches, rep.marks_not_found), (0, 0));
        assert_eq!(rep.divergent_ticks, 0, "{:?}", rep.diffs);
        assert!(rep.exact());
        // The first second waited for the bus: ticks that commanded nothing, compared as such.
        let quiet = rep
            .trace
            .iter()
            .filter(|t| !t.2.iter().any(|(k, _)| k == "DESIRED_SPEED"));
        assert!(quiet.count() >= 9);
        // Without the mark of the subscriptions, the first tick's inputs are not where its
        // marker says: reported.
        let no_sub: Vec<Message> = log
            .iter()
            .filter(|m| m.key.as_ref() != b"DCF_SUBSCRIBED")
            .cloned()
            .collect();
        let rep = replay_guidance(&file(&no_sub), "pGuideDCF", &[], 10).unwrap();
        assert_eq!((rep.connections, rep.mark_mismatches), (0, 1));
        assert!(!rep.exact());
        // Without the markers, the same log reproduces only approximately.
        let unmarked: Vec<Message> = log
            .iter()
            .filter(|m| !m.key.as_ref().starts_with(b"DCF_"))
            .cloned()
            .collect();
        let rep = replay_guidance(&file(&unmarked), "pGuideDCF", &[], 10).unwrap();
        assert_eq!(rep.ticks_from, "DESIRED_SPEED");
        assert!(rep.divergent_ticks > 0);
    }

    #[test]
    fn a_lost_input_is_reported_and_the_replay_resynchronises() {
        let log = live_log();
        // The log without the 31st `key` from uSimAUV.
        let without = |key: &[u8]| -> Vec<Message> {
            let lost = log
                .iter()
                .filter(|m| m.key.as_ref() == key && m.src.as_ref() == b"uSimAUV")
                .nth(30)
                .unwrap();
            log.iter().filter(|m| *m != lost).cloned().collect()
        };
        // One NAV_Y (not the last input of its tick) the logger never got.
        let missing = without(b"NAV_Y");
        assert_eq!(missing.len(), log.len() - 1);
        let rep = replay_guidance(&file(&missing), "pGuideDCF", &[], 10).unwrap();
        assert_eq!((rep.mark_mismatches, rep.marks_not_found), (1, 0));
        assert!(!rep.exact());
        assert_eq!(rep.ticks, 60);

        // The last input of a tick lost: that tick gets nothing, the next resynchronises.
        let missing = without(b"NAV_SPEED");
        let rep = replay_guidance(&file(&missing), "pGuideDCF", &[], 10).unwrap();
        assert_eq!(rep.marks_not_found, 1);
        assert_eq!(rep.mark_mismatches, 2);
        assert!(!rep.exact());
        // From there on every tick has its inputs again.
        let exact_after = replay_guidance(&file(&log), "pGuideDCF", &[], 10).unwrap();
        let n = rep.trace.len();
        assert_eq!(
            rep.trace[n - 10..]
                .iter()
                .map(|t| t.1.len())
                .collect::<Vec<_>>(),
            exact_after.trace[n - 10..]
                .iter()
                .map(|t| t.1.len())
                .collect::<Vec<_>>()
        );
    }

    #[test]
    fn a_marker_that_does_not_read_is_an_error() {
        let mut log = live_log();
        let i = log
            .iter()
            .position(|m| m.key.as_ref() == b"DCF_TICK")
            .unwrap();
        log[i] = msg("DCF_TICK", "time=1,mails=2", log[i].time, "pGuideDCF");
        let e = replay_guidance(&file(&log), "pGuideDCF", &[], 10).unwrap_err();
        assert!(matches!(e, GuidanceError::BadMark { .. }), "{e}");
    }

    #[test]
    fn markers_read_back_bit_for_bit() {
        let m = TickMark {
            time: T0 + 0.1 + 0.2,
            mails: 3,
            last: Some(("NAV_HEADING".into(), T0 + 1.0 / 3.0)),
            resume_until: None,
        };
        let s = m.to_string();
        assert_eq!(
            s,
            format!(
                "time={},mails=3,last=NAV_HEADING@{}",
                T0 + 0.1 + 0.2,
                T0 + 1.0 / 3.0
            )
        );
        let back: TickMark = s.parse().unwrap();
        assert_eq!(back, m);
        assert_eq!(back.time.to_bits(), m.time.to_bits());
        let quiet: TickMark = "time=12.5,mails=0,resume_until=13.25".parse().unwrap();
        assert_eq!(
            (quiet.mails, quiet.last, quiet.resume_until),
            (0, None, Some(13.25))
        );
        for bad in [
            "mails=1,last=NAV_X@1",
            "time=1",
            "time=1,mails=1",
            "time=1,mails=0,last=NAV_X@1",
            "time=x,mails=0",
            "time=1,mails=0,extra=2",
            "time=1,mails=1,last=NAV_X",
        ] {
            assert!(bad.parse::<TickMark>().is_err(), "{bad}");
        }
    }
}
