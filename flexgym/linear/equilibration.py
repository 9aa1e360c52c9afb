"""Row and column equilibration of sparse matrices: the scaling that the monolithic system's
solve (:mod:`flexgym.linear.monolithic`) and its stability analysis
(:mod:`flexgym.linear.stability`) apply before a sparse LU, so that the structure's, the rigid
body's and the wake's rows, whose entries differ by orders of magnitude, pivot on comparable
numbers."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def equilibration(*mats) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scale factors (one pass each) making the largest entry of every row and
    column of |M_1| + |M_2| + ... equal to 1."""
    total = sum(abs(m).tocsr() for m in mats)
    r = np.asarray(total.max(axis=1).todense()).ravel()
    r = 1.0 / np.where(r > 0, r, 1.0)
    scaled = sp.diags(r) @ total
    c = np.asarray(scaled.max(axis=0).todense()).ravel()
    return r, 1.0 / np.where(c > 0, c, 1.0)
