//! pGuideDCF: the guidance law of "Decentralized Control Functions in trajectory guidance of a
//! non-holonomic AUV" as a MOOS app. It reads navigation, sonar contacts, known obstacles and
//! other vehicles' reports, runs [`dcf::Guidance`] once per AppTick (T = 1/AppTick of MOOS time),
//! and publishes DESIRED_SPEED, DESIRED_YAWRATE and DESIRED_HEADING, each tick after a
//! DCF_TICK marker of what the tick used (so a log replays exactly: [`replay`], run as
//! `pGuideDCF --replay LOG`). Frames are converted in `dcf_moos::nav`, once.

pub mod config;
pub mod guide;
pub mod phases;
pub mod replay;
pub mod replay_cli;

use moos_lite::app::{AppContext, AppInfo, MoosApp};
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::wire::Message;

pub use config::GuideConfig;
pub use guide::{GuideCore, GuideState};

/// The program: the MOOS app, or with `--replay LOG` the guidance regression replay of a log.
pub fn main() -> std::process::ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if replay_cli::wants_replay(&args) {
        replay_cli::main(args)
    } else {
        moos_lite::app::run::<GuideDcf>()
    }
}

/// The block read with its AppTick (T = 1/AppTick).
fn config_of(block: &Block) -> Result<GuideConfig, MissionError> {
    let tick = match block.get_f64("AppTick")? {
        Some(t) if t > 0.0 => t,
        _ => 10.0,
    };
    GuideConfig::from_block(block, tick)
}

pub struct GuideDcf {
    core: GuideCore,
}

impl MoosApp for GuideDcf {
    fn info() -> AppInfo {
        AppInfo {
            name: "pGuideDCF",
            about: "Decentralized Control Functions guidance: NAV_* and contacts in, DESIRED_SPEED/YAWRATE/HEADING out (pGuideDCF --replay LOG replays a log through it; --replay LOG --help says how)",
            version: env!("CARGO_PKG_VERSION"),
            example: config::EXAMPLE,
            interface: config::INTERFACE,
            keys: config::KEYS,
            default_app_tick: 10.0,
        }
    }

    fn check_config(block: &Block, _mission: &Mission) -> Result<(), MissionError> {
        config_of(block).map(|_| ())
    }

    fn on_startup(
        ctx: &mut AppContext,
        block: &Block,
        mission: &Mission,
    ) -> Result<Self, MissionError> {
        let cfg = config_of(block)?;
        let own = cfg
            .vehicle_name
            .clone()
            .unwrap_or_else(|| mission.community().to_string());
        if cfg.waypoints.is_empty() {
            ctx.config_warning("no `waypoints`: waiting for DCF_WAYPOINTS");
        }
        for note in &cfg.waypoints.notes {
            ctx.config_warning(format!("waypoints: {note}"));
        }
        ctx.event(format!(
            "profile {:?}, T = {} s, {} way-points",
            cfg.profile,
            cfg.params.dt,
            cfg.waypoints.len()
        ));
        Ok(GuideDcf {
            core: GuideCore::new(cfg, own, ctx.moos_time()),
        })
    }

    fn on_connect(&mut self, ctx: &mut AppContext) {
        self.core.register(ctx);
    }

    fn on_new_mail(&mut self, ctx: &mut AppContext, mail: &[Message]) {
        for m in mail {
            self.core.handle_mail(ctx, m);
        }
    }

    fn iterate(&mut self, ctx: &mut AppContext) {
        self.core.tick(ctx);
    }

    fn build_report(&self, ctx: &AppContext) -> Vec<String> {
        let c = &self.core;
        let now = ctx.moos_time();
        let (phases, pcfg) = c.phases();
        let mut v = vec![
            format!("state: {}", c.state().as_str()),
            match c.last_phase_change() {
                Some((ch, t)) => format!(
                    "phase: {} for {:.0} s ({} from {})",
                    c.phase().as_str(),
                    now - t,
                    ch.reason,
                    ch.from.as_str()
                ),
                None => format!("phase: {}", c.phase().as_str()),
            },
            format!(
                "way-point {} of {}{}",
                c.active_index(),
                c.waypoints().len(),
                match c.leg() {
                    guide::Leg::Survey => "",
                    guide::Leg::Return => " (returning)",
                    guide::Leg::Hold => " (keeping station)",
                }
            ),
            format!("obstacles known: {}", c.contact_count()),
        ];
        if let Some(e) = c.cross_track() {
            v.push(format!("lane: {e:+.2} m across (+ right)"));
        }
        if pcfg.surface_period > 0.0 || pcfg.max_dr_error > 0.0 {
            let next = phases
                .until_surfacing(pcfg, now)
                .map_or("-".to_string(), |s| format!("{s:.0} s"));
            v.push(format!(
                "fixes: {}; submerged {:.0} s; DR error estimated {:.1} m (bound {}); next surfacing by the period in {next}",
                phases.fixes(),
                phases.submerged_for(),
                phases.dr_error(pcfg),
                if pcfg.max_dr_error > 0.0 {
                    format!("{:.1} m", pcfg.max_dr_error)
                } else {
                    "off".into()
                }
            ));
        }
        let (depth, altitude) = c.nav_depth();
        let (cmd, seabed, clamps) = c.depth_command();
        let m = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2} m"));
        if depth.is_some() || c.depth_goal().is_some() {
            v.push(format!(
                "depth {}, altitude {}, DESIRED_DEPTH {} for {}, seabed {}",
                m(depth),
                m(altitude),
                m(cmd),
                match c.depth_goal() {
                    Some(dcf::DepthGoal::Depth(d)) => format!("a depth of {d} m"),
                    Some(dcf::DepthGoal::Altitude(a)) => format!("an altitude of {a} m"),
                    None => "no depth goal (the front seat's)".into(),
                },
                m(seabed)
            ));
            v.push(format!(
                "depth clamps: max_depth {}, min_altitude {}, surface {}, not finite {}",
                clamps.max_depth, clamps.min_altitude, clamps.surface, clamps.not_finite
            ));
            if c.config().r3.is_some() {
                let r = c.r3_clamps();
                v.push(format!(
                    "R3 vertical channel clamps: ceiling {}, anti-windup {}, surface {}, max_depth {}, min_altitude {}, not finite {}",
                    r.ceiling, r.anti_windup, r.surface, r.max_depth, r.min_altitude, r.not_finite
                ));
            }
        }
        for (name, p, age, r) in c.peer_regions(ctx.moos_time()) {
            let lead = c.peer_lead(&name).unwrap_or_default();
            let swept = if lead.norm() >= 0.05 {
                format!(
                    ", swept {:.1} m toward {:.0} deg",
                    lead.norm(),
                    dcf_moos::nav::paper_to_compass_deg(dcf::frames::bearing(lead))
                )
            } else {
                String::new()
            };
            v.push(format!(
                "vehicle {name}: ({:.1}, {:.1}), report {age:.1} s old: a circle of {r:.1} m{swept}",
                p.x, p.y
            ));
        }
        if let Some(cmd) = c.last_command() {
            v.push(format!(
                "command: speed {:.2} m/s, yaw rate {:.1} deg/s, heading {:.1} deg{}",
                cmd.speed,
                dcf_moos::nav::paper_rate_to_compass_deg_s(cmd.yaw_rate),
                dcf_moos::nav::paper_to_compass_deg(cmd.heading),
                if cmd.escaping { " (escaping)" } else { "" }
            ));
        }
        v
    }

    fn on_shutdown(&mut self, ctx: &mut AppContext) {
        // Leave the vehicle commanded to stop, not at its last speed.
        ctx.notify("DESIRED_SPEED", 0.0);
        ctx.notify("DESIRED_YAWRATE", 0.0);
    }
}
