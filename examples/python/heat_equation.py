"""The gradient operator as scipy sparse matrices in your own PDE code: the heat equation
u_t = Δu on the unit square with insulated walls (∇u·n = 0), implicit Euler in time.

With `V_i ∇_i u = Σ_j A_ij u_j`, the weak form of −Δ (thesis eq. 4.27) is the stiffness
`K = Σ_k A_kᵀ diag(V)⁻¹ A_k` and the mass matrix is `diag(V)`; each step solves
`(diag(V) + Δt K) u⁺ = diag(V) u`. The natural boundary condition is the Neumann one, so
`u₀ = cos(πx) cos(πy)` decays as `exp(−2π² t)`.

    python examples/python/heat_equation.py
"""

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

import meshless

ops = meshless.operators(meshless.cloud(n=2500), gradient="dmls", boundary="row").correct()
x, v = ops.points, ops.volumes
inverse_volumes = scipy.sparse.diags_array(1.0 / v)
stiffness = sum(a.T @ inverse_volumes @ a for a in ops.gradient)
mass = scipy.sparse.diags_array(v)

dt, steps = 1e-3, 50
step = scipy.sparse.linalg.splu((mass + dt * stiffness).tocsc())
u = np.cos(np.pi * x[:, 0]) * np.cos(np.pi * x[:, 1])
exact_shape = u.copy()
for _ in range(steps):
    u = step.solve(v * u)

t = dt * steps
# The implicit Euler decay of the exact mode, and the continuous one.
discrete_time = (1.0 / (1.0 + 2.0 * np.pi**2 * dt)) ** steps
exact = exact_shape * discrete_time
error = np.sqrt(np.sum(v * (u - exact) ** 2) / np.sum(v * exact**2))
print(f"{x.shape[0]} nodes, h = {ops.h:.4f}, Stokes error {ops.stokes_error():.2e} (corrected)")
print(f"t = {t}: amplitude {u @ (v * exact_shape) / (exact_shape @ (v * exact_shape)):.5f}, "
      f"implicit Euler {discrete_time:.5f}, exact exp(-2π²t) {np.exp(-2 * np.pi**2 * t):.5f}")
print(f"relative L² error against the implicit-Euler mode: {error:.2e}")
