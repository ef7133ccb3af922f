//! The line to the backseat: a pseudo-terminal pair kept behind a symlink, a real serial
//! device, or a TCP listener for one client at a time. Bytes only; the front seat's logic
//! never sees which.

use std::io;
use std::net::SocketAddr;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::time::Duration;

use nix::fcntl::{FcntlArg, OFlag, fcntl};
use nix::sys::termios::{BaudRate, SetArg, cfmakeraw, cfsetspeed, tcgetattr, tcsetattr};
use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio_serial::{SerialPortBuilderExt, SerialStream};

use crate::config::LinkSpec;

/// A write the backseat does not take within this is abandoned (the line is lost, as bytes
/// sent to a serial line nobody reads are).
pub const WRITE_TIMEOUT: Duration = Duration::from_millis(200);

/// What [`Link::next`] saw.
#[derive(Debug)]
pub enum LinkEvent {
    /// `n` bytes were read into the buffer.
    Data(usize),
    /// Something to log (a client came or went, one was refused).
    Note(String),
}

/// One pseudo-terminal pair: the front seat holds the master (and the slave too, so the
/// master never reads end-of-file while no backseat has the slave open).
#[derive(Debug)]
struct Pty {
    master: AsyncFd<OwnedFd>,
    _slave: OwnedFd,
    slave_path: PathBuf,
}

fn io_err(e: nix::errno::Errno) -> io::Error {
    io::Error::from(e)
}

impl Pty {
    /// A new pair with the slave raw (no echo, no CR/LF translation: `cfmakeraw`) at `baud`
    /// (so a backseat that opens it without setting a speed is at the front seat's), the master
    /// non-blocking.
    fn open(baud: u32) -> io::Result<Pty> {
        let pair = nix::pty::openpty(None, None).map_err(io_err)?;
        let mut t = tcgetattr(&pair.slave).map_err(io_err)?;
        cfmakeraw(&mut t);
        if let Some(b) = baud_rate(baud) {
            cfsetspeed(&mut t, b).map_err(io_err)?;
        }
        tcsetattr(&pair.slave, SetArg::TCSANOW, &t).map_err(io_err)?;
        let flags = fcntl(&pair.master, FcntlArg::F_GETFL).map_err(io_err)?;
        let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
        fcntl(&pair.master, FcntlArg::F_SETFL(flags)).map_err(io_err)?;
        let slave_path = nix::unistd::ttyname(&pair.slave).map_err(io_err)?;
        // SAFETY: the `OwnedFd` is moved into the `AsyncFd`, which owns it from here on: the
        // descriptor stays valid and is neither closed nor replaced while registered, and is
        // closed only when the `AsyncFd` drops it, after deregistering.
        let master = unsafe { AsyncFd::register(pair.master)? };
        Ok(Pty {
            master,
            _slave: pair.slave,
            slave_path,
        })
    }

    /// The speed the backseat's end is set to (a pty carries bytes at any speed, but both
    /// ends see the one termios, so the front seat can tell what a real line would do).
    fn slave_speed(&self) -> Option<u32> {
        use std::os::fd::AsRawFd;
        // The speed as a number: a serial library sets any rate with termios2's BOTHER
        // (tokio-serial does, for 19200 too), which the old termios calls cannot read.
        nix::ioctl_read_bad!(tcgets2, nix::libc::TCGETS2, nix::libc::termios2);
        let mut t = std::mem::MaybeUninit::<nix::libc::termios2>::zeroed();
        // SAFETY: TCGETS2 writes one termios2 through the pointer, which points to a zeroed
        // termios2 we own; the descriptor is the slave, open for as long as `self` is.
        unsafe { tcgets2(self._slave.as_raw_fd(), t.as_mut_ptr()) }.ok()?;
        // SAFETY: zeroed is a valid termios2 (plain integers), and the ioctl succeeded.
        let t = unsafe { t.assume_init() };
        Some(t.c_ospeed)
    }

    async fn read(&self, buf: &mut [u8]) -> io::Result<usize> {
        loop {
            let mut guard = self.master.readable().await?;
            match guard.try_io(|fd| nix::unistd::read(fd, buf).map_err(io_err)) {
                Ok(r) => return r,
                Err(_would_block) => continue,
            }
        }
    }

    async fn write_all(&self, mut bytes: &[u8]) -> io::Result<()> {
        while !bytes.is_empty() {
            let mut guard = self.master.writable().await?;
            match guard.try_io(|fd| nix::unistd::write(fd, bytes).map_err(io_err)) {
                Ok(Ok(n)) => bytes = &bytes[n..],
                Ok(Err(e)) => return Err(e),
                Err(_would_block) => continue,
            }
        }
        Ok(())
    }
}

/// The termios speeds of the usual serial rates.
const RATES: &[(u32, BaudRate)] = &[
    (1200, BaudRate::B1200),
    (2400, BaudRate::B2400),
    (4800, BaudRate::B4800),
    (9600, BaudRate::B9600),
    (19200, BaudRate::B19200),
    (38400, BaudRate::B38400),
    (57600, BaudRate::B57600),
    (115200, BaudRate::B115200),
    (230400, BaudRate::B230400),
];

fn baud_rate(baud: u32) -> Option<BaudRate> {
    RATES.iter().find(|(n, _)| *n == baud).map(|(_, b)| *b)
}

/// What a UART at the wrong speed makes of a line: framing errors, bytes with the high bit
/// set, the line ends where they were (so the far end reads noise, line by line).
pub fn at_wrong_speed(bytes: &[u8]) -> Vec<u8> {
    bytes
        .iter()
        .map(|&b| match b {
            b'\r' | b'\n' => b,
            _ => b.rotate_left(3) | 0x80,
        })
        .collect()
}

/// Points `link` at `target`: the parent folder made, an old symlink replaced atomically (a
/// new one renamed over it). Anything at `link` that is not a symlink is left alone and is an
/// error.
pub fn make_symlink(target: &Path, link: &Path) -> io::Result<()> {
    if let Some(dir) = link.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    if let Ok(m) = std::fs::symlink_metadata(link)
        && !m.file_type().is_symlink()
    {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!(
                "{} exists and is not a symlink: not replaced",
                link.display()
            ),
        ));
    }
    let mut tmp = link.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(target, &tmp)?;
    std::fs::rename(&tmp, link)
}

/// Removes `link` if it is a symlink to `target` (another process's symlink is left).
pub fn remove_symlink(link: &Path, target: &Path) {
    if std::fs::read_link(link).is_ok_and(|t| t == target) {
        let _ = std::fs::remove_file(link);
    }
}

#[derive(Debug)]
enum Inner {
    Pty {
        symlink: PathBuf,
        pty: Option<Pty>,
    },
    Serial {
        device: PathBuf,
        baud: u32,
        port: Option<SerialStream>,
    },
    Tcp {
        listener: TcpListener,
        client: Option<(TcpStream, SocketAddr)>,
        /// Dropped by a fault: clients are refused until it is up.
        down: bool,
    },
}

/// The open link.
#[derive(Debug)]
pub struct Link {
    inner: Inner,
    /// The front seat's speed, against which a pty's backseat end is compared.
    baud: u32,
    /// The backseat's speed when it last differed (a pty), for the note.
    mismatch: Option<u32>,
}

fn open_serial(device: &Path, baud: u32) -> io::Result<SerialStream> {
    tokio_serial::new(device.to_string_lossy(), baud)
        .data_bits(tokio_serial::DataBits::Eight)
        .parity(tokio_serial::Parity::None)
        .stop_bits(tokio_serial::StopBits::One)
        .flow_control(tokio_serial::FlowControl::None)
        .open_native_async()
        .map_err(io::Error::other)
}

impl Link {
    /// Opens the link `spec` names (a pty pair and its symlink, the device, the listener).
    /// `baud` is the front seat's speed: on a pty, a backseat that sets its end to another
    /// speed reads noise and is not understood, as on a real line.
    pub async fn open(spec: &LinkSpec, baud: u32) -> io::Result<Link> {
        let inner = match spec {
            LinkSpec::Pty(symlink) => {
                let pty = Pty::open(baud)?;
                make_symlink(&pty.slave_path, symlink)?;
                Inner::Pty {
                    symlink: symlink.clone(),
                    pty: Some(pty),
                }
            }
            LinkSpec::Serial { device, baud } => Inner::Serial {
                port: Some(open_serial(device, *baud)?),
                device: device.clone(),
                baud: *baud,
            },
            LinkSpec::Tcp(addr) => Inner::Tcp {
                listener: TcpListener::bind(addr).await?,
                client: None,
                down: false,
            },
        };
        Ok(Link {
            inner,
            baud,
            mismatch: None,
        })
    }

    /// The backseat end's speed when it is not the front seat's (a pty; None otherwise).
    fn wrong_speed(&self) -> Option<u32> {
        match &self.inner {
            Inner::Pty { pty: Some(p), .. } => p.slave_speed().filter(|b| *b != self.baud),
            _ => None,
        }
    }

    /// What the link is and where, e.g. `pty /dev/pts/5 at /tmp/iver2/ttyIver2`.
    pub fn describe(&self) -> String {
        match &self.inner {
            Inner::Pty { symlink, pty } => match pty {
                Some(p) => format!("pty {} at {}", p.slave_path.display(), symlink.display()),
                None => format!("pty (closed) at {}", symlink.display()),
            },
            Inner::Serial { device, baud, port } => format!(
                "serial {} at {baud} baud, 8N1{}",
                device.display(),
                if port.is_some() { "" } else { " (closed)" }
            ),
            Inner::Tcp { listener, .. } => match listener.local_addr() {
                Ok(a) => format!("tcp listening on {a}, one backseat at a time"),
                Err(_) => "tcp".into(),
            },
        }
    }

    /// The slave's path of the present pty pair.
    pub fn pty_path(&self) -> Option<&Path> {
        match &self.inner {
            Inner::Pty { pty: Some(p), .. } => Some(&p.slave_path),
            _ => None,
        }
    }

    /// The listener's address (tcp).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match &self.inner {
            Inner::Tcp { listener, .. } => listener.local_addr().ok(),
            _ => None,
        }
    }

    /// Waits for bytes from the backseat (or a connection event). Cancel-safe: nothing is lost
    /// when another branch of a `select!` wins. While the link is down it waits forever
    /// (tcp: refusing clients).
    pub async fn next(&mut self, buf: &mut [u8]) -> io::Result<LinkEvent> {
        match &mut self.inner {
            Inner::Pty { pty: Some(p), .. } => {
                let n = p.read(buf).await?;
                let wrong = self.wrong_speed();
                if wrong != self.mismatch {
                    self.mismatch = wrong;
                    return Ok(LinkEvent::Note(match wrong {
                        Some(b) => format!(
                            "the backseat's end is at {b} baud, the front seat's at {}: each reads the other as noise",
                            self.baud
                        ),
                        None => format!("the backseat's end is at {} baud again", self.baud),
                    }));
                }
                // what a UART at the wrong speed reads is noise: nothing the front seat takes
                Ok(LinkEvent::Data(if wrong.is_some() { 0 } else { n }))
            }
            Inner::Serial { port: Some(s), .. } => s.read(buf).await.map(LinkEvent::Data),
            Inner::Pty { pty: None, .. } | Inner::Serial { port: None, .. } => {
                std::future::pending().await
            }
            Inner::Tcp {
                listener,
                client,
                down,
            } => match client {
                Some((stream, peer)) => {
                    let peer = *peer;
                    let read = tokio::select! {
                        r = stream.read(buf) => Ok(r),
                        a = listener.accept() => Err(a),
                    };
                    match read {
                        Ok(Ok(n)) if n > 0 => Ok(LinkEvent::Data(n)),
                        Ok(_) => {
                            *client = None;
                            Ok(LinkEvent::Note(format!("backseat {peer} disconnected")))
                        }
                        Err(a) => {
                            let (_, other) = a?;
                            Ok(LinkEvent::Note(format!(
                                "refused backseat {other}: {peer} is connected (one at a time)"
                            )))
                        }
                    }
                }
                None => {
                    let (stream, peer) = listener.accept().await?;
                    if *down {
                        return Ok(LinkEvent::Note(format!(
                            "refused backseat {peer}: link dropped"
                        )));
                    }
                    let _ = stream.set_nodelay(true);
                    *client = Some((stream, peer));
                    Ok(LinkEvent::Note(format!("backseat {peer} connected")))
                }
            },
        }
    }

    /// Sends one line. Without a backseat (tcp) it goes nowhere; a backseat that does not
    /// take it within [`WRITE_TIMEOUT`] loses it (an error of kind `TimedOut`).
    pub async fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        let noise;
        let bytes = if self.wrong_speed().is_some() {
            noise = at_wrong_speed(bytes);
            &noise[..]
        } else {
            bytes
        };
        let write = async {
            match &mut self.inner {
                Inner::Pty { pty: Some(p), .. } => p.write_all(bytes).await,
                Inner::Serial { port: Some(s), .. } => s.write_all(bytes).await,
                Inner::Tcp {
                    client: Some((s, _)),
                    ..
                } => s.write_all(bytes).await,
                _ => Ok(()),
            }
        };
        match tokio::time::timeout(WRITE_TIMEOUT, write).await {
            Ok(r) => r,
            Err(_) => Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "the backseat is not reading",
            )),
        }
    }

    /// Closes the line (a dropped link): pty: the pair closed and the symlink removed;
    /// serial: the device closed; tcp: the client dropped and new ones refused. Returns what
    /// was done.
    pub fn drop_link(&mut self) -> String {
        match &mut self.inner {
            Inner::Pty { symlink, pty } => match pty.take() {
                Some(p) => {
                    remove_symlink(symlink, &p.slave_path);
                    format!(
                        "closed pty {}, removed {}",
                        p.slave_path.display(),
                        symlink.display()
                    )
                }
                None => "pty already closed".into(),
            },
            Inner::Serial { device, port, .. } => {
                *port = None;
                format!("closed {}", device.display())
            }
            Inner::Tcp { client, down, .. } => {
                *down = true;
                match client.take() {
                    Some((_, peer)) => format!("dropped backseat {peer}"),
                    None => "no backseat to drop; refusing new ones".into(),
                }
            }
        }
    }

    /// Opens the line again after [`Link::drop_link`]: a new pty pair with the symlink made
    /// again, the device reopened, clients accepted again.
    pub fn restore(&mut self) -> io::Result<String> {
        match &mut self.inner {
            Inner::Pty { symlink, pty } => {
                let p = Pty::open(self.baud)?;
                make_symlink(&p.slave_path, symlink)?;
                let what = format!(
                    "new pty {} at {}",
                    p.slave_path.display(),
                    symlink.display()
                );
                *pty = Some(p);
                Ok(what)
            }
            Inner::Serial { device, baud, port } => {
                *port = Some(open_serial(device, *baud)?);
                Ok(format!("reopened {}", device.display()))
            }
            Inner::Tcp { down, .. } => {
                *down = false;
                Ok("accepting a backseat again".into())
            }
        }
    }

    /// At exit: the pty's symlink removed, everything closed.
    pub fn close(mut self) {
        self.drop_link();
    }
}
