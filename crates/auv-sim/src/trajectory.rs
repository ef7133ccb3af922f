//! The trajectory file, on the simulated truth: one CSV row per published state, in the layout
//! `mission-report` reads. Every simulator of the vehicle writes it (uSimAUV, the simulated
//! front seat).

use std::io::Write as _;
use std::path::Path;

use dcf::frames::{paper_rate_to_compass_deg_s, paper_to_compass_deg};

use crate::VehicleState;

/// A row's vertical channel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vertical {
    /// \[m, positive down\].
    pub depth: f64,
    /// \[m\], above the seabed or a rock's top; None where not known.
    pub altitude: Option<f64>,
    /// \[m\]: the depth commanded.
    pub depth_cmd: f64,
    /// \[rad, nose up positive\].
    pub pitch: f64,
}

/// The trajectory file, on the simulated truth: one row per published state, in the layout
/// `mission-report` reads.
#[derive(Debug)]
pub struct TrajectoryWriter {
    out: std::io::BufWriter<std::fs::File>,
}

impl TrajectoryWriter {
    /// The header line. The water column's columns come last: the depth \[m, positive
    /// down\], the altitude above whatever is below (empty where not known), the commanded
    /// depth and the pitch \[deg, nose up positive\].
    pub const HEADER: &'static str =
        "t,x,y,heading_deg,speed,yaw_rate_deg_s,clearance,depth,altitude,depth_cmd,pitch_deg";

    /// Creates the file (and its folder) and writes the header.
    pub fn create(path: &Path) -> std::io::Result<TrajectoryWriter> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{}", Self::HEADER)?;
        Ok(TrajectoryWriter { out })
    }

    /// One row: time `t` \[s\], the state in MOOS units (compass heading, clockwise yaw
    /// rate), the clearance \[m\], and the vertical channel.
    pub fn row(
        &mut self,
        t: f64,
        s: &VehicleState,
        clearance: f64,
        v: &Vertical,
    ) -> std::io::Result<()> {
        let altitude = v.altitude.map(|a| a.to_string()).unwrap_or_default();
        writeln!(
            self.out,
            "{t},{},{},{},{},{},{clearance},{},{altitude},{},{}",
            s.position.x,
            s.position.y,
            paper_to_compass_deg(s.heading),
            s.surge.y,
            paper_rate_to_compass_deg_s(s.yaw.y),
            v.depth,
            v.depth_cmd,
            v.pitch.to_degrees(),
        )
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
