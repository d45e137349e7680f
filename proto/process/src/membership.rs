//! The live agents of a run, from their Zenoh liveliness tokens: a token appears when an agent's session
//! declares it and disappears when its process dies (at once when the kernel closes its socket, within the
//! link lease when a host vanishes). Both the sim-server and the coordinator follow it.

use convcao_proto::keys::{Keys, Role};
use convcao_proto::{Refusals, UavId};
use std::collections::BTreeSet;

/// A change of membership.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    Joined(UavId),
    Left(UavId),
}

#[derive(Debug, Clone)]
pub struct Membership {
    keys: Keys,
    live: BTreeSet<UavId>,
}

impl Membership {
    pub fn new(keys: Keys) -> Self {
        Self { keys, live: BTreeSet::new() }
    }

    /// One liveliness sample (`up` for a token that appeared). A key that is not an agent token of this run is
    /// refused and counted; a repeated sample changes nothing (a router may deliver one twice).
    pub fn on_sample(&mut self, key: &str, up: bool, refusals: &mut Refusals) -> Option<Change> {
        let Ok((Role::Agent, id)) = self.keys.parse_alive(key) else {
            refusals.refuse("liveliness", key, "foreign_key");
            return None;
        };
        let uav = UavId(id);
        if up {
            self.live.insert(uav).then_some(Change::Joined(uav))
        } else {
            let gone = self.live.remove(&uav).then_some(Change::Left(uav));
            if gone.is_some() {
                tracing::info!(%uav, "agent lost");
            }
            gone
        }
    }

    pub fn contains(&self, uav: &UavId) -> bool {
        self.live.contains(uav)
    }

    pub fn live(&self) -> &BTreeSet<UavId> {
        &self.live
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::keys::RunName;

    #[test]
    fn follows_tokens_and_refuses_foreign_keys() {
        let keys = Keys::new(&RunName::new("m").unwrap());
        let mut m = Membership::new(keys.clone());
        let mut r = Refusals::default();
        let a3 = keys.alive(Role::Agent, 3);
        assert_eq!(m.on_sample(&a3, true, &mut r), Some(Change::Joined(UavId(3))));
        assert_eq!(m.on_sample(&a3, true, &mut r), None, "a repeated token is no change");
        assert_eq!(m.on_sample(&keys.alive(Role::Sim, 0), true, &mut r), None);
        assert_eq!(m.on_sample("convcao/other/alive/agent/1", true, &mut r), None);
        assert_eq!(r.counts.get("liveliness:foreign_key"), Some(&2));
        assert!(m.contains(&UavId(3)));
        assert_eq!(m.on_sample(&a3, false, &mut r), Some(Change::Left(UavId(3))));
        assert!(m.live().is_empty());
    }
}
