//! PNG output of the plot primitives through plotters' bitmap backend. The text (titles, axis
//! labels, ticks, legends) is drawn with DejaVu Sans, embedded in the binary (the `dejavu`
//! crate, through plotters' `ab_glyph`), so a PNG reads the same on a machine with no fonts.

use crate::svg::Canvas;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

#[derive(Debug, Clone, Copy, Default)]
struct Style {
    fill: Option<RGBColor>,
    stroke: Option<RGBColor>,
    width: u32,
    /// `stroke-dasharray: on,off` in pixels: the stroke drawn in dashes.
    dash: Option<(f64, f64)>,
}

fn colour(s: &str) -> Option<RGBColor> {
    let h = s.trim().strip_prefix('#')?;
    let v = |a: &str| u8::from_str_radix(a, 16).ok();
    match h.len() {
        6 => Some(RGBColor(v(&h[0..2])?, v(&h[2..4])?, v(&h[4..6])?)),
        3 => {
            let d = |i: usize| v(&h[i..i + 1]).map(|x| x * 17);
            Some(RGBColor(d(0)?, d(1)?, d(2)?))
        }
        _ => None,
    }
}

fn parse(style: &str) -> Style {
    let mut s = Style {
        width: 1,
        ..Default::default()
    };
    for kv in style.split(';') {
        let Some((k, v)) = kv.split_once(':') else {
            continue;
        };
        match k.trim() {
            "fill" => s.fill = colour(v),
            "stroke" => s.stroke = colour(v),
            "stroke-dasharray" => {
                let mut n = v.split(',').map(|x| x.trim().parse::<f64>().ok());
                if let (Some(Some(on)), Some(Some(off))) = (n.next(), n.next())
                    && on > 0.0
                    && off > 0.0
                {
                    s.dash = Some((on, off));
                }
            }
            "stroke-width" => {
                s.width = v
                    .trim()
                    .parse::<f64>()
                    .map_or(1, |w| w.round().max(1.0) as u32)
            }
            _ => {}
        }
    }
    s
}

enum Shape {
    Rect(f64, f64, f64, f64, Style),
    Circle(f64, f64, f64, Style),
    Poly(Vec<(i32, i32)>, bool, Style),
    /// x, y (the baseline, as in SVG), size (px), anchor (`start`, `middle`, `end`), the text,
    /// and whether it reads bottom to top (the SVG's `rotate(-90)`).
    Text(f64, f64, f64, HPos, String, bool),
}

/// The font family every raster's text uses: DejaVu Sans, embedded.
const FONT: &str = "dejavu-sans";

/// Registers the embedded font with plotters, once per process.
fn font() -> anyhow::Result<()> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| "the embedded DejaVu Sans font did not load".to_string())
    })
    .clone()
    .map_err(|e| anyhow::anyhow!(e))
}

/// A raster canvas, saved as PNG.
pub struct Raster {
    w: u32,
    h: u32,
    shapes: Vec<Shape>,
}

impl Raster {
    pub fn new(w: u32, h: u32) -> Self {
        Raster {
            w,
            h,
            shapes: Vec::new(),
        }
    }

    pub fn save(self, path: &Path) -> anyhow::Result<()> {
        let root = BitMapBackend::new(path, (self.w, self.h)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("drawing {}: {e:?}", path.display());
        root.fill(&WHITE).map_err(e)?;
        font()?;
        for s in &self.shapes {
            match s {
                Shape::Rect(x, y, w, h, st) => {
                    let (a, b) = ((*x as i32, *y as i32), ((x + w) as i32, (y + h) as i32));
                    if let Some(f) = st.fill {
                        root.draw(&Rectangle::new([a, b], f.filled())).map_err(e)?;
                    }
                    if let Some(c) = st.stroke {
                        root.draw(&Rectangle::new([a, b], c.stroke_width(st.width)))
                            .map_err(e)?;
                    }
                }
                Shape::Circle(x, y, r, st) => {
                    let (c, r) = ((*x as i32, *y as i32), r.round().max(1.0) as i32);
                    if let Some(f) = st.fill {
                        root.draw(&Circle::new(c, r, f.filled())).map_err(e)?;
                    }
                    if let Some(s) = st.stroke {
                        root.draw(&Circle::new(c, r, s.stroke_width(st.width)))
                            .map_err(e)?;
                    }
                }
                Shape::Poly(pts, closed, st) => {
                    if let (true, Some(f)) = (*closed, st.fill) {
                        root.draw(&Polygon::new(pts.clone(), f.filled()))
                            .map_err(e)?;
                    }
                    if let Some(s) = st.stroke {
                        let mut p = pts.clone();
                        if *closed && !p.is_empty() {
                            p.push(p[0]);
                        }
                        let pieces = match st.dash {
                            Some((on, off)) => dashes(&p, on, off),
                            None => vec![p],
                        };
                        for piece in pieces {
                            root.draw(&PathElement::new(piece, s.stroke_width(st.width)))
                                .map_err(e)?;
                        }
                    }
                }
                Shape::Text(x, y, size, anchor, text, rotated) => {
                    let mut style = (FONT, *size).into_font().color(&BLACK);
                    style = if *rotated {
                        style
                            .transform(FontTransform::Rotate270)
                            .pos(Pos::new(HPos::Center, VPos::Bottom))
                    } else {
                        style.pos(Pos::new(*anchor, VPos::Bottom))
                    };
                    root.draw(&Text::new(text.clone(), (*x as i32, *y as i32), style))
                        .map_err(e)?;
                }
            }
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

/// A polyline cut into dashes `on` pixels long with gaps of `off`, the pattern running on
/// across its corners (as SVG's `stroke-dasharray` draws it).
fn dashes(pts: &[(i32, i32)], on: f64, off: f64) -> Vec<Vec<(i32, i32)>> {
    let mut out = Vec::new();
    let mut current: Vec<(i32, i32)> = Vec::new();
    // where in the pattern the next point falls: [0, on) draws, [on, on + off) does not
    let mut phase = 0.0;
    let at = |a: (i32, i32), b: (i32, i32), f: f64| {
        (
            (a.0 as f64 + (b.0 - a.0) as f64 * f).round() as i32,
            (a.1 as f64 + (b.1 - a.1) as f64 * f).round() as i32,
        )
    };
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (((b.0 - a.0) as f64).powi(2) + ((b.1 - a.1) as f64).powi(2)).sqrt();
        let mut s = 0.0;
        while s < len {
            let drawing = phase < on;
            let left = if drawing {
                on - phase
            } else {
                on + off - phase
            };
            let step = left.min(len - s);
            if drawing {
                if current.is_empty() {
                    current.push(at(a, b, s / len));
                }
                current.push(at(a, b, (s + step) / len));
            }
            s += step;
            phase += step;
            if phase >= on && drawing {
                out.push(std::mem::take(&mut current));
            }
            if phase >= on + off {
                phase = 0.0;
            }
        }
    }
    if current.len() > 1 {
        out.push(current);
    }
    out
}

impl Canvas for Raster {
    fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, style: &str) {
        self.shapes.push(Shape::Rect(x, y, w, h, parse(style)));
    }
    fn circle(&mut self, cx: f64, cy: f64, r: f64, style: &str) {
        self.shapes.push(Shape::Circle(cx, cy, r, parse(style)));
    }
    fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, style: &str) {
        let pts = vec![(x1 as i32, y1 as i32), (x2 as i32, y2 as i32)];
        self.shapes.push(Shape::Poly(pts, false, parse(style)));
    }
    fn poly(&mut self, pts: &mut dyn Iterator<Item = (f64, f64)>, closed: bool, style: &str) {
        let pts = pts
            .map(|(x, y)| (x.round() as i32, y.round() as i32))
            .collect();
        self.shapes.push(Shape::Poly(pts, closed, parse(style)));
    }
    fn text(&mut self, x: f64, y: f64, size: f64, anchor: &str, text: &str) {
        let anchor = match anchor {
            "middle" => HPos::Center,
            "end" => HPos::Right,
            _ => HPos::Left,
        };
        self.shapes
            .push(Shape::Text(x, y, size, anchor, text.to_string(), false));
    }
    fn text_rotated(&mut self, x: f64, y: f64, size: f64, text: &str) {
        self.shapes.push(Shape::Text(
            x,
            y,
            size,
            HPos::Center,
            text.to_string(),
            true,
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dark pixels inside a box of a saved PNG (the text is black on white).
    fn ink(path: &Path, x0: u32, y0: u32, x1: u32, y1: u32) -> usize {
        let file = std::fs::File::open(path).unwrap();
        let decoder = png_decoder(file);
        let (w, pixels) = decoder;
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = ((y * w + x) * 3) as usize;
                if pixels[i] < 128 && pixels[i + 1] < 128 && pixels[i + 2] < 128 {
                    n += 1;
                }
            }
        }
        n
    }

    fn png_decoder(file: std::fs::File) -> (u32, Vec<u8>) {
        let img = image::load(std::io::BufReader::new(file), image::ImageFormat::Png)
            .unwrap()
            .to_rgb8();
        (img.width(), img.into_raw())
    }

    #[test]
    fn the_png_carries_its_text_with_no_system_font() {
        let dir = scratch::Scratch::new("raster-text");
        let path = dir.join("t.png");
        let mut r = Raster::new(300, 120);
        r.text(150.0, 40.0, 20.0, "middle", "x (east) [m]");
        r.text_rotated(30.0, 100.0, 14.0, "y");
        r.save(&path).unwrap();
        // the words are drawn where the SVG puts them: centred on x = 150, baseline y = 40
        let words = ink(&path, 60, 15, 240, 45);
        assert!(words > 100, "{words} dark pixels where the title is");
        assert_eq!(
            ink(&path, 0, 60, 300, 70).min(ink(&path, 100, 60, 300, 120)),
            0,
            "nothing elsewhere"
        );
        assert!(ink(&path, 10, 80, 32, 110) > 5, "the rotated label");
    }
}
