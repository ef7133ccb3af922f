//! The depth profile of a run: the vehicle's depth, the commanded depth and the seabed under
//! the vehicle against time, with the tops of the rocks it passed over or beside, depth
//! downward as a sea chart has it. SVG (the viewer draws the text) and PNG (the embedded
//! font), from the same drawing.

use crate::raster::Raster;
use crate::svg::{Canvas, Svg};

/// A rock the vehicle passed: from `t0` to `t1` \[s\] it was over the rock's footprint or
/// within a few metres of it, and the rock's top is at `top` \[m\].
#[derive(Debug, Clone, PartialEq)]
pub struct PassedTop {
    pub t0: f64,
    pub t1: f64,
    pub top: f64,
    pub label: String,
    /// Over its footprint (true) or only beside it.
    pub over: bool,
}

/// What a depth profile draws; `t` \[s\], depths \[m, positive down\], one value per sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DepthProfile {
    pub t: Vec<f64>,
    pub depth: Vec<f64>,
    pub depth_cmd: Vec<Option<f64>>,
    /// The seabed (or a rock's top) under the vehicle: its depth plus its altitude.
    pub seabed: Vec<Option<f64>>,
    pub tops: Vec<PassedTop>,
    /// A mission's phases (pGuideDCF's DCF_PHASE): each from its time \[s\] to the next one's,
    /// drawn as a coloured strip above the profile.
    pub phases: Vec<(f64, String)>,
}

/// The strip's colour of a phase.
fn phase_colour(phase: &str) -> &'static str {
    match phase {
        "dive" => "#9467bd",
        "survey" => "#2ca02c",
        "ascend" => "#ff7f0e",
        "at_surface" => "#17becf",
        "return" => "#8c564b",
        "surface" => "#e377c2",
        "hold" => "#7f7f7f",
        _ => "#cccccc",
    }
}

const W: f64 = 760.0;
const H: f64 = 360.0;
const ML: f64 = 60.0;
const MR: f64 = 170.0;
const MT: f64 = 40.0;
const MB: f64 = 50.0;

fn nice_step(span: f64) -> f64 {
    let raw = span / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

fn draw(c: &mut dyn Canvas, p: &DepthProfile, title: &str) {
    let (pw, ph) = (W - ML - MR, H - MT - MB);
    let t0 = p.t.first().copied().unwrap_or(0.0);
    let t1 = p.t.last().copied().unwrap_or(1.0).max(t0 + 1.0);
    let deepest = p
        .depth
        .iter()
        .copied()
        .chain(p.depth_cmd.iter().flatten().copied())
        .chain(p.seabed.iter().flatten().copied())
        .chain(p.tops.iter().map(|r| r.top))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::max)
        * 1.08;
    let tx = |t: f64| ML + (t - t0) / (t1 - t0) * pw;
    let ty = |z: f64| MT + z.clamp(-0.5, deepest) / deepest * ph;
    c.text(
        ML + pw / 2.0,
        if p.phases.is_empty() { 24.0 } else { 18.0 },
        15.0,
        "middle",
        title,
    );
    c.rect(ML, MT, pw, ph, "fill:#eaf3fb;stroke:#333;stroke-width:1");
    // the phases, a strip above the profile
    for (i, (pt, phase)) in p.phases.iter().enumerate() {
        let a = pt.clamp(t0, t1);
        let b = p.phases.get(i + 1).map_or(t1, |n| n.0.clamp(t0, t1));
        if b > a {
            c.rect(
                tx(a),
                MT - 13.0,
                tx(b) - tx(a),
                10.0,
                &format!("fill:{};stroke:none", phase_colour(phase)),
            );
        }
    }
    // the seabed: filled below its line
    let mut run: Vec<(f64, f64)> = Vec::new();
    let flush = |c: &mut dyn Canvas, run: &mut Vec<(f64, f64)>| {
        if run.len() > 1 {
            let (a, b) = (run[0].0, run[run.len() - 1].0);
            let mut pts = run.clone();
            pts.push((b, MT + ph));
            pts.push((a, MT + ph));
            c.poly(
                &mut pts.into_iter(),
                true,
                "fill:#c8b48a;stroke:#8a6d3b;stroke-width:1.5",
            );
        }
        run.clear();
    };
    for (i, s) in p.seabed.iter().enumerate() {
        match s {
            Some(z) if z.is_finite() => run.push((tx(p.t[i]), ty(*z))),
            _ => flush(c, &mut run),
        }
    }
    flush(c, &mut run);
    // axes
    let step = nice_step(t1 - t0);
    let mut t = (t0 / step).ceil() * step;
    while t <= t1 + 1e-9 {
        let x = tx(t);
        c.line(x, MT, x, MT + ph, "stroke:#ccc;stroke-width:0.5");
        c.text(
            x,
            MT + ph + 16.0,
            11.0,
            "middle",
            &crate::plot::tick_label(t - t0),
        );
        t += step;
    }
    let zs = nice_step(deepest);
    let mut z = 0.0;
    while z <= deepest + 1e-9 {
        let y = ty(z);
        c.line(ML, y, ML + pw, y, "stroke:#ccc;stroke-width:0.5");
        c.text(ML - 6.0, y + 4.0, 11.0, "end", &crate::plot::tick_label(z));
        z += zs;
    }
    c.text(ML + pw / 2.0, H - 12.0, 12.0, "middle", "time [s]");
    c.text_rotated(18.0, MT + ph / 2.0, 12.0, "depth [m]");
    // rock tops passed: a bar at the top's depth over the time the vehicle was there
    for r in &p.tops {
        let style = if r.over {
            "stroke:#d62728;stroke-width:4"
        } else {
            "stroke:#ff7f0e;stroke-width:4"
        };
        c.line(
            tx(r.t0),
            ty(r.top),
            tx(r.t1.max(r.t0 + 0.5)),
            ty(r.top),
            style,
        );
    }
    // commanded depth, dashed; the vehicle's, solid
    let cmd: Vec<(f64, f64)> = p
        .depth_cmd
        .iter()
        .enumerate()
        .filter_map(|(i, d)| d.map(|d| (tx(p.t[i]), ty(d))))
        .collect();
    if cmd.len() > 1 {
        c.poly(
            &mut cmd.into_iter(),
            false,
            "fill:none;stroke:#2ca02c;stroke-width:1.5;stroke-dasharray:6,4",
        );
    }
    c.poly(
        &mut p.t.iter().zip(&p.depth).map(|(&t, &z)| (tx(t), ty(z))),
        false,
        "fill:none;stroke:#1f77b4;stroke-width:2",
    );
    // legend
    let lx = ML + pw + 15.0;
    let mut ly = MT + 12.0;
    for (label, style) in [
        ("vehicle depth", "stroke:#1f77b4;stroke-width:3"),
        (
            "commanded depth",
            "stroke:#2ca02c;stroke-width:2;stroke-dasharray:6,4",
        ),
        ("seabed below", "stroke:#8a6d3b;stroke-width:3"),
        ("rock top passed over", "stroke:#d62728;stroke-width:4"),
        ("rock top passed beside", "stroke:#ff7f0e;stroke-width:4"),
    ] {
        c.line(lx, ly - 4.0, lx + 22.0, ly - 4.0, style);
        c.text(lx + 28.0, ly, 11.0, "start", label);
        ly += 16.0;
    }
    let mut seen: Vec<&str> = Vec::new();
    for (_, phase) in &p.phases {
        if !seen.contains(&phase.as_str()) {
            seen.push(phase);
        }
    }
    if !seen.is_empty() {
        ly += 6.0;
        c.text(lx, ly, 11.0, "start", "phase (strip above):");
        ly += 15.0;
        for phase in seen {
            c.rect(
                lx,
                ly - 9.0,
                22.0,
                9.0,
                &format!("fill:{};stroke:none", phase_colour(phase)),
            );
            c.text(lx + 28.0, ly, 11.0, "start", phase);
            ly += 15.0;
        }
    }
}

/// The profile as SVG text.
pub fn depth_profile_svg(p: &DepthProfile, title: &str) -> String {
    let mut svg = Svg::new(W, H);
    draw(&mut svg, p, title);
    svg.finish()
}

/// The profile as a PNG.
pub fn depth_profile_png(
    p: &DepthProfile,
    title: &str,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let mut r = Raster::new(W as u32, H as u32);
    draw(&mut r, p, title);
    r.save(path)
}

/// The spans of `samples` (time, position, depth) spent over or within `beside` metres of
/// each rock with a top, as [`PassedTop`]s in time order: `shapes` are the rocks' horizontal
/// signed distances as functions of position.
pub fn passed_tops(
    samples: &[(f64, dcf::Vec2)],
    rocks: &[(String, &dcf::Obstacle, f64)],
    beside: f64,
) -> Vec<PassedTop> {
    let mut out = Vec::new();
    for (label, shape, top) in rocks {
        let mut open: Option<(f64, f64, bool)> = None;
        for &(t, x) in samples {
            let d = shape.signed_distance(x);
            if d <= beside {
                let over = d <= 0.0;
                open = Some(match open {
                    Some((t0, _, o)) => (t0, t, o || over),
                    None => (t, t, over),
                });
            } else if let Some((t0, t1, over)) = open.take() {
                out.push(PassedTop {
                    t0,
                    t1,
                    top: *top,
                    label: label.clone(),
                    over,
                });
            }
        }
        if let Some((t0, t1, over)) = open {
            out.push(PassedTop {
                t0,
                t1,
                top: *top,
                label: label.clone(),
                over,
            });
        }
    }
    out.sort_by(|a, b| a.t0.total_cmp(&b.t0));
    out
}
