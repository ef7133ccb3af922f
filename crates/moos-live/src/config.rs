//! pFoxglove's configuration block: every key with its unit and default, errors with file:line.

use std::net::SocketAddr;
use std::path::PathBuf;

use moos_lite::mission::{Block, Entry, Mission, MissionError};
use moos_mcap::logger::{patterns, wanted};

use crate::publish::{AllowList, DEFAULT_ALLOW};

pub const KEYS: &[&str] = &[
    "bind",
    "map_bind",
    "WildCardPattern",
    "WildCardOmitPattern",
    "allow_publish",
    "message_backlog_size",
    "derived_channels",
    "obstacle_file",
    "appcast_request",
];

pub const EXAMPLE: &str = r#"ProcessConfig = pFoxglove
{
  AppTick   = 20                   // Hz of MOOS time: AppCast, the viewers' posts
  bind      = 127.0.0.1:8765       // the Foxglove WebSocket (ws://); 0.0.0.0:8765 serves a laptop on the vehicle's network
  map_bind  = 127.0.0.1:8766       // the map page (http://); off: no page
  WildCardPattern     = *          // variables shown as /KEY channels (globs, comma separated; repeatable)
  WildCardOmitPattern = DB_*       // variables never shown (globs, comma separated; repeatable)
  allow_publish = DEPLOY, MOOS_MANUAL_OVERRIDE, DCF_WAYPOINTS, DCF_ACTIVE   // what a viewer may post
  message_backlog_size = 1024      // messages queued per viewer; a slow viewer loses the oldest
  derived_channels = true          // /nav/pose, /nav/path, /nav/fix, /scene, /log
  obstacle_file = bench_obstacles.txt   // for /scene (default: the mission's first obstacle_file)
  appcast_request = true           // ask every app for AppCasts, so run warnings reach /log
}"#;

pub const INTERFACE: &str = r#"pFoxglove — interface
Subscribes:
  *  (from *)        any     every variable (wildcard registration), minus the omit patterns
Publishes:
  (allow_publish)    any     what a Foxglove client or the map page posts, on the allow-list only
  APPCAST_REQ        string  node=all,app=all,duration=3,key=pFoxglove,thresh=run_warning (every 2 s)
Serves:
  ws://bind          Foxglove WebSocket protocol (foxglove.sdk.v1): /KEY channels in pLogMCAP's
                     JSON records, /nav/pose, /nav/path, /nav/fix, /scene, /log
  http://map_bind/   the map page (self-contained, no internet needed)
"#;

#[derive(Debug, Clone)]
pub struct LiveConfig {
    pub bind: SocketAddr,
    pub map_bind: Option<SocketAddr>,
    pub include: Vec<String>,
    pub omit: Vec<String>,
    pub allow: AllowList,
    pub backlog: usize,
    pub derived: bool,
    pub obstacle_file: Option<PathBuf>,
    /// The mission's seabed (uSimAUV's `bathymetry`, `water_depth` or `seabed_slope`), for
    /// `/scene`.
    pub seabed: Option<auv_sim::Seabed>,
    pub appcast_request: bool,
}

fn addr(e: &Entry) -> Result<SocketAddr, MissionError> {
    e.value.parse::<SocketAddr>().map_err(|_| {
        e.bad_value(
            "an address and port such as 127.0.0.1:8765",
            "use 127.0.0.1 for this machine only, or the vehicle's own address",
        )
    })
}

impl LiveConfig {
    #[allow(clippy::result_large_err)]
    pub fn from_block(block: &Block, mission: &Mission) -> Result<LiveConfig, MissionError> {
        let bind = match block.get("bind") {
            None => SocketAddr::from(([127, 0, 0, 1], 8765)),
            Some(e) => addr(e)?,
        };
        let map_bind = match block.get("map_bind") {
            // the next port; any free one when the WebSocket's is (port 0) or there is no next
            None => Some(SocketAddr::new(
                bind.ip(),
                bind.port()
                    .checked_add(1)
                    .filter(|_| bind.port() != 0)
                    .unwrap_or(0),
            )),
            Some(e) if e.value.eq_ignore_ascii_case("off") => None,
            Some(e) => Some(addr(e)?),
        };
        if let (Some(m), Some(e)) = (map_bind, block.get("map_bind"))
            && m == bind
            && bind.port() != 0
        {
            return Err(e.bad_value(
                "another port than bind's",
                "the page and the WebSocket need a port each",
            ));
        }
        let mut include = patterns(block, "WildCardPattern");
        if include.is_empty() {
            include.push("*".into());
        }
        let allow = match block.get("allow_publish") {
            None => AllowList::new(DEFAULT_ALLOW.iter().copied()),
            Some(_) => {
                let names = patterns(block, "allow_publish");
                if let Some(e) = block.all("allow_publish").find(|e| {
                    e.value
                        .split(',')
                        .any(|n| n.trim().contains(['*', '?', ' ']) && !n.trim().is_empty())
                }) {
                    return Err(e.bad_value(
                        "variable names, comma separated (no globs)",
                        "name each variable a viewer may post",
                    ));
                }
                AllowList::new(
                    names
                        .into_iter()
                        .filter(|n| !n.eq_ignore_ascii_case("none")),
                )
            }
        };
        let backlog = match block.get("message_backlog_size") {
            None => 1024,
            Some(e) => match e.as_i64()? {
                n if (16..=1_000_000).contains(&n) => n as usize,
                _ => {
                    return Err(e.bad_value(
                        "a count between 16 and 1000000",
                        "1024 holds about a second of the bench mission's bus",
                    ));
                }
            },
        };
        let obstacle_file = match block.get_str("obstacle_file") {
            Some(v) => Some(mission.relative_path(v)),
            None => moos_mcap::derive::mission_obstacle_file(mission),
        };
        Ok(LiveConfig {
            bind,
            map_bind,
            include,
            omit: patterns(block, "WildCardOmitPattern"),
            allow,
            backlog,
            derived: block.get_bool("derived_channels")?.unwrap_or(true),
            obstacle_file,
            seabed: moos_mcap::derive::mission_seabed(mission).unwrap_or(None),
            appcast_request: block.get_bool("appcast_request")?.unwrap_or(true),
        })
    }

    /// Whether a variable gets a `/KEY` channel.
    pub fn wants(&self, key: &[u8]) -> bool {
        wanted(&self.include, &self.omit, key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(body: &str) -> Result<LiveConfig, MissionError> {
        let text = format!("ServerPort = 9000\nProcessConfig = pFoxglove\n{{\n{body}\n}}\n");
        let m =
            moos_lite::mission::Mission::parse(&text, std::path::Path::new("/tmp/m.moos")).unwrap();
        let b = m.block("pFoxglove").unwrap().clone();
        LiveConfig::from_block(&b, &m)
    }

    #[test]
    fn defaults_are_loopback_and_pmarineviewers_buttons() {
        let c = cfg("").unwrap();
        assert_eq!(c.bind.to_string(), "127.0.0.1:8765");
        assert_eq!(c.map_bind.unwrap().to_string(), "127.0.0.1:8766");
        assert!(c.allow.allows("DEPLOY") && !c.allow.allows("DESIRED_SPEED"));
        assert_eq!(c.backlog, 1024);
        assert!(c.wants(b"NAV_X"));
        assert_eq!(
            cfg("bind = 127.0.0.1:0").unwrap().map_bind.unwrap().port(),
            0
        );
    }

    #[test]
    fn keys_are_read_and_bad_values_named() {
        let c = cfg("bind = 0.0.0.0:9100\nmap_bind = off\nallow_publish = DEPLOY\nWildCardOmitPattern = DB_*").unwrap();
        assert_eq!(c.bind.port(), 9100);
        assert!(c.map_bind.is_none());
        assert_eq!(c.allow.names(), ["DEPLOY"]);
        assert!(!c.wants(b"DB_TIME") && c.wants(b"NAV_X"));
        for (body, key) in [
            ("bind = localhost", "bind"),
            ("map_bind = 127.0.0.1:8765", "map_bind"),
            ("allow_publish = NAV_*", "allow_publish"),
            ("message_backlog_size = 3", "message_backlog_size"),
        ] {
            let e = cfg(body).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("m.moos:4"), "{body}: {e}");
        }
    }
}
