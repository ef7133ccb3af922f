//! An error and its causes as one line, for a program's last word on stderr.
//!
//! Some errors name their cause in their own text and also return it as their `source()` (a
//! mission file that cannot be read says why, then adds a hint). Printing the whole chain, as
//! anyhow's `{:#}` does, would then say the cause twice. [`error_text`] adds a cause only when
//! the text so far does not already hold it.

use std::error::Error;

/// The error's text, then each cause that the text does not already hold, joined by `: `.
pub fn error_text(err: &(dyn Error + 'static)) -> String {
    let mut text = err.to_string();
    let mut cause = err.source();
    while let Some(c) = cause {
        let said = c.to_string();
        if !text.contains(&said) {
            text.push_str(": ");
            text.push_str(&said);
        }
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[derive(Debug, thiserror::Error)]
    #[error("{path}: cannot read mission file: {source} (hint: check the path)")]
    struct Read {
        path: String,
        source: std::io::Error,
    }

    #[test]
    fn a_cause_the_text_already_holds_is_said_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(Read {
            path: "a.moos".into(),
            source: io,
        })
        .context("starting");
        assert_eq!(
            format!("{e:#}"),
            "starting: a.moos: cannot read mission file: No such file (hint: check the path): No such file"
        );
        assert_eq!(
            error_text(e.as_ref()),
            "starting: a.moos: cannot read mission file: No such file (hint: check the path)"
        );
    }

    #[test]
    fn every_other_cause_is_kept_in_order() {
        let e = Err::<(), _>(std::io::Error::other("disk full"))
            .context("writing out.mcap")
            .context("recover")
            .unwrap_err();
        assert_eq!(
            error_text(e.as_ref()),
            "recover: writing out.mcap: disk full"
        );
    }
}
