//! The map plot of a batch, like the paper's figures: obstacles, way-points and
//! every run's path, one colour per sweep value (or per vehicle), with a legend.

use crate::raster::Raster;
use crate::scenario::Scenario;
use crate::svg::{Canvas, Svg, categorical, ramp};
use dcf::{Obstacle, Vec2};

/// A tick's label: the value rounded to a millionth (no `0.30000000000000004` from summed
/// steps) and never `-0` (a tick at zero from a negative start is `-0.0` in floating point).
pub fn tick_label(t: f64) -> String {
    let r = (t * 1e6).round() / 1e6;
    format!("{}", if r == 0.0 { 0.0 } else { r })
}

/// Nice tick step for a span.
fn tick_step(span: f64) -> f64 {
    let raw = span / 8.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// How the map tells its paths apart.
#[derive(Debug, Clone, Copy)]
pub enum Legend<'a> {
    /// One colour per run (a sweep: `labels` names the runs) or, with one run, one colour per
    /// vehicle (`labels` names the vehicles).
    Labels(&'a [String]),
    /// One colour per vehicle, the same in every run, and one line style per run (the first
    /// solid, the second dashed, the third dotted): the same vehicles in several runs, such as
    /// a fleet on the buses beside dcf-sim's run of it.
    VehiclesByRun {
        vehicles: &'a [String],
        runs: &'a [String],
    },
}

/// The stroke pattern of run `i` in [`Legend::VehiclesByRun`]: solid, dashed, dotted, and
/// round again.
fn run_dash(i: usize) -> &'static str {
    ["", ";stroke-dasharray:7,4", ";stroke-dasharray:2,3"][i % 3]
}

/// Renders the scenario map with `paths[run]\[vehicle\]` as SVG text.
pub fn plot_svg(
    scn: &Scenario,
    paths: &[Vec<Vec<Vec2>>],
    title: &str,
    labels: &[String],
) -> String {
    plot_svg_with(scn, paths, title, Legend::Labels(labels))
}

/// [`plot_svg`] with any [`Legend`].
pub fn plot_svg_with(
    scn: &Scenario,
    paths: &[Vec<Vec<Vec2>>],
    title: &str,
    legend: Legend,
) -> String {
    let (w, h) = layout(scn, paths).size();
    let mut svg = Svg::new(w.round(), h.round());
    draw(&mut svg, scn, paths, title, legend);
    svg.finish()
}

/// Renders the same map as a PNG (shapes only: no font is assumed).
pub fn plot_png(
    scn: &Scenario,
    paths: &[Vec<Vec<Vec2>>],
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let (w, h) = layout(scn, paths).size();
    let mut r = Raster::new(w.round() as u32, h.round() as u32);
    draw(&mut r, scn, paths, "", Legend::Labels(&[]));
    r.save(path)
}

/// The map as a PNG with its title and legend (drawn with the embedded font).
pub fn plot_png_titled(
    scn: &Scenario,
    paths: &[Vec<Vec<Vec2>>],
    title: &str,
    labels: &[String],
    path: &std::path::Path,
) -> anyhow::Result<()> {
    plot_png_with(scn, paths, title, Legend::Labels(labels), path)
}

/// [`plot_png_titled`] with any [`Legend`].
pub fn plot_png_with(
    scn: &Scenario,
    paths: &[Vec<Vec<Vec2>>],
    title: &str,
    legend: Legend,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let (w, h) = layout(scn, paths).size();
    let mut r = Raster::new(w.round() as u32, h.round() as u32);
    draw(&mut r, scn, paths, title, legend);
    r.save(path)
}

/// The map's data bounds and pixel layout.
struct Layout {
    lo: Vec2,
    hi: Vec2,
    scale: f64,
    ml: f64,
    mr: f64,
    mt: f64,
    mb: f64,
}

impl Layout {
    fn size(&self) -> (f64, f64) {
        let span = self.hi - self.lo;
        (
            self.ml + span.x * self.scale + self.mr,
            self.mt + span.y * self.scale + self.mb,
        )
    }
}

fn layout(scn: &Scenario, paths: &[Vec<Vec<Vec2>>]) -> Layout {
    // Bounds from obstacles, starts, way-points and paths.
    let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut grow = |p: Vec2, r: f64| {
        lo = Vec2::new(lo.x.min(p.x - r), lo.y.min(p.y - r));
        hi = Vec2::new(hi.x.max(p.x + r), hi.y.max(p.y + r));
    };
    for o in &scn.obstacles {
        grow(o.obstacle.location(), o.obstacle.bounding_radius());
    }
    for v in &scn.vehicles {
        grow(v.start, 1.0);
        for w in &v.waypoints {
            grow(*w, 1.0);
        }
    }
    for run in paths {
        for p in run.iter().flatten() {
            if p.x.is_finite() && p.y.is_finite() {
                grow(*p, 0.5);
            }
        }
    }
    let pad = 0.04 * (hi - lo).max();
    lo -= Vec2::new(pad, pad);
    hi += Vec2::new(pad, pad);
    let (w_px, legend_w, h_max) = (760.0, 170.0, 620.0);
    let (ml, mr, mt, mb) = (60.0, 20.0 + legend_w, 40.0, 50.0);
    let span = hi - lo;
    let scale = ((w_px - ml - mr) / span.x).min((h_max - mt - mb) / span.y);
    Layout {
        lo,
        hi,
        scale,
        ml,
        mr,
        mt,
        mb,
    }
}

fn draw(
    svg: &mut dyn Canvas,
    scn: &Scenario,
    paths: &[Vec<Vec<Vec2>>],
    title: &str,
    legend: Legend,
) {
    let l = layout(scn, paths);
    let (lo, hi, scale, ml, mt) = (l.lo, l.hi, l.scale, l.ml, l.mt);
    let span = hi - lo;
    let (pw, ph) = (span.x * scale, span.y * scale);
    let (_, height) = l.size();
    let tx = |p: Vec2| (ml + (p.x - lo.x) * scale, mt + ph - (p.y - lo.y) * scale);
    svg.text(ml + pw / 2.0, 24.0, 15.0, "middle", title);
    svg.rect(ml, mt, pw, ph, "fill:#f4f8fc;stroke:#333;stroke-width:1");
    // Axes.
    let step = tick_step(span.x.max(span.y));
    let mut t = (lo.x / step).ceil() * step;
    while t <= hi.x {
        let (x, _) = tx(Vec2::new(t, lo.y));
        svg.line(x, mt + ph, x, mt + ph + 5.0, "stroke:#333");
        svg.line(x, mt, x, mt + ph, "stroke:#ddd;stroke-width:0.5");
        svg.text(x, mt + ph + 18.0, 11.0, "middle", &tick_label(t));
        t += step;
    }
    let mut t = (lo.y / step).ceil() * step;
    while t <= hi.y {
        let (_, y) = tx(Vec2::new(lo.x, t));
        svg.line(ml - 5.0, y, ml, y, "stroke:#333");
        svg.line(ml, y, ml + pw, y, "stroke:#ddd;stroke-width:0.5");
        svg.text(ml - 8.0, y + 4.0, 11.0, "end", &tick_label(t));
        t += step;
    }
    svg.text(ml + pw / 2.0, height - 12.0, 12.0, "middle", "x (east) [m]");
    svg.text_rotated(18.0, mt + ph / 2.0, 12.0, "y (north) [m]");
    // Obstacles: one that rises to the surface dark, a rock with a top lighter with its top's
    // depth written on it.
    for o in &scn.obstacles {
        let style = match o.top_depth {
            None => "fill:#9aa;stroke:#455;stroke-width:1",
            Some(_) => "fill:#cfdcdc;stroke:#455;stroke-width:1;stroke-dasharray:3,2",
        };
        match &o.obstacle {
            Obstacle::Circle(c) => {
                let (x, y) = tx(c.center);
                svg.circle(x, y, c.radius * scale, style);
            }
            Obstacle::Polygon(p) => {
                svg.poly(&mut p.vertices().iter().map(|v| tx(*v)), true, style);
            }
        }
        if let Some(t) = o.top_depth {
            let (x, y) = tx(o.obstacle.location());
            svg.text(
                x,
                y + 4.0,
                10.0,
                "middle",
                &format!("{} m", tick_label((t * 10.0).round() / 10.0)),
            );
        }
    }
    // Paths.
    let n_runs = paths.len();
    let by_vehicle = matches!(legend, Legend::VehiclesByRun { .. });
    let per_run = n_runs > 1 && !by_vehicle;
    for (ri, run) in paths.iter().enumerate() {
        for (vi, path) in run.iter().enumerate() {
            let colour = if per_run {
                ramp(ri, n_runs)
            } else {
                categorical(vi).to_owned()
            };
            let dash = if by_vehicle { run_dash(ri) } else { "" };
            let style =
                format!("fill:none;stroke:{colour};stroke-width:1.3;stroke-opacity:0.9{dash}");
            // Thin long paths for the SVG's size: at most ~1500 points.
            let every = (path.len() / 1500).max(1);
            let mut pts = path
                .iter()
                .enumerate()
                .filter(|(k, _)| k % every == 0 || *k + 1 == path.len())
                .map(|(_, p)| tx(*p));
            svg.poly(&mut pts, false, &style);
            if let Some(last) = path.last() {
                let (x, y) = tx(*last);
                svg.circle(x, y, 2.0, &format!("fill:{colour}"));
            }
        }
    }
    // Starts and way-points.
    for v in &scn.vehicles {
        let (x, y) = tx(v.start);
        svg.rect(
            x - 4.0,
            y - 4.0,
            8.0,
            8.0,
            "fill:#fff;stroke:#000;stroke-width:1.5",
        );
        for w in &v.waypoints {
            let (x, y) = tx(*w);
            svg.poly(
                &mut [(x, y - 6.0), (x + 6.0, y), (x, y + 6.0), (x - 6.0, y)].into_iter(),
                true,
                "fill:#e33;stroke:#000;stroke-width:1",
            );
        }
    }
    // Legend.
    let lx = ml + pw + 15.0;
    let mut ly = mt + 10.0;
    svg.text(
        lx,
        ly,
        12.0,
        "start",
        match (per_run, scn.sweep.is_some()) {
            (true, true) => "sweep value",
            (true, false) => "run",
            (false, _) => "vehicle",
        },
    );
    ly += 16.0;
    let n_items = if per_run {
        n_runs
    } else {
        paths.first().map_or(0, |r| r.len())
    };
    let labels = match legend {
        Legend::Labels(l) => l,
        Legend::VehiclesByRun { vehicles, .. } => vehicles,
    };
    for i in 0..n_items {
        let colour = if per_run {
            ramp(i, n_runs)
        } else {
            categorical(i).to_owned()
        };
        svg.line(
            lx,
            ly - 4.0,
            lx + 22.0,
            ly - 4.0,
            &format!("stroke:{colour};stroke-width:3"),
        );
        let label = labels.get(i).cloned().unwrap_or_else(|| i.to_string());
        svg.text(lx + 28.0, ly, 11.0, "start", &label);
        ly += 15.0;
    }
    if let Legend::VehiclesByRun { runs, .. } = legend {
        ly += 8.0;
        for (i, run) in runs.iter().enumerate() {
            svg.line(
                lx,
                ly - 4.0,
                lx + 22.0,
                ly - 4.0,
                &format!("stroke:#333;stroke-width:2{}", run_dash(i)),
            );
            svg.text(lx + 28.0, ly, 11.0, "start", run);
            ly += 15.0;
        }
    }
    ly += 8.0;
    svg.rect(
        lx + 7.0,
        ly - 8.0,
        8.0,
        8.0,
        "fill:#fff;stroke:#000;stroke-width:1.5",
    );
    svg.text(lx + 28.0, ly, 11.0, "start", "start");
    ly += 16.0;
    svg.poly(
        &mut [
            (lx + 11.0, ly - 10.0),
            (lx + 17.0, ly - 4.0),
            (lx + 11.0, ly + 2.0),
            (lx + 5.0, ly - 4.0),
        ]
        .into_iter(),
        true,
        "fill:#e33;stroke:#000",
    );
    svg.text(lx + 28.0, ly, 11.0, "start", "way-point");
    ly += 16.0;
    svg.rect(lx + 5.0, ly - 9.0, 12.0, 10.0, "fill:#9aa;stroke:#455");
    svg.text(lx + 28.0, ly, 11.0, "start", "obstacle");
    if scn.obstacles.iter().any(|o| o.top_depth.is_some()) {
        ly += 16.0;
        svg.rect(
            lx + 5.0,
            ly - 9.0,
            12.0,
            10.0,
            "fill:#cfdcdc;stroke:#455;stroke-dasharray:3,2",
        );
        svg.text(lx + 28.0, ly, 11.0, "start", "rock, top at (m)");
    }
}

/// Legend labels for a batch: `param = value` per run, or vehicle names.
pub fn legend_labels(scn: &Scenario) -> Vec<String> {
    match &scn.sweep {
        Some(s) if s.values.len() > 1 => {
            let short = s.parameter.rsplit('.').next().unwrap_or(&s.parameter);
            s.values.iter().map(|v| format!("{short} = {v}")).collect()
        }
        _ => scn
            .vehicles
            .iter()
            .enumerate()
            .map(|(i, v)| v.display_name(i))
            .collect(),
    }
}

/// A line plot of named series `(label, points)` as SVG text.
pub fn line_plot_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> String {
    let pts = series.iter().flat_map(|(_, p)| p.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x1 > x0) {
        x1 = x0 + 1.0;
    }
    y0 = y0.min(0.0);
    if !(y1 > y0) {
        y1 = y0 + 1.0;
    }
    y1 += 0.05 * (y1 - y0);
    let (ml, mt, pw, ph, legend_w) = (70.0, 40.0, 460.0, 300.0, 200.0);
    let mut svg = Svg::new(ml + pw + legend_w, mt + ph + 55.0);
    let tx = |x: f64, y: f64| {
        (
            ml + (x - x0) / (x1 - x0) * pw,
            mt + ph - (y - y0) / (y1 - y0) * ph,
        )
    };
    svg.text(ml + pw / 2.0, 24.0, 15.0, "middle", title);
    svg.rect(ml, mt, pw, ph, "fill:#fbfbfb;stroke:#333");
    for (lo, hi, horizontal) in [(x0, x1, true), (y0, y1, false)] {
        let step = tick_step((hi - lo) * 8.0 / 6.0);
        let mut t = (lo / step).ceil() * step;
        while t <= hi + 1e-12 {
            let label = tick_label(t);
            if horizontal {
                let (x, _) = tx(t, y0);
                svg.line(x, mt, x, mt + ph, "stroke:#ddd;stroke-width:0.5");
                svg.text(x, mt + ph + 16.0, 11.0, "middle", &label);
            } else {
                let (_, y) = tx(x0, t);
                svg.line(ml, y, ml + pw, y, "stroke:#ddd;stroke-width:0.5");
                svg.text(ml - 6.0, y + 4.0, 11.0, "end", &label);
            }
            t += step;
        }
    }
    svg.text(ml + pw / 2.0, mt + ph + 40.0, 12.0, "middle", x_label);
    svg.text_rotated(20.0, mt + ph / 2.0, 12.0, y_label);
    for (i, (label, p)) in series.iter().enumerate() {
        let colour = categorical(i);
        svg.poly(
            &mut p.iter().map(|&(x, y)| tx(x, y)),
            false,
            &format!("fill:none;stroke:{colour};stroke-width:2"),
        );
        let ly = mt + 14.0 + 16.0 * i as f64;
        svg.line(
            ml + pw + 12.0,
            ly - 4.0,
            ml + pw + 34.0,
            ly - 4.0,
            &format!("stroke:{colour};stroke-width:3"),
        );
        svg.text(ml + pw + 40.0, ly, 11.0, "start", label);
    }
    svg.finish()
}

#[cfg(test)]
mod tick_tests {
    use super::tick_label;

    #[test]
    fn a_tick_label_never_reads_minus_zero() {
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(-20.0 + 20.0), "0");
        assert_eq!(tick_label(-1e-9), "0");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(-20.0), "-20");
        assert_eq!(tick_label(2.5), "2.5");
    }
}
