#!/usr/bin/env bash
# Fill-reducing orderings of the sparse Cholesky compared on the library's own matrices
# (issue 11 item 4): faer's AMD against METIS nested dissection on
#   (a) the 2-D EFG Poisson stiffness of examples/poisson-peer.toml (direct solver),
#   (b) the 3-D stiffness of examples/poisson-peer-3d.toml (direct solver),
#   (c) the correction system S of bench/examples/correction_scaling.rs.
# One process per run, so that /usr/bin/time's peak RSS belongs to one ordering.
#
#   bash bench/orderings.sh [2d|3d|correction]...   (default: all three)
#
# Sizes by environment: SIZES_2D (default "60000 250000"), SIZES_3D ("20000 60000"),
# SIZES_CORRECTION ("100000 1000000"). Binaries: MESHLESS (default target/release/meshless),
# CORRECTION (target/release/examples/correction_scaling, built with
# `cargo build --release -p meshless-bench --features hand-run --example correction_scaling`).
# Each run is capped at 12 GiB of address space (prlimit); one that hits it prints `out of memory`.
# Prints one markdown row per run: case, n (interior), nodes, ordering, factor entries,
# symbolic s, numeric s, solve/correction s, whole process s, peak RSS MB.
# Expected runtime with the defaults: about 15 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
meshless=${MESHLESS:-target/release/meshless}
correction=${CORRECTION:-target/release/examples/correction_scaling}
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(2d 3d correction)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
limit=$((12 * 1024 * 1024 * 1024))

timed() { # output file, command...: runs it under the limit, prints "PEAK_KB WALL" on stderr file
  local out=$1
  shift
  if ! prlimit --as=$limit /usr/bin/time -f "%M %e" -o "$out.time" "$@" >"$out" 2>"$out.err"; then
    return 1
  fi
}

row() { # label n json-file json-path-of-factor json-path-of-seconds json-path-of-nodes
  local label=$1 n=$2 file=$3 factor=$4 seconds=$5 nodes=$6
  read -r peak wall <"$file.time"
  jq -r --arg lab "$label" --arg n "$n" --arg peak "$peak" --arg wall "$wall" \
    "\"| \\(\$lab) | \\(\$n) | \\($nodes) | \\($factor.ordering) | \\($factor.factor_nnz) | \\($factor.symbolic_seconds * 100 | round / 100) | \\($factor.numeric_seconds * 100 | round / 100) | \\($seconds * 100 | round / 100) | \\(\$wall) | \\((\$peak | tonumber) / 1024 | round) |\"" \
    "$file"
}

echo "| case | n | nodes | ordering | factor entries | symbolic (s) | numeric (s) | solve (s) | process (s) | peak RSS (MB) |"
echo "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|"
for case in "${cases[@]}"; do
  case $case in
    2d | 3d)
      if [ "$case" = 2d ]; then
        example=examples/poisson-peer.toml sizes=${SIZES_2D:-60000 250000}
      else
        example=examples/poisson-peer-3d.toml sizes=${SIZES_3D:-20000 60000}
      fi
      for n in $sizes; do
        for ordering in amd metis; do
          sed -e 's/^kind = "\(amg\|cg\)"/kind = "direct"\nordering = "'$ordering'"/' "$example" >"$scratch/case.toml"
          out="$scratch/$case-$n-$ordering.json"
          if timed "$out" "$meshless" solve "$scratch/case.toml" --n "$n" --json --quiet; then
            row "$case" "$n" "$out" .solver.factor .solver.seconds .n_nodes
          else
            echo "| $case | $n | – | $ordering | out of memory or failed: $(tail -c 200 "$out.err" | tr '\n' ' ') |"
          fi
        done
      done
      ;;
    correction)
      for n in ${SIZES_CORRECTION:-100000 1000000}; do
        for ordering in amd metis; do
          out="$scratch/correction-$n-$ordering.json"
          if ORDERING=$ordering timed "$out" "$correction" direct "$n"; then
            row correction "$n" "$out" .correction.factor .correction.seconds .n_nodes
          else
            echo "| correction | $n | – | $ordering | out of memory or failed: $(tail -c 200 "$out.err" | tr '\n' ' ') |"
          fi
        done
      done
      ;;
    *)
      echo "unknown case $case (2d, 3d or correction)" >&2
      exit 2
      ;;
  esac
done
