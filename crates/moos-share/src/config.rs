//! The share app's `ProcessConfig` block (and the `-o=`/`-i=` command line) -> a [`Router`]
//! and the app's own settings. Every error names file, line and key.
//!
//! As the reference, the command line's outputs and inputs come first, then the block's in
//! file order; `multicast_base_port` and `multicast_address` apply to all of them.

// `MissionError` is the config error of every app in the workspace: big, and rare.
#![allow(clippy::result_large_err)]

use moos_lite::mission::{Block, Entry, Location, MissionError};
use moos_lite::server::AllowList;

use crate::MAX_DATAGRAM_IN;
use crate::route::{
    self, DEFAULT_MULTICAST_ADDRESS, DEFAULT_MULTICAST_BASE_PORT, Multicast, RouteError,
};
use crate::router::Router;

pub const KEYS: &[&str] = &[
    "output",
    "input",
    "multicast_base_port",
    "multicast_address",
    "verbose",
    "bind_loopback",
    "allow",
    "max_datagram",
    "queue_length",
    "simulated_loss",
    "loss_seed",
];

/// Datagrams waiting per output address before new ones are dropped (and counted). The queue
/// is emptied at every iterate (up to 200 a second): 4096 carries 64 000 shares a second to one
/// address with none dropped on this machine (`cargo bench -p moos-share`).
pub const DEFAULT_QUEUE_LENGTH: usize = 4096;
/// Bytes waiting per output address at most, whatever `queue_length` says: the bound on the
/// memory a flood of large messages can take (4 MiB, 87 datagrams of the largest size).
pub const QUEUE_BYTES: usize = 4 << 20;

/// What the command line said about shares (`-o=`, `-i=`, `--multicast_base_port=`,
/// `--multicast_address=`, `--verbose`); each option with the text given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CommandLine {
    pub outputs: Vec<String>,
    pub inputs: Vec<String>,
    pub multicast_base_port: Option<String>,
    pub multicast_address: Option<String>,
    pub verbose: bool,
}

impl CommandLine {
    /// Takes the share options out of `args` (the first being the program name), leaving the
    /// rest for the app runtime. `-i` alone (no `=`) stays: it is the runtime's interface flag.
    pub fn extract(args: Vec<String>) -> (CommandLine, Vec<String>) {
        let mut cl = CommandLine::default();
        let mut rest = Vec::with_capacity(args.len());
        for a in args {
            if let Some(v) = a
                .strip_prefix("-o=")
                .or_else(|| a.strip_prefix("--output="))
            {
                cl.outputs.push(v.to_string());
            } else if let Some(v) = a.strip_prefix("-i=").or_else(|| a.strip_prefix("--input=")) {
                cl.inputs.push(v.to_string());
            } else if let Some(v) = a.strip_prefix("--multicast_base_port=") {
                cl.multicast_base_port = Some(v.to_string());
            } else if let Some(v) = a.strip_prefix("--multicast_address=") {
                cl.multicast_address = Some(v.to_string());
            } else if a == "--verbose" {
                cl.verbose = true;
            } else {
                rest.push(a);
            }
        }
        (cl, rest)
    }
}

/// The app's settings and its routing table.
#[derive(Debug, Clone)]
pub struct ShareConfig {
    pub router: Router,
    /// Print each forward and each send.
    pub verbose: bool,
    /// Bind inputs to 127.0.0.1 (or the group for multicast) instead of every address.
    pub bind_loopback: bool,
    /// Senders whose datagrams are read; empty: everyone (the reference).
    pub allow: AllowList,
    /// Largest datagram read, bytes.
    pub max_datagram: usize,
    /// Datagrams queued per output address.
    pub queue_length: usize,
    /// A bench option: the fraction of outgoing datagrams dropped on purpose (0: none), to
    /// see a fleet through a lossy link. Counted as `lost` per address.
    pub simulated_loss: f64,
    /// The seed of those drops, so that a lossy run can be repeated.
    pub loss_seed: u64,
}

/// An entry for a command-line option, so its errors read like the block's.
fn cli_entry(key: &str, value: &str) -> Entry {
    Entry {
        key: key.to_string(),
        value: value.to_string(),
        at: Location {
            file: "command line".into(),
            line: 0,
        },
    }
}

const OUTPUT_FORM: &str = "src_name = X, dest_name = Y, route = localhost:9010 & multicast_8, frequency = 0 \
     (or shorthand X->Y:host:port@F & multicast_8)";
const INPUT_FORM: &str = "route = localhost:9067 & multicast_9";

fn route_error(e: &Entry, what: &str, form: &str, err: RouteError) -> MissionError {
    e.bad_value(what, &format!("{err}; write {form}"))
}

fn base_port(e: &Entry) -> Result<u16, MissionError> {
    match e.value.trim().parse::<u16>() {
        Ok(p) if p > 0 => Ok(p),
        _ => Err(e.bad_value(
            "a port from 1 to 65535",
            &format!("channel N is this port + N; the default is {DEFAULT_MULTICAST_BASE_PORT}"),
        )),
    }
}

fn group_address(e: &Entry) -> Result<String, MissionError> {
    match e.value.trim().parse::<std::net::Ipv4Addr>() {
        Ok(a) if a.is_multicast() => Ok(a.to_string()),
        _ => Err(e.bad_value(
            "an IPv4 multicast address (224.0.0.0 to 239.255.255.255)",
            &format!("the default is {DEFAULT_MULTICAST_ADDRESS}"),
        )),
    }
}

fn positive(e: &Entry, what: &str, max: usize) -> Result<usize, MissionError> {
    match e.value.trim().parse::<usize>() {
        Ok(n) if n > 0 && n <= max => Ok(n),
        _ => Err(e.bad_value(what, &format!("write a whole number from 1 to {max}"))),
    }
}

impl ShareConfig {
    /// Reads the block and the command line's shares.
    pub fn from_block(block: &Block, cli: &CommandLine) -> Result<ShareConfig, MissionError> {
        let mut multicast = Multicast::default();
        match &cli.multicast_base_port {
            Some(v) => multicast.base_port = base_port(&cli_entry("--multicast_base_port", v))?,
            None => {
                if let Some(e) = block.get("multicast_base_port") {
                    multicast.base_port = base_port(e)?;
                }
            }
        }
        match &cli.multicast_address {
            Some(v) => multicast.address = group_address(&cli_entry("--multicast_address", v))?,
            None => {
                if let Some(e) = block.get("multicast_address") {
                    multicast.address = group_address(e)?;
                }
            }
        }
        let mut router = Router::new(multicast);
        let output = |router: &mut Router, e: &Entry, shorthand_only: bool| {
            let specs = if shorthand_only {
                route::parse_shorthand_outputs(&e.value)
            } else {
                route::parse_output_line(&e.value)
            }
            .map_err(|err| route_error(e, "an output directive", OUTPUT_FORM, err))?;
            for s in &specs {
                router
                    .add_output(s)
                    .map_err(|err| route_error(e, "an output directive", OUTPUT_FORM, err))?;
            }
            Ok::<(), MissionError>(())
        };
        let input = |router: &mut Router, e: &Entry, shorthand: bool| {
            let specs = if shorthand {
                route::parse_shorthand_inputs(&e.value)
            } else {
                route::parse_input(&e.value).map(|s| vec![s])
            }
            .map_err(|err| route_error(e, "an input directive", INPUT_FORM, err))?;
            for s in &specs {
                router
                    .add_input(s)
                    .map_err(|err| route_error(e, "an input directive", INPUT_FORM, err))?;
            }
            Ok::<(), MissionError>(())
        };
        for o in &cli.outputs {
            output(&mut router, &cli_entry("-o", o), true)?;
        }
        for i in &cli.inputs {
            input(&mut router, &cli_entry("-i", i), true)?;
        }
        for e in block.all("output") {
            output(&mut router, e, false)?;
        }
        for e in block.all("input") {
            input(&mut router, e, false)?;
        }
        let verbose = cli.verbose || block.get_bool("verbose")?.unwrap_or(false);
        let bind_loopback = block.get_bool("bind_loopback")?.unwrap_or(false);
        let allow = match block.get("allow") {
            Some(e) => AllowList::parse(&e.value).map_err(|err| {
                e.bad_value(
                    "a list of sender addresses",
                    &format!("{err}; write ADDR[/BITS],... such as 127.0.0.1, 10.0.0.0/8"),
                )
            })?,
            None => AllowList::default(),
        };
        let max_datagram = match block.get("max_datagram") {
            Some(e) => positive(e, "a datagram size in bytes", 1 << 20)?,
            None => MAX_DATAGRAM_IN,
        };
        let queue_length = match block.get("queue_length") {
            Some(e) => positive(e, "a queue length", 1 << 20)?,
            None => DEFAULT_QUEUE_LENGTH,
        };
        let simulated_loss = block.number(
            "simulated_loss",
            0.0,
            |v| (0.0..1.0).contains(&v),
            "a fraction from 0 to below 1",
            "write simulated_loss = 0.2 to drop one outgoing datagram in five",
        )?;
        let loss_seed = block.number(
            "loss_seed",
            1.0,
            |v| v >= 0.0 && v.fract() == 0.0 && v < 9.0e15,
            "a whole number >= 0",
            "write loss_seed = 7",
        )? as u64;
        Ok(ShareConfig {
            router,
            verbose,
            bind_loopback,
            allow,
            max_datagram,
            queue_length,
            simulated_loss,
            loss_seed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use moos_lite::mission::Mission;

    fn block(body: &str) -> Block {
        let text = format!("ProcessConfig = pShare\n{{\n{body}\n}}\n");
        Mission::parse(&text, "t.moos")
            .unwrap()
            .block("pShare")
            .unwrap()
            .clone()
    }

    fn config(body: &str) -> Result<ShareConfig, MissionError> {
        ShareConfig::from_block(&block(body), &CommandLine::default())
    }

    #[test]
    fn the_reference_example_block() {
        let c = config(
            "  output = src_name = X,dest_name=A,route=multicast_8\n\
             output = src_name = Y,dest_name = B, route = localhost:9010\n\
             output = src_name = Z, route = oceanai.mit.edu:9020\n\
             output = src_name = P,dest_name = H,route=multicast_9 & robots.ox.ac.uk:10200 & 178.4.5.6:9001\n\
             input = route = multicast_9\n\
             input = route = localhost:9067\n\
             input = route = localhost:9069 & multicast_10 & multicast_65\n\
             multicast_base_port = 9061\n\
             multicast_address = 224.1.1.12",
        )
        .unwrap();
        assert_eq!(
            c.router.output_summary(),
            "P->H:224.1.1.12:9070:multicast_9 & H:robots.ox.ac.uk:10200 & H:178.4.5.6:9001, \
             X->A:224.1.1.12:9069:multicast_8, Y->B:localhost:9010, Z->Z:oceanai.mit.edu:9020"
        );
        assert_eq!(
            c.router.input_summary(),
            "224.1.1.12:9070:multicast_9,224.1.1.12:9071:multicast_10,224.1.1.12:9126:multicast_65,\
             localhost:9067,localhost:9069"
        );
        assert!(!c.verbose && !c.bind_loopback && c.allow.is_empty());
        assert_eq!(
            (c.max_datagram, c.queue_length),
            (MAX_DATAGRAM_IN, DEFAULT_QUEUE_LENGTH)
        );
    }

    #[test]
    fn shorthand_lines_and_the_command_line() {
        let cli = CommandLine {
            outputs: vec!["VAR1->Var2:18.38.2.158:10007@4.0, VAR3->multicast_8".into()],
            inputs: vec!["localhost:9067 & multicast_9".into()],
            ..Default::default()
        };
        let c = ShareConfig::from_block(&block("output = NAV_*:uSim*->V_:localhost:9300"), &cli)
            .unwrap();
        assert_eq!(
            c.router.output_summary(),
            "VAR1->Var2:18.38.2.158:10007, VAR3->VAR3:224.1.1.11:24468:multicast_8"
        );
        assert_eq!(
            c.router.input_summary(),
            "224.1.1.11:24469:multicast_9,localhost:9067"
        );
        assert_eq!(c.router.registrations().len(), 3);
    }

    #[test]
    fn options() {
        let c = config(
            "bind_loopback = true\nallow = 127.0.0.1, 10.0.0.0/8\nverbose = true\nmax_datagram = 2048\nqueue_length = 8",
        )
        .unwrap();
        assert!(c.bind_loopback && c.verbose);
        assert!(c.allow.allows("10.1.2.3".parse().unwrap()));
        assert!(!c.allow.allows("192.168.0.1".parse().unwrap()));
        assert_eq!((c.max_datagram, c.queue_length), (2048, 8));
        let cli = CommandLine {
            multicast_base_port: Some("30000".into()),
            multicast_address: Some("239.1.1.1".into()),
            ..Default::default()
        };
        let c = ShareConfig::from_block(
            &block("multicast_base_port = 9000\noutput = X->multicast_1"),
            &cli,
        )
        .unwrap();
        assert_eq!(
            c.router.output_summary(),
            "X->X:239.1.1.1:30001:multicast_1"
        );
    }

    fn error_of(body: &str) -> String {
        config(body).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_line_key_and_piece() {
        let e = error_of("AppTick = 4\noutput = src_name = X, route = localhost:90x");
        assert!(e.starts_with("t.moos:4: key `output`"), "{e}");
        assert!(e.contains("localhost:90x"), "{e}");
        let e = error_of("input = route = multicast_300");
        assert!(
            e.starts_with("t.moos:3: key `input`") && e.contains("multicast_300"),
            "{e}"
        );
        let e = error_of("input = route = multicast_1\ninput = route = multicast_1");
        assert!(
            e.starts_with("t.moos:4:") && e.contains("already listening"),
            "{e}"
        );
        let e = error_of("output = X->Y");
        assert!(e.contains("not enough parts"), "{e}");
        let e = error_of("multicast_base_port = 70000");
        assert!(
            e.contains("multicast_base_port") && e.contains("port from 1"),
            "{e}"
        );
        let e = error_of("multicast_address = 10.0.0.1");
        assert!(e.contains("multicast address"), "{e}");
        let e = error_of("multicast_base_port = 65500\noutput = X->multicast_200");
        assert!(e.contains("past port 65535"), "{e}");
        let e = error_of("allow = 10.0.0.0/99");
        assert!(e.contains("`allow`"), "{e}");
        let e = error_of("queue_length = 0");
        assert!(e.contains("queue_length"), "{e}");
        let cli = CommandLine {
            outputs: vec!["VAR1->h:nine".into()],
            ..Default::default()
        };
        let e = ShareConfig::from_block(&block(""), &cli)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("command line:0: key `-o`") && e.contains("h:nine"),
            "{e}"
        );
    }

    #[test]
    fn command_line_extraction_leaves_the_runtime_its_flags() {
        let args: Vec<String> = [
            "pShareLite",
            "m.moos",
            "-o=X->multicast_1",
            "-i=localhost:9067",
            "-i",
            "--multicast_base_port=9000",
            "--verbose",
            "--moos_port=9001",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let (cl, rest) = CommandLine::extract(args);
        assert_eq!(cl.outputs, ["X->multicast_1"]);
        assert_eq!(cl.inputs, ["localhost:9067"]);
        assert_eq!(cl.multicast_base_port.as_deref(), Some("9000"));
        assert!(cl.verbose);
        assert_eq!(rest, ["pShareLite", "m.moos", "-i", "--moos_port=9001"]);
    }
}
