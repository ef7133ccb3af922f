//! `--response=[pattern:]ms,...`: each client's write-consolidation period (§11).
//!
//! The DB tells every async client its period in the dval2 of the TIMING reply (§6); a libMOOS
//! client then holds its outgoing mail for that long before it sends. The period is looked up once,
//! when the client connects, by its name: the first entry whose pattern (`*` and `?` globs)
//! matches wins. Entries are searched in the reference's order (`CMOOSCommServer::Run`): the
//! entries with a glob first, the last written first, then the plain names in the order written.
//! So `--response=*:100,fast_app:0` gives `fast_app` 100 ms, as the C++ MOOSDB does.

use super::filter::wild_cmp;

/// The parsed `--response` list.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseList {
    /// (pattern, seconds), in search order.
    entries: Vec<(String, f64)>,
}

/// An entry of `--response` that is not `[client_name:]time_ms`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--response entry `{entry}` is not [client_name:]time_ms (milliseconds, 0 or more)")]
pub struct ResponseError {
    pub entry: String,
}

impl Default for ResponseList {
    /// No `--response`: every client gets 0 (the reference's default string is `"0"`).
    fn default() -> Self {
        ResponseList {
            entries: vec![("*".into(), 0.0)],
        }
    }
}

impl ResponseList {
    /// Parses `x_app:20,y_app:100,*_instrument:0` (a bare number applies to every client).
    pub fn parse(text: &str) -> Result<ResponseList, ResponseError> {
        let mut globs: Vec<(String, f64)> = Vec::new();
        let mut names: Vec<(String, f64)> = Vec::new();
        for raw in text.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let bad = || ResponseError {
                entry: raw.to_string(),
            };
            let (who, ms) = match raw.split_once(':') {
                Some((w, n)) => (w.trim(), n.trim()),
                None => ("*", raw),
            };
            let ms: f64 = ms.parse().map_err(|_| bad())?;
            if who.is_empty() || !ms.is_finite() || ms < 0.0 {
                return Err(bad());
            }
            let entry = (who.to_string(), ms / 1000.0);
            if who.contains(['*', '?']) {
                globs.insert(0, entry);
            } else {
                names.push(entry);
            }
        }
        globs.extend(names);
        Ok(ResponseList { entries: globs })
    }

    /// The period (seconds) for a client of this name; 0 when nothing matches.
    pub fn period_for(&self, client: &[u8]) -> f64 {
        self.entries
            .iter()
            .find(|(p, _)| wild_cmp(p.as_bytes(), client))
            .map_or(0.0, |(_, s)| *s)
    }

    /// The entries in search order, for the startup line.
    pub fn entries(&self) -> &[(String, f64)] {
        &self.entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_example() {
        let r = ResponseList::parse("x_app:20,y_app:100,*_instrument:0").unwrap();
        assert_eq!(r.period_for(b"x_app"), 0.020);
        assert_eq!(r.period_for(b"y_app"), 0.100);
        assert_eq!(r.period_for(b"gps_instrument"), 0.0);
        assert_eq!(r.period_for(b"other"), 0.0);
    }

    #[test]
    fn globs_are_searched_first_as_the_reference_does() {
        let r = ResponseList::parse("fast_app:0,*:100").unwrap();
        assert_eq!(r.period_for(b"fast_app"), 0.1);
        let r = ResponseList::parse("p*:10,*:50,pA:1").unwrap();
        // the last glob written is searched first
        assert_eq!(r.period_for(b"pA"), 0.05);
        assert_eq!(r.period_for(b"uX"), 0.05);
        let r = ResponseList::parse("pA:1,pB:2").unwrap();
        assert_eq!(r.period_for(b"pB"), 0.002);
    }

    #[test]
    fn a_bare_number_is_every_client() {
        let r = ResponseList::parse("25").unwrap();
        assert_eq!(r.period_for(b"anyone"), 0.025);
        assert_eq!(ResponseList::default().period_for(b"anyone"), 0.0);
    }

    #[test]
    fn bad_entries_are_named() {
        for bad in ["x_app:fast", "x_app:-5", ":20", "x:1e999", "abc"] {
            let e = ResponseList::parse(&format!("y:1,{bad}")).unwrap_err();
            assert_eq!(e.entry, bad);
        }
    }
}
