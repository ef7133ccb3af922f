//! What the loopback tests and the forwarding bench share: a community (an embedded MOOSDB on
//! 127.0.0.1) and a share process started as pAntler starts it (`EXE mission.moos pShare`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use moos_lite::server::{Server, ServerConfig, ServerHandle};

/// A share process, killed when dropped (the test passing or not).
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A UDP port that was free on 127.0.0.1 a moment ago.
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// An embedded MOOSDB of community `name` on a free port of 127.0.0.1.
pub async fn community(name: &str) -> (ServerHandle, u16) {
    let server = Server::bind(ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        community: name.into(),
        ..Default::default()
    })
    .await
    .unwrap();
    let port = server.local_addr().port();
    (server.spawn(), port)
}

/// Writes `dir/<community>.moos` (the DB's port, the community, a pShare block holding
/// `block`) and starts `exe` on it; `quiet` sends its output to /dev/null.
pub fn start_share(
    exe: &Path,
    dir: &Path,
    community: &str,
    db_port: u16,
    block: &str,
    quiet: bool,
) -> Proc {
    let mission: PathBuf = dir.join(format!("{community}.moos"));
    std::fs::write(
        &mission,
        format!(
            "ServerHost = localhost\nServerPort = {db_port}\nCommunity = {community}\n\n\
             ProcessConfig = pShare\n{{\n  AppTick = 20\n  CommsTick = 20\n{block}\n}}\n"
        ),
    )
    .unwrap();
    let mut cmd = Command::new(exe);
    cmd.arg(&mission)
        .arg("pShare")
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null());
    if quiet {
        cmd.stdout(Stdio::null()).stderr(Stdio::null());
    }
    Proc(
        cmd.spawn()
            .unwrap_or_else(|e| panic!("{}: {e}", exe.display())),
    )
}
