//! Zenoh key expressions of one run. Everything lives under `convcao/<run>/`, and what a process writes lives
//! under its own subtree, so access control can grant each agent only `convcao/<run>/uav/<id>/**`.
//!
//! | key | writer | message |
//! | --- | --- | --- |
//! | `alive/<role>/<id>` | each process | liveliness token |
//! | `sim/tick` | sim-server | [`Tick`](crate::messages::Tick) |
//! | `sim/cameras` | sim-server, before the step's frames | [`StepCameras`](crate::messages::StepCameras) |
//! | `sim/uav/<id>/frame` | sim-server | [`SensorFrame`](crate::messages::SensorFrame) |
//! | `sim/uav/<id>/state` | sim-server | [`UavState`](crate::messages::UavState) |
//! | `truth/step` | sim-server | [`GroundTruth`](crate::messages::GroundTruth), evaluation only |
//! | `uav/<id>/detections` | agent | [`DetectionReport`](crate::messages::DetectionReport) |
//! | `uav/<id>/command` | agent | [`PoseCommand`](crate::messages::PoseCommand) |
//! | `uav/<id>/spawn`, `uav/<id>/despawn` | agent | spawn / despawn requests |
//! | `uav/<id>/footprint`, `uav/<id>/status` | agent, decentralised mode | [`PeerFootprint`](crate::messages::PeerFootprint), [`PeerStatus`](crate::messages::PeerStatus) |
//! | `coordinator/contributions` | coordinator | [`StepContributions`](crate::messages::StepContributions) |

use crate::UavId;
use std::fmt;
use thiserror::Error;

const ROOT: &str = "convcao";

/// A validated run name: 1–64 characters of `[A-Za-z0-9_-]`, so it can never inject key-expression syntax.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunName(String);

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum KeyError {
    #[error("run name must be 1-64 characters of A-Z a-z 0-9 _ -, got {0:?}")]
    BadRunName(String),
    #[error("key {0:?} is not a key of this run")]
    Foreign(String),
}

impl RunName {
    pub fn new(name: &str) -> Result<Self, KeyError> {
        let ok = !name.is_empty()
            && name.len() <= 64
            && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if ok { Ok(Self(name.to_owned())) } else { Err(KeyError::BadRunName(name.to_owned())) }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for RunName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The kinds of process that hold a liveliness token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    Sim,
    Agent,
    Coordinator,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Sim => "sim",
            Role::Agent => "agent",
            Role::Coordinator => "coordinator",
        }
    }

    fn parse(s: &str) -> Option<Role> {
        [Role::Sim, Role::Agent, Role::Coordinator].into_iter().find(|r| r.as_str() == s)
    }
}

/// Builds the keys of one run.
#[derive(Debug, Clone)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    pub fn new(run: &RunName) -> Self {
        Self { prefix: format!("{ROOT}/{run}") }
    }

    /// The run's name.
    pub fn run(&self) -> &str {
        self.prefix.rsplit('/').next().unwrap_or_default()
    }

    /// `convcao/<run>/**`: everything of the run.
    pub fn all(&self) -> String {
        format!("{}/**", self.prefix)
    }

    pub fn alive(&self, role: Role, id: u32) -> String {
        format!("{}/alive/{}/{id}", self.prefix, role.as_str())
    }

    /// Selector for every liveliness token of one role.
    pub fn alive_all(&self, role: Role) -> String {
        format!("{}/alive/{}/*", self.prefix, role.as_str())
    }

    /// Parses a liveliness key back into role and id.
    pub fn parse_alive(&self, key: &str) -> Result<(Role, u32), KeyError> {
        let foreign = || KeyError::Foreign(key.to_owned());
        let rest = key.strip_prefix(&self.prefix).and_then(|r| r.strip_prefix("/alive/")).ok_or_else(foreign)?;
        let (role, id) = rest.split_once('/').ok_or_else(foreign)?;
        let role = Role::parse(role).ok_or_else(foreign)?;
        let id = id.parse::<u32>().map_err(|_| foreign())?;
        Ok((role, id))
    }

    pub fn tick(&self) -> String {
        format!("{}/sim/tick", self.prefix)
    }

    pub fn cameras(&self) -> String {
        format!("{}/sim/cameras", self.prefix)
    }

    pub fn frame(&self, uav: UavId) -> String {
        format!("{}/sim/uav/{uav}/frame", self.prefix)
    }

    /// Selector for every UAV's sensor frames (the launcher keeps the last of each for its pictures).
    pub fn frames_all(&self) -> String {
        format!("{}/sim/uav/*/frame", self.prefix)
    }

    pub fn state(&self, uav: UavId) -> String {
        format!("{}/sim/uav/{uav}/state", self.prefix)
    }

    pub fn truth(&self) -> String {
        format!("{}/truth/step", self.prefix)
    }

    pub fn detections(&self, uav: UavId) -> String {
        format!("{}/uav/{uav}/detections", self.prefix)
    }

    /// Selector for every agent's detections.
    pub fn detections_all(&self) -> String {
        format!("{}/uav/*/detections", self.prefix)
    }

    pub fn command(&self, uav: UavId) -> String {
        format!("{}/uav/{uav}/command", self.prefix)
    }

    pub fn commands_all(&self) -> String {
        format!("{}/uav/*/command", self.prefix)
    }

    pub fn spawn(&self, uav: UavId) -> String {
        format!("{}/uav/{uav}/spawn", self.prefix)
    }

    pub fn despawn(&self, uav: UavId) -> String {
        format!("{}/uav/{uav}/despawn", self.prefix)
    }

    pub fn spawns_all(&self) -> String {
        format!("{}/uav/*/spawn", self.prefix)
    }

    pub fn despawns_all(&self) -> String {
        format!("{}/uav/*/despawn", self.prefix)
    }

    /// Where UAV `uav`'s detections of a step lie (the decentralised mode).
    pub fn footprint(&self, uav: UavId) -> String {
        format!("{}/uav/{uav}/footprint", self.prefix)
    }

    /// Selector for every agent's footprints.
    pub fn footprints_all(&self) -> String {
        format!("{}/uav/*/footprint", self.prefix)
    }

    /// UAV `uav`'s own m_i, s_i and Δ_i of a step (the decentralised mode).
    pub fn status(&self, uav: UavId) -> String {
        format!("{}/uav/{uav}/status", self.prefix)
    }

    /// Selector for every agent's statuses.
    pub fn statuses_all(&self) -> String {
        format!("{}/uav/*/status", self.prefix)
    }

    pub fn contributions(&self) -> String {
        format!("{}/coordinator/contributions", self.prefix)
    }

    /// The UAV id in a key of the form `…/uav/<id>/…`, checked against this run's prefix.
    pub fn uav_of(&self, key: &str) -> Result<UavId, KeyError> {
        let foreign = || KeyError::Foreign(key.to_owned());
        let rest = key.strip_prefix(&self.prefix).and_then(|r| r.strip_prefix("/uav/")).ok_or_else(foreign)?;
        let id = rest.split('/').next().ok_or_else(foreign)?;
        id.parse::<u32>().map(UavId).map_err(|_| foreign())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_names_cannot_inject_key_syntax() {
        for bad in ["", "a/b", "*", "a**", "run$", "x?y", "a b", &"r".repeat(65)] {
            assert!(RunName::new(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(RunName::new("exp-01_a").unwrap().as_str(), "exp-01_a");
    }

    #[test]
    fn keys_are_under_the_run_and_parse_back() {
        let keys = Keys::new(&RunName::new("r1").unwrap());
        assert_eq!(keys.detections(UavId(3)), "convcao/r1/uav/3/detections");
        assert_eq!(keys.frame(UavId(2)), "convcao/r1/sim/uav/2/frame");
        assert_eq!(keys.uav_of("convcao/r1/uav/17/command"), Ok(UavId(17)));
        assert_eq!(keys.uav_of(&keys.status(UavId(9))), Ok(UavId(9)));
        assert_eq!(keys.footprint(UavId(4)), "convcao/r1/uav/4/footprint");
        assert!(keys.statuses_all().ends_with("/uav/*/status") && keys.footprints_all().ends_with("/uav/*/footprint"));
        assert!(keys.uav_of("convcao/r2/uav/17/command").is_err());
        assert!(keys.uav_of("convcao/r1/uav/x/command").is_err());
        let alive = keys.alive(Role::Agent, 5);
        assert_eq!(keys.parse_alive(&alive), Ok((Role::Agent, 5)));
        assert!(keys.parse_alive("convcao/r1/alive/pilot/5").is_err());
        assert!(keys.parse_alive("convcao/r1/alive/agent/-1").is_err());
        for k in [keys.tick(), keys.truth(), keys.contributions(), keys.command(UavId(0))] {
            assert!(k.starts_with("convcao/r1/"));
        }
    }
}
