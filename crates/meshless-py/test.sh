#!/usr/bin/env bash
# Builds the Python package `meshless` into a virtualenv and runs its tests, from a fresh
# clone: creates target/py-venv (kept between runs), installs the pinned build and test
# requirements, builds the extension with maturin into the workspace's target/ (the release
# profile of `cargo test --release`, so the library itself is not compiled twice), installs
# it and runs pytest. The CLI is built too: a test compares a Poisson run with it.
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
export PATH="$PWD/$venv/bin:$PATH"
python -m pip install --quiet -r crates/meshless-py/requirements-test.txt
# The CLI as `cargo test --release --workspace` builds it (a no-op after that command): a
# narrower `-p meshless-cli` resolves the dependencies' features differently and would
# compile the library a second time.
cargo test --release --workspace --no-run --quiet
python -m pip install --quiet --no-build-isolation --no-deps --force-reinstall ./crates/meshless-py
python -c "import meshless; print('meshless', meshless.__version__)"
python -m pytest -q crates/meshless-py/tests "$@"
