//! The vertical channel: the depth the front seat holds, through pitch, for a depth command.
//!
//! The Iver 2's front seat (UVC) flies depth itself: the backseat asks for a depth, UVC
//! pitches the vehicle and the fins do the rest. No published figures give its dynamics, so
//! the model is a stated assumption (every figure is configuration):
//!
//! - the loop asks for a vertical rate `w = (z_c − z)/τ` (a first-order lag toward the
//!   command), plus the trim that holds the vehicle against its buoyancy `b` when the
//!   command is below the surface;
//! - the rate is bounded by what the pitch can make, `v·sin(θ_max)`, and by
//!   `max_depth_rate`: a stopped vehicle has no vertical authority at all;
//! - the vehicle is positively buoyant: `ż = w − b`, so with the thruster stopped it rises at
//!   `b` to the surface, the designed safe state;
//! - the pitch follows from the rate, `θ = −asin(w/v)` (MOOS-IvP's `NAV_PITCH`: radians,
//!   nose up positive; a nose-down pitch drives the vehicle deeper);
//! - the depth never goes above the surface, `z ≥ 0`.
//!
//! Pure: the sample time is the caller's.

use crate::error::SimError;

/// The depth loop's figures (assumptions: the paper gives none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthParams {
    /// \[deg\]: the steepest pitch the loop uses (the `$OMS` max pitch, when lower, bounds
    /// it too).
    pub max_pitch_deg: f64,
    /// \[m/s\]: the fastest vertical rate, whatever the speed.
    pub max_depth_rate: f64,
    /// \[s\]: the time constant of the loop's approach to the commanded depth.
    pub time_constant: f64,
    /// \[m/s\]: how fast the stopped vehicle rises (positive buoyancy).
    pub buoyancy_rate: f64,
}

impl Default for DepthParams {
    /// 20° of pitch, 0.5 m/s and 0.025 m/s (uSimMarineV22's maximum depth rate and buoyancy
    /// rate), and a 3 s loop.
    fn default() -> Self {
        DepthParams {
            max_pitch_deg: 20.0,
            max_depth_rate: 0.5,
            time_constant: 3.0,
            buoyancy_rate: 0.025,
        }
    }
}

impl DepthParams {
    /// Every figure finite, the pitch in (0, 90) degrees, the rates and the time constant
    /// positive (the buoyancy may be 0).
    pub fn check(&self) -> Result<(), SimError> {
        let bad = |name, value, why| Err(SimError::Invalid { name, value, why });
        if !(self.max_pitch_deg > 0.0 && self.max_pitch_deg < 90.0) {
            return bad(
                "max_pitch",
                self.max_pitch_deg,
                "must be in (0, 90) degrees",
            );
        }
        if !(self.max_depth_rate > 0.0 && self.max_depth_rate.is_finite()) {
            return bad(
                "max_depth_rate",
                self.max_depth_rate,
                "must be a positive rate",
            );
        }
        if !(self.time_constant > 0.0 && self.time_constant.is_finite()) {
            return bad(
                "depth_time_constant",
                self.time_constant,
                "must be positive",
            );
        }
        if !(self.buoyancy_rate >= 0.0 && self.buoyancy_rate.is_finite()) {
            return bad("buoyancy_rate", self.buoyancy_rate, "must be >= 0");
        }
        Ok(())
    }
}

/// The vertical state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DepthState {
    /// \[m, positive down\], never negative.
    pub depth: f64,
    /// \[m/s, positive down\]: over the last sample.
    pub rate: f64,
    /// \[rad, nose up positive\].
    pub pitch: f64,
}

impl DepthState {
    /// At `depth`, level and still.
    pub fn at(depth: f64) -> DepthState {
        DepthState {
            depth: depth.max(0.0),
            rate: 0.0,
            pitch: 0.0,
        }
    }
}

/// The vertical channel at one sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthChannel {
    pub params: DepthParams,
    pub dt: f64,
}

impl DepthChannel {
    pub fn new(params: DepthParams, dt: f64) -> Result<DepthChannel, SimError> {
        params.check()?;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SimError::Invalid {
                name: "sample_time",
                value: dt,
                why: "must be positive",
            });
        }
        Ok(DepthChannel { params, dt })
    }

    /// The vertical rate the loop has at speed `v` \[m/s\] with a pitch bound of
    /// `max_pitch_deg` (the lower of the channel's and the command's).
    #[inline]
    pub fn authority(&self, v: f64, max_pitch_deg: f64) -> f64 {
        let pitch = max_pitch_deg.min(self.params.max_pitch_deg).max(0.0);
        (v.max(0.0) * pitch.to_radians().sin()).min(self.params.max_depth_rate)
    }

    /// One sample toward `depth_cmd` \[m\] at speed `v` through the water \[m/s\], pitching no
    /// more than `max_pitch_deg` (the command's bound; the channel's own applies too). A
    /// command that is not a finite number holds the depth the vehicle has.
    #[inline]
    pub fn step(&self, s: &DepthState, depth_cmd: f64, v: f64, max_pitch_deg: f64) -> DepthState {
        let p = &self.params;
        let cmd = if depth_cmd.is_finite() {
            depth_cmd.max(0.0)
        } else {
            s.depth
        };
        let bound = self.authority(v, max_pitch_deg);
        // the trim against the buoyancy only where there is a depth to hold
        let trim = if cmd > 0.0 { p.buoyancy_rate } else { 0.0 };
        let w = ((cmd - s.depth) / p.time_constant + trim).clamp(-bound, bound);
        let depth = (s.depth + (w - p.buoyancy_rate) * self.dt).max(0.0);
        let pitch = if v > 1e-6 {
            -(w / v).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        DepthState {
            depth,
            rate: (depth - s.depth) / self.dt,
            pitch,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel() -> DepthChannel {
        DepthChannel::new(DepthParams::default(), 0.1).unwrap()
    }

    #[test]
    fn the_vehicle_dives_within_its_rate_and_holds_the_depth() {
        let c = channel();
        let mut s = DepthState::at(0.0);
        let v = 1.3; // 2.5 kt, a survey speed
        let bound = c.authority(v, 45.0);
        assert!((bound - 1.3 * 20f64.to_radians().sin()).abs() < 1e-12);
        let mut fastest: f64 = 0.0;
        for _ in 0..600 {
            s = c.step(&s, 5.0, v, 45.0);
            fastest = fastest.max(s.rate);
            assert!(
                s.pitch <= 1e-12,
                "nose down or level while diving: {}",
                s.pitch
            );
        }
        assert!(fastest <= bound - 0.025 + 1e-9, "{fastest} against {bound}");
        // trimmed against the buoyancy: no steady error
        assert!((s.depth - 5.0).abs() < 1e-6, "{}", s.depth);
        // the pitch that holds the depth drives down at the buoyancy rate
        assert!(
            (s.pitch + (0.025f64 / v).asin()).abs() < 1e-6,
            "{}",
            s.pitch
        );
        // the command's max pitch bounds the rate too
        assert!(c.authority(v, 5.0) < bound);
    }

    #[test]
    fn a_stopped_vehicle_rises_to_the_surface_and_stays_there() {
        let c = channel();
        let mut s = DepthState::at(1.0);
        for _ in 0..10 {
            s = c.step(&s, 10.0, 0.0, 45.0);
        }
        assert!(
            (s.depth - (1.0 - 0.025)).abs() < 1e-12,
            "rises at the buoyancy rate"
        );
        assert_eq!(s.pitch, 0.0);
        for _ in 0..1000 {
            s = c.step(&s, 10.0, 0.0, 45.0);
        }
        assert_eq!(s.depth, 0.0, "never above the surface");
        // under way with a surface command it stays at the surface, level
        let s = c.step(&s, 0.0, 1.5, 45.0);
        assert_eq!((s.depth, s.pitch), (0.0, 0.0));
        // a NaN command holds the depth (less the buoyancy it cannot trim without a command)
        let s = c.step(&DepthState::at(3.0), f64::NAN, 1.5, 45.0);
        assert!(s.depth.is_finite() && (s.depth - 3.0).abs() < 0.01);
    }

    #[test]
    fn bad_figures_are_refused() {
        for p in [
            DepthParams {
                max_pitch_deg: 95.0,
                ..Default::default()
            },
            DepthParams {
                max_depth_rate: 0.0,
                ..Default::default()
            },
            DepthParams {
                time_constant: f64::NAN,
                ..Default::default()
            },
            DepthParams {
                buoyancy_rate: -0.1,
                ..Default::default()
            },
        ] {
            assert!(DepthChannel::new(p, 0.1).is_err(), "{p:?}");
        }
    }
}
