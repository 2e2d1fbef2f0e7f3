#!/usr/bin/env bash
# The Taylor–Green vortex side by side (issue 14, item 5): `meshless hydro` against PySPH's
# taylor_green example (WCSPH, TVF, EDAC), Re = 100, 100² particles, to t = 2, in one run on
# one machine; prints steps, loop seconds, µs per particle-step and the error of the maximum
# speed at t = 1 and t = 2 per tool. Run by hand, not in CI:
#
#   bash bench/peers/taylor_green.sh [taylor_green_pysph.py options, e.g. --nx 50 --tf 1]
#
# Creates bench/peers/.venv/ if missing and installs the pinned PySPH (requirements-pysph.txt;
# PySPH builds its Cython extensions with OpenMP, which needs a C compiler), builds the CLI, and
# writes bench/peers/results/taylor_green-DATE.json.
set -euo pipefail
requirements=requirements-pysph.txt
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
# PySPH 1.0b2 ships only as source; it is built against the pinned Cython/numpy above, not in
# an isolated build environment that would take whatever is newest.
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation pysph==1.0b2
root="$(cd "$here/../.." && pwd)"
(cd "$root" && cargo build --release -p meshless-cli)
target="${CARGO_TARGET_DIR:-$root/target}"
exec "$venv/bin/python" "$here/taylor_green_pysph.py" --meshless "$target/release/meshless" \
    --json "$here/results/taylor_green-$(date -u +%F).json" "$@"
