"""Overhead of the Python binding on `meshless.operators`: the wall time of the Python call
(array in, checks, the library's pipeline, and the `D` scipy matrices of the gradient) against
the library's own wall time of `ops::pipeline::build_operators` inside the same call
(`report["timings"]["total"]`, measured in Rust). Medians over repetitions.

    python bench/python/operators_overhead.py [n] [repetitions]

Defaults: 10⁶ Halton nodes of the unit square, DMLS order 1, no boundary, h = 2.52 (1/n)^{1/2}
(the BENCHMARKS.md set-up of `meshless operators --n 1000000 --gradient dmls --boundary none
--h-factor 2.52`).
"""

import statistics
import sys
import time

import meshless

n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
repetitions = int(sys.argv[2]) if len(sys.argv) > 2 else 5
points = meshless.cloud(n=n)
python, rust = [], []
for _ in range(repetitions):
    start = time.perf_counter()
    ops = meshless.operators(points, gradient="dmls", spacing_factor=2.52)
    gradient = ops.gradient
    python.append(time.perf_counter() - start)
    rust.append(ops.report["timings"]["total"])
    del ops, gradient
p, r = statistics.median(python), statistics.median(rust)
print(f"n = {n}, {repetitions} repetitions: Python call {p:.3f} s, library pipeline {r:.3f} s, "
      f"overhead {100 * (p / r - 1):.1f} % ({p - r:.3f} s)")
