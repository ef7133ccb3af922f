//! MOOS mission logs in MCAP.
//!
//! - [`record`]: one MOOS message as a JSON record, losslessly (the value encoding);
//! - [`writer`]: the file layout (a channel per variable, the derived Foxglove channels, the
//!   mission attachment, the `moos` metadata record);
//! - [`sink`]: the writer on its own thread behind a bounded queue;
//! - [`reader`]: reading whole or truncated files; [`recover`]: rewriting them complete;
//! - [`alog`]: pLogger's `.alog` text, both ways;
//! - [`replay`]: republishing a log into a running MOOSDB;
//! - [`time`]: MOOS time as the log's nanoseconds;
//! - [`logger`]: the pLogMCAP app.

pub mod alog;
pub mod derive;
pub mod disk;
pub mod foxglove;
pub mod logger;
pub mod reader;
pub mod record;
pub mod recover;
pub mod replay;
pub mod sink;
pub mod time;
pub mod writer;

/// Wall clock, ns since the Unix epoch.
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// `YYYY-MM-DD`, `HH:MM:SS` of a Unix time in UTC (the civil calendar, no time-zone data).
pub fn utc_parts(secs: i64) -> ((i64, u32, u32), (u32, u32, u32)) {
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400) as u32;
    // Howard Hinnant's days-to-civil.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = if m <= 2 { y + 1 } else { y };
    ((y, m, d), (sod / 3600, sod / 60 % 60, sod % 60))
}

#[cfg(test)]
mod tests {
    #[test]
    fn civil_dates() {
        assert_eq!(super::utc_parts(0), ((1970, 1, 1), (0, 0, 0)));
        assert_eq!(
            super::utc_parts(951_782_400 + 3661),
            ((2000, 2, 29), (1, 1, 1))
        );
        assert_eq!(
            super::utc_parts(1_797_163_200),
            ((2026, 12, 13), (12, 0, 0))
        );
    }
}
