#!/usr/bin/env bash
# Runs one fuzz target for a given time: fuzz/run.sh TARGET SECONDS [extra libFuzzer flags]
# Targets: csv, gmsh, expression (see fuzz/Cargo.toml). Needs the nightly toolchain and
# cargo-fuzz (`cargo install cargo-fuzz`). The working corpus grows in fuzz/corpus/TARGET (not
# checked in); it starts from the checked-in regression corpus
# crates/meshless/tests/fuzz_corpus/TARGET, and crashes land in fuzz/artifacts/TARGET. Copy a
# crash into the regression corpus once it is fixed.
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: $0 TARGET SECONDS [libFuzzer flags]" >&2
    exit 2
fi
target=$1
seconds=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)
seeds="$here/../crates/meshless/tests/fuzz_corpus/$target"
mkdir -p "$here/corpus/$target"
cd "$here"
exec cargo +nightly fuzz run -O "$target" "corpus/$target" "$seeds" -- \
    -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 "$@"
