//! The front seat over its line: the port opened at iIver2's speed, `$OSD` sent as iIver2 sends
//! it, and what comes back for a while, counted and kept. Then the checks of what came: an
//! answer at all, sentences rather than noise, a state (`$OSI`), a GPS fix, a compass, a mode
//! that follows the backseat, and the clock against the GPS time.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use i_iver2::config::Port;
use iver2::{LineReader, Osd, Osi, Parsed, Rmc, RmcStatus, Sentence};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

use crate::Check;

/// What the line brought.
#[derive(Debug, Default, Clone)]
pub struct Heard {
    pub bytes: usize,
    pub lines: usize,
    /// Lines that were sentences of the link.
    pub sentences: usize,
    pub osi: Option<Osi>,
    /// Seconds from the first `$OSD` to the first `$OSI`.
    pub osi_after: Option<f64>,
    pub rmc: Option<Rmc>,
    /// The system clock when the last `$GPRMC` came (Unix s).
    pub rmc_at: f64,
    pub compass_heading: Option<f64>,
}

impl Heard {
    fn take(&mut self, line: &[u8], t0: Instant) {
        self.lines += 1;
        let Ok(Parsed::Sentence(s)) = iver2::parse(line) else {
            return;
        };
        self.sentences += 1;
        match s {
            Sentence::Osi(o) => {
                self.osi_after.get_or_insert(t0.elapsed().as_secs_f64());
                self.osi = Some(o);
            }
            Sentence::Rmc(r) => {
                self.rmc = Some(r);
                self.rmc_at = unix_now();
            }
            Sentence::Compass(c) => self.compass_heading = Some(c.heading_deg),
            _ => {}
        }
    }

    /// Enough to decide: a state, a fix report and a compass line.
    fn complete(&self) -> bool {
        self.osi.is_some() && self.rmc.is_some() && self.compass_heading.is_some()
    }
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Opens the port as iIver2 does (8N1 at `baud`; a TCP serial bridge as a TCP client).
pub async fn open(port: &Port, baud: u32) -> std::io::Result<Box<dyn Line>> {
    match port {
        Port::Serial(path) => Ok(Box::new(i_iver2::link::open_serial(path, baud)?)),
        Port::Tcp(host, p) => {
            let s = tokio::net::TcpStream::connect((host.as_str(), *p)).await?;
            Ok(Box::new(s))
        }
    }
}

/// A line to the front seat.
pub trait Line: AsyncRead + AsyncWrite + Unpin + Send {}
impl<T: AsyncRead + AsyncWrite + Unpin + Send> Line for T {}

/// Sends `$OSD` with `request` every quarter second and listens for `listen`, or until a state,
/// a fix report and a compass line have all come.
pub async fn listen(line: &mut Box<dyn Line>, request: &str, listen: Duration) -> Heard {
    let osd = iver2::format(&Sentence::Osd(Osd::new(request))).unwrap_or_default();
    let mut heard = Heard::default();
    let mut reader = LineReader::new();
    let t0 = Instant::now();
    let end = tokio::time::Instant::now() + listen;
    let mut ask = tokio::time::interval(Duration::from_millis(250));
    let mut buf = [0u8; 1024];
    loop {
        tokio::select! {
            _ = tokio::time::sleep_until(end) => break,
            _ = ask.tick() => {
                if line.write_all(osd.as_bytes()).await.is_err() {
                    break;
                }
            }
            r = line.read(&mut buf) => match r {
                Ok(0) | Err(_) => break,
                Ok(n) => {
                    heard.bytes += n;
                    let mut input = &buf[..n];
                    while let Some(l) = reader.next_line(&mut input) {
                        match l {
                            Ok(l) => {
                                let l = l.to_vec();
                                heard.take(&l, t0);
                            }
                            Err(_) => heard.lines += 1,
                        }
                    }
                    if heard.complete() {
                        break;
                    }
                }
            },
        }
    }
    heard
}

/// The Unix time of a `$GPRMC`'s date and time (None without both).
pub fn rmc_unix(r: &Rmc) -> Option<f64> {
    let (d, t) = (r.date?, r.time?);
    // the year's two digits: 80 to 99 are the 1900s (GPS began in 1980), the rest the 2000s
    let century = if d.year >= 80 { 1900 } else { 2000 };
    let (y, m, day) = (
        century + i64::from(d.year),
        i64::from(d.month),
        i64::from(d.day),
    );
    // days from the civil date (Howard Hinnant's algorithm)
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some(days as f64 * 86_400.0 + t.seconds_of_day())
}

/// The speeds tried when the front seat does not answer at its configured one.
pub const OTHER_BAUDS: &[u32] = &[19200, 9600, 38400, 57600, 115200, 4800];

/// The first of [`OTHER_BAUDS`] (not `baud`) at which the front seat answers with a sentence.
pub async fn answering_baud(port: &Port, baud: u32, request: &str) -> Option<u32> {
    for &b in OTHER_BAUDS.iter().filter(|b| **b != baud) {
        let Ok(mut line) = open(port, b).await else {
            continue;
        };
        if listen(&mut line, request, Duration::from_millis(1000))
            .await
            .sentences
            > 0
        {
            return Some(b);
        }
    }
    None
}

/// The checks of what came: `front seat`, `gps`, `compass`, `mode`, `clock`. `answers_at` is
/// the speed at which a silent front seat was found to answer, if one was.
pub fn checks(
    h: &Heard,
    baud: u32,
    answers_at: Option<u32>,
    listen: Duration,
    clock_tolerance: f64,
) -> Vec<Check> {
    let secs = listen.as_secs_f64();
    let mut out = Vec::new();
    let answered = match (&h.osi, h.bytes, h.sentences) {
        (None, _, 0) if answers_at.is_some() => {
            let b = answers_at.unwrap_or(baud);
            out.push(Check::fail(
                "front seat",
                format!(
                    "no sentence in {secs:.0} s at {baud} baud, but it answers at {b} baud: the line's speed is wrong"
                ),
                format!("set iIver2's baud = {b} (the front seat's backseat port)"),
            ));
            false
        }
        (Some(o), _, _) => {
            out.push(Check::pass(
                "front seat",
                format!(
                    "$OSI {:.2} s after the first $OSD ({} sentences, mode {}{})",
                    h.osi_after.unwrap_or(0.0),
                    h.sentences,
                    if o.mode_letters.is_empty() {
                        "?"
                    } else {
                        &o.mode_letters
                    },
                    if o.mission_name.is_empty() {
                        String::new()
                    } else {
                        format!(", mission `{}`", o.mission_name)
                    }
                ),
            ));
            true
        }
        (None, 0, _) => {
            out.push(Check::fail(
                "front seat",
                format!("silent: not a byte in {secs:.0} s of $OSD"),
                "is UVC running with the backseat's Remote Helm enabled on this port? check the cable and the port (iIver2's port)",
            ));
            false
        }
        (None, n, 0) => {
            out.push(Check::fail(
                "front seat",
                format!("{n} bytes in {} lines, not one a sentence: noise, as from a line at the wrong speed", h.lines),
                format!("set iIver2's baud to the front seat's (it is {baud} here; UVC's backseat port is usually 19200, 8N1)"),
            ));
            false
        }
        (None, _, n) => {
            out.push(Check::fail(
                "front seat",
                format!("{n} sentences but no $OSI in {secs:.0} s"),
                "ask for the state: iIver2's request must hold S ($OSD,G,C,S,P), and UVC's Remote Helm must answer it",
            ));
            false
        }
    };
    if !answered {
        out.push(Check::fail(
            "gps",
            "not checked: the front seat did not answer",
            "fix the line first",
        ));
        return out;
    }
    match &h.rmc {
        Some(r) if r.status == RmcStatus::Active => out.push(Check::pass(
            "gps",
            format!(
                "fix at {:.6}, {:.6}",
                r.lat_deg.unwrap_or(f64::NAN),
                r.lon_deg.unwrap_or(f64::NAN)
            ),
        )),
        Some(_) => out.push(Check::fail(
            "gps",
            "no fix: $GPRMC is void (V)",
            "at the surface with a clear sky the receiver needs a minute; check the GPS antenna and the vehicle's depth",
        )),
        None => out.push(Check::fail(
            "gps",
            format!("no $GPRMC in {secs:.0} s"),
            "iIver2's request must hold G; check the front seat's GPS",
        )),
    }
    match (h.compass_heading, &h.osi) {
        (Some(c), _) => out.push(Check::pass("compass", format!("heading {c:.1} deg"))),
        (None, Some(o)) if o.true_heading_deg.is_finite() => out.push(Check::pass(
            "compass",
            format!(
                "no compass line; $OSI's heading {:.1} deg",
                o.true_heading_deg
            ),
        )),
        _ => out.push(Check::fail(
            "compass",
            format!("no compass line in {secs:.0} s"),
            "iIver2's request must hold C; check the compass",
        )),
    }
    if let Some(o) = &h.osi {
        let mode = o.mode();
        if mode.follows_remote_helm() {
            out.push(Check::pass(
                "mode",
                format!("{mode:?} ({}): it follows $OMS", o.mode_letters),
            ));
        } else {
            out.push(Check::fail(
                "mode",
                format!(
                    "{mode:?} (`{}`): the front seat will not follow the backseat's $OMS",
                    o.mode_letters
                ),
                "start a UVC mission with Remote Helm (mode N), and release any manual override",
            ));
        }
    }
    match h
        .rmc
        .as_ref()
        .filter(|r| r.status == RmcStatus::Active)
        .and_then(rmc_unix)
    {
        Some(gps) => {
            let off = h.rmc_at - gps;
            if off.abs() <= clock_tolerance {
                out.push(Check::pass(
                    "clock",
                    format!("{off:+.2} s from the GPS time (within {clock_tolerance} s)"),
                ));
            } else {
                out.push(Check::fail(
                    "clock",
                    format!("{off:+.1} s from the GPS time"),
                    "set the clock: `timedatectl set-ntp true` with a network, else `date -s` from the GPS time; the logs and MOOS time stamp with it",
                ));
            }
        }
        None => out.push(Check::fail(
            "clock",
            "no valid GPS time to check the clock against",
            "get a GPS fix first",
        )),
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gps_date_and_time_are_unix_time() {
        let r = match iver2::parse(
            "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A",
        ) {
            Ok(Parsed::Sentence(Sentence::Rmc(r))) => r,
            other => panic!("{other:?}"),
        };
        // 1994-03-23 12:35:19 UTC
        assert_eq!(rmc_unix(&r), Some(764_426_119.0));
    }
}
