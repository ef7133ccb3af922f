//! Latitude/longitude <-> local metres, computed the way MOOS's `CMOOSGeodesy` computes them
//! (the build without PROJ, which MOOS-IvP apps such as uSimMarine, pNodeReporter and
//! pMarineViewer use).
//!
//! A [`Geodesy`] is `CMOOSGeodesy::Initialise(lat0, lon0)`: an origin, normally the mission's
//! `LatOrigin`/`LongOrigin`. Local coordinates are MOOS's: `x` metres east, `y` metres north.
//! It offers MOOS's two pairs:
//!
//! - the **UTM pair** ([`Projection::Utm`], the MOOS-IvP default, `USE_UTM` on):
//!   [`Geodesy::latlon_to_local_utm`] is `LatLong2LocalUTM` (the UTM northing and easting of
//!   the point minus those of the origin) and [`Geodesy::utm_to_latlon`] is `UTM2LatLong`;
//! - the **local grid pair** ([`Projection::Grid`]): [`Geodesy::latlon_to_local_grid`] is
//!   `LatLong2LocalGrid` and [`Geodesy::local_grid_to_latlon`] is `LocalGrid2LatLong`, arcs
//!   on a sphere whose radius is the ellipsoid's at the latitude.
//!
//! Neither pair is an exact inverse, on purpose: the values here must be MOOS's, not those of
//! an exact library. `UTM2LatLong` has no closed-form inverse; it corrects a local-grid guess
//! until the UTM of the guess is within 1 m of the target, then takes one more corrected step,
//! so x -> lat/lon -> x is off by up to a few centimetres. The grid pair inverts with the
//! origin's latitude (its radius and cosine) and converts forward with the point's, so its
//! round trip drifts with the distance from the origin (metres at a few kilometres). The
//! constants are MOOS's own, rounded as it rounds them (WGS-84 with e² = 0.00669438, a minor
//! axis of 6 356 752 m for the grid, π = 3.14159265).
//!
//! Pure functions of their inputs: no I/O, no state (MOOS's `CMOOSGeodesy` keeps running
//! totals between calls, which changes its results by rounding only).

/// π as MOOS's geodesy header defines it. MOOS converts degrees with this value, and so do we:
/// with the exact π the results move by about 1e-10 degrees and 1e-5 m.
#[allow(clippy::approx_constant)]
const MOOS_PI: f64 = 3.14159265;
const DEG_TO_RAD: f64 = MOOS_PI / 180.0;
const RAD_TO_DEG: f64 = 180.0 / MOOS_PI;

/// WGS-84 (MOOS's reference ellipsoid 23): equatorial radius [m] and eccentricity squared, the
/// latter rounded as in MOOS's ellipsoid table.
const WGS84_A: f64 = 6_378_137.0;
const WGS84_E2: f64 = 0.00669438;
/// UTM scale on the central meridian, false easting, false northing south of the equator [m].
const UTM_K0: f64 = 0.9996;
const UTM_FALSE_EASTING: f64 = 500_000.0;
const UTM_FALSE_NORTHING_SOUTH: f64 = 10_000_000.0;

/// The local grid's ellipsoid: semi-major and (rounded) semi-minor axes [m].
const GRID_A: f64 = 6_378_137.0;
const GRID_B: f64 = 6_356_752.0;

/// `UTM2LatLong` stops correcting its guess once the guess lands within this distance [m].
const UTM_INVERSE_TOLERANCE: f64 = 1.0;
/// MOOS loops until it gets there; we give up after this many corrections (a converging
/// inverse needs 3 or 4 within 100 km of the origin).
const UTM_INVERSE_MAX_STEPS: usize = 100;

/// Why a conversion could not be done.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GeodesyError {
    #[error("origin latitude {0} is not a number of degrees strictly between -90 and 90")]
    BadOriginLatitude(f64),
    #[error("origin longitude {0} is not a number of degrees between -180 and 180")]
    BadOriginLongitude(f64),
    #[error("{what} is not a finite number ({value})")]
    NotFinite { what: &'static str, value: f64 },
    #[error("latitude {0} is outside -90..90 degrees")]
    LatitudeOutOfRange(f64),
    #[error(
        "({x}, {y}) m is beyond the local grid (more than a quarter of a great circle from the origin)"
    )]
    BeyondGrid { x: f64, y: f64 },
    #[error(
        "the UTM inverse found no latitude/longitude within 1 m of ({x}, {y}) m in {steps} steps \
         (a point in another UTM zone than the one it converges to?)"
    )]
    NoConvergence { x: f64, y: f64, steps: usize },
}

/// Which of MOOS's pairs converts between local metres and latitude/longitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Projection {
    /// `LatLong2LocalUTM` / `UTM2LatLong`: what MOOS-IvP apps use (built with `USE_UTM`).
    #[default]
    Utm,
    /// `LatLong2LocalGrid` / `LocalGrid2LatLong`.
    Grid,
}

impl Projection {
    /// Local `x` east, `y` north [m] to `(latitude, longitude)` [degrees] with this pair.
    pub fn to_latlon(self, geodesy: &Geodesy, x: f64, y: f64) -> Result<(f64, f64), GeodesyError> {
        match self {
            Projection::Utm => geodesy.utm_to_latlon(x, y),
            Projection::Grid => geodesy.local_grid_to_latlon(x, y),
        }
    }

    /// `(latitude, longitude)` [degrees] to local `(x east, y north)` [m] with this pair.
    pub fn to_local(
        self,
        geodesy: &Geodesy,
        lat: f64,
        lon: f64,
    ) -> Result<(f64, f64), GeodesyError> {
        match self {
            Projection::Utm => geodesy.latlon_to_local_utm(lat, lon),
            Projection::Grid => geodesy.latlon_to_local_grid(lat, lon),
        }
    }
}

/// A UTM position: the zone it was computed in and its easting and northing [m].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Utm {
    zone: i32,
    easting: f64,
    northing: f64,
}

/// MOOS's geodesy about one origin (`CMOOSGeodesy` after `Initialise(lat0, lon0)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodesy {
    lat0: f64,
    lon0: f64,
    /// The origin in UTM: every local UTM coordinate is relative to it.
    origin_utm: Utm,
    /// The grid's sphere radius at the origin's latitude, and that times cos(lat0): the
    /// metres per radian of latitude and of longitude in `LocalGrid2LatLong`.
    grid_radius0: f64,
    grid_radius0_cos_lat0: f64,
}

impl Geodesy {
    /// `Initialise(lat0, lon0)`: the origin in degrees (north and east positive). Refuses what
    /// MOOS would silently turn into NaN or nonsense: a non-finite value, a pole, a longitude
    /// outside -180..180.
    pub fn new(lat0: f64, lon0: f64) -> Result<Geodesy, GeodesyError> {
        if !(lat0.is_finite() && lat0.abs() < 90.0) {
            return Err(GeodesyError::BadOriginLatitude(lat0));
        }
        if !(lon0.is_finite() && lon0.abs() <= 180.0) {
            return Err(GeodesyError::BadOriginLongitude(lon0));
        }
        let grid_radius0 = grid_radius(lat0);
        Ok(Geodesy {
            lat0,
            lon0,
            origin_utm: latlon_to_utm(lat0, lon0),
            grid_radius0,
            grid_radius0_cos_lat0: grid_radius0 * (lat0 * DEG_TO_RAD).cos(),
        })
    }

    /// The origin, `(latitude, longitude)` in degrees.
    pub fn origin(&self) -> (f64, f64) {
        (self.lat0, self.lon0)
    }

    /// The UTM zone number of the origin (with the Norway and Svalbard exceptions).
    pub fn utm_zone(&self) -> u8 {
        // The origin's longitude is within -180..180, so its zone is 1..=60.
        self.origin_utm.zone as u8
    }

    /// The origin's UTM `(easting, northing)` [m] (MOOS's `GetOriginEasting`/`Northing`).
    pub fn origin_utm(&self) -> (f64, f64) {
        (self.origin_utm.easting, self.origin_utm.northing)
    }

    /// `LatLong2LocalUTM`: `(x east, y north)` [m] of a point, its UTM easting and northing
    /// minus the origin's. As in MOOS, the point's UTM is taken in the point's own zone: a
    /// point across a zone boundary from the origin lands hundreds of kilometres away.
    pub fn latlon_to_local_utm(&self, lat: f64, lon: f64) -> Result<(f64, f64), GeodesyError> {
        check_latlon(lat, lon)?;
        let p = latlon_to_utm(lat, lon);
        Ok((
            p.easting - self.origin_utm.easting,
            p.northing - self.origin_utm.northing,
        ))
    }

    /// `UTM2LatLong`: the `(latitude, longitude)` [degrees] whose local UTM is `(x, y)` [m],
    /// found MOOS's way: start from the local-grid latitude/longitude of `(x, y)`, and move the
    /// grid guess by the UTM miss until the miss is at most 1 m; the answer is the grid
    /// latitude/longitude of the guess after that last move.
    pub fn utm_to_latlon(&self, x: f64, y: f64) -> Result<(f64, f64), GeodesyError> {
        check_local(x, y)?;
        let (mut guess_x, mut guess_y) = (x, y);
        for _ in 0..UTM_INVERSE_MAX_STEPS {
            let (lat, lon) = self.local_grid_to_latlon(guess_x, guess_y)?;
            let (utm_x, utm_y) = self.latlon_to_local_utm(lat, lon)?;
            // How far the guess lands from the target in UTM; move the guess back by as much.
            let (miss_x, miss_y) = (utm_x - x, utm_y - y);
            guess_x -= miss_x;
            guess_y -= miss_y;
            // MOOS judges the miss of the guess before this move, then still uses the moved one.
            if miss_x.hypot(miss_y) <= UTM_INVERSE_TOLERANCE {
                return self.local_grid_to_latlon(guess_x, guess_y);
            }
        }
        Err(GeodesyError::NoConvergence {
            x,
            y,
            steps: UTM_INVERSE_MAX_STEPS,
        })
    }

    /// `LatLong2LocalGrid`: `(x east, y north)` [m] of a point as arcs from the origin on a
    /// sphere whose radius is the grid ellipsoid's at the point's latitude:
    /// `x = R sin(Δlon) cos(lat)`, `y = R sin(Δlat)`.
    pub fn latlon_to_local_grid(&self, lat: f64, lon: f64) -> Result<(f64, f64), GeodesyError> {
        check_latlon(lat, lon)?;
        let radius = grid_radius(lat);
        let x = radius * ((lon - self.lon0) * DEG_TO_RAD).sin() * (lat * DEG_TO_RAD).cos();
        let y = radius * ((lat - self.lat0) * DEG_TO_RAD).sin();
        Ok((x, y))
    }

    /// `LocalGrid2LatLong`: the `(latitude, longitude)` [degrees] of `(x east, y north)` [m],
    /// inverting the arcs with the radius at the origin's latitude (not the point's):
    /// `lat = lat0 + asin(y / R0)`, `lon = lon0 + asin(x / (R0 cos lat0))`.
    pub fn local_grid_to_latlon(&self, x: f64, y: f64) -> Result<(f64, f64), GeodesyError> {
        check_local(x, y)?;
        let sin_dlat = y / self.grid_radius0;
        let sin_dlon = x / self.grid_radius0_cos_lat0;
        if sin_dlat.abs() > 1.0 || sin_dlon.abs() > 1.0 {
            return Err(GeodesyError::BeyondGrid { x, y });
        }
        let lat = sin_dlat.asin() * RAD_TO_DEG + self.lat0;
        let lon = sin_dlon.asin() * RAD_TO_DEG + self.lon0;
        Ok((lat, lon))
    }
}

fn check_latlon(lat: f64, lon: f64) -> Result<(), GeodesyError> {
    if !lat.is_finite() {
        return Err(GeodesyError::NotFinite {
            what: "latitude",
            value: lat,
        });
    }
    if !lon.is_finite() {
        return Err(GeodesyError::NotFinite {
            what: "longitude",
            value: lon,
        });
    }
    if lat.abs() > 90.0 {
        return Err(GeodesyError::LatitudeOutOfRange(lat));
    }
    Ok(())
}

fn check_local(x: f64, y: f64) -> Result<(), GeodesyError> {
    if !x.is_finite() {
        return Err(GeodesyError::NotFinite {
            what: "x",
            value: x,
        });
    }
    if !y.is_finite() {
        return Err(GeodesyError::NotFinite {
            what: "y",
            value: y,
        });
    }
    Ok(())
}

/// The local grid's sphere radius at a latitude [degrees]: the distance from the centre to the
/// surface of the grid ellipsoid there, `b sqrt(1 + t²) / sqrt(b²/a² + t²)` with `t = tan(lat)`.
fn grid_radius(lat: f64) -> f64 {
    let tan2 = (lat * DEG_TO_RAD).tan().powi(2);
    GRID_B * (1.0 + tan2).sqrt() / ((GRID_B * GRID_B) / (GRID_A * GRID_A) + tan2).sqrt()
}

/// A longitude folded into -180..180 the way MOOS folds it (truncating the turns, so values
/// within -540..180 come back unchanged or shifted by one turn).
fn fold_longitude(lon: f64) -> f64 {
    (lon + 180.0) - ((lon + 180.0) / 360.0).trunc() * 360.0 - 180.0
}

/// The UTM zone number of a point [degrees, longitude folded], with the exceptions MOOS
/// applies: zone 32 widened over south-west Norway, and Svalbard's zones 31, 33, 35 and 37.
/// Truncated like MOOS's integer cast (a longitude below -180 that folding leaves alone gives
/// a zone below 1, as in MOOS).
fn utm_zone(lat: f64, lon: f64) -> i32 {
    let mut zone = ((lon + 180.0) / 6.0) as i32 + 1;
    if (56.0..64.0).contains(&lat) && (3.0..12.0).contains(&lon) {
        zone = 32;
    }
    if (72.0..84.0).contains(&lat) {
        if (0.0..9.0).contains(&lon) {
            zone = 31;
        } else if (9.0..21.0).contains(&lon) {
            zone = 33;
        } else if (21.0..33.0).contains(&lon) {
            zone = 35;
        } else if (33.0..42.0).contains(&lon) {
            zone = 37;
        }
    }
    zone
}

/// Latitude/longitude [degrees] to UTM in the point's own zone, by the series of USGS
/// Bulletin 1532 (Snyder) that MOOS's `LLtoUTM` evaluates, to the fifth and sixth powers of
/// the longitude offset from the zone's central meridian.
fn latlon_to_utm(lat: f64, lon: f64) -> Utm {
    let lon = fold_longitude(lon);
    let zone = utm_zone(lat, lon);
    // Central meridian of the zone (3° into it).
    let lon_central = f64::from(zone - 1) * 6.0 - 180.0 + 3.0;

    let e2 = WGS84_E2;
    let e4 = e2 * e2;
    let e6 = e4 * e2;
    let ep2 = e2 / (1.0 - e2); // second eccentricity squared

    let phi = lat * DEG_TO_RAD;
    let (sin_phi, cos_phi, tan_phi) = (phi.sin(), phi.cos(), phi.tan());
    // Radius of curvature in the prime vertical.
    let n = WGS84_A / (1.0 - e2 * sin_phi * sin_phi).sqrt();
    let t = tan_phi * tan_phi;
    let c = ep2 * cos_phi * cos_phi;
    // Longitude offset from the central meridian, as an arc along the parallel (in radians).
    let a = cos_phi * (lon * DEG_TO_RAD - lon_central * DEG_TO_RAD);
    // Meridian arc length from the equator to the latitude.
    let m = WGS84_A
        * ((1.0 - e2 / 4.0 - 3.0 * e4 / 64.0 - 5.0 * e6 / 256.0) * phi
            - (3.0 * e2 / 8.0 + 3.0 * e4 / 32.0 + 45.0 * e6 / 1024.0) * (2.0 * phi).sin()
            + (15.0 * e4 / 256.0 + 45.0 * e6 / 1024.0) * (4.0 * phi).sin()
            - (35.0 * e6 / 3072.0) * (6.0 * phi).sin());

    let (a2, a3) = (a * a, a * a * a);
    let (a4, a5, a6) = (a3 * a, a3 * a2, a3 * a3);
    let easting = UTM_K0
        * n
        * (a + (1.0 - t + c) * a3 / 6.0
            + (5.0 - 18.0 * t + t * t + 72.0 * c - 58.0 * ep2) * a5 / 120.0)
        + UTM_FALSE_EASTING;
    let mut northing = UTM_K0
        * (m + n
            * tan_phi
            * (a2 / 2.0
                + (5.0 - t + 9.0 * c + 4.0 * c * c) * a4 / 24.0
                + (61.0 - 58.0 * t + t * t + 600.0 * c - 330.0 * ep2) * a6 / 720.0));
    if lat < 0.0 {
        northing += UTM_FALSE_NORTHING_SOUTH;
    }
    Utm {
        zone,
        easting,
        northing,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// `$IVER2_SHARED`, or the first `shared/iver2` holding the vectors found walking up from
    /// this crate. Panics when absent: these tests must not pass without their data.
    fn vectors_path() -> PathBuf {
        const FILE: &str = "geodesy-vectors.json";
        if let Ok(p) = std::env::var("IVER2_SHARED") {
            let p = PathBuf::from(p).join(FILE);
            assert!(p.is_file(), "IVER2_SHARED has no {FILE}: {}", p.display());
            return p;
        }
        let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        loop {
            let cand = dir.join("shared").join("iver2").join(FILE);
            if cand.is_file() {
                return cand;
            }
            if !dir.pop() {
                panic!(
                    "shared/iver2/{FILE} not found above {} — set IVER2_SHARED to its folder",
                    env!("CARGO_MANIFEST_DIR")
                );
            }
        }
    }

    fn cases() -> Vec<serde_json::Value> {
        let path = vectors_path();
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let v: serde_json::Value = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()));
        let cases = v["cases"].as_array().expect("a `cases` array").clone();
        assert!(!cases.is_empty(), "{} holds no cases", path.display());
        cases
    }

    fn num(v: &serde_json::Value, key: &str) -> f64 {
        v[key]
            .as_f64()
            .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
    }

    /// Metres on the ground of a small latitude/longitude difference at a latitude.
    fn ground_m(lat: f64, dlat: f64, dlon: f64) -> f64 {
        let m_per_deg = 111_320.0;
        (dlat * m_per_deg).hypot(dlon * m_per_deg * lat.to_radians().cos())
    }

    /// The worst miss of one pair against the vectors.
    #[derive(Default, Debug)]
    struct Worst {
        deg: f64,
        ground_m: f64,
        back_m: f64,
    }

    #[test]
    fn both_pairs_match_cmoosgeodesy_on_the_vectors() {
        // 0.1 mm on the ground and 0.1 mm back; the file rounds x_back/y_back to 1 µm.
        const DEG_TOL: f64 = 1e-9;
        const M_TOL: f64 = 1e-4;
        let cases = cases();
        let mut worst = [Worst::default(), Worst::default()];
        let mut southern = false;
        for c in &cases {
            let (lat0, lon0, x, y) = (num(c, "lat0"), num(c, "lon0"), num(c, "x"), num(c, "y"));
            southern |= lat0 < 0.0;
            let g = Geodesy::new(lat0, lon0).unwrap();
            for (i, (name, proj)) in [("grid", Projection::Grid), ("utm", Projection::Utm)]
                .into_iter()
                .enumerate()
            {
                let want = &c[name];
                let (want_lat, want_lon) = (num(want, "lat"), num(want, "lon"));
                let (lat, lon) = proj.to_latlon(&g, x, y).unwrap();
                let (dlat, dlon) = ((lat - want_lat).abs(), (lon - want_lon).abs());
                assert!(
                    dlat <= DEG_TOL && dlon <= DEG_TOL,
                    "{name} ({lat0}, {lon0}) + ({x}, {y}) m: got ({lat}, {lon}), MOOS ({want_lat}, {want_lon})"
                );
                // Back from MOOS's own latitude/longitude, so each direction is checked alone.
                let (bx, by) = proj.to_local(&g, want_lat, want_lon).unwrap();
                let (want_bx, want_by) = (num(want, "x_back"), num(want, "y_back"));
                let back = (bx - want_bx).abs().max((by - want_by).abs());
                assert!(
                    back <= M_TOL,
                    "{name} ({lat0}, {lon0}) back from ({want_lat}, {want_lon}): got ({bx}, {by}), MOOS ({want_bx}, {want_by})"
                );
                let w = &mut worst[i];
                w.deg = w.deg.max(dlat).max(dlon);
                w.ground_m = w.ground_m.max(ground_m(lat0, dlat, dlon));
                w.back_m = w.back_m.max(back);
            }
        }
        assert!(southern, "the vectors should cover the southern hemisphere");
        eprintln!(
            "{} cases; grid worst {:?}; utm worst {:?}",
            cases.len(),
            worst[0],
            worst[1]
        );
    }

    #[test]
    fn the_origin_is_zero_both_ways() {
        let g = Geodesy::new(43.8253, -70.3304).unwrap();
        for p in [Projection::Utm, Projection::Grid] {
            assert_eq!(p.to_latlon(&g, 0.0, 0.0).unwrap(), (43.8253, -70.3304));
            assert_eq!(p.to_local(&g, 43.8253, -70.3304).unwrap(), (0.0, 0.0));
        }
    }

    /// Why the flat-earth formula (a sphere of radius a, metres per degree taken at the
    /// origin) is not good enough: at 100 m east of a Maine origin it puts the vehicle 1.6 m
    /// from where a MOOS-IvP app (UTM pair) places it, mostly north, because UTM's grid north
    /// is turned from true north away from the zone's central meridian.
    #[test]
    fn flat_earth_is_metres_off_at_100_m() {
        let (lat0, lon0) = (43.8253, -70.3304);
        let flat = |x: f64, y: f64| {
            let r = 6_378_137.0;
            (
                lat0 + (y / r).to_degrees(),
                lon0 + (x / (r * lat0.to_radians().cos())).to_degrees(),
            )
        };
        let g = Geodesy::new(lat0, lon0).unwrap();
        let (lat, lon) = flat(100.0, 0.0);
        // Where MOOS-IvP puts the flat-earth latitude/longitude, in its local frame.
        let (x, y) = g.latlon_to_local_utm(lat, lon).unwrap();
        let off = (x - 100.0).hypot(y);
        assert!((1.4..1.8).contains(&off), "flat earth is {off} m off");
        assert!(y < -1.4, "mostly a north-south error: ({x}, {y})");
        // And it agrees with the vectors' own answer: MOOS's latitude there is 1.6 m north.
        let (mlat, _) = g.utm_to_latlon(100.0, 0.0).unwrap();
        let north_m = (mlat - lat) * 111_120.0;
        assert!((1.4..1.8).contains(&north_m), "{north_m}");
    }

    #[test]
    fn bad_origins_are_refused() {
        assert_eq!(
            Geodesy::new(90.0, 0.0),
            Err(GeodesyError::BadOriginLatitude(90.0))
        );
        assert!(matches!(
            Geodesy::new(f64::NAN, 0.0),
            Err(GeodesyError::BadOriginLatitude(_))
        ));
        assert_eq!(
            Geodesy::new(10.0, 180.5),
            Err(GeodesyError::BadOriginLongitude(180.5))
        );
        assert_eq!(
            Geodesy::new(10.0, f64::INFINITY),
            Err(GeodesyError::BadOriginLongitude(f64::INFINITY))
        );
        assert!(Geodesy::new(-89.9, -180.0).is_ok());
    }

    #[test]
    fn bad_points_are_typed_errors() {
        let g = Geodesy::new(43.8253, -70.3304).unwrap();
        assert!(matches!(
            g.utm_to_latlon(f64::NAN, 0.0),
            Err(GeodesyError::NotFinite { what: "x", .. })
        ));
        assert!(matches!(
            g.latlon_to_local_grid(43.0, f64::INFINITY),
            Err(GeodesyError::NotFinite {
                what: "longitude",
                ..
            })
        ));
        assert_eq!(
            g.latlon_to_local_utm(91.0, 0.0),
            Err(GeodesyError::LatitudeOutOfRange(91.0))
        );
        assert!(matches!(
            g.local_grid_to_latlon(0.0, 7.0e6),
            Err(GeodesyError::BeyondGrid { .. })
        ));
        assert!(matches!(
            g.utm_to_latlon(5.0e6, 0.0),
            Err(GeodesyError::BeyondGrid { .. } | GeodesyError::NoConvergence { .. })
        ));
    }

    #[test]
    fn zones_follow_norway_and_svalbard() {
        let zone = |lat, lon| Geodesy::new(lat, lon).unwrap().utm_zone();
        assert_eq!(zone(43.8253, -70.3304), 19);
        assert_eq!(zone(42.358436, -71.087448), 19);
        assert_eq!(zone(-33.8688, 151.2093), 56);
        assert_eq!(zone(60.0, 5.0), 32); // south-west Norway: 31 widened into 32
        assert_eq!(zone(60.0, 2.0), 31);
        assert_eq!(zone(50.0, 5.0), 31);
        assert_eq!(zone(78.0, 8.0), 31); // Svalbard
        assert_eq!(zone(78.0, 15.0), 33);
        assert_eq!(zone(78.0, 30.0), 35);
        assert_eq!(zone(78.0, 40.0), 37);
        assert_eq!(zone(0.0, -180.0), 1);
        assert_eq!(zone(0.0, 180.0), 1); // folded to -180
        assert_eq!(zone(0.0, 179.9), 60);
    }

    #[test]
    fn the_default_projection_is_utm_and_dispatch_matches() {
        assert_eq!(Projection::default(), Projection::Utm);
        let g = Geodesy::new(-33.8688, 151.2093).unwrap();
        assert_eq!(
            Projection::Utm.to_latlon(&g, 300.0, -40.0),
            g.utm_to_latlon(300.0, -40.0)
        );
        assert_eq!(
            Projection::Grid.to_latlon(&g, 300.0, -40.0),
            g.local_grid_to_latlon(300.0, -40.0)
        );
        assert_eq!(
            Projection::Utm.to_local(&g, -33.87, 151.21),
            g.latlon_to_local_utm(-33.87, 151.21)
        );
        assert_eq!(
            Projection::Grid.to_local(&g, -33.87, 151.21),
            g.latlon_to_local_grid(-33.87, 151.21)
        );
    }
}
