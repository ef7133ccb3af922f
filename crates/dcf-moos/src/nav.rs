//! MOOS navigation units and frames, converted once, here.
//!
//! MOOS: x east, y north (m); `NAV_HEADING` compass degrees (0 = north, clockwise);
//! `NAV_YAW_RATE` and `DESIRED_YAWRATE` degrees per second, clockwise positive.
//! The paper: the same x and y; heading φ in radians counter-clockwise from east; yaw rate ω
//! in rad/s counter-clockwise.
//! Latitude and longitude are not converted here: `moos_geodesy` does it as MOOS does.

pub use dcf::frames::{
    compass_deg_to_paper, compass_rate_deg_s_to_paper, paper_rate_to_compass_deg_s,
    paper_to_compass_deg, wrap,
};

/// φ [rad] that is closest to `near` among those equal to the compass heading `deg`, so that
/// a heading that crosses north does not jump by 2π (the paper's φ accumulates).
pub fn compass_deg_to_paper_near(deg: f64, near: f64) -> f64 {
    let phi = compass_deg_to_paper(deg);
    near + wrap(phi - near)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compass_and_paper_agree() {
        // North is 90° CCW from east; east is 0.
        assert!((compass_deg_to_paper(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((compass_deg_to_paper(90.0)).abs() < 1e-12);
        for deg in [0.0, 45.0, 90.0, 180.0, 270.0, 359.5] {
            let back = paper_to_compass_deg(compass_deg_to_paper(deg));
            assert!((back - deg).abs() < 1e-9, "{deg} -> {back}");
        }
        // A clockwise turn is a negative ω.
        assert!(compass_rate_deg_s_to_paper(10.0) < 0.0);
        assert!(
            (paper_rate_to_compass_deg_s(compass_rate_deg_s_to_paper(12.5)) - 12.5).abs() < 1e-12
        );
    }

    #[test]
    fn heading_unwraps_near_the_previous_one() {
        let near = compass_deg_to_paper(359.0) + 2.0 * std::f64::consts::TAU;
        let phi = compass_deg_to_paper_near(1.0, near);
        assert!(
            (phi - near - (-2.0f64).to_radians()).abs() < 1e-9,
            "{phi} {near}"
        );
    }
}
