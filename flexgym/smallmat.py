"""Small dense products for numba kernels.

numba maps ``@`` to BLAS, which costs microseconds of call overhead on 3x3 operands and refuses
mixed real/complex operands (needed by complex-step tangents). These loops are inlined instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def mv(a, x):
    """a @ x."""
    z = a[0, 0] * x[0] * 0.0
    out = np.full(a.shape[0], z)
    for i in range(a.shape[0]):
        acc = z
        for j in range(a.shape[1]):
            acc += a[i, j] * x[j]
        out[i] = acc
    return out


@njit(cache=True, inline="always")
def mtv(a, x):
    """a.T @ x."""
    z = a[0, 0] * x[0] * 0.0
    out = np.full(a.shape[1], z)
    for j in range(a.shape[1]):
        acc = z
        for i in range(a.shape[0]):
            acc += a[i, j] * x[i]
        out[j] = acc
    return out


@njit(cache=True, inline="always")
def mm(a, b):
    """a @ b."""
    z = a[0, 0] * b[0, 0] * 0.0
    out = np.full((a.shape[0], b.shape[1]), z)
    for i in range(a.shape[0]):
        for k in range(a.shape[1]):
            aik = a[i, k]
            for j in range(b.shape[1]):
                out[i, j] += aik * b[k, j]
    return out


@njit(cache=True, inline="always")
def mtm(a, b):
    """a.T @ b."""
    z = a[0, 0] * b[0, 0] * 0.0
    out = np.full((a.shape[1], b.shape[1]), z)
    for k in range(a.shape[0]):
        for i in range(a.shape[1]):
            aki = a[k, i]
            for j in range(b.shape[1]):
                out[i, j] += aki * b[k, j]
    return out
