//! `iver2-preflight mission.moos`: the checks before the vehicle goes in the water, one line
//! each, green or red with the cause and the fix. Nothing is started and nothing is commanded:
//! the front seat is only asked for its data (`$OSD`), as iIver2 asks.
//!
//! - [`plan`]: the mission against the safety envelope and its time limit (pure);
//! - [`probe`]: the front seat over the line: what it answers to `$OSD`;
//! - [`Check`] and [`render`]: the lines.

pub mod plan;
pub mod probe;

/// One check's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    pub name: &'static str,
    pub ok: bool,
    /// What was found.
    pub detail: String,
    /// What to do about it (red only).
    pub fix: String,
}

impl Check {
    pub fn pass(name: &'static str, detail: impl Into<String>) -> Check {
        Check {
            name,
            ok: true,
            detail: detail.into(),
            fix: String::new(),
        }
    }

    pub fn fail(name: &'static str, detail: impl Into<String>, fix: impl Into<String>) -> Check {
        Check {
            name,
            ok: false,
            detail: detail.into(),
            fix: fix.into(),
        }
    }
}

/// The lines: `  ok  name  detail`, or `FAIL  name  detail` and its fix below, green and red
/// with `color`.
pub fn render(checks: &[Check], color: bool) -> String {
    let (green, red, dim, off) = if color {
        ("\x1b[32m", "\x1b[31m", "\x1b[2m", "\x1b[0m")
    } else {
        ("", "", "", "")
    };
    let width = checks.iter().map(|c| c.name.len()).max().unwrap_or(0);
    let mut s = String::new();
    for c in checks {
        if c.ok {
            s += &format!("{green}  ok{off}  {:<width$}  {}\n", c.name, c.detail);
        } else {
            s += &format!("{red}FAIL{off}  {:<width$}  {}\n", c.name, c.detail);
            s += &format!("      {:<width$}  {dim}fix: {}{off}\n", "", c.fix);
        }
    }
    let failed = checks.iter().filter(|c| !c.ok).count();
    s += &if failed == 0 {
        format!("{green}preflight passed{off}: {} checks\n", checks.len())
    } else {
        format!(
            "{red}preflight FAILED{off}: {failed} of {} checks\n",
            checks.len()
        )
    };
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_one_per_check_with_the_fix_under_a_red_one() {
        let checks = [
            Check::pass("apps", "5 processes"),
            Check::fail("front seat", "silent for 3 s", "check the cable"),
        ];
        let text = render(&checks, false);
        assert_eq!(
            text,
            "  ok  apps        5 processes\nFAIL  front seat  silent for 3 s\n                  fix: check the cable\npreflight FAILED: 1 of 2 checks\n"
        );
        assert!(render(&checks, true).contains("\x1b[31mFAIL"));
    }
}
