//! The writer on its own thread behind a bounded queue: the bus side never waits for the disk.
//! Messages travel in batches (one per mail delivery: one hand-off and one wake-up for many
//! messages), and the queue is bounded in messages: what would pass the bound is dropped and
//! counted. The thread flushes a chunk at least every `flush_period`, so a crash loses at most
//! about that much.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use moos_lite::wire::Message;

use crate::writer::{LayoutOptions, LogWriter, RunInfo, WriteError, WriteStats};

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

/// Counters shared between the bus side and the writer thread.
#[derive(Debug, Default)]
pub struct SinkCounters {
    pub queued: AtomicU64,
    pub dropped: AtomicU64,
    pub written: AtomicU64,
    pub flushes: AtomicU64,
    pub bytes: AtomicU64,
    /// Set when the writer failed (the file is then closed as far as it got).
    pub failed: AtomicU64,
}

/// The bus side of the writer thread.
pub struct Sink {
    tx: Option<SyncSender<Item>>,
    /// Messages queued and not yet taken by the writer thread (the bound is `limit`).
    waiting: Arc<AtomicUsize>,
    limit: usize,
    thread: Option<JoinHandle<Result<WriteStats, WriteError>>>,
    counters: Arc<SinkCounters>,
    path: PathBuf,
}

/// Options of the writer thread.
#[derive(Debug, Clone)]
pub struct SinkOptions {
    /// Messages the queue holds before it drops.
    pub queue: usize,
    pub flush_period: Duration,
    pub layout: LayoutOptions,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            queue: 65_536,
            flush_period: Duration::from_millis(500),
            layout: LayoutOptions::default(),
        }
    }
}

/// A file's size as the writer thread last flushed it.
fn file_len(path: &std::path::Path) -> u64 {
    std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)
}

impl Sink {
    /// Creates the file and starts the thread.
    pub fn create(path: PathBuf, run: &RunInfo, opts: SinkOptions) -> Result<Sink, WriteError> {
        let file = BufWriter::with_capacity(1 << 16, File::create(&path)?);
        let writer = LogWriter::new(file, run, opts.layout.clone())?;
        let limit = opts.queue.max(1);
        // every item holds at least one message, so the channel never fills before the count
        let (tx, rx) = sync_channel(limit);
        let counters = Arc::new(SinkCounters::default());
        let waiting = Arc::new(AtomicUsize::new(0));
        let (c, w) = (counters.clone(), waiting.clone());
        let p = path.clone();
        let period = opts.flush_period;
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || run_writer(writer, rx, c, w, period, p))?;
        Ok(Sink {
            tx: Some(tx),
            waiting,
            limit,
            thread: Some(thread),
            counters,
            path,
        })
    }

    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    pub fn counters(&self) -> &SinkCounters {
        &self.counters
    }

    fn offer(&self, item: Item, n: usize) -> bool {
        let Some(tx) = &self.tx else { return false };
        match tx.try_send(item) {
            Ok(()) => {
                self.counters.queued.fetch_add(n as u64, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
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

    /// Drains the queue, writes the summary and closes the file.
    pub fn finish(mut self) -> Result<WriteStats, WriteError> {
        self.tx.take();
        match self.thread.take() {
            Some(t) => t.join().unwrap_or_else(|_| {
                Err(WriteError::Io(std::io::Error::other(
                    "writer thread panicked",
                )))
            }),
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

fn run_writer(
    mut w: LogWriter<BufWriter<File>>,
    rx: Receiver<Item>,
    c: Arc<SinkCounters>,
    waiting: Arc<AtomicUsize>,
    period: Duration,
    path: PathBuf,
) -> Result<WriteStats, WriteError> {
    let mut last_flush = Instant::now();
    let mut dirty = false;
    let r = (|| {
        loop {
            let wait = period.saturating_sub(last_flush.elapsed());
            match rx.recv_timeout(wait) {
                Ok(item) => {
                    let n = match item {
                        Item::Moos(batch) => {
                            let n = batch.len();
                            waiting.fetch_sub(n, Ordering::Relaxed);
                            for (m, ns) in &batch {
                                w.write_moos(m, *ns)?;
                            }
                            n
                        }
                        Item::Log {
                            ns,
                            level,
                            name,
                            text,
                        } => {
                            waiting.fetch_sub(1, Ordering::Relaxed);
                            w.write_log(ns, level, &name, &text)?;
                            1
                        }
                    };
                    c.written.fetch_add(n as u64, Ordering::Relaxed);
                    dirty = true;
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Ok(()),
            }
            if last_flush.elapsed() >= period {
                if dirty {
                    w.flush()?;
                    c.flushes.fetch_add(1, Ordering::Relaxed);
                    c.bytes.store(file_len(&path), Ordering::Relaxed);
                    dirty = false;
                }
                last_flush = Instant::now();
            }
        }
    })();
    if let Err(e) = r {
        c.failed.store(1, Ordering::Relaxed);
        tracing::error!("cannot write {}: {e}", path.display());
        return Err(e);
    }
    let stats = w.finish()?;
    c.bytes.store(file_len(&path), Ordering::Relaxed);
    Ok(stats)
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
