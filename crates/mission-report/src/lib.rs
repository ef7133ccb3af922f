//! The outcome of a bench mission, measured on the simulated truth: uSimAUV's trajectory file
//! (`t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance[,depth,altitude,depth_cmd,pitch_deg]`),
//! the obstacle file and the way-points of the mission's pGuideDCF block. The measures are
//! those of the batch simulator (reached, time, minimum clearance, path length), so bench and
//! batch runs compare; under water also the depth tracking and the least altitude, and a
//! depth profile beside the map.

pub mod survey;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use dcf::Vec2;
use dcf_moos::LabeledObstacle;
use moos_lite::mission::Mission;
use serde::Serialize;

/// One row of the trajectory file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub t: f64,
    pub p: Vec2,
    pub heading_deg: f64,
    pub speed: f64,
    /// \[m, positive down\]; 0 in a file without the water column's columns.
    pub depth: f64,
    /// \[m\] above the seabed or a rock's top, where known.
    pub altitude: Option<f64>,
    /// \[m\]: the depth commanded, where the file has it.
    pub depth_cmd: Option<f64>,
}

/// What the report needs from the mission file.
#[derive(Debug, Clone)]
pub struct BenchSetup {
    pub obstacles: Vec<LabeledObstacle>,
    pub waypoints: Vec<Vec2>,
    /// What the vertical channel holds on the way to each way-point (None: no depth).
    pub goals: Vec<Option<dcf::DepthGoal>>,
    pub capture_radius: f64,
    pub trajectory_file: PathBuf,
    pub start_heading_deg: f64,
    /// The survey's lanes (a lawnmower's lanes; every leg of another list).
    pub lanes: Vec<(Vec2, Vec2)>,
    /// The guidance's block says it flies a survey (a pattern, a return point, periodic
    /// surfacing or lanes flown as lines).
    pub survey: bool,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    pub mission: String,
    pub reached: bool,
    pub waypoints_reached: usize,
    pub waypoints: usize,
    /// MOOS seconds from the first row to the arrival at the last way-point.
    pub t_reach: Option<f64>,
    /// MOOS seconds from the first row to the first motion (speed over 1 cm/s).
    pub t_move: Option<f64>,
    pub duration: f64,
    pub collided: bool,
    pub min_clearance: Option<f64>,
    pub path_length: f64,
    pub max_speed: f64,
    pub rows: usize,
    /// The depth tracking: |depth − commanded depth| over the rows from the first time the
    /// vehicle came within 0.5 m of its command to the last one that commanded a depth below
    /// the surface, its median and 99th percentile \[m\] (None: no dive).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_error_p50: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_error_p99: Option<f64>,
    /// At an altitude goal: |altitude − goal| over the same rows, median and 99th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub altitude_error_p50: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub altitude_error_p99: Option<f64>,
    /// The deepest the vehicle went \[m\].
    pub max_depth: f64,
    /// The least altitude \[m\] (None: the seabed not known).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_altitude: Option<f64>,
    /// A survey's figures (docs/survey.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub survey: Option<survey::SurveyFigures>,
}

/// A path of the mission's blocks: relative to the mission file's folder, with `..` folded
/// so that it reads well in messages.
fn block_path(mission: &Mission, value: &str) -> PathBuf {
    let p = PathBuf::from(value);
    let joined = if p.is_absolute() {
        p
    } else {
        mission.path.parent().unwrap_or(Path::new(".")).join(p)
    };
    let mut out = PathBuf::new();
    for c in joined.components() {
        match c {
            std::path::Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

impl BenchSetup {
    /// Reads the uSimAUV block (`obstacle_file`, `trajectory_file`, `start_pos`) and the
    /// pGuideDCF block (`waypoints`, `capture_radius`) of a mission, by their run names.
    pub fn from_mission(mission: &Mission, sim_name: &str, guide_name: &str) -> Result<BenchSetup> {
        let sim = mission.require_block(sim_name)?;
        let guide = mission.require_block(guide_name)?;
        let obstacles = match sim.get_str("obstacle_file") {
            Some(f) => dcf_moos::load_obstacles(&block_path(mission, f))?,
            None => Vec::new(),
        };
        let traj = sim.get_str("trajectory_file").with_context(|| {
            format!(
                "{}: ProcessConfig = {sim_name} has no trajectory_file to report on",
                mission.path.display()
            )
        })?;
        let wp = guide.get("waypoints").with_context(|| {
            format!(
                "{}: ProcessConfig = {guide_name} has no waypoints",
                mission.path.display()
            )
        })?;
        let list = dcf_moos::waypoints::parse_waypoints(&wp.value)
            .map_err(|e| anyhow::anyhow!("{}: waypoints: {e}", wp.at))?;
        let lanes: Vec<(Vec2, Vec2)> = if list.lanes {
            list.points.chunks_exact(2).map(|w| (w[0], w[1])).collect()
        } else {
            list.points.windows(2).map(|w| (w[0], w[1])).collect()
        };
        let survey = list.lanes
            || [
                "return_point",
                "surface_period",
                "max_dr_error",
                "lead",
                "time_limit",
            ]
            .iter()
            // a key that says a survey: set, and not to its "off" (0, none), as the vehicle's
            // configuration leaves them on a plain leg
            .any(|k| {
                guide.get_str(k).is_some_and(|v| {
                    let v = v.trim();
                    !(v.eq_ignore_ascii_case("none") || v.parse::<f64>().is_ok_and(|x| x == 0.0))
                })
            });
        let (waypoints, goals) = (list.points, list.goals);
        let heading = sim
            .get_str("start_pos")
            .and_then(|s| moos_lite::ivp::parse_kv(s).ok())
            .and_then(|kv| {
                kv.into_iter()
                    .find(|(k, _)| k.eq_ignore_ascii_case("heading"))
            })
            .and_then(|(_, v)| v.parse().ok())
            .unwrap_or(0.0);
        Ok(BenchSetup {
            obstacles,
            waypoints,
            goals,
            capture_radius: guide.get_f64("capture_radius")?.unwrap_or(1.0),
            trajectory_file: block_path(mission, traj),
            start_heading_deg: heading,
            lanes,
            survey,
        })
    }
}

/// Reads a trajectory file, skipping a final partial line (a killed writer). The water
/// column's columns are read by name where the file has them.
pub fn read_trajectory(path: &Path) -> Result<Vec<Row>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut rows = Vec::new();
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if !header.starts_with("t,x,y") {
        bail!(
            "{}: not a uSimAUV trajectory file (header `{header}`)",
            path.display()
        );
    }
    let col = |name: &str| header.split(',').position(|h| h == name);
    let (c_depth, c_alt, c_cmd) = (col("depth"), col("altitude"), col("depth_cmd"));
    let n_lines = text.lines().count();
    for (i, line) in lines.enumerate() {
        let f: Vec<f64> = line
            .split(',')
            .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        if f.len() < 5 || f[..5].iter().any(|v| !v.is_finite()) {
            if i + 2 == n_lines {
                break; // the last line, cut by a kill
            }
            bail!("{}:{}: malformed row `{line}`", path.display(), i + 2);
        }
        let at = |c: Option<usize>| c.and_then(|c| f.get(c).copied()).filter(|v| v.is_finite());
        rows.push(Row {
            t: f[0],
            p: Vec2::new(f[1], f[2]),
            heading_deg: f[3],
            speed: f[4],
            depth: at(c_depth).unwrap_or(0.0),
            altitude: at(c_alt),
            depth_cmd: at(c_cmd),
        });
    }
    if rows.is_empty() {
        bail!("{}: no rows", path.display());
    }
    Ok(rows)
}

/// The `q`-quantile of `v` (sorted in place), nearest rank.
fn quantile(v: &mut [f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[k])
}

/// A run's holding rows: from the first time the vehicle came within 0.5 m of its command
/// to the last one that commanded a depth below the surface.
/// The stretches of a run that hold a depth below the surface: each run of rows commanding a
/// depth below it, from its first row where `settled` holds (a survey's surfacings for a fix
/// end one stretch and begin the next).
fn holding(rows: &[Row], settled: impl Fn(&Row) -> bool) -> Vec<&[Row]> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < rows.len() {
        let below = |r: &Row| r.depth_cmd.is_some_and(|c| c > 0.0);
        if !below(&rows[i]) {
            i += 1;
            continue;
        }
        let end = rows[i..]
            .iter()
            .position(|r| !below(r))
            .map_or(rows.len(), |n| i + n);
        if let Some(a) = rows[i..end].iter().position(&settled) {
            out.push(&rows[i + a..end]);
        }
        i = end;
    }
    out
}

/// The depth errors of a run's holding rows ([`Summary::depth_error_p50`]).
fn depth_errors(rows: &[Row]) -> Vec<f64> {
    holding(rows, |r| {
        r.depth_cmd.is_some_and(|c| (r.depth - c).abs() <= 0.5)
    })
    .into_iter()
    .flatten()
    .filter_map(|r| r.depth_cmd.map(|c| (r.depth - c).abs()))
    .collect()
}

/// The altitude errors against `goal` \[m\] over the holding rows, each stretch from its
/// first row within 0.5 m of the goal.
fn altitude_errors(rows: &[Row], goal: f64) -> Vec<f64> {
    holding(rows, |r| {
        r.altitude.is_some_and(|a| (a - goal).abs() <= 0.5)
    })
    .into_iter()
    .flatten()
    .filter_map(|r| r.altitude.map(|a| (a - goal).abs()))
    .collect()
}

/// The measures of a run.
pub fn summarise(name: &str, setup: &BenchSetup, rows: &[Row]) -> Summary {
    let t0 = rows[0].t;
    let mut next = 0;
    let mut t_reach = None;
    let mut length = 0.0;
    let mut min_clear = f64::INFINITY;
    let mut max_speed: f64 = 0.0;
    for (i, r) in rows.iter().enumerate() {
        if i > 0 {
            length += (r.p - rows[i - 1].p).norm();
        }
        max_speed = max_speed.max(r.speed);
        for o in &setup.obstacles {
            let h = o.obstacle.signed_distance(r.p);
            min_clear = min_clear.min(dcf::column::column_clearance(h, o.top_depth, r.depth));
        }
        if next < setup.waypoints.len()
            && (r.p - setup.waypoints[next]).norm() <= setup.capture_radius
        {
            next += 1;
            if next == setup.waypoints.len() {
                t_reach = Some(r.t - t0);
            }
        }
    }
    let min_clearance = min_clear.is_finite().then_some(min_clear);
    let t_move = rows.iter().find(|r| r.speed > 0.01).map(|r| r.t - t0);
    let mut errors = depth_errors(rows);
    let altitude_goal = setup.goals.iter().find_map(|g| match g {
        Some(dcf::DepthGoal::Altitude(a)) => Some(*a),
        _ => None,
    });
    let mut alt_errors = altitude_goal.map_or(Vec::new(), |a| altitude_errors(rows, a));
    let min_altitude = rows
        .iter()
        .filter_map(|r| r.altitude)
        .fold(None, |m: Option<f64>, a| Some(m.map_or(a, |m| m.min(a))));
    Summary {
        mission: name.to_string(),
        reached: next == setup.waypoints.len(),
        waypoints_reached: next,
        waypoints: setup.waypoints.len(),
        t_reach,
        t_move,
        duration: rows[rows.len() - 1].t - t0,
        collided: min_clearance.is_some_and(|c| c < 0.0) || min_altitude.is_some_and(|a| a <= 0.0),
        min_clearance,
        path_length: length,
        max_speed,
        rows: rows.len(),
        depth_error_p50: quantile(&mut errors, 0.5),
        depth_error_p99: quantile(&mut errors, 0.99),
        altitude_error_p50: quantile(&mut alt_errors, 0.5),
        altitude_error_p99: quantile(&mut alt_errors, 0.99),
        max_depth: rows.iter().map(|r| r.depth).fold(0.0, f64::max),
        min_altitude,
        survey: None,
    }
}

fn scenario(setup: &BenchSetup, rows: &[Row], title: &str) -> dcf_sim::scenario::Scenario {
    dcf_sim::scenario::Scenario {
        name: Some(title.to_string()),
        profile: dcf::Profile::Robust,
        dt: None,
        t_max: None,
        obstacles: setup
            .obstacles
            .iter()
            .map(|o| dcf_sim::scenario::ObstacleSpec {
                obstacle: o.obstacle.clone(),
                label: Some(o.label.clone()),
                top_depth: o.top_depth,
            })
            .collect(),
        vehicles: vec![dcf_sim::scenario::VehicleSpec {
            name: Some("vehicle".into()),
            start: rows[0].p,
            heading_deg: setup.start_heading_deg,
            waypoints: setup.waypoints.clone(),
            depth_goal: None,
            start_depth: 0.0,
        }],
        settings: Vec::new(),
        sweep: None,
        seabed: None,
    }
}

/// The map: obstacles, way-points and the path, as SVG.
pub fn plot(setup: &BenchSetup, rows: &[Row], title: &str) -> String {
    let path: Vec<Vec2> = rows.iter().map(|r| r.p).collect();
    dcf_sim::plot::plot_svg(
        &scenario(setup, rows, title),
        &[vec![path]],
        title,
        &["path".to_string()],
    )
}

/// The same map as a PNG file, with its title and legend.
pub fn plot_png(setup: &BenchSetup, rows: &[Row], title: &str, file: &Path) -> Result<()> {
    let path: Vec<Vec2> = rows.iter().map(|r| r.p).collect();
    dcf_sim::plot::plot_png_titled(
        &scenario(setup, rows, title),
        &[vec![path]],
        title,
        &["path".to_string()],
        file,
    )
}

/// The closest two vehicles came: each sample of one paired with the other's sample nearest in
/// time (all on one clock).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Separation {
    pub distance: f64,
    pub between: (String, String),
    /// When, on the first one's clock, from its first row.
    pub at: f64,
}

/// The closest approach of every pair of vehicles, the least first.
pub fn separations(tracks: &[(String, Vec<Row>)]) -> Vec<Separation> {
    let mut out = Vec::new();
    for i in 0..tracks.len() {
        for j in i + 1..tracks.len() {
            let ((a, ra), (b, rb)) = (&tracks[i], &tracks[j]);
            let mut k = 0;
            let mut best = (f64::INFINITY, 0.0);
            for r in ra {
                while k + 1 < rb.len() && (rb[k + 1].t - r.t).abs() <= (rb[k].t - r.t).abs() {
                    k += 1;
                }
                let d = (r.p - rb[k].p).norm();
                if d < best.0 {
                    best = (d, r.t - ra[0].t);
                }
            }
            out.push(Separation {
                distance: best.0,
                between: (a.clone(), b.clone()),
                at: best.1,
            });
        }
    }
    out.sort_by(|x, y| x.distance.total_cmp(&y.distance));
    out
}

/// A fleet's outcome: each vehicle's summary and how close they came to one another.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FleetSummary {
    pub source: String,
    pub all_reached: bool,
    pub any_collided: bool,
    /// The last arrival, in MOOS seconds from the first motion of any vehicle.
    pub t_last_arrival: Option<f64>,
    pub min_clearance: Option<f64>,
    pub vehicles: Vec<Summary>,
    /// Every pair, the closest first.
    pub separations: Vec<Separation>,
}

/// Summarises a fleet: one (name, setup, rows) per vehicle.
pub fn summarise_fleet(source: &str, fleet: &[(String, BenchSetup, Vec<Row>)]) -> FleetSummary {
    let vehicles: Vec<Summary> = fleet
        .iter()
        .map(|(n, setup, rows)| summarise(n, setup, rows))
        .collect();
    let first_motion = fleet
        .iter()
        .zip(&vehicles)
        .filter_map(|((_, _, rows), s)| s.t_move.map(|t| rows[0].t + t))
        .fold(f64::INFINITY, f64::min);
    let t_last_arrival = fleet
        .iter()
        .zip(&vehicles)
        .map(|((_, _, rows), s)| s.t_reach.map(|t| rows[0].t + t - first_motion))
        .try_fold(f64::NEG_INFINITY, |m, t| t.map(|t| m.max(t)));
    let tracks: Vec<(String, Vec<Row>)> = fleet
        .iter()
        .map(|(n, _, rows)| (n.clone(), rows.clone()))
        .collect();
    FleetSummary {
        source: source.to_string(),
        all_reached: vehicles.iter().all(|s| s.reached),
        any_collided: vehicles.iter().any(|s| s.collided),
        t_last_arrival,
        min_clearance: vehicles
            .iter()
            .filter_map(|s| s.min_clearance)
            .reduce(f64::min),
        vehicles,
        separations: separations(&tracks),
    }
}

/// Reads the trajectory CSV `dcf-sim run` writes (`run,vehicle,t,x,y,heading_deg,speed,...`):
/// each vehicle's rows of run 0, in the order they first appear.
pub fn read_sim_trajectory(path: &Path) -> Result<Vec<(String, Vec<Row>)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if !header.starts_with("run,vehicle,t,x,y,heading_deg,speed") {
        bail!(
            "{}: not a dcf-sim trajectory (header `{header}`)",
            path.display()
        );
    }
    let mut out: Vec<(String, Vec<Row>)> = Vec::new();
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
        let (Some(run), Some(t), Some(x), Some(y), Some(h), Some(v)) =
            (num(0), num(2), num(3), num(4), num(5), num(6))
        else {
            bail!("{}:{}: malformed row `{line}`", path.display(), i + 2);
        };
        if run != 0.0 {
            continue;
        }
        // the water column's columns, where dcf-sim wrote them (depth, altitude, depth_cmd)
        let row = Row {
            t,
            p: Vec2::new(x, y),
            heading_deg: h,
            speed: v,
            depth: num(8).unwrap_or(0.0),
            altitude: num(9),
            depth_cmd: num(10),
        };
        match out.iter_mut().find(|(n, _)| n == f[1]) {
            Some((_, rows)) => rows.push(row),
            None => out.push((f[1].to_string(), vec![row])),
        }
    }
    if out.is_empty() {
        bail!("{}: no rows of run 0", path.display());
    }
    Ok(out)
}

fn fleet_scenario(
    fleet: &[(String, BenchSetup, Vec<Row>)],
    title: &str,
) -> dcf_sim::scenario::Scenario {
    let mut scn = scenario(&fleet[0].1, &fleet[0].2, title);
    scn.vehicles = fleet
        .iter()
        .map(|(n, setup, rows)| dcf_sim::scenario::VehicleSpec {
            name: Some(n.clone()),
            start: rows[0].p,
            heading_deg: setup.start_heading_deg,
            waypoints: setup.waypoints.clone(),
            depth_goal: None,
            start_depth: 0.0,
        })
        .collect();
    scn
}

/// The fleet's map, every path, as SVG and PNG: the bus run, and beside it (when given) the
/// batch simulator's paths of the same scenario.
pub fn plot_fleet(
    fleet: &[(String, BenchSetup, Vec<Row>)],
    sim: Option<&[(String, Vec<Row>)]>,
    title: &str,
    svg: &Path,
    png: &Path,
) -> Result<()> {
    let scn = fleet_scenario(fleet, title);
    let mut paths = vec![
        fleet
            .iter()
            .map(|(_, _, rows)| rows.iter().map(|r| r.p).collect())
            .collect::<Vec<Vec<Vec2>>>(),
    ];
    let mut runs = vec!["on the buses".to_string()];
    if let Some(sim) = sim {
        // dcf-sim's vehicles come in the order of the mission files, so each keeps its colour
        paths.push(
            sim.iter()
                .map(|(_, rows)| rows.iter().map(|r| r.p).collect())
                .collect(),
        );
        runs.push("dcf-sim".to_string());
    }
    let vehicles: Vec<String> = fleet.iter().map(|(n, _, _)| n.clone()).collect();
    let legend = dcf_sim::plot::Legend::VehiclesByRun {
        vehicles: &vehicles,
        runs: &runs,
    };
    std::fs::write(
        svg,
        dcf_sim::plot::plot_svg_with(&scn, &paths, title, legend),
    )
    .with_context(|| format!("cannot write {}", svg.display()))?;
    dcf_sim::plot::plot_png_with(&scn, &paths, title, legend, png)
}

/// Whether a run went below the surface (its depth profile is worth drawing).
pub fn dived(rows: &[Row]) -> bool {
    rows.iter().any(|r| r.depth > 0.05)
}

/// The depth profile of a run: depth, command and seabed against time, with the tops of the
/// rocks it passed over or within 3 m of.
/// `phases` are pGuideDCF's DCF_PHASE posts (MOOS time, phase), drawn as a strip above it.
pub fn depth_profile(
    setup: &BenchSetup,
    rows: &[Row],
    phases: &[(f64, String)],
) -> dcf_sim::depth_plot::DepthProfile {
    let t0 = rows[0].t;
    let samples: Vec<(f64, Vec2)> = rows.iter().map(|r| (r.t - t0, r.p)).collect();
    let rocks: Vec<(String, &dcf::Obstacle, f64)> = setup
        .obstacles
        .iter()
        .filter_map(|o| o.top_depth.map(|t| (o.label.clone(), &o.obstacle, t)))
        .collect();
    dcf_sim::depth_plot::DepthProfile {
        t: samples.iter().map(|s| s.0).collect(),
        depth: rows.iter().map(|r| r.depth).collect(),
        depth_cmd: rows.iter().map(|r| r.depth_cmd).collect(),
        seabed: rows
            .iter()
            .map(|r| r.altitude.map(|a| r.depth + a))
            .collect(),
        tops: dcf_sim::depth_plot::passed_tops(&samples, &rocks, 3.0),
        phases: phases.iter().map(|(t, p)| (t - t0, p.clone())).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> BenchSetup {
        let obstacles =
            dcf_moos::parse_obstacles("circle = x=5,y=3,radius=1,label=r\n", Path::new("o.txt"))
                .unwrap();
        BenchSetup {
            obstacles,
            waypoints: vec![Vec2::new(5.0, 0.0), Vec2::new(10.0, 0.0)],
            goals: vec![None, None],
            capture_radius: 1.0,
            trajectory_file: PathBuf::new(),
            start_heading_deg: 90.0,
            lanes: vec![],
            survey: false,
        }
    }

    fn rows(xs: &[f64]) -> Vec<Row> {
        xs.iter()
            .enumerate()
            .map(|(i, &x)| Row {
                t: 100.0 + i as f64,
                p: Vec2::new(x, 0.0),
                heading_deg: 90.0,
                speed: 1.0,
                depth: 0.0,
                altitude: None,
                depth_cmd: None,
            })
            .collect()
    }

    #[test]
    fn measures_a_run() {
        let s = summarise("m", &setup(), &rows(&[0.0, 2.0, 5.0, 7.0, 9.5, 10.0]));
        assert!(s.reached);
        assert_eq!(s.waypoints_reached, 2);
        assert_eq!(s.t_reach, Some(4.0));
        assert!((s.path_length - 10.0).abs() < 1e-12);
        assert!((s.min_clearance.unwrap() - 2.0).abs() < 1e-12);
        assert!(!s.collided);
        let s = summarise("m", &setup(), &rows(&[0.0, 2.0, 3.0]));
        assert!(!s.reached);
        assert_eq!(s.t_reach, None);
    }

    #[test]
    fn separations_pair_samples_by_time() {
        let a = rows(&[0.0, 1.0, 2.0, 3.0]);
        // b goes the other way on the same clock: closest at t = 101.5 (between samples)
        let b: Vec<Row> = rows(&[3.0, 2.0, 1.0, 0.0])
            .into_iter()
            .map(|mut r| {
                r.p.y = 1.0;
                r
            })
            .collect();
        let s = separations(&[("a".into(), a.clone()), ("b".into(), b.clone())]);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].between, ("a".to_string(), "b".to_string()));
        assert!((s[0].distance - 2f64.sqrt()).abs() < 1e-12, "{:?}", s[0]);
        let f = summarise_fleet("bus", &[("a".into(), setup(), a), ("b".into(), setup(), b)]);
        assert!(!f.all_reached);
        assert_eq!(f.t_last_arrival, None);
        assert_eq!(f.separations.len(), 1);
    }

    #[test]
    fn reads_dcf_sims_trajectory_by_vehicle() {
        let dir = scratch::Scratch::new("mission-report-sim");
        let f = dir.join("t.csv");
        std::fs::write(
            &f,
            "run,vehicle,t,x,y,heading_deg,speed,yaw_rate_deg_s\n\
             0,west,0.0,2.0,29.0,90.0,0.0,0.0\n0,east,0.0,58.0,27.0,270.0,0.0,0.0\n\
             0,west,0.1,2.1,29.0,90.0,1.0,0.0\n1,west,0.0,9.0,9.0,90.0,0.0,0.0\n",
        )
        .unwrap();
        let t = read_sim_trajectory(&f).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!((t[0].0.as_str(), t[0].1.len()), ("west", 2));
        assert_eq!((t[1].0.as_str(), t[1].1.len()), ("east", 1));
        assert_eq!(t[0].1[1].p, Vec2::new(2.1, 29.0));
        std::fs::write(&f, "t,x,y\n").unwrap();
        assert!(read_sim_trajectory(&f).is_err());
        std::fs::write(
            &f,
            "run,vehicle,t,x,y,heading_deg,speed\n0,west,zero,1,1,0,0\n",
        )
        .unwrap();
        assert!(read_sim_trajectory(&f).is_err());
    }

    #[test]
    fn way_points_count_in_order() {
        // Passing the second way-point before the first does not count it.
        let s = summarise("m", &setup(), &rows(&[10.0, 7.0, 5.0]));
        assert_eq!(s.waypoints_reached, 1);
    }

    #[test]
    fn trajectory_file_with_a_cut_last_line() {
        let dir = scratch::Scratch::new("mission-report");
        let f = dir.join("t.csv");
        std::fs::write(&f, "t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance\n1,0,0,90,0,0,3\n2,1,0,90,1,0,2\n3,2,").unwrap();
        assert_eq!(read_trajectory(&f).unwrap().len(), 2);
        std::fs::write(&f, "t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance\n1,0,0,90,0,0,3\nbad\n2,1,0,90,1,0,2\n").unwrap();
        assert!(read_trajectory(&f).is_err());
        std::fs::write(&f, "nope\n").unwrap();
        assert!(read_trajectory(&f).is_err());
    }
}
