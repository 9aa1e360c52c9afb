"""Small dense products for numba kernels.

numba maps ``@`` to BLAS, which costs microseconds of call overhead on 3x3 operands and refuses
mixed real/complex operands (needed by complex-step tangents). These loops are inlined instead.

The functions (suffix ``3``) work on 3-vectors ``(x, y, z)`` and 3x3 matrices as row tuples
``((a00, a01, a02), (a10, ...), ...)``. Tuples are stack values in numba: no allocation, and
LLVM keeps them in registers. They are generic over float/complex, and mixed operands specialize
(a real factor times a complex one costs half a complex product), which the complex-step kernels
exploit. ``v3``/``m3`` read array views into tuples.
"""

from __future__ import annotations

from numba import njit

# ---- fixed-size tuple algebra (stack values, complex-safe) --------------------------------------


@njit(cache=True, inline="always")
def v3(a):
    """3-vector (array or tuple) as a tuple."""
    return (a[0], a[1], a[2])


@njit(cache=True, inline="always")
def m3(a):
    """3x3 array as a tuple of row tuples."""
    return ((a[0, 0], a[0, 1], a[0, 2]), (a[1, 0], a[1, 1], a[1, 2]), (a[2, 0], a[2, 1], a[2, 2]))


@njit(cache=True, inline="always")
def add3(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, inline="always")
def sub3(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, inline="always")
def scale3(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, inline="always")
def dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, inline="always")
def mv3(a, x):
    """a @ x."""
    return (dot3(a[0], x), dot3(a[1], x), dot3(a[2], x))


@njit(cache=True, inline="always")
def mtv3(a, x):
    """a.T @ x."""
    return (
        a[0][0] * x[0] + a[1][0] * x[1] + a[2][0] * x[2],
        a[0][1] * x[0] + a[1][1] * x[1] + a[2][1] * x[2],
        a[0][2] * x[0] + a[1][2] * x[1] + a[2][2] * x[2],
    )


@njit(cache=True, inline="always")
def mm3(a, b):
    """a @ b (rows of the product are a's rows times b)."""
    return (mtv3(b, a[0]), mtv3(b, a[1]), mtv3(b, a[2]))


@njit(cache=True, inline="always")
def mv6(s, a, b):
    """s @ [a; b] for a 6x6 array s and two 3-tuples; returns the two halves."""
    x = (a[0], a[1], a[2], b[0], b[1], b[2])
    return (
        (_row6(s, 0, x), _row6(s, 1, x), _row6(s, 2, x)),
        (_row6(s, 3, x), _row6(s, 4, x), _row6(s, 5, x)),
    )


@njit(cache=True, inline="always")
def _row6(s, i, x):
    return (
        s[i, 0] * x[0]
        + s[i, 1] * x[1]
        + s[i, 2] * x[2]
        + s[i, 3] * x[3]
        + s[i, 4] * x[4]
        + s[i, 5] * x[5]
    )
