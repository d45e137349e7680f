#!/usr/bin/env bash
# Fetches the ONNX Runtime shared library that the agent's detector loads (ort `load-dynamic`), from the PyPI
# wheel onnxruntime==1.32.0, into target/onnxruntime/ of this checkout, where the binaries look for it.
# Idempotent: does nothing when the library is already there. Prints the library's path.
set -euo pipefail
version=1.32.0
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
dest="${CONVCAO_ORT_DIR:-${CARGO_TARGET_DIR:-$root/target}/onnxruntime}"
lib="$dest/onnxruntime/capi/libonnxruntime.so.$version"
if [[ ! -f "$lib" ]]; then
  python="$(command -v python3 || command -v python || true)"
  if [[ -z "$python" ]]; then
    echo "setup-onnxruntime: python3 with pip is needed to fetch the onnxruntime wheel from PyPI" >&2
    exit 1
  fi
  echo "setup-onnxruntime: fetching onnxruntime==$version from PyPI into $dest" >&2
  "$python" -m pip install --quiet --disable-pip-version-check --root-user-action=ignore --no-deps --target "$dest" "onnxruntime==$version" >&2
fi
[[ -f "$lib" ]] || { echo "setup-onnxruntime: $lib is missing after the install" >&2; exit 1; }
echo "$lib"
