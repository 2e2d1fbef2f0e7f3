#!/usr/bin/env bash
# Scaling tables of issue 11 item 5: the whole `meshless solve` (cloud + shape functions +
# assembly + solve + errors, one process each) of the peer problems in their contract
# configuration (examples/poisson-peer.toml: EFG, AMG-CG; examples/poisson-peer-3d.toml: EFG,
# Jacobi CG), and the full least-norm correction (bench/examples/correction_scaling.rs, direct
# solver with the ordering ORDERING, default amd), with wall time and peak RSS per run and the
# least-squares exponent of time against nodes.
#
#   bash bench/scaling.sh [2d|3d|correction]...   (default: all three)
#
# Sizes (interior nodes `--n`) by environment: SIZES_2D (default "10000 30000 100000 300000
# 1000000"), SIZES_3D ("10000 30000 100000"), SIZES_CORRECTION ("10000 30000 100000 300000").
# Binaries: MESHLESS (default target/release/meshless), CORRECTION
# (target/release/examples/correction_scaling, built with
# `cargo build --release -p meshless-bench --features hand-run --example correction_scaling`).
# Each run is capped at LIMIT_GIB (default 12) GiB of address space (prlimit); a run that hits
# the cap is reported as such and ends that series. Expected runtime with the defaults: about 15 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
meshless=${MESHLESS:-target/release/meshless}
correction=${CORRECTION:-target/release/examples/correction_scaling}
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(2d 3d correction)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
limit_gib=${LIMIT_GIB:-12}
limit=$((limit_gib * 1024 * 1024 * 1024))

# Least-squares slope of log(time) against log(nodes) over the "nodes seconds" lines of $1.
exponent() {
  awk '{x = log($1); y = log($2); n++; sx += x; sy += y; sxx += x * x; sxy += x * y}
       END {if (n > 1) printf "%.2f", (n * sxy - sx * sy) / (n * sxx - sx * sx); else print "–"}' "$1"
}

for case in "${cases[@]}"; do
  points="$scratch/$case.points"
  : >"$points"
  case $case in
    2d | 3d)
      if [ "$case" = 2d ]; then
        example=examples/poisson-peer.toml sizes=${SIZES_2D:-10000 30000 100000 300000 1000000}
      else
        example=examples/poisson-peer-3d.toml sizes=${SIZES_3D:-10000 30000 100000}
      fi
      echo "$case: $example"
      echo "| n | nodes | matrix nnz | solver | iterations | l2_mesh | solve (s) | process (s) | peak RSS (MB) | kB / node |"
      echo "|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"
      for n in $sizes; do
        out="$scratch/$case-$n.json"
        if ! prlimit --as=$limit /usr/bin/time -f "%M %e" -o "$out.time" \
          "$meshless" solve "$example" --n "$n" --json --quiet >"$out" 2>"$out.err"; then
          echo "| $n | – | – | – | – | – | – | – | over $limit_gib GiB or failed: $(tail -c 160 "$out.err" | tr '\n' ' ') | – |"
          break
        fi
        read -r peak wall <"$out.time"
        nodes=$(jq .n_nodes "$out")
        echo "$nodes $wall" >>"$points"
        jq -r --arg n "$n" --arg peak "$peak" --arg wall "$wall" \
          '"| \($n) | \(.n_nodes) | \(.nnz) | \(.solver.kind) | \(.solver.iterations) | \(.errors.l2_mesh * 1e6 | round / 1e6) | \(.solver.seconds * 100 | round / 100) | \($wall) | \(($peak | tonumber) / 1024 | round) | \(($peak | tonumber) * 1.024 / .n_nodes * 10 | round / 10) |"' "$out"
      done
      ;;
    correction)
      ordering=${ORDERING:-amd}
      echo "correction: direct, ordering $ordering"
      echo "| n | nodes | factor entries | solves | Stokes after | correction (s) | process (s) | peak RSS (MB) |"
      echo "|---:|---:|---:|---:|---:|---:|---:|---:|"
      for n in ${SIZES_CORRECTION:-10000 30000 100000 300000}; do
        out="$scratch/correction-$n.json"
        if ! ORDERING=$ordering prlimit --as=$limit /usr/bin/time -f "%M %e" -o "$out.time" \
          "$correction" direct "$n" >"$out" 2>"$out.err"; then
          echo "| $n | – | – | – | – | – | – | over $limit_gib GiB or failed: $(tail -c 160 "$out.err" | tr '\n' ' ') |"
          break
        fi
        read -r peak wall <"$out.time"
        echo "$(jq .n_nodes "$out") $(jq .correction.seconds "$out")" >>"$points"
        jq -r --arg n "$n" --arg peak "$peak" --arg wall "$wall" \
          '"| \($n) | \(.n_nodes) | \(.correction.factor.factor_nnz) | \(.correction.iterations) | \(.correction.stokes_after) | \(.correction.seconds * 100 | round / 100) | \($wall) | \(($peak | tonumber) / 1024 | round) |"' "$out"
      done
      ;;
    *)
      echo "unknown case $case (2d, 3d or correction)" >&2
      exit 2
      ;;
  esac
  echo
  echo "$case: fitted exponent of time against nodes: $(exponent "$points")"
  echo
done
