//! A whole scenario: one run per sweep value, collected into the summary, the
//! trajectory CSV and the paths for plotting.

use crate::output::{CSV_HEADER, CSV_HEADER_COLUMN, RunSummary, Summary, write_row};
use crate::scenario::Scenario;
use crate::sim::{RunStats, run};
use dcf::{Profile, Vec2};

/// Everything a batch produces.
#[derive(Debug, Clone)]
pub struct BatchResult {
    pub summary: Summary,
    /// The trajectory CSV (all rows, or only `t ≤ csv_t_max`).
    pub csv: String,
    /// `paths[run]\[vehicle\]`: positions at every sample.
    pub paths: Vec<Vec<Vec<Vec2>>>,
    pub stats: Vec<RunStats>,
}

/// Options of a batch.
#[derive(Debug, Clone, Copy)]
pub struct BatchOptions {
    /// Write the CSV at all.
    pub csv: bool,
    /// Only rows with `t ≤ csv_t_max` go to the CSV.
    pub csv_t_max: f64,
    /// Keep the paths for plotting.
    pub paths: bool,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            csv: true,
            csv_t_max: f64::INFINITY,
            paths: true,
        }
    }
}

pub fn profile_name(p: Profile) -> &'static str {
    match p {
        Profile::Paper => "paper",
        Profile::Robust => "robust",
    }
}

/// Runs every sweep value of `scn` under `profile`; `progress` is called after
/// each run with (done, total).
pub fn run_batch(
    scn: &Scenario,
    profile: Profile,
    opts: BatchOptions,
    mut progress: impl FnMut(usize, usize),
) -> anyhow::Result<BatchResult> {
    let water = scn.water()?;
    // the depth's columns only where the scenario has depth: the paper's files stay as they are
    let column = scn.has_water_column();
    let names: Vec<String> = scn
        .vehicles
        .iter()
        .enumerate()
        .map(|(i, v)| v.display_name(i))
        .collect();
    let runs = scn.runs();
    let mut csv = String::new();
    if opts.csv {
        csv.push_str(if column {
            CSV_HEADER_COLUMN
        } else {
            CSV_HEADER
        });
        csv.push('\n');
    }
    let mut summaries = Vec::with_capacity(runs.len());
    let mut paths = Vec::with_capacity(runs.len());
    let mut stats = Vec::with_capacity(runs.len());
    for (ri, &sv) in runs.iter().enumerate() {
        let cfg = scn.run_config(profile, sv)?;
        let mut run_paths = vec![Vec::new(); scn.vehicles.len()];
        let (outcomes, st) = run(&cfg, &water, &scn.vehicles, |s| {
            if opts.csv && s.t <= opts.csv_t_max {
                write_row(&mut csv, ri, &names[s.vehicle], s, column);
            }
            if opts.paths {
                run_paths[s.vehicle].push(s.state.position);
            }
        })?;
        summaries.push(RunSummary {
            sweep_value: sv,
            vehicles: outcomes,
        });
        paths.push(run_paths);
        stats.push(st);
        progress(ri + 1, runs.len());
    }
    Ok(BatchResult {
        summary: Summary {
            scenario: scn.name.clone().unwrap_or_default(),
            profile: profile_name(profile).into(),
            runs: summaries,
        },
        csv,
        paths,
        stats,
    })
}
