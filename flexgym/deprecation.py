"""Renamed keyword arguments: the old name keeps working for one version, with a warning."""

from __future__ import annotations

import warnings


def renamed(owner: str, old: str, new: str, old_value, value):
    """``value``, or ``old_value`` (with a DeprecationWarning) when the caller used ``old=``.

    ``old_value`` is None when the old keyword was not given.
    """
    if old_value is None:
        return value
    warnings.warn(f"{owner}: the keyword {old}= is renamed {new}=", DeprecationWarning,
                  stacklevel=3)  # fmt: skip
    return old_value


def moved_module(old: str, new: str) -> None:
    """Make the module ``old`` an alias of ``new`` for one release, with a DeprecationWarning.

    Called from the old module's file: it imports ``new`` and puts it in ``sys.modules`` under
    the old name, so that ``import old``, ``from old import x`` and attribute access (monkey
    patches included) reach the one new module, never a copy of it.
    """
    import importlib
    import sys

    module = importlib.import_module(new)
    warnings.warn(f"{old} moved to {new}", DeprecationWarning, stacklevel=3)
    sys.modules[old] = module
