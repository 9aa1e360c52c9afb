"""Interface quasi-Newton acceleration of the aero-structure coupling iteration (IQN-ILS).

The strongly coupled step solves the fixed point x = H(x) of the interface map H (vertex forces
→ structure step → lattice → UVLM step → vertex forces) with residual r(x) = H(x) − x. The plain
iteration x ← H(x) contracts only by the spectral radius of H's Jacobian J (about 0.15 for the
HALE under a new aileron command every step: 4 passes to 1e-3). IQN-ILS (Degroote, Bathe &
Vierendeels 2009, *Comput. Struct.* 87:793) learns the inverse Jacobian of r from the secant
pairs of earlier passes: with columns ΔR = r_{i+1} − r_i and ΔX̃ = H(x_{i+1}) − H(x_i),

    c = argmin ‖ΔR c + r_k‖₂,      x_{k+1} = H(x_k) + ΔX̃ c,

which for a linear H is the Newton step on the span of the columns (exact once they span the
error). The pairs of the last ``reuse`` time steps are kept (IQN-ILS with reuse, Degroote &
Vierendeels 2011): J changes little from step to step, so the first update of a new step is
already close to Newton's. Nearly dependent columns (newest kept first) are filtered out by a QR
with a relative threshold. When a pass increases the residual, the old steps' pairs are dropped
and the step is finished by the plain iteration: either the pairs describe another state, or the
residual has reached the solvers' noise floor (the structure's Newton tolerance), where the
secant pairs are noise that the least squares would amplify. The converged fixed point is the
plain iteration's; only the number of passes (and the error left at the same tolerance) changes.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular

__all__ = ["InterfaceQuasiNewton"]

#: a column is kept only if its part orthogonal to the newer kept columns is at least this
#: fraction of its norm (:func:`_filtered_qr`); smaller ones make the least squares ill-conditioned
FILTER = 1e-6


class InterfaceQuasiNewton:
    """IQN-ILS for one fixed-point problem solved repeatedly (once per time step).

    Use: :meth:`start_step` at each time step, then for every evaluated pass
    ``x_next = update(x, h)`` with h = H(x) (or :meth:`observe` alone for the pass that met
    the tolerance); :meth:`end_step` keeps the step's pairs for the
    next steps; :meth:`reset` forgets everything (a new flight).
    ``reuse``: time steps whose pairs are kept (0: within-step only). ``first_relaxation``: the
    factor ω of x ← x + ω r while no pair is known (1 = the plain iteration).
    """

    def __init__(self, reuse: int = 8, first_relaxation: float = 1.0,
                 max_columns: int = 100) -> None:  # fmt: skip
        if not (isinstance(reuse, (int, np.integer)) and reuse >= 0):
            raise ValueError(f"reuse must be an integer >= 0, got {reuse!r}")
        if not (np.isfinite(first_relaxation) and 0.0 < first_relaxation < 2.0):
            raise ValueError(f"first_relaxation must be in (0, 2), got {first_relaxation!r}")
        if not (isinstance(max_columns, (int, np.integer)) and max_columns >= 1):
            raise ValueError(f"max_columns must be an integer >= 1, got {max_columns!r}")
        self.reuse = int(reuse)
        self.first_relaxation = float(first_relaxation)
        self.max_columns = int(max_columns)
        self.reset()

    def reset(self) -> None:
        """Forget all secant pairs (a new flight must not depend on the previous one)."""
        self._old: list[tuple[list[np.ndarray], list[np.ndarray]]] = []  # newest step first
        self.start_step()

    def start_step(self) -> None:
        self._dr: list[np.ndarray] = []  # this step's ΔR columns, newest first
        self._dh: list[np.ndarray] = []  # and ΔX̃
        self._prev: tuple[np.ndarray, np.ndarray] | None = None  # (r, h) of the last pass
        self._prev_norm = np.inf
        self._plain = False
        self.used_pairs = False

    def end_step(self) -> None:
        # a step that fell back to the plain iteration ended among noisy pairs: not kept
        if self._dr and self.reuse and not self._plain:
            self._old.insert(0, (self._dr, self._dh))
            del self._old[self.reuse :]
        self.start_step()

    @property
    def n_columns(self) -> int:
        """Pairs available to the next update (this step's and the kept ones)."""
        return len(self._dr) + sum(len(dr) for dr, _ in self._old)

    def update(self, x: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The next iterate after the pass x → h = H(x) (1-D arrays of the same length)."""
        self.observe(x, h)
        return self.next_iterate()

    def observe(self, x: np.ndarray, h: np.ndarray) -> None:
        """Record the pass x → h = H(x) (also the last, converged one: its pair serves the
        next steps)."""
        r = h - x
        norm = float(np.linalg.norm(r))
        if self._prev is not None:
            r_prev, h_prev = self._prev
            self._dr.insert(0, r - r_prev)
            self._dh.insert(0, h - h_prev)
        if norm > self._prev_norm:
            # the residual grew: the kept pairs describe another state, or the residual is at
            # the solvers' noise floor, where secant pairs are noise and least squares on them
            # amplifies it; the plain (contracting) iteration finishes the step
            self._old.clear()
            self._plain = True
        self._prev, self._prev_norm = (r, h), norm

    def next_iterate(self) -> np.ndarray:
        """The iterate after the last observed pass (``used_pairs`` says whether secant pairs
        shaped it or it is the plain relaxation step)."""
        if self._prev is None:
            raise RuntimeError("observe() a pass before asking for the next iterate")
        self.used_pairs = False
        r, h = self._prev
        dr = self._dr + [c for cols, _ in self._old for c in cols]
        dh = self._dh + [c for _, cols in self._old for c in cols]
        if not dr or self._plain:
            return self.plain_iterate()
        cap = min(self.max_columns, r.size)  # more columns than unknowns are dependent
        q, upper, keep = _filtered_qr(dr[:cap])
        if not keep:
            return self.plain_iterate()
        c = solve_triangular(upper, -(q.T @ r))
        x_next = h + np.column_stack([dh[i] for i in keep]) @ c
        if not np.all(np.isfinite(x_next)):  # never hand a NaN to the solvers: plain step
            self._old.clear()
            return self.plain_iterate()
        self.used_pairs = True
        return x_next

    def plain_iterate(self) -> np.ndarray:
        """x + ω r after the last observed pass: the plain (under-relaxed) iteration."""
        r, h = self._prev
        return h - r + self.first_relaxation * r


def _filtered_qr(columns: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """QR of the columns kept by the filter, taken one at a time, newest first: a column is
    dropped when its part orthogonal to the columns already kept is below ``FILTER`` of its
    norm (Haelterman et al. 2016, QR2 filter). Returns Q (n x k), R (k x k) and the kept
    indices. Gram-Schmidt against the kept columns, twice ("twice is enough", Giraud et al.
    2005), so that Q stays orthonormal to round-off."""
    n, m = columns[0].size, len(columns)
    q, upper, keep = np.empty((n, m)), np.zeros((m, m)), []
    for i, col in enumerate(columns):
        size = float(np.linalg.norm(col))
        if not (size > 0.0 and np.isfinite(size)):
            continue
        k = len(keep)
        rest, proj = col.copy(), np.zeros(k)
        for _ in range(2):
            step = q[:, :k].T @ rest
            rest -= q[:, :k] @ step
            proj += step
        left = float(np.linalg.norm(rest))
        if left <= FILTER * size:
            continue
        q[:, k] = rest / left
        upper[:k, k], upper[k, k] = proj, left
        keep.append(i)
    k = len(keep)
    return q[:, :k], upper[:k, :k], keep
