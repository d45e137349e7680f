#!/usr/bin/env bash
# The swarm, in one command from a fresh clone: fetches ONNX Runtime (once), builds the four binaries in release
# (and the Rerun viewer process with --rerun or --save; --rerun also fetches the viewer, deploy/scripts/setup-rerun.sh),
# then runs `swarm run` with the arguments given (default: 4 UAVs over area #1, 200 steps, seed 0, results in
# runs/latest). Any `swarm run` option passes through, e.g.  bash deploy/scripts/swarm.sh --uavs 6 --area 2.
set -euo pipefail
cd "$(dirname "$0")/../.."

command -v cargo >/dev/null || { echo "cargo not found: install Rust (https://rustup.rs) first" >&2; exit 1; }
bash deploy/scripts/setup-onnxruntime.sh >/dev/null
args=("$@")
# The four binaries of the swarm; the Rerun viewer process (a large build of its own) only when asked for.
bins=(--bin swarm --bin sim-server --bin coordinator --bin agent)
if [[ " ${args[*]-} " == *" --rerun "* || " ${args[*]-} " == *" --save "* ]]; then
  bins+=(--bin convcao-view)
  [[ " ${args[*]-} " == *" --rerun "* ]] && bash deploy/scripts/setup-rerun.sh >/dev/null
fi
cargo build --release --quiet "${bins[@]}"
out=runs/latest
for ((i = 0; i < ${#args[@]}; i++)); do
  [[ "${args[$i]}" == "--out" ]] && out="${args[$((i + 1))]:-$out}"
done
if [[ " ${args[*]-} " != *" --out "* && -e "$out/run.jsonl" ]]; then
  # The default directory is reused run after run: keep the previous run beside it.
  rm -rf "$out.previous" && mv "$out" "$out.previous"
fi
exec target/release/swarm run "$@"
