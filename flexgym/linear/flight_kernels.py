"""Compiled Eq. (14) time step, shared by the single-aircraft and the batched flight.

One step of the monolithic Eq. 14 flight (flexgym.linear.flight), per aircraft:

1. predictor of the frame at t_{n+1} from the rates at t_n: ζ₁ = ζ ⊗ exp(½ ω Δt),
   r₁ = r + Δt C^{GA}(ζ_{½}) v;
2. the modal Newmark step (compiled Newton, structure/modal_kernels.py) with the generalized
   forces Q = Q_aero0 + C_m x + D_δ δδ + D_δ̇ δ̇ + D_g g + Q_grav(ζ) + T Q_T and the load stiffness
   K_load = K_const + ∂Q_grav/∂y (ζ) + T K_T, gravity and gust at the predicted (ζ₁, r₁);
3. the same step again from t_n with gravity and gust at the frame that step 2 reached
   (one correction);
4. the aerodynamic input w = [y; u; β − β_trim; δ − δ_trim; δ̇; g] and the one product
   [x⁺; F; C_m x⁺] = M [x; w] with the stacked M = [[A, B], [C_F, D_F], [C_m A, C_m B]]
   (state update, total aerodynamic force, and the known force of the next step);
5. the flight outputs (FlightOutputs.as_row order).

All constant matrices travel as one tuple (:func:`step_constants`); the per-aircraft state as
rows of batch arrays, so the single aircraft is the batch of one. No BLAS call is made inside the
kernels (plain loops), so no thread pool is touched by a step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from flexgym.rotations import quaternion_step, quaternion_to_euler, quaternion_to_rotation
from flexgym.structure.modal_kernels import modal_newmark_solve

#: columns of an output row (FlightOutputs.as_row order)
N_OUT = 28


class StepConstants(NamedTuple):
    """The constant arrays and scalars the kernels read (see module docstring)."""

    mass: np.ndarray  # modal mass (m, m)
    # the β-dependent tensors, structure.modal_kernels.rate_tensors (flat: numba's parallel
    # loops take no nested tuples)
    c_by_rate: np.ndarray
    gyr_blocks: np.ndarray
    gyr_pairs: np.ndarray
    gyr_weight: np.ndarray
    elastic: np.ndarray
    k_stif: np.ndarray  # modal stiffness (m, m)
    phi_r: np.ndarray  # β = Φ_R u (6, m)
    f0: np.ndarray  # modal equilibrium force (m,)
    load_damping: np.ndarray  # the aerodynamic forces ∝ u, β (m, m)
    load_stiffness: np.ndarray  # constant part (m, m)
    gravity_stiffness: np.ndarray  # ∂Q_grav/∂y per component of g_A (m, m, 3)
    thrust_stiffness: np.ndarray  # per newton of thrust (m, m)
    forces0: np.ndarray  # trim aerodynamic forces at the trim frame rates (m,)
    gravity0: np.ndarray  # Q_grav per component of g_A (m, 3)
    thrust0: np.ndarray  # per newton of thrust (m,)
    control_forces: np.ndarray  # ∂Q/∂δ (m, n_c)
    rate_forces: np.ndarray  # ∂Q/∂δ̇ (m, n_c)
    gust_forces: np.ndarray  # ∂Q/∂g (m, n_g)
    beta_trim: np.ndarray  # (6,)
    dt: float
    gamma: float
    beta_newmark: float
    tol: float
    max_iterations: int
    gravity: float
    tip_rows: np.ndarray
    tip0: np.ndarray
    root0: np.ndarray
    root_rows: np.ndarray
    total_force0: np.ndarray
    total_mass: float


def step_constants(fm, integ, dt: float, gravity: float) -> StepConstants:
    """The constants of one flight model and its modal integrator (see module docstring)."""
    p, b = fm.plant, fm.plant.blocks
    m = integ.modal.n_modes
    d_u, d_beta = p.D[:m, b["u"]], p.D[:m, b["beta"]]
    c = np.ascontiguousarray
    return StepConstants(
        c(integ.mass), *integ.rates, c(integ.k_stif), c(integ.phi_r), c(integ.f0),
        c(-(d_u + d_beta @ integ.phi_r)),  # load damping: the aerodynamic forces ∝ u, β
        c(fm.stiffness_aero - p.D[:m, b["y"]]),  # constant load stiffness
        c(fm.gravity_stiffness), c(fm.thrust_stiffness),
        c(fm.q_aero0 - d_beta @ fm.beta0),
        c(fm.gravity0), c(fm.thrust0),
        c(p.D[:m, b["controls"]] + fm.control_forces), c(p.D[:m, b["rates"]]),
        c(p.D[:m, b["gust_z"].start : b["gust_y"].stop]),
        c(fm.beta0), float(dt), float(integ.gamma), float(integ.beta_n), float(integ.tol),
        int(integ.max_iterations), float(gravity),
        c(fm.tip_rows), c(fm.tip0), c(fm.root0), c(fm.root_rows), c(fm.total_force0),
        float(fm.mass),
    )  # fmt: skip


def stacked_product_matrix(fm, m: int) -> np.ndarray:
    """M = [[A, B], [C_F, D_F], [C_m A, C_m B]]: [x; w] -> [x⁺; F; C_m x⁺] (see docstring)."""
    p = fm.plant
    cm = p.C[:m]
    top = np.hstack([p.A, p.B])
    return np.ascontiguousarray(
        np.vstack([top, np.hstack([p.C[m : m + 3], p.D[m : m + 3]]), cm @ top])
    )


# ---- per-aircraft pieces ---------------------------------------------------------------------
@njit(cache=True, fastmath=True, error_model="numpy")
def _matvec_add(a, x, out):
    """out += a @ x (plain loops: no BLAS thread pool)."""
    for i in range(a.shape[0]):
        acc = 0.0
        for j in range(a.shape[1]):
            acc += a[i, j] * x[j]
        out[i] += acc


@njit(cache=True, error_model="numpy")
def _frame_beta(phi_r, u):
    beta = np.zeros(6)
    _matvec_add(phi_r, u, beta)
    return beta


@njit(cache=True, error_model="numpy")
def predict_frame(P, u, quat, pos):
    """(ζ₁, r₁) at t_{n+1} from the rates at t_n (step 1)."""
    h = P.dt
    beta = _frame_beta(P.phi_r, u)
    q1 = quaternion_step(quat, beta[3:], h)
    r_half = quaternion_to_rotation(quaternion_step(quat, beta[3:], 0.5 * h))
    pos1 = pos.copy()
    _matvec_add(h * r_half, beta[:3], pos1)
    return q1, pos1


@njit(cache=True, error_model="numpy")
def modal_loads(P, quat, cx, d_ctrl, rates, thrust, gust):
    """Generalized forces (m,) fixed over the step and the load stiffness (m, m)."""
    gravity = P.gravity
    r = quaternion_to_rotation(quat)
    g_a = gravity * r[2, :]  # C^{AG} (0, 0, g)
    q = P.forces0 + cx
    _matvec_add(P.control_forces, d_ctrl, q)
    _matvec_add(P.rate_forces, rates, q)
    _matvec_add(P.gust_forces, gust, q)
    _matvec_add(P.gravity0, g_a, q)
    q += thrust * P.thrust0
    m = q.shape[0]
    k_grav = P.gravity_stiffness
    kl = P.load_stiffness + thrust * P.thrust_stiffness
    for i in range(m):
        for j in range(m):
            kl[i, j] += (
                k_grav[i, j, 0] * g_a[0] + k_grav[i, j, 1] * g_a[1] + k_grav[i, j, 2] * g_a[2]
            )
    return q, kl


@njit(cache=True, error_model="numpy")
def modal_pass(P, y0, u0, a0, quat0, pos0, quat_at, cx, d_ctrl, rates, thrust, gust, guess, lu,
               piv):  # fmt: skip
    """One compiled Newmark step from t_n with gravity at ``quat_at`` (steps 2 and 3), Newton
    started from ``guess`` (empty: the predictor) and the factors ``lu, piv`` (empty: none);
    returns (y, u, a, iterations (−1: failed), ζ, r, lu, piv) at t_{n+1}."""
    phi_r, h = P.phi_r, P.dt
    q, kl = modal_loads(P, quat_at, cx, d_ctrl, rates, thrust, gust)
    tensors = (P.c_by_rate, P.gyr_blocks, P.gyr_pairs, P.gyr_weight, P.elastic)
    y, u, a, it, lu, piv = modal_newmark_solve(
        P.mass, tensors, P.k_stif, phi_r, P.f0, q, y0, u0, a0, h, P.gamma, P.beta_newmark, P.tol,
        P.max_iterations, kl, P.load_damping, guess, lu, piv,
    )  # fmt: skip
    # the frame from the midpoint rates (structure/dynamic.py advance_frame)
    b0 = _frame_beta(phi_r, u0)
    b1 = _frame_beta(phi_r, u)
    w_mid = 0.5 * (b0[3:] + b1[3:])
    v_mid = 0.5 * (b0[:3] + b1[:3])
    quat1 = quaternion_step(quat0, w_mid, h)
    r_half = quaternion_to_rotation(quaternion_step(quat0, w_mid, 0.5 * h))
    pos1 = pos0.copy()
    _matvec_add(h * r_half, v_mid, pos1)
    return y, u, a, it, quat1, pos1, lu, piv


@njit(cache=True, error_model="numpy")
def aero_input(P, y, u, beta, d_ctrl, rates, gust, w):
    """w = [y; u; β − β_trim; δ − δ_trim; δ̇; g] into ``w`` (step 4)."""
    m, nc = y.shape[0], d_ctrl.shape[0]
    beta_trim = P.beta_trim
    w[:m] = y
    w[m : 2 * m] = u
    k = 2 * m
    for j in range(6):
        w[k + j] = beta[j] - beta_trim[j]
    k += 6
    w[k : k + nc] = d_ctrl
    w[k + nc : k + 2 * nc] = rates
    w[k + 2 * nc :] = gust


@njit(cache=True, error_model="numpy")
def _wrap_near(angle, previous):
    return previous + (angle - previous + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True, error_model="numpy")
def output_row(P, y, u, a, quat, pos, time, force, wind, euler_prev, has_prev, iterations, row):
    """FlightOutputs.as_row of one aircraft into ``row`` (step 5; flight_io.air_data)."""
    phi_r, gravity, mass = P.phi_r, P.gravity, P.total_mass
    tip_rows, tip0, root0, root_rows = P.tip_rows, P.tip0, P.root0, P.root_rows
    force0 = P.total_force0
    beta = _frame_beta(phi_r, u)
    c_ga = quaternion_to_rotation(quat)
    v_air = beta[:3].copy()
    for i in range(3):  # v − C^{AG} wind
        v_air[i] -= c_ga[0, i] * wind[0] + c_ga[1, i] * wind[1] + c_ga[2, i] * wind[2]
    speed = np.sqrt(v_air[0] ** 2 + v_air[1] ** 2 + v_air[2] ** 2)
    euler = quaternion_to_euler(quat)
    if has_prev:
        for i in range(3):
            euler[i] = _wrap_near(euler[i], euler_prev[i])
    roots = root0.copy()
    for w in range(2):
        for k in range(3):
            for j in range(y.shape[0]):
                roots[w, k] += root_rows[w, k, j] * y[j]
    tip = tip0.copy()
    tip_acc = np.zeros(2)
    for w in range(2):
        for j in range(y.shape[0]):
            tip[w] += tip_rows[w, j] * y[j]
            tip_acc[w] += tip_rows[w, j] * a[j]
    f = force0 + force
    row[0] = time
    row[1:4] = pos
    row[4:7] = euler
    row[7:10] = beta[3:]
    row[10] = speed
    row[11] = np.arctan2(v_air[2], v_air[0])
    row[12] = np.arcsin(min(1.0, max(-1.0, v_air[1] / max(speed, 1e-12))))
    row[13:15] = tip
    row[15:18] = roots[0]
    row[18:21] = f
    row[21] = iterations
    row[22] = -roots[0, 1]
    row[23] = roots[1, 1]
    row[24:26] = tip_acc
    row[26] = -f[2] / (mass * gravity) if gravity != 0.0 else 0.0
    row[27] = 1.0


# ---- batch kernels (one row per aircraft; ``active`` members only) ---------------------------
@njit(cache=True, error_model="numpy")
def batch_predict(P, active, u, quat, pos, quat1, pos1):
    for i in range(active.shape[0]):
        if active[i]:
            quat1[i], pos1[i] = predict_frame(P, u[i], quat[i], pos[i])


@njit(cache=True, error_model="numpy")
def _member_pass(P, i, y, u, a, quat, pos, quat_at, cx, d_ctrl, rates, thrust, gust, guess, lu,
                 piv):  # fmt: skip
    return modal_pass(P, y[i], u[i], a[i], quat[i], pos[i], quat_at, cx[i], d_ctrl[i], rates[i],
                      thrust[i], gust[i], guess, lu, piv)  # fmt: skip


@njit(cache=True, error_model="numpy")
def _good(it, y, u):
    return it >= 0 and np.all(np.isfinite(y)) and np.all(np.isfinite(u))


@njit(cache=True, error_model="numpy")
def batch_pass(P, active, warm, y, u, a, quat, pos, quat_at, cx, d_ctrl, rates, thrust, gust,
               y1, u1, a1, quat1, pos1, iterations, lus, pivs):  # fmt: skip
    """Steps 2/3 for every active member; the results go to the *1 arrays (a failed member:
    iterations −1, its state untouched); ``warm``: Newton starts from y1 and the factors in
    ``lus, pivs`` (the first pass's, which it stores there)."""
    none, no_lu, no_piv = np.empty(0), np.empty((0, 0)), np.empty(0, np.int64)
    for i in range(active.shape[0]):
        if active[i]:
            guess = y1[i].copy() if warm else none
            lu_i, piv_i = (lus[i], pivs[i]) if warm else (no_lu, no_piv)
            yi, ui, ai, it, qi, pi, lu_i, piv_i = _member_pass(
                P, i, y, u, a, quat, pos, quat_at[i], cx, d_ctrl, rates, thrust, gust, guess,
                lu_i, piv_i,
            )  # fmt: skip
            iterations[i] = it if _good(it, yi, ui) else -1
            if iterations[i] >= 0:
                y1[i], u1[i], a1[i], quat1[i], pos1[i] = yi, ui, ai, qi, pi
                lus[i], pivs[i] = lu_i, piv_i


@njit(cache=True, error_model="numpy")
def batch_inputs(P, active, y, u, d_ctrl, rates, gust, w):
    for i in range(active.shape[0]):
        if active[i]:
            beta = _frame_beta(P.phi_r, u[i])
            aero_input(P, y[i], u[i], beta, d_ctrl[i], rates[i], gust[i], w[i])


@njit(cache=True, error_model="numpy")
def _calm_member(P, i, y, u, a, quat, pos, cx, d_ctrl, rates, thrust, gust0, w, iterations):
    """Steps 1-3 and the input assembly of member i in still air, in place; a failed Newton
    step leaves its state (iterations −1)."""
    q1, _ = predict_frame(P, u[i], quat[i], pos[i])
    no_lu, no_piv = np.empty((0, 0)), np.empty(0, np.int64)
    yi, ui, ai, it, qa, pa, lu, piv = _member_pass(
        P, i, y, u, a, quat, pos, q1, cx, d_ctrl, rates, thrust, gust0, np.empty(0), no_lu, no_piv
    )
    if _good(it, yi, ui):  # the correction, Newton started from the first pass and its factors
        yi, ui, ai, it, qa, pa, lu, piv = _member_pass(
            P, i, y, u, a, quat, pos, qa, cx, d_ctrl, rates, thrust, gust0, yi, lu, piv
        )
    if not _good(it, yi, ui):
        iterations[i] = -1
        return
    iterations[i] = it
    y[i], u[i], a[i], quat[i], pos[i] = yi, ui, ai, qa, pa
    aero_input(P, yi, ui, _frame_beta(P.phi_r, ui), d_ctrl[i], rates[i], gust0[i], w[i])


@njit(cache=True, error_model="numpy")
def batch_calm_step(P, active, y, u, a, quat, pos, cx, d_ctrl, rates, thrust, gust0, w,
                    iterations):  # fmt: skip
    """:func:`_calm_member` for every active member (still air: no gust evaluation between
    the passes)."""
    for i in range(active.shape[0]):
        if active[i]:
            _calm_member(P, i, y, u, a, quat, pos, cx, d_ctrl, rates, thrust, gust0, w, iterations)


@njit(cache=True, error_model="numpy", parallel=True)
def batch_calm_step_parallel(P, active, y, u, a, quat, pos, cx, d_ctrl, rates, thrust, gust0, w,
                             iterations):  # fmt: skip
    """:func:`batch_calm_step` with the members shared among numba's threads (large batches)."""
    for i in prange(active.shape[0]):
        if active[i]:
            _calm_member(P, i, y, u, a, quat, pos, cx, d_ctrl, rates, thrust, gust0, w, iterations)


@njit(cache=True, error_model="numpy")
def batch_outputs(P, active, y, u, a, quat, pos, time, force, wind, euler_prev, has_prev,
                  iterations, rows):  # fmt: skip
    for i in range(active.shape[0]):
        if active[i]:
            output_row(P, y[i], u[i], a[i], quat[i], pos[i], time[i], force[i], wind[i],
                       euler_prev[i], has_prev[i], iterations[i], rows[i])  # fmt: skip
            euler_prev[i] = rows[i, 4:7]
            has_prev[i] = True


class SplitMatrix:
    """The stacked product matrix in two parts: its dense rows as a dense block (``dense``,
    rows ``dense_rows``) and the other rows in CSR (``data``, ``indices``, ``indptr``, rows
    ``sparse_rows``). The full linear UVLM's bound-circulation rows are dense, its wake rows
    only convect (one entry each): dense storage reads half the bytes of CSR for the former."""

    def __init__(self, mat: np.ndarray, dense_fraction: float = 0.5) -> None:
        import scipy.sparse as sp

        nnz = np.count_nonzero(mat, axis=1)
        dense = nnz > dense_fraction * mat.shape[1]
        self.dense_rows = np.flatnonzero(dense)
        self.sparse_rows = np.flatnonzero(~dense)
        self.dense = np.ascontiguousarray(mat[self.dense_rows])
        csr = sp.csr_matrix(mat[self.sparse_rows])
        self.data, self.indices = csr.data, csr.indices.astype(np.int64)
        self.indptr = csr.indptr.astype(np.int64)
        self.shape = mat.shape

    def arrays(self) -> tuple:
        return (self.dense, self.dense_rows, self.data, self.indices, self.indptr,
                self.sparse_rows)  # fmt: skip


@njit(cache=True, fastmath=True, error_model="numpy")
def product_rows(split, x, w, out):
    """out[i] = M @ [x[i]; w[i]] for every row, M given as SplitMatrix.arrays() (plain loops:
    no BLAS thread pool, for single aircraft and small batches)."""
    dense, dense_rows, data, indices, indptr, sparse_rows = split
    n = x.shape[1]
    v = np.empty(n + w.shape[1])
    for i in range(x.shape[0]):
        v[:n] = x[i]
        v[n:] = w[i]
        for kk in range(dense_rows.shape[0]):
            acc = 0.0
            for j in range(v.shape[0]):
                acc += dense[kk, j] * v[j]
            out[i, dense_rows[kk]] = acc
        for kk in range(sparse_rows.shape[0]):
            acc = 0.0
            for p in range(indptr[kk], indptr[kk + 1]):
                acc += data[p] * v[indices[p]]
            out[i, sparse_rows[kk]] = acc


@njit(cache=True, error_model="numpy")
def set_controls(dt, active, new, trim_ctrl, delta, d_ctrl, rates):
    """The active members' new deflections ``new``: their rates (new − δ)/Δt, then δ = new and
    δ − δ_trim, in place (every step path calls this)."""
    inv_dt = 1.0 / dt
    for i in range(active.shape[0]):
        if active[i]:
            for j in range(new.shape[1]):
                rates[i, j] = (new[i, j] - delta[i, j]) * inv_dt
                delta[i, j] = new[i, j]
                d_ctrl[i, j] = new[i, j] - trim_ctrl[j]


@njit(cache=True, error_model="numpy")
def batch_calm_full(P, active, split, new, trim_ctrl, delta, y, u, a, quat, pos, time, x, cx,
                    force, d_ctrl, rates, thrust, gust0, w, iterations, wind, euler_prev,
                    has_prev, rows):  # fmt: skip
    """The whole step of small batches in still air in one call: the new deflections ``new``
    of the active members (:func:`set_controls`), :func:`batch_calm_step`, the aerodynamic
    product by loops (``split``: SplitMatrix.arrays()) and the output rows; a failed member
    keeps its state and row (iterations −1). Returns how many active members failed or have a
    non-finite row (0: nothing to report)."""
    set_controls(P.dt, active, new, trim_ctrl, delta, d_ctrl, rates)
    batch_calm_step(P, active, y, u, a, quat, pos, cx, d_ctrl, rates, thrust, gust0, w, iterations)
    r, m = x.shape[1], y.shape[1]
    out = np.empty((1, r + 3 + m))
    bad = 0
    for i in range(active.shape[0]):
        if not active[i]:
            continue
        if iterations[i] < 0:
            bad += 1
            continue
        product_rows(split, x[i : i + 1], w[i : i + 1], out)
        x[i] = out[0, :r]
        force[i] = out[0, r : r + 3]
        cx[i] = out[0, r + 3 :]
        time[i] += P.dt
        output_row(P, y[i], u[i], a[i], quat[i], pos[i], time[i], force[i], wind[i],
                   euler_prev[i], has_prev[i], iterations[i], rows[i])  # fmt: skip
        euler_prev[i] = rows[i, 4:7]
        has_prev[i] = True
        if not np.all(np.isfinite(rows[i])):
            bad += 1
    return bad
