"""Shared test configuration."""

from hypothesis import settings

# numba compiles each kernel on first call; a per-example deadline would count the compile time.
settings.register_profile("flexgym", deadline=None, max_examples=60, derandomize=True)
settings.load_profile("flexgym")
