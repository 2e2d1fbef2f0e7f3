"""Overhead of the Python binding on `meshless.operators`: the wall time of the Python call
(array in, checks, the library's pipeline, and the `D` scipy matrices of the gradient) against

- the same call made from Rust (`bench/examples/operators_call.rs`: the points checked and
  `ops::pipeline::build_operators`, one wall-clock span), run in a subprocess on the same
  points, interleaved with the Python calls so that both see the same load; and
- the library's own wall time of `build_operators` inside the Python call
  (`report["timings"]["total"]`), which leaves out the input checks that both calls make.

Medians over repetitions.

    python bench/python/operators_overhead.py [n] [repetitions] [RUST_BINARY]

`RUST_BINARY` is the built example (`cargo build --release -p meshless-bench --features
hand-run --example operators_call`, then `target/release/examples/operators_call`); without
it only the second comparison is made. Defaults: 10⁶ Halton nodes of the unit square, DMLS
order 1, no boundary, h = 2.52 (1/n)^{1/2} (the BENCHMARKS.md set-up of `meshless operators
--n 1000000 --gradient dmls --boundary none --h-factor 2.52`).
"""

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import meshless

n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
repetitions = int(sys.argv[2]) if len(sys.argv) > 2 else 5
binary = sys.argv[3] if len(sys.argv) > 3 else None
factor = 2.52
points = meshless.cloud(n=n)
python, pipeline, rust = [], [], []
with tempfile.TemporaryDirectory() as scratch:
    path = Path(scratch) / "points.f64"
    points.astype("<f8").tofile(path)
    for _ in range(repetitions):
        start = time.perf_counter()
        ops = meshless.operators(points, gradient="dmls", spacing_factor=factor)
        gradient = ops.gradient
        python.append(time.perf_counter() - start)
        pipeline.append(ops.report["timings"]["total"])
        nnz = gradient[0].nnz
        del ops, gradient
        if binary:
            out = subprocess.run([binary, str(path), str(factor), "1"], check=True,
                                 capture_output=True, text=True).stdout
            run = json.loads(out.splitlines()[-1])
            assert run["nnz"] == nnz, (run, nnz)
            rust.append(run["call"])
p, r = statistics.median(python), statistics.median(pipeline)
print(f"n = {n}, {repetitions} repetitions: Python call {p:.3f} s, library pipeline {r:.3f} s, "
      f"overhead {100 * (p / r - 1):.1f} % ({p - r:.3f} s)")
if rust:
    c = statistics.median(rust)
    print(f"  the same call from Rust {c:.3f} s: overhead {100 * (p / c - 1):.1f} % ({p - c:.3f} s)")
