"""Moved to :mod:`flexgym.coupling.mapping` (below both the engine and the aircraft builders);
this alias is kept for one release and warns on import."""

from flexgym.deprecation import moved_module

moved_module(__name__, "flexgym.coupling.mapping")
