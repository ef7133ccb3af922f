//! The vehicle: surge-speed and yaw-rate lags (eqs 17-18, Tables I and III)
//! and the kinematics without sideslip.

use crate::error::SimError;
use crate::lag::{LagState, SecondOrderLag};
use dcf::Vec2;
use dcf::frames::{KNOT, deg_to_rad, heading_vector};

/// Dynamics parameters in the scenario's units (Table I; Table III limits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsParams {
    pub t_v: f64,
    pub zeta_v: f64,
    pub t_w: f64,
    pub zeta_w: f64,
    pub v_max_kts: f64,
    pub a_max_kts_s: f64,
    pub w_max_deg_s: f64,
    pub alpha_max_deg_s2: f64,
}

impl Default for DynamicsParams {
    /// Table I and Table III.
    fn default() -> Self {
        DynamicsParams {
            t_v: 0.288,
            zeta_v: 0.622,
            t_w: 0.341,
            zeta_w: 0.470,
            v_max_kts: 3.0,
            a_max_kts_s: 1.5,
            w_max_deg_s: 38.0,
            alpha_max_deg_s2: 16.0,
        }
    }
}

impl DynamicsParams {
    /// The limits in SI units (× 0.514444 m/s per kt, × π/180 rad per degree).
    pub fn limits(&self) -> dcf::Limits {
        dcf::Limits {
            v_max: self.v_max_kts * KNOT,
            a_max: self.a_max_kts_s * KNOT,
            w_max: deg_to_rad(self.w_max_deg_s),
            alpha_max: deg_to_rad(self.alpha_max_deg_s2),
        }
    }
}

/// The vehicle's full state in the paper's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// Position \[m\].
    pub position: Vec2,
    /// Heading φ \[rad\], never wrapped.
    pub heading: f64,
    /// Surge lag `\[v, v̇\]`.
    pub surge: LagState,
    /// Yaw lag `\[ω, ω̇\]`.
    pub yaw: LagState,
}

impl VehicleState {
    /// At rest at `position` on heading φ.
    pub fn at_rest(position: Vec2, heading: f64) -> Self {
        VehicleState {
            position,
            heading,
            surge: LagState::default(),
            yaw: LagState::default(),
        }
    }

    /// The measurement the guidance sees.
    pub fn measured(&self) -> dcf::MeasuredState {
        dcf::MeasuredState {
            position: self.position,
            heading: self.heading,
            speed: self.surge.y,
            accel: self.surge.yd,
            yaw_rate: self.yaw.y,
        }
    }
}

/// The vehicle model: both lags at one sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    pub surge: SecondOrderLag,
    pub yaw: SecondOrderLag,
    pub dt: f64,
}

impl Vehicle {
    /// Speed in `\[0, v_max\]` (no backing up), rate `a_max`; yaw rate in
    /// `±w_max`, rate `alpha_max`.
    pub fn new(p: &DynamicsParams, dt: f64) -> Result<Self, SimError> {
        let l = p.limits();
        Ok(Vehicle {
            surge: SecondOrderLag::new(p.t_v, p.zeta_v, dt, 0.0, l.v_max, l.a_max)?,
            yaw: SecondOrderLag::new(p.t_w, p.zeta_w, dt, -l.w_max, l.w_max, l.alpha_max)?,
            dt,
        })
    }

    /// One sample: both lags with the held commands, then the kinematics
    /// `φ⁺ = φ + T/2·(ω + ω⁺)`, `p⁺ = p + T/2·(v·h + v⁺·h⁺)`.
    #[inline]
    pub fn step(&self, s: &VehicleState, speed_cmd: f64, yaw_rate_cmd: f64) -> VehicleState {
        let surge = self.surge.step(s.surge, speed_cmd);
        let yaw = self.yaw.step(s.yaw, yaw_rate_cmd);
        let half = self.dt / 2.0;
        let heading = s.heading + half * (s.yaw.y + yaw.y);
        let v0 = heading_vector(s.heading) * s.surge.y;
        let v1 = heading_vector(heading) * surge.y;
        let position = s.position + (v0 + v1) * half;
        VehicleState {
            position,
            heading,
            surge,
            yaw,
        }
    }

    /// [`step`](Vehicle::step) in a water current (x east, y north, m/s, held over the
    /// sample): the motion through the water, plus the current's over the ground.
    #[inline]
    pub fn step_in_current(
        &self,
        s: &VehicleState,
        speed_cmd: f64,
        yaw_rate_cmd: f64,
        current: Vec2,
    ) -> VehicleState {
        let mut next = self.step(s, speed_cmd, yaw_rate_cmd);
        next.position += current * self.dt;
        next
    }
}
