//! The real binary on a real pseudo-terminal: the backseat's end is the symlink, opened as a
//! file and set raw, as iIver2 opens its `port`.

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use iver2::{LineReader, Osd, Osi, Parsed, Sentence};
use moos_geodesy::Geodesy;
use nix::sys::signal::{Signal, kill};
use nix::sys::termios::{SetArg, SpecialCharacterIndices, cfmakeraw, tcgetattr, tcsetattr};
use nix::unistd::Pid;

const LAT0: f64 = 43.8253;
const LON0: f64 = -70.3304;

fn temp_dir(name: &str) -> scratch::Scratch {
    scratch::Scratch::new(&format!("iver2-frontseat-{name}"))
}

/// The front seat running, with its stderr collected.
struct FrontSeat {
    child: Child,
    stderr: Arc<Mutex<String>>,
}

impl FrontSeat {
    fn start(dir: &Path, body: &str) -> FrontSeat {
        let mission = dir.join("hil.moos");
        std::fs::write(
            &mission,
            format!(
                "LatOrigin = {LAT0}\nLongOrigin = {LON0}\nProcessConfig = frontseat\n{{\n{body}\n}}\n"
            ),
        )
        .unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_iver2-frontseat"))
            .arg(&mission)
            .arg("frontseat")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = Arc::new(Mutex::new(String::new()));
        let mut pipe = child.stderr.take().unwrap();
        let sink = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 1024];
            while let Ok(n) = pipe.read(&mut buf) {
                if n == 0 {
                    break;
                }
                sink.lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        FrontSeat { child, stderr }
    }

    fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// SIGTERM, and its exit status.
    fn stop(mut self) -> std::process::ExitStatus {
        kill(Pid::from_raw(self.child.id() as i32), Signal::SIGTERM).unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                std::thread::sleep(Duration::from_millis(100)); // the last stderr lines
                return s;
            }
            assert!(Instant::now() < deadline, "no exit after SIGTERM");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for FrontSeat {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Waits until `link` is a symlink (to something other than `not`), and returns its target.
fn wait_symlink(link: &Path, not: Option<&Path>, fs: &FrontSeat) -> PathBuf {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Ok(t) = std::fs::read_link(link)
            && Some(t.as_path()) != not
        {
            return t;
        }
        assert!(
            Instant::now() < deadline,
            "no symlink at {}:\n{}",
            link.display(),
            fs.stderr()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The backseat's end: the symlink opened read+write, raw, reads returning after 0.1 s.
fn open_backseat(link: &Path) -> File {
    let f = OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(nix::fcntl::OFlag::O_NOCTTY.bits())
        .open(link)
        .unwrap();
    let mut t = tcgetattr(&f).unwrap();
    cfmakeraw(&mut t);
    t.control_chars[SpecialCharacterIndices::VMIN as usize] = 0;
    t.control_chars[SpecialCharacterIndices::VTIME as usize] = 1;
    tcsetattr(&f, SetArg::TCSANOW, &t).unwrap();
    f
}

/// Sends `$OSD,G,C,S,P,,,,*hh` and reads the answer's `$OSI` (within 5 s).
fn request_osi(f: &mut File) -> Option<Osi> {
    let osd = Osd::default().to_line().unwrap();
    assert_eq!(
        osd,
        format!(
            "$OSD,G,C,S,P,,,,*{:02X}\r\n",
            iver2::checksum(b"OSD,G,C,S,P,,,,")
        )
    );
    f.write_all(osd.as_bytes()).ok()?;
    let mut reader = LineReader::new();
    let mut buf = [0u8; 512];
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline {
        let n = f.read(&mut buf).ok()?;
        let mut input = &buf[..n];
        while let Some(line) = reader.next_line(&mut input) {
            if let Ok(Parsed::Sentence(Sentence::Osi(osi))) = iver2::parse(line.unwrap()) {
                return Some(osi);
            }
        }
    }
    None
}

fn assert_at_start(osi: &Osi) {
    let (lat, lon) = Geodesy::new(LAT0, LON0)
        .unwrap()
        .utm_to_latlon(100.0, 50.0)
        .unwrap();
    assert!(
        (osi.lat_deg - lat).abs() < 1e-7 && (osi.lon_deg - lon).abs() < 1e-7,
        "{osi:?} vs {lat}, {lon}"
    );
    assert_eq!(osi.mode_letters, "N");
    assert!((osi.true_heading_deg - 90.0).abs() < 0.05);
}

#[test]
fn answers_osd_on_the_pty_behind_the_symlink() {
    let dir = temp_dir("osd");
    let link = dir.join("dev/ttyIver2");
    let traj = dir.join("out/trajectory.csv");
    let fs = FrontSeat::start(
        &dir,
        &format!(
            "link = pty:{}\nstart_pos = x=100, y=50, heading=90, speed=0\ntrajectory_file = {}",
            link.display(),
            traj.display()
        ),
    );
    let target = wait_symlink(&link, None, &fs);
    assert!(target.starts_with("/dev/pts/"), "{}", target.display());
    let mut f = open_backseat(&link);
    let osi = request_osi(&mut f).unwrap_or_else(|| panic!("no $OSI:\n{}", fs.stderr()));
    assert_at_start(&osi);
    let err = fs.stderr();
    assert!(
        err.contains(&format!(
            "iver2-frontseat: pty {} at {}",
            target.display(),
            link.display()
        )),
        "{err}"
    );
    assert!(
        err.contains("mode N, start x=100 y=50 m, heading 90 deg"),
        "{err}"
    );
    drop(f);
    std::thread::sleep(Duration::from_millis(500)); // a few samples of 0.1 s in the trajectory
    assert!(fs.stop().success());
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the symlink is left"
    );
    // uSimAUV's trajectory layout, for mission-report
    let text = std::fs::read_to_string(&traj).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(auv_sim::TrajectoryWriter::HEADER),
        "the layout every simulator writes"
    );
    let row: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap_or(f64::NAN))
        .collect();
    assert_eq!(row.len(), 11);
    assert_eq!((row[1], row[2], row[3]), (100.0, 50.0, 90.0));
    assert_eq!(row[6], f64::INFINITY); // no obstacle file: no obstacle, as uSimAUV writes it
    // at the surface, over the default flat 30 m, no depth commanded
    assert_eq!((row[7], row[8], row[9]), (0.0, 30.0, 0.0));
}

#[test]
fn a_dropped_link_comes_back_as_a_new_pty() {
    let dir = temp_dir("drop");
    let link = dir.join("ttyIver2");
    let fs = FrontSeat::start(
        &dir,
        &format!(
            "link = pty:{}\nstart_pos = x=100, y=50, heading=90, speed=0\ndrop_link = at=2, for=1.5",
            link.display()
        ),
    );
    let first = wait_symlink(&link, None, &fs);
    let mut old = open_backseat(&link);
    assert_at_start(&request_osi(&mut old).expect("no $OSI before the drop"));
    // The drop: the symlink goes away...
    let deadline = Instant::now() + Duration::from_secs(10);
    while std::fs::symlink_metadata(&link).is_ok() {
        assert!(
            Instant::now() < deadline,
            "the symlink stayed:\n{}",
            fs.stderr()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // ...the old pty is dead (its master is closed)...
    let mut buf = [0u8; 64];
    assert!(
        !matches!(old.read(&mut buf), Ok(n) if n > 0),
        "the old pty still answers"
    );
    // ...and it comes back, pointing at a new pty (the old one is still open here, so its
    // number cannot be reused).
    let second = wait_symlink(&link, Some(&first), &fs);
    assert_ne!(first, second);
    let mut new = open_backseat(&link);
    assert_at_start(
        &request_osi(&mut new).unwrap_or_else(|| panic!("no $OSI after:\n{}", fs.stderr())),
    );
    let err = fs.stderr();
    for needle in [
        "fault: link dropped for 1.5 s",
        &format!("closed pty {}", first.display()),
        "fault: link up again",
        &format!("new pty {} at {}", second.display(), link.display()),
    ] {
        assert!(err.contains(needle), "{needle}:\n{err}");
    }
    drop((old, new));
    assert!(fs.stop().success());
    assert!(std::fs::symlink_metadata(&link).is_err());
}

/// `link = serial:DEVICE` on a pty slave made here, standing in for a USB serial adapter: the
/// test holds the master, the far end of the cable.
#[test]
fn a_serial_device_is_served_the_same_way() {
    let dir = temp_dir("serial");
    let pair = nix::pty::openpty(None, None).unwrap();
    let mut t = tcgetattr(&pair.slave).unwrap();
    cfmakeraw(&mut t);
    tcsetattr(&pair.slave, SetArg::TCSANOW, &t).unwrap();
    let device = nix::unistd::ttyname(&pair.slave).unwrap();
    let mut mt = tcgetattr(&pair.master).unwrap();
    mt.control_chars[SpecialCharacterIndices::VMIN as usize] = 0;
    mt.control_chars[SpecialCharacterIndices::VTIME as usize] = 1;
    tcsetattr(&pair.master, SetArg::TCSANOW, &mt).unwrap();
    let fs = FrontSeat::start(
        &dir,
        &format!(
            "link = serial:{}\nbaud = 19200\nstart_pos = x=100, y=50, heading=90, speed=0",
            device.display()
        ),
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    while !fs.stderr().contains("iver2-frontseat: serial ") {
        assert!(Instant::now() < deadline, "not started:\n{}", fs.stderr());
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        fs.stderr()
            .contains(&format!("serial {} at 19200 baud, 8N1", device.display())),
        "{}",
        fs.stderr()
    );
    let mut master = File::from(pair.master);
    let osi = request_osi(&mut master).unwrap_or_else(|| panic!("no $OSI:\n{}", fs.stderr()));
    assert_at_start(&osi);
    assert!(fs.stop().success());
    drop(pair.slave);
}
