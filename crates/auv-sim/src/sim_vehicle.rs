//! One simulated Iver 2 in its water, as every simulator of the vehicle runs it (uSimAUV, the
//! simulated front seat, dcf-sim): the surge and yaw lags (eqs 17-18), the depth the front
//! seat holds ([`crate::depth`]), the current and the navigation's errors
//! ([`crate::disturbance`]), and what the water column makes of it ([`crate::water`]): the
//! clearance, the altitude, the collisions.
//!
//! Without a seabed, obstacles with tops or a depth command it is the vehicle of the paper,
//! sample for sample.

use dcf::Vec2;

use crate::depth::{DepthChannel, DepthState};
use crate::disturbance::{Disturbance, DisturbanceParams};
use crate::vehicle::{Vehicle, VehicleState};
use crate::water::{Hit, Water};

/// What the vehicle's navigation tells its guidance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nav {
    /// \[m\]: the truth, or with the navigation's errors (the drift under water).
    pub position: Vec2,
    /// φ \[rad\].
    pub heading: f64,
    /// \[m, positive down\]: the pressure sensor's (the truth).
    pub depth: f64,
    /// \[m\]: the altimeter's, with its noise; None where nothing is below within the known
    /// water.
    pub altitude: Option<f64>,
    /// Whether the GPS holds a fix (at the surface).
    pub gps: bool,
}

/// What happened in one sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepEvents {
    /// What the vehicle entered in this sample (obstacle indices, or the seabed).
    pub hits: Vec<Hit>,
    /// A GPS fix was taken (the vehicle came up and waited `gps_fix_time`).
    pub fix: bool,
}

/// One vehicle: its state and the measures of its run.
#[derive(Debug, Clone)]
pub struct SimVehicle {
    pub model: Vehicle,
    pub depth_channel: DepthChannel,
    pub state: VehicleState,
    pub vertical: DepthState,
    pub disturbance: Disturbance,
    /// The disturbance is on (a current or navigation errors): off, the vehicle steps as the
    /// paper's does.
    disturbed: bool,
    inside: Vec<bool>,
    in_seabed: bool,
    /// \[m\] over the ground.
    pub path_length: f64,
    /// \[m\]: the least clearance to an obstacle so far (infinite without obstacles).
    pub min_clearance: f64,
    /// \[m\]: the least altitude so far (infinite where the seabed is not known).
    pub min_altitude: f64,
    /// Obstacles and seabed entered, each entry once.
    pub hits: u64,
}

impl SimVehicle {
    /// At `state` and `depth`, in `water`, its disturbance drawn from `stream` of the seed.
    pub fn new(
        model: Vehicle,
        depth_channel: DepthChannel,
        state: VehicleState,
        depth: f64,
        disturbance: DisturbanceParams,
        stream: u64,
        water: &Water,
    ) -> SimVehicle {
        let vertical = DepthState::at(depth);
        let x = state.position;
        let inside = (0..water.obstacles.len())
            .map(|i| water.hit_obstacle(i, x, vertical.depth))
            .collect();
        let mut v = SimVehicle {
            model,
            depth_channel,
            state,
            vertical,
            disturbance: Disturbance::new(disturbance, stream),
            disturbed: disturbance.is_active(),
            inside,
            in_seabed: water.seabed_at(x).is_some_and(|s| vertical.depth >= s),
            path_length: 0.0,
            min_clearance: f64::INFINITY,
            min_altitude: f64::INFINITY,
            hits: 0,
        };
        v.measure(water);
        v
    }

    /// The clearance to the nearest obstacle now \[m\].
    pub fn clearance(&self, water: &Water) -> f64 {
        water.clearance(self.state.position, self.vertical.depth)
    }

    /// The true altitude now \[m\], if known.
    pub fn altitude(&self, water: &Water) -> Option<f64> {
        water.altitude(self.state.position, self.vertical.depth)
    }

    fn measure(&mut self, water: &Water) {
        self.min_clearance = self.min_clearance.min(self.clearance(water));
        if let Some(a) = self.altitude(water) {
            self.min_altitude = self.min_altitude.min(a);
        }
    }

    /// One sample with the commands held: speed \[m/s\], yaw rate \[rad/s\], depth \[m\]
    /// within a pitch of `max_pitch_deg`. The current carries the vehicle, the depth channel
    /// follows its command at the speed the vehicle has, the GPS is lost or found by the depth,
    /// and what the vehicle enters is counted once per entry.
    pub fn step(
        &mut self,
        water: &Water,
        speed_cmd: f64,
        yaw_rate_cmd: f64,
        depth_cmd: f64,
        max_pitch_deg: f64,
    ) -> StepEvents {
        let dt = self.model.dt;
        let mut events = StepEvents {
            fix: self.disturbance.set_depth(self.vertical.depth, dt),
            ..Default::default()
        };
        let next = if self.disturbed {
            self.disturbance
                .step(&self.model, &self.state, speed_cmd, yaw_rate_cmd)
        } else {
            self.model.step(&self.state, speed_cmd, yaw_rate_cmd)
        };
        self.vertical =
            self.depth_channel
                .step(&self.vertical, depth_cmd, self.state.surge.y, max_pitch_deg);
        self.path_length += (next.position - self.state.position).norm();
        self.state = next;
        let (x, z) = (self.state.position, self.vertical.depth);
        for i in 0..self.inside.len() {
            let now_inside = water.hit_obstacle(i, x, z);
            if now_inside && !self.inside[i] {
                self.hits += 1;
                events.hits.push(Hit::Obstacle(i));
            }
            self.inside[i] = now_inside;
        }
        let on_seabed = water.seabed_at(x).is_some_and(|s| z >= s);
        if on_seabed && !self.in_seabed {
            self.hits += 1;
            events.hits.push(Hit::Seabed);
        }
        self.in_seabed = on_seabed;
        self.measure(water);
        events
    }

    /// What the navigation says now (one draw of its errors).
    pub fn navigate(&mut self, water: &Water) -> Nav {
        let s = &self.state;
        let (position, heading) = if self.disturbed {
            self.disturbance.navigate(s.position, s.heading)
        } else {
            (s.position, s.heading)
        };
        let altitude = self.altitude(water).map(|a| self.disturbance.altimeter(a));
        Nav {
            position,
            heading,
            depth: self.vertical.depth,
            altitude,
            gps: self.disturbance.has_fix(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::depth::DepthParams;
    use crate::seabed::Seabed;
    use crate::vehicle::DynamicsParams;
    use dcf::{Circle, Obstacle};

    fn vehicle(water: &Water, d: DisturbanceParams) -> SimVehicle {
        SimVehicle::new(
            Vehicle::new(&DynamicsParams::default(), 0.1).unwrap(),
            DepthChannel::new(DepthParams::default(), 0.1).unwrap(),
            VehicleState::at_rest(Vec2::new(0.0, 0.0), 0.0),
            0.0,
            d,
            0,
            water,
        )
    }

    #[test]
    fn without_depth_it_is_the_papers_vehicle_sample_for_sample() {
        let water = Water::surface(vec![Obstacle::Circle(
            Circle::new(Vec2::new(30.0, 0.0), 2.0).unwrap(),
        )]);
        let mut v = vehicle(&water, DisturbanceParams::default());
        let model = v.model;
        let mut s = v.state;
        for _ in 0..200 {
            v.step(&water, 1.0, 0.1, 0.0, 45.0);
            s = model.step(&s, 1.0, 0.1);
            assert_eq!(v.state, s);
            assert_eq!(v.vertical.depth, 0.0);
        }
        assert_eq!(
            v.clearance(&water),
            dcf::route::clearance(s.position, &water.obstacles)
        );
    }

    #[test]
    fn a_dive_over_a_low_rock_into_a_tall_one_and_onto_the_seabed_counts_each_hit() {
        let c = |x: f64| Obstacle::Circle(Circle::new(Vec2::new(x, 0.0), 2.0).unwrap());
        let water = Water {
            obstacles: vec![c(15.0), c(40.0)],
            tops: vec![Some(9.0), Some(2.0)],
            seabed: Some(Seabed::Flat(12.0)),
        };
        let mut v = vehicle(
            &water,
            DisturbanceParams {
                drift_rate: 0.05,
                gps_depth: 0.5,
                seed: 3,
                ..Default::default()
            },
        );
        let mut hits = Vec::new();
        for _ in 0..400 {
            // east at 1.5 m/s, at 6 m: over the low rock, into the tall one
            hits.extend(v.step(&water, 1.5, 0.0, 6.0, 45.0).hits);
        }
        assert_eq!(
            hits,
            vec![Hit::Obstacle(1)],
            "over the first, into the second"
        );
        assert!(
            v.min_altitude < 5.5,
            "over the low rock: {}",
            v.min_altitude
        );
        let nav = v.navigate(&water);
        assert!(!nav.gps, "no GPS at 6 m");
        assert!(
            (nav.position - v.state.position).norm() > 0.0,
            "the drift under water"
        );
        // down to the seabed
        for _ in 0..300 {
            hits.extend(v.step(&water, 1.0, 0.0, 30.0, 45.0).hits);
        }
        assert_eq!(hits.last(), Some(&Hit::Seabed));
        assert_eq!(v.hits, 2);
    }

    /// Ten minutes at 5 m with dead reckoning's drift (0.02 m/√s per axis, the dive mission's),
    /// then up: the navigation's error at the end of the dive, and after the surface fix. Over
    /// 50 seeds the error at the end is σ·√(π/2) ≈ 0.61 m on the mean (σ = 0.02·√600 per axis:
    /// a 2D random walk's distance is Rayleigh), and the fix takes it to 0.
    #[test]
    fn a_ten_minute_dive_drifts_and_the_surface_fix_resets_it() {
        let water = Water {
            obstacles: vec![],
            tops: vec![],
            seabed: Some(Seabed::Flat(30.0)),
        };
        let (mut before, mut after) = (Vec::new(), Vec::new());
        for seed in 0..50 {
            let mut v = vehicle(
                &water,
                DisturbanceParams {
                    drift_rate: 0.02,
                    gps_depth: 0.5,
                    gps_fix_time: 1.0,
                    seed,
                    ..Default::default()
                },
            );
            let error =
                |v: &mut SimVehicle| (v.navigate(&water).position - v.state.position).norm();
            // down to 5 m and ten minutes there, circling at 1.5 m/s
            let mut t = 0.0;
            while v.vertical.depth < 0.5 {
                v.step(&water, 1.5, 0.05, 5.0, 45.0);
                t += 0.1;
            }
            let down = t;
            while t < down + 600.0 {
                v.step(&water, 1.5, 0.05, 5.0, 45.0);
                t += 0.1;
            }
            before.push(error(&mut v));
            // up, and the fix
            let mut fixed = false;
            for _ in 0..600 {
                fixed |= v.step(&water, 1.5, 0.05, 0.0, 45.0).fix;
            }
            assert!(fixed, "no fix at the surface");
            after.push(error(&mut v));
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let expected = 0.02 * 600f64.sqrt() * (std::f64::consts::PI / 2.0).sqrt();
        assert!(
            (mean(&before) - expected).abs() < 0.25 * expected,
            "mean {} against {expected}",
            mean(&before)
        );
        assert!(after.iter().all(|e| *e == 0.0), "{after:?}");
        eprintln!(
            "figures: dead-reckoning error after a 10-minute dive: mean {:.2} m, most {:.2} m (50 seeds); after the surface fix: {:.2} m",
            mean(&before),
            before.iter().copied().fold(0.0, f64::max),
            mean(&after)
        );
    }
}
