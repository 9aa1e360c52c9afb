"""Moved to :mod:`flexgym.linear.flight` (the linear model's own package); this alias is kept
for one release and warns on import."""

from flexgym.deprecation import moved_module

moved_module(__name__, "flexgym.linear.flight")
