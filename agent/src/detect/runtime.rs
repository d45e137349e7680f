//! Finding and loading the ONNX Runtime shared library (ort's `load-dynamic`).
//!
//! The library comes from the PyPI `onnxruntime` wheel, which `deploy/scripts/setup-onnxruntime.sh` unpacks
//! into `target/onnxruntime/`. Where it is looked for, in order: the path given by the caller (`--onnxruntime`),
//! `ORT_DYLIB_PATH`, then `onnxruntime/onnxruntime/capi/` in every ancestor of the running executable (so
//! `cargo run`, `cargo test` and the installed binaries find the copy under `target/`). ONNX Runtime loads once
//! per process; later calls return the same environment.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use thiserror::Error;

/// The ONNX Runtime release the project is tested with (ort's `api-20` accepts 1.20 to 1.32).
pub const ORT_VERSION: &str = "1.32.0";

/// What a user runs to get the runtime.
pub const SETUP_COMMAND: &str = "bash deploy/scripts/setup-onnxruntime.sh";

#[derive(Debug, Clone, Error)]
pub enum RuntimeError {
    #[error(
        "ONNX Runtime {ORT_VERSION} was not found (looked at: {}). Run `{SETUP_COMMAND}` from the repository \
         root (it fetches the onnxruntime=={ORT_VERSION} wheel from PyPI into target/onnxruntime), or set \
         ORT_DYLIB_PATH to a libonnxruntime.so of version 1.20 to 1.32",
        .looked.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    NotFound { looked: Vec<PathBuf> },
    #[error("ONNX Runtime at {path} could not be loaded: {reason}. Re-run `{SETUP_COMMAND}`")]
    Load { path: PathBuf, reason: String },
}

/// The file name of the library inside the wheel.
fn library_name() -> String {
    format!("libonnxruntime.so.{ORT_VERSION}")
}

/// The places the library is looked for, in order, given an explicit path, `ORT_DYLIB_PATH` and the executable.
pub fn candidates(explicit: Option<&Path>, env_path: Option<PathBuf>, exe: Option<PathBuf>) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = explicit.map(Path::to_path_buf).into_iter().chain(env_path).collect();
    if let Some(exe) = exe {
        for dir in exe.ancestors().skip(1) {
            out.push(dir.join("onnxruntime/onnxruntime/capi").join(library_name()));
        }
    }
    out
}

/// The first candidate that exists. An explicit path or `ORT_DYLIB_PATH` that does not exist is not skipped
/// silently: it is the only one looked at, since the user asked for it.
pub fn locate(explicit: Option<&Path>) -> Result<PathBuf, RuntimeError> {
    let env_path = std::env::var_os("ORT_DYLIB_PATH").filter(|v| !v.is_empty()).map(PathBuf::from);
    let asked = explicit.map(Path::to_path_buf).or(env_path.clone());
    if let Some(path) = asked {
        return if path.is_file() { Ok(path) } else { Err(RuntimeError::NotFound { looked: vec![path] }) };
    }
    let looked = candidates(None, None, std::env::current_exe().ok());
    looked.iter().find(|p| p.is_file()).cloned().ok_or(RuntimeError::NotFound { looked })
}

static ENVIRONMENT: OnceLock<Result<ort::environment::Environment, RuntimeError>> = OnceLock::new();

/// Loads ONNX Runtime (once per process) and returns its environment.
pub fn environment(explicit: Option<&Path>) -> Result<ort::environment::Environment, RuntimeError> {
    ENVIRONMENT
        .get_or_init(|| {
            let path = locate(explicit)?;
            let load = |reason: String| RuntimeError::Load { path: path.clone(), reason };
            let builder = ort::init_from(&path).map_err(|e| load(e.to_string()))?;
            let env = builder.with_name("convcao").build().map_err(|e| load(e.to_string()))?;
            tracing::info!(path = %path.display(), "ONNX Runtime loaded");
            Ok(env)
        })
        .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidates_walk_up_from_the_executable() {
        let c = candidates(None, None, Some(PathBuf::from("/repo/target/debug/deps/agent-123")));
        let lib = format!("onnxruntime/onnxruntime/capi/libonnxruntime.so.{ORT_VERSION}");
        assert_eq!(c[0], PathBuf::from("/repo/target/debug/deps").join(&lib));
        assert!(c.contains(&PathBuf::from("/repo/target").join(&lib)));
        let c = candidates(Some(Path::new("/x.so")), Some(PathBuf::from("/y.so")), None);
        assert_eq!(c, vec![PathBuf::from("/x.so"), PathBuf::from("/y.so")]);
    }

    #[test]
    fn a_missing_explicit_library_names_the_setup_command() {
        let err = locate(Some(Path::new("/nonexistent/libonnxruntime.so"))).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("/nonexistent/libonnxruntime.so") && text.contains(SETUP_COMMAND), "{text}");
    }
}
