#!/usr/bin/env bash
# The plate with a hole in the finite-element peers (NGSolve P1/P2/P4, scikit-fem P1/P2): the
# reference stress concentration of the square plate and each peer's time to 1 % of it. Run by
# hand, not in CI:
#
#   bash bench/peers/plate_hole.sh [--json FILE]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
exec "$venv/bin/python" "$here/plate_hole.py" "$@"
