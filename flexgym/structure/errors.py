"""Typed errors of the structural solvers."""

from __future__ import annotations

from typing import Any


class BeamInputError(ValueError):
    """A beam model or its loads are ill-defined (the message names the offending item)."""


class ConvergenceError(RuntimeError):
    """A Newton iteration did not converge.

    Attributes carry the diagnostics: ``state`` (the last iterate), ``residual`` (its residual
    vector), ``history`` (residual norms per iteration) and ``info`` (solver-specific details).
    """

    def __init__(
        self,
        message: str,
        state: Any = None,
        residual: Any = None,
        history: list[float] | None = None,
        info: dict | None = None,
    ) -> None:
        super().__init__(message)
        self.state = state
        self.residual = residual
        self.history = history or []
        self.info = info or {}
