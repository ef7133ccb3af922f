//! The depth command: a way-point's depth or altitude turned into `DESIRED_DEPTH`, within the
//! vehicle's limits. This project's extension (the paper works at one depth).
//!
//! - **Depth:** the goal itself, clamped.
//! - **Altitude:** the seabed under the vehicle (its depth plus the measured altitude),
//!   tracked by a critically damped second-order filter of time constant `seabed_filter`
//!   (its depth and its rate of change: `ŝ' = ṙ + (2/T)e`, `ṙ' = e/T²`, `e = s − ŝ`, which
//!   follows a sloping bottom without lag), led by `lead_time` (the front seat's depth loop
//!   lags a moving command by its time constant: `ŝ + ṙ·lead_time`), and the target then moved
//!   toward `seabed − altitude` by at most `rate_limit` m/s, so that altimeter noise and a
//!   rough bottom do not reach the fins.
//! - **Limits, always, and on the raw measurement:** never deeper than `max_depth`, never
//!   closer to the seabed than `min_altitude` (from the altitude measured now, not the
//!   filtered one: a shoal rising under the vehicle is honoured at once, and from where a
//!   rising seabed will be `lead_time` ahead, whichever is shallower), never above the
//!   surface. Every clamp is counted.
//! - **NaN:** a depth or altitude that is not a finite number is no measurement; the command
//!   is always a finite depth in `[0, max_depth]`.

/// What a leg asks of the vertical channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthGoal {
    /// A depth \[m, positive down\].
    Depth(f64),
    /// A height above the seabed \[m\].
    Altitude(f64),
}

impl DepthGoal {
    /// At the surface.
    pub const SURFACE: DepthGoal = DepthGoal::Depth(0.0);
}

/// The vehicle's vertical limits and the altitude mode's smoothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthLimits {
    /// \[m\]: no command deeper.
    pub max_depth: f64,
    /// \[m\]: no command closer to the seabed, where the altitude is known.
    pub min_altitude: f64,
    /// \[s\]: the seabed estimate's low-pass time constant (altitude mode).
    pub seabed_filter: f64,
    /// \[m/s\]: the fastest the altitude mode's target moves.
    pub rate_limit: f64,
    /// \[s\]: how far ahead the altitude mode leads the seabed's change (the depth loop's lag).
    pub lead_time: f64,
}

impl Default for DepthLimits {
    /// The Iver 2's rated depth (100 m), 2 m off the bottom, a 2 s filter, 0.5 m/s (the
    /// vertical rate a typical depth loop makes) and a 3 s lead (the simulated depth loop's
    /// time constant; assumptions, named as such in the docs).
    fn default() -> Self {
        DepthLimits {
            max_depth: 100.0,
            min_altitude: 2.0,
            seabed_filter: 2.0,
            rate_limit: 0.5,
            lead_time: 3.0,
        }
    }
}

/// How often each limit changed a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DepthClamps {
    /// Held deeper than `max_depth`.
    pub max_depth: u64,
    /// Held shallower to keep `min_altitude`.
    pub min_altitude: u64,
    /// Held at the surface (a target above it).
    pub surface: u64,
    /// A goal, depth or altitude that was not a finite number.
    pub not_finite: u64,
}

impl DepthClamps {
    pub fn total(&self) -> u64 {
        self.max_depth + self.min_altitude + self.surface + self.not_finite
    }
}

/// The depth command's state: the seabed estimate and the last target.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthCommander {
    pub limits: DepthLimits,
    /// The seabed's depth under the vehicle and its rate of change (altitude mode).
    seabed: Option<(f64, f64)>,
    target: Option<f64>,
    pub clamps: DepthClamps,
}

impl DepthCommander {
    pub fn new(limits: DepthLimits) -> DepthCommander {
        DepthCommander {
            limits,
            seabed: None,
            target: None,
            clamps: DepthClamps::default(),
        }
    }

    /// The filtered seabed depth under the vehicle \[m\], once an altitude has been measured.
    pub fn seabed(&self) -> Option<f64> {
        self.seabed.map(|s| s.0)
    }

    /// One step of `dt` seconds: `goal` with the vehicle at `depth` and `altitude` above the
    /// seabed (either None when not measured), the depth to command.
    pub fn step(
        &mut self,
        goal: DepthGoal,
        depth: Option<f64>,
        altitude: Option<f64>,
        dt: f64,
    ) -> f64 {
        let depth = depth.filter(|d| d.is_finite());
        let altitude = altitude.filter(|a| a.is_finite());
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        // the seabed under the vehicle, measured now and filtered
        let seabed_now = match (depth, altitude) {
            (Some(d), Some(a)) => Some(d + a),
            _ => None,
        };
        if let Some(s) = seabed_now {
            let t = self.limits.seabed_filter;
            self.seabed = Some(match self.seabed {
                Some((f, r)) if t > 0.0 => {
                    // critically damped: the poles at -1/T, stable for dt < T (semi-implicit)
                    let e = s - f;
                    let r = r + e / (t * t) * dt;
                    (f + (r + 2.0 * e / t) * dt, r)
                }
                _ => (s, 0.0),
            });
        }
        let lead = self.limits.lead_time.max(0.0);
        let wanted = match goal {
            DepthGoal::Depth(d) if d.is_finite() => Some(d),
            DepthGoal::Altitude(a) if a.is_finite() => self.seabed.map(|(s, r)| s + r * lead - a),
            _ => {
                self.clamps.not_finite += 1;
                None
            }
        };
        let mut cmd = match (wanted, goal) {
            (Some(w), DepthGoal::Altitude(_)) => {
                // moved toward the wanted depth by at most rate_limit·dt, from the last target
                // (or, at first, from where the vehicle is)
                let from = self.target.or(depth).unwrap_or(w);
                let step = self.limits.rate_limit.max(0.0) * dt;
                if self.limits.rate_limit > 0.0 {
                    from + (w - from).clamp(-step, step)
                } else {
                    w
                }
            }
            (Some(w), _) => w,
            // nothing to go by: hold the last target, or where the vehicle is, or the surface
            (None, _) => self.target.or(depth).unwrap_or(0.0),
        };
        if !cmd.is_finite() {
            self.clamps.not_finite += 1;
            cmd = 0.0;
        }
        // the limits, on the raw measurement, and on where a rising seabed will be by the time
        // the depth loop gets there (the shallower of the two)
        // (the rate no faster than the target may move: a rock's edge under the vehicle is a
        // step, not a slope to extrapolate)
        let ahead = self
            .seabed
            .map(|(s, r)| s + r.clamp(-self.limits.rate_limit.max(0.0), 0.0) * lead)
            .unwrap_or(f64::INFINITY);
        if let Some(s) = seabed_now.map(|s| s.min(ahead))
            && cmd > s - self.limits.min_altitude
        {
            self.clamps.min_altitude += 1;
            cmd = s - self.limits.min_altitude;
        }
        if cmd > self.limits.max_depth {
            self.clamps.max_depth += 1;
            cmd = self.limits.max_depth;
        }
        if cmd < 0.0 {
            // a target above the surface is the surface; a seabed too shallow for the
            // minimum altitude is not counted twice
            if wanted.is_some_and(|w| w < 0.0) {
                self.clamps.surface += 1;
            }
            cmd = 0.0;
        }
        self.target = Some(cmd);
        cmd
    }
}

impl DepthCommander {
    /// The depth command kept `min_altitude` above the tops of the rocks the vehicle passes
    /// over: `rocks` are (horizontal signed distance \[m\], top depth \[m\]) of the known rocks
    /// that do not reach its depth band (those are gone round); one within `reach` metres
    /// puts a ceiling at its top less `min_altitude`, counted as a minimum-altitude clamp. The
    /// altimeter sees a rock only once the vehicle is over it; the sonar saw it coming.
    pub fn keep_over(
        &mut self,
        cmd: f64,
        rocks: impl IntoIterator<Item = (f64, f64)>,
        reach: f64,
    ) -> f64 {
        let ceiling = rocks
            .into_iter()
            .filter(|(h, t)| *h < reach && t.is_finite())
            .map(|(_, t)| t - self.limits.min_altitude)
            .fold(f64::INFINITY, f64::min);
        if cmd > ceiling {
            self.clamps.min_altitude += 1;
            let c = ceiling.max(0.0);
            self.target = Some(c);
            c
        } else {
            cmd
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_depth_goal_is_clamped_to_the_limits_and_counted() {
        let mut c = DepthCommander::new(DepthLimits {
            max_depth: 20.0,
            ..Default::default()
        });
        assert_eq!(c.step(DepthGoal::Depth(5.0), Some(0.0), None, 0.1), 5.0);
        assert_eq!(c.step(DepthGoal::Depth(50.0), Some(0.0), None, 0.1), 20.0);
        assert_eq!(c.clamps.max_depth, 1);
        assert_eq!(c.step(DepthGoal::Depth(-3.0), Some(0.0), None, 0.1), 0.0);
        assert_eq!(c.clamps.surface, 1);
        // 8 m of water under a vehicle at 5 m: no deeper than 6 m at 2 m altitude
        assert_eq!(
            c.step(DepthGoal::Depth(10.0), Some(5.0), Some(3.0), 0.1),
            6.0
        );
        assert_eq!(c.clamps.min_altitude, 1);
        // NaN never reaches the command: the last target is held
        assert_eq!(
            c.step(DepthGoal::Depth(f64::NAN), Some(5.0), None, 0.1),
            6.0
        );
        assert_eq!(c.clamps.not_finite, 1);
        assert_eq!(
            c.step(
                DepthGoal::Depth(4.0),
                Some(f64::NAN),
                Some(f64::INFINITY),
                0.1
            ),
            4.0
        );
    }

    #[test]
    fn an_altitude_goal_follows_the_seabed_smoothly_and_never_too_close() {
        let mut c = DepthCommander::new(DepthLimits::default());
        // a flat seabed at 20 m: the target goes from the vehicle's depth toward 17 m at 0.5 m/s
        let mut cmd = 0.0;
        let mut last = Vec::new();
        for k in 0..600 {
            let noise = if k % 2 == 0 { 0.3 } else { -0.3 };
            cmd = c.step(
                DepthGoal::Altitude(3.0),
                Some(cmd),
                Some(20.0 - cmd + noise),
                0.1,
            );
            if k == 9 {
                assert!((cmd - 0.5).abs() < 1e-9, "1 s at 0.5 m/s: {cmd}");
            }
            if k >= 500 {
                last.push(cmd);
            }
        }
        // the altimeter's ±0.3 m reaches the command filtered: its mean right, its swing a
        // sixth of the noise's
        let mean = last.iter().sum::<f64>() / last.len() as f64;
        let swing = last.iter().map(|c| (c - mean).abs()).fold(0.0, f64::max);
        assert!((mean - 17.0).abs() < 0.01, "{mean}");
        assert!(swing < 0.05, "{swing}");
        // a shoal: the seabed comes up to 18 m under a vehicle at 17 m; the filter would be
        // slow, the minimum altitude is kept at once
        let cmd = c.step(DepthGoal::Altitude(3.0), Some(17.0), Some(1.0), 0.1);
        assert_eq!(cmd, 16.0);
        assert_eq!(c.clamps.min_altitude, 1);
    }

    #[test]
    fn a_rock_passed_over_keeps_the_minimum_altitude_under_the_vehicle() {
        let mut c = DepthCommander::new(DepthLimits::default());
        // a rock 2 m off with its top at 7 m: no deeper than 5 m over it
        assert_eq!(c.keep_over(6.0, [(2.0, 7.0), (30.0, 3.0)], 4.0), 5.0);
        assert_eq!(c.clamps.min_altitude, 1);
        // out of reach, or the command already above: unchanged
        assert_eq!(c.keep_over(6.0, [(5.0, 7.0)], 4.0), 6.0);
        assert_eq!(c.keep_over(4.0, [(1.0, 7.0)], 4.0), 4.0);
        // never above the surface
        assert_eq!(c.keep_over(4.0, [(0.0, 1.0)], 4.0), 0.0);
        assert_eq!(c.clamps.min_altitude, 2);
    }
}
