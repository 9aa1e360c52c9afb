"""Compiled residual and Newmark iteration matrix of the modal equations (Eq. 8-9).

R = M ü + C(β) u + K(β) y + f0 − q,  β = Φ_R u,
C_il = c_ilr β_r,  K_il = k^stif_il + k^gyr_ilrs β_r β_s,
∂R/∂u = C + (c_ilr u_l + 2 k_ilrs β_s y_l) Φ_R[r, j],
S = c0 K + c1 ∂R/∂u + c2 M.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=True)
def modal_residual_jacobian(mass, c, k_stif, k_gyr, phi_r, f0, q, y, u, a, c0, c1, c2, gyr):
    """Residual (m,) and iteration matrix (m, m); ``gyr`` False skips k^gyr (mean axes)."""
    m = y.shape[0]
    beta = phi_r @ u
    cm = np.zeros((m, m))
    cu = np.zeros((m, 6))  # c_ilr u_l
    for i in range(m):
        for l in range(m):
            acc = 0.0
            for r in range(6):
                acc += c[i, l, r] * beta[r]
                cu[i, r] += c[i, l, r] * u[l]
            cm[i, l] = acc
    km = k_stif.copy()
    ky = np.zeros((m, 6))  # 2 k_ilrs β_s y_l
    if gyr:
        for i in range(m):
            for l in range(m):
                kk = 0.0
                for r in range(6):
                    t = 0.0
                    for s in range(6):
                        t += k_gyr[i, l, r, s] * beta[s]
                    kk += t * beta[r]
                    ky[i, r] += 2.0 * t * y[l]
                km[i, l] += kk
    res = mass @ a + cm @ u + km @ y + f0 - q
    jac = c0 * km + c1 * (cm + (cu + ky) @ phi_r) + c2 * mass
    return res, jac, beta


@njit(cache=True, fastmath=True)
def modal_newmark_solve(mass, c, k_stif, k_gyr, phi_r, f0, q, y, u, a, c1, c2, gyr, tol, max_it):
    """Newton loop of one Newmark step for generalized forces ``q`` fixed over the step.

    ``y, u, a`` are the predictor; returns the converged (y, u, a) and the iteration count
    (−1 if not converged). Keeps the whole loop compiled: the step costs tens of µs.
    """
    scale = 1.0 + np.abs(y).max()
    for it in range(1, max_it + 1):
        res, jac, _ = modal_residual_jacobian(
            mass, c, k_stif, k_gyr, phi_r, f0, q, y, u, a, 1.0, c1, c2, gyr
        )
        if not np.all(np.isfinite(res)):
            return y, u, a, -1
        dx = np.linalg.solve(jac, -res)
        y = y + dx
        u = u + c1 * dx
        a = a + c2 * dx
        if np.abs(dx).max() <= tol * scale:
            return y, u, a, it
    return y, u, a, -1
