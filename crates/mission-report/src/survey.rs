//! A survey's figures: how much of each lane was flown within a cross-track bound, the
//! cross-track error, the time at the surface, the GPS fixes and the dead reckoning's error at
//! each, and the phases on the time axis. The truth is the trajectory file; the phases, the
//! fixes and the navigated position come from the mission's log (pLogMCAP's MCAP file).

use std::path::Path;

use anyhow::{Context, Result};
use dcf::Vec2;
use serde::Serialize;

use crate::Row;

/// Lanes are sampled this often along their length \[m\].
pub const LANE_STEP: f64 = 1.0;
/// Shallower than this the vehicle is at the surface \[m\].
pub const SURFACE_DEPTH: f64 = 0.5;

/// What the log says of a survey.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurveyLog {
    /// DCF_PHASE posts: (MOOS time, phase, reason).
    pub phases: Vec<(f64, String, String)>,
    /// GPS_UPDATE_RECEIVED posts (MOOS time).
    pub fixes: Vec<f64>,
    /// The navigated position (NAV_X with the NAV_Y after it): (MOOS time, position).
    pub nav: Vec<(f64, Vec2)>,
    /// The highest DCF_WPT_INDEX the guidance posted: the way-points it reached by its own
    /// navigation.
    pub waypoint_index: Option<f64>,
}

impl SurveyLog {
    /// Reads DCF_PHASE, GPS_UPDATE_RECEIVED, NAV_X and NAV_Y from an MCAP log of the mission.
    pub fn read(path: &Path) -> Result<SurveyLog> {
        let log = moos_mcap::reader::LogFile::open(path)
            .with_context(|| format!("cannot read the log {}", path.display()))?;
        let mut out = SurveyLog::default();
        let mut x = None;
        for m in &log.messages {
            // (a MOOS variable's channel is its name after a `/`)
            let topic = m.topic.strip_prefix('/').unwrap_or(&m.topic);
            if !matches!(
                topic,
                "DCF_PHASE" | "GPS_UPDATE_RECEIVED" | "NAV_X" | "NAV_Y" | "DCF_WPT_INDEX"
            ) {
                continue;
            }
            let Ok(msg) = moos_mcap::record::from_bytes(&m.data) else {
                continue;
            };
            let t = msg.time;
            match topic {
                "DCF_PHASE" => {
                    let s = msg.sval_str();
                    let (phase, rest) = s.split_once(',').unwrap_or((&s, ""));
                    let reason = rest
                        .trim()
                        .strip_prefix("reason=")
                        .unwrap_or("")
                        .to_string();
                    out.phases.push((t, phase.trim().to_string(), reason));
                }
                "GPS_UPDATE_RECEIVED" => out.fixes.push(t),
                "DCF_WPT_INDEX" if msg.is_double() && msg.dval.is_finite() => {
                    out.waypoint_index =
                        Some(out.waypoint_index.map_or(msg.dval, |i| i.max(msg.dval)))
                }
                "NAV_X" if msg.is_double() => x = Some(msg.dval),
                "NAV_Y" if msg.is_double() => {
                    if let Some(x) = x.take() {
                        out.nav.push((t, Vec2::new(x, msg.dval)));
                    }
                }
                _ => {}
            }
        }
        Ok(out)
    }

    /// The phase at MOOS time `t` (None before the first post).
    pub fn phase_at(&self, t: f64) -> Option<&str> {
        self.phases
            .iter()
            .rev()
            .find(|(pt, _, _)| *pt <= t)
            .map(|(_, p, _)| p.as_str())
    }
}

/// One GPS fix.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Fix {
    /// MOOS time.
    pub t: f64,
    /// How far the navigated position was from the truth as the vehicle came up for it \[m\].
    pub dr_error: Option<f64>,
}

/// One lane.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LaneFlown {
    pub from: (f64, f64),
    pub to: (f64, f64),
    /// Of its length, the fraction the vehicle passed within the bound of, surveying.
    pub within: f64,
}

/// A survey's figures.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SurveyFigures {
    /// \[m\]: a lane's point counts as flown when the vehicle passed this close to it.
    pub xtrack_bound: f64,
    /// Of all the lanes' length, the fraction flown within the bound.
    pub coverage: f64,
    pub lanes: Vec<LaneFlown>,
    /// The distance of the vehicle from the pattern while surveying, p50 and p99 \[m\].
    pub xtrack_p50: Option<f64>,
    pub xtrack_p99: Option<f64>,
    /// \[s\] at the surface between the first dive and the end (the hold).
    pub time_at_surface: f64,
    pub fixes: Vec<Fix>,
    /// Every phase, in order: (MOOS time, phase, reason).
    pub phases: Vec<(f64, String, String)>,
}

fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    (p - dcf::route::segment_foot(p, a, b)).norm()
}

fn quantile(mut v: Vec<f64>, q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[((v.len() - 1) as f64 * q).round() as usize])
}

/// The figures of a survey of `lanes`, flown as `rows` (the truth), with `log` (None: every
/// row counts as surveying, and nothing is known of phases and fixes).
pub fn survey_figures(
    lanes: &[(Vec2, Vec2)],
    pattern: &[Vec2],
    rows: &[Row],
    log: Option<&SurveyLog>,
    xtrack_bound: f64,
) -> SurveyFigures {
    let surveying: Vec<&Row> = rows
        .iter()
        .filter(|r| log.is_none_or(|l| l.phase_at(r.t) == Some("survey")))
        .collect();
    let mut lanes_flown = Vec::new();
    let (mut covered, mut samples) = (0usize, 0usize);
    for &(a, b) in lanes {
        let n = ((b - a).norm() / LANE_STEP).ceil().max(1.0) as usize;
        let mut hit = 0;
        for k in 0..=n {
            let p = a + (b - a) * (k as f64 / n as f64);
            if surveying
                .iter()
                .any(|r| (r.p - p).norm_squared() <= xtrack_bound * xtrack_bound)
            {
                hit += 1;
            }
        }
        covered += hit;
        samples += n + 1;
        lanes_flown.push(LaneFlown {
            from: (a.x, a.y),
            to: (b.x, b.y),
            within: hit as f64 / (n + 1) as f64,
        });
    }
    let off: Vec<f64> = surveying
        .iter()
        .filter_map(|r| {
            pattern
                .windows(2)
                .map(|w| distance_to_segment(r.p, w[0], w[1]))
                .min_by(f64::total_cmp)
        })
        .collect();
    // at the surface: from the first row below it to the hold (or the end)
    let end = log
        .and_then(|l| l.phases.iter().find(|(_, p, _)| p == "hold"))
        .map_or(f64::INFINITY, |(t, _, _)| *t);
    let first_down = rows.iter().position(|r| r.depth >= SURFACE_DEPTH);
    let mut time_at_surface = 0.0;
    if let Some(i) = first_down {
        for w in rows[i..].windows(2) {
            if w[1].t > end {
                break;
            }
            if w[0].depth < SURFACE_DEPTH {
                time_at_surface += w[1].t - w[0].t;
            }
        }
    }
    let truth_at = |t: f64| {
        rows.iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .map(|r| r.p)
    };
    // a fix is the first GPS_UPDATE_RECEIVED after a time below the surface (a front seat
    // posts one a second while its GPS holds)
    let below_between = |a: f64, b: f64| {
        rows.iter()
            .any(|r| r.t > a && r.t < b && r.depth >= SURFACE_DEPTH)
    };
    let mut last = f64::NEG_INFINITY;
    let fixes = log
        .map(|l| {
            l.fixes
                .iter()
                .filter(|&&tf| {
                    let first = below_between(last, tf);
                    if first {
                        last = tf;
                    }
                    first
                })
                .map(|&tf| {
                    // the navigated position as the vehicle came up (its last time below the
                    // surface before the fix: a front seat may take the fix into its position
                    // before it says so), against the truth then
                    let up = rows
                        .iter()
                        .rev()
                        .find(|r| r.t < tf && r.depth >= SURFACE_DEPTH)
                        .map_or(tf, |r| r.t);
                    let before = l.nav.iter().rev().find(|(t, _)| *t <= up);
                    let dr_error =
                        before.and_then(|(t, p)| truth_at(*t).map(|truth| (p - truth).norm()));
                    Fix { t: tf, dr_error }
                })
                .collect()
        })
        .unwrap_or_default();
    SurveyFigures {
        xtrack_bound,
        coverage: if samples > 0 {
            covered as f64 / samples as f64
        } else {
            0.0
        },
        lanes: lanes_flown,
        xtrack_p50: quantile(off.clone(), 0.5),
        xtrack_p99: quantile(off, 0.99),
        time_at_surface,
        fixes,
        phases: log.map(|l| l.phases.clone()).unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, x: f64, y: f64, depth: f64) -> Row {
        Row {
            t,
            p: Vec2::new(x, y),
            heading_deg: 0.0,
            speed: 1.0,
            depth,
            altitude: None,
            depth_cmd: None,
        }
    }

    #[test]
    fn coverage_counts_the_lanes_flown_within_the_bound_while_surveying() {
        let lanes = [
            (Vec2::new(0.0, 0.0), Vec2::new(0.0, 10.0)),
            (Vec2::new(10.0, 10.0), Vec2::new(10.0, 0.0)),
        ];
        let pattern = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 10.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(10.0, 0.0),
        ];
        // the first lane flown 0.5 m off, the second only half, 3 m off
        let mut rows: Vec<Row> = (0..=100)
            .map(|k| row(k as f64 * 0.1, 0.5, k as f64 * 0.1, 4.0))
            .collect();
        rows.extend((0..=50).map(|k| row(20.0 + k as f64 * 0.1, 13.0, 10.0 - k as f64 * 0.1, 4.0)));
        let f = survey_figures(&lanes, &pattern, &rows, None, 2.0);
        assert_eq!(f.lanes[0].within, 1.0);
        assert_eq!(f.lanes[1].within, 0.0);
        assert!((f.coverage - 0.5).abs() < 1e-9);
        assert_eq!(f.xtrack_p50, Some(0.5));
        let f = survey_figures(&lanes, &pattern, &rows, None, 3.5);
        // y = 10 down to 4 of 10..0 (the last 3.16 m from the row at y = 5)
        assert!(
            (f.lanes[1].within - 7.0 / 11.0).abs() < 1e-9,
            "{}",
            f.lanes[1].within
        );
        // with a log, only the rows of the survey phase count
        let log = SurveyLog {
            phases: vec![
                (0.0, "dive".into(), "deploy".into()),
                (5.0, "survey".into(), "at_depth".into()),
            ],
            ..SurveyLog::default()
        };
        let f = survey_figures(&lanes, &pattern, &rows, Some(&log), 2.0);
        // from t = 5 s: y = 5 to 10, and y = 4 within 2 m of the row at y = 5
        assert!(
            (f.lanes[0].within - 7.0 / 11.0).abs() < 1e-9,
            "{}",
            f.lanes[0].within
        );
        assert_eq!(f.xtrack_p99, Some(3.0));
    }

    #[test]
    fn time_at_the_surface_and_the_dead_reckoning_error_at_each_fix() {
        let rows: Vec<Row> = (0..100)
            .map(|k| {
                let t = k as f64;
                let depth = if (40..50).contains(&k) || k < 5 {
                    0.0
                } else {
                    4.0
                };
                row(t, t, 0.0, depth)
            })
            .collect();
        let log = SurveyLog {
            phases: vec![(90.0, "hold".into(), "at_surface".into())],
            fixes: vec![45.0],
            nav: vec![(39.0, Vec2::new(39.0, 2.0)), (45.0, Vec2::new(45.0, 0.0))],
            waypoint_index: None,
        };
        let f = survey_figures(&[], &[], &rows, Some(&log), 2.0);
        assert_eq!(f.time_at_surface, 10.0);
        assert_eq!(
            f.fixes,
            vec![Fix {
                t: 45.0,
                dr_error: Some(2.0)
            }]
        );
        // a front seat's fix a second while at the surface: one fix a surfacing, none before
        // the first dive
        let log = SurveyLog {
            fixes: vec![1.0, 2.0, 3.0, 45.0, 46.0, 47.0, 48.0],
            ..log
        };
        let f = survey_figures(&[], &[], &rows, Some(&log), 2.0);
        assert_eq!(f.fixes.len(), 1);
        assert_eq!(f.fixes[0].t, 45.0);
    }
}
