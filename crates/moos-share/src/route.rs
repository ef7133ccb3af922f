//! The share directives as values: where a route sends (`host:port`, `multicast_N`), what an
//! output shares (an exact name or a `var_pattern:app_pattern` wildcard), and the three ways
//! to write them: the long-hand `output = src_name = X, dest_name = Y, route = A & B,
//! frequency = F`, the shorthand `X->Y:host:port@F & multicast_8` of `-o=` (and of an
//! `output =` line with no `=` in its value), and the run-time `PSHARE_CMD` string
//! `cmd=output,src_name=...`.
//!
//! As the reference, spaces are removed from a long-hand value before it is read, and its keys
//! are case-insensitive. Unlike the reference, a bad piece (an unknown key, a port that is not
//! a number, a channel over 255, a frequency that is not a number) is an error naming it
//! rather than a piece silently skipped or read as 0.

use std::fmt;

/// The reference's default multicast group.
pub const DEFAULT_MULTICAST_ADDRESS: &str = "224.1.1.11";
/// The reference's default port of channel 0; channel N is this port plus N.
pub const DEFAULT_MULTICAST_BASE_PORT: u16 = 24460;
/// Channels `multicast_0` to `multicast_255`.
pub const MULTICAST_CHANNELS: u16 = 256;

/// Why a directive cannot be read. Each names the piece at fault.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RouteError {
    #[error("`{0}` is missing")]
    MissingField(&'static str),
    #[error("`{0}` is empty")]
    EmptyField(&'static str),
    #[error("`{0}` is not a field of this directive (known: {1})")]
    UnknownField(String, &'static str),
    #[error("`{0}` is given twice")]
    DuplicateField(String),
    #[error("route `{0}` is not host:port or multicast_N")]
    BadRoute(String),
    #[error("route `{0}`: the port is not a number from 1 to 65535")]
    BadPort(String),
    #[error("route `{0}`: the channel is not a number from 0 to 255")]
    BadChannel(String),
    #[error("channel {channel} on base port {base} is past port 65535")]
    ChannelPort { channel: u8, base: u16 },
    #[error("frequency `{0}` is not a number of Hz >= 0")]
    BadFrequency(String),
    #[error(
        "source `{0}`: a wildcard source is var_pattern:app_pattern with a non-empty var pattern"
    )]
    BadSource(String),
    #[error("shorthand `{piece}`: {why}")]
    Shorthand { piece: String, why: &'static str },
    #[error("cmd `{0}` is neither output nor input")]
    BadCommand(String),
    #[error("already listening on {0}")]
    DuplicateInput(String),
}

/// A route as written: a unicast `host:port`, or channel N of the multicast group.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    Udp { host: String, port: u16 },
    Multicast(u8),
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Udp { host, port } => write!(f, "{host}:{port}"),
            Target::Multicast(n) => write!(f, "multicast_{n}"),
        }
    }
}

impl Target {
    /// `host:port` or `multicast_N` (no spaces).
    pub fn parse(piece: &str) -> Result<Target, RouteError> {
        if let Some(n) = piece.strip_prefix("multicast_") {
            let digits = !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit());
            return match n.parse::<u8>() {
                Ok(n) if digits => Ok(Target::Multicast(n)),
                _ => Err(RouteError::BadChannel(piece.to_string())),
            };
        }
        let Some((host, port)) = piece.split_once(':') else {
            return Err(RouteError::BadRoute(piece.to_string()));
        };
        if host.is_empty() || port.is_empty() {
            return Err(RouteError::BadRoute(piece.to_string()));
        }
        match port.parse::<u16>() {
            Ok(p) if p > 0 && port.bytes().all(|b| b.is_ascii_digit()) => Ok(Target::Udp {
                host: host.to_string(),
                port: p,
            }),
            _ => Err(RouteError::BadPort(piece.to_string())),
        }
    }
}

/// Where channel numbers point: the group address and the port of channel 0.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Multicast {
    pub address: String,
    pub base_port: u16,
}

impl Default for Multicast {
    fn default() -> Self {
        Multicast {
            address: DEFAULT_MULTICAST_ADDRESS.to_string(),
            base_port: DEFAULT_MULTICAST_BASE_PORT,
        }
    }
}

impl Multicast {
    /// The address a target names: itself for unicast, the group and base port + N for a
    /// channel.
    pub fn endpoint(&self, target: &Target) -> Result<Endpoint, RouteError> {
        match target {
            Target::Udp { host, port } => Ok(Endpoint {
                host: host.clone(),
                port: *port,
                channel: None,
            }),
            Target::Multicast(n) => {
                let port =
                    self.base_port
                        .checked_add(u16::from(*n))
                        .ok_or(RouteError::ChannelPort {
                            channel: *n,
                            base: self.base_port,
                        })?;
                Ok(Endpoint {
                    host: self.address.clone(),
                    port,
                    channel: Some(*n),
                })
            }
        }
    }
}

/// A destination address, host as written (resolved by the app). Ordered as the reference
/// orders its addresses (host text, then port), which is the order of the input summary.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Endpoint {
    pub host: String,
    pub port: u16,
    /// The channel when this is a multicast route.
    pub channel: Option<u8>,
}

impl Endpoint {
    pub fn is_multicast(&self) -> bool {
        self.channel.is_some()
    }

    /// As the summaries write it: `host:port`, then `:multicast_N` for a channel.
    pub fn summary(&self) -> String {
        match self.channel {
            Some(n) => format!("{}:{}:multicast_{n}", self.host, self.port),
            None => format!("{}:{}", self.host, self.port),
        }
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.host, self.port)
    }
}

/// What an output shares.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Source {
    /// One variable by name.
    Exact(String),
    /// Every variable matching `var_pattern` whose source app matches `app_pattern` (globs,
    /// `*` and `?`).
    Wildcard {
        var_pattern: String,
        app_pattern: String,
    },
}

impl Source {
    /// A name with `*`, `?` or `:` is a wildcard `var_pattern[:app_pattern]` (app pattern `*`
    /// when absent or empty), as the reference reads it.
    pub fn parse(s: &str) -> Result<Source, RouteError> {
        let s = s.trim();
        if s.is_empty() {
            return Err(RouteError::EmptyField("src_name"));
        }
        if !s.contains(['*', '?', ':']) {
            return Ok(Source::Exact(s.to_string()));
        }
        let (var, app) = s.split_once(':').unwrap_or((s, ""));
        if var.is_empty() {
            return Err(RouteError::BadSource(s.to_string()));
        }
        Ok(Source::Wildcard {
            var_pattern: var.to_string(),
            app_pattern: if app.is_empty() { "*" } else { app }.to_string(),
        })
    }

    pub fn is_wildcard(&self) -> bool {
        matches!(self, Source::Wildcard { .. })
    }
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Exact(n) => write!(f, "{n}"),
            Source::Wildcard {
                var_pattern,
                app_pattern,
            } => write!(f, "{var_pattern}:{app_pattern}"),
        }
    }
}

/// One output directive: share `source` as `dest_name` on every target, at most `frequency`
/// times a second per target (0: every message).
///
/// For an exact source `dest_name` is the new name (the source's own when not given). For a
/// wildcard source it is a prefix added to each matched name: empty when not given or when it
/// holds `*` or `?`; `^` with a one-`*` var pattern names each message by what the `*`
/// matched (`*_X` sends `A_X` as `A`), as the reference does.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    pub source: Source,
    pub dest_name: String,
    pub targets: Vec<Target>,
    pub frequency: f64,
}

/// One input directive: listen on every target.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputSpec {
    pub targets: Vec<Target>,
}

/// A `PSHARE_CMD` request.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Output(OutputSpec),
    Input(InputSpec),
}

const OUTPUT_FIELDS: &str = "src_name, dest_name, route, frequency";
const INPUT_FIELDS: &str = "route";

/// `key=value,key=value` with spaces removed; keys lower-cased; each key at most once.
fn fields(
    text: &str,
    known: &[&str],
    known_text: &'static str,
) -> Result<Vec<(String, String)>, RouteError> {
    let text: String = text.chars().filter(|c| *c != ' ').collect();
    let mut out: Vec<(String, String)> = Vec::new();
    for piece in text.split(',') {
        if piece.trim().is_empty() {
            continue;
        }
        let Some((k, v)) = piece.split_once('=') else {
            return Err(RouteError::UnknownField(
                piece.trim().to_string(),
                known_text,
            ));
        };
        let k = k.trim().to_ascii_lowercase();
        if !known.contains(&k.as_str()) {
            return Err(RouteError::UnknownField(k, known_text));
        }
        if out.iter().any(|(o, _)| *o == k) {
            return Err(RouteError::DuplicateField(k));
        }
        out.push((k, v.trim().to_string()));
    }
    Ok(out)
}

fn field<'a>(f: &'a [(String, String)], key: &str) -> Option<&'a str> {
    f.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// `A & B & C` (no spaces left): every piece a target.
fn targets(routes: &str) -> Result<Vec<Target>, RouteError> {
    if routes.trim().is_empty() {
        return Err(RouteError::EmptyField("route"));
    }
    routes.split('&').map(|p| Target::parse(p.trim())).collect()
}

/// A frequency in Hz: a finite number >= 0.
pub fn parse_frequency(text: &str) -> Result<f64, RouteError> {
    match text.trim().parse::<f64>() {
        Ok(f) if f.is_finite() && f >= 0.0 => Ok(f),
        _ => Err(RouteError::BadFrequency(text.trim().to_string())),
    }
}

fn output_from_fields(f: &[(String, String)]) -> Result<OutputSpec, RouteError> {
    let src = field(f, "src_name").ok_or(RouteError::MissingField("src_name"))?;
    let source = Source::parse(src)?;
    let routes = field(f, "route").ok_or(RouteError::MissingField("route"))?;
    let targets = targets(routes)?;
    let frequency = match field(f, "frequency") {
        Some(v) => parse_frequency(v)?,
        None => 0.0,
    };
    let dest_name = dest_name_for(&source, field(f, "dest_name"))?;
    Ok(OutputSpec {
        source,
        dest_name,
        targets,
        frequency,
    })
}

/// The destination name (or prefix) of an output, from what was written.
fn dest_name_for(source: &Source, given: Option<&str>) -> Result<String, RouteError> {
    match (source, given) {
        (_, Some("")) => Err(RouteError::EmptyField("dest_name")),
        (Source::Exact(name), None) => Ok(name.clone()),
        (Source::Exact(_), Some(d)) => Ok(d.to_string()),
        (Source::Wildcard { .. }, None) => Ok(String::new()),
        (Source::Wildcard { .. }, Some(d)) if d.contains(['*', '?']) => Ok(String::new()),
        (Source::Wildcard { .. }, Some(d)) => Ok(d.to_string()),
    }
}

/// The long-hand output: `src_name = X, dest_name = Y, route = A & B, frequency = F`.
pub fn parse_output(text: &str) -> Result<OutputSpec, RouteError> {
    let f = fields(
        text,
        &["src_name", "dest_name", "route", "frequency"],
        OUTPUT_FIELDS,
    )?;
    output_from_fields(&f)
}

/// The long-hand input: `route = A & B`.
pub fn parse_input(text: &str) -> Result<InputSpec, RouteError> {
    let f = fields(text, &["route"], INPUT_FIELDS)?;
    let routes = field(&f, "route").ok_or(RouteError::MissingField("route"))?;
    Ok(InputSpec {
        targets: targets(routes)?,
    })
}

/// A config file's `output =` value: long-hand when it has an `=`, else shorthand.
pub fn parse_output_line(text: &str) -> Result<Vec<OutputSpec>, RouteError> {
    if text.contains('=') {
        Ok(vec![parse_output(text)?])
    } else {
        parse_shorthand_output(text)
    }
}

/// One shorthand output, `SRC->ROUTE & ROUTE ...`, each route `[dest:]host:port[@F]` or
/// `[dest:]multicast_N[@F]`: one [`OutputSpec`] per route, as each has its own name and
/// frequency.
pub fn parse_shorthand_output(text: &str) -> Result<Vec<OutputSpec>, RouteError> {
    let bad = |why| RouteError::Shorthand {
        piece: text.trim().to_string(),
        why,
    };
    let (src, routes) = text
        .split_once("->")
        .ok_or_else(|| bad("no `->` after the source"))?;
    let source = Source::parse(src)?;
    if routes.trim().is_empty() {
        return Err(bad("no route after `->`"));
    }
    let mut out = Vec::new();
    for whole in routes.split('&') {
        let whole = whole.trim();
        let bad = |why| RouteError::Shorthand {
            piece: whole.to_string(),
            why,
        };
        let (route, frequency) = match whole.split_once('@') {
            Some((r, f)) => (r.trim(), parse_frequency(f)?),
            None => (whole, 0.0),
        };
        if route.is_empty() {
            return Err(bad("empty route"));
        }
        let parts: Vec<&str> = route.split(':').map(str::trim).collect();
        let last = parts[parts.len() - 1];
        let (dest, target) = if last.starts_with("multicast_") {
            match parts.as_slice() {
                [m] => (None, Target::parse(m)?),
                [d, m] => (Some(*d), Target::parse(m)?),
                _ => return Err(bad("too many parts: [dest:]multicast_N")),
            }
        } else {
            match parts.as_slice() {
                [_] => {
                    return Err(bad(
                        "not enough parts: [dest:]host:port or [dest:]multicast_N",
                    ));
                }
                [h, p] => (None, Target::parse(&format!("{h}:{p}"))?),
                [d, h, p] => (Some(*d), Target::parse(&format!("{h}:{p}"))?),
                _ => return Err(bad("too many parts: [dest:]host:port")),
            }
        };
        out.push(OutputSpec {
            dest_name: dest_name_for(&source, dest)?,
            source: source.clone(),
            targets: vec![target],
            frequency,
        });
    }
    Ok(out)
}

/// `-o=` on the command line: shorthand outputs separated by commas.
pub fn parse_shorthand_outputs(text: &str) -> Result<Vec<OutputSpec>, RouteError> {
    let mut out = Vec::new();
    for item in text.split(',').filter(|s| !s.trim().is_empty()) {
        out.extend(parse_shorthand_output(item)?);
    }
    Ok(out)
}

/// `-i=` on the command line: `A & B`, or several such separated by commas.
pub fn parse_shorthand_inputs(text: &str) -> Result<Vec<InputSpec>, RouteError> {
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|item| {
            let routes: String = item.chars().filter(|c| *c != ' ').collect();
            Ok(InputSpec {
                targets: targets(&routes)?,
            })
        })
        .collect()
}

/// A `PSHARE_CMD` string: `cmd=output,src_name=P,dest_name=H,route=multicast_9,frequency=10`
/// or `cmd=input,route=localhost:9067`.
pub fn parse_command(text: &str) -> Result<Command, RouteError> {
    let f = fields(
        text,
        &["cmd", "src_name", "dest_name", "route", "frequency"],
        "cmd, src_name, dest_name, route, frequency",
    )?;
    let cmd = field(&f, "cmd").ok_or(RouteError::MissingField("cmd"))?;
    let rest: Vec<(String, String)> = f.iter().filter(|(k, _)| k != "cmd").cloned().collect();
    if cmd.eq_ignore_ascii_case("output") {
        output_from_fields(&rest).map(Command::Output)
    } else if cmd.eq_ignore_ascii_case("input") {
        if let Some((k, _)) = rest.iter().find(|(k, _)| k != "route") {
            return Err(RouteError::UnknownField(k.clone(), INPUT_FIELDS));
        }
        let routes = field(&rest, "route").ok_or(RouteError::MissingField("route"))?;
        Ok(Command::Input(InputSpec {
            targets: targets(routes)?,
        }))
    } else {
        Err(RouteError::BadCommand(cmd.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn udp(host: &str, port: u16) -> Target {
        Target::Udp {
            host: host.into(),
            port,
        }
    }

    fn exact(s: &str) -> Source {
        Source::Exact(s.into())
    }

    fn wild(v: &str, a: &str) -> Source {
        Source::Wildcard {
            var_pattern: v.into(),
            app_pattern: a.into(),
        }
    }

    #[test]
    fn targets_as_written() {
        assert_eq!(Target::parse("localhost:9010"), Ok(udp("localhost", 9010)));
        assert_eq!(
            Target::parse("18.38.2.158:10007"),
            Ok(udp("18.38.2.158", 10007))
        );
        assert_eq!(Target::parse("multicast_8"), Ok(Target::Multicast(8)));
        assert_eq!(Target::parse("multicast_0"), Ok(Target::Multicast(0)));
        assert_eq!(Target::parse("multicast_255"), Ok(Target::Multicast(255)));
        for bad in [
            "multicast_256",
            "multicast_",
            "multicast_x",
            "multicast_-1",
            "multicast_+3",
        ] {
            assert_eq!(
                Target::parse(bad),
                Err(RouteError::BadChannel(bad.into())),
                "{bad}"
            );
        }
        for bad in ["localhost", ":9000", "localhost:", ""] {
            assert_eq!(
                Target::parse(bad),
                Err(RouteError::BadRoute(bad.into())),
                "{bad}"
            );
        }
        for bad in ["h:0", "h:65536", "h:+9", "h:90x", "h:1:2"] {
            assert_eq!(
                Target::parse(bad),
                Err(RouteError::BadPort(bad.into())),
                "{bad}"
            );
        }
    }

    #[test]
    fn channels_are_ports_above_the_base() {
        let m = Multicast::default();
        let e = m.endpoint(&Target::Multicast(8)).unwrap();
        assert_eq!(e.host, "224.1.1.11");
        assert_eq!(e.port, 24468);
        assert_eq!(e.summary(), "224.1.1.11:24468:multicast_8");
        assert_eq!(e.to_string(), "224.1.1.11:24468");
        let u = m.endpoint(&udp("localhost", 9010)).unwrap();
        assert_eq!(u.summary(), "localhost:9010");
        let high = Multicast {
            address: "224.1.1.12".into(),
            base_port: 65400,
        };
        assert_eq!(
            high.endpoint(&Target::Multicast(200)),
            Err(RouteError::ChannelPort {
                channel: 200,
                base: 65400
            })
        );
        assert_eq!(high.endpoint(&Target::Multicast(135)).unwrap().port, 65535);
    }

    #[test]
    fn sources_exact_and_wildcard() {
        assert_eq!(Source::parse(" NAV_X "), Ok(exact("NAV_X")));
        assert_eq!(Source::parse("SHARE_*:*"), Ok(wild("SHARE_*", "*")));
        assert_eq!(Source::parse("*_WARNING:ST?"), Ok(wild("*_WARNING", "ST?")));
        assert_eq!(Source::parse("V*"), Ok(wild("V*", "*")));
        assert_eq!(Source::parse("V?:"), Ok(wild("V?", "*")));
        assert_eq!(Source::parse("*:MyApp"), Ok(wild("*", "MyApp")));
        assert_eq!(Source::parse("X:pNav"), Ok(wild("X", "pNav")));
        assert_eq!(
            Source::parse(":pNav"),
            Err(RouteError::BadSource(":pNav".into()))
        );
        assert_eq!(Source::parse("  "), Err(RouteError::EmptyField("src_name")));
    }

    #[test]
    fn long_hand_outputs() {
        let o = parse_output(
            "src_name = X, dest_name = Y, route = localhost:9010 & multicast_8 & 10.0.0.2:9000, frequency = 2.5",
        )
        .unwrap();
        assert_eq!(
            o,
            OutputSpec {
                source: exact("X"),
                dest_name: "Y".into(),
                targets: vec![
                    udp("localhost", 9010),
                    Target::Multicast(8),
                    udp("10.0.0.2", 9000)
                ],
                frequency: 2.5,
            }
        );
        // dest_name defaults to src_name; keys ignore case; frequency defaults to 0
        let o = parse_output("SRC_NAME=Z,Route=oceanai.mit.edu:9020").unwrap();
        assert_eq!(o.dest_name, "Z");
        assert_eq!(o.frequency, 0.0);
        // wildcard: dest_name is a prefix, none when absent or itself a pattern
        let o = parse_output("src_name=SHARE_*:*, dest_name=W_, route=localhost:9931").unwrap();
        assert_eq!(
            (o.source, o.dest_name.as_str()),
            (wild("SHARE_*", "*"), "W_")
        );
        assert_eq!(parse_output("src_name=A*,route=h:1").unwrap().dest_name, "");
        assert_eq!(
            parse_output("src_name=A*,dest_name=B*,route=h:1")
                .unwrap()
                .dest_name,
            ""
        );
        assert_eq!(
            parse_output("src_name=*_X,dest_name=^,route=h:1")
                .unwrap()
                .dest_name,
            "^"
        );
    }

    #[test]
    fn long_hand_errors_name_the_piece() {
        assert_eq!(
            parse_output("route=h:1"),
            Err(RouteError::MissingField("src_name"))
        );
        assert_eq!(
            parse_output("src_name=X"),
            Err(RouteError::MissingField("route"))
        );
        assert_eq!(
            parse_output("src_name=X,route="),
            Err(RouteError::EmptyField("route"))
        );
        assert_eq!(
            parse_output("src_name=X,dest_name=,route=h:1"),
            Err(RouteError::EmptyField("dest_name"))
        );
        assert_eq!(
            parse_output("src_name=X,dest_nme=Y,route=h:1"),
            Err(RouteError::UnknownField("dest_nme".into(), OUTPUT_FIELDS))
        );
        assert_eq!(
            parse_output("src_name=X,src_name=Y,route=h:1"),
            Err(RouteError::DuplicateField("src_name".into()))
        );
        assert_eq!(
            parse_output("src_name=X,route=h:1,frequency=fast"),
            Err(RouteError::BadFrequency("fast".into()))
        );
        assert_eq!(
            parse_output("src_name=X,route=h:1,frequency=-1"),
            Err(RouteError::BadFrequency("-1".into()))
        );
        assert_eq!(
            parse_output("src_name=X,route=h:1 & multicast_300"),
            Err(RouteError::BadChannel("multicast_300".into()))
        );
        assert_eq!(
            parse_output("src_name=X,route=h:1&&h:2"),
            Err(RouteError::BadRoute("".into()))
        );
        let e = parse_output("src_name=X,route=h:1,colour=red").unwrap_err();
        assert!(e.to_string().contains("`colour`"), "{e}");
    }

    #[test]
    fn long_hand_inputs() {
        assert_eq!(
            parse_input("route = localhost:9067 & multicast_9"),
            Ok(InputSpec {
                targets: vec![udp("localhost", 9067), Target::Multicast(9)]
            })
        );
        assert_eq!(
            parse_input("port=9"),
            Err(RouteError::UnknownField("port".into(), INPUT_FIELDS))
        );
        assert_eq!(parse_input(""), Err(RouteError::MissingField("route")));
    }

    #[test]
    fn shorthand_outputs_each_route_with_its_name_and_rate() {
        let o =
            parse_shorthand_outputs("VAR1->Var2:18.38.2.158:10007@4.0, VAR3->multicast_8").unwrap();
        assert_eq!(
            o,
            vec![
                OutputSpec {
                    source: exact("VAR1"),
                    dest_name: "Var2".into(),
                    targets: vec![udp("18.38.2.158", 10007)],
                    frequency: 4.0
                },
                OutputSpec {
                    source: exact("VAR3"),
                    dest_name: "VAR3".into(),
                    targets: vec![Target::Multicast(8)],
                    frequency: 0.0
                },
            ]
        );
        let o = parse_shorthand_output(
            "VAR1->VAR3:multicast_8 & multicast_2 & oranges:oceanai.mit.edu:10007 & h:9@2",
        )
        .unwrap();
        let got: Vec<(&str, &Target, f64)> = o
            .iter()
            .map(|s| (s.dest_name.as_str(), &s.targets[0], s.frequency))
            .collect();
        assert_eq!(
            got,
            vec![
                ("VAR3", &Target::Multicast(8), 0.0),
                ("VAR1", &Target::Multicast(2), 0.0),
                ("oranges", &udp("oceanai.mit.edu", 10007), 0.0),
                ("VAR1", &udp("h", 9), 2.0),
            ]
        );
        // wildcards: the dest part is a prefix
        let o = parse_shorthand_output("V*:GPS->shared_:localhost:8009").unwrap();
        assert_eq!(
            (&o[0].source, o[0].dest_name.as_str()),
            (&wild("V*", "GPS"), "shared_")
        );
        let o = parse_shorthand_output("*:MyApp->oceanai.mit.edu:1007 & multicast_8").unwrap();
        assert_eq!(o.len(), 2);
        assert!(
            o.iter()
                .all(|s| s.dest_name.is_empty() && s.source == wild("*", "MyApp"))
        );
        let o = parse_shorthand_output("*_WARNING:ST?->localhost:8009@10.0").unwrap();
        assert_eq!(o[0].frequency, 10.0);
    }

    #[test]
    fn shorthand_errors() {
        let sh = |t: &str| parse_shorthand_output(t).unwrap_err();
        assert!(
            matches!(sh("VAR1 multicast_8"), RouteError::Shorthand { why, .. } if why.contains("->"))
        );
        assert!(matches!(sh("VAR1->"), RouteError::Shorthand { .. }));
        assert!(
            matches!(sh("VAR1->localhost"), RouteError::Shorthand { why, .. } if why.contains("not enough"))
        );
        assert!(
            matches!(sh("VAR1->a:b:c:9000"), RouteError::Shorthand { why, .. } if why.contains("too many"))
        );
        assert!(
            matches!(sh("VAR1->a:b:multicast_1"), RouteError::Shorthand { why, .. } if why.contains("too many"))
        );
        assert_eq!(
            sh("VAR1->h:9@often"),
            RouteError::BadFrequency("often".into())
        );
        assert_eq!(sh("VAR1->h:nine"), RouteError::BadPort("h:nine".into()));
        assert_eq!(
            sh("VAR1->multicast_999"),
            RouteError::BadChannel("multicast_999".into())
        );
        assert_eq!(sh("->multicast_1"), RouteError::EmptyField("src_name"));
    }

    #[test]
    fn an_output_line_is_long_hand_when_it_has_an_equals_sign() {
        assert_eq!(
            parse_output_line("src_name=X,route=multicast_1")
                .unwrap()
                .len(),
            1
        );
        let o = parse_output_line("ROUTE_X->multicast_1 & h:2").unwrap();
        assert_eq!(o.len(), 2);
        assert_eq!(o[0].source, exact("ROUTE_X"));
    }

    #[test]
    fn shorthand_inputs() {
        assert_eq!(
            parse_shorthand_inputs("localhost:9067 & multicast_9"),
            Ok(vec![InputSpec {
                targets: vec![udp("localhost", 9067), Target::Multicast(9)]
            }])
        );
        assert_eq!(parse_shorthand_inputs("multicast_1,h:2").unwrap().len(), 2);
        assert_eq!(
            parse_shorthand_inputs("localhost"),
            Err(RouteError::BadRoute("localhost".into()))
        );
    }

    #[test]
    fn run_time_commands() {
        assert_eq!(
            parse_command("cmd=output,src_name=P,dest_name=H,route=multicast_9,frequency=10.0"),
            Ok(Command::Output(OutputSpec {
                source: exact("P"),
                dest_name: "H".into(),
                targets: vec![Target::Multicast(9)],
                frequency: 10.0
            }))
        );
        assert_eq!(
            parse_command(
                " cmd = output, src_name = P, dest_name = H, route=multicast_9, frequency=10.0 "
            ),
            parse_command("cmd=output,src_name=P,dest_name=H,route=multicast_9,frequency=10.0")
        );
        assert_eq!(
            parse_command("cmd=INPUT,route=localhost:9067&multicast_9"),
            Ok(Command::Input(InputSpec {
                targets: vec![udp("localhost", 9067), Target::Multicast(9)]
            }))
        );
        assert_eq!(
            parse_command("route=h:1"),
            Err(RouteError::MissingField("cmd"))
        );
        assert_eq!(
            parse_command("cmd=delete,route=h:1"),
            Err(RouteError::BadCommand("delete".into()))
        );
        assert_eq!(
            parse_command("cmd=input,src_name=X,route=h:1"),
            Err(RouteError::UnknownField("src_name".into(), INPUT_FIELDS))
        );
        assert_eq!(
            parse_command("cmd=output,route=h:1"),
            Err(RouteError::MissingField("src_name"))
        );
    }
}
