//! Harness for the end-to-end tests: the workspace's real executables, real processes, real
//! sockets on 127.0.0.1, missions written to temporary folders.

pub mod proxy;
pub mod recorder;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The workspace's root folder.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the workspace")
        .to_path_buf()
}

/// The packages whose executables the end-to-end tests run.
const PACKAGES: &[&str] = &[
    "moos-lite",
    "u-sim-auv",
    "p-guide-dcf",
    "mission-report",
    "moos-mcap",
    "i-iver2",
    "iver2-frontseat",
    "moos-share",
    "moos-live",
    "p-safety-envelope",
    "preflight",
];

/// The folder holding the workspace's executables (debug profile, same target folder as the
/// tests), built once per test process with `cargo build --bins` of [`PACKAGES`].
///
/// `cargo test --workspace` has already built every one of them (each of those packages has
/// integration tests, for which cargo builds the package's executables), and a second cargo
/// run with another package selection would resolve other features and rebuild much of the
/// dependency tree. So `E2E_PREBUILT=1` (set by `scripts/test.sh`) skips the build and only
/// checks that the executables are there.
pub fn bin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if std::env::var_os("E2E_PREBUILT").is_none() {
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let status = Command::new(cargo)
                .args(["build", "--bins", "--quiet"])
                .args(PACKAGES.iter().flat_map(|p| ["-p", p]))
                .current_dir(workspace())
                .status()
                .expect("cannot run cargo to build the executables");
            assert!(status.success(), "building the executables failed");
        }
        let target = std::env::var("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|_| workspace().join("target"));
        let dir = target.join("debug");
        for exe in [
            "moosdb-lite",
            "moos-launch",
            "pGuideDCF",
            "uSimAUV",
            "mission-report",
            "pLogMCAP",
            "moos-mcap",
            "iIver2",
            "iver2-frontseat",
            "pShareLite",
            "pFoxglove",
            "pSafetyEnvelope",
            "iver2-preflight",
        ] {
            assert!(
                dir.join(exe).is_file(),
                "{} missing (without E2E_PREBUILT the tests build it; with it, `cargo test --workspace` must have)",
                dir.join(exe).display()
            );
        }
        dir
    })
}

/// A port that was free a moment ago on 127.0.0.1.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> scratch::Scratch {
    scratch::Scratch::new(&format!("e2e-{name}"))
}

/// The bench mission rewritten for a test: its own port and folder, the obstacle file by
/// absolute path, and `edit` applied to the text last.
pub fn bench_mission(dir: &Path, port: u16, edit: impl Fn(String) -> String) -> PathBuf {
    mission_for_test("bench", dir, port, edit)
}

/// `mission/NAME.moos` rewritten for a test: its own port and folder, the files it reads
/// beside it (`obstacle_file`, `bathymetry`) by absolute path, and `edit` applied last.
pub fn mission_for_test(
    name: &str,
    dir: &Path,
    port: u16,
    edit: impl Fn(String) -> String,
) -> PathBuf {
    let src = workspace().join("mission");
    let mut text = std::fs::read_to_string(src.join(format!("{name}.moos"))).unwrap();
    text = replace_key(&text, "ServerPort", &port.to_string());
    for key in ["obstacle_file", "bathymetry"] {
        let value = text.lines().find_map(|l| {
            let (k, v) = l.trim_start().split_once('=')?;
            k.trim()
                .eq_ignore_ascii_case(key)
                .then(|| v.split("//").next().unwrap_or("").trim().to_string())
        });
        if let Some(v) = value {
            text = replace_key(&text, key, &src.join(v).display().to_string());
        }
    }
    text = replace_key(
        &text,
        "trajectory_file",
        &dir.join("trajectory.csv").display().to_string(),
    );
    text = replace_key(&text, "log_dir", &dir.display().to_string());
    let path = dir.join(format!("{name}.moos"));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// moos-launch on a mission, from the workspace's executables, until `DCF_COMPLETE=true` or
/// `timeout` seconds of MOOS time, with `extra` arguments; its output goes to a file in `dir`.
pub fn launch_mission(mission: &Path, dir: &Path, timeout: &str, extra: &[&str]) -> Proc {
    let m = mission.display().to_string();
    let b = bin_dir().display().to_string();
    let mut args = vec![
        m.as_str(),
        "--bin-dir",
        b.as_str(),
        "--until",
        "DCF_COMPLETE=true",
        "--timeout",
        timeout,
    ];
    args.extend_from_slice(extra);
    Proc::start("moos-launch", &args, dir)
}

/// A `define: NAME = value` line of a mission, set (it must be there).
pub fn set_define(text: &str, name: &str, value: &str) -> String {
    let mut hit = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            let is = l
                .strip_prefix("define:")
                .and_then(|r| r.split_once('='))
                .is_some_and(|(k, _)| k.trim() == name);
            hit |= is;
            if is {
                format!("define: {name} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(hit, "no define {name}");
    out.join("\n") + "\n"
}

/// Replaces the value of every `key = value` line with this key (comments dropped).
pub fn replace_key(text: &str, key: &str, value: &str) -> String {
    text.lines()
        .map(|l| {
            let t = l.trim_start();
            match t.split_once('=') {
                Some((k, _)) if k.trim().eq_ignore_ascii_case(key) => {
                    let indent = &l[..l.len() - t.len()];
                    format!("{indent}{key} = {value}")
                }
                _ => l.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// A child process whose output goes to a file; killed when dropped.
pub struct Proc {
    pub name: String,
    pub child: Child,
    pub log: PathBuf,
}

impl Proc {
    /// Starts one of the workspace's executables.
    pub fn start(exe: &str, args: &[&str], log_dir: &Path) -> Proc {
        let log = log_dir.join(format!("{exe}-{}.log", free_port()));
        let out = std::fs::File::create(&log).unwrap();
        let child = Command::new(bin_dir().join(exe))
            .args(args)
            .stdin(Stdio::null())
            .stdout(out.try_clone().unwrap())
            .stderr(out)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {exe}: {e}"));
        Proc {
            name: exe.to_string(),
            child,
            log,
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Waits for the process to end, at most `limit`; kills it (and fails) if it does not.
    pub fn wait_for(&mut self, limit: Duration) -> ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            if start.elapsed() > limit {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "{} did not finish within {limit:?}; its output:\n{}",
                    self.name,
                    self.output()
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// SIGKILL, as a crash would.
    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGTERM, as a user or the launcher would.
    pub fn terminate(&mut self) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.pid()),
            nix::sys::signal::Signal::SIGTERM,
        );
    }

    pub fn output(&self) -> String {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(&self.log) {
            let _ = f.read_to_string(&mut s);
        }
        s
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            self.terminate();
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(2) {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Waits until something listens on the port.
pub fn wait_for_port(port: u16, limit: Duration) {
    let start = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < limit,
            "nothing listens on port {port} after {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The summary mission-report writes for a mission (it also checks the run passed).
pub fn report(mission: &Path, dir: &Path) -> (ExitStatus, serde_json::Value, String) {
    let out = Command::new(bin_dir().join("mission-report"))
        .arg(mission)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    let summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or(serde_json::Value::Null);
    (out.status, summary, text)
}

/// Reads a client's mail until a message with this key satisfies `want`, for at most `limit`.
pub async fn wait_mail(
    mail: &mut moos_lite::client::MailReceiver,
    key: &str,
    want: impl Fn(&moos_lite::wire::Message) -> bool,
    limit: Duration,
) -> Option<moos_lite::wire::Message> {
    let deadline = tokio::time::Instant::now() + limit;
    loop {
        let ev = tokio::time::timeout_at(deadline, mail.recv())
            .await
            .ok()??;
        if let moos_lite::client::Event::Mail(m) = ev
            && m.key.as_ref() == key.as_bytes()
            && want(&m)
        {
            return Some(m);
        }
    }
}
