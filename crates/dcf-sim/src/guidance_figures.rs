//! The figures of docs/guidance.md: paper and robust paths on random fields,
//! the robust yaw and speed laws, and the success rates.

use crate::batch::{BatchOptions, run_batch};
use crate::fields::{evaluate, field};
use crate::plot::{line_plot_svg, plot_svg};
use anyhow::{Context, Result};
use dcf::robust::yaw_command;
use dcf::{GuidanceParams, Profile};
use std::path::Path;

/// Writes `out/figures/guidance-*.svg` and prints the field statistics.
pub fn guidance_figures(out: &Path, fields: &[usize], seed: u64) -> Result<()> {
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs).with_context(|| format!("creating {}", figs.display()))?;
    let opts = BatchOptions {
        csv: false,
        csv_t_max: 0.0,
        paths: true,
    };
    for &i in fields {
        let scn = field(seed, i);
        let mut paths = Vec::new();
        let mut labels = Vec::new();
        for p in [Profile::Paper, Profile::Robust] {
            let res = run_batch(&scn, p, opts, |_, _| {})?;
            let v = &res.summary.runs[0].vehicles[0];
            labels.push(format!(
                "{}: {}{}",
                crate::batch::profile_name(p),
                if v.reached {
                    format!("{:.0} s", v.t_reach.unwrap_or(0.0))
                } else {
                    "not reached".into()
                },
                if v.collided { ", collided" } else { "" }
            ));
            paths.push(res.paths[0].clone());
        }
        let title = format!("random field {i} (seed {seed})");
        let name = format!("guidance-field-{i}.svg");
        std::fs::write(figs.join(&name), plot_svg(&scn, &paths, &title, &labels))
            .with_context(|| format!("writing {name}"))?;
    }
    // The robust yaw law: steady command against heading error.
    let p = GuidanceParams::robust();
    let deg = |r: f64| r.to_degrees();
    let yaw: Vec<(f64, f64)> = (0..=180)
        .map(|k| {
            let e = (k as f64).to_radians();
            (k as f64, deg(yaw_command(e, &p)))
        })
        .collect();
    let prop: Vec<(f64, f64)> = (0..=60)
        .map(|k| (k as f64, deg(p.robust.k_heading * (k as f64).to_radians())))
        .collect();
    let wmax: Vec<(f64, f64)> = vec![(0.0, deg(p.limits.w_max)), (180.0, deg(p.limits.w_max))];
    std::fs::write(
        figs.join("guidance-yaw-law.svg"),
        line_plot_svg(
            "robust yaw-rate command against heading error",
            "heading error e [deg]",
            "yaw-rate command [deg/s]",
            &[
                ("robust command".into(), yaw),
                ("k_heading·e".into(), prop),
                ("w_max (38 °/s)".into(), wmax),
            ],
        ),
    )?;
    // The robust speed law: against free distance ahead and heading error.
    let lim = p.limits;
    let rp = p.robust;
    let speed_free: Vec<(f64, f64)> = (0..=60)
        .map(|k| {
            let f = k as f64 * 0.1;
            // Self-consistent speed: v = sqrt(2·f·a·(free − v·lag)), solved by iteration.
            let mut v: f64 = lim.v_max;
            for _ in 0..200 {
                let c = (f - v * rp.lag_time).max(0.0);
                v = 0.5 * v
                    + 0.5
                        * (2.0 * rp.speed_brake_frac * lim.a_max * c)
                            .sqrt()
                            .min(lim.v_max);
            }
            (f, v)
        })
        .collect();
    let speed_turn: Vec<(f64, f64)> = (0..=60)
        .map(|k| {
            let e = (k as f64 * 3.0).to_radians();
            (
                k as f64 * 0.1,
                lim.v_max * e.cos().max(0.0).powf(rp.turn_exponent),
            )
        })
        .collect();
    std::fs::write(
        figs.join("guidance-speed-law.svg"),
        line_plot_svg(
            "robust speed limits",
            "free distance ahead [m]  |  heading error / 30 [deg]",
            "speed [m/s]",
            &[
                ("braking limit vs free distance".into(), speed_free),
                ("turning limit vs heading error/30".into(), speed_turn),
            ],
        ),
    )?;
    for p in [Profile::Paper, Profile::Robust] {
        println!("{}", evaluate(300, seed, p, |_| {})?);
    }
    Ok(())
}
