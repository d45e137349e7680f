//! `swarm bundle`: everything one agent host needs, in one directory to copy to it — the agent binary, ONNX
//! Runtime (where the agent looks for it, beside its `bin/`), the detector model and its card, the run's file
//! with its paths made relative to the bundle, the swarm's CA and that agent's certificate and key, and
//! `run.sh`, which starts the agent from the bundle wherever it is unpacked. With the host's own router
//! (`with_router`, a router per host): `bin/swarm`, the router's certificate and key, and `router.sh`.

use anyhow::{Context, bail};
use convcao_process::security::{CertFiles, Identity};
use convcao_run_file::SwarmFile;
use std::path::{Path, PathBuf};

pub struct BundleOptions {
    /// The run's file.
    pub config: PathBuf,
    /// The swarm's certificates (`swarm certs`).
    pub certs: PathBuf,
    pub agent: u32,
    /// The bundle's directory (must not exist).
    pub out: PathBuf,
    /// Where the agent binary is (and `swarm`, with `with_router`).
    pub bin_dir: PathBuf,
    /// Also the host's router: `bin/swarm`, `certs/router.{pem,key}` and `router.sh`.
    pub with_router: bool,
}

/// Writes the bundle; returns the command that starts the agent from it.
pub fn bundle(opts: &BundleOptions) -> anyhow::Result<PathBuf> {
    let mut file = SwarmFile::load(&opts.config)?;
    file.validate().context("invalid run file")?;
    if !file.zenoh.secured() {
        bail!("the run's router {} is not tls/: a bundle is for a secured run", file.zenoh.router);
    }
    if opts.out.exists() {
        bail!("{} exists: a bundle is written into a new directory", opts.out.display());
    }
    let identity = Identity::Agent(opts.agent);
    let certs = CertFiles::in_dir(&opts.certs, identity);
    certs.check().map_err(|e| anyhow::anyhow!("no certificate for {}: {e}", identity.common_name()))?;
    file.detector.resolve_spec().context("the detector's card")?;
    let runtime = convcao_agent::detect::runtime::locate(file.detector.onnxruntime.as_deref())?;
    let out = &opts.out;
    let copy = |from: &Path, to: &str| -> anyhow::Result<()> {
        let dest = out.join(to);
        std::fs::create_dir_all(dest.parent().expect("a file in the bundle"))?;
        std::fs::copy(from, &dest).with_context(|| format!("cannot copy {} to {}", from.display(), dest.display()))?;
        Ok(())
    };
    copy(&opts.bin_dir.join("agent"), "bin/agent")?;
    let library = runtime.file_name().expect("a library file").to_string_lossy().into_owned();
    copy(&runtime, &format!("onnxruntime/onnxruntime/capi/{library}"))?;
    let model_name = file.detector.model.file_name().context("the detector model has no file name")?.to_owned();
    let model = format!("models/{}", model_name.to_string_lossy());
    copy(&file.detector.model, &model)?;
    if file.detector.spec.is_none() {
        let card = Path::new(&model).with_extension("json");
        copy(&file.detector.model.with_extension("json"), &card.to_string_lossy())?;
    }
    let name = identity.common_name();
    copy(&certs.ca, "certs/ca.pem")?;
    copy(&certs.cert, &format!("certs/{name}.pem"))?;
    copy(&certs.key, &format!("certs/{name}.key"))?;
    set_mode(&out.join(format!("certs/{name}.key")), 0o600)?;
    if opts.with_router {
        let router = CertFiles::in_dir(&opts.certs, Identity::Router);
        router.check().map_err(|e| anyhow::anyhow!("no certificate for the router: {e}"))?;
        copy(&router.cert, "certs/router.pem")?;
        copy(&router.key, "certs/router.key")?;
        set_mode(&out.join("certs/router.key"), 0o600)?;
        copy(&opts.bin_dir.join("swarm"), "bin/swarm")?;
        set_mode(&out.join("bin/swarm"), 0o755)?;
        let script = out.join("router.sh");
        std::fs::write(
            &script,
            format!(
                "#!/bin/sh\n# The router of this host for run {:?} ({}, linked to {:?}), from this bundle.\n\
                 cd \"$(dirname \"$0\")\" && exec bin/swarm router --config swarm.toml \"$@\"\n",
                file.run.name, file.zenoh.router, file.zenoh.mesh
            ),
        )?;
        set_mode(&script, 0o755)?;
    }
    // Paths relative to the bundle: run.sh starts the agent from there.
    file.zenoh.certs = Some(PathBuf::from("certs"));
    file.detector.model = PathBuf::from(&model);
    file.detector.onnxruntime = None;
    file.pin_area();
    std::fs::write(out.join("swarm.toml"), file.to_toml())?;
    let run = out.join("run.sh");
    let id = opts.agent;
    std::fs::write(
        &run,
        format!(
            "#!/bin/sh\n# Agent {id} of run {:?}: starts the agent from this bundle, wherever it is.\n\
             cd \"$(dirname \"$0\")\" && exec bin/agent run --id {id} --config swarm.toml --log agent-{id}.jsonl \"$@\"\n",
            file.run.name
        ),
    )?;
    set_mode(&run, 0o755)?;
    set_mode(&out.join("bin/agent"), 0o755)?;
    Ok(run)
}

/// The key readable by its owner only (0o600); the scripts and the binary executable (0o755).
fn set_mode(path: &Path, mode: u32) -> anyhow::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))
        .with_context(|| format!("cannot set the mode of {}", path.display()))
}
