//! The sonar of section V: obstacles within range (measured to the boundary),
//! occlusion by nearer obstacles. Reuses dcf's geometry and occlusion rules.

use dcf::sensor::{Occlusion, Sensor};
use dcf::{Obstacle, Vec2};

/// A sonar over a fixed obstacle map. Sensing allocates nothing once its
/// buffers have grown.
#[derive(Debug, Clone)]
pub struct Sonar {
    sensor: Sensor,
    seen: Vec<usize>,
}

impl Sonar {
    pub fn new(range: f64, occlusion: Occlusion) -> Self {
        Sonar {
            sensor: Sensor::new(range, occlusion),
            seen: Vec::new(),
        }
    }

    /// Indices (scenario order) of the obstacles sensed from `x`.
    pub fn sense(&mut self, x: Vec2, obstacles: &[Obstacle]) -> &[usize] {
        self.sensor.sense(x, obstacles, &mut self.seen);
        &self.seen
    }

    /// [`Sonar::sense`] with the water column's rules ([`Sensor::sense_where`]).
    pub fn sense_where(
        &mut self,
        x: Vec2,
        obstacles: &[Obstacle],
        visible: impl Fn(usize, f64) -> bool,
        occludes: impl Fn(usize) -> bool,
    ) -> &[usize] {
        self.sensor
            .sense_where(x, obstacles, &mut self.seen, visible, occludes);
        &self.seen
    }

    /// The range \[m\], to an obstacle's boundary.
    pub fn range(&self) -> f64 {
        self.sensor.range
    }

    /// The last sensed indices.
    pub fn last(&self) -> &[usize] {
        &self.seen
    }
}
