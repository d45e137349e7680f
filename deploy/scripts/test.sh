#!/usr/bin/env bash
# The whole test suite, from a fresh clone (what CI runs): the format check, clippy's lints on every target,
# the unit, property, integration and end-to-end tests, the benches in test mode (each run once, so they cannot
# rot) and, as root, the four-host namespace test. Needs the Rust toolchain (with rustfmt and
# clippy, as rustup installs it) and python3 with pip (for the ONNX Runtime wheel and the Rerun SDK, fetched once
# from PyPI into target/).
set -euo pipefail
cd "$(dirname "$0")/../.."

command -v cargo >/dev/null || { echo "cargo not found: install Rust (https://rustup.rs) first" >&2; exit 1; }
step() { printf '\n== %s (%s)\n' "$1" "$(date +%T)"; }

step "format"
cargo fmt --all --check

# Fetched from PyPI while the build runs (the build does not need them): ONNX Runtime for the agents, and the
# Rerun SDK for Python, with which the viewer's test reads a recording back (target/rerun-sdk).
step "set-up: ONNX Runtime and the Rerun SDK, in the background"
mkdir -p target
setup_log=target/test-setup.log
( bash deploy/scripts/setup-onnxruntime.sh && bash deploy/scripts/setup-rerun.sh ) >"$setup_log" 2>&1 &
setup_pid=$!

# A fresh clone builds everything once: incremental compilation would only cost time and disk there.
if [[ -n "${CI:-}" ]]; then export CARGO_INCREMENTAL=0; fi

# Clippy's lints run inside the test build: clippy-driver compiles the workspace's crates, as `cargo clippy
# --workspace --all-targets -- -D warnings` would check them, so they are compiled once, not twice (a separate
# `cargo clippy` checks every dependency again).
step "build with clippy's lints (-D warnings)"
clippy_driver="$(rustc --print sysroot)/bin/clippy-driver"
[[ -x "$clippy_driver" ]] || { echo "clippy-driver not found: rustup component add clippy" >&2; exit 1; }
export RUSTC_WORKSPACE_WRAPPER="$clippy_driver"
# cargo clippy passes `-- -D warnings` to clippy-driver this way.
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
cargo test --workspace --all-targets --no-run

wait "$setup_pid" || { cat "$setup_log" >&2; echo "set-up failed (log above, $setup_log)" >&2; exit 1; }

# Still with the wrapper: the test step then finds every target built as above.
step "tests"
cargo test --workspace --all-targets

# The swarm across four network namespaces, a router per host: a partition and its heal, then a killed router
# (root only; skips elsewhere). Both modes of coordination.
step "four hosts in network namespaces, decentralised"
MODE=decentralised bash deploy/netns-test.sh
step "four hosts in network namespaces, central"
MODE=central bash deploy/netns-test.sh
step "done"
