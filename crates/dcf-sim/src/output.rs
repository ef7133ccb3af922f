//! The summary JSON and trajectory CSV formats of `shared/dcf/README.md`.

use crate::sim::{Sample, VehicleOutcome};
use dcf::frames::{paper_rate_to_compass_deg_s, paper_to_compass_deg};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// One run of a sweep in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    pub sweep_value: Option<f64>,
    pub vehicles: Vec<VehicleOutcome>,
}

/// The summary file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub profile: String,
    pub runs: Vec<RunSummary>,
}

impl Summary {
    /// Pretty JSON (one-space indent, numbers at full precision).
    pub fn to_json(&self) -> String {
        let mut buf = Vec::new();
        let fmt = serde_json::ser::PrettyFormatter::with_indent(b" ");
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
        self.serialize(&mut ser).expect("summary serialises");
        buf.push(b'\n');
        String::from_utf8(buf).expect("utf-8")
    }
}

/// A summary as read back (for comparisons).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SummaryIn {
    pub scenario: String,
    pub profile: String,
    pub runs: Vec<RunSummaryIn>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RunSummaryIn {
    pub sweep_value: Option<f64>,
    pub vehicles: Vec<VehicleOutcomeIn>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct VehicleOutcomeIn {
    pub name: String,
    pub reached: bool,
    pub t_reach: Option<f64>,
    pub collided: bool,
    pub min_clearance: Option<f64>,
    pub path_length: f64,
    pub max_abs_yaw_rate_cmd_deg_s: f64,
}

/// The trajectory CSV header.
pub const CSV_HEADER: &str = "run,vehicle,t,x,y,heading_deg,speed,yaw_rate_deg_s";

/// The header of a scenario in the water column: the depth \[m, positive down\], the
/// altitude (empty where not known) and the commanded depth come last.
pub const CSV_HEADER_COLUMN: &str =
    "run,vehicle,t,x,y,heading_deg,speed,yaw_rate_deg_s,depth,altitude,depth_cmd";

/// Appends one CSV row: numbers as Rust's shortest round-trip text (`{:?}`,
/// which keeps a `.0` on integral values); with `column`, the water column's too.
pub fn write_row(out: &mut String, run: usize, vehicle: &str, s: &Sample, column: bool) {
    let st = &s.state;
    let _ = write!(
        out,
        "{run},{vehicle},{:?},{:?},{:?},{:?},{:?},{:?}",
        s.t,
        st.position.x,
        st.position.y,
        paper_to_compass_deg(st.heading),
        st.surge.y,
        paper_rate_to_compass_deg_s(st.yaw.y),
    );
    if column {
        let altitude = s.altitude.map(|a| format!("{a:?}")).unwrap_or_default();
        let _ = write!(out, ",{:?},{altitude},{:?}", s.depth, s.depth_cmd);
    }
    out.push('\n');
}

/// A row of a trajectory CSV as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub run: usize,
    pub vehicle: String,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
    pub speed: f64,
    pub yaw_rate_deg_s: f64,
}

/// Parses a trajectory CSV (header checked).
pub fn parse_csv(text: &str) -> Result<Vec<Row>, String> {
    let mut lines = text.lines();
    let fields = match lines.next() {
        Some(h) if h.trim() == CSV_HEADER => 8,
        Some(h) if h.trim() == CSV_HEADER_COLUMN => 11,
        other => return Err(format!("bad header: {other:?}")),
    };
    lines
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() != fields {
                return Err(format!("row {}: expected {fields} fields", i + 1));
            }
            let num = |j: usize| {
                f[j].trim()
                    .parse::<f64>()
                    .map_err(|e| format!("row {}: {e}", i + 1))
            };
            Ok(Row {
                run: f[0].parse().map_err(|e| format!("row {}: {e}", i + 1))?,
                vehicle: f[1].to_owned(),
                t: num(2)?,
                x: num(3)?,
                y: num(4)?,
                heading_deg: num(5)?,
                speed: num(6)?,
                yaw_rate_deg_s: num(7)?,
            })
        })
        .collect()
}
