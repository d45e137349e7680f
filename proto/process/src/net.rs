//! Zenoh session configuration shared by every process: explicit endpoints, no multicast
//! scouting, and link leases short enough that a killed process is noticed in about a second.

use crate::security::{CertFiles, Identity};
use std::path::PathBuf;
use thiserror::Error;

/// The role of a session in the Zenoh network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Peer,
    Client,
    Router,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }

    pub fn parse(s: &str) -> Result<Self, NetError> {
        match s {
            "peer" => Ok(Mode::Peer),
            "client" => Ok(Mode::Client),
            "router" => Ok(Mode::Router),
            other => Err(NetError::BadMode(other.to_owned())),
        }
    }
}

/// How a process joins the network.
#[derive(Debug, Clone, PartialEq)]
pub struct NetConfig {
    pub mode: Mode,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Link lease: a peer silent this long is gone, milliseconds.
    pub lease_ms: u64,
    /// A Zenoh configuration file for everything else; the fields above override it.
    pub zenoh_config: Option<PathBuf>,
    /// Mutual TLS with these files: the CA every peer's certificate must chain to, and this process's own.
    pub tls: Option<CertFiles>,
    /// The router's access-control list (`access_control` of a Zenoh configuration), see [`crate::security`].
    pub acl: Option<serde_json::Value>,
    /// The router's size limits per key (`low_pass_filter`), see [`crate::limits`].
    pub size_limits: Option<serde_json::Value>,
    /// MiB of this process's pool for Zenoh's shared memory; 0 turns shared memory off.
    ///
    /// Where two ends of a link share a host, Zenoh copies a message above 3 kB (a frame) once into the sender's
    /// pool and sends only a reference: the router forwards the reference, the agent reads the frame in place.
    /// At 64 UAVs that took the router's CPU per UAV-step from 1.07 to 0.74 ms and the ratio to the ideal rate
    /// from 0.72 to 0.78 (BENCHMARKS.md). Between hosts, and when the pool cannot be made, messages go over the
    /// link as before. The pool is a file in `/dev/shm` that only the swarm's user can open (mode 0600), locked
    /// in RAM: without CAP_IPC_LOCK, `ulimit -l` must allow it, or Zenoh logs one error and uses the links. A
    /// process of the same user can read the frames in it — as it can read the swarm's private keys.
    pub shared_memory_mb: u32,
}

/// The default pool: 16 MiB, 31 frames of 537.7 kB. More did not help at 64 UAVs.
pub const SHARED_MEMORY_MB: u32 = 16;
/// The largest pool a run's file may ask for.
pub const MAX_SHARED_MEMORY_MB: u32 = 4096;

impl Default for NetConfig {
    fn default() -> Self {
        Self {
            mode: Mode::Peer,
            listen: Vec::new(),
            connect: Vec::new(),
            lease_ms: 1000,
            zenoh_config: None,
            tls: None,
            acl: None,
            size_limits: None,
            shared_memory_mb: 0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum NetError {
    #[error("zenoh mode must be peer, client or router, got {0:?}")]
    BadMode(String),
    #[error(
        "endpoint {0:?} is not of the form <proto>/<address> with proto tls or tcp (the links the swarm is built with)"
    )]
    BadEndpoint(String),
    #[error("lease must be within 100..=60000 ms, got {0}")]
    BadLease(u64),
    #[error("the shared-memory pool must be at most {MAX_SHARED_MEMORY_MB} MiB, got {0}")]
    BadSharedMemory(u32),
    #[error("zenoh configuration: {0}")]
    Zenoh(String),
    #[error("certificate of this process: {0} (make the swarm's certificates with `swarm certs`)")]
    Certs(String),
    #[error("{0}")]
    Open(String),
}

fn check_endpoint(e: &str) -> Result<(), NetError> {
    let ok = ["tcp/", "tls/"]
        .iter()
        .any(|p| e.strip_prefix(p).is_some_and(|rest| !rest.is_empty() && !rest.contains(char::is_whitespace)));
    if ok { Ok(()) } else { Err(NetError::BadEndpoint(e.to_owned())) }
}

impl NetConfig {
    pub fn validate(&self) -> Result<(), NetError> {
        self.listen.iter().chain(&self.connect).try_for_each(|e| check_endpoint(e))?;
        if !(100..=60_000).contains(&self.lease_ms) {
            return Err(NetError::BadLease(self.lease_ms));
        }
        if self.shared_memory_mb > MAX_SHARED_MEMORY_MB {
            return Err(NetError::BadSharedMemory(self.shared_memory_mb));
        }
        Ok(())
    }

    /// A process of the run, presenting `identity`'s certificate when the run is secured: a client of the run's
    /// router (`[zenoh]` of the run's file).
    pub fn client_of(z: &crate::config::ZenohSection, identity: Identity) -> Self {
        Self {
            mode: Mode::Client,
            listen: Vec::new(),
            connect: vec![z.router.clone()],
            lease_ms: z.lease_ms,
            zenoh_config: z.config.clone(),
            tls: z.certs.as_ref().map(|dir| CertFiles::in_dir(dir, identity)),
            acl: None,
            size_limits: None,
            shared_memory_mb: z.shared_memory_mb,
        }
    }

    /// A router of the run, listening where this host's clients connect and linked to the other hosts' routers
    /// (`[zenoh] mesh`), presenting `identity`'s certificate (the launcher's, or a mesh router's) and, when the
    /// run is secured, enforcing the access-control list of a run whose agents have ids below `max_agents`.
    pub fn router_of(
        z: &crate::config::ZenohSection,
        keys: &convcao_proto::keys::Keys,
        max_agents: u32,
        identity: Identity,
    ) -> Self {
        let acl = z.certs.as_ref().map(|_| crate::security::access_control(keys, max_agents));
        Self {
            mode: Mode::Router,
            listen: vec![z.router.clone()],
            connect: z.mesh.clone(),
            acl,
            size_limits: Some(crate::limits::low_pass_filter(keys)),
            ..Self::client_of(z, identity)
        }
    }

    /// Opens a session.
    pub async fn open(&self) -> Result<zenoh::Session, NetError> {
        zenoh::open(self.zenoh()?).await.map_err(|e| NetError::Open(e.to_string()))
    }

    /// The Zenoh configuration for this process.
    pub fn zenoh(&self) -> Result<zenoh::Config, NetError> {
        self.validate()?;
        let tls_endpoint = self.listen.iter().chain(&self.connect).any(|e| e.starts_with("tls/"));
        if tls_endpoint && self.tls.is_none() && self.zenoh_config.is_none() {
            return Err(NetError::Certs("a tls/ endpoint needs the swarm's certificates ([zenoh] certs)".into()));
        }
        if self.tls.is_none() && self.zenoh_config.is_none() {
            let endpoints: Vec<&String> = self.listen.iter().chain(&self.connect).collect();
            tracing::warn!(?endpoints, "INSECURE: no TLS and no access control on this process's links");
        }
        let z = |e: zenoh::Error| NetError::Zenoh(e.to_string());
        let mut config = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path).map_err(z)?,
            None => zenoh::Config::default(),
        };
        let json = |v: &[String]| serde_json::to_string(v).expect("strings serialise");
        config.insert_json5("mode", &format!("{:?}", self.mode.as_str())).map_err(z)?;
        config.insert_json5("scouting/multicast/enabled", "false").map_err(z)?;
        config.insert_json5("listen/endpoints", &json(&self.listen)).map_err(z)?;
        config.insert_json5("connect/endpoints", &json(&self.connect)).map_err(z)?;
        config.insert_json5("transport/link/tx/lease", &self.lease_ms.to_string()).map_err(z)?;
        config.insert_json5("transport/link/tx/keep_alive", "4").map_err(z)?;
        // Nothing larger than the largest message kind is reassembled (Zenoh's default is 1 GiB).
        let largest = crate::limits::max_message_bytes().to_string();
        config.insert_json5("transport/link/rx/max_message_size", &largest).map_err(z)?;
        // A blocking message (every lockstep message is one) waits this long for room in a link's queue before
        // the link is closed; Zenoh's default is 5 s. While the link to a cut-off host is full, that wait holds up
        // the router's forwarding of everyone's traffic: a lease's worth bounds it by what the lease tolerates.
        let block_us = (self.lease_ms * 1000).to_string();
        config
            .insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close", &block_us)
            .map_err(z)?;
        if self.shared_memory_mb == 0 {
            config.insert_json5("transport/shared_memory/enabled", "false").map_err(z)?;
        } else {
            config.insert_json5("transport/shared_memory/enabled", "true").map_err(z)?;
            let bytes = (u64::from(self.shared_memory_mb) << 20).to_string();
            config.insert_json5("transport/shared_memory/transport_optimization/pool_size", &bytes).map_err(z)?;
        }
        // Clients and peers keep trying to reach a restarted router or peer.
        config.insert_json5("connect/timeout_ms", "-1").map_err(z)?;
        config.insert_json5("connect/exit_on_failure", "false").map_err(z)?;
        if let Some(tls) = &self.tls {
            tls.check().map_err(NetError::Certs)?;
            let path = |p: &PathBuf| p.display().to_string();
            // Both ends present a certificate: the router learns who each client is from its common name. A
            // router presents its own to its clients and, linking to the other hosts' routers, to them.
            let mut section = serde_json::json!({
                "root_ca_certificate": path(&tls.ca),
                "connect_certificate": path(&tls.cert),
                "connect_private_key": path(&tls.key),
                "enable_mtls": true,
                // The router's certificate must name the host the client dialled: only the router's do.
                "verify_name_on_connect": true,
            });
            if self.mode == Mode::Router {
                section["listen_certificate"] = path(&tls.cert).into();
                section["listen_private_key"] = path(&tls.key).into();
            }
            config.insert_json5("transport/link/tls", &section.to_string()).map_err(z)?;
        }
        if let Some(acl) = &self.acl {
            config.insert_json5("access_control", &acl.to_string()).map_err(z)?;
        }
        if let Some(limits) = &self.size_limits {
            config.insert_json5("low_pass_filter", &limits.to_string()).map_err(z)?;
        }
        Ok(config)
    }
}

/// Publishes one message of the lockstep. Zenoh drops data under congestion by default; a dropped frame, report
/// or command stalls a whole step until its timeout, so these block instead (they are few and bounded: one per
/// process and step), and express-send to skip batching delays.
pub async fn publish(session: &zenoh::Session, key: String, payload: Vec<u8>) -> Result<(), zenoh::Error> {
    session.put(key, payload).congestion_control(zenoh::qos::CongestionControl::Block).express(true).await
}

/// Resolves on Ctrl-C or SIGTERM: how every process of the run is asked to stop.
pub async fn shutdown_signal() {
    let Ok(mut term) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) else {
        let _ = tokio::signal::ctrl_c().await;
        return;
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term.recv() => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        let mut c = NetConfig { listen: vec!["tcp/127.0.0.1:7447".into()], ..Default::default() };
        assert!(c.zenoh().is_ok());
        c.connect = vec!["127.0.0.1:7447".into()];
        assert_eq!(c.validate(), Err(NetError::BadEndpoint("127.0.0.1:7447".into())));
        // Links the build does not carry are refused here, with the ones it does named, not by Zenoh later.
        c.connect = vec!["quic/127.0.0.1:7447".into()];
        assert!(c.validate().unwrap_err().to_string().contains("tls or tcp"));
        c.connect.clear();
        c.lease_ms = 5;
        assert_eq!(c.validate(), Err(NetError::BadLease(5)));
        assert!(Mode::parse("router").is_ok() && Mode::parse("master").is_err());
    }

    #[test]
    fn shared_memory_is_on_with_its_pool_or_off() {
        let mut c = NetConfig { listen: vec!["tcp/127.0.0.1:7447".into()], ..Default::default() };
        let on = |c: &NetConfig| c.zenoh().unwrap().get_json("transport/shared_memory/enabled").unwrap();
        assert_eq!(on(&c), "false", "0 MiB is off");
        c.shared_memory_mb = SHARED_MEMORY_MB;
        assert_eq!(on(&c), "true");
        let pool = c.zenoh().unwrap().get_json("transport/shared_memory/transport_optimization/pool_size").unwrap();
        assert_eq!(pool, (16u64 << 20).to_string());
        c.shared_memory_mb = MAX_SHARED_MEMORY_MB + 1;
        assert_eq!(c.validate(), Err(NetError::BadSharedMemory(MAX_SHARED_MEMORY_MB + 1)));
    }
}
