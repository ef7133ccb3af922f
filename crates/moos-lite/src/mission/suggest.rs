//! The fix hint for an unknown key: the known key it is most likely a typo of.

/// Edit distance (insertions, deletions, substitutions), ignoring ASCII case.
fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().map(|c| c.to_ascii_lowercase()).collect();
    let b: Vec<char> = b.chars().map(|c| c.to_ascii_lowercase()).collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The known key closest to `key`, if it is close enough to be a typo of it (at most a
/// third of its letters differ, and at most 3).
pub fn closest<'a>(key: &str, known: &[&'a str]) -> Option<&'a str> {
    if key.len() > 100 {
        return None;
    }
    known
        .iter()
        .map(|k| (distance(key, k), *k))
        .filter(|(d, k)| *d <= 3 && *d * 3 <= k.len().max(3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// The one-line hint for an unknown key of `app`'s block.
pub fn unknown_key_hint(key: &str, known: &[&str], app: &str) -> String {
    if let Some(rest) = key.strip_prefix('#') {
        return format!(
            "`#` comments nothing in a mission file: write `// {rest} = ...` to comment the line out"
        );
    }
    match closest(key, known) {
        Some(k) => format!("did you mean `{k}`? `{app} -e` lists every parameter"),
        None => format!("remove it, or see `{app} -e` for the parameters"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_their_key() {
        let known = ["stale_nav_timeout", "contact_timeout", "AppTick", "r"];
        assert_eq!(
            closest("stale_nav_timout", &known),
            Some("stale_nav_timeout")
        );
        assert_eq!(
            closest("STALE_NAV_TIMEOUT_", &known),
            Some("stale_nav_timeout")
        );
        assert_eq!(closest("apptik", &known), Some("AppTick"));
        assert_eq!(closest("wobble_factor", &known), None);
        assert_eq!(closest("x", &known), Some("r"));
        assert!(unknown_key_hint("wobble", &known, "pX").contains("pX -e"));
        assert!(unknown_key_hint("#AppTick", &known, "pX").contains("// AppTick = ..."));
    }
}
