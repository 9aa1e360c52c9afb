"""Compiled residual and Newmark iteration matrix of the modal equations (Eq. 8-9).

R = M ü + C(β) u + K(β) y + C_lin u + K_lin y + f0 − q,  β = Φ_R u,
C_il = c_ilr β_r,  K_il = k^stif_il + k^gyr_ilrs β_r β_s,
∂R/∂u = C + (c_ilr u_l + 2 k_ilrs β_s y_l) Φ_R[r, j],
S = c0 (K + K_lin) + c1 (∂R/∂u + C_lin) + c2 M.

C_lin, K_lin: constant matrices of external loads linear in the modal state (a linear
aerodynamic model coupled monolithically, load stiffness of the trim loads); zero otherwise.

The Newmark solve keeps its LU factors of S while Newton contracts fast (S changes by O(|Δx|)
near the solution) and can take them from the previous call (the second pass of an Eq. 14
step): most iterations then cost a residual and a back-substitution, not an S and its LU.
The β-dependent tensors are stored one contiguous block per rate (:func:`rate_tensors`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def rate_tensors(c: np.ndarray, k_gyr: np.ndarray | None, k_stif: np.ndarray) -> tuple:
    """The β-dependent tensors in the layout the kernels read (one contiguous block per rate):

    (c_by_rate (6, m, m): c_ilr with r first; gyr_blocks (p, m, n_e): k^gyr_il(rs) on the
    elastic columns l for the p pairs r ≤ s kept; pairs (p, 2): (r, s); pair_weight (p,): 1 on the
    diagonal, 2 off it (k^gyr is symmetric in r, s); elastic (n_e,): the columns l with
    k^stif_ll ≠ 0, the only ones K(β) has). ``k_gyr`` None (mean axes): no pairs.
    """
    m = c.shape[0]
    c_by_rate = np.ascontiguousarray(np.moveaxis(c, 2, 0))
    elastic = np.flatnonzero(np.diag(k_stif) != 0.0).astype(np.int64)
    pairs = []
    if k_gyr is not None:
        pairs = [(r, s) for r in range(6) for s in range(r, 6)
                 if np.any(k_gyr[:, elastic, r, s])]  # fmt: skip
    blocks = np.zeros((len(pairs), m, elastic.size))
    for p, (r, s) in enumerate(pairs):
        blocks[p] = k_gyr[:, elastic, r, s]
    weight = np.array([1.0 if r == s else 2.0 for r, s in pairs])
    return (c_by_rate, blocks, np.array(pairs, np.int64).reshape(-1, 2), weight, elastic)


@njit(cache=True, fastmath=True)
def frame_rates(phi_r, u):
    """β = Φ_R u."""
    beta = np.zeros(6)
    for r in range(6):
        acc = 0.0
        for j in range(u.shape[0]):
            acc += phi_r[r, j] * u[j]
        beta[r] = acc
    return beta


@njit(cache=True, fastmath=True)
def _rate_matrices(rates, k_stif, k_lin, c_lin, beta, y, u):
    """C(β) + C_lin, K(β) + K_lin and g = ∂(C u + K y)/∂β (m, 6): c_ilr u_l + 2 k_ilrs β_s y_l."""
    c_by_rate, blocks, pairs, weight, elastic = rates
    m, ne = y.shape[0], elastic.shape[0]
    cb = c_lin.copy()
    kb = k_stif + k_lin
    g = np.zeros((m, 6))
    for r in range(6):
        br = beta[r]
        cr = c_by_rate[r]
        for i in range(m):
            acc = 0.0
            for l in range(m):
                cb[i, l] += br * cr[i, l]
                acc += cr[i, l] * u[l]
            g[i, r] = acc
    if blocks.shape[0] > 0:
        ye = y[elastic]  # the elastic coordinates (K(β) has no rigid columns)
        ke = np.zeros((m, ne))
        for p in range(blocks.shape[0]):
            r, s = pairs[p, 0], pairs[p, 1]
            bp = weight[p] * beta[r] * beta[s]
            kp = blocks[p]
            for i in range(m):
                acc = 0.0
                for e in range(ne):
                    ke[i, e] += bp * kp[i, e]
                    acc += kp[i, e] * ye[e]
                g[i, r] += 2.0 * beta[s] * acc  # Σ_l k_ilrs y_l, symmetric in (r, s)
                if r != s:
                    g[i, s] += 2.0 * beta[r] * acc
        for i in range(m):
            for e in range(ne):
                kb[i, elastic[e]] += ke[i, e]
    return cb, kb, g


@njit(cache=True, fastmath=True)
def modal_residual_jacobian(mass, rates, k_stif, phi_r, f0, q, y, u, a, c0, c1, c2, k_lin, c_lin):
    """Residual (m,), iteration matrix (m, m) and β; ``rates``: :func:`rate_tensors`."""
    beta = frame_rates(phi_r, u)
    cb, kb, g = _rate_matrices(rates, k_stif, k_lin, c_lin, beta, y, u)
    m = y.shape[0]
    res = f0 - q
    jac = np.empty((m, m))
    for i in range(m):
        ri = 0.0
        for l in range(m):
            ri += mass[i, l] * a[l] + cb[i, l] * u[l] + kb[i, l] * y[l]
            acc = 0.0
            for r in range(6):
                acc += g[i, r] * phi_r[r, l]
            jac[i, l] = c0 * kb[i, l] + c1 * (cb[i, l] + acc) + c2 * mass[i, l]
        res[i] += ri
    return res, jac, beta


@njit(cache=True, fastmath=True)
def modal_residual(mass, rates, k_stif, phi_r, f0, q, y, u, a, k_lin, c_lin):
    """The residual alone (no iteration matrix): M a + (C(β) + C_lin) u + (K(β) + K_lin) y + f0
    − q."""
    c_by_rate, blocks, pairs, weight, elastic = rates
    beta = frame_rates(phi_r, u)
    m, ne = y.shape[0], elastic.shape[0]
    res = f0 - q
    for i in range(m):
        acc = 0.0
        for l in range(m):
            acc += mass[i, l] * a[l] + c_lin[i, l] * u[l] + (k_stif[i, l] + k_lin[i, l]) * y[l]
        res[i] += acc
    for r in range(6):
        br = beta[r]
        cr = c_by_rate[r]
        for i in range(m):
            acc = 0.0
            for l in range(m):
                acc += cr[i, l] * u[l]
            res[i] += br * acc
    if blocks.shape[0] > 0:
        ye = y[elastic]  # the elastic coordinates (K(β) has no rigid columns)
        for p in range(blocks.shape[0]):
            bp = weight[p] * beta[pairs[p, 0]] * beta[pairs[p, 1]]
            kp = blocks[p]
            for i in range(m):
                acc = 0.0
                for e in range(ne):
                    acc += kp[i, e] * ye[e]
                res[i] += bp * acc
    return res


@njit(cache=True, error_model="numpy")  # a singular matrix gives inf/NaN (caught), no raise
def lu_factor_small(a):
    """LU factors of ``a`` with partial pivoting (a copy; ``piv[k]``: the row swapped with k):
    for the 26 x 26 modal systems, cheaper than a LAPACK call's copies and checks."""
    n = a.shape[0]
    lu = a.copy()
    piv = np.empty(n, np.int64)
    for k in range(n):
        p = k
        big = abs(lu[k, k])
        for i in range(k + 1, n):
            v = abs(lu[i, k])
            if v > big:
                big, p = v, i
        piv[k] = p
        if p != k:
            for j in range(n):
                t = lu[k, j]
                lu[k, j] = lu[p, j]
                lu[p, j] = t
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, n):
            f = lu[i, k] * inv
            lu[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    lu[i, j] -= f * lu[k, j]
    return lu, piv


@njit(cache=True, error_model="numpy")
def lu_solve_small(lu, piv, b):
    """x = a⁻¹ b from :func:`lu_factor_small`'s factors (b is not changed)."""
    n = b.shape[0]
    x = b.copy()
    for k in range(n):  # P b: the rows were swapped whole, so all swaps come first
        p = piv[k]
        if p != k:
            t = x[k]
            x[k] = x[p]
            x[p] = t
    for k in range(n):
        xk = x[k]
        for i in range(k + 1, n):
            x[i] -= lu[i, k] * xk
    for k in range(n - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, n):
            acc -= lu[k, j] * x[j]
        x[k] = acc / lu[k, k]
    return x


#: a kept iteration matrix is refreshed when a Newton step shrinks by less than this factor
REUSE_CONTRACTION = 1e-2
#: a step taken with a kept matrix is accepted when its estimated remaining error (contraction
#: times step) is below this many units of round-off of the state's scale (ε = 2.2e-16), so that
#: the accepted state is the Newton one to round-off (a Newton step's remaining error is of the
#: order of its square)
REUSE_ACCEPT_ULPS = 2.0


# no fastmath here: the driver has few flops, and with it the whole solve measured 1.6x slower
# (39 against 25 µs) and its finiteness check could be assumed away
@njit(cache=True)
def modal_newmark_solve(
    mass, rates, k_stif, phi_r, f0, q, y0, u0, a0, h, gam, bn, tol, max_it, k_lin, c_lin, guess,
    lu, piv,
):  # fmt: skip
    """One Newmark step (predictor q̈ = 0, then Newton) for generalized forces ``q`` fixed over
    the step, from (y0, u0, a0) at t_n; returns (y, u, a) at t_{n+1}, the iteration count
    (−1 if not converged) and the LU factors of the last iteration matrix.

    ``guess``: the y to start Newton from (an (m,) array; empty: the predictor). ``lu, piv``:
    factors to start from (an empty ``lu``: none). The iteration matrix is factored on the first
    iteration (unless given) and kept while each step shrinks by REUSE_CONTRACTION or more, else
    refreshed; such a step costs the residual alone. A Newton step (fresh matrix) is accepted
    below the tolerance as always (its remaining error is of the order of its square); a step
    with a kept matrix only once contraction x step is below REUSE_ACCEPT_ULPS x ε x scale, so
    that the accepted state is the Newton one to round-off. The whole step is compiled: it
    costs tens of µs.
    """
    c1 = gam / (bn * h)
    c2 = 1.0 / (bn * h * h)
    y_pred = y0 + h * u0 + (0.5 - bn) * h * h * a0
    u_pred = u0 + (1.0 - gam) * h * a0
    scale = 1.0 + np.abs(y_pred).max()
    accept = REUSE_ACCEPT_ULPS * np.finfo(np.float64).eps * scale
    y = guess.copy() if guess.shape[0] == y0.shape[0] else y_pred.copy()
    u = u_pred + c1 * (y - y_pred)  # the Newmark relations hold at every iterate
    a = c2 * (y - y_pred)
    fresh = lu.shape[0] != y0.shape[0]
    last = -1.0  # the previous step's size (−1: none yet)
    for it in range(1, max_it + 1):
        if fresh:
            res, jac, _ = modal_residual_jacobian(
                mass, rates, k_stif, phi_r, f0, q, y, u, a, 1.0, c1, c2, k_lin, c_lin
            )
            lu, piv = lu_factor_small(jac)
        else:
            res = modal_residual(mass, rates, k_stif, phi_r, f0, q, y, u, a, k_lin, c_lin)
        if not np.all(np.isfinite(res)):
            return y, u, a, -1, lu, piv
        dx = lu_solve_small(lu, piv, -res)
        y = y + dx
        u = u + c1 * dx
        a = a + c2 * dx
        size = np.abs(dx).max()
        known = last > 0.0
        if size <= tol * scale:
            if fresh or size == 0.0 or (known and size * size <= accept * last):
                return y, u, a, it, lu, piv
        # keep the matrix after a first step (nothing to compare yet) or a fast contraction
        fresh = known and size > REUSE_CONTRACTION * last
        last = size
    return y, u, a, -1, lu, piv
