#!/usr/bin/env bash
# Poisson side by side: meshless vs scikit-fem and NGSolve (P1 or P2), the same manufactured
# problem (u = sin 4πx sin 8πy on the unit square, or sin πx sin πy sin πz on the unit cube,
# Dirichlet everywhere). Run by hand, not in CI:
#
#   bash bench/peers/poisson.sh [poisson_peers.py options, e.g. --configs all --repeat 3]
#   bash bench/peers/poisson.sh --dim 3                # P1 tetrahedra, time to 1e-3 and 5e-4
#   bash bench/peers/poisson.sh --order 2              # P2 against efg-vc, 1e-4 and 1e-5
#   bash bench/peers/poisson.sh --dim 3 --order 2      # P2 tetrahedra, 1e-4 and 5e-5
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
