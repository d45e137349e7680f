#!/usr/bin/env bash
# The whole test suite, from a fresh clone: unit, property, integration and end-to-end tests, the benches in
# test mode (each run once, so they cannot rot) and the doc tests. Needs the Rust toolchain and python3 with pip
# (for the ONNX Runtime wheel and the Rerun SDK, fetched once from PyPI into target/).
set -euo pipefail
cd "$(dirname "$0")/../.."

command -v cargo >/dev/null || { echo "cargo not found: install Rust (https://rustup.rs) first" >&2; exit 1; }

bash deploy/scripts/setup-onnxruntime.sh >/dev/null
# The Rerun SDK for Python, with which the viewer's test reads a recording back (target/rerun-sdk).
bash deploy/scripts/setup-rerun.sh >/dev/null
cargo test --workspace --all-targets
cargo test --workspace --doc
# The swarm across four network namespaces with a partition and its heal (root only; skips elsewhere).
bash deploy/netns-test.sh
