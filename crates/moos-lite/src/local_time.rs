//! Wall-clock dates in the machine's local time zone, as the C library's `ctime` and the
//! MOOSDB event log print them.

use chrono::{Local, TimeZone};

/// `ctime`'s text of a Unix time without its newline: `Wed Dec 16 15:02:54 2026` (local time;
/// pLogger's `FILE OPENED ON`).
pub fn ctime(unix_secs: i64) -> String {
    match Local.timestamp_opt(unix_secs, 0).earliest() {
        Some(t) => t.format("%a %b %e %H:%M:%S %Y").to_string(),
        None => String::from("Thu Jan  1 00:00:00 1970"),
    }
}

/// The stamp of a MOOSDB `--event_log` line, now: `15:02:54 16/12/2026 ` (local time, day and
/// month not padded, a trailing space, as `MOOSDBLogger` writes it).
pub fn event_stamp() -> String {
    Local::now().format("%H:%M:%S %-d/%-m/%Y ").to_string()
}

/// Seconds since the Unix epoch, now (wall clock, never warped).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ctime_layout() {
        let s = ctime(1_765_897_374);
        // `Www Mmm dd hh:mm:ss yyyy`, the day padded with a space
        assert_eq!(s.len(), 24, "{s}");
        assert!(s.ends_with(" 2025") || s.ends_with(" 2026"), "{s}");
        assert_eq!(&s[13..14], ":", "{s}");
        let s = event_stamp();
        assert!(s.ends_with(' ') && s.matches('/').count() == 2, "{s}");
    }
}
