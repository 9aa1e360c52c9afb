"""Moved to :mod:`flexgym.fidelity` (the fidelity factory, above the nonlinear engine and the
linear model); this alias is kept for one release and warns on import."""

from flexgym.deprecation import moved_module

moved_module(__name__, "flexgym.fidelity")
