"""Direct solve of the beam's Newton matrix as a banded block bordered by the rigid-body rows.

With the nodes numbered along the members, the structural block A of the Newmark Newton matrix
is banded (HALE, 384 structural DoF: half-bandwidth 17); free flight borders it with the six
rigid-body rows and columns. LAPACK's banded LU with partial pivoting (``dgbtrf``) factorizes A,
and the 6 x 6 Schur complement S = D - C A⁻¹ B closes the border::

    [A  B] [x]   [f]        z = A⁻¹ f,   X = A⁻¹ B,
    [C  D] [y] = [g]   ->   y = S⁻¹ (g - C z),   x = z - X y.

The same solution as a sparse LU to round-off, at a fraction of its cost for these sizes (HALE,
factorization and one solve: 0.37 against SuperLU's 0.83 ms in free flight, 0.11 against 0.99 ms
clamped). A block of a
structure that is not banded (half-bandwidth above a quarter of its size) is left to SuperLU.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

__all__ = ["BandedLayout", "BandedFactorization"]

#: a block whose half-bandwidth exceeds this fraction of its size is not treated as banded
MAX_BAND_FRACTION = 0.25


class BandedFactorization:
    """The factorized matrix; ``solve(rhs)`` as SuperLU's (raises RuntimeError if singular)."""

    def __init__(self, layout: BandedLayout, values: np.ndarray) -> None:
        lay = layout
        ab = np.zeros((lay.ldab, lay.n_band))
        ab.reshape(-1)[lay.band_target] = values[lay.band_source]
        self._lu, self._piv, info = lapack.dgbtrf(ab, lay.kl, lay.ku, overwrite_ab=1)
        if info > 0:
            raise RuntimeError(f"Factor is exactly singular (dgbtrf info={info})")
        self.layout = lay
        if lay.n_border:
            nb, nr = lay.n_band, lay.n_border
            border = np.zeros(nb * nr + nr * nb + nr * nr)
            border[lay.border_target] = values[lay.border_source]
            b = border[: nb * nr].reshape(nb, nr)
            self._c = border[nb * nr : 2 * nb * nr].reshape(nr, nb)
            d = border[2 * nb * nr :].reshape(nr, nr)
            self._x = self._band_solve(b)
            schur = d - self._c @ self._x
            self._schur = sla.lu_factor(schur, check_finite=False)
            if not np.all(np.isfinite(self._schur[0])) or np.any(np.diag(self._schur[0]) == 0.0):
                raise RuntimeError("Factor is exactly singular (rigid-body Schur complement)")

    def _band_solve(self, rhs: np.ndarray) -> np.ndarray:
        lay = self.layout
        x, info = lapack.dgbtrs(self._lu, lay.kl, lay.ku, rhs, self._piv)
        if info != 0:  # pragma: no cover - argument errors only
            raise RuntimeError(f"dgbtrs failed (info={info})")
        return x

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        lay = self.layout
        nb = lay.n_band
        z = self._band_solve(rhs[:nb])
        if not lay.n_border:
            return z
        y = sla.lu_solve(self._schur, rhs[nb:] - self._c @ z, check_finite=False)
        return np.concatenate([z - self._x @ y, y])


class BandedLayout:
    """Where each stored entry of a fixed CSC pattern goes in the banded storage and the border.

    ``entries, indices, indptr, shape``: the CSC layout of :meth:`BeamModel.sparse_matrix` (the
    value of stored entry k is ``blocks.reshape(-1)[entries[k]]``); ``n_border``: the trailing
    rows and columns kept as the dense border (6 in free flight, 0 clamped)."""

    def __init__(self, csc_layout: tuple, n_border: int) -> None:
        entries, indices, indptr, shape = csc_layout
        n = shape[0]
        nb = n - n_border
        cols = np.repeat(np.arange(n), np.diff(indptr))
        rows = np.asarray(indices, dtype=np.int64)
        band = (rows < nb) & (cols < nb)
        off = rows[band] - cols[band]
        self.kl = int(max(off.max(initial=0), 0))
        self.ku = int(max(-off.min(initial=0), 0))
        self.n_band, self.n_border = nb, n_border
        self.ldab = 2 * self.kl + self.ku + 1
        # LAPACK band storage: A[i, j] at ab[kl + ku + i - j, j] (row-major flat index)
        self.band_target = (self.kl + self.ku + off) * nb + cols[band]
        self.band_source = entries[band]
        r, c = rows[~band], cols[~band]
        nr = n_border
        top = (r < nb) & (c >= nb)  # B: structural rows, rigid columns
        left = (r >= nb) & (c < nb)  # C
        target = np.where(top, r * nr + (c - nb),
                          np.where(left, nb * nr + (r - nb) * nb + c,
                                   2 * nb * nr + (r - nb) * nr + (c - nb)))  # fmt: skip
        self.border_target = target
        self.border_source = entries[~band]

    @classmethod
    def for_pattern(cls, csc_layout: tuple | None, n_border: int) -> BandedLayout | None:
        """The layout, or None when the structural block is not banded enough to pay."""
        if csc_layout is None:
            return None
        lay = cls(csc_layout, n_border)
        if max(lay.kl, lay.ku) > MAX_BAND_FRACTION * max(lay.n_band, 1):
            return None
        return lay

    def factorize(self, blocks: np.ndarray) -> BandedFactorization:
        return BandedFactorization(self, blocks.reshape(-1))
