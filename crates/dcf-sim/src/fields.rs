//! Seeded random cluttered fields, a solvability check, and the success rate
//! of a profile over many fields.

use crate::batch::{BatchOptions, profile_name, run_batch};
use crate::plot::plot_svg;
use crate::scenario::{ObstacleSpec, Scenario, SeabedSpec, VehicleSpec};
use dcf::{Circle, DepthGoal, Obstacle, Polygon, Profile, Vec2};
use std::collections::VecDeque;
use std::fmt;
use std::path::Path;

/// The fields' generator: SplitMix64, the one auv-sim's disturbances draw from.
pub use auv_sim::Rng;

/// The field's water-space: start west, way-point east, clutter between.
pub const WIDTH: f64 = 80.0;
pub const HEIGHT: f64 = 50.0;
/// Clearance a path must keep from every obstacle for the field to count as
/// solvable \[m\] (the robust margin of 1 m plus half a metre).
pub const SOLVABLE_CLEARANCE: f64 = 1.5;

/// Which generator makes the fields.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Family {
    /// 10 to 22 obstacles of 0.8 to 4 m, placed independently (they may touch or overlap).
    #[default]
    Classic,
    /// 25 to 40 smaller obstacles (0.8 to 2.8 m) with gaps of at least 2.5 m between any two
    /// (between their bounding circles, so the true gap may be wider): a maze of narrow passages.
    Dense,
    /// The water column: the classic family's obstacles as rocks with tops drawn at random
    /// (half of them stop below the constant-depth profiles' band at [`COLUMN_DEPTH`], a quarter
    /// reach the surface, a quarter stop between the surface and that depth), over a seabed
    /// that shoals to the east with a shoal under the route ([`column_field`]).
    Column,
    /// The water column with the rocks' tops drawn uniformly: a quarter reach the surface, the
    /// rest stop anywhere between 0.5 m down and 1 m above the seabed (about half of all the
    /// rocks below the constant-depth band, some within it), over [`column_field`]'s seabed
    /// ([`column_uniform_field`]).
    ColumnUniform,
}

impl Family {
    pub fn name(self) -> &'static str {
        match self {
            Family::Classic => "classic",
            Family::Dense => "dense",
            Family::Column => "column",
            Family::ColumnUniform => "column-uniform",
        }
    }
}

/// Random field number `index` of `family` with seed `seed`.
pub fn field_of(family: Family, seed: u64, index: usize) -> Scenario {
    match family {
        Family::Classic => field(seed, index),
        Family::Dense => dense_field(seed, index),
        Family::Column => column_field(seed, index),
        Family::ColumnUniform => column_uniform_field(seed, index),
    }
}

/// The constant-depth profiles' depth in the column family \[m\].
pub const COLUMN_DEPTH: f64 = 4.0;
/// The constant-altitude profile's altitude in the column family \[m\].
pub const COLUMN_ALTITUDE: f64 = 4.0;
/// The vertical margin below the vehicle the column family's rocks are drawn about \[m\]:
/// the larger of pGuideDCF's `depth_margin` (1 m) and `min_altitude` (2 m), which the depth
/// band keeps below the vehicle.
pub const COLUMN_MARGIN: f64 = 2.0;

/// The column family's seabed \[m, positive down\]: 14 m at x = 0, shoaling 0.05 m per metre
/// east, and a shoal of height `h` and width `sigma` (a Gaussian) at `c`, as a 1 m grid over
/// the water-space and 15 m around it.
fn column_seabed(c: Vec2, h: f64, sigma: f64) -> auv_sim::Bathymetry {
    let (x0, y0, cell) = (-15.0, -15.0, 1.0);
    let (cols, rows) = ((WIDTH + 30.0) as usize, (HEIGHT + 30.0) as usize);
    let depth =
        |p: Vec2| 14.0 - 0.05 * p.x - h * (-(p - c).norm_squared() / (2.0 * sigma * sigma)).exp();
    let mut depths = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        // row 0 the northernmost
        let y = y0 + (rows - 1 - r) as f64 * cell + cell / 2.0;
        for k in 0..cols {
            depths.push(depth(Vec2::new(x0 + k as f64 * cell + cell / 2.0, y)));
        }
    }
    auv_sim::Bathymetry {
        cols,
        rows,
        cell,
        sw_centre: Vec2::new(x0 + cell / 2.0, y0 + cell / 2.0),
        depths,
    }
}

/// The column family: [`field`]'s obstacles (the same field for the same seed and index) as
/// rocks with tops, over [`column_seabed`] with a shoal of 3 to 6 m, 6 to 12 m wide, centred on
/// the straight route between 30 % and 70 % of the way. Each rock's top, drawn from its own
/// stream: with probability 1/2 below the constant-depth band (between `COLUMN_DEPTH +
/// COLUMN_MARGIN + 0.5` and 1 m above the seabed there, where there is room; else it reaches
/// up as the next case), with 1/4 up to the surface (no top), with 1/4 between 0.5 m and
/// `COLUMN_DEPTH − 0.5` (a rock a vehicle at that depth must go round).
pub fn column_field(seed: u64, index: usize) -> Scenario {
    let mut scn = field(seed, index);
    scn.name = Some(format!("column-{seed}-{index}"));
    let mut rng = Rng::new(
        (seed ^ 0xC011_0A11_5EAB_ED00) ^ (index as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93),
    );
    let v = &scn.vehicles[0];
    let (a, b) = (v.start, v.waypoints[0]);
    let c = a + (b - a) * rng.uniform(0.3, 0.7);
    let grid = column_seabed(c, rng.uniform(3.0, 6.0), rng.uniform(6.0, 12.0));
    for o in &mut scn.obstacles {
        let here = grid.depth_at(o.obstacle.location()).unwrap_or(14.0);
        let u = rng.uniform(0.0, 1.0);
        let low = (COLUMN_DEPTH + COLUMN_MARGIN + 0.5, here - 1.0);
        o.top_depth = if u < 0.5 && low.1 > low.0 {
            Some(rng.uniform(low.0, low.1))
        } else if u < 0.75 {
            None
        } else {
            Some(rng.uniform(0.5, COLUMN_DEPTH - 0.5))
        };
    }
    scn.seabed = Some(SeabedSpec::Given(auv_sim::Seabed::Grid(grid)));
    scn
}

/// The column family's field `index` with its rocks' tops drawn again, uniformly: with
/// probability 1/4 up to the surface (no top), else between 0.5 m down and 1 m above the
/// seabed at the rock (from a stream of its own: the rocks, the seabed, the start and the
/// way-point are [`column_field`]'s).
pub fn column_uniform_field(seed: u64, index: usize) -> Scenario {
    let mut scn = column_field(seed, index);
    scn.name = Some(format!("column-uniform-{seed}-{index}"));
    let mut rng = Rng::new(
        (seed ^ 0x0B1F_0A11_70B5_D3E7) ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    let Some(SeabedSpec::Given(seabed)) = scn.seabed.clone() else {
        return scn;
    };
    for o in &mut scn.obstacles {
        let here = seabed.depth_at(o.obstacle.location()).unwrap_or(14.0);
        let u = rng.uniform(0.0, 1.0);
        let t = rng.uniform(0.5, (here - 1.0).max(0.5));
        o.top_depth = if u < 0.25 { None } else { Some(t) };
    }
    scn
}

/// The least gap between two obstacles of the dense family, between bounding circles \[m\].
pub const DENSE_MIN_GAP: f64 = 2.5;

/// A random obstacle centred at `c`: a circle of radius `circle` (range) with probability 0.65,
/// else a convex polygon of 3 to 6 vertices on an ellipse of semi-axis `poly` (range).
fn random_obstacle(
    rng: &mut Rng,
    c: Vec2,
    circle: (f64, f64),
    poly: (f64, f64),
) -> Option<Obstacle> {
    if rng.uniform(0.0, 1.0) < 0.65 {
        return Some(Obstacle::Circle(
            Circle::new(c, rng.uniform(circle.0, circle.1)).expect("radius > 0"),
        ));
    }
    let k = 3 + (rng.next_u64() % 4) as usize;
    let r = rng.uniform(poly.0, poly.1);
    let rot = rng.uniform(0.0, std::f64::consts::TAU);
    let stretch = rng.uniform(0.5, 1.0);
    let vs = (0..k)
        .map(|j| {
            let a = rot + j as f64 * std::f64::consts::TAU / k as f64;
            let (ca, sa) = (a.cos() * r, a.sin() * r * stretch);
            c + Vec2::new(
                ca * rot.cos() - sa * rot.sin(),
                ca * rot.sin() + sa * rot.cos(),
            )
        })
        .collect();
    Polygon::new(vs).ok().map(Obstacle::Polygon)
}

/// Where a generated field's vehicle starts, heading where, and its way-point: the start on
/// the west side (x = 5 m), the way-point on the east (x = 75 m), each at y in [15, 35] m, the
/// heading within 60° of east.
#[derive(Debug, Clone, Copy)]
struct Ends {
    start: Vec2,
    goal: Vec2,
    heading_deg: f64,
}

impl Ends {
    fn draw(rng: &mut Rng) -> Ends {
        let start = Vec2::new(5.0, rng.uniform(15.0, 35.0));
        let goal = Vec2::new(75.0, rng.uniform(15.0, 35.0));
        let heading_deg = 90.0 + rng.uniform(-60.0, 60.0);
        Ends {
            start,
            goal,
            heading_deg,
        }
    }
}

/// A generated field's scenario: one vehicle `auv` from `ends` among `obstacles`, the paper
/// profile, 200 s.
fn one_vehicle(name: String, ends: Ends, obstacles: Vec<ObstacleSpec>) -> Scenario {
    Scenario {
        name: Some(name),
        profile: Profile::Paper,
        dt: None,
        t_max: Some(200.0),
        obstacles,
        vehicles: vec![VehicleSpec {
            name: Some("auv".into()),
            start: ends.start,
            heading_deg: ends.heading_deg,
            waypoints: vec![ends.goal],
            depth_goal: None,
            start_depth: 0.0,
        }],
        settings: Vec::new(),
        sweep: None,
        seabed: None,
    }
}

/// The dense family: as [`field`]'s water-space, start and way-point, with 25 to 40 obstacles
/// of 0.8 to 2.8 m kept [`DENSE_MIN_GAP`] apart (rejection sampling; a field that cannot take
/// its count in 20 000 draws keeps what it has, which never happened on seeds 1 and 2).
pub fn dense_field(seed: u64, index: usize) -> Scenario {
    let mut rng = Rng::new(
        (seed ^ 0x5DE5_E0F1_E1D5_0000) ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    let ends = Ends::draw(&mut rng);
    let (start, goal) = (ends.start, ends.goal);
    let n = 25 + (rng.next_u64() % 16) as usize;
    let mut obstacles: Vec<ObstacleSpec> = Vec::with_capacity(n);
    let mut draws = 0;
    while obstacles.len() < n && draws < 20_000 {
        draws += 1;
        let c = Vec2::new(rng.uniform(13.0, 67.0), rng.uniform(1.0, 49.0));
        let Some(o) = random_obstacle(&mut rng, c, (1.0, 3.0), (1.2, 3.4)) else {
            continue;
        };
        if o.signed_distance(start) < 4.0 || o.signed_distance(goal) < 4.0 {
            continue;
        }
        let r = o.bounding_radius();
        let apart = obstacles.iter().all(|q| {
            (q.obstacle.location() - c).norm() - q.obstacle.bounding_radius() - r >= DENSE_MIN_GAP
        });
        if apart {
            obstacles.push(ObstacleSpec {
                obstacle: o,
                label: None,
                top_depth: None,
            });
        }
    }
    one_vehicle(format!("dense-{seed}-{index}"), ends, obstacles)
}

/// Random field number `index` of the family `seed`.
pub fn field(seed: u64, index: usize) -> Scenario {
    let mut rng = Rng::new(seed ^ (index as u64).wrapping_mul(0xA24B_AED4_963E_E407));
    let ends = Ends::draw(&mut rng);
    let (start, goal) = (ends.start, ends.goal);
    let n = 10 + (rng.next_u64() % 13) as usize;
    let mut obstacles = Vec::with_capacity(n);
    while obstacles.len() < n {
        let c = Vec2::new(rng.uniform(14.0, 66.0), rng.uniform(2.0, 48.0));
        let Some(o) = random_obstacle(&mut rng, c, (0.8, 3.5), (1.2, 4.0)) else {
            continue;
        };
        if o.signed_distance(start) < 4.0 || o.signed_distance(goal) < 4.0 {
            continue;
        }
        obstacles.push(ObstacleSpec {
            obstacle: o,
            label: None,
            top_depth: None,
        });
    }
    one_vehicle(format!("field-{seed}-{index}"), ends, obstacles)
}

/// Whether a path keeping `SOLVABLE_CLEARANCE` from every obstacle joins the
/// start to the way-point (4-connected 0.5 m grid around the water-space).
pub fn solvable(scn: &Scenario) -> bool {
    solvable_at(scn, SOLVABLE_CLEARANCE)
}

/// Whether a path keeping `clearance` from every obstacle joins the start to the way-point
/// (4-connected 0.5 m grid around the water-space): a field counts at a guidance `margin` when
/// it is solvable at `margin + 0.5`.
pub fn solvable_at(scn: &Scenario, clearance: f64) -> bool {
    let cell = 0.5;
    let (x0, y0) = (-15.0, -15.0);
    let (nx, ny) = (
        ((WIDTH + 30.0) / cell) as usize,
        ((HEIGHT + 30.0) / cell) as usize,
    );
    let mut blocked = vec![false; nx * ny];
    let centre =
        |i: usize, j: usize| Vec2::new(x0 + (i as f64 + 0.5) * cell, y0 + (j as f64 + 0.5) * cell);
    for o in &scn.obstacles {
        let (c, r) = (
            o.obstacle.location(),
            o.obstacle.bounding_radius() + clearance + cell,
        );
        let i0 = (((c.x - r - x0) / cell).floor().max(0.0)) as usize;
        let i1 = ((((c.x + r - x0) / cell).ceil()) as usize).min(nx - 1);
        let j0 = (((c.y - r - y0) / cell).floor().max(0.0)) as usize;
        let j1 = ((((c.y + r - y0) / cell).ceil()) as usize).min(ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                if o.obstacle.signed_distance(centre(i, j)) < clearance {
                    blocked[j * nx + i] = true;
                }
            }
        }
    }
    let idx = |p: Vec2| {
        let i = ((p.x - x0) / cell) as usize;
        let j = ((p.y - y0) / cell) as usize;
        j * nx + i
    };
    let v = &scn.vehicles[0];
    let (s, g) = (idx(v.start), idx(v.waypoints[0]));
    if blocked[s] || blocked[g] {
        return false;
    }
    let mut seen = vec![false; nx * ny];
    let mut q = VecDeque::from([s]);
    seen[s] = true;
    while let Some(c) = q.pop_front() {
        if c == g {
            return true;
        }
        let (i, j) = (c % nx, c / nx);
        let mut push = |n: usize| {
            if !blocked[n] && !seen[n] {
                seen[n] = true;
                q.push_back(n);
            }
        };
        if i > 0 {
            push(c - 1);
        }
        if i + 1 < nx {
            push(c + 1);
        }
        if j > 0 {
            push(c - nx);
        }
        if j + 1 < ny {
            push(c + nx);
        }
    }
    false
}

/// The result of one profile over many fields.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FieldStats {
    pub profile: String,
    /// The field family's name.
    pub family: String,
    /// "yaw rate", or "heading (loop gain K 1/s)", and ", map given" with `given_map`.
    pub interface: String,
    pub fields: usize,
    pub solvable: usize,
    /// Solvable fields where the way-point was reached without collision.
    pub succeeded: usize,
    /// Solvable fields with a collision (clearance < 0).
    pub collided: usize,
    /// Solvable fields where the way-point was not reached in time.
    pub not_reached: usize,
    /// Period-2 yaw-command reversals (> 1 °/s both ways) over all steps.
    pub chatter_steps: usize,
    pub steps: usize,
    /// Longest run of consecutive reversals in any field.
    pub max_chatter_run: usize,
    /// Indices of the solvable fields that failed.
    pub failures: Vec<usize>,
    /// The depth profile: "surface", "depth 4 m, every rock full height", ...
    pub column: String,
    /// Mean time to reach over the successes \[s\].
    pub mean_t_reach: f64,
    /// Mean of `t_reach / t_lower_bound` over the successes (crate::lower_bound).
    pub mean_lb_ratio: f64,
    /// The least and the largest of those ratios.
    pub lb_ratio_range: (f64, f64),
    /// Mean of `t_reach / t_drive` (the drive alone, without the initial turn: a strict bound,
    /// as the model lets the vehicle turn while it speeds up).
    pub mean_drive_ratio: f64,
    /// Mean total |change of yaw-rate command| per metre travelled over the successes
    /// \[°/s per m\].
    pub mean_yaw_change_per_m: f64,
    /// Mean heading-error sign changes per run over the successes.
    pub mean_sign_changes: f64,
    /// The guidance margin of the runs \[m\].
    pub margin: f64,
    /// The least clearance of any solvable field's run \[m\].
    pub min_clearance: f64,
    /// Solvable fields whose run came closer than `margin` to an obstacle.
    pub below_margin: Vec<usize>,
    /// In the water column: solvable fields with a collision with a rock, and with the seabed.
    pub rock_collided: usize,
    pub seabed_collided: usize,
    /// The least altitude of any solvable field's run \[m\] (infinite without a seabed), and
    /// the field it was in.
    pub least_altitude: f64,
    pub least_altitude_field: Option<usize>,
    /// Solvable fields whose run came closer than the minimum altitude ([`COLUMN_MARGIN`],
    /// the runs' default) to the seabed or a rock's top.
    pub under_altitude: usize,
    /// The mean depth-command travel per 100 m of path over the successes \[m\].
    pub mean_depth_travel_per_100m: f64,
    /// The mean |depth − command| over the successes' samples \[m\].
    pub mean_depth_error: f64,
    /// Clamps of the depth command (max depth, min altitude, surface, NaN), over all runs.
    pub depth_clamps: u64,
}

impl FieldStats {
    pub fn success_rate(&self) -> f64 {
        self.succeeded as f64 / self.solvable.max(1) as f64
    }
}

impl fmt::Display for FieldStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "profile {} ({}, {} fields): {} fields, {} solvable; success {}/{} = {:.1} %, collisions {}, not reached {}, mean t_reach {:.1} s, {}, yaw-command change {:.2} deg/s per m, heading-error sign changes {:.1} per run, chatter {} of {} steps (longest run {}); margin {} m: least clearance {:.2} m, {} fields under the margin{}; failed fields {:?}",
            self.profile,
            self.interface,
            self.family,
            self.fields,
            self.solvable,
            self.succeeded,
            self.solvable,
            100.0 * self.success_rate(),
            self.collided,
            self.not_reached,
            self.mean_t_reach,
            LowerBoundRatios(self),
            self.mean_yaw_change_per_m,
            self.mean_sign_changes,
            self.chatter_steps,
            self.steps,
            self.max_chatter_run,
            self.margin,
            self.min_clearance,
            self.below_margin.len(),
            FieldList(&self.below_margin),
            self.failures
        )?;
        if !self.column.is_empty() && self.column != "surface" {
            write!(
                f,
                "; {}: rock collisions {}, seabed collisions {}, least altitude {:.2} m (field {:?}), depth-command travel {:.1} m per 100 m, mean depth error {:.2} m, depth clamps {}",
                self.column,
                self.rock_collided,
                self.seabed_collided,
                self.least_altitude,
                self.least_altitude_field,
                self.mean_depth_travel_per_100m,
                self.mean_depth_error,
                self.depth_clamps
            )?;
        }
        Ok(())
    }
}

/// The lower-bound ratios of a batch, or that they were not computed (`--no-lower-bound`, or no
/// run reached).
struct LowerBoundRatios<'a>(&'a FieldStats);

impl fmt::Display for LowerBoundRatios<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0;
        if s.lb_ratio_range.0.is_finite() {
            write!(
                f,
                "t_reach / t_lower_bound mean {:.3} (from {:.3} to {:.3}; over the drive alone {:.3})",
                s.mean_lb_ratio, s.lb_ratio_range.0, s.lb_ratio_range.1, s.mean_drive_ratio
            )
        } else {
            write!(f, "t_reach / t_lower_bound not computed")
        }
    }
}

/// Field numbers after a count, so that a run can be looked at again: ` [3, 17]`, the first 20
/// of a longer list and how many more, nothing for none.
struct FieldList<'a>(&'a [usize]);

impl fmt::Display for FieldList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const SHOWN: usize = 20;
        match self.0.len() {
            0 => Ok(()),
            n if n <= SHOWN => write!(f, " {:?}", self.0),
            n => write!(f, " {:?} and {} more", &self.0[..SHOWN], n - SHOWN),
        }
    }
}

/// The outcome of one solvable field.
struct FieldOutcome {
    ok: bool,
    collided: bool,
    missed: bool,
    t_reach: f64,
    path_length: f64,
    min_clearance: f64,
    /// The field's lower bound \[s\] (None: no path keeps the margin), and its drive alone.
    t_lower_bound: Option<f64>,
    t_drive: Option<f64>,
    stats: crate::sim::RunStats,
    rock_hits: u64,
    seabed_hits: u64,
    min_altitude: f64,
}

/// Runs `profile` on fields `0..count` of family `seed` (two threads).
pub fn evaluate(
    count: usize,
    seed: u64,
    profile: Profile,
    progress: impl Fn(usize) + Sync,
) -> anyhow::Result<FieldStats> {
    evaluate_with(count, seed, profile, FieldOptions::default(), progress)
}

/// What [`evaluate_with`] does beyond [`evaluate`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FieldOptions {
    /// The guidance margin (default: the profile's, 1 m): a field counts when it is solvable
    /// at `margin + 0.5`, and the lower bound keeps `margin`.
    pub margin: Option<f64>,
    /// Compute each field's lower bound (crate::lower_bound) for `t_reach / t_lower_bound`.
    pub lower_bound: bool,
    /// The water's, the navigation's and the sonar's disturbances (default: none); field `i` draws from
    /// seed `disturbance.seed + i`.
    pub disturbance: auv_sim::DisturbanceParams,
    /// Which generator makes the fields.
    pub family: Family,
    /// The heading interface: the vehicle follows the guidance's heading command through a
    /// heading loop of this gain \[1/s\] (`dynamics.heading_gain`), as uSimAUV's
    /// `heading_control` and the Iver 2's front seat do. None: yaw-rate commands.
    pub heading_gain: Option<f64>,
    /// With the heading interface, command φ_c itself instead of the feed-forward heading
    /// (`guidance.heading_feedforward = false`).
    pub no_feedforward: bool,
    /// The guidance is given every obstacle in advance and plans through them
    /// (`guidance.given_map`).
    pub given_map: bool,
    /// A vehicle that turns only while it makes way: its whole yaw rate from this speed \[m/s\]
    /// up (`dynamics.steerage_speed`). None: the paper's vehicle, which turns on the spot.
    pub steerage_speed: Option<f64>,
    /// The law's `steerage_speed` \[m/s\] (`guidance.steerage_speed`); None: the profile's (0).
    pub law_steerage_speed: Option<f64>,
    /// What the vertical channel holds (the vehicle's `depth` or `altitude`); None: the
    /// surface.
    pub depth_goal: Option<DepthGoal>,
    /// `guidance.depth_band`: only rocks that reach the vehicle's depth band count (the
    /// default); false: every rock is full height.
    pub depth_band: Option<bool>,
    /// `guidance.r3`: the R³ profile (dcf::r3), over a rock or round it.
    pub r3: bool,
    /// The field without its rocks (the same seabed, start and way-point): the floor under
    /// any profile's arrival.
    pub no_rocks: bool,
}

/// Field `i` of `seed` in `opts.family`, with the options' settings (interface, margin,
/// disturbances) applied to its scenario.
fn field_with(opts: &FieldOptions, seed: u64, i: usize) -> Scenario {
    let mut scn = field_of(opts.family, seed, i);
    if opts.no_rocks {
        scn.obstacles.clear();
    }
    if let Some(k) = opts.heading_gain {
        scn.settings.push((
            "dynamics.heading_gain".into(),
            crate::scenario::Setting::Number(k),
        ));
        if opts.no_feedforward {
            scn.settings.push((
                "guidance.heading_feedforward".into(),
                crate::scenario::Setting::Bool(false),
            ));
        }
    }
    if opts.given_map {
        scn.settings.push((
            "guidance.given_map".into(),
            crate::scenario::Setting::Bool(true),
        ));
    }
    for (key, v) in [
        ("dynamics.steerage_speed", opts.steerage_speed),
        ("guidance.steerage_speed", opts.law_steerage_speed),
    ] {
        if let Some(v) = v {
            scn.settings
                .push((key.into(), crate::scenario::Setting::Number(v)));
        }
    }
    if let Some(m) = opts.margin {
        scn.settings.push((
            "guidance.margin".into(),
            crate::scenario::Setting::Number(m),
        ));
    }
    if let Some(g) = opts.depth_goal {
        scn.vehicles[0].depth_goal = Some(g);
    }
    if let Some(b) = opts.depth_band {
        scn.settings.push((
            "guidance.depth_band".into(),
            crate::scenario::Setting::Bool(b),
        ));
    }
    if opts.r3 {
        scn.settings
            .push(("guidance.r3".into(), crate::scenario::Setting::Bool(true)));
    }
    if opts.disturbance.is_active() || opts.disturbance.sonar.is_active() {
        let d = &opts.disturbance;
        for (k, v) in [
            ("current_east", d.current.x),
            ("current_north", d.current.y),
            ("current_sigma", d.current_sigma),
            ("current_tau", d.current_tau),
            ("position_sigma", d.position_sigma),
            ("drift_rate", d.drift_rate),
            ("heading_sigma_deg", d.heading_sigma_deg),
            ("sonar_range_sigma", d.sonar.range_sigma),
            ("sonar_miss_prob", d.sonar.miss_prob),
            ("sonar_false_rate", d.sonar.false_rate),
            ("sonar_false_radius", d.sonar.false_radius),
            ("seed", (d.seed + i as u64) as f64),
        ] {
            scn.settings.push((
                format!("disturbance.{k}"),
                crate::scenario::Setting::Number(v),
            ));
        }
    }
    scn
}

/// [`evaluate`] with [`FieldOptions`].
pub fn evaluate_with(
    count: usize,
    seed: u64,
    profile: Profile,
    opts_in: FieldOptions,
    progress: impl Fn(usize) + Sync,
) -> anyhow::Result<FieldStats> {
    let margin = opts_in.margin;
    let opts = BatchOptions {
        csv: false,
        csv_t_max: 0.0,
        paths: false,
    };
    let one = |i: usize| -> anyhow::Result<Option<FieldOutcome>> {
        let scn = field_with(&opts_in, seed, i);
        let at = margin.unwrap_or(SOLVABLE_CLEARANCE - 0.5) + 0.5;
        if !solvable_at(&scn, at) {
            return Ok(None);
        }
        let res = run_batch(&scn, profile, opts, |_, _| {})?;
        let v = &res.summary.runs[0].vehicles[0];
        let st = res.stats[0];
        let cfg = scn.run_config(profile, None)?;
        let g = &cfg.guidance;
        let spec = &scn.vehicles[0];
        let lb = opts_in
            .lower_bound
            .then(|| {
                crate::lower_bound::lower_bound(
                    &bound_obstacles(&scn),
                    spec.start,
                    spec.heading_deg,
                    &spec.waypoints,
                    g.robust.margin,
                    g.capture_radius,
                    &g.limits,
                    0.25,
                )
            })
            .flatten();
        progress(i);
        Ok(Some(FieldOutcome {
            ok: v.reached && !v.collided,
            collided: v.collided,
            missed: !v.reached,
            t_reach: v.t_reach.unwrap_or(0.0),
            path_length: v.path_length,
            min_clearance: v.min_clearance.unwrap_or(f64::INFINITY),
            t_lower_bound: lb.as_ref().map(|b| b.time),
            t_drive: lb.as_ref().map(|b| b.t_drive),
            stats: st,
            rock_hits: v.rock_hits,
            seabed_hits: v.seabed_hits,
            min_altitude: v.min_altitude.unwrap_or(f64::INFINITY),
        }))
    };
    let results = on_two_threads(count, one);
    let mut st = FieldStats {
        profile: profile_name(profile).into(),
        family: opts_in.family.name().into(),
        interface: match opts_in.heading_gain {
            Some(k) if opts_in.no_feedforward => {
                format!("heading, no feed-forward (loop gain {k} 1/s)")
            }
            Some(k) => format!("heading (loop gain {k} 1/s)"),
            None => "yaw rate".into(),
        } + if opts_in.given_map { ", map given" } else { "" }
            + &match (opts_in.steerage_speed, opts_in.law_steerage_speed) {
                (None, None) => String::new(),
                (v, l) => format!(
                    ", steerage {} m/s (law {} m/s)",
                    v.unwrap_or(0.0),
                    l.unwrap_or(0.0)
                ),
            },
        fields: count,
        column: match (opts_in.depth_goal, opts_in.depth_band) {
            (None, _) => "surface".into(),
            (Some(g), band) => format!(
                "{}, {}",
                match g {
                    DepthGoal::Depth(d) => format!("depth {d} m"),
                    DepthGoal::Altitude(a) => format!("altitude {a} m"),
                },
                if band == Some(false) {
                    "every rock full height"
                } else if opts_in.r3 {
                    "R³"
                } else {
                    "depth band"
                }
            ),
        },
        ..Default::default()
    };
    let mut t_sum = 0.0;
    let (mut ratio_sum, mut ratios, mut drive_sum) = (0.0, 0usize, 0.0);
    let (mut yaw_sum, mut sign_sum) = (0.0, 0usize);
    st.lb_ratio_range = (f64::INFINITY, f64::NEG_INFINITY);
    st.margin = margin.unwrap_or(SOLVABLE_CLEARANCE - 0.5);
    st.min_clearance = f64::INFINITY;
    st.least_altitude = f64::INFINITY;
    let (mut travel_sum, mut err_sum) = (0.0, 0.0);
    for (i, r) in results.into_iter().enumerate() {
        let Some(f) = r? else {
            continue;
        };
        st.solvable += 1;
        st.min_clearance = st.min_clearance.min(f.min_clearance);
        if f.min_clearance < st.margin {
            st.below_margin.push(i);
        }
        st.chatter_steps += f.stats.chatter_steps;
        st.steps += f.stats.steps;
        st.rock_collided += (f.rock_hits > 0) as usize;
        st.seabed_collided += (f.seabed_hits > 0) as usize;
        st.under_altitude += (f.min_altitude < COLUMN_MARGIN) as usize;
        if f.min_altitude < st.least_altitude {
            st.least_altitude = f.min_altitude;
            st.least_altitude_field = Some(i);
        }
        st.depth_clamps += f.stats.depth_clamps;
        st.max_chatter_run = st.max_chatter_run.max(f.stats.max_chatter_run);
        if f.ok {
            st.succeeded += 1;
            t_sum += f.t_reach;
            if let Some(lb) = f.t_lower_bound.filter(|t| *t > 0.0) {
                let r = f.t_reach / lb;
                ratio_sum += r;
                drive_sum += f.t_reach / f.t_drive.unwrap_or(lb);
                ratios += 1;
                st.lb_ratio_range = (st.lb_ratio_range.0.min(r), st.lb_ratio_range.1.max(r));
            }
            yaw_sum += f.stats.yaw_cmd_change_deg_s / f.path_length.max(1e-9);
            sign_sum += f.stats.heading_error_sign_changes;
            travel_sum += 100.0 * f.stats.depth_cmd_travel / f.path_length.max(1e-9);
            err_sum += f.stats.depth_error_sum / f.stats.steps.max(1) as f64;
        } else {
            st.failures.push(i);
        }
        st.collided += f.collided as usize;
        st.not_reached += f.missed as usize;
    }
    st.mean_t_reach = t_sum / st.succeeded.max(1) as f64;
    st.mean_lb_ratio = ratio_sum / ratios.max(1) as f64;
    st.mean_drive_ratio = drive_sum / ratios.max(1) as f64;
    if ratios == 0 {
        st.lb_ratio_range = (f64::NAN, f64::NAN);
    }
    st.mean_yaw_change_per_m = yaw_sum / st.succeeded.max(1) as f64;
    st.mean_sign_changes = sign_sum as f64 / st.succeeded.max(1) as f64;
    st.mean_depth_travel_per_100m = travel_sum / st.succeeded.max(1) as f64;
    st.mean_depth_error = err_sum / st.succeeded.max(1) as f64;
    Ok(st)
}

/// The water column's profiles on `family` (a column family; the robust law, lower bounds on):
/// at [`COLUMN_DEPTH`] with every rock full height (the 2D law's view), the same with the depth
/// band, the R³ profile (dcf::r3), at [`COLUMN_ALTITUDE`] with the depth band, and the floor:
/// the same fields without their rocks.
pub fn water_column_profiles(family: Family) -> Vec<(&'static str, FieldOptions)> {
    let base = FieldOptions {
        family,
        lower_bound: true,
        depth_goal: Some(DepthGoal::Depth(COLUMN_DEPTH)),
        ..Default::default()
    };
    vec![
        (
            "2D, constant depth, every rock full height",
            FieldOptions {
                depth_band: Some(false),
                ..base
            },
        ),
        ("2D, constant depth, depth band", base),
        ("R³, constant depth", FieldOptions { r3: true, ..base }),
        (
            "2D, constant altitude, depth band",
            FieldOptions {
                depth_goal: Some(DepthGoal::Altitude(COLUMN_ALTITUDE)),
                ..base
            },
        ),
        (
            "no rocks at all (the floor), constant depth",
            FieldOptions {
                no_rocks: true,
                ..base
            },
        ),
    ]
}

/// The water column's table, in Markdown.
pub fn water_column_table(rows: &[(&str, FieldStats)]) -> String {
    use std::fmt::Write;
    let mut s = String::from(
        "| profile | solvable | success | rock collisions | seabed collisions | least altitude | fields under 2 m | mean arrival | t_reach / t_lower_bound | depth-command travel per 100 m | mean depth error | depth clamps |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (name, st) in rows {
        let _ = writeln!(
            s,
            "| {name} | {} | {}/{} ({:.1} %) | {} | {} | {:.2} m | {} | {:.1} s | {:.3} | {:.1} m | {:.2} m | {} |",
            st.solvable,
            st.succeeded,
            st.solvable,
            100.0 * st.success_rate(),
            st.rock_collided,
            st.seabed_collided,
            st.least_altitude,
            st.under_altitude,
            st.mean_t_reach,
            st.mean_lb_ratio,
            st.mean_depth_travel_per_100m,
            st.mean_depth_error,
            st.depth_clamps
        );
    }
    s
}

/// One row of the water column's table as JSON.
pub fn water_column_json(name: &str, st: &FieldStats) -> serde_json::Value {
    serde_json::json!({
        "profile": name,
        "fields": st.fields,
        "solvable": st.solvable,
        "succeeded": st.succeeded,
        "rock_collided": st.rock_collided,
        "seabed_collided": st.seabed_collided,
        "not_reached": st.not_reached,
        "least_altitude": st.least_altitude,
        "under_altitude": st.under_altitude,
        "mean_t_reach": st.mean_t_reach,
        "mean_lb_ratio": st.mean_lb_ratio,
        "lb_ratio_range": [st.lb_ratio_range.0, st.lb_ratio_range.1],
        "mean_depth_travel_per_100m": st.mean_depth_travel_per_100m,
        "mean_depth_error": st.mean_depth_error,
        "depth_clamps": st.depth_clamps,
        "failures": st.failures,
    })
}

/// The obstacles a field's lower bound goes round, the same for every profile of a field:
/// every one, or in the water column (the bound in 3D: the shortest path keeping the margin,
/// over or round) those that no vehicle can pass over, whose top is less than the minimum
/// altitude ([`COLUMN_MARGIN`]) under the surface. Passing over is taken to cost nothing (the
/// vertical channel's rate is not a limit of the bound), so the bound stays a bound.
fn bound_obstacles(scn: &Scenario) -> Vec<Obstacle> {
    scn.obstacles
        .iter()
        .filter(|o| match o.top_depth {
            None => true,
            Some(t) => t < COLUMN_MARGIN,
        })
        .map(|o| o.obstacle.clone())
        .collect()
}

/// Writes `field-I.svg` and `field-I.png` maps of the profile's path on the fields `indices`, and
/// its trajectory as `field-I.csv` (the columns of `dcf-sim run`'s CSV), run with the same options
/// (interface, margin, disturbances) as [`evaluate_with`].
pub fn plot_fields(
    dir: &Path,
    indices: &[usize],
    seed: u64,
    profile: Profile,
    opts: &FieldOptions,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    for &i in indices {
        let scn = field_with(opts, seed, i);
        let res = run_batch(
            &scn,
            profile,
            BatchOptions {
                csv: true,
                csv_t_max: f64::INFINITY,
                paths: true,
            },
            |_, _| {},
        )?;
        std::fs::write(dir.join(format!("field-{i}.csv")), &res.csv)?;
        let v = &res.summary.runs[0].vehicles[0];
        let title = format!(
            "field {i} ({}): reached {}, collided {}, solvable {}",
            profile_name(profile),
            v.reached,
            v.collided,
            solvable_at(&scn, opts.margin.unwrap_or(SOLVABLE_CLEARANCE - 0.5) + 0.5)
        );
        std::fs::write(
            dir.join(format!("field-{i}.svg")),
            plot_svg(&scn, &res.paths, &title, &["auv".into()]),
        )?;
        crate::plot::plot_png(&scn, &res.paths, &dir.join(format!("field-{i}.png")))?;
        if scn.seabed.is_some() {
            // in the water column, its depth profile beside the map: depth, command, the
            // seabed or a rock's top under the vehicle, and the tops it passed over or beside
            let profile = column_profile(&scn, profile)?;
            let title = format!("field {i} ({}): depth against time", opts_label(opts));
            std::fs::write(
                dir.join(format!("field-{i}-depth.svg")),
                crate::depth_plot::depth_profile_svg(&profile, &title),
            )?;
            crate::depth_plot::depth_profile_png(
                &profile,
                &title,
                &dir.join(format!("field-{i}-depth.png")),
            )?;
        }
    }
    Ok(())
}

/// What a plot's title says of the options' vertical law.
fn opts_label(opts: &FieldOptions) -> &'static str {
    if opts.r3 {
        "R³"
    } else if opts.depth_band == Some(false) {
        "2D, every rock full height"
    } else {
        "2D, depth band"
    }
}

/// The depth profile of one run of `scn` (its first vehicle).
fn column_profile(
    scn: &Scenario,
    profile: Profile,
) -> anyhow::Result<crate::depth_plot::DepthProfile> {
    let cfg = scn.run_config(profile, None)?;
    let water = scn.water()?;
    let mut samples: Vec<(f64, Vec2)> = Vec::new();
    let mut out = crate::depth_plot::DepthProfile::default();
    crate::sim::run(&cfg, &water, &scn.vehicles, |s| {
        if s.vehicle == 0 {
            samples.push((s.t, s.state.position));
            out.t.push(s.t);
            out.depth.push(s.depth);
            out.depth_cmd.push(Some(s.depth_cmd));
            out.seabed.push(s.altitude.map(|a| s.depth + a));
        }
    })?;
    let rocks: Vec<(String, &Obstacle, f64)> = scn
        .obstacles
        .iter()
        .enumerate()
        .filter_map(|(k, o)| {
            o.top_depth.map(|t| {
                (
                    o.label.clone().unwrap_or_else(|| format!("rock {k}")),
                    &o.obstacle,
                    t,
                )
            })
        })
        .collect();
    out.tops = crate::depth_plot::passed_tops(&samples, &rocks, 3.0);
    Ok(out)
}

/// One generated field for a run on the bus: the obstacle file uSimAUV reads
/// (docs/obstacles.md) and a JSON description (start, heading, way-point, obstacles, whether it
/// is solvable at `margin + 0.5`, its lower bound at `margin`, and with a steady `current` the
/// least time in it, crate::lower_bound::current_bound).
pub fn export_field(
    family: Family,
    seed: u64,
    index: usize,
    margin: f64,
    current: Option<Vec2>,
) -> (String, String) {
    use std::fmt::Write;
    let scn = field_of(family, seed, index);
    let v = &scn.vehicles[0];
    let mut file = format!(
        "// {} field {index} of seed {seed} (dcf-sim field)\n",
        family.name()
    );
    let mut shapes = Vec::new();
    for (k, o) in scn.obstacles.iter().enumerate() {
        // a rock's top, where it has one (docs/obstacles.md's top_depth=)
        let top = o
            .top_depth
            .map_or(String::new(), |t| format!(",top_depth={t}"));
        match &o.obstacle {
            Obstacle::Circle(c) => {
                let _ = writeln!(
                    file,
                    "circle = x={},y={},radius={}{top},label=ob_{k}",
                    c.center.x, c.center.y, c.radius
                );
                shapes.push(serde_json::json!({"circle": [c.center.x, c.center.y, c.radius], "top_depth": o.top_depth}));
            }
            Obstacle::Polygon(p) => {
                let pts: Vec<String> = p
                    .vertices()
                    .iter()
                    .map(|q| format!("{},{}", q.x, q.y))
                    .collect();
                let _ = writeln!(
                    file,
                    "polygon = pts={{{}}}{top},label=ob_{k}",
                    pts.join(":")
                );
                let vs: Vec<[f64; 2]> = p.vertices().iter().map(|q| [q.x, q.y]).collect();
                shapes.push(serde_json::json!({ "polygon": vs, "top_depth": o.top_depth }));
            }
        }
    }
    let limits = dcf::GuidanceParams::robust().limits;
    let lb = crate::lower_bound::lower_bound(
        &scn.obstacle_list(),
        v.start,
        v.heading_deg,
        &v.waypoints,
        margin,
        1.0,
        &limits,
        0.25,
    );
    let t_current = current.and_then(|c| {
        crate::lower_bound::current_bound(
            &scn.obstacle_list(),
            v.start,
            &v.waypoints,
            margin,
            1.0,
            limits.v_max,
            limits.a_max,
            c,
            0.25,
        )
    });
    let json = serde_json::json!({
        "family": family.name(),
        "seed": seed,
        "index": index,
        "start": [v.start.x, v.start.y],
        "heading_deg": v.heading_deg,
        "goal": [v.waypoints[0].x, v.waypoints[0].y],
        "margin": margin,
        "solvable": solvable_at(&scn, margin + 0.5),
        "t_lower_bound": lb.as_ref().map(|b| b.time),
        "current": current.map(|c| [c.x, c.y]),
        "t_current_bound": t_current,
        "obstacles": shapes,
    });
    (file, json.to_string())
}

/// What the 2D special case of the R³ profile compared ([`r3_exactness`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Exactness {
    /// Fields run by both profiles.
    pub fields: usize,
    /// Steps whose horizontal commands were compared.
    pub steps: usize,
    /// The largest difference of any command (speed, yaw rate, heading) between them.
    pub max_diff: f64,
    /// Steps whose commands were not the same bits, and runs of different lengths.
    pub differing_steps: usize,
    pub differing_lengths: usize,
}

impl std::fmt::Display for Exactness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "R³ against 2D where every feature spans the water column: {} fields, {} steps compared, largest difference {:e}, {} steps and {} runs differing",
            self.fields, self.steps, self.max_diff, self.differing_steps, self.differing_lengths
        )
    }
}

/// The 2D special case of the R³ profile: fields `0..count` of the column family (`seed`),
/// every rock made to span the water column, the vehicle starting at the leg's depth
/// ([`COLUMN_DEPTH`]), run by the 2D profile (the robust law with the depth band) and by the
/// R³ profile; every step's horizontal commands (speed, yaw rate, heading) compared bit for
/// bit. Two threads.
pub fn r3_exactness(count: usize, seed: u64) -> anyhow::Result<Exactness> {
    let one = |i: usize| -> anyhow::Result<Exactness> {
        let mut scn = column_field(seed, i);
        for o in &mut scn.obstacles {
            o.top_depth = None;
        }
        scn.vehicles[0].start_depth = COLUMN_DEPTH;
        scn.vehicles[0].depth_goal = Some(DepthGoal::Depth(COLUMN_DEPTH));
        let water = scn.water()?;
        let commands = |r3: bool| -> anyhow::Result<Vec<(f64, f64, f64)>> {
            let mut s = scn.clone();
            s.settings
                .push(("guidance.r3".into(), crate::scenario::Setting::Bool(r3)));
            let cfg = s.run_config(Profile::Robust, None)?;
            let mut out = Vec::new();
            crate::sim::run(&cfg, &water, &s.vehicles, |sample| {
                if sample.step > 0 {
                    out.push(sample.command);
                }
            })?;
            Ok(out)
        };
        let (a, b) = (commands(false)?, commands(true)?);
        let mut e = Exactness {
            fields: 1,
            differing_lengths: usize::from(a.len() != b.len()),
            ..Default::default()
        };
        for (x, y) in a.iter().zip(&b) {
            e.steps += 1;
            let d = (x.0 - y.0)
                .abs()
                .max((x.1 - y.1).abs())
                .max((x.2 - y.2).abs());
            let same = x.0.to_bits() == y.0.to_bits()
                && x.1.to_bits() == y.1.to_bits()
                && x.2.to_bits() == y.2.to_bits();
            if !same {
                e.differing_steps += 1;
                // a NaN on one side only is as different as it gets
                e.max_diff = e.max_diff.max(if d.is_nan() { f64::INFINITY } else { d });
            }
        }
        Ok(e)
    };
    let mut total = Exactness::default();
    for e in on_two_threads(count, one) {
        let e = e?;
        total.fields += e.fields;
        total.steps += e.steps;
        total.max_diff = total.max_diff.max(e.max_diff);
        total.differing_steps += e.differing_steps;
        total.differing_lengths += e.differing_lengths;
    }
    Ok(total)
}

/// `one(i)` for `i` in `0..count` on two threads (alternate indices each), in index order.
fn on_two_threads<T: Send>(count: usize, one: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = 2;
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let one = &one;
                s.spawn(move || {
                    (t..count)
                        .step_by(threads)
                        .map(|i| (i, one(i)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<_> = handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker"))
            .collect();
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, r)| r).collect()
    })
}
