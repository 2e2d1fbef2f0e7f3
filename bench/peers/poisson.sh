#!/usr/bin/env bash
# Poisson side by side: meshless vs scikit-fem and NGSolve (P1), the same manufactured problem
# (u = sin 4πx sin 8πy on the unit square, Dirichlet everywhere). Run by hand, not in CI:
#
#   bash bench/peers/poisson.sh [poisson_peers.py options, e.g. --configs all --repeat 3]
#
# Creates bench/peers/.venv if missing, installs the pinned peers, builds the CLI and prints the
# table; every run goes to bench/peers/poisson_peers.json.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
if [[ ! -x "$venv/bin/python" ]]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements.txt"
(cd "$root" && cargo build --release -p meshless-cli)
target="${CARGO_TARGET_DIR:-$root/target}"
exec "$venv/bin/python" "$here/poisson_peers.py" --meshless "$target/release/meshless" \
    --json "$here/poisson_peers.json" "$@"
