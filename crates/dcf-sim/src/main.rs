//! `dcf-sim`: batch simulation of DCF scenarios without the bus.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use dcf::Profile;
use dcf_sim::batch::{BatchOptions, run_batch};
use dcf_sim::plot::{legend_labels, plot_svg};
use dcf_sim::scenario::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "dcf-sim",
    version,
    about = "Batch simulation of DCF guidance scenarios"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum ProfileArg {
    Paper,
    Robust,
}

impl From<ProfileArg> for Profile {
    fn from(p: ProfileArg) -> Self {
        match p {
            ProfileArg::Paper => Profile::Paper,
            ProfileArg::Robust => Profile::Robust,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum FamilyArg {
    Classic,
    Dense,
    Column,
    /// The water column with the rocks' tops drawn uniformly (a quarter to the surface).
    ColumnUniform,
}

impl From<FamilyArg> for dcf_sim::fields::Family {
    fn from(f: FamilyArg) -> Self {
        match f {
            FamilyArg::Classic => dcf_sim::fields::Family::Classic,
            FamilyArg::Dense => dcf_sim::fields::Family::Dense,
            FamilyArg::Column => dcf_sim::fields::Family::Column,
            FamilyArg::ColumnUniform => dcf_sim::fields::Family::ColumnUniform,
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario (every sweep value) and write its summary and trajectory.
    Run {
        /// Scenario file (shared/dcf/scenario.schema.json).
        scenario: PathBuf,
        /// Summary JSON output.
        #[arg(long)]
        summary: PathBuf,
        /// Trajectory CSV output.
        #[arg(long)]
        trajectory: PathBuf,
        /// Map plot of every run's path (.svg).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Override the scenario's profile.
        #[arg(long, value_enum)]
        profile: Option<ProfileArg>,
    },
    /// Regenerate the paper study (mission/paper/*.json) into OUT/paper-reproduction.md and OUT/figures/.
    PaperStudy {
        /// Directory of the study's scenarios.
        #[arg(long, default_value = "mission/paper")]
        missions: PathBuf,
        /// Output directory (docs/).
        #[arg(long, default_value = "docs")]
        out: PathBuf,
    },
    /// The figures of docs/guidance.md (into OUT/figures/) and the field statistics.
    GuidanceFigures {
        #[arg(long, default_value = "docs")]
        out: PathBuf,
        #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
        fields: Vec<usize>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Writes generated fields for runs on the bus: FIELD-I.txt (uSimAUV's obstacle file) and
    /// FIELD-I.json (start, heading, way-point, obstacles, solvability, lower bound, and with
    /// --current the least time in that steady current).
    Field {
        #[arg(long, value_enum, default_value = "classic")]
        family: FamilyArg,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The first field's index.
        #[arg(long, default_value_t = 0)]
        first: usize,
        #[arg(long, default_value_t = 1)]
        count: usize,
        /// The margin of the solvability test (at margin + 0.5 m) and the lower bound [m].
        #[arg(long, default_value_t = 1.0)]
        margin: f64,
        /// A steady water current, east and north [m/s]: each field's JSON also gives the least
        /// time to its way-point from rest in it (t_current_bound).
        #[arg(long, value_delimiter = ',', value_name = "EAST,NORTH")]
        current: Vec<f64>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Success rate and collisions on seeded random cluttered fields.
    Fields {
        #[arg(long, default_value_t = 300)]
        count: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_enum, default_value = "robust")]
        profile: ProfileArg,
        /// Write maps (SVG and PNG) and trajectories (CSV) of some fields' paths into this directory.
        #[arg(long)]
        plot_dir: Option<PathBuf>,
        /// Which fields to plot (default: the failed ones).
        #[arg(long, value_delimiter = ',')]
        plot: Vec<usize>,
        /// The guidance margin [m] (default: the profile's, 1 m); fields count when solvable at
        /// margin + 0.5 m.
        #[arg(long)]
        margin: Option<f64>,
        /// Skip each field's lower bound (t_reach / t_lower_bound) to save its time.
        #[arg(long)]
        no_lower_bound: bool,
        /// A water current, east and north [m/s], e.g. --current 0.2,0.
        #[arg(long, value_delimiter = ',', value_name = "EAST,NORTH")]
        current: Vec<f64>,
        /// The current's slow random variation, its standard deviation per axis [m/s]
        /// (correlation time 60 s).
        #[arg(long, default_value_t = 0.0)]
        current_sigma: f64,
        /// Navigation noise: position sigma [m] and heading sigma [deg], e.g. --nav-noise 0.3,1.
        #[arg(long, value_delimiter = ',', value_name = "METRES,DEGREES")]
        nav_noise: Vec<f64>,
        /// Sonar noise: range sigma [m], the probability of missing an obstacle in a sweep, and
        /// false contacts per second (circles of 0.5 m), e.g. --sonar-noise 0.2,0.1,0.5. The
        /// guidance then holds each contact for 1 s, as pGuideDCF holds uSimAUV's.
        #[arg(long, value_delimiter = ',', value_name = "METRES,PROB,RATE")]
        sonar_noise: Vec<f64>,
        /// The field generator: classic (10 to 22 obstacles) or dense (25 to 40, gaps down to
        /// 2.5 m).
        #[arg(long, value_enum, default_value = "classic")]
        family: FamilyArg,
        /// The heading interface: the vehicle follows the heading command with a heading loop
        /// of this gain [1/s], as uSimAUV's heading_control (default: yaw-rate commands).
        #[arg(long, value_name = "GAIN")]
        heading_gain: Option<f64>,
        /// With --heading-gain, command the chosen heading itself, without the feed-forward of
        /// the planned turn.
        #[arg(long, requires = "heading_gain")]
        no_feedforward: bool,
        /// Give the guidance every obstacle in advance (a map, as pHelmIvP is given them through
        /// pObstacleMgr): the robust law plans its way through them and still reacts to its sonar.
        #[arg(long)]
        given_map: bool,
        /// A vehicle steered by fins or a rudder, which turns only while it makes way: its whole
        /// yaw rate from this speed up, a share speed / steerage of it below [m/s].
        #[arg(long, value_name = "M_S")]
        steerage_speed: Option<f64>,
        /// The law's steerage_speed [m/s]: the least speed it turns at (default 0: it slows to
        /// turn on the spot, as the paper's vehicle can).
        #[arg(long, value_name = "M_S")]
        law_steerage_speed: Option<f64>,
        /// The water column: hold this depth [m] (the vehicle starts at the surface and dives).
        #[arg(long, value_name = "METRES", conflicts_with = "altitude")]
        depth: Option<f64>,
        /// The water column: hold this altitude above the seabed [m].
        #[arg(long, value_name = "METRES")]
        altitude: Option<f64>,
        /// Every rock counts at its full height (no depth band).
        #[arg(long)]
        full_height: bool,
        /// The R³ law (dcf::r3): rocks on the way with room over them are passed over.
        #[arg(long, conflicts_with = "full_height")]
        r3: bool,
    },
    /// The water column compared: on the column family (rocks with random tops over a sloping
    /// seabed with a shoal), the robust profile at a constant depth with every rock full
    /// height, the same with the depth band, the R³ profile (over a rock or round it), and at
    /// a constant altitude with the depth band;
    /// prints the table (success, collisions with rocks and the seabed, least altitude, arrival
    /// against the lower bound, depth-command activity).
    WaterColumn {
        #[arg(long, default_value_t = 1000)]
        count: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write the table as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Also check the R³ profile's 2D special case on the same fields: every rock made
        /// full height, the vehicle at the leg's depth, every step's horizontal commands
        /// compared with the 2D profile's, bit for bit.
        #[arg(long)]
        exactness: bool,
        /// The fields: `column` (half the rocks below the band at 4 m, a quarter to the surface,
        /// a quarter between 0.5 and 3.5 m) or `column-uniform` (a quarter to the surface, the
        /// rest with tops anywhere down to 1 m off the seabed).
        #[arg(long, value_enum, default_value = "column")]
        family: FamilyArg,
    },
}

fn progress_bar(total: usize) -> Option<ProgressBar> {
    if total < 2 || !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = ProgressBar::new(total as u64);
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    Some(pb)
}

fn write(path: &PathBuf, text: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

fn run(
    scenario: PathBuf,
    summary: PathBuf,
    trajectory: PathBuf,
    plot: Option<PathBuf>,
    profile: Option<ProfileArg>,
) -> Result<()> {
    let mut scn =
        Scenario::load(&scenario).with_context(|| format!("in scenario {}", scenario.display()))?;
    if scn.name.is_none() {
        scn.name = scenario
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
    }
    let profile = profile.map(Profile::from).unwrap_or(scn.profile);
    if let Some(p) = &plot {
        match p.extension().and_then(|e| e.to_str()) {
            Some("svg" | "png") => {}
            _ => bail!(
                "--plot {}: the file name must end in .svg or .png",
                p.display()
            ),
        }
    }
    let runs = scn.runs().len();
    let pb = progress_bar(runs);
    let res = run_batch(
        &scn,
        profile,
        BatchOptions {
            csv: true,
            csv_t_max: f64::INFINITY,
            paths: plot.is_some(),
        },
        |done, _| {
            if let Some(pb) = &pb {
                pb.set_position(done as u64);
            }
        },
    )
    .with_context(|| format!("simulating {}", scenario.display()))?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    write(&summary, &res.summary.to_json())?;
    write(&trajectory, &res.csv)?;
    if let Some(p) = plot {
        let title = format!(
            "{} ({} profile)",
            scn.name.as_deref().unwrap_or("scenario"),
            dcf_sim::batch::profile_name(profile)
        );
        if p.extension().and_then(|e| e.to_str()) == Some("png") {
            dcf_sim::plot::plot_png(&scn, &res.paths, &p)?;
        } else {
            write(
                &p,
                &plot_svg(&scn, &res.paths, &title, &legend_labels(&scn)),
            )?;
        }
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match dispatch(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dcf-sim: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Cmd::Run {
            scenario,
            summary,
            trajectory,
            plot,
            profile,
        } => run(scenario, summary, trajectory, plot, profile),
        Cmd::PaperStudy { missions, out } => dcf_sim::study::paper_study(&missions, &out),
        Cmd::GuidanceFigures { out, fields, seed } => {
            dcf_sim::guidance_figures::guidance_figures(&out, &fields, seed)
        }
        Cmd::Field {
            family,
            seed,
            first,
            count,
            margin,
            current,
            out,
        } => {
            let current = match current[..] {
                [] => None,
                [e, n] if e.is_finite() && n.is_finite() => Some(dcf::Vec2::new(e, n)),
                _ => anyhow::bail!("--current EAST,NORTH takes two numbers, got {current:?}"),
            };
            for i in first..first + count {
                let family: dcf_sim::fields::Family = family.into();
                let (file, json) = dcf_sim::fields::export_field(family, seed, i, margin, current);
                let name = format!("{}-{i}", family.name());
                write(&out.join(format!("{name}.txt")), &file)?;
                write(&out.join(format!("{name}.json")), &(json + "\n"))?;
            }
            Ok(())
        }
        Cmd::Fields {
            count,
            seed,
            profile,
            plot_dir,
            plot,
            margin,
            no_lower_bound,
            current,
            current_sigma,
            nav_noise,
            sonar_noise,
            family,
            heading_gain,
            no_feedforward,
            given_map,
            steerage_speed,
            law_steerage_speed,
            depth,
            altitude,
            full_height,
            r3,
        } => {
            for (name, v) in [("--depth", depth), ("--altitude", altitude)] {
                if let Some(v) = v.filter(|v| !(*v >= 0.0 && v.is_finite())) {
                    anyhow::bail!("{name} takes metres >= 0, got {v}");
                }
            }
            if let Some(k) = heading_gain.filter(|k| !(*k > 0.0 && k.is_finite())) {
                anyhow::bail!("--heading-gain must be a positive number of 1/s, got {k}");
            }
            for (name, v) in [
                ("--steerage-speed", steerage_speed),
                ("--law-steerage-speed", law_steerage_speed),
            ] {
                if let Some(v) = v.filter(|v| !(*v >= 0.0 && v.is_finite())) {
                    anyhow::bail!("{name} takes a speed >= 0 in m/s, got {v}");
                }
            }
            for (name, v) in [
                ("--current EAST,NORTH", &current),
                ("--nav-noise METRES,DEGREES", &nav_noise),
            ] {
                if !v.is_empty() && v.len() != 2 {
                    anyhow::bail!("{name} takes two numbers, got {v:?}");
                }
            }
            if !sonar_noise.is_empty() && sonar_noise.len() != 3 {
                anyhow::bail!(
                    "--sonar-noise METRES,PROB,RATE takes three numbers, got {sonar_noise:?}"
                );
            }
            if let Some(p) = sonar_noise.get(1).filter(|p| !(0.0..=1.0).contains(*p)) {
                anyhow::bail!(
                    "--sonar-noise: the probability of a miss must be in [0, 1], got {p}"
                );
            }
            if let Some(x) = sonar_noise.iter().find(|x| !(**x >= 0.0 && x.is_finite())) {
                anyhow::bail!("--sonar-noise takes numbers >= 0, got {x}");
            }
            let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
            let opts = dcf_sim::fields::FieldOptions {
                margin,
                lower_bound: !no_lower_bound,
                disturbance: auv_sim::DisturbanceParams {
                    current: dcf::Vec2::new(at(&current, 0), at(&current, 1)),
                    current_sigma,
                    position_sigma: at(&nav_noise, 0),
                    heading_sigma_deg: at(&nav_noise, 1),
                    sonar: auv_sim::SonarNoise {
                        range_sigma: at(&sonar_noise, 0),
                        miss_prob: at(&sonar_noise, 1),
                        false_rate: at(&sonar_noise, 2),
                        false_radius: 0.0,
                    },
                    seed: seed.wrapping_mul(1_000_003),
                    ..Default::default()
                },
                family: family.into(),
                heading_gain,
                no_feedforward,
                given_map,
                steerage_speed,
                law_steerage_speed,
                depth_goal: depth
                    .map(dcf::DepthGoal::Depth)
                    .or(altitude.map(dcf::DepthGoal::Altitude)),
                depth_band: full_height.then_some(false),
                r3,
                no_rocks: false,
            };
            let pb = progress_bar(count);
            let stats = dcf_sim::fields::evaluate_with(count, seed, profile.into(), opts, |_| {
                if let Some(pb) = &pb {
                    pb.inc(1);
                }
            })?;
            if let Some(pb) = pb {
                pb.finish_and_clear();
            }
            println!("{stats}");
            if let Some(dir) = plot_dir {
                let which = if plot.is_empty() {
                    stats.failures.clone()
                } else {
                    plot
                };
                dcf_sim::fields::plot_fields(&dir, &which, seed, profile.into(), &opts)?;
            }
            Ok(())
        }
        Cmd::WaterColumn {
            count,
            seed,
            json,
            exactness,
            family,
        } => {
            let exact = if exactness {
                eprintln!("the R³ profile's 2D special case: {count} fields");
                let e = dcf_sim::fields::r3_exactness(count, seed)?;
                eprintln!("{e}");
                Some(e)
            } else {
                None
            };
            let rows = dcf_sim::fields::water_column_profiles(family.into());
            let mut table = Vec::new();
            for (name, opts) in rows {
                eprintln!("{name}: {count} fields");
                let pb = progress_bar(count);
                let st =
                    dcf_sim::fields::evaluate_with(count, seed, Profile::Robust, opts, |_| {
                        if let Some(pb) = &pb {
                            pb.inc(1);
                        }
                    })?;
                if let Some(pb) = pb {
                    pb.finish_and_clear();
                }
                eprintln!("{st}");
                table.push((name, st));
            }
            println!("{}", dcf_sim::fields::water_column_table(&table));
            if let Some(e) = exact {
                println!("{e}");
                anyhow::ensure!(
                    e.differing_steps == 0 && e.differing_lengths == 0,
                    "the R³ profile's 2D special case is not exact"
                );
            }
            if let Some(p) = json {
                let doc: Vec<_> = table
                    .iter()
                    .map(|(n, st)| dcf_sim::fields::water_column_json(n, st))
                    .collect();
                write(&p, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
            }
            Ok(())
        }
    }
}
