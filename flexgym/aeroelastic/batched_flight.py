"""Moved to :mod:`flexgym.linear.batched_flight` (the linear model's package); this alias is kept
for one release and warns on import."""

from flexgym.deprecation import moved_module

moved_module(__name__, "flexgym.linear.batched_flight")
