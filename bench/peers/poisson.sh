#!/usr/bin/env bash
# Poisson side by side: meshless vs scikit-fem and NGSolve (P1), the same manufactured problem
# (u = sin 4πx sin 8πy on the unit square, Dirichlet everywhere). Run by hand, not in CI:
#
#   bash bench/peers/poisson.sh [poisson_peers.py options, e.g. --configs all --repeat 3]
#
# Creates bench/peers/.venv if missing, installs the pinned peers, builds the CLI and prints the
# table; every run goes to bench/peers/poisson_peers.json.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
root="$(cd "$here/../.." && pwd)"
(cd "$root" && cargo build --release -p meshless-cli)
target="${CARGO_TARGET_DIR:-$root/target}"
exec "$venv/bin/python" "$here/poisson_peers.py" --meshless "$target/release/meshless" \
    --json "$here/poisson_peers.json" "$@"
