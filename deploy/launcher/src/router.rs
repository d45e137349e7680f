//! `swarm router`: a Zenoh router of the run on its own, for a swarm whose processes run on several hosts —
//! the run's one router, or one per host meshed with the others' (`[zenoh] mesh`). It listens on
//! `[zenoh] router` with the run's access-control list (when the run is secured), presenting the `router`
//! certificate to its clients and to the other routers, prints the steps as they pass, and ends after the run's
//! last step or on Ctrl-C / SIGTERM. The same router configuration can be written out for `zenohd`
//! ([`zenohd_config`]).

use crate::observer::Observer;
use anyhow::Context;
use convcao_process::security::{Identity, MAX_AGENT_IDS};
use convcao_proto::keys::{Keys, RunName};
use convcao_run_file::SwarmFile;
use std::time::{Duration, Instant};

/// The Zenoh configuration of the run's router, for `zenohd -c FILE` instead of `swarm router`: the same
/// endpoint and mesh, TLS files (the `router` identity's) and access-control list.
pub fn zenohd_config(file: &SwarmFile) -> anyhow::Result<String> {
    let keys = Keys::new(&RunName::new(&file.run.name)?);
    let net = convcao_process::net::NetConfig::router_of(&file.zenoh, &keys, MAX_AGENT_IDS, Identity::Router);
    Ok(net.zenoh()?.to_string())
}

/// Routes the run described by `file` until its last step, or `idle` without any step after the first.
pub async fn route(file: &SwarmFile, idle: Duration) -> anyhow::Result<()> {
    let keys = Keys::new(&RunName::new(&file.run.name)?);
    let mut observer =
        Observer::open(&file.zenoh, &keys, Some(Identity::Router), false).await.context("cannot start the router")?;
    eprintln!("swarm router: listening on {} for run {:?}", file.zenoh.router, file.run.name);
    let stop = convcao_process::net::shutdown_signal();
    tokio::pin!(stop);
    let mut last_step: Option<Instant> = None;
    let started = Instant::now();
    loop {
        tokio::select! {
            _ = &mut stop => break,
            seen = observer.next_step(Duration::from_millis(250)) => match seen {
                Some(s) => {
                    last_step = Some(Instant::now());
                    let uavs: Vec<u32> = s.uavs.iter().map(|u| u.0).collect();
                    let at = started.elapsed().as_secs_f64();
                    eprintln!("{at:8.2} s  step {:>5}  J = {:8.3}  reported by {uavs:?}", s.step, s.j);
                    if s.step + 1 >= file.run.steps {
                        break;
                    }
                }
                None if last_step.is_some_and(|t| t.elapsed() > idle) => {
                    let _ = observer.session.close().await;
                    anyhow::bail!("no step for {} s: the swarm stopped before its last step", idle.as_secs());
                }
                None => {}
            },
        }
    }
    // The last Δ may still be on its way to the agents.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let _ = observer.session.close().await;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zenohd_configuration_reads_back_with_its_list() {
        let dir = std::env::temp_dir().join(format!("convcao-zenohd-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let ids = convcao_process::security::Identity::of_run(2);
        crate::certs::issue(&dir, &crate::certs::Issue::for_run("z", &ids)).unwrap();
        let mut file = SwarmFile::default();
        file.zenoh.certs = Some(dir.clone());
        let text = zenohd_config(&file).unwrap();
        let back = zenoh::Config::from_json5(&text).expect("zenohd reads it");
        let acl = back.get_json("access_control/default_permission").unwrap();
        assert_eq!(acl, "\"deny\"");
        assert!(back.get_json("transport/link/tls/enable_mtls").unwrap().contains("true"));
        assert!(text.contains("router.pem") && text.contains(&file.zenoh.router), "{text}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
