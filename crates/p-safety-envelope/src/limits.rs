//! The limits as pure code: inputs with the MOOS time they were sampled go in, and a check at
//! a time says whether a limit is breached, which, by how much, and how far each one is. No
//! I/O, no clock: time is a number passed in.
//!
//! | reason | breached when |
//! |---|---|
//! | `max_depth` | NAV_DEPTH > `max_depth` (deployed or not) |
//! | `min_altitude` | NAV_ALTITUDE < `min_altitude` while deployed (an altitude of 0 or less is no reading, as MOOS-IvP's BHV_MinAltitudeX takes it) |
//! | `region` | the position outside the region (the boundary is inside) for `region_exit_time`, while deployed |
//! | `region_predicted` | with `predict`: the point the vehicle would stop at if it began stopping now, along its heading, `v·stop_latency + v²/(2·stop_decel)` ahead, is within `region_margin` of the boundary or beyond it, and nearer to it than the vehicle is (it is heading out), while deployed |
//! | `max_time` | more than `max_time` since DEPLOY became true |
//! | `nav_stale` | NAV_X, NAV_Y or NAV_DEPTH (and NAV_ALTITUDE, once heard, when `min_altitude` is set) not updated for `nav_timeout` while deployed |
//! | `guidance_silent` | no DESIRED_SPEED, DESIRED_HEADING or DESIRED_YAWRATE for `guidance_timeout` while deployed, once one has come since the deployment (or the last reset): a guidance that has not started is not silent |
//!
//! A limit of 0 is off. `DCF_COMPLETE` (the guidance's mission done) pauses `max_time` and
//! `guidance_timeout` until the guidance commands a speed above 0 again or DEPLOY becomes true
//! again: a finished mission is not a silent guidance. The navigation's timeout counts from the
//! deployment when the navigation has not come since.

use crate::region::ConvexRegion;

/// Why the envelope is breached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reason {
    Region,
    RegionPredicted,
    MaxDepth,
    MinAltitude,
    MaxTime,
    NavStale,
    GuidanceSilent,
}

impl Reason {
    pub const ALL: [Reason; 7] = [
        Reason::Region,
        Reason::RegionPredicted,
        Reason::MaxDepth,
        Reason::MinAltitude,
        Reason::MaxTime,
        Reason::NavStale,
        Reason::GuidanceSilent,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Reason::Region => "region",
            Reason::RegionPredicted => "region_predicted",
            Reason::MaxDepth => "max_depth",
            Reason::MinAltitude => "min_altitude",
            Reason::MaxTime => "max_time",
            Reason::NavStale => "nav_stale",
            Reason::GuidanceSilent => "guidance_silent",
        }
    }

    pub fn parse(s: &str) -> Option<Reason> {
        Reason::ALL.into_iter().find(|r| r.as_str() == s.trim())
    }
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The limits, each 0 (off) or positive, checked by the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    pub region: Option<ConvexRegion>,
    /// \[s\] outside the region before it is a breach.
    pub region_exit_time: f64,
    /// Whether the predicted stopping point is checked.
    pub predict: bool,
    /// \[m\]: the stopping point must stay this far inside the region.
    pub region_margin: f64,
    /// \[m/s²\]: the vehicle's deceleration once stopping (an assumption).
    pub stop_decel: f64,
    /// \[s\]: from the decision to stop to the vehicle slowing.
    pub stop_latency: f64,
    /// \[m\].
    pub max_depth: f64,
    /// \[m\].
    pub min_altitude: f64,
    /// \[s\] since DEPLOY.
    pub max_time: f64,
    /// \[s\].
    pub nav_timeout: f64,
    /// \[s\].
    pub guidance_timeout: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            region: None,
            region_exit_time: 0.5,
            predict: false,
            region_margin: 0.0,
            stop_decel: 0.25,
            stop_latency: 1.0,
            max_depth: 0.0,
            min_altitude: 0.0,
            max_time: 0.0,
            nav_timeout: 0.0,
            guidance_timeout: 0.0,
        }
    }
}

impl Limits {
    /// \[m\]: how far the vehicle goes at `speed` once it begins to stop:
    /// `v·stop_latency + v²/(2·stop_decel)`.
    pub fn stopping_distance(&self, speed: f64) -> f64 {
        let v = speed.max(0.0);
        v * self.stop_latency + v * v / (2.0 * self.stop_decel)
    }
}

/// Below this speed \[m/s\] the vehicle is taken as stopped: nothing to predict.
pub const MIN_PREDICT_SPEED: f64 = 0.05;

/// A breach: the limit, the value that broke it, and the limit's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breach {
    pub reason: Reason,
    pub value: f64,
    pub limit: f64,
}

/// The navigation the envelope reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NavVar {
    X,
    Y,
    Depth,
    Altitude,
    Heading,
    Speed,
}

/// What the envelope hears.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    Nav(NavVar, f64),
    /// A DESIRED_* from the guidance: its name and value.
    Guidance(&'static str, f64),
    /// DEPLOY.
    Deploy(bool),
    /// DCF_COMPLETE = true.
    Complete,
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    value: f64,
    time: f64,
}

/// The limits and what was heard.
#[derive(Debug, Clone)]
pub struct Monitor {
    limits: Limits,
    x: Option<Sample>,
    y: Option<Sample>,
    depth: Option<Sample>,
    altitude: Option<Sample>,
    heading: Option<Sample>,
    speed: Option<Sample>,
    guidance: Option<(&'static str, f64)>,
    deployed_since: Option<f64>,
    paused: bool,
    /// When the position was first seen outside the region, in the current stretch outside.
    outside_since: Option<f64>,
    /// The timeouts count from here at the earliest (the last reset).
    restarted: f64,
}

impl Monitor {
    pub fn new(limits: Limits) -> Monitor {
        Monitor {
            limits,
            x: None,
            y: None,
            depth: None,
            altitude: None,
            heading: None,
            speed: None,
            guidance: None,
            deployed_since: None,
            paused: false,
            outside_since: None,
            restarted: f64::NEG_INFINITY,
        }
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// An input sampled at `t`. A value that is not finite is not taken (false).
    pub fn input(&mut self, input: Input, t: f64) -> bool {
        match input {
            Input::Nav(var, value) => {
                if !value.is_finite() || !t.is_finite() {
                    return false;
                }
                let s = Some(Sample { value, time: t });
                match var {
                    NavVar::X => self.x = s,
                    NavVar::Y => self.y = s,
                    NavVar::Depth => self.depth = s,
                    NavVar::Altitude => self.altitude = s,
                    NavVar::Heading => {
                        self.heading = Some(Sample {
                            value: value.rem_euclid(360.0),
                            time: t,
                        })
                    }
                    NavVar::Speed => self.speed = s,
                }
            }
            Input::Guidance(var, value) => {
                if !value.is_finite() || !t.is_finite() {
                    return false;
                }
                self.guidance = Some((var, t));
                if self.paused && var == "DESIRED_SPEED" && value > 0.0 {
                    self.paused = false;
                }
            }
            Input::Deploy(on) => {
                if on && self.deployed_since.is_none() {
                    self.deployed_since = Some(t);
                    self.paused = false;
                } else if !on {
                    self.deployed_since = None;
                    self.outside_since = None;
                }
            }
            Input::Complete => self.paused = true,
        }
        true
    }

    pub fn deployed_since(&self) -> Option<f64> {
        self.deployed_since
    }

    /// Whether DCF_COMPLETE paused the time limits.
    pub fn paused(&self) -> bool {
        self.paused
    }

    pub fn position(&self) -> Option<(f64, f64)> {
        Some((self.x?.value, self.y?.value))
    }

    pub fn depth(&self) -> Option<f64> {
        self.depth.map(|s| s.value)
    }

    pub fn heading(&self) -> Option<f64> {
        self.heading.map(|s| s.value)
    }

    /// \[s\] an altitude stays usable: `nav_timeout`, or 2 s when that is off.
    pub fn altitude_fresh_for(&self) -> f64 {
        if self.limits.nav_timeout > 0.0 {
            self.limits.nav_timeout
        } else {
            2.0
        }
    }

    /// The altitude when there is a reading (above 0) younger than
    /// [`Monitor::altitude_fresh_for`].
    pub fn fresh_altitude(&self, now: f64) -> Option<f64> {
        self.altitude
            .filter(|s| s.value > 0.0 && now - s.time <= self.altitude_fresh_for())
            .map(|s| s.value)
    }

    /// The timeouts start again at `now` and the time outside the region is forgotten (an
    /// accepted reset).
    pub fn restart(&mut self, now: f64) {
        self.restarted = now;
        self.outside_since = None;
    }

    fn deployed(&self) -> bool {
        self.deployed_since.is_some()
    }

    /// The region's distances now: (inside distance of the position, of the stopping point
    /// when predicted), positive inside.
    fn region_distances(&self) -> Option<(f64, Option<f64>)> {
        let r = self.limits.region.as_ref()?;
        let (x, y) = self.position()?;
        let now = r.inside_distance(x, y);
        let predicted = match (self.limits.predict, self.heading, self.speed) {
            (true, Some(h), Some(v)) if v.value >= MIN_PREDICT_SPEED => {
                let s = self.limits.stopping_distance(v.value);
                let a = h.value.to_radians();
                Some(r.inside_distance(x + s * a.sin(), y + s * a.cos()))
            }
            _ => None,
        };
        Some((now, predicted))
    }

    /// The oldest of the navigation that must keep coming (name, age), counted from the
    /// deployment (or the last reset) when it has not come since.
    fn nav_age(&self, now: f64) -> Option<(&'static str, f64)> {
        let from = self.deployed_since?.max(self.restarted);
        let mut vars = vec![
            ("NAV_X", self.x),
            ("NAV_Y", self.y),
            ("NAV_DEPTH", self.depth),
        ];
        if self.limits.min_altitude > 0.0 && self.altitude.is_some() {
            vars.push(("NAV_ALTITUDE", self.altitude));
        }
        vars.into_iter()
            .map(|(k, s)| (k, now - s.map_or(from, |s| s.time.max(from))))
            .fold(
                None,
                |oldest: Option<(&'static str, f64)>, (k, age)| match oldest {
                    Some((_, a)) if a >= age => oldest,
                    _ => Some((k, age)),
                },
            )
    }

    /// The guidance's silence (the last variable heard, its age), once it has been heard
    /// since the deployment (or the last reset); None before.
    fn guidance_age(&self, now: f64) -> Option<(&'static str, f64)> {
        let from = self.deployed_since?.max(self.restarted);
        match self.guidance {
            Some((k, t)) if t >= from => Some((k, now - t)),
            _ => None,
        }
    }

    /// Each limit that is broken at this instant, in the order they are checked: max_depth,
    /// min_altitude, region (outside now), region_predicted, max_time, nav_stale,
    /// guidance_silent. The region's exit time is not waited for here.
    fn instant(&self, now: f64) -> Vec<Breach> {
        let l = &self.limits;
        let mut v = Vec::new();
        let b = |reason, value, limit| Breach {
            reason,
            value,
            limit,
        };
        if l.max_depth > 0.0
            && let Some(d) = self.depth
            && d.value > l.max_depth
        {
            v.push(b(Reason::MaxDepth, d.value, l.max_depth));
        }
        if !self.deployed() {
            return v;
        }
        if l.min_altitude > 0.0
            && let Some(a) = self.altitude
            && a.value > 0.0
            && a.value < l.min_altitude
        {
            v.push(b(Reason::MinAltitude, a.value, l.min_altitude));
        }
        if let Some((d_now, predicted)) = self.region_distances() {
            if d_now < 0.0 {
                v.push(b(Reason::Region, -d_now, 0.0));
            }
            if let Some(d) = predicted
                && d < l.region_margin
                && d < d_now
            {
                v.push(b(Reason::RegionPredicted, d, l.region_margin));
            }
        }
        if let Some(t0) = self.deployed_since
            && l.max_time > 0.0
            && !self.paused
            && now - t0 > l.max_time
        {
            v.push(b(Reason::MaxTime, now - t0, l.max_time));
        }
        if l.nav_timeout > 0.0
            && let Some((_, age)) = self.nav_age(now)
            && age > l.nav_timeout
        {
            v.push(b(Reason::NavStale, age, l.nav_timeout));
        }
        if l.guidance_timeout > 0.0
            && !self.paused
            && let Some((_, age)) = self.guidance_age(now)
            && age > l.guidance_timeout
        {
            v.push(b(Reason::GuidanceSilent, age, l.guidance_timeout));
        }
        v
    }

    /// The check at `now`: the first limit breached, if any. The region is breached once the
    /// position has been outside for `region_exit_time` (counted from the first sample seen
    /// outside, whether or not samples still come).
    pub fn check(&mut self, now: f64) -> Option<Breach> {
        let instant = self.instant(now);
        let outside = instant.iter().find(|b| b.reason == Reason::Region);
        match outside {
            Some(_) => {
                if self.outside_since.is_none() {
                    let t = match (self.x, self.y) {
                        (Some(x), Some(y)) => x.time.max(y.time).min(now),
                        _ => now,
                    };
                    self.outside_since = Some(t);
                }
            }
            None => self.outside_since = None,
        }
        let exit_time = self.limits.region_exit_time;
        instant.into_iter().find(|b| {
            b.reason != Reason::Region
                || self
                    .outside_since
                    .is_some_and(|t| now - t >= exit_time - 1e-9)
        })
    }

    /// The first limit broken at this instant, if any (the region without its exit time):
    /// what refuses a reset. The guidance's silence is not among them: a reset starts its
    /// clock again.
    pub fn holding(&self, now: f64) -> Option<Breach> {
        self.instant(now)
            .into_iter()
            .find(|b| b.reason != Reason::GuidanceSilent)
    }

    /// One line per limit: its value, and how far the vehicle is from it.
    pub fn margins(&self, now: f64) -> Vec<String> {
        let l = &self.limits;
        let mut v = Vec::new();
        let off = |name: &str| format!("{name}: off");
        v.push(match (&l.region, self.region_distances()) {
            (None, _) => off("region"),
            (Some(_), None) => "region: no NAV_X/NAV_Y yet".into(),
            (Some(_), Some((d, p))) => {
                let here = if d >= 0.0 {
                    format!("{d:.1} m inside")
                } else {
                    format!("{:.1} m OUTSIDE", -d)
                };
                let pred = match (l.predict, p) {
                    (false, _) => String::new(),
                    (true, Some(p)) => format!(
                        " (predicted {p:.1} m, margin {} m, stopping {:.1} m)",
                        l.region_margin,
                        self.speed.map_or(0.0, |s| l.stopping_distance(s.value))
                    ),
                    (true, None) => " (predicted: stopped, or no NAV_SPEED/NAV_HEADING)".into(),
                };
                let since = self
                    .outside_since
                    .map_or(String::new(), |t| format!(", outside for {:.1} s", now - t));
                format!("region: {here}{pred}{since}")
            }
        });
        v.push(if l.max_depth > 0.0 {
            match self.depth {
                Some(d) => format!(
                    "max_depth {:.1} m: {:.1} m to go (depth {:.1} m)",
                    l.max_depth,
                    l.max_depth - d.value,
                    d.value
                ),
                None => format!("max_depth {:.1} m: no NAV_DEPTH yet", l.max_depth),
            }
        } else {
            off("max_depth")
        });
        v.push(if l.min_altitude > 0.0 {
            match self.altitude {
                Some(a) if a.value > 0.0 => format!(
                    "min_altitude {:.1} m: {:.1} m to spare (altitude {:.1} m, {:.1} s ago)",
                    l.min_altitude,
                    a.value - l.min_altitude,
                    a.value,
                    now - a.time
                ),
                Some(a) => format!(
                    "min_altitude {:.1} m: no reading (NAV_ALTITUDE {:.1}, {:.1} s ago)",
                    l.min_altitude,
                    a.value,
                    now - a.time
                ),
                None => format!("min_altitude {:.1} m: no NAV_ALTITUDE", l.min_altitude),
            }
        } else {
            off("min_altitude")
        });
        v.push(match (l.max_time > 0.0, self.deployed_since) {
            (false, _) => off("max_time"),
            (true, None) => format!("max_time {} s: not deployed", l.max_time),
            (true, Some(t0)) => format!(
                "max_time {} s: {:.1} s left{}",
                l.max_time,
                l.max_time - (now - t0),
                if self.paused {
                    " (paused: DCF_COMPLETE)"
                } else {
                    ""
                }
            ),
        });
        v.push(match (l.nav_timeout > 0.0, self.nav_age(now)) {
            (false, _) => off("nav"),
            (true, None) => format!("nav: not deployed (limit {} s)", l.nav_timeout),
            (true, Some((k, age))) => {
                format!("nav: oldest {k} {age:.1} s ago (limit {} s)", l.nav_timeout)
            }
        });
        v.push(match (l.guidance_timeout > 0.0, self.guidance_age(now)) {
            (false, _) => off("guidance"),
            (true, None) if self.deployed() => format!(
                "guidance: no DESIRED_* since the deployment or the reset (limit {} s, from the first)",
                l.guidance_timeout
            ),
            (true, None) => format!("guidance: not deployed (limit {} s)", l.guidance_timeout),
            (true, Some((k, age))) => format!(
                "guidance: last {k} {age:.1} s ago (limit {} s){}",
                l.guidance_timeout,
                if self.paused {
                    " (paused: DCF_COMPLETE)"
                } else {
                    ""
                }
            ),
        });
        v
    }
}

#[cfg(test)]
mod tests;
