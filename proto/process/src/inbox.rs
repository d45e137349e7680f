//! Bounded inboxes: Zenoh delivers samples on its own threads; a process's loop takes them from an inbox of
//! at most `capacity` items and `budget_bytes` bytes. What does not fit is dropped and counted, never queued
//! without bound (a flood of large payloads would otherwise grow the process's memory until it dies).
//!
//! Drop-newest: a full inbox refuses the arriving item, so what was queued first is handled first. The owner
//! folds the counts into its [`Refusals`](convcao_proto::Refusals) as `inbox:full` and `inbox:oversize`.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use tokio::sync::mpsc;

#[derive(Debug, Default)]
struct Shared {
    bytes: AtomicUsize,
    full: AtomicU64,
    oversize: AtomicU64,
}

/// The receiving end, owned by the process's loop.
pub struct Inbox<T> {
    rx: mpsc::Receiver<(T, usize)>,
    tx: InboxSender<T>,
}

/// The sending end, cloned into each Zenoh callback.
pub struct InboxSender<T> {
    tx: mpsc::Sender<(T, usize)>,
    shared: Arc<Shared>,
    budget_bytes: usize,
    max_item_bytes: usize,
}

impl<T> Clone for InboxSender<T> {
    fn clone(&self) -> Self {
        Self {
            tx: self.tx.clone(),
            shared: self.shared.clone(),
            budget_bytes: self.budget_bytes,
            max_item_bytes: self.max_item_bytes,
        }
    }
}

impl<T> InboxSender<T> {
    /// Queues `item` of `bytes` bytes, or drops and counts it. Returns whether it was queued.
    pub fn push(&self, item: T, bytes: usize) -> bool {
        let s = &self.shared;
        if bytes > self.max_item_bytes {
            self.push_oversize();
            return false;
        }
        if s.bytes.fetch_add(bytes, Ordering::AcqRel) + bytes > self.budget_bytes {
            s.bytes.fetch_sub(bytes, Ordering::AcqRel);
            warn_every(&s.full, "inbox: full, dropped a message");
            return false;
        }
        match self.tx.try_send((item, bytes)) {
            Ok(()) => true,
            Err(_) => {
                s.bytes.fetch_sub(bytes, Ordering::AcqRel);
                warn_every(&s.full, "inbox: full, dropped a message");
                false
            }
        }
    }

    /// Counts a payload refused for its size before it was even copied.
    pub fn push_oversize(&self) {
        warn_every(&self.shared.oversize, "inbox: dropped an oversized payload");
    }

    /// The largest payload this inbox takes, bytes.
    pub fn max_item_bytes(&self) -> usize {
        self.max_item_bytes
    }
}

/// Counts, and logs the first drop and every 1000th after it (a flood must not flood the log too).
fn warn_every(counter: &AtomicU64, what: &str) {
    let n = counter.fetch_add(1, Ordering::Relaxed);
    if n.is_multiple_of(1000) {
        tracing::warn!(dropped = n + 1, "{what}");
    }
}

impl<T> Inbox<T> {
    /// At most `capacity` items and `budget_bytes` bytes queued; single payloads over `max_item_bytes` refused.
    pub fn new(capacity: usize, budget_bytes: usize, max_item_bytes: usize) -> Self {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        let tx = InboxSender { tx, shared: Arc::default(), budget_bytes, max_item_bytes };
        Self { rx, tx }
    }

    pub fn sender(&self) -> InboxSender<T> {
        self.tx.clone()
    }

    /// The next item; `None` only if every sender is gone (never while the inbox itself holds one).
    pub async fn recv(&mut self) -> Option<T> {
        let (item, bytes) = self.rx.recv().await?;
        self.tx.shared.bytes.fetch_sub(bytes, Ordering::AcqRel);
        Some(item)
    }

    /// Moves the drop counts since the last call into `refusals`.
    pub fn drain_drops(&self, refusals: &mut convcao_proto::Refusals) {
        for (counter, reason) in [(&self.tx.shared.full, "inbox:full"), (&self.tx.shared.oversize, "inbox:oversize")] {
            let n = counter.swap(0, Ordering::Relaxed);
            if n > 0 {
                *refusals.counts.entry(reason.to_string()).or_default() += n;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn drops_what_does_not_fit_and_counts_it() {
        let mut inbox = Inbox::<u32>::new(2, 100, 60);
        let tx = inbox.sender();
        assert!(tx.push(1, 10));
        assert!(!tx.push(2, 61), "over the item limit");
        assert!(tx.push(3, 50));
        assert!(!tx.push(4, 50), "over the byte budget (110 > 100)");
        assert!(!tx.push(5, 1), "over the item capacity");
        let mut refusals = convcao_proto::Refusals::default();
        inbox.drain_drops(&mut refusals);
        assert_eq!(refusals.counts.get("inbox:full"), Some(&2));
        assert_eq!(refusals.counts.get("inbox:oversize"), Some(&1));
        assert_eq!(inbox.recv().await, Some(1));
        assert_eq!(inbox.recv().await, Some(3));
        // Room again once the loop has taken what was queued.
        assert!(tx.push(6, 60));
        assert_eq!(inbox.recv().await, Some(6));
        inbox.drain_drops(&mut refusals);
        assert_eq!(refusals.counts.get("inbox:full"), Some(&2), "drained counts are not counted twice");
    }
}
