"""Quick start: the thesis's Poisson test (§4.2, eq. 4.10) from Python, as
`meshless solve examples/poisson-square.toml` (EFG Gauss-MLS, Nitsche boundary conditions).

    python examples/python/poisson_quickstart.py
"""

import pathlib

import numpy as np

import meshless

case = pathlib.Path(__file__).resolve().parents[1] / "poisson-square.toml"
report, fields = meshless.solve_case(case, n=2500)
print(f"{report['n_nodes']} nodes: relative L² error {report['errors']['l2_cloud']:.3e}")

# The same problem as a dict with the case-file schema; the fields come back as arrays.
report, fields = meshless.solve_case({
    "cloud": {"n": 2500},
    "mesh": {"builder": "structured", "cells_per_node": 2.5},
    "discretisation": {"formulation": "efg-gauss", "stabilisation": 10.0},
    "problem": {"exact": "sin(4*PI*x) * sin(8*PI*y)", "neumann": "y >= 0.5"},
})
error = fields["solution"] - fields["exact"]
print(f"relative L² error {np.linalg.norm(error) / np.linalg.norm(fields['exact']):.3e} "
      f"(report: {report['errors']['l2_cloud']:.3e}), solver {report['solver']['kind']}, "
      f"{report['timings']['total_s']:.2f} s")
