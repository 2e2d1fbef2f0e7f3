#!/usr/bin/env bash
# The centre-cracked plate in NGSolve (hp-refined P2…P5, theta method): the
# reference stress intensity factor of the square plate, and the long strip as a check. Run by
# hand, not in CI:
#
#   bash bench/peers/crack_centre.sh [--json FILE]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
exec "$venv/bin/python" "$here/crack_centre.py" "$@"
