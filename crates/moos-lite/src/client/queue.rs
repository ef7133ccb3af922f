//! A bounded FIFO that drops its oldest entry when full (and counts the drops), with a wake-up
//! for one consumer. Entries marked as protected (subscriptions in the outbox, connection
//! events in the inbox) are passed over while an unprotected one can go instead. libMOOS bounds its inbox and outbox at 2048 (PROTOCOL.md §9); it purges the
//! whole inbox and half the outbox when they overflow, here only the oldest entry goes.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use tokio::sync::Notify;

#[derive(Debug)]
pub struct DropOldest<T> {
    items: Mutex<VecDeque<T>>,
    limit: usize,
    protect: fn(&T) -> bool,
    dropped: AtomicU64,
    closed: AtomicBool,
    wake: Notify,
}

impl<T> DropOldest<T> {
    #[cfg(test)]
    pub fn new(limit: usize) -> Self {
        Self::with_protected(limit, |_| false)
    }

    /// A queue that drops the oldest entry `protect` does not hold dear, or if all are, the
    /// oldest one.
    pub fn with_protected(limit: usize, protect: fn(&T) -> bool) -> Self {
        DropOldest {
            items: Mutex::new(VecDeque::new()),
            limit: limit.max(1),
            protect,
            dropped: AtomicU64::new(0),
            closed: AtomicBool::new(false),
            wake: Notify::new(),
        }
    }

    /// Appends `item`; when full the oldest entry is dropped. Returns false if it dropped one.
    pub fn push(&self, item: T) -> bool {
        let mut q = self.lock();
        let mut kept_all = true;
        while q.len() >= self.limit {
            self.drop_one(&mut q);
            kept_all = false;
        }
        q.push_back(item);
        drop(q);
        self.wake.notify_one();
        kept_all
    }

    /// Appends every item in order under one lock and with one wake-up (a packet's mail);
    /// when full the oldest entries are dropped. Returns false if it dropped any.
    pub fn push_many(&self, items: impl IntoIterator<Item = T>) -> bool {
        let mut q = self.lock();
        let before = q.len();
        let mut kept_all = true;
        for item in items {
            while q.len() >= self.limit {
                self.drop_one(&mut q);
                kept_all = false;
            }
            q.push_back(item);
        }
        let pushed = q.len() != before || !kept_all;
        drop(q);
        if pushed {
            self.wake.notify_one();
        }
        kept_all
    }

    /// Moves up to `max` of the oldest entries to the end of `out`, under one lock.
    pub fn drain_up_to(&self, out: &mut Vec<T>, max: usize) {
        let mut q = self.lock();
        let n = q.len().min(max);
        out.extend(q.drain(..n));
    }

    /// Runs `f` on the queue under its lock (for edits such as a reconnect's rebuild). The
    /// limit is enforced afterwards by dropping from the front.
    pub fn edit<R>(&self, f: impl FnOnce(&mut VecDeque<T>) -> R) -> R {
        let mut q = self.lock();
        let r = f(&mut q);
        while q.len() > self.limit {
            self.drop_one(&mut q);
        }
        let nonempty = !q.is_empty();
        drop(q);
        if nonempty {
            self.wake.notify_one();
        }
        r
    }

    /// Keeps only the entries `keep` accepts, then puts `front` ahead of them. If that would
    /// pass the limit, the oldest kept entries are dropped (counted), never `front`.
    pub fn replace_front(&self, keep: impl Fn(&T) -> bool, front: Vec<T>) {
        let mut q = self.lock();
        q.retain(|x| keep(x));
        while !q.is_empty() && q.len() + front.len() > self.limit {
            q.pop_front();
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        for x in front.into_iter().rev() {
            q.push_front(x);
        }
        let nonempty = !q.is_empty();
        drop(q);
        if nonempty {
            self.wake.notify_one();
        }
    }

    pub fn pop(&self) -> Option<T> {
        self.lock().pop_front()
    }

    /// Moves everything queued to the end of `out`, oldest first; both keep their buffers.
    pub fn drain_into(&self, out: &mut Vec<T>) {
        out.extend(self.lock().drain(..));
    }

    pub fn len(&self) -> usize {
        self.lock().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    pub fn close(&self) {
        self.closed.store(true, Ordering::Release);
        self.wake.notify_one();
    }

    pub fn is_closed(&self) -> bool {
        self.closed.load(Ordering::Acquire)
    }

    /// Waits until something was pushed (or the queue closed) since the last wait. The
    /// permit of `Notify::notify_one` means a push between check and wait is not missed.
    pub async fn pushed(&self) {
        self.wake.notified().await
    }

    /// Waits for the next entry; `None` once closed and empty.
    pub async fn recv(&self) -> Option<T> {
        loop {
            if let Some(x) = self.pop() {
                return Some(x);
            }
            if self.is_closed() {
                return None;
            }
            self.pushed().await;
        }
    }

    fn drop_one(&self, q: &mut VecDeque<T>) {
        let at = q.iter().position(|x| !(self.protect)(x)).unwrap_or(0);
        q.remove(at);
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, VecDeque<T>> {
        self.items.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_many_keeps_order_drops_oldest_and_drains_in_order() {
        let q = DropOldest::new(4);
        assert!(q.push_many([1, 2, 3]));
        assert!(!q.push_many([4, 5, 6]));
        assert_eq!(q.dropped(), 2);
        let mut out = Vec::new();
        q.drain_up_to(&mut out, 3);
        assert_eq!(out, [3, 4, 5]);
        q.drain_up_to(&mut out, 10);
        assert_eq!(out, [3, 4, 5, 6]);
        assert!(q.is_empty());
    }

    #[test]
    fn drops_oldest_and_counts() {
        let q = DropOldest::new(3);
        for i in 0..5 {
            q.push(i);
        }
        assert_eq!(q.dropped(), 2);
        let mut out = vec![];
        q.drain_into(&mut out);
        assert_eq!(out, vec![2, 3, 4]);
        assert!(q.is_empty());
    }

    #[test]
    fn protected_entries_are_passed_over() {
        let q = DropOldest::with_protected(3, |x: &i32| *x < 0);
        for i in [-1, 1, -2, 2, 3] {
            q.push(i);
        }
        let mut out = vec![];
        q.drain_into(&mut out);
        assert_eq!(out, vec![-1, -2, 3]);
        // All protected: the oldest goes anyway, the bound holds.
        for i in [-1, -2, -3, -4] {
            q.push(i);
        }
        assert_eq!(q.len(), 3);
        assert_eq!(q.pop(), Some(-2));
    }

    #[test]
    fn replace_front_keeps_the_new_front_within_the_limit() {
        let q = DropOldest::new(4);
        for i in [1, 2, 3, 10, 4] {
            q.push(i);
        }
        q.replace_front(|x| *x < 10, vec![100, 101]);
        let mut out = vec![];
        q.drain_into(&mut out);
        assert_eq!(out, vec![100, 101, 3, 4]);
        // 1 went when 4 was pushed, 2 to make room; 10 was not kept, which is no drop.
        assert_eq!(q.dropped(), 2);
    }

    #[tokio::test]
    async fn recv_wakes_on_push_and_ends_on_close() {
        let q = std::sync::Arc::new(DropOldest::new(8));
        let q2 = q.clone();
        let t = tokio::spawn(async move {
            let mut got = vec![];
            while let Some(x) = q2.recv().await {
                got.push(x);
            }
            got
        });
        q.push(1);
        tokio::task::yield_now().await;
        q.push(2);
        q.close();
        assert_eq!(t.await.unwrap(), vec![1, 2]);
    }
}
