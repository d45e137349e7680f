//! The process kit: what every process of the swarm (sim-server, coordinator, agent, launcher, viewer) does the
//! same way, so that each `main` reads parse → resolve → run → one error exit.
//!
//! - [`config`]: the run file's shared sections (`[run]`, `[zenoh]`, `[timeouts]`, `[area]`), checked;
//! - [`net`]: Zenoh session settings (explicit endpoints, no multicast, short leases, TLS, shared memory);
//! - [`security`]: each process's identity, its certificate files, and the router's access-control list;
//! - [`main_with`]: tracing set-up, the program's one error exit with every cause of the error;
//! - [`RunFileArgs`]: `--config FILE --router ENDPOINT`, loading and validating a process's view of the run's
//!   file ([`RunFile`]); [`NetArgs`]: explicit Zenoh endpoints for the stand-alone tools;
//! - [`runtime`], [`open_session`]: the async runtime and the Zenoh session of a run's process;
//! - [`inbox`]: bounded inboxes between Zenoh's callbacks and a process's loop, with counted drops;
//! - [`limits`]: the size of each message kind, enforced by the routers and by every process's Zenoh;
//! - [`membership`]: the live agents, from their liveliness tokens.

pub mod config;
pub mod inbox;
pub mod limits;
pub mod membership;
pub mod net;
pub mod security;

use crate::config::{Common, ConfigError};
use crate::net::{Mode, NetConfig};
use anyhow::Context;
use serde::de::DeserializeOwned;
use std::path::PathBuf;
use std::process::ExitCode;

pub use inbox::{Inbox, InboxSender};
pub use membership::Membership;

/// Runs a program's body with logging set up (`RUST_LOG`, else `default_filter`) and turns its error into
/// one line on stderr, `program: what failed: why: the cause`, and a failing exit code.
pub fn main_with(program: &str, default_filter: &str, body: impl FnOnce() -> anyhow::Result<()>) -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| default_filter.into()),
        )
        .with_writer(std::io::stderr)
        // Colours for a terminal only: the launcher sends each process's output to a log file.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{program}: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The async runtime of a run's process: `workers` threads (the lockstep needs little; the CPU work runs on
/// the caller's thread or in blocking sections).
pub fn runtime(workers: usize) -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers.max(1))
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

/// Microseconds since the Unix epoch: the one clock every process of a host shares, for the step timelines
/// the logs carry (a step's phases are differences of these taken in different processes; across hosts they
/// are only as good as the hosts' clock synchronisation).
pub fn wall_clock_us() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_micros() as u64)
}

/// CPU time the calling thread has used, milliseconds (`CLOCK_THREAD_CPUTIME_ID`). The difference over a piece
/// of work is what the work cost the machine, without the time the thread waited for a core: on a host with
/// more busy threads than cores, wall times of the same work grow with the crowd, CPU times do not.
pub fn thread_cpu_ms() -> f64 {
    let mut now = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid, exclusive pointer; this clock always exists on
    // Linux, and on failure `now` stays zero.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut now) };
    now.tv_sec as f64 * 1e3 + now.tv_nsec as f64 / 1e6
}

/// A process's view of the run's TOML file: the shared sections plus its own, each checked by [`validate`].
///
/// [`validate`]: RunFile::validate
pub trait RunFile: DeserializeOwned + Default {
    fn common_mut(&mut self) -> &mut Common;
    /// Every section this process reads, checked; the error names the field (`coordinator.score.match_radius_m`).
    fn validate(&self) -> Result<(), ConfigError>;
}

/// `--config` and `--router`, as every process of a run takes them.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct RunFileArgs {
    /// The run's TOML file (`swarm default-config` prints one with every default); without it, the defaults
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Router endpoint, overriding [zenoh] router (e.g. tls/10.0.0.5:7447 to span hosts)
    #[arg(long)]
    pub router: Option<String>,
    /// The directory of this process's certificate, overriding [zenoh] certs (a systemd unit passes its
    /// credentials directory, %d, loaded with LoadCredential=)
    #[arg(long)]
    pub certs: Option<PathBuf>,
    /// Allow a plain tcp/ router: no TLS and no access control, so anything that reaches the router can act
    /// as this process or any other. For debugging only; without it a tcp/ router is refused
    #[arg(long)]
    pub insecure: bool,
}

impl RunFileArgs {
    /// The file (or the defaults), with the command line's overrides, validated.
    pub fn load<T: RunFile>(&self) -> anyhow::Result<T> {
        let mut file: T = match &self.config {
            Some(path) => config::load(path)?,
            None => T::default(),
        };
        if let Some(router) = &self.router {
            file.common_mut().zenoh.router = router.clone();
        }
        if let Some(certs) = &self.certs {
            file.common_mut().zenoh.certs = Some(certs.clone());
        }
        let source = self.config.as_ref().map_or("the defaults".to_string(), |p| p.display().to_string());
        file.validate().with_context(|| format!("invalid run file ({source})"))?;
        require_secured(&file.common_mut().zenoh, self.insecure)?;
        Ok(file)
    }
}

/// A process of a run joins a plain `tcp/` router only when told so (`--insecure`): secured unless told
/// otherwise, on every process and not only in `swarm run`.
pub fn require_secured(zenoh: &config::ZenohSection, insecure: bool) -> anyhow::Result<()> {
    if zenoh.secured() {
        return Ok(());
    }
    if !insecure {
        anyhow::bail!(
            "the router {} is not secured: this process would run without TLS and access control. Use a tls/ \
             router with [zenoh] certs (`swarm certs`), or pass --insecure to this process",
            zenoh.router
        );
    }
    tracing::warn!(router = %zenoh.router, "--insecure: no TLS and no access control on this process's links");
    Ok(())
}

/// Opens the Zenoh session of a run's process: a client of the run's router. A client's session opens only once
/// it reached the router, and Zenoh's open holds its thread meanwhile: without a router for `give_up`
/// (`[timeouts] router_lost_ms`), a watchdog thread ends the process with an error.
pub async fn open_session(
    zenoh: &config::ZenohSection,
    identity: crate::security::Identity,
    give_up: std::time::Duration,
) -> anyhow::Result<zenoh::Session> {
    let opened = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watched = opened.clone();
    let router = zenoh.router.clone();
    std::thread::spawn(move || {
        std::thread::sleep(give_up);
        if !watched.load(std::sync::atomic::Ordering::Acquire) {
            tracing::error!(%router, "no link to the router: giving up");
            eprintln!("{}", no_router(&router, give_up));
            std::process::exit(1);
        }
    });
    let session = NetConfig::client_of(zenoh, identity).open().await.with_context(|| {
        format!("cannot open a Zenoh session to the router {} as {}", zenoh.router, identity.common_name())
    });
    opened.store(true, std::sync::atomic::Ordering::Release);
    session
}

/// Why a member cut off from its router gave up.
fn no_router(router: &str, after: std::time::Duration) -> String {
    format!("no link to the router {router} for {} s ([timeouts] router_lost_ms): giving up", after.as_secs())
}

/// Runs `work` to its end, unless `session` is without its router (`zenoh.router`) for `after` straight
/// (`[timeouts] router_lost_ms`) first: then a member cut off from its run gives up with an error instead of
/// retrying forever.
pub async fn while_linked<T>(
    session: &zenoh::Session,
    zenoh: &config::ZenohSection,
    after: std::time::Duration,
    work: impl std::future::Future<Output = anyhow::Result<T>>,
) -> anyhow::Result<T> {
    tokio::select! {
        r = work => r,
        () = router_lost(session, after) => Err(anyhow::anyhow!(no_router(&zenoh.router, after))),
    }
}

/// Resolves once `session` has been without a router for `after` straight.
async fn router_lost(session: &zenoh::Session, after: std::time::Duration) {
    let mut since: Option<std::time::Instant> = None;
    loop {
        let linked = session.info().routers_zid().await.next().is_some();
        match since {
            _ if linked => since = None,
            None => since = Some(std::time::Instant::now()),
            Some(t) if t.elapsed() >= after => return,
            Some(_) => {}
        }
        tokio::time::sleep(std::time::Duration::from_millis(250)).await;
    }
}

/// Zenoh endpoints for a process outside a run's file (the stand-alone `sim-server serve`).
#[derive(clap::Args, Debug, Clone)]
pub struct NetArgs {
    /// Zenoh mode: peer, client or router
    #[arg(long, default_value = "peer")]
    pub mode: String,
    /// Endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447
    #[arg(long)]
    pub listen: Vec<String>,
    /// Endpoint to connect to (repeatable): one router or peer is enough to span hosts
    #[arg(long)]
    pub connect: Vec<String>,
    /// Link lease, ms: a process silent this long is taken as gone
    #[arg(long, default_value_t = 1000)]
    pub lease_ms: u64,
    /// A Zenoh configuration file for anything else (the options above override it)
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// The swarm's certificates (`swarm certs`): mutual TLS as this process's identity, on tls/ endpoints
    #[arg(long)]
    pub certs: Option<PathBuf>,
    /// MiB of the shared-memory pool for large messages to processes on this host (0: off)
    #[arg(long, default_value_t = crate::net::SHARED_MEMORY_MB)]
    pub shared_memory_mb: u32,
    /// Allow plain tcp/ endpoints: no TLS, so anything that reaches them can act as any process. For debugging
    /// only; without it a tcp/ endpoint is refused
    #[arg(long)]
    pub insecure: bool,
}

impl NetArgs {
    /// The session of a process that presents `identity` when `--certs` is given. A plain `tcp/` endpoint is
    /// refused without `--insecure`, as on every process of a run.
    pub fn config(&self, identity: crate::security::Identity) -> anyhow::Result<NetConfig> {
        if let Some(plain) = self.listen.iter().chain(&self.connect).find(|e| e.starts_with("tcp/"))
            && !self.insecure
        {
            anyhow::bail!(
                "the endpoint {plain} is not secured: this process would run without TLS. Use tls/ endpoints with \
                 --certs (`swarm certs`), or pass --insecure"
            );
        }
        let config = NetConfig {
            mode: Mode::parse(&self.mode)?,
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            lease_ms: self.lease_ms,
            zenoh_config: self.zenoh_config.clone(),
            tls: self.certs.as_ref().map(|dir| crate::security::CertFiles::in_dir(dir, identity)),
            acl: None,
            size_limits: None,
            shared_memory_mb: self.shared_memory_mb,
        };
        config.validate()?;
        Ok(config)
    }
}

/// Subscribes to `key` and queues each sample's key and payload as `make(key, bytes)`; a payload over the
/// inbox's item limit is counted and dropped before it is copied.
pub async fn forward_samples<T: Send + 'static>(
    session: &zenoh::Session,
    key: String,
    inbox: &InboxSender<T>,
    make: fn(String, Vec<u8>) -> T,
) -> anyhow::Result<zenoh::pubsub::Subscriber<()>> {
    let tx = inbox.clone();
    session
        .declare_subscriber(&key)
        .callback(move |sample| {
            let payload = sample.payload();
            let len = payload.len();
            if len > tx.max_item_bytes() {
                tx.push_oversize();
                return;
            }
            let key = sample.key_expr().as_str();
            tx.push(key, make(key.to_owned(), payload.to_bytes().into_owned()), len);
        })
        .await
        .map_err(|e| anyhow::anyhow!("cannot subscribe to {key}: {e}"))
}

/// Follows the liveliness tokens under `key` (those already there first) as `make(key, appeared)`: kept apart
/// from the data and never dropped (see [`inbox`]).
pub async fn forward_liveliness<T: Send + 'static>(
    session: &zenoh::Session,
    key: String,
    inbox: &InboxSender<T>,
    make: fn(String, bool) -> T,
) -> anyhow::Result<zenoh::pubsub::Subscriber<()>> {
    let tx = inbox.clone();
    session
        .liveliness()
        .declare_subscriber(&key)
        .history(true)
        .callback(move |sample| {
            let up = sample.kind() == zenoh::sample::SampleKind::Put;
            tx.push_liveliness(sample.key_expr().as_str(), up, make);
        })
        .await
        .map_err(|e| anyhow::anyhow!("cannot follow the liveliness of {key}: {e}"))
}
