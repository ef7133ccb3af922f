//! The writer on its own thread behind a bounded queue: the bus side never waits for the disk.
//! Messages travel in batches (one per mail delivery: one hand-off and one wake-up for many
//! messages), and the queue is bounded in messages: what would pass the bound is dropped and
//! counted. The thread flushes a chunk at least every `flush_period`, so a crash loses at most
//! about that much.
//!
//! The disk: the thread starts a new file once the current one reaches `rotate_bytes`, and
//! keeps the folder within its [`DiskBudget`] (checked every second, deleting the oldest closed
//! logs). When a write fails (a full disk) it closes the file as far as it got and goes on
//! taking the queue, counting every message it cannot write; when the free space is under the
//! budget's floor with no closed log left to delete, it closes the file and does the same. Once
//! there is room again it opens a new file and writes on. The bus side never notices.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use moos_lite::wire::Message;

use crate::disk::{DiskBudget, free_bytes};
use crate::writer::{LayoutOptions, LogWriter, RunInfo, WriteError, WriteStats};

/// How often the thread checks the folder's budget, and whether it can write again.
pub const BUDGET_PERIOD: Duration = Duration::from_secs(1);
/// Free bytes the file system needs before a new file is opened after a failed write (a file
/// opened on a full disk would only fail again).
pub const RESUME_FREE: u64 = 1 << 20;

enum Item {
    /// Messages with their receive times (Unix ns).
    Moos(Vec<(Message, u64)>),
    Log {
        ns: u64,
        level: u8,
        name: String,
        text: String,
    },
}

impl Item {
    fn len(&self) -> usize {
        match self {
            Item::Moos(b) => b.len(),
            Item::Log { .. } => 1,
        }
    }
}

/// Counters shared between the bus side and the writer thread.
#[derive(Debug, Default)]
pub struct SinkCounters {
    pub queued: AtomicU64,
    pub dropped: AtomicU64,
    pub written: AtomicU64,
    pub flushes: AtomicU64,
    /// Bytes of the current file as last flushed.
    pub bytes: AtomicU64,
    /// 1 while the thread is not writing: a write failed (a full disk), or the free space is
    /// under the floor. `reason` says which.
    pub failed: AtomicU64,
    /// Messages that reached the thread and could not be written.
    pub unwritten: AtomicU64,
    /// Files opened (the first included), and closed logs deleted for the budget.
    pub files: AtomicU64,
    pub deleted: AtomicU64,
    /// Free bytes on the logs' file system at the last check (u64::MAX: not checked).
    pub free: AtomicU64,
    /// The file being written (the last one, while not writing).
    pub current: Mutex<PathBuf>,
    /// Why the thread is not writing, or last stopped.
    pub reason: Mutex<String>,
}

impl SinkCounters {
    fn set_reason(&self, why: String) {
        *self.reason.lock().unwrap_or_else(|e| e.into_inner()) = why;
    }

    /// Why the thread is not writing (empty while it writes).
    pub fn reason(&self) -> String {
        if self.failed.load(Ordering::Relaxed) == 0 {
            return String::new();
        }
        self.reason
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    pub fn current(&self) -> PathBuf {
        self.current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
}

/// The name of the next file, on the writer thread (rotation, or a new file after a failure).
#[derive(Clone)]
pub struct NextPath(pub Arc<dyn Fn() -> PathBuf + Send + Sync>);

impl std::fmt::Debug for NextPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("NextPath")
    }
}

/// The bus side of the writer thread.
pub struct Sink {
    tx: Option<Sender<Item>>,
    /// Messages queued and not yet taken by the writer thread (the bound is `limit`).
    waiting: Arc<AtomicUsize>,
    limit: usize,
    thread: Option<JoinHandle<WriteStats>>,
    counters: Arc<SinkCounters>,
}

/// Options of the writer thread.
#[derive(Debug, Clone)]
pub struct SinkOptions {
    /// Messages the queue holds before it drops.
    pub queue: usize,
    pub flush_period: Duration,
    pub layout: LayoutOptions,
    /// A new file once the current one has this many bytes (0: never).
    pub rotate_bytes: u64,
    /// The logs' folder's limits (None: none).
    pub budget: Option<DiskBudget>,
    /// The next file's name (None: the first file's with `_2`, `_3`... before its extension).
    pub next_path: Option<NextPath>,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            queue: 65_536,
            flush_period: Duration::from_millis(500),
            layout: LayoutOptions::default(),
            rotate_bytes: 0,
            budget: None,
            next_path: None,
        }
    }
}

/// A file's size as the writer thread last flushed it.
fn file_len(path: &Path) -> u64 {
    std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)
}

type FileWriter = LogWriter<BufWriter<File>>;

fn open(path: &Path, run: &RunInfo, layout: &LayoutOptions) -> Result<FileWriter, WriteError> {
    let file = BufWriter::with_capacity(1 << 16, File::create(path)?);
    LogWriter::new(file, run, layout.clone())
}

impl Sink {
    /// Creates the file and starts the thread.
    pub fn create(path: PathBuf, run: &RunInfo, opts: SinkOptions) -> Result<Sink, WriteError> {
        let writer = open(&path, run, &opts.layout)?;
        let limit = opts.queue.max(1);
        // The bound is `waiting`, in messages, reserved before each hand-off: the channel itself
        // is a list that grows with what waits, not an array of `limit` slots made up front
        // (65 536 slots were 4.7 MB of the logger's memory whatever the bus's rate).
        let (tx, rx) = channel();
        let counters = Arc::new(SinkCounters {
            current: Mutex::new(path.clone()),
            free: AtomicU64::new(u64::MAX),
            files: AtomicU64::new(1),
            ..Default::default()
        });
        let waiting = Arc::new(AtomicUsize::new(0));
        let next = opts.next_path.clone().unwrap_or_else(|| {
            let first = path.clone();
            NextPath(Arc::new(move || {
                let dir = first.parent().unwrap_or(Path::new("."));
                let name = first
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                crate::disk::fresh_path(dir, &name)
            }))
        });
        let thread = WriterThread {
            w: Some(writer),
            path,
            rx,
            c: counters.clone(),
            waiting: waiting.clone(),
            run: run.clone(),
            opts,
            next,
            stats: WriteStats::default(),
        };
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || thread.run())?;
        Ok(Sink {
            tx: Some(tx),
            waiting,
            limit,
            thread: Some(thread),
            counters,
        })
    }

    /// The file being written (the last one, while the thread cannot write).
    pub fn path(&self) -> PathBuf {
        self.counters.current()
    }

    pub fn counters(&self) -> &SinkCounters {
        &self.counters
    }

    fn offer(&self, item: Item, n: usize) -> bool {
        let Some(tx) = &self.tx else { return false };
        match tx.send(item) {
            Ok(()) => {
                self.counters.queued.fetch_add(n as u64, Ordering::Relaxed);
                true
            }
            Err(_) => {
                self.waiting.fetch_sub(n, Ordering::Relaxed);
                self.counters.dropped.fetch_add(n as u64, Ordering::Relaxed);
                false
            }
        }
    }

    /// Room for up to `n` more messages: reserves and returns how many fit.
    fn reserve(&self, n: usize) -> usize {
        let mut have = self.waiting.load(Ordering::Relaxed);
        loop {
            let take = n.min(self.limit.saturating_sub(have));
            match self.waiting.compare_exchange_weak(
                have,
                have + take,
                Ordering::Relaxed,
                Ordering::Relaxed,
            ) {
                Ok(_) => return take,
                Err(now) => have = now,
            }
        }
    }

    /// Queues a message received at `log_ns`; false (and counted) if the queue was full.
    pub fn push(&self, m: Message, log_ns: u64) -> bool {
        self.push_batch(vec![(m, log_ns)]) == 1
    }

    /// Queues messages with their receive times (Unix ns), in order, as one hand-off. Those that
    /// would pass the queue's bound (the newest) are dropped and counted; returns how many were
    /// queued.
    pub fn push_batch(&self, mut batch: Vec<(Message, u64)>) -> usize {
        if batch.is_empty() {
            return 0;
        }
        let fit = self.reserve(batch.len());
        let lost = batch.len() - fit;
        if lost > 0 {
            self.counters
                .dropped
                .fetch_add(lost as u64, Ordering::Relaxed);
            batch.truncate(fit);
        }
        if fit == 0 || !self.offer(Item::Moos(batch), fit) {
            return 0;
        }
        fit
    }

    /// Queues a `/log` entry.
    pub fn log(&self, ns: u64, level: u8, name: &str, text: &str) -> bool {
        if self.reserve(1) == 0 {
            self.counters.dropped.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        let item = Item::Log {
            ns,
            level,
            name: name.to_string(),
            text: text.to_string(),
        };
        self.offer(item, 1)
    }

    /// Drains the queue, writes the summary and closes the file. The figures are those of
    /// every file it wrote; what could not be written is in [`SinkCounters::unwritten`].
    pub fn finish(mut self) -> Result<WriteStats, WriteError> {
        self.tx.take();
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| WriteError::Io(std::io::Error::other("writer thread panicked"))),
            None => Ok(WriteStats::default()),
        }
    }
}

impl Drop for Sink {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The writer thread's state: the file being written (None while it cannot write).
struct WriterThread {
    w: Option<FileWriter>,
    path: PathBuf,
    rx: Receiver<Item>,
    c: Arc<SinkCounters>,
    waiting: Arc<AtomicUsize>,
    run: RunInfo,
    opts: SinkOptions,
    next: NextPath,
    stats: WriteStats,
}

impl WriterThread {
    fn run(mut self) -> WriteStats {
        let period = self.opts.flush_period;
        let mut last_flush = Instant::now();
        let mut last_check: Option<Instant> = None;
        let mut dirty = false;
        loop {
            let wait = period.saturating_sub(last_flush.elapsed());
            match self.rx.recv_timeout(wait) {
                Ok(item) => {
                    let n = item.len();
                    self.waiting.fetch_sub(n, Ordering::Relaxed);
                    match self.write(&item) {
                        Some(Ok(())) => {
                            self.c.written.fetch_add(n as u64, Ordering::Relaxed);
                            dirty = true;
                        }
                        Some(Err(e)) => {
                            self.c.unwritten.fetch_add(n as u64, Ordering::Relaxed);
                            self.stop_writing(format!("cannot write {}: {e}", self.path.display()));
                        }
                        None => {
                            self.c.unwritten.fetch_add(n as u64, Ordering::Relaxed);
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if last_flush.elapsed() >= period {
                if dirty && let Some(w) = &mut self.w {
                    match w.flush() {
                        Ok(()) => {
                            self.c.flushes.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(e) => {
                            self.stop_writing(format!("cannot write {}: {e}", self.path.display()))
                        }
                    }
                    self.c.bytes.store(file_len(&self.path), Ordering::Relaxed);
                    dirty = false;
                }
                if self.w.is_some()
                    && self.opts.rotate_bytes > 0
                    && file_len(&self.path) >= self.opts.rotate_bytes
                {
                    self.close();
                    self.open_next("rotated");
                }
                last_flush = Instant::now();
            }
            if last_check.is_none_or(|t| t.elapsed() >= BUDGET_PERIOD) {
                last_check = Some(Instant::now());
                self.check_disk();
            }
        }
        self.close();
        self.stats
    }

    /// Writes an item to the current file (None: no file to write to).
    fn write(&mut self, item: &Item) -> Option<Result<(), WriteError>> {
        let w = self.w.as_mut()?;
        Some(match item {
            Item::Moos(batch) => batch.iter().try_for_each(|(m, ns)| w.write_moos(m, *ns)),
            Item::Log {
                ns,
                level,
                name,
                text,
            } => w.write_log(*ns, *level, name, text),
        })
    }

    /// Closes the current file, keeping its figures (a file that fails to close is left as far
    /// as it got: `moos-mcap recover` reads it).
    fn close(&mut self) {
        if let Some(w) = self.w.take() {
            match w.finish() {
                Ok(st) => {
                    self.stats.messages += st.messages;
                    self.stats.derived += st.derived;
                    self.stats.channels = self.stats.channels.max(st.channels);
                }
                Err(e) => tracing::warn!("{}: closed as far as it got: {e}", self.path.display()),
            }
            self.c.bytes.store(file_len(&self.path), Ordering::Relaxed);
        }
    }

    fn stop_writing(&mut self, why: String) {
        self.close();
        if self.c.failed.swap(1, Ordering::Relaxed) == 0 {
            tracing::error!("{why}: the log stops until there is room (messages counted)");
        }
        self.c.set_reason(why);
    }

    /// Opens the next file; on failure the thread stays without one.
    fn open_next(&mut self, why: &str) {
        let path = (self.next.0)();
        match open(&path, &self.run, &self.opts.layout) {
            Ok(w) => {
                tracing::info!("{why}: logging to {}", path.display());
                self.w = Some(w);
                self.path = path.clone();
                *self.c.current.lock().unwrap_or_else(|e| e.into_inner()) = path;
                self.c.files.fetch_add(1, Ordering::Relaxed);
                self.c.failed.store(0, Ordering::Relaxed);
            }
            Err(e) => self.stop_writing(format!("cannot create {}: {e}", path.display())),
        }
    }

    /// The budget (deletions, the floor) and, while not writing, whether it can write again.
    fn check_disk(&mut self) {
        let dir = self
            .path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        let mut free = free_bytes(&dir).ok();
        if let Some(b) = &self.opts.budget {
            let e = b.enforce(&self.path);
            for p in &e.deleted {
                tracing::info!("deleted {} (the logs' budget)", p.display());
            }
            self.c
                .deleted
                .fetch_add(e.deleted.len() as u64, Ordering::Relaxed);
            free = e.free;
            let under_floor = b.min_free > 0 && free.is_some_and(|f| f < b.min_free);
            if under_floor && self.w.is_some() {
                self.stop_writing(format!(
                    "{:.1} MB free on the logs' file system, under min_free_space ({:.1} MB), and no closed log left to delete",
                    free.unwrap_or(0) as f64 / 1e6,
                    b.min_free as f64 / 1e6
                ));
            }
        }
        self.c
            .free
            .store(free.unwrap_or(u64::MAX), Ordering::Relaxed);
        if self.w.is_none() {
            let floor = self
                .opts
                .budget
                .as_ref()
                .map_or(0, |b| b.min_free)
                .max(RESUME_FREE);
            if free.is_some_and(|f| f >= floor) {
                self.open_next("room again");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytes::Bytes;

    fn sink(name: &str, queue: usize) -> (Sink, scratch::Scratch) {
        let dir = scratch::Scratch::new(&format!("sink-{name}"));
        let path = dir.join("t.mcap");
        let opts = SinkOptions {
            queue,
            ..Default::default()
        };
        (
            Sink::create(path.clone(), &RunInfo::default(), opts).unwrap(),
            dir,
        )
    }

    fn batch(n: usize) -> Vec<(Message, u64)> {
        (0..n)
            .map(|i| {
                let m = Message::notify(Bytes::from_static(b"X"), i as f64, 1.0e9);
                (m, 1_000 + i as u64)
            })
            .collect()
    }

    #[test]
    fn a_batch_beyond_the_bound_keeps_the_oldest_and_counts_the_rest() {
        let (s, _dir) = sink("bound", 10);
        assert_eq!(s.push_batch(batch(25)), 10);
        assert_eq!(s.counters().dropped.load(Ordering::Relaxed), 15);
        let st = s.finish().unwrap();
        assert_eq!(st.messages, 10);
    }

    #[test]
    fn single_pushes_up_to_the_bound_are_all_kept() {
        // the hand-off channel must not fill before the bound in messages does
        let (s, _dir) = sink("singles", 20_000);
        let mut kept = 0;
        for (m, ns) in batch(20_000) {
            kept += s.push(m, ns) as usize;
        }
        assert_eq!(kept, 20_000);
        assert_eq!(s.counters().dropped.load(Ordering::Relaxed), 0);
        assert_eq!(s.finish().unwrap().messages, 20_000);
    }
}
