#!/usr/bin/env bash
# Fetches the Rerun SDK for Python, rerun-sdk==0.36.3 (the version of the `rerun` crate the viewer process
# links), from PyPI into target/rerun-sdk/ of this checkout. It brings the `rerun` viewer executable and the
# reader the tests use to check a recorded .rrd. Idempotent. Prints the PYTHONPATH that imports it
# (DIR:DIR/rerun_sdk: the wheel's .pth is not read outside site-packages); the viewer is DIR/bin/rerun.
set -euo pipefail
version=0.36.3
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
dest="${CONVCAO_RERUN_DIR:-${CARGO_TARGET_DIR:-$root/target}/rerun-sdk}"
if [[ ! -f "$dest/.installed-$version" ]]; then
  python="$(command -v python3 || command -v python || true)"
  if [[ -z "$python" ]]; then
    echo "setup-rerun: python3 with pip is needed to fetch rerun-sdk from PyPI" >&2
    exit 1
  fi
  echo "setup-rerun: fetching rerun-sdk==$version from PyPI into $dest" >&2
  rm -rf "$dest"
  "$python" -m pip install --quiet --disable-pip-version-check --root-user-action=ignore --target "$dest" "rerun-sdk==$version" >&2
  touch "$dest/.installed-$version"
fi
path="$dest:$dest/rerun_sdk"
PYTHONPATH="$path" "${python:-python3}" -c "import rerun; assert rerun.__version__.startswith('$version'), rerun.__version__" \
  || { echo "setup-rerun: rerun-sdk $version does not import from $dest" >&2; exit 1; }
echo "$path"
