//! Who may do what in a run: each process's identity, the files of its certificate, and the
//! router's access-control list, generated from the key space in [`convcao_proto::keys`] so that the two cannot drift.
//!
//! Every link is mutual TLS: the router and each process present a certificate issued by the swarm's own CA
//! (`swarm certs`), and the router maps the certificate's common name to what that process may publish, receive
//! and declare. The common name is the identity bound to its run, `<identity>@<run>` ([`Identity::subject`]):
//! a member of another run issued by the same CA matches no subject, and is denied everything. Only the
//! router's certificates (`launcher`, `router`) may serve TLS and name hosts; a client checks the name of the
//! router it reached, so a member's certificate cannot stand in for the router's. Everything else is denied:
//!
//! | identity | publishes | receives | liveliness |
//! | --- | --- | --- | --- |
//! | `sim` | `sim/**`, `truth/**` | `uav/*/command`, `uav/*/spawn`, `uav/*/despawn` | declares `alive/sim/0`; follows `alive/agent/*` |
//! | `coordinator` | `coordinator/**` | `sim/tick`, `sim/cameras`, `uav/*/detections` | declares `alive/coordinator/0`; follows `alive/agent/*` |
//! | `agent-N` | `uav/N/**` | `sim/uav/N/**`, `coordinator/contributions`, `sim/tick`, `sim/cameras`, `uav/*/footprint`, `uav/*/status` | declares `alive/agent/N` only; follows `alive/agent/*` |
//! | `recorder` | nothing | `sim/tick`, `sim/cameras`, `uav/*/detections`, `uav/*/status` | follows `alive/agent/*` |
//! | `viewer` | nothing | `coordinator/contributions`, `uav/*/detections`, `sim/tick`, `uav/*/status` | follows `alive/agent/*` |
//! | `launcher` | nothing | `coordinator/contributions`, `sim/uav/*/frame`, `sim/tick`, `uav/*/status` | follows `alive/**` |
//! | `router` | the run's key space, both ways (another host's router: what its clients were let send) | | |
//!
//! Queries: `agent-N` answers queries on its own `uav/N/detections` only (its report of a step, for the neighbours
//! that score with it in the decentralised mode) and may query every agent's `uav/*/detections`.
//!
//! The launcher is usually the router itself, whose own session the list does not filter; the `launcher`
//! subject is for a launcher or observer that joins a separate router (`zenohd`).

use convcao_proto::UavId;
use convcao_proto::keys::{Keys, Role};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// Agents of a secured run have ids below this (the router's list names each one; a run has at most 256 UAVs).
pub const MAX_AGENT_IDS: u32 = 256;

/// The identity a process presents: the common name of its certificate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Identity {
    Launcher,
    Sim,
    Coordinator,
    Agent(u32),
    /// A viewer (`convcao-view live`): reads the swarm's scores and reports, writes nothing.
    Viewer,
    /// The decentralised swarm's run log (`coordinator --record`): reads the reports and statuses, writes nothing.
    Recorder,
    /// A router of the mesh (`swarm router`, one per host): forwards what the other routers' clients were let
    /// send, so it is trusted with the run's whole key space, as the launcher's router is.
    Router,
}

impl Identity {
    pub fn common_name(self) -> String {
        match self {
            Identity::Launcher => "launcher".into(),
            Identity::Sim => "sim".into(),
            Identity::Coordinator => "coordinator".into(),
            Identity::Agent(id) => format!("agent-{id}"),
            Identity::Viewer => "viewer".into(),
            Identity::Recorder => "recorder".into(),
            Identity::Router => "router".into(),
        }
    }

    /// The common name of its certificate in run `run`: the identity bound to the run, e.g. `agent-3@survey`.
    pub fn subject(self, run: &str) -> String {
        format!("{}@{run}", self.common_name())
    }

    /// Whether its certificate is a router's: a server certificate that names the router's hosts.
    pub fn is_router(self) -> bool {
        matches!(self, Identity::Launcher | Identity::Router)
    }

    /// The identities of a run with agents `0..agents`: the launcher, the sim, the coordinator, a viewer, the
    /// recorder, the agents.
    pub fn of_run(agents: u32) -> Vec<Identity> {
        let mut all = FIXED.to_vec();
        all.extend((0..agents).map(Identity::Agent));
        all
    }
}

/// The identities every run has, whatever its agents.
const FIXED: [Identity; 6] =
    [Identity::Launcher, Identity::Sim, Identity::Coordinator, Identity::Viewer, Identity::Recorder, Identity::Router];

/// Where one identity's PEM files are: the CA that issued every certificate of the run, its own certificate
/// and its private key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CertFiles {
    pub ca: PathBuf,
    pub cert: PathBuf,
    pub key: PathBuf,
}

impl CertFiles {
    /// The files of `identity` in a certificate directory made by `swarm certs`: `ca.pem`, `<name>.pem`,
    /// `<name>.key`.
    pub fn in_dir(dir: &Path, identity: Identity) -> Self {
        let name = identity.common_name();
        Self { ca: dir.join("ca.pem"), cert: dir.join(format!("{name}.pem")), key: dir.join(format!("{name}.key")) }
    }

    /// The first of the three files that cannot be read, with why.
    pub fn check(&self) -> Result<(), String> {
        for p in [&self.ca, &self.cert, &self.key] {
            std::fs::metadata(p).map_err(|e| format!("{}: {e}", p.display()))?;
        }
        Ok(())
    }
}

/// One allow rule: `messages` in `flows` on `keys`.
fn rule(id: &str, messages: &[&str], flows: &[&str], keys: Vec<String>) -> Value {
    json!({ "id": id, "permission": "allow", "messages": messages, "flows": flows, "key_exprs": keys })
}

/// Everything a router link carries, for a mesh router (each message was checked by the router of its sender).
const EVERY_MESSAGE: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
];

/// What an identity may publish (`writes`), subscribe to (`reads`), declare as its liveliness token, follow or
/// query of the others' tokens, answer queries on (`serves`) and query (`asks`).
#[derive(Default)]
struct Grant {
    writes: Vec<String>,
    reads: Vec<String>,
    token: Option<String>,
    watches: Vec<String>,
    serves: Vec<String>,
    asks: Vec<String>,
}

impl Grant {
    fn rules(&self, subject: &str) -> Vec<Value> {
        let id = |what: &str| format!("{subject}-{what}");
        let mut rules = Vec::new();
        if !self.writes.is_empty() {
            // Its puts come in; the subscribers' declarations go out to it (so it knows where to send).
            rules.push(rule(&id("put"), &["put"], &["ingress"], self.writes.clone()));
            rules.push(rule(&id("put-interest"), &["declare_subscriber"], &["egress"], self.writes.clone()));
        }
        if !self.reads.is_empty() {
            rules.push(rule(&id("sub"), &["declare_subscriber"], &["ingress"], self.reads.clone()));
            rules.push(rule(&id("sub-data"), &["put"], &["egress"], self.reads.clone()));
        }
        if let Some(token) = &self.token {
            rules.push(rule(&id("token"), &["liveliness_token"], &["ingress"], vec![token.clone()]));
        }
        if !self.watches.is_empty() {
            let watch = ["declare_liveliness_subscriber", "liveliness_query"];
            rules.push(rule(&id("watch"), &watch, &["ingress"], self.watches.clone()));
            rules.push(rule(&id("watch-data"), &["liveliness_token", "reply"], &["egress"], self.watches.clone()));
        }
        if !self.serves.is_empty() {
            // Its queryable's declaration and replies come in; the queries go out to it.
            rules.push(rule(&id("serve"), &["declare_queryable", "reply"], &["ingress"], self.serves.clone()));
            rules.push(rule(&id("serve-query"), &["query"], &["egress"], self.serves.clone()));
        }
        if !self.asks.is_empty() {
            rules.push(rule(&id("ask"), &["query"], &["ingress"], self.asks.clone()));
            rules.push(rule(&id("ask-reply"), &["reply"], &["egress"], self.asks.clone()));
        }
        rules
    }
}

fn grant(keys: &Keys, identity: Identity) -> Grant {
    let run = keys.all().trim_end_matches("/**").to_string();
    let under = |path: &str| format!("{run}/{path}");
    match identity {
        Identity::Sim => Grant {
            writes: vec![under("sim/**"), under("truth/**")],
            reads: vec![keys.commands_all(), keys.spawns_all(), keys.despawns_all()],
            token: Some(keys.alive(Role::Sim, 0)),
            watches: vec![keys.alive_all(Role::Agent)],
            ..Grant::default()
        },
        Identity::Coordinator => Grant {
            writes: vec![under("coordinator/**")],
            reads: vec![keys.tick(), keys.cameras(), keys.detections_all()],
            token: Some(keys.alive(Role::Coordinator, 0)),
            watches: vec![keys.alive_all(Role::Agent)],
            ..Grant::default()
        },
        // The decentralised mode adds the step's member set (the tick) and cameras, everyone's footprints and
        // statuses, and the neighbours' reports, asked for one by one.
        Identity::Agent(id) => Grant {
            writes: vec![under(&format!("uav/{}/**", UavId(id)))],
            reads: vec![
                under(&format!("sim/uav/{}/**", UavId(id))),
                keys.contributions(),
                keys.tick(),
                keys.cameras(),
                keys.footprints_all(),
                keys.statuses_all(),
            ],
            token: Some(keys.alive(Role::Agent, id)),
            // Its own token (is another agent flying its id?), and who else is alive: a member that died is not
            // waited for.
            watches: vec![keys.alive_all(Role::Agent)],
            serves: vec![keys.detections(UavId(id))],
            asks: vec![keys.detections_all()],
        },
        // Read-only: the swarm's scores and reports (it renders the views itself from the run's seed).
        Identity::Viewer => Grant {
            reads: vec![keys.contributions(), keys.detections_all(), keys.tick(), keys.statuses_all()],
            watches: vec![keys.alive_all(Role::Agent)],
            ..Grant::default()
        },
        Identity::Recorder => Grant {
            reads: vec![keys.tick(), keys.cameras(), keys.detections_all(), keys.statuses_all()],
            watches: vec![keys.alive_all(Role::Agent)],
            ..Grant::default()
        },
        Identity::Router => Grant::default(), // see access_control
        Identity::Launcher => Grant {
            reads: vec![keys.contributions(), keys.frames_all(), keys.tick(), keys.statuses_all()],
            watches: vec![under("alive/**")],
            ..Grant::default()
        },
    }
}

/// The router's `access_control` section for a run whose agents have ids below `max_agents`: deny by default,
/// and for each identity (matched by its certificate's common name) exactly its [`Grant`].
pub fn access_control(keys: &Keys, max_agents: u32) -> Value {
    let (mut rules, mut subjects, mut policies) = (Vec::new(), Vec::new(), Vec::new());
    for identity in FIXED.into_iter().chain((0..max_agents).map(Identity::Agent)) {
        let name = identity.common_name();
        let subject = identity.subject(keys.run());
        let granted = match identity {
            Identity::Router => {
                vec![rule("router-all", &EVERY_MESSAGE, &["ingress", "egress"], vec![keys.all()])]
            }
            _ => grant(keys, identity).rules(&name),
        };
        let ids: Vec<Value> = granted.iter().map(|r| r["id"].clone()).collect();
        rules.extend(granted);
        subjects.push(json!({ "id": name, "cert_common_names": [subject] }));
        policies.push(json!({ "id": name, "rules": ids, "subjects": [name] }));
    }
    json!({ "enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies })
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::keys::RunName;

    fn allowed(acl: &Value, subject: &str, message: &str, flow: &str) -> Vec<String> {
        let policy = acl["policies"].as_array().unwrap().iter().find(|p| p["id"] == subject).unwrap();
        let ids: Vec<&Value> = policy["rules"].as_array().unwrap().iter().collect();
        acl["rules"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| ids.contains(&&r["id"]))
            .filter(|r| r["messages"].as_array().unwrap().iter().any(|m| m == message))
            .filter(|r| r["flows"].as_array().unwrap().iter().any(|f| f == flow))
            .flat_map(|r| r["key_exprs"].as_array().unwrap().iter().map(|k| k.as_str().unwrap().to_string()))
            .collect()
    }

    #[test]
    fn each_identity_writes_only_its_own_keys() {
        let keys = Keys::new(&RunName::new("r").unwrap());
        let acl = access_control(&keys, 3);
        assert_eq!(acl["default_permission"], "deny");
        assert_eq!(allowed(&acl, "agent-1", "put", "ingress"), vec!["convcao/r/uav/1/**"]);
        assert_eq!(allowed(&acl, "agent-1", "liveliness_token", "ingress"), vec![keys.alive(Role::Agent, 1)]);
        assert_eq!(allowed(&acl, "coordinator", "put", "ingress"), vec!["convcao/r/coordinator/**"]);
        assert_eq!(allowed(&acl, "sim", "put", "ingress"), vec!["convcao/r/sim/**", "convcao/r/truth/**"]);
        assert!(allowed(&acl, "launcher", "put", "ingress").is_empty());
        assert!(allowed(&acl, "viewer", "put", "ingress").is_empty(), "a viewer writes nothing");
        assert_eq!(
            allowed(&acl, "viewer", "declare_subscriber", "ingress"),
            vec![keys.contributions(), keys.detections_all(), keys.tick(), keys.statuses_all()],
            "a viewer reads the scores (or the statuses) and the reports, no frame"
        );
        // The keys the processes actually use fall where their writers may write.
        let agent_puts = allowed(&acl, "agent-2", "put", "ingress");
        for key in [keys.command(UavId(2)), keys.detections(UavId(2)), keys.spawn(UavId(2)), keys.despawn(UavId(2))] {
            assert!(key.starts_with(agent_puts[0].trim_end_matches("**")), "{key}");
        }
        assert!(keys.tick().starts_with("convcao/r/sim/") && keys.frame(UavId(0)).starts_with("convcao/r/sim/"));
        assert!(keys.contributions().starts_with("convcao/r/coordinator/"));
        // Agents 0..3 only; unique rule ids (the router refuses duplicates).
        let subjects: Vec<&str> =
            acl["subjects"].as_array().unwrap().iter().map(|s| s["id"].as_str().unwrap()).collect();
        assert_eq!(
            subjects,
            ["launcher", "sim", "coordinator", "viewer", "recorder", "router", "agent-0", "agent-1", "agent-2"]
        );
        assert_eq!(allowed(&acl, "router", "put", "ingress"), vec![keys.all()], "a mesh router forwards the run");
        // Each subject is its certificate's name bound to the run.
        let names: Vec<&str> =
            acl["subjects"].as_array().unwrap().iter().map(|s| s["cert_common_names"][0].as_str().unwrap()).collect();
        assert_eq!(names[6], "agent-0@r");
        assert!(names.iter().all(|n| n.ends_with("@r")), "{names:?}");
        // Queries: each agent answers on its own report only, and may ask every agent's.
        assert_eq!(allowed(&acl, "agent-1", "declare_queryable", "ingress"), vec![keys.detections(UavId(1))]);
        assert_eq!(allowed(&acl, "agent-1", "query", "ingress"), vec![keys.detections_all()]);
        assert!(allowed(&acl, "recorder", "put", "ingress").is_empty(), "the recorder writes nothing");
        assert!(allowed(&acl, "recorder", "declare_queryable", "ingress").is_empty());
        let ids: Vec<&str> = acl["rules"].as_array().unwrap().iter().map(|r| r["id"].as_str().unwrap()).collect();
        let unique: std::collections::BTreeSet<&&str> = ids.iter().collect();
        assert_eq!(unique.len(), ids.len());
    }
}
