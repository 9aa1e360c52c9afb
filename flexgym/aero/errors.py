"""Typed errors of the aerodynamic solver."""

from __future__ import annotations

__all__ = ["AeroSolverError"]


class AeroSolverError(RuntimeError):
    """The UVLM could not produce a valid solution (singular or ill-conditioned influence
    matrix, non-finite circulation or wake).  Never silently returned as NaN."""
