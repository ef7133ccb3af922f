//! The line to the front seat: a serial device (or a symlink to one) or a TCP serial bridge,
//! opened and reopened with back-off, cut into lines in bounded memory. It only does I/O: what
//! the lines mean is [`crate::interface`]'s.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::time::Duration;

use iver2::{LineReader, SentenceError};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::{Notify, mpsc};

use crate::config::Port;

/// Opens a serial device as UVC's backseat port is set: `baud`, 8N1, no flow control.
pub fn open_serial(
    path: &std::path::Path,
    baud: u32,
) -> std::io::Result<tokio_serial::SerialStream> {
    use tokio_serial::SerialPortBuilderExt;
    tokio_serial::new(path.to_string_lossy(), baud)
        .data_bits(tokio_serial::DataBits::Eight)
        .parity(tokio_serial::Parity::None)
        .stop_bits(tokio_serial::StopBits::One)
        .flow_control(tokio_serial::FlowControl::None)
        .open_native_async()
        .map_err(std::io::Error::other)
}

/// What the line tells the app.
#[derive(Debug)]
pub enum LinkEvent {
    /// The line is open (its description).
    Up(String),
    /// The line closed or could not be opened (why).
    Down(String),
    /// A complete line, without its line end.
    Line(Vec<u8>),
    /// A line the reader refused (too long).
    Rejected(SentenceError),
}

/// Events waiting for the app at most; past it the newest are dropped and counted.
pub const EVENT_QUEUE: usize = 4096;
/// Lines waiting to be written at most; past it new lines are dropped and counted.
pub const WRITE_QUEUE: usize = 64;

/// The app's end of the line.
pub struct Link {
    pub events: Receiver<LinkEvent>,
    pub lines: mpsc::Sender<String>,
    /// Events and lines lost to full queues.
    pub dropped_events: Arc<AtomicU64>,
    pub dropped_lines: AtomicU64,
}

impl Link {
    /// Starts the line's task on the current tokio runtime; `wake` is notified whenever an
    /// event is queued.
    pub fn start(port: Port, baud: u32, reconnect_max: Duration, wake: Arc<Notify>) -> Link {
        let (ev_tx, events) = sync_channel(EVENT_QUEUE);
        let (lines, line_rx) = mpsc::channel(WRITE_QUEUE);
        let dropped_events = Arc::new(AtomicU64::new(0));
        let task = Task {
            port,
            baud,
            reconnect_max,
            wake,
            events: ev_tx,
            dropped: dropped_events.clone(),
        };
        tokio::spawn(task.run(line_rx));
        Link {
            events,
            lines,
            dropped_events,
            dropped_lines: AtomicU64::new(0),
        }
    }

    /// Queues a line for the front seat; false (and counted) if the queue is full.
    pub fn send(&self, line: String) -> bool {
        match self.lines.try_send(line) {
            Ok(()) => true,
            Err(_) => {
                self.dropped_lines.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }
}

struct Task {
    port: Port,
    baud: u32,
    reconnect_max: Duration,
    wake: Arc<Notify>,
    events: SyncSender<LinkEvent>,
    dropped: Arc<AtomicU64>,
}

/// An open line.
enum Stream {
    Serial(tokio_serial::SerialStream),
    Tcp(tokio::net::TcpStream),
}

impl Task {
    /// False when the app is gone.
    fn emit(&self, e: LinkEvent) -> bool {
        let ok = match self.events.try_send(e) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        };
        self.wake.notify_one();
        ok
    }

    async fn open(&self) -> std::io::Result<(Stream, String)> {
        match &self.port {
            Port::Serial(path) => {
                // a symlink (the simulated front seat's) is followed at every open, so a pty
                // made anew after a drop is found
                let real = std::fs::canonicalize(path)?;
                let s = open_serial(&real, self.baud)?;
                let what = if real.as_path() == path.as_path() {
                    format!("{} at {} baud", path.display(), self.baud)
                } else {
                    format!(
                        "{} ({}) at {} baud",
                        path.display(),
                        real.display(),
                        self.baud
                    )
                };
                Ok((Stream::Serial(s), what))
            }
            Port::Tcp(host, port) => {
                let s = tokio::net::TcpStream::connect((host.as_str(), *port)).await?;
                let _ = s.set_nodelay(true);
                Ok((Stream::Tcp(s), format!("tcp:{host}:{port}")))
            }
        }
    }

    async fn run(self, mut lines: mpsc::Receiver<String>) {
        let mut backoff = Duration::from_millis(100);
        let mut last_failure = String::new();
        loop {
            match self.open().await {
                Ok((stream, what)) => {
                    backoff = Duration::from_millis(100);
                    last_failure.clear();
                    if !self.emit(LinkEvent::Up(what)) {
                        return;
                    }
                    // lines queued while the line was down are old: not sent
                    while lines.try_recv().is_ok() {}
                    let why = match stream {
                        Stream::Serial(s) => self.serve(s, &mut lines).await,
                        Stream::Tcp(s) => self.serve(s, &mut lines).await,
                    };
                    match why {
                        Some(why) => {
                            if !self.emit(LinkEvent::Down(why)) {
                                return;
                            }
                        }
                        None => return,
                    }
                }
                Err(e) => {
                    let why = format!("cannot open {}: {e}", self.port);
                    // one event per distinct failure, not one per attempt
                    if why != last_failure {
                        if !self.emit(LinkEvent::Down(why.clone())) {
                            return;
                        }
                        last_failure = why;
                    }
                }
            }
            if lines.is_closed() {
                return;
            }
            tokio::time::sleep(backoff).await;
            backoff = (backoff * 2).min(self.reconnect_max);
        }
    }

    /// Reads and writes until the line fails (`Some(why)`) or the app is gone (`None`).
    async fn serve<S: AsyncRead + AsyncWrite + Unpin>(
        &self,
        stream: S,
        lines: &mut mpsc::Receiver<String>,
    ) -> Option<String> {
        let (mut rd, mut wr) = tokio::io::split(stream);
        let mut reader = LineReader::new();
        let mut buf = [0u8; 1024];
        loop {
            tokio::select! {
                r = rd.read(&mut buf) => match r {
                    Ok(0) => return Some("end of file on the line".into()),
                    Ok(n) => {
                        let mut input = &buf[..n];
                        while let Some(line) = reader.next_line(&mut input) {
                            let ev = match line {
                                Ok(l) => LinkEvent::Line(l.to_vec()),
                                Err(e) => LinkEvent::Rejected(e),
                            };
                            if !self.emit(ev) {
                                return None;
                            }
                        }
                    }
                    Err(e) => return Some(format!("read failed: {e}")),
                },
                l = lines.recv() => match l {
                    Some(l) => {
                        if let Err(e) = wr.write_all(l.as_bytes()).await {
                            return Some(format!("write failed: {e}"));
                        }
                    }
                    None => return None,
                },
            }
        }
    }
}
