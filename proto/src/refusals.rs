//! Counting what a process refuses: every message that does not decode, does not validate, or does not fit
//! the key it came on is logged with its reason and counted under `"<what>:<reason>"` (for example
//! `"detections:bad_magic"`), the counters every process reports.

use crate::codec::{DecodeError, Message, decode};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Refusals {
    pub counts: BTreeMap<String, u64>,
}

impl Refusals {
    /// Logs and counts one refusal.
    pub fn refuse(&mut self, what: &str, key: &str, reason: &str) {
        tracing::warn!(%key, reason, "refused {what}");
        *self.counts.entry(format!("{what}:{reason}")).or_default() += 1;
    }

    /// Decodes an untrusted payload, or refuses it with the decoder's label (and, for a value out of range,
    /// logs the field).
    pub fn decode<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<M> {
        match decode::<M>(bytes) {
            Ok(m) => Some(m),
            Err(e) => {
                if let DecodeError::Invalid(v) = &e {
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
}
