//! MOOS time in the log's terms: MCAP stamps messages in nanoseconds since the epoch.

/// MOOS time (s) as ns since the epoch; negative or non-finite times are 0.
pub fn moos_time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}
