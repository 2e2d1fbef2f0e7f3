#!/usr/bin/env bash
# 2 ranks × 1 thread against 1 rank × 2 threads (and the serial library) on the 3-D peer
# Poisson problem (issue 17), each configuration timed `--rounds` times round-robin; prints
# one line per run and writes the JSON reports to bench/petsc/results/ranks-<n>.jsonl.
#
#   bash bench/petsc/ranks.sh [--n 60000] [--rounds 3] [--solver amg] [--bin PATH]
#
# Needs PETSc (bash .ci/install-petsc); builds the CLI with the petsc feature unless --bin.
set -euo pipefail
cd "$(dirname "$0")/../.."
n=60000 rounds=3 solver=amg bin=""
while [ $# -gt 0 ]; do
  case "$1" in
    --n) n="$2"; shift 2 ;;
    --rounds) rounds="$2"; shift 2 ;;
    --solver) solver="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -z "$bin" ]; then
  cargo build --release -p meshless-cli --features petsc
  bin=target/release/meshless
fi
case_file=$(mktemp --suffix=.toml)
sed -e "s/^kind = \"cg\"/kind = \"$solver\"/" examples/poisson-peer-3d.toml > "$case_file"
mkdir -p bench/petsc/results
results="bench/petsc/results/ranks-$n.jsonl"
: > "$results"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
run() {  # label, threads, ranks (0: the serial library, no PETSc)
  local label="$1" threads="$2" ranks="$3" json
  if [ "$ranks" = 0 ]; then
    json=$(RAYON_NUM_THREADS="$threads" "$bin" solve "$case_file" --n "$n" --json --quiet)
  else
    # Open MPI binds each rank to one core when there are at most 2 ranks: right for
    # single-threaded ranks (2 x 1 thread at 4.9e5 nodes: 68 s bound, 86 s unbound), but it
    # puts both threads of a 2-thread rank on one core (shape functions at 6e4 nodes: 2.24 s
    # bound, 1.40 s unbound), so a multi-threaded rank runs unbound.
    local binding=core
    [ "$threads" -gt 1 ] && binding=none
    json=$(RAYON_NUM_THREADS="$threads" mpirun --oversubscribe --bind-to "$binding" -n "$ranks" \
      "$bin" solve "$case_file" --n "$n" --json --quiet --petsc)
  fi
  echo "$json" | python3 -c "
import json, sys
r = json.load(sys.stdin)
p = r.get('petsc', {})
mem = p.get('peak_memory_per_rank') or [0]
print(f\"$label: total {r['timings']['total_s']:.2f} s (solve {r['timings']['solve_s']:.2f} s, assembly {r['timings']['assembly_s']:.2f} s), \"
      f\"{r['solver']['iterations']} it, l2_mesh {r['errors']['l2_mesh']:.3e}, peak memory per rank {[round(m / 2**20) for m in mem]} MiB, \"
      f\"wall per rank {[round(s, 2) for s in p.get('seconds_per_rank', [])]}\")
json.dump({'label': '$label', 'report': r}, open('$results', 'a')); open('$results', 'a').write('\n')
"
}
echo "load: $(uptime)"
for round in $(seq "$rounds"); do
  run "serial library ($solver, 2 threads)" 2 0
  run "PETSc 1 rank x 2 threads" 2 1
  run "PETSc 2 ranks x 1 thread" 1 2
done
rm -f "$case_file"
