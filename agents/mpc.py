"""Linear MPC for gust-load alleviation on the identified reduced model, solved by OSQP.

The same augmented model as the LQG of :mod:`agents.lqg` (the identified plant, the gust delay
line 5-20 m ahead and its shaping filter) and the same Kalman filter; at every step a quadratic
program over the next ``horizon`` actions (flaps together, elevator; action units):

    minimize   Σ_{i=1..N} x_i' Q x_i + Σ_{i=0..N−1} u_i' R u_i  (+ x_N' P x_N, P the LQR's)
    subject to x_{i+1} = A x_i + B u_i from the current estimate x̂_{k|k},
               |u_i| ≤ 1 (the deflection limits), |u_i − u_{i−1}| ≤ rate · Δt / δ_max
               (the rate limits), u_{−1} = the deflection flown last,

condensed to the actions (the states eliminated) and solved by OSQP (Stellato et al. 2020),
set up once (the Hessian and the constraint matrix are constant) and updated with the linear
term and the rate bounds each step, warm-started. Q and R are the LQG's weights, so without the
limits the MPC is the LQG; within them it plans on the limits instead of clipping. With preview
the filter knows the gust 5-20 m ahead (10 steps); the rest of the horizon uses the shaping
filter's prediction.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from agents.lqg import GustLQG, augmented, design_lqg, state_weight


class MPCSolverError(RuntimeError):
    """OSQP did not solve the step's quadratic program (its status in the message)."""


class GustMPC:
    """Callable obs -> action (3,) with ``reset()`` and ``fresh()``; ``solve_ms``: the QP times
    of the episode."""

    def __init__(self, model: dict, horizon: int = 20, r: float = 1.0, gust_scale: float = 10.0,
                 preview: bool = False, moment_weight: float = 100.0,
                 **filter_kw) -> None:  # fmt: skip
        import control
        import osqp

        self._design = dict(model=model, horizon=horizon, r=r, gust_scale=gust_scale,
                            preview=preview, moment_weight=moment_weight, **filter_kw)
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon!r}")
        self.filter: GustLQG = design_lqg(model, r=r, gust_scale=gust_scale, preview=preview,
                                          moment_weight=moment_weight, **filter_kw)  # fmt: skip
        a, b, _, _, c_out, _ = augmented(model, gust_scale, preview)
        q = state_weight(c_out, moment_weight)
        _, p, _ = control.dlqr(a, b, q, r * np.eye(2))
        nx, nu, n = a.shape[0], 2, horizon
        # X = Sx x0 + Su U, X = (x_1..x_N), U = (u_0..u_{N−1})
        sx = np.zeros((n * nx, nx))
        su = np.zeros((n * nx, n * nu))
        power = np.eye(nx)
        for i in range(n):
            power = a @ power
            sx[i * nx : (i + 1) * nx] = power
        for i in range(n):
            col = b
            for j in range(i, n):
                su[j * nx : (j + 1) * nx, i * nu : (i + 1) * nu] = col
                col = a @ col
        qbar = sp.block_diag([q] * (n - 1) + [np.asarray(p)]).toarray()
        hess = 2.0 * (su.T @ qbar @ su + r * np.eye(n * nu))
        self._f = 2.0 * su.T @ qbar @ sx  # q_osqp = f x0
        diff = sp.eye(n * nu) - sp.eye(n * nu, k=-nu)  # u_i − u_{i−1}
        self._a = sp.vstack([sp.eye(n * nu), diff]).tocsc()
        self.rate_step = self.filter.rate_step
        self._box = np.ones(n * nu)
        self._rate = np.tile(self.rate_step, n)
        self.horizon, self.preview = n, preview
        self.info = {**self.filter.info, "horizon": n, "controller": "mpc"}
        self._solver = osqp.OSQP()
        self._solver.setup(sp.csc_matrix(np.triu(hess)), np.zeros(n * nu), self._a,
                           *self._bounds(np.zeros(2)), verbose=False, warm_starting=True,
                           eps_abs=1e-6, eps_rel=1e-6, max_iter=20000, polishing=False)  # fmt: skip
        self.reset()

    def _bounds(self, previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo_rate, hi_rate = -self._rate.copy(), self._rate.copy()
        lo_rate[:2] += previous
        hi_rate[:2] += previous
        return np.r_[-self._box, lo_rate], np.r_[self._box, hi_rate]

    def reset(self) -> None:
        self.filter.reset()
        self.solve_ms: list[float] = []

    def fresh(self) -> GustMPC:
        """An independent copy (its own filter state and OSQP workspace, which cannot be
        deep-copied): one per episode flown side by side."""
        return GustMPC(**self._design)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        import time

        f = self.filter
        y = f.measurement(obs)
        xk = f.x + f.M @ (y - f.C @ f.x)
        lo, hi = self._bounds(f.act)
        self._solver.update(q=self._f @ xk, l=lo, u=hi)
        t0 = time.perf_counter()
        res = self._solver.solve(raise_error=False)
        self.solve_ms.append(1e3 * (time.perf_counter() - t0))
        status = res.info.status
        if status not in ("solved", "solved inaccurate"):
            raise MPCSolverError(f"OSQP: {status} after {res.info.iter} iterations "
                                 f"(estimate norm {np.linalg.norm(xk):.3g})")  # fmt: skip
        cmd = np.clip(res.x[:2], -1.0, 1.0)  # within the limits to the solver's tolerance
        f.act = f.act + np.clip(cmd - f.act, -f.rate_step, f.rate_step)
        f.x = f.A @ xk + f.B @ f.act
        return np.array([cmd[0], cmd[0], cmd[1]], dtype=np.float32)
