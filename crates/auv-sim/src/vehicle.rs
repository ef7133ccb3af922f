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
    /// The speed through the water \[m/s\] from which the vehicle has its whole yaw rate: a
    /// vehicle steered by fins or a rudder turns only while it makes way, and below this speed
    /// its yaw-rate command is bounded by `w_max · v / steerage_speed` (uSimMarine's rudder,
    /// whose turn scales with thrust, is of this kind). 0, the default: the paper's vehicle,
    /// whose yaw lag does not depend on the speed (eqs 17-18).
    pub steerage_speed: f64,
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
            steerage_speed: 0.0,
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
    /// [`DynamicsParams::steerage_speed`] \[m/s\]; 0: the yaw rate does not depend on speed.
    pub steerage_speed: f64,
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
            steerage_speed: if p.steerage_speed.is_finite() && p.steerage_speed >= 0.0 {
                p.steerage_speed
            } else {
                return Err(SimError::Invalid {
                    name: "steerage_speed",
                    value: p.steerage_speed,
                    why: "must be finite and >= 0 (0: the yaw rate does not depend on speed)",
                });
            },
        })
    }

    /// The yaw-rate command the vehicle can follow at speed `v`: all of it at or above the
    /// steerage speed, a share `v / steerage_speed` of the limit below it, none at rest.
    #[inline]
    pub fn steerable(&self, v: f64, yaw_rate_cmd: f64) -> f64 {
        if self.steerage_speed > 0.0 {
            let bound = self.yaw.max * (v / self.steerage_speed).clamp(0.0, 1.0);
            yaw_rate_cmd.clamp(-bound, bound)
        } else {
            yaw_rate_cmd
        }
    }

    /// One sample: both lags with the held commands (the yaw rate's bounded by the speed it
    /// starts at, see [`steerable`](Vehicle::steerable)), then the kinematics
    /// `φ⁺ = φ + T/2·(ω + ω⁺)`, `p⁺ = p + T/2·(v·h + v⁺·h⁺)`.
    #[inline]
    pub fn step(&self, s: &VehicleState, speed_cmd: f64, yaw_rate_cmd: f64) -> VehicleState {
        let surge = self.surge.step(s.surge, speed_cmd);
        let yaw = self
            .yaw
            .step(s.yaw, self.steerable(s.surge.y, yaw_rate_cmd));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Without steerage the paper's vehicle turns on the spot; with it, a vehicle at rest does
    /// not turn at all, and one at half the steerage speed turns at most half the limit.
    #[test]
    fn a_vehicle_with_a_steerage_speed_turns_only_while_it_makes_way() {
        let paper = Vehicle::new(&DynamicsParams::default(), 0.1).unwrap();
        let finned = Vehicle::new(
            &DynamicsParams {
                steerage_speed: 0.5,
                ..Default::default()
            },
            0.1,
        )
        .unwrap();
        let turn = |v: &Vehicle, speed_cmd: f64| {
            let mut s = VehicleState::at_rest(Vec2::new(0.0, 0.0), 0.0);
            for _ in 0..100 {
                s = v.step(&s, speed_cmd, 1.0);
            }
            s
        };
        assert!(
            turn(&paper, 0.0).heading > 3.0,
            "the paper's vehicle turns in place"
        );
        let at_rest = turn(&finned, 0.0);
        assert_eq!(at_rest.heading, 0.0, "no way, no turn");
        let w_max = DynamicsParams::default().limits().w_max;
        let slow = turn(&finned, 0.25);
        assert!((slow.surge.y - 0.25).abs() < 1e-3);
        assert!(
            (slow.yaw.y - 0.5 * w_max).abs() < 1e-3,
            "half the steerage speed, half the yaw rate: {} of {w_max}",
            slow.yaw.y
        );
        let fast = turn(&finned, 1.0);
        assert!((fast.yaw.y - w_max).abs() < 1e-6, "{}", fast.yaw.y);
        assert!(
            Vehicle::new(
                &DynamicsParams {
                    steerage_speed: -1.0,
                    ..Default::default()
                },
                0.1
            )
            .is_err()
        );
    }
}
