#!/usr/bin/env bash
# By-hand peer comparison (never run in CI): time gmsh's 2-D mesher on the unit disk at the
# sizes that give about 1e5 and 1e6 triangles, then import each mesh with `meshless mesh
# --input` to report its counts and quality. Needs gmsh (`apt-get install -y gmsh`) and a
# release build of the CLI (`cargo build --release`).
#
# Usage: bench/gmsh_disk.sh [path/to/meshless]
set -euo pipefail
meshless="${1:-${CARGO_TARGET_DIR:-target}/release/meshless}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# gmsh's triangles of size h: about (π / (√3/4)) / h² ≈ 7.26 / h² in the unit disk.
# Algorithms: 6 = Frontal-Delaunay (gmsh's default for 2-D), 5 = Delaunay.
for algorithm in ${GMSH_ALGORITHMS:-6 5}; do
for h in 0.00852 0.0027; do
    cat > "$work/disk.geo" <<GEO
SetFactory("OpenCASCADE");
Disk(1) = {0, 0, 0, 1.0};
Mesh.MeshSizeMin = $h;
Mesh.MeshSizeMax = $h;
Mesh.Algorithm = $algorithm;
GEO
    start=$(date +%s.%N)
    gmsh -2 -format msh41 -nt 1 -o "$work/disk.msh" "$work/disk.geo" > "$work/gmsh.log" 2>&1
    end=$(date +%s.%N)
    echo "gmsh algorithm $algorithm, h=$h: $(echo "$end - $start" | bc) s (wall, including start-up)"
    "$meshless" mesh --input "$work/disk.msh" --json | tr -d '\n' | sed 's/  */ /g'
    echo
done
done
