//! `mission-report mission.moos`: the outcome of a bench run, from uSimAUV's trajectory file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use mission_report::{
    BenchSetup, FleetSummary, plot, plot_fleet, read_sim_trajectory, read_trajectory, summarise,
    summarise_fleet,
};
use moos_lite::mission::Mission;

#[derive(Parser, Debug)]
#[command(
    name = "mission-report",
    version,
    about = "Summarise a bench mission (reached, time, minimum clearance, path length) and draw its map",
    long_about = "Reads the mission file's uSimAUV block (obstacle_file, trajectory_file, start_pos) and \
pGuideDCF block (waypoints, capture_radius), measures the run recorded in the trajectory file on the \
simulated truth, prints a summary, and writes the summary as JSON and the map as SVG.\n\n\
With several mission files (a fleet, one vehicle each), reports the fleet: each vehicle, the closest approach of every pair, one map with every path (fleet_summary.json, fleet.svg, fleet.png). --sim-trajectory adds the same measures of a `dcf-sim run` of the same scenario (its vehicles in the order of the mission files) to the table and its paths to the map.\n\n\
Exit code 0 when every way-point was reached without a collision, 1 otherwise, 2 on bad input."
)]
struct Args {
    /// The mission file; several for a fleet.
    #[arg(required = true, num_args = 1..)]
    missions: Vec<PathBuf>,
    /// A fleet: the trajectory CSV of `dcf-sim run` of the same scenario, to compare with.
    #[arg(long, value_name = "CSV")]
    sim_trajectory: Option<PathBuf>,
    /// Run name of the simulator's block.
    #[arg(long, default_value = "uSimAUV")]
    sim: String,
    /// Run name of the guidance's block.
    #[arg(long, default_value = "pGuideDCF")]
    guide: String,
    /// Where to write summary.json and path.svg (default: beside the trajectory file).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The mission's MCAP log (pLogMCAP's): a survey's phases, GPS fixes and the dead
    /// reckoning's error at each come from it.
    #[arg(long, value_name = "MCAP")]
    log: Option<PathBuf>,
    /// A survey lane's point counts as flown when the vehicle passed this close to it [m].
    #[arg(long, default_value_t = 2.0, value_name = "M")]
    xtrack_bound: f64,
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

fn print_fleet(f: &FleetSummary, sim: Option<&FleetSummary>) {
    println!(
        "{:<10} {:>8} {:>9} {:>9} {:>10} {:>8}   (MOOS s from its first row; m)",
        "vehicle", "reached", "moves at", "time", "clearance", "path"
    );
    let row = |src: &str, s: &mission_report::Summary| {
        println!(
            "{:<10} {:>8} {:>9} {:>9} {:>10} {:>8}   {src}",
            s.mission,
            if s.reached { "yes" } else { "NO" },
            opt(s.t_move, 1),
            opt(s.t_reach.zip(s.t_move).map(|(r, m)| r - m), 1),
            opt(s.min_clearance, 2),
            format!("{:.1}", s.path_length),
        )
    };
    for (i, s) in f.vehicles.iter().enumerate() {
        row(&f.source, s);
        if let Some(b) = sim
            && let Some(v) = b.vehicles.get(i)
        {
            row(&b.source, v);
        }
    }
    for x in std::iter::once(f).chain(sim) {
        let c = &x.separations[0];
        println!(
            "{:<10} all reached: {}, last arrival {} s after the first motion, min clearance {} m, closest pair {}-{} {:.2} m",
            x.source,
            if x.all_reached { "yes" } else { "NO" },
            opt(x.t_last_arrival, 1),
            opt(x.min_clearance, 2),
            c.between.0,
            c.between.1,
            c.distance
        );
    }
    println!("(time: from the vehicle's first motion to its arrival)");
}

fn run_fleet(args: &Args) -> Result<bool> {
    let mut fleet = Vec::new();
    for m in &args.missions {
        let mission = Mission::load(m)?;
        let setup = BenchSetup::from_mission(&mission, &args.sim, &args.guide)?;
        let rows = read_trajectory(&setup.trajectory_file)?;
        let name = m
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        fleet.push((name, setup, rows));
    }
    let f = summarise_fleet("bus", &fleet);
    let sim = match &args.sim_trajectory {
        None => None,
        Some(p) => {
            let tracks = read_sim_trajectory(p)?;
            if tracks.len() != fleet.len() {
                anyhow::bail!(
                    "{}: {} vehicles, but {} mission files",
                    p.display(),
                    tracks.len(),
                    fleet.len()
                );
            }
            let sim_fleet: Vec<_> = fleet
                .iter()
                .zip(&tracks)
                .map(|((n, setup, _), (sn, rows))| {
                    (format!("{n}/{sn}"), setup.clone(), rows.clone())
                })
                .collect();
            let mut s = summarise_fleet("dcf-sim", &sim_fleet);
            for v in &mut s.vehicles {
                v.mission = v.mission.split('/').next().unwrap_or_default().to_string();
            }
            Some((s, tracks))
        }
    };
    let out = args.out.clone().unwrap_or_else(|| {
        fleet[0]
            .1
            .trajectory_file
            .parent()
            .map(PathBuf::from)
            .unwrap_or_default()
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let json = out.join("fleet_summary.json");
    let doc = serde_json::json!({ "bus": f, "dcf_sim": sim.as_ref().map(|s| &s.0) });
    std::fs::write(&json, serde_json::to_string_pretty(&doc)? + "\n")?;
    let closest = &f.separations[0];
    let title = format!(
        "fleet of {}: {}, closest pair {:.2} m, min clearance {} m",
        fleet.len(),
        if f.all_reached {
            "all reached"
        } else {
            "NOT all reached"
        },
        closest.distance,
        opt(f.min_clearance, 2)
    );
    let (svg, png) = (out.join("fleet.svg"), out.join("fleet.png"));
    plot_fleet(
        &fleet,
        sim.as_ref().map(|s| s.1.as_slice()),
        &title,
        &svg,
        &png,
    )?;
    print_fleet(&f, sim.as_ref().map(|s| &s.0));
    println!("summary    {}", json.display());
    println!("plot       {} (and {})", svg.display(), png.display());
    Ok(f.all_reached && !f.any_collided)
}

fn run(args: Args) -> Result<bool> {
    if args.missions.len() > 1 {
        return run_fleet(&args);
    }
    let mission_path = args.missions[0].clone();
    let mission = Mission::load(&mission_path)?;
    let setup = BenchSetup::from_mission(&mission, &args.sim, &args.guide)?;
    let rows = read_trajectory(&setup.trajectory_file)?;
    let name = mission_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut s = summarise(&name, &setup, &rows);
    let log = match &args.log {
        Some(p) => Some(mission_report::survey::SurveyLog::read(p)?),
        None => None,
    };
    let mut by_navigation = false;
    if setup.survey
        && let Some(l) = &log
        && l.phases.iter().any(|(_, p, _)| p == "hold")
    {
        // under water the truth is off the navigation by the dead reckoning's error: a
        // survey's way-points count as the guidance reached them, by its navigation
        s.reached = true;
        s.waypoints_reached = l
            .waypoint_index
            .map_or(s.waypoints, |i| (i as usize).min(s.waypoints));
        by_navigation = true;
    }
    // (a survey's figures for a survey: a dive along a list of legs has phases too, but no
    // lanes to cover)
    if setup.survey {
        s.survey = Some(mission_report::survey::survey_figures(
            &setup.lanes,
            &setup.waypoints,
            &rows,
            log.as_ref(),
            args.xtrack_bound,
        ));
    }
    let out = args.out.unwrap_or_else(|| {
        setup
            .trajectory_file
            .parent()
            .map(PathBuf::from)
            .unwrap_or_default()
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let json = out.join("summary.json");
    std::fs::write(&json, serde_json::to_string_pretty(&s)? + "\n")?;
    let svg = out.join("path.svg");
    let title = format!(
        "{name}: {} in {} s, min clearance {} m",
        if s.reached { "reached" } else { "NOT reached" },
        s.t_reach
            .map(|t| format!("{t:.1}"))
            .unwrap_or_else(|| "-".into()),
        s.min_clearance
            .map(|c| format!("{c:.2}"))
            .unwrap_or_else(|| "-".into())
    );
    std::fs::write(&svg, plot(&setup, &rows, &title))?;
    let png = out.join("path.png");
    mission_report::plot_png(&setup, &rows, &title, &png)?;
    let depth_plot = if mission_report::dived(&rows) {
        let phases: Vec<(f64, String)> = log
            .iter()
            .flat_map(|l| l.phases.iter().map(|(t, p, _)| (*t, p.clone())))
            .collect();
        let profile = mission_report::depth_profile(&setup, &rows, &phases);
        let title = format!(
            "{name}: depth to {:.1} m, least altitude {}",
            s.max_depth,
            s.min_altitude
                .map_or("unknown".into(), |a| format!("{a:.2} m"))
        );
        let (dsvg, dpng) = (out.join("depth.svg"), out.join("depth.png"));
        std::fs::write(
            &dsvg,
            dcf_sim::depth_plot::depth_profile_svg(&profile, &title),
        )?;
        dcf_sim::depth_plot::depth_profile_png(&profile, &title, &dpng)?;
        Some((dsvg, dpng))
    } else {
        None
    };
    println!("mission   {name}");
    println!(
        "reached   {} ({} of {} way-points{})",
        if s.reached { "yes" } else { "NO" },
        s.waypoints_reached,
        s.waypoints,
        if by_navigation {
            ", as the guidance reached them by its navigation: the survey ended in hold"
        } else {
            ""
        }
    );
    println!(
        "time      {}",
        s.t_reach
            .map(|t| format!("{t:.1} s (MOOS time)"))
            .unwrap_or_else(|| "-".into())
    );
    println!(
        "clearance {}{}",
        s.min_clearance
            .map(|c| format!("{c:.2} m (minimum, to any obstacle)"))
            .unwrap_or_else(|| "- (no obstacles)".into()),
        if s.collided { "  COLLISION" } else { "" }
    );
    println!(
        "path      {:.1} m, max speed {:.2} m/s, {} samples over {:.1} s",
        s.path_length, s.max_speed, s.rows, s.duration
    );
    if s.max_depth > 0.05 {
        let m = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.2} m"));
        println!(
            "depth     to {:.1} m; tracking error p50 {}, p99 {}; least altitude {}",
            s.max_depth,
            m(s.depth_error_p50),
            m(s.depth_error_p99),
            m(s.min_altitude)
        );
        if s.altitude_error_p50.is_some() {
            println!(
                "altitude  off its goal p50 {}, p99 {}",
                m(s.altitude_error_p50),
                m(s.altitude_error_p99)
            );
        }
    }
    if let Some(v) = &s.survey {
        let m = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.2} m"));
        let worst = v
            .lanes
            .iter()
            .map(|l| l.within)
            .fold(f64::INFINITY, f64::min);
        println!(
            "survey    coverage {:.1} % of {} lanes within {} m (the least {:.0} %); off the pattern p50 {}, p99 {}",
            100.0 * v.coverage,
            v.lanes.len(),
            v.xtrack_bound,
            if worst.is_finite() {
                100.0 * worst
            } else {
                0.0
            },
            m(v.xtrack_p50),
            m(v.xtrack_p99)
        );
        let errors: Vec<String> = v
            .fixes
            .iter()
            .map(|f| f.dr_error.map_or("-".into(), |e| format!("{e:.2}")))
            .collect();
        println!(
            "surface   {:.1} s at the surface; {} GPS fixes, the DR error before each [m]: {}",
            v.time_at_surface,
            v.fixes.len(),
            if errors.is_empty() {
                "-".to_string()
            } else {
                errors.join(", ")
            }
        );
        if !v.phases.is_empty() {
            let t0 = v.phases[0].0;
            let list: Vec<String> = v
                .phases
                .iter()
                .map(|(t, p, r)| format!("{p}@{:.0}s({r})", t - t0))
                .collect();
            println!("phases    {}", list.join(" "));
        }
    }
    println!("summary   {}", json.display());
    println!("plot      {} (and {})", svg.display(), png.display());
    if let Some((dsvg, dpng)) = depth_plot {
        println!("profile   {} (and {})", dsvg.display(), dpng.display());
    }
    Ok(s.reached && !s.collided)
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("mission-report: {}", moos_lite::app::error_text(e.as_ref()));
            ExitCode::from(2)
        }
    }
}
