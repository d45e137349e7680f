//! Counting what a process refuses: every message that does not decode, does not validate, or does not fit
//! the key it came on is counted under `"<what>:<reason>"` (for example `"detections:bad_magic"`), the counters
//! every process reports, and logged with its reason — at most once per [`LOG_EVERY`] for each reason, with how
//! many went unlogged since, so that a flood of junk cannot fill the disk through the log.

use crate::codec::{DecodeError, Message, decode};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The shortest time between two log lines of one reason.
pub const LOG_EVERY: Duration = Duration::from_secs(1);

/// When each reason was last logged in this process, and how many of it went unlogged since.
static LOGGED: Mutex<BTreeMap<String, (Instant, u64)>> = Mutex::new(BTreeMap::new());

/// Whether a refusal of `label` is logged now (`Some(unlogged since the last line)`), or only counted.
fn log_now(label: &str, now: Instant) -> Option<u64> {
    let mut logged = LOGGED.lock().unwrap_or_else(|e| e.into_inner());
    match logged.get_mut(label) {
        Some((at, skipped)) if now.duration_since(*at) < LOG_EVERY => {
            *skipped += 1;
            None
        }
        Some((at, skipped)) => {
            *at = now;
            Some(std::mem::take(skipped))
        }
        None => {
            // The labels are a fixed set of kinds and reasons; the bound is for safety only.
            if logged.len() < 4096 {
                logged.insert(label.to_string(), (now, 0));
            }
            Some(0)
        }
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Refusals {
    pub counts: BTreeMap<String, u64>,
}

impl Refusals {
    /// Counts one refusal, and logs it unless its reason was logged less than [`LOG_EVERY`] ago.
    pub fn refuse(&mut self, what: &str, key: &str, reason: &str) {
        let label = format!("{what}:{reason}");
        if let Some(unlogged) = log_now(&label, Instant::now()) {
            if unlogged > 0 {
                tracing::warn!(%key, reason, unlogged, "refused {what} (and {unlogged} more since the last line)");
            } else {
                tracing::warn!(%key, reason, "refused {what}");
            }
        }
        *self.counts.entry(label).or_default() += 1;
    }

    /// Decodes an untrusted payload, or refuses it with the decoder's label (and, for a value out of range,
    /// logs the field).
    pub fn decode<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<M> {
        match decode::<M>(bytes) {
            Ok(m) => Some(m),
            Err(e) => {
                if let DecodeError::Invalid(v) = &e
                    && log_now(&format!("{what}:invalid:{}", v.field), Instant::now()).is_some()
                {
                    tracing::warn!(%key, field = v.field, "invalid {what}: {v}");
                }
                self.refuse(what, key, e.label());
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::DespawnRequest;
    use crate::{UavId, encode};

    #[test]
    fn refusals_are_counted_by_reason() {
        let mut r = Refusals::default();
        assert_eq!(
            r.decode::<DespawnRequest>("despawn", "k", &encode(&DespawnRequest { uav: UavId(1) })),
            Some(DespawnRequest { uav: UavId(1) })
        );
        assert_eq!(r.decode::<DespawnRequest>("despawn", "k", b"nonsense"), None);
        assert_eq!(r.decode::<DespawnRequest>("despawn", "k", b"xy"), None);
        r.refuse("despawn", "k", "uav_mismatch");
        let expected: BTreeMap<String, u64> =
            [("despawn:bad_magic", 1), ("despawn:too_short", 1), ("despawn:uav_mismatch", 1)]
                .map(|(k, v)| (k.to_string(), v))
                .into();
        assert_eq!(r.counts, expected);
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            r#"{"despawn:bad_magic":1,"despawn:too_short":1,"despawn:uav_mismatch":1}"#
        );
    }

    #[test]
    fn a_reason_is_logged_at_most_once_a_second_and_always_counted() {
        let t0 = Instant::now();
        let label = "test:only_here";
        assert_eq!(log_now(label, t0), Some(0), "the first is logged");
        assert_eq!(log_now(label, t0 + Duration::from_millis(10)), None);
        assert_eq!(log_now(label, t0 + Duration::from_millis(900)), None);
        assert_eq!(log_now(label, t0 + LOG_EVERY), Some(2), "with how many went unlogged");
        assert_eq!(log_now("test:another", t0), Some(0), "each reason on its own");
        let mut r = Refusals::default();
        for _ in 0..1000 {
            r.refuse("test", "k", "flood");
        }
        assert_eq!(r.counts.get("test:flood"), Some(&1000));
    }
}
