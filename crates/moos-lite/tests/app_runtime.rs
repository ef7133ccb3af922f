//! The app runtime on a live server: an app that reads more slowly than the bus writes is
//! told how much mail it lost, instead of losing it silently.

use std::time::Duration;

use moos_lite::app::{AppArgs, AppContext, AppInfo, MoosApp, run_with_args};
use moos_lite::client::{Client, ClientConfig, Event};
use moos_lite::mission::{Block, Mission, MissionError};
use moos_lite::server::{Server, ServerConfig};
use moos_lite::wire::Message;

/// Takes 50 ms over every batch of mail, and posts what the runtime says it lost.
struct SlowReader;

impl MoosApp for SlowReader {
    fn info() -> AppInfo {
        AppInfo {
            name: "uSlowReader",
            about: "test app",
            version: "0",
            example: "",
            interface: "",
            keys: &[],
            default_app_tick: 20.0,
        }
    }
    fn on_startup(_: &mut AppContext, _: &Block, _: &Mission) -> Result<Self, MissionError> {
        Ok(SlowReader)
    }
    fn on_connect(&mut self, ctx: &mut AppContext) {
        ctx.register("FLOOD", 0.0);
    }
    fn client_config(&self, mut cfg: ClientConfig) -> ClientConfig {
        // a small inbox, so that falling behind loses mail whatever the machine's speed
        cfg.inbox_limit = 64;
        cfg
    }
    fn on_new_mail(&mut self, _: &mut AppContext, _: &[Message]) {
        std::thread::sleep(Duration::from_millis(50));
    }
    fn iterate(&mut self, ctx: &mut AppContext) {
        let warned = ctx
            .run_warnings()
            .iter()
            .any(|(_, w)| w.contains("oldest was dropped"));
        ctx.notify("SLOW_DROPPED", ctx.mail_dropped() as f64);
        ctx.notify("SLOW_WARNED", if warned { "true" } else { "false" });
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_app_that_falls_behind_counts_the_mail_it_lost() {
    let server = Server::bind(ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        ..Default::default()
    })
    .await
    .unwrap()
    .spawn();
    let port = server.local_addr().port();
    let dir = scratch::Scratch::new("app-runtime");
    let mission = dir.join("m.moos");
    std::fs::write(
        &mission,
        format!("ServerPort = {port}\nProcessConfig = uSlowReader\n{{\n AppTick = 20\n}}\n"),
    )
    .unwrap();
    // The app runs on its own thread with its own runtime, as in its own process; it is left
    // running when the test ends.
    std::thread::spawn(move || {
        run_with_args::<SlowReader>(AppArgs {
            mission: Some(mission),
            ..Default::default()
        })
    });

    let mut flooder = ClientConfig::new("flooder").server("127.0.0.1", port);
    // the flooder's own queue must not be where the flood is lost
    flooder.outbox_limit = 1 << 16;
    let (client, mut mail) = Client::connect(flooder).await.unwrap();
    client.register("SLOW_DROPPED", 0.0).await.unwrap();
    client.register("SLOW_WARNED", 0.0).await.unwrap();
    // Wait until the app is up and subscribed (it posts every tick).
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    loop {
        match tokio::time::timeout_at(deadline, mail.recv()).await {
            Ok(Some(Event::Mail(m))) if m.key.as_ref() == b"SLOW_DROPPED" => break,
            Ok(Some(_)) => {}
            _ => panic!("the app never posted"),
        }
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    // 20 000 messages in a burst: far more than a 64-message inbox holds over 50 ms.
    for i in 0..20_000 {
        client.notify("FLOOD", i as f64).await.unwrap();
        if i % 1000 == 999 {
            tokio::task::yield_now().await;
        }
    }
    let (mut dropped, mut warned) = (0.0, false);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    while !(dropped > 0.0 && warned) {
        match tokio::time::timeout_at(deadline, mail.recv()).await {
            Ok(Some(Event::Mail(m))) if m.key.as_ref() == b"SLOW_DROPPED" => dropped = m.dval,
            Ok(Some(Event::Mail(m))) if m.key.as_ref() == b"SLOW_WARNED" => {
                warned = m.sval.as_ref() == b"true"
            }
            Ok(Some(_)) => {}
            _ => panic!("no drop reported: dropped = {dropped}, warned = {warned}"),
        }
    }
    assert!(dropped > 0.0 && dropped < 20_000.0, "{dropped}");
    client.close().await;
    server.shutdown().await;
}
