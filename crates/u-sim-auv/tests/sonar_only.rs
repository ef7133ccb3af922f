//! `mode = sonar_only`: no dynamics, no NAV_* and no trajectory; the same SONAR_CONTACT as the
//! dynamics mode, from the NAV_X/NAV_Y/NAV_HEADING on the bus, and none once they are stale.
//! First without the bus (the logic with its outbox), then on a live bus.

use std::path::Path;
use std::time::Duration;

use moos_lite::app::{AppArgs, AppContext, MoosApp, Outgoing, run_with_args};
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::mission::Mission;
use moos_lite::server::{Server, ServerConfig};
use moos_lite::wire::{Message, Value};
use u_sim_auv::USimAuv;

/// rock_a is 4 m east of (6, 0), rock_b 12 m further: the sonar (10 m) sees rock_a only.
const OBSTACLES: &str =
    "circle = x=10,y=0,radius=1,label=rock_a\ncircle = x=22,y=0,radius=1,label=rock_b\n";

fn dir(name: &str) -> scratch::Scratch {
    let d = scratch::Scratch::new(&format!("usimauv-{name}"));
    std::fs::write(d.join("obstacles.txt"), OBSTACLES).unwrap();
    d
}

fn mission_text(globals: &str, body: &str) -> String {
    format!(
        "{globals}ProcessConfig = uSimAUV\n{{\n AppTick = 20\n obstacle_file = obstacles.txt\n {body}\n}}\n"
    )
}

fn start(dir: &Path, body: &str, t: f64) -> (USimAuv, AppContext) {
    let m = Mission::parse(&mission_text("", body), dir.join("s.moos")).unwrap();
    let mut ctx = AppContext::new("uSimAUV", "uSimAUV", t);
    let mut sim = USimAuv::on_startup(&mut ctx, m.block("uSimAUV").unwrap(), &m).unwrap();
    sim.on_connect(&mut ctx);
    (sim, ctx)
}

fn nav(x: f64, y: f64, heading: f64) -> Vec<Message> {
    vec![
        Message::notify("NAV_X", Value::Double(x), 0.0),
        Message::notify("NAV_Y", Value::Double(y), 0.0),
        Message::notify("NAV_HEADING", Value::Double(heading), 0.0),
    ]
}

/// One tick at `t`: the mail, an iterate, and what it posted (notifies only).
fn tick(sim: &mut USimAuv, ctx: &mut AppContext, t: f64, mail: &[Message]) -> Vec<(String, Value)> {
    ctx.set_now(t);
    sim.on_new_mail(ctx, mail);
    sim.iterate(ctx);
    ctx.take_outbox()
        .into_iter()
        .filter_map(|o| match o {
            Outgoing::Notify { key, value, .. } => Some((key, value)),
            _ => None,
        })
        .collect()
}

fn contacts(out: &[(String, Value)]) -> Vec<String> {
    out.iter()
        .filter(|(k, _)| k == "SONAR_CONTACT")
        .map(|(_, v)| match v {
            Value::String(s) => String::from_utf8_lossy(s).into_owned(),
            other => panic!("SONAR_CONTACT is {other:?}"),
        })
        .collect()
}

#[test]
fn subscribes_to_the_navigation_instead_of_the_commands() {
    let d = dir("subs");
    let (_, mut ctx) = start(&d, "mode = sonar_only", 1000.0);
    let vars: Vec<String> = ctx
        .take_outbox()
        .into_iter()
        .filter_map(|o| match o {
            Outgoing::Register { var, .. } => Some(var),
            _ => None,
        })
        .collect();
    assert_eq!(vars, ["NAV_X", "NAV_Y", "NAV_HEADING", "NAV_DEPTH"]);
}

#[test]
fn the_same_contacts_as_the_dynamics_mode_and_no_navigation() {
    let d = dir("same");
    let traj = d.join("sonar_only_trajectory.csv");
    let _ = std::fs::remove_file(&traj);
    let t0 = 1000.0;
    let (mut only, mut only_ctx) = start(
        &d,
        &format!("mode = sonar_only\n trajectory_file = {}", traj.display()),
        t0,
    );
    // The dynamics mode, at rest at the same place, is today's sonar.
    let (mut dynamics, mut dyn_ctx) = start(&d, "start_pos = x=6, y=0, heading=90, speed=0", t0);
    // trajectory_file names the front seat's file, for mission-report: no warning
    assert!(
        only_ctx.config_warnings().is_empty(),
        "{:?}",
        only_ctx.config_warnings()
    );
    let (mut sweeps, mut t) = (0, t0);
    for _ in 0..40 {
        let out = tick(&mut only, &mut only_ctx, t, &nav(6.0, 0.0, 90.0));
        let reference = tick(&mut dynamics, &mut dyn_ctx, t, &[]);
        assert_eq!(contacts(&out), contacts(&reference), "at t = {t}");
        for (key, _) in &out {
            assert!(!key.starts_with("NAV_"), "sonar_only published {key}");
            assert_ne!(key, "OBSTACLE_HIT");
        }
        let c = contacts(&out);
        if !c.is_empty() {
            sweeps += 1;
            assert_eq!(c.len(), 1, "{c:?}");
            assert!(c[0].contains("label=rock_a"), "{c:?}");
        }
        t += 0.05;
    }
    // A sweep every sonar_period (0.2 s), at the first tick of 20 Hz that reaches it: 8 to 10
    // sweeps in 2 s, as in the dynamics mode (asserted above, tick by tick).
    assert!((8..=10).contains(&sweeps), "{sweeps} sweeps");
    assert!(!traj.exists(), "sonar_only wrote a trajectory file");
    // And it follows the navigation: 30 m away, it sees nothing.
    for _ in 0..10 {
        let out = tick(&mut only, &mut only_ctx, t, &nav(6.0, 30.0, 0.0));
        assert!(contacts(&out).is_empty(), "{out:?}");
        t += 0.05;
    }
}

#[test]
fn stale_navigation_silences_the_sonar_with_one_warning() {
    let d = dir("stale");
    let t0 = 1000.0;
    let (mut sim, mut ctx) = start(&d, "mode = sonar_only", t0);
    let mut t = t0;
    let warnings = |ctx: &AppContext| {
        ctx.run_warnings()
            .iter()
            .filter(|(_, w)| w.contains("navigation stale"))
            .map(|(n, _)| *n)
            .sum::<u64>()
    };
    // No navigation yet: nothing to sense from, and no warning for the first 2 s.
    for _ in 0..30 {
        assert!(contacts(&tick(&mut sim, &mut ctx, t, &[])).is_empty());
        t += 0.05;
    }
    assert_eq!(warnings(&ctx), 0);
    // 1 s of navigation: contacts.
    let mut seen = 0;
    for _ in 0..20 {
        seen += contacts(&tick(&mut sim, &mut ctx, t, &nav(6.0, 0.0, 90.0))).len();
        t += 0.05;
    }
    assert!(seen >= 4, "{seen}");
    // NAV_HEADING stops (NAV_X/NAV_Y go on): stale 2 s after its last value, then silent.
    let last_heading = t - 0.05;
    let xy = &nav(6.0, 0.0, 90.0)[..2];
    for _ in 0..100 {
        let c = contacts(&tick(&mut sim, &mut ctx, t, xy));
        if t - last_heading > 2.0 + 1e-9 {
            assert!(
                c.is_empty(),
                "contact at {:.2} s without heading",
                t - last_heading
            );
        }
        t += 0.05;
    }
    assert_eq!(warnings(&ctx), 1, "{:?}", ctx.run_warnings());
    // Fresh again: contacts again, the warning taken back.
    let mut seen = 0;
    for _ in 0..20 {
        seen += contacts(&tick(&mut sim, &mut ctx, t, &nav(6.0, 0.0, 90.0))).len();
        t += 0.05;
    }
    assert!(seen >= 4, "{seen}");
    assert_eq!(warnings(&ctx), 0, "{:?}", ctx.run_warnings());
}

#[test]
fn bad_navigation_is_rejected_not_sensed_from() {
    let d = dir("bad");
    let (mut sim, mut ctx) = start(&d, "mode = sonar_only", 1000.0);
    let mut t = 1000.0;
    // Good navigation far away, then NaN and absurd values aimed at the rock.
    tick(&mut sim, &mut ctx, t, &nav(6.0, 30.0, 0.0));
    for bad in [f64::NAN, f64::INFINITY, 1e12] {
        t += 0.25;
        let mut mail = nav(6.0, 30.0, 0.0);
        mail.push(Message::notify("NAV_Y", Value::Double(bad), 0.0));
        mail.push(Message::notify("NAV_X", Value::from("6"), 0.0));
        assert!(contacts(&tick(&mut sim, &mut ctx, t, &mail)).is_empty());
    }
    assert!(
        ctx.run_warnings()
            .iter()
            .any(|(_, w)| w.contains("NAV_Y rejected"))
    );
}

/// The real app on a live bus: it answers our NAV_* with SONAR_CONTACT, posts no NAV_* of its
/// own, and falls silent when they stop.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn on_a_live_bus() {
    let server = Server::bind(ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        ..Default::default()
    })
    .await
    .unwrap()
    .spawn();
    let port = server.local_addr().port();
    let d = dir(&format!("bus-{port}"));
    let mission = d.join("m.moos");
    std::fs::write(
        &mission,
        mission_text(&format!("ServerPort = {port}\n"), "mode = sonar_only"),
    )
    .unwrap();
    // The app on its own thread with its own runtime, as in its own process; left running
    // when the test ends.
    std::thread::spawn(move || {
        run_with_args::<USimAuv>(AppArgs {
            mission: Some(mission),
            ..Default::default()
        })
    });
    let (client, mut mail) =
        Client::connect(ClientConfig::new("iIver2_test").server("127.0.0.1", port))
            .await
            .unwrap();
    for var in ["SONAR_CONTACT", "NAV_X", "NAV_SPEED"] {
        client.register(var, 0.0).await.unwrap();
    }
    let publish = |x: f64| {
        let client = &client;
        async move {
            client.notify("NAV_X", x).await.unwrap();
            client.notify("NAV_Y", 0.0).await.unwrap();
            client.notify("NAV_HEADING", 90.0).await.unwrap();
        }
    };
    // 3 s of navigation at 10 Hz beside rock_a.
    let mut contacts = Vec::new();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(3);
    let mut next_nav = tokio::time::Instant::now();
    while tokio::time::Instant::now() < deadline {
        if tokio::time::Instant::now() >= next_nav {
            publish(6.0).await;
            next_nav += Duration::from_millis(100);
        }
        match tokio::time::timeout_at(next_nav, mail.recv()).await {
            Ok(Some(Event::Mail(m))) => match m.key.as_ref() {
                b"SONAR_CONTACT" => contacts.push(m.sval_str().into_owned()),
                b"NAV_X" => assert_eq!(m.src.as_ref(), b"iIver2_test", "NAV_X from another client"),
                b"NAV_SPEED" => panic!("sonar_only published NAV_SPEED"),
                _ => {}
            },
            Ok(Some(_)) | Err(_) => {}
            Ok(None) => panic!("the client stopped"),
        }
    }
    assert!(contacts.len() >= 5, "{contacts:?}");
    assert!(
        contacts
            .iter()
            .all(|c| c.starts_with("x=10,y=0,radius=1") && c.contains("label=rock_a")),
        "{contacts:?}"
    );
    // The navigation stops: after 2 s of MOOS time (+ a sweep), no more contacts.
    let stopped = tokio::time::Instant::now();
    let mut last_contact = None;
    while stopped.elapsed() < Duration::from_secs(4) {
        if let Ok(Some(Event::Mail(m))) =
            tokio::time::timeout(Duration::from_millis(100), mail.recv()).await
            && m.key.as_ref() == b"SONAR_CONTACT"
        {
            last_contact = Some(stopped.elapsed());
        }
    }
    if let Some(t) = last_contact {
        assert!(
            t < Duration::from_millis(2600),
            "a contact {t:?} after the navigation stopped"
        );
    }
    client.close().await;
    server.shutdown().await;
}
