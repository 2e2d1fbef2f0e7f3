"""The Stokes error ‖∇*1‖ grows under refinement (thesis Fig. 2.4 / 4.12), and the least-norm
correction (Defs. 2.21–2.22) removes it: Halton clouds of the unit square with a boundary row,
DMLS order 1, SPH and renormalised SPH. Plots with matplotlib when it is installed.

    python examples/python/stokes_sweep.py [stokes.png]
"""

import sys

import numpy as np

import meshless

sizes = [900, 2500, 4900, 10000]
gradients = ["sph", "rsph1", "dmls"]
errors = {g: [] for g in gradients}
h = []
for n in sizes:
    points = meshless.cloud(n=n)
    for g in gradients:
        ops = meshless.operators(points, gradient=g, boundary="row")
        errors[g].append(ops.stokes_error())
    h.append(ops.h)
    corrected = ops.correct().stokes_error()
    print(f"n = {n:6d}  h = {ops.h:.4f}  " + "  ".join(
        f"{g} {errors[g][-1]:8.2f}" for g in gradients) + f"  dmls corrected {corrected:.1e}")

for g in gradients:
    slope = np.polyfit(np.log(h), np.log(errors[g]), 1)[0]
    print(f"{g}: Stokes error ∝ h^{slope:.2f}")

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(0)
figure, axes = plt.subplots()
for g in gradients:
    axes.loglog(h, errors[g], "o-", label=g)
axes.set_xlabel("support radius h")
axes.set_ylabel("Stokes error ‖∇*1‖")
axes.legend()
output = sys.argv[1] if len(sys.argv) > 1 else "stokes.png"
figure.savefig(output, dpi=120)
print(f"wrote {output}")
