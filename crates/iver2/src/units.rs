//! The link's units and SI (FRONTSEAT.md, "What a backseat interface must decide"): the front
//! seat speaks knots and feet, this crate's values are m/s and metres.

/// One knot in m/s, as FRONTSEAT.md gives it.
pub const KNOT_MPS: f64 = 0.514444;

/// One foot in metres.
pub const FOOT_M: f64 = 0.3048;

pub fn knots_to_mps(knots: f64) -> f64 {
    knots * KNOT_MPS
}

pub fn mps_to_knots(mps: f64) -> f64 {
    mps / KNOT_MPS
}

pub fn feet_to_m(feet: f64) -> f64 {
    feet * FOOT_M
}

pub fn m_to_feet(m: f64) -> f64 {
    m / FOOT_M
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_are_inverse() {
        assert_eq!(knots_to_mps(1.0), 0.514444);
        assert_eq!(feet_to_m(10.0), 3.048);
        assert!((mps_to_knots(knots_to_mps(3.7)) - 3.7).abs() < 1e-12);
        assert!((m_to_feet(feet_to_m(123.4)) - 123.4).abs() < 1e-12);
    }
}
