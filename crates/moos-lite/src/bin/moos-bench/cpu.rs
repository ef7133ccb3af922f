//! The server's CPU time from /proc/PID/stat: user and system time of all its threads, living and
//! exited, so that CPU per delivered message can be compared between DBs.

/// Linux reports `utime` and `stime` in USER_HZ ticks, fixed at 100 per second for user space on
/// every architecture (`sysconf(_SC_CLK_TCK)`).
const TICKS_PER_SECOND: f64 = 100.0;

/// (user, system) CPU seconds of process `pid` so far.
pub fn cpu_seconds(pid: u32) -> Option<(f64, f64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    parse_stat(&s)
}

/// Fields 14 and 15 of a `/proc/PID/stat` line; the command name (field 2) may hold spaces and
/// parentheses, so the fields are counted from its last `)`.
fn parse_stat(s: &str) -> Option<(f64, f64)> {
    let rest = &s[s.rfind(')')? + 1..];
    let mut f = rest.split_whitespace();
    // after the name: state (3), ppid, pgrp, session, tty_nr, tpgid, flags, minflt, cminflt,
    // majflt, cmajflt (13), utime (14), stime (15)
    let utime: u64 = f.nth(11)?.parse().ok()?;
    let stime: u64 = f.next()?.parse().ok()?;
    Some((
        utime as f64 / TICKS_PER_SECOND,
        stime as f64 / TICKS_PER_SECOND,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_utime_and_stime_after_a_name_with_spaces() {
        let line = "4242 (a (b) c) S 1 4242 4242 0 -1 4194560 1234 0 5 0 250 75 0 0 20 0 3 0 99 \
                    1000 200 18446744073709551615";
        assert_eq!(parse_stat(line), Some((2.5, 0.75)));
    }
}
