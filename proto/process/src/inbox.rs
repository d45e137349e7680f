//! Bounded, fair inboxes: Zenoh delivers samples on its own threads; a process's loop takes them from an inbox
//! of at most `capacity` items and `budget_bytes` bytes. What does not fit is dropped and counted, never queued
//! without bound (a flood of large payloads would otherwise grow the process's memory until it dies).
//!
//! - **Each sender has its own share.** A sample's sender is the UAV its key names (`…/uav/<id>/…`; every other
//!   key is the sim's or the coordinator's, one sender). One sender holds at most a quarter of the inbox's items
//!   and bytes, and the loop takes one item of each sender in turn: a member flooding its own keys fills its own
//!   share and delays nobody else's messages. Within a share, drop-newest: what was queued first is handled first.
//! - **Membership changes never wait in a data queue.** A liveliness change is kept apart, one entry per token
//!   (the last state, and whether it went down meanwhile, so a restart is seen as a loss and a join), and handed
//!   out before any data. However many changes come, none is dropped and none takes a data slot.
//!
//! The owner folds the counts into its [`Refusals`](convcao_proto::Refusals) as `inbox:full`, `inbox:over_share`
//! and `inbox:oversize`.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::Notify;

/// The sender of every key that names no UAV.
const NO_UAV: u32 = u32::MAX;
/// Tokens followed at most (the run's agents; a run has at most 256 ids): more are dropped and counted.
const MAX_TOKENS: usize = 4096;

/// The UAV a key names, as the sender of its samples: the segment after `/uav/`, or [`NO_UAV`].
fn sender_of(key: &str) -> u32 {
    key.split_once("/uav/")
        .and_then(|(_, rest)| rest.split('/').next())
        .and_then(|id| id.parse().ok())
        .unwrap_or(NO_UAV)
}

/// How the owner turns a liveliness change (the token's key, whether it appeared) into one of its items.
type MakeAlive<T> = fn(String, bool) -> T;

/// A token's changes since the loop last took it.
#[derive(Debug, Clone, Copy)]
struct Token {
    /// It went away at least once (a loss to report, even if it is back).
    went: bool,
    up: bool,
}

struct State<T> {
    queues: BTreeMap<u32, VecDeque<(T, usize)>>,
    bytes_of: BTreeMap<u32, usize>,
    items: usize,
    bytes: usize,
    /// The sender served last: the next turn is the one after it.
    last: Option<u32>,
    tokens: BTreeMap<String, Token>,
    /// A loss already handed out whose comeback is still to give.
    comeback: Vec<String>,
}

struct Shared<T> {
    state: Mutex<State<T>>,
    ready: Notify,
    make_alive: Mutex<Option<MakeAlive<T>>>,
    capacity: usize,
    budget_bytes: usize,
    max_item_bytes: usize,
    full: AtomicU64,
    over_share: AtomicU64,
    oversize: AtomicU64,
}

impl<T> Shared<T> {
    fn share_items(&self) -> usize {
        (self.capacity / 4).max(1)
    }

    fn share_bytes(&self) -> usize {
        (self.budget_bytes / 4).max(self.max_item_bytes)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State<T>> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The receiving end, owned by the process's loop.
pub struct Inbox<T> {
    shared: Arc<Shared<T>>,
}

/// The sending end, cloned into each Zenoh callback.
pub struct InboxSender<T> {
    shared: Arc<Shared<T>>,
}

impl<T> Clone for InboxSender<T> {
    fn clone(&self) -> Self {
        Self { shared: self.shared.clone() }
    }
}

impl<T> InboxSender<T> {
    /// Queues `item` of `bytes` bytes that came on `key`, or drops and counts it. Returns whether it was queued.
    pub fn push(&self, key: &str, item: T, bytes: usize) -> bool {
        let s = &*self.shared;
        if bytes > s.max_item_bytes {
            self.push_oversize();
            return false;
        }
        let sender = sender_of(key);
        {
            let mut state = s.lock();
            let held_items = state.queues.get(&sender).map_or(0, VecDeque::len);
            let held_bytes = state.bytes_of.get(&sender).copied().unwrap_or(0);
            if held_items >= s.share_items() || held_bytes + bytes > s.share_bytes() {
                drop(state);
                warn_every(&s.over_share, "inbox: a sender is over its share, dropped its message");
                return false;
            }
            if state.items >= s.capacity || state.bytes + bytes > s.budget_bytes {
                drop(state);
                warn_every(&s.full, "inbox: full, dropped a message");
                return false;
            }
            state.items += 1;
            state.bytes += bytes;
            *state.bytes_of.entry(sender).or_default() += bytes;
            state.queues.entry(sender).or_default().push_back((item, bytes));
        }
        s.ready.notify_one();
        true
    }

    /// A liveliness token on `key` appeared (`up`) or went: kept apart from the data, never dropped.
    pub fn push_liveliness(&self, key: &str, up: bool, make: MakeAlive<T>) {
        let s = &*self.shared;
        *s.make_alive.lock().unwrap_or_else(|e| e.into_inner()) = Some(make);
        {
            let mut state = s.lock();
            let known = state.tokens.len();
            match state.tokens.get_mut(key) {
                Some(t) => {
                    t.went |= !up;
                    t.up = up;
                }
                None if known < MAX_TOKENS => {
                    state.tokens.insert(key.to_string(), Token { went: !up, up });
                }
                None => {
                    drop(state);
                    warn_every(&s.full, "inbox: too many liveliness tokens, dropped a change");
                    return;
                }
            }
        }
        s.ready.notify_one();
    }

    /// Counts a payload refused for its size before it was even copied.
    pub fn push_oversize(&self) {
        warn_every(&self.shared.oversize, "inbox: dropped an oversized payload");
    }

    /// The largest payload this inbox takes, bytes.
    pub fn max_item_bytes(&self) -> usize {
        self.shared.max_item_bytes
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
    /// At most `capacity` items and `budget_bytes` bytes queued, a quarter of each per sender; single payloads
    /// over `max_item_bytes` refused.
    pub fn new(capacity: usize, budget_bytes: usize, max_item_bytes: usize) -> Self {
        let shared = Shared {
            state: Mutex::new(State {
                queues: BTreeMap::new(),
                bytes_of: BTreeMap::new(),
                items: 0,
                bytes: 0,
                last: None,
                tokens: BTreeMap::new(),
                comeback: Vec::new(),
            }),
            ready: Notify::new(),
            make_alive: Mutex::new(None),
            capacity: capacity.max(1),
            budget_bytes,
            max_item_bytes,
            full: AtomicU64::new(0),
            over_share: AtomicU64::new(0),
            oversize: AtomicU64::new(0),
        };
        Self { shared: Arc::new(shared) }
    }

    pub fn sender(&self) -> InboxSender<T> {
        InboxSender { shared: self.shared.clone() }
    }

    /// The next item: a membership change first, then the next sender's oldest message in turn. Waits for one;
    /// `None` never (the inbox holds its own sending end), kept for the callers' `select!`.
    pub async fn recv(&mut self) -> Option<T> {
        loop {
            if let Some(item) = self.take() {
                return Some(item);
            }
            self.shared.ready.notified().await;
        }
    }

    fn take(&self) -> Option<T> {
        let s = &*self.shared;
        let make = *s.make_alive.lock().unwrap_or_else(|e| e.into_inner());
        let mut state = s.lock();
        if let Some(make) = make {
            if let Some(key) = state.comeback.pop() {
                return Some(make(key, true));
            }
            if let Some((key, token)) = state.tokens.pop_first() {
                if token.went && token.up {
                    // Gone and back since the last look: a loss, then a join.
                    state.comeback.push(key.clone());
                    return Some(make(key, false));
                }
                return Some(make(key, token.up));
            }
        }
        let after = state.last;
        let next = after
            .and_then(|l| l.checked_add(1))
            .and_then(|l| state.queues.range(l..).find(|(_, q)| !q.is_empty()).map(|(k, _)| *k))
            .or_else(|| state.queues.iter().find(|(_, q)| !q.is_empty()).map(|(k, _)| *k))?;
        let (item, bytes) = state.queues.get_mut(&next)?.pop_front()?;
        if state.queues.get(&next).is_some_and(VecDeque::is_empty) {
            state.queues.remove(&next);
        }
        state.items -= 1;
        state.bytes -= bytes;
        if let Some(b) = state.bytes_of.get_mut(&next) {
            *b -= bytes;
            if *b == 0 {
                state.bytes_of.remove(&next);
            }
        }
        state.last = Some(next);
        Some(item)
    }

    /// Moves the drop counts since the last call into `refusals`.
    pub fn drain_drops(&self, refusals: &mut convcao_proto::Refusals) {
        let s = &self.shared;
        for (counter, reason) in
            [(&s.full, "inbox:full"), (&s.over_share, "inbox:over_share"), (&s.oversize, "inbox:oversize")]
        {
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

    fn now<T>(inbox: &mut Inbox<T>) -> Option<T> {
        inbox.take()
    }

    #[tokio::test]
    async fn drops_what_does_not_fit_and_counts_it() {
        // 8 items and 300 bytes; a sender's share is 2 items and 75 bytes.
        let mut inbox = Inbox::<u32>::new(8, 300, 60);
        let tx = inbox.sender();
        let (a, b, c, d, e) = ("r/uav/1/x", "r/uav/2/x", "r/uav/3/x", "r/uav/4/x", "r/uav/5/x");
        assert!(tx.push(a, 1, 10));
        assert!(!tx.push(a, 2, 61), "over the item limit");
        assert!(tx.push(a, 3, 50));
        assert!(!tx.push(a, 4, 1), "over UAV 1's share of the items");
        assert!(tx.push(b, 5, 60) && tx.push(b, 6, 10));
        assert!(!tx.push(b, 7, 1), "over UAV 2's share");
        assert!(tx.push(c, 8, 60) && tx.push(c, 9, 10) && tx.push(d, 10, 60));
        assert!(!tx.push(e, 11, 50), "over the byte budget (310 > 300)");
        let mut refusals = convcao_proto::Refusals::default();
        inbox.drain_drops(&mut refusals);
        assert_eq!(refusals.counts.get("inbox:over_share"), Some(&2));
        assert_eq!(refusals.counts.get("inbox:full"), Some(&1));
        assert_eq!(refusals.counts.get("inbox:oversize"), Some(&1));
        // One of each sender in turn, each sender's own in order.
        let order: Vec<u32> = std::iter::from_fn(|| now(&mut inbox)).collect();
        assert_eq!(order, vec![1, 5, 8, 10, 3, 6, 9]);
        // Room again once the loop has taken what was queued.
        assert!(tx.push(a, 12, 60));
        assert_eq!(inbox.recv().await, Some(12));
        inbox.drain_drops(&mut refusals);
        assert_eq!(refusals.counts.get("inbox:full"), Some(&1), "drained counts are not counted twice");
    }

    #[tokio::test]
    async fn a_flooding_sender_delays_nobody_else() {
        let mut inbox = Inbox::<(u32, u32)>::new(64, 64 * 100, 100);
        let tx = inbox.sender();
        for i in 0..10_000 {
            tx.push("r/uav/1/detections", (1, i), 100);
        }
        for i in 0..3 {
            assert!(tx.push("r/uav/2/detections", (2, i), 100), "UAV 2's message {i} was dropped");
            assert!(tx.push("r/sim/tick", (0, i), 10), "the tick {i} was dropped");
        }
        let first: Vec<u32> = (0..9).map(|_| now(&mut inbox).unwrap().0).collect();
        assert_eq!(first, vec![1, 2, 0, 1, 2, 0, 1, 2, 0], "in turn, the flood's sender one message a turn");
    }

    #[tokio::test]
    async fn membership_changes_come_first_are_never_dropped_and_a_restart_is_a_loss_then_a_join() {
        #[derive(Debug, PartialEq)]
        enum E {
            Data(u32),
            Alive(String, bool),
        }
        let mut inbox = Inbox::<E>::new(4, 1000, 100);
        let tx = inbox.sender();
        for i in 0..4 {
            tx.push(&format!("r/uav/{i}/x"), E::Data(i), 1);
        }
        assert!(!tx.push("r/uav/9/x", E::Data(9), 1), "the data queue is full");
        let alive = |k: String, up| E::Alive(k, up);
        // Agent 7 restarts many times over while the data queue is full; agent 8 goes.
        for _ in 0..1000 {
            tx.push_liveliness("r/alive/agent/7", false, alive);
            tx.push_liveliness("r/alive/agent/7", true, alive);
        }
        tx.push_liveliness("r/alive/agent/8", true, alive);
        tx.push_liveliness("r/alive/agent/8", false, alive);
        tx.push_liveliness("r/alive/agent/5", true, alive);
        let got: Vec<E> = std::iter::from_fn(|| now(&mut inbox)).collect();
        let a = |k: &str, up| E::Alive(format!("r/alive/agent/{k}"), up);
        assert_eq!(
            got,
            vec![
                a("5", true),
                a("7", false),
                a("7", true),
                a("8", false),
                E::Data(0),
                E::Data(1),
                E::Data(2),
                E::Data(3)
            ]
        );
    }

    #[test]
    fn the_sender_is_the_uav_its_key_names() {
        assert_eq!(sender_of("convcao/r/uav/12/detections"), 12);
        assert_eq!(sender_of("convcao/r/sim/uav/3/frame"), 3);
        assert_eq!(sender_of("convcao/r/sim/tick"), NO_UAV);
        assert_eq!(sender_of("convcao/r/uav/x/detections"), NO_UAV);
    }
}
