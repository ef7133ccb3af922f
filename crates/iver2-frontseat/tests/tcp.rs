//! The real binary behind `link = tcp:127.0.0.1:PORT`: one backseat at a time, and a dropped
//! link that closes the client and takes a new one afterwards.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use iver2::{LineReader, Osd, Parsed, Sentence};

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn connect(port: u16) -> TcpStream {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Ok(s) = TcpStream::connect(("127.0.0.1", port)) {
            s.set_read_timeout(Some(Duration::from_millis(100)))
                .unwrap();
            return s;
        }
        assert!(Instant::now() < deadline, "nothing listens on {port}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends `$OSD` and waits up to 3 s for an `$OSI`; `None` if the connection closed or
/// nothing came.
fn request_osi(s: &mut TcpStream) -> Option<String> {
    s.write_all(Osd::default().to_line().unwrap().as_bytes())
        .ok()?;
    let mut reader = LineReader::new();
    let mut buf = [0u8; 512];
    let deadline = Instant::now() + Duration::from_secs(3);
    while Instant::now() < deadline {
        let n = match s.read(&mut buf) {
            Ok(0) => return None,
            Ok(n) => n,
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                continue;
            }
            Err(_) => return None,
        };
        let mut input = &buf[..n];
        while let Some(line) = reader.next_line(&mut input) {
            let line = line.unwrap();
            if let Ok(Parsed::Sentence(Sentence::Osi(_))) = iver2::parse(line) {
                return Some(String::from_utf8_lossy(line).into_owned());
            }
        }
    }
    None
}

/// Reads until the peer closes (true) or 3 s pass (false).
fn closed_by_peer(s: &mut TcpStream) -> bool {
    let mut buf = [0u8; 512];
    let deadline = Instant::now() + Duration::from_secs(3);
    while Instant::now() < deadline {
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => {}
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => return true,
        }
    }
    false
}

#[test]
fn one_backseat_at_a_time_and_a_dropped_client() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = scratch::Scratch::new("iver2-frontseat-tcp");
    let m = dir.join("m.moos");
    std::fs::write(
        &m,
        format!("LatOrigin = 43.8\nLongOrigin = -70.3\nProcessConfig = iver2-frontseat\n{{\n link = tcp:{port}\n drop_link = at=2, for=1\n}}\n"),
    )
    .unwrap();
    let _fs = Killed(
        Command::new(env!("CARGO_BIN_EXE_iver2-frontseat"))
            .arg(&m)
            .stdin(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut first = connect(port);
    assert!(request_osi(&mut first).is_some());
    // a second backseat is closed at once; the first goes on
    let mut second = connect(port);
    assert!(closed_by_peer(&mut second), "a second backseat was kept");
    assert!(request_osi(&mut first).is_some());
    // at 2 s the link drops: the client is closed
    assert!(closed_by_peer(&mut first), "the client survived the drop");
    // during the drop (1 s) clients are refused; after it a new one is served
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let mut again = connect(port);
        if request_osi(&mut again).is_some() {
            break;
        }
        assert!(Instant::now() < deadline, "no answer after the drop");
        std::thread::sleep(Duration::from_millis(100));
    }
}
