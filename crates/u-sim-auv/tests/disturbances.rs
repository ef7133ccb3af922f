//! Real water in uSimAUV: a current moves the vehicle over the ground, the published
//! navigation carries its noise while the trajectory file keeps the truth, and the sonar
//! misses, mis-ranges and imagines contacts; all of it repeats with its seed.

use std::path::Path;

use moos_lite::app::{AppContext, MoosApp, Outgoing};
use moos_lite::mission::Mission;
use moos_lite::wire::Value;
use u_sim_auv::USimAuv;

/// rock_a is 4 m east of (6, 0): the sonar (10 m) sees it from the start.
const OBSTACLES: &str = "circle = x=10,y=0,radius=1,label=rock_a\n";

fn dir(name: &str) -> scratch::Scratch {
    let d = scratch::Scratch::new(&format!("usimauv-water-{name}"));
    std::fs::write(d.join("obstacles.txt"), OBSTACLES).unwrap();
    d
}

fn start(dir: &Path, body: &str) -> (USimAuv, AppContext) {
    let text = format!(
        "ProcessConfig = uSimAUV\n{{\n AppTick = 20\n obstacle_file = obstacles.txt\n \
         trajectory_file = trajectory.csv\n start_pos = x=6, y=0, heading=90, speed=0\n {body}\n}}\n"
    );
    let m = Mission::parse(&text, dir.join("w.moos")).unwrap();
    let mut ctx = AppContext::new("uSimAUV", "uSimAUV", 1000.0);
    let mut sim = USimAuv::on_startup(&mut ctx, m.block("uSimAUV").unwrap(), &m).unwrap();
    sim.on_connect(&mut ctx);
    (sim, ctx)
}

/// `ticks` iterates at 20 Hz from MOOS time 1000 (no commands: the vehicle lies still in the
/// water); every notify, in order.
fn run(sim: &mut USimAuv, ctx: &mut AppContext, ticks: usize) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    for k in 0..ticks {
        ctx.set_now(1000.0 + k as f64 * 0.05);
        sim.on_new_mail(ctx, &[]);
        sim.iterate(ctx);
        out.extend(ctx.take_outbox().into_iter().filter_map(|o| match o {
            Outgoing::Notify { key, value, .. } => Some((key, value)),
            _ => None,
        }));
    }
    sim.on_shutdown(ctx);
    out
}

fn doubles(out: &[(String, Value)], key: &str) -> Vec<f64> {
    out.iter()
        .filter(|(k, _)| k == key)
        .map(|(_, v)| match v {
            Value::Double(d) => *d,
            other => panic!("{key} is {other:?}"),
        })
        .collect()
}

fn strings(out: &[(String, Value)], key: &str) -> Vec<String> {
    out.iter()
        .filter(|(k, _)| k == key)
        .map(|(_, v)| match v {
            Value::String(s) => String::from_utf8_lossy(s).into_owned(),
            other => panic!("{key} is {other:?}"),
        })
        .collect()
}

/// The trajectory file's x, y and compass heading, one row per NAV_X published.
fn truth(dir: &Path) -> Vec<(f64, f64, f64)> {
    std::fs::read_to_string(dir.join("trajectory.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            // (the altitude column is empty where the seabed is not known)
            let f: Vec<f64> = l
                .split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect();
            (f[1], f[2], f[3])
        })
        .collect()
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n).sqrt(),
    )
}

#[test]
fn a_current_carries_a_still_vehicle_over_the_ground() {
    let d = dir("current");
    let (mut sim, mut ctx) = start(&d, "current_east = -0.1\n current_north = 0.3");
    let out = run(&mut sim, &mut ctx, 201);
    let (x, y) = (doubles(&out, "NAV_X"), doubles(&out, "NAV_Y"));
    assert!(doubles(&out, "NAV_SPEED").iter().all(|&v| v == 0.0));
    // no navigation noise asked for: the navigation is the truth
    let t = truth(&d);
    assert_eq!(t.len(), x.len());
    for (k, &(tx, ty, _)) in t.iter().enumerate() {
        assert_eq!((tx, ty), (x[k], y[k]), "row {k}");
    }
    // at 0.3 m/s north and 0.1 m/s west, the speed through the water zero, from (6, 0): at
    // every simulated time t (the trajectory's first column) the vehicle is where the
    // current has carried it
    let times: Vec<f64> = std::fs::read_to_string(d.join("trajectory.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for (k, &tk) in times.iter().enumerate() {
        let dt = tk - 1000.0;
        assert!(
            (y[k] - 0.3 * dt).abs() < 1e-9,
            "row {k}: y {} at {dt} s",
            y[k]
        );
        assert!(
            (x[k] - (6.0 - 0.1 * dt)).abs() < 1e-9,
            "row {k}: x {} at {dt} s",
            x[k]
        );
    }
    assert!(*times.last().unwrap() - 1000.0 > 9.8, "{times:?}");
}

#[test]
fn navigation_noise_is_on_the_published_navigation_not_on_the_truth() {
    let d = dir("nav");
    let body = "position_sigma = 0.3\n heading_sigma_deg = 1.0\n disturbance_seed = 9";
    let (mut sim, mut ctx) = start(&d, body);
    let out = run(&mut sim, &mut ctx, 2000);
    let (x, y, h) = (
        doubles(&out, "NAV_X"),
        doubles(&out, "NAV_Y"),
        doubles(&out, "NAV_HEADING"),
    );
    let t = truth(&d);
    assert_eq!(t.len(), x.len());
    // the vehicle does not move: the truth stays at the start
    assert!(
        t.iter()
            .all(|&(tx, ty, th)| (tx, ty, th) == (6.0, 0.0, 90.0))
    );
    let ex: Vec<f64> = x.iter().map(|v| v - 6.0).collect();
    let ey: Vec<f64> = y.iter().map(|v| v - 0.0).collect();
    let eh: Vec<f64> = h.iter().map(|v| v - 90.0).collect();
    for (name, e, sigma) in [("x", &ex, 0.3), ("y", &ey, 0.3), ("heading", &eh, 1.0)] {
        let (m, sd) = mean_sd(e);
        assert!(m.abs() < 0.05 * sigma * 4.0, "{name}: mean {m}");
        assert!((sd - sigma).abs() < 0.08 * sigma, "{name}: sd {sd}");
    }
    // the same seed, the same draws; another seed, others
    let (d_again, d_other) = (dir("nav-again"), dir("nav-other"));
    let (mut again, mut actx) = start(&d_again, body);
    assert_eq!(doubles(&run(&mut again, &mut actx, 50), "NAV_X"), x[..50]);
    let (mut other, mut octx) = start(&d_other, "position_sigma = 0.3\n disturbance_seed = 10");
    assert_ne!(doubles(&run(&mut other, &mut octx, 50), "NAV_X"), x[..50]);
}

#[test]
fn the_noisy_sonar_misses_misranges_and_imagines() {
    let d = dir("sonar");
    // 500 ticks at 20 Hz, a sweep every 0.2 s (at the first tick that reaches it): about 100
    // sweeps, each sensing the rock where it is
    let (mut clean, mut cctx) = start(&d, "");
    let clean_contacts = strings(&run(&mut clean, &mut cctx, 500), "SONAR_CONTACT");
    let sweeps = clean_contacts.len();
    assert!((80..=125).contains(&sweeps), "{sweeps}");
    assert!(
        clean_contacts
            .iter()
            .all(|c| c.contains("x=10,") && c.contains("label=rock_a"))
    );

    let body = "sonar_range_sigma = 0.3\n sonar_miss_prob = 0.3\n sonar_false_rate = 2.5\n \
                sonar_false_radius = 0.4\n disturbance_seed = 3";
    let (mut sim, mut ctx) = start(&d, body);
    let contacts = strings(&run(&mut sim, &mut ctx, 500), "SONAR_CONTACT");
    let field = |c: &str, k: &str| -> f64 {
        c.split(',')
            .find_map(|kv| kv.strip_prefix(&format!("{k}=")))
            .unwrap_or_else(|| panic!("{k} in {c}"))
            .parse()
            .unwrap()
    };
    let rock: Vec<&String> = contacts
        .iter()
        .filter(|c| c.contains("label=rock_a"))
        .collect();
    let ghosts: Vec<&String> = contacts
        .iter()
        .filter(|c| c.contains("label=false_contact_"))
        .collect();
    assert_eq!(rock.len() + ghosts.len(), contacts.len(), "{contacts:?}");
    // missed: about 70 sweeps in 100 see the rock
    let seen = rock.len() as f64 / sweeps as f64;
    assert!(
        (0.55..=0.85).contains(&seen),
        "{} sightings in {sweeps}",
        rock.len()
    );
    // misranged: along the line of sight (east), by about 0.3 m; its size kept
    let xs: Vec<f64> = rock.iter().map(|c| field(c, "x")).collect();
    let (m, sd) = mean_sd(&xs);
    assert!(
        (m - 10.0).abs() < 0.15 && (sd - 0.3).abs() < 0.1,
        "x {m} ± {sd}"
    );
    assert!(
        rock.iter()
            .all(|c| field(c, "y") == 0.0 && field(c, "radius") == 1.0)
    );
    // imagined: 2.5 a second, about 50 in 100 sweeps of 0.2 s, each within the 10 m range, of the asked radius
    let rate = ghosts.len() as f64 / sweeps as f64;
    assert!(
        (0.3..=0.7).contains(&rate),
        "{} false contacts in {sweeps}",
        ghosts.len()
    );
    for g in &ghosts {
        let (gx, gy) = (field(g, "x"), field(g, "y"));
        let d = ((gx - 6.0).powi(2) + gy * gy).sqrt() - 0.4;
        assert!((0.5 - 1e-9..=10.0 + 1e-9).contains(&d), "{g}: {d} m off");
        assert_eq!(field(g, "radius"), 0.4);
    }
}
