//! Fault injection: the schedule (data, from the block) and the damage done to outgoing
//! sentences, drawn from a deterministic generator so that a seed repeats a run.

/// A fault at a time of the front seat's clock, in seconds since it started.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledFault {
    pub at: f64,
    pub kind: FaultKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum FaultKind {
    /// Answers nothing for `duration` s (commands are still read and obeyed).
    Silence { duration: f64 },
    /// The `$OSI` mode field becomes `mode`.
    ModeChange { mode: String },
    /// The link is closed for `duration` s, then opened anew.
    DropLink { duration: f64 },
}

impl ScheduledFault {
    /// Is `t` (s since the start) inside this fault's window (a silence or a drop)?
    pub fn covers(&self, t: f64) -> bool {
        match self.kind {
            FaultKind::Silence { duration } | FaultKind::DropLink { duration } => {
                t >= self.at && t < self.at + duration
            }
            FaultKind::ModeChange { .. } => false,
        }
    }
}

/// xorshift64* (Vigna), seeded through splitmix64 so that every seed, 0 included, gives a
/// good stream. Small, fast and the same everywhere.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        Rng(if z == 0 { 0x2545_F491_4F6C_DD1D } else { z })
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.unit() * n as f64) as usize % n
    }
}

/// What was done to a sentence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Damage {
    /// The byte at `index` (of the line) was `from` and is now `to`.
    Garbled { index: usize, from: u8, to: u8 },
    /// The checksum digits say `to` instead of `from`.
    BadChecksum { from: u8, to: u8 },
}

/// The characters a garbled byte becomes: printable and not framing (`$`, `*`), so the line
/// still reads as a sentence whose checksum fails.
const REPLACEMENTS: &[u8] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ.-";

/// Changes one byte of the sentence body (between `$` and `*`) of `line` (`$...*HH\r\n`).
/// The XOR checksum of a body changes with any single byte, so the line's checksum fails.
pub fn garble(line: &mut String, rng: &mut Rng) -> Option<Damage> {
    let star = line.rfind('*')?;
    if star < 2 {
        return None;
    }
    let index = 1 + rng.below(star - 1);
    let from = line.as_bytes()[index];
    let choices: Vec<u8> = REPLACEMENTS
        .iter()
        .copied()
        .filter(|&b| b != from)
        .collect();
    let to = choices[rng.below(choices.len())];
    let mut bytes = std::mem::take(line).into_bytes();
    bytes[index] = to;
    *line = String::from_utf8(bytes).expect("ASCII in, ASCII out");
    Some(Damage::Garbled { index, from, to })
}

/// Writes a wrong checksum into `line` (`$...*HH\r\n`).
pub fn bad_checksum(line: &mut String, rng: &mut Rng) -> Option<Damage> {
    let star = line.rfind('*')?;
    let digits = line.get(star + 1..star + 3)?;
    let from = u8::from_str_radix(digits, 16).ok()?;
    let to = from ^ (1 + rng.below(255)) as u8;
    line.replace_range(star + 1..star + 3, &format!("{to:02X}"));
    Some(Damage::BadChecksum { from, to })
}

#[cfg(test)]
mod tests {
    use super::*;
    use iver2::{SentenceError, parse};

    #[test]
    fn the_generator_repeats_and_spreads() {
        let a: Vec<u64> = (0..5)
            .scan(Rng::new(7), |r, _| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..5)
            .scan(Rng::new(7), |r, _| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        let mut r = Rng::new(0);
        let n = 100_000;
        let mean = (0..n).map(|_| r.unit()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        let mut counts = [0; 10];
        for _ in 0..n {
            counts[r.below(10)] += 1;
        }
        assert!(
            counts.iter().all(|&c| (9_000..11_000).contains(&c)),
            "{counts:?}"
        );
    }

    #[test]
    fn damaged_lines_fail_their_checksum_and_nothing_else() {
        let good = iver2::OmStop::default().to_line().unwrap();
        let mut r = Rng::new(3);
        for _ in 0..1000 {
            let mut l = good.clone();
            let d = garble(&mut l, &mut r).unwrap();
            assert_ne!(l, good, "{d:?}");
            assert!(
                matches!(parse(&l), Err(SentenceError::BadChecksum { .. })),
                "{l:?} {:?}",
                parse(&l)
            );
            let mut l = good.clone();
            bad_checksum(&mut l, &mut r).unwrap();
            assert!(
                matches!(parse(&l), Err(SentenceError::BadChecksum { .. })),
                "{l:?}"
            );
            assert_eq!(l.len(), good.len());
        }
    }

    #[test]
    fn windows() {
        let f = ScheduledFault {
            at: 20.0,
            kind: FaultKind::Silence { duration: 5.0 },
        };
        assert!(!f.covers(19.99) && f.covers(20.0) && f.covers(24.99) && !f.covers(25.0));
    }
}
