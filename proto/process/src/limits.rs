//! How large a message may be, enforced by Zenoh before a process sees it: each router drops a put or reply on a
//! key larger than that key's message kind may be (Zenoh's `low_pass_filter`, on what its clients send), and every
//! process refuses to reassemble a message larger than the largest kind (`max_message_size`). A member flooding
//! its own keys with oversized junk is thus stopped at its router, before it costs anyone else a copy.

use convcao_proto::keys::Keys;
use convcao_proto::messages::{
    DespawnRequest, DetectionReport, GroundTruth, PeerFootprint, PeerStatus, PoseCommand, SensorFrame, SpawnRequest,
    StepCameras, StepContributions, Tick, UavState,
};
use convcao_proto::{Message, UavId};
use serde_json::{Value, json};

/// The largest message of any kind, bytes: a frame (with room for Zenoh's own framing).
pub fn max_message_bytes() -> usize {
    SensorFrame::MAX_BYTES + 64 * 1024
}

/// Every key of the run with the largest payload its message kind may have.
pub fn limits(keys: &Keys) -> Vec<(String, usize)> {
    let any = UavId(0);
    let per_uav = |key: String| key.replacen(&format!("/{any}/"), "/*/", 1);
    vec![
        (keys.tick(), Tick::MAX_BYTES),
        (keys.cameras(), StepCameras::MAX_BYTES),
        (keys.frames_all(), SensorFrame::MAX_BYTES),
        (per_uav(keys.state(any)), UavState::MAX_BYTES),
        (keys.truth(), GroundTruth::MAX_BYTES),
        (keys.detections_all(), DetectionReport::MAX_BYTES),
        (keys.commands_all(), PoseCommand::MAX_BYTES),
        (keys.spawns_all(), SpawnRequest::MAX_BYTES),
        (keys.despawns_all(), DespawnRequest::MAX_BYTES),
        (keys.footprints_all(), PeerFootprint::MAX_BYTES),
        (keys.statuses_all(), PeerStatus::MAX_BYTES),
        (keys.contributions(), StepContributions::MAX_BYTES),
    ]
}

/// A router's `low_pass_filter` section: on the way in, each key's puts and replies above its kind's size are
/// dropped.
pub fn low_pass_filter(keys: &Keys) -> Value {
    let filters: Vec<Value> = limits(keys)
        .into_iter()
        .enumerate()
        .map(|(i, (key, size))| {
            json!({
                "id": format!("size-{i}"),
                "flows": ["ingress"],
                "messages": ["put", "reply"],
                "key_exprs": [key],
                "size_limit": size,
            })
        })
        .collect();
    Value::Array(filters)
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::keys::RunName;

    #[test]
    fn every_key_of_the_run_has_its_kinds_limit() {
        let keys = Keys::new(&RunName::new("r").unwrap());
        let limits = limits(&keys);
        let of = |key: &str| limits.iter().find(|(k, _)| k == key).map(|(_, n)| *n);
        assert_eq!(of("convcao/r/uav/*/detections"), Some(DetectionReport::MAX_BYTES));
        assert_eq!(of("convcao/r/sim/uav/*/state"), Some(UavState::MAX_BYTES));
        assert_eq!(of("convcao/r/sim/uav/*/frame"), Some(SensorFrame::MAX_BYTES));
        assert!(limits.iter().all(|(_, n)| *n < max_message_bytes()));
        let filter = low_pass_filter(&keys);
        assert_eq!(filter.as_array().unwrap().len(), limits.len());
        // Zenoh's own parser takes the section.
        let mut config = zenoh::Config::default();
        config.insert_json5("low_pass_filter", &filter.to_string()).expect("a valid low_pass_filter");
    }
}
