"""One-line progress notes for slow first runs (trim, modes, Eq. 14 model, kernel compilation).

A new user's first ``gym.make`` compiles the numba kernels and builds the cached models (about
two minutes on two cores) and would otherwise look hung. The notes go to the ``flexgym`` logger,
which prints them on stderr unless the application configured logging itself; silence them with
``logging.getLogger("flexgym").setLevel(logging.WARNING)``.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from collections.abc import Iterator
from pathlib import Path

logger = logging.getLogger("flexgym")
if not logger.handlers and not logging.getLogger().handlers:  # nobody configured logging
    _handler = logging.StreamHandler(sys.stderr)
    _handler.setFormatter(logging.Formatter("flexgym: %(message)s"))
    logger.addHandler(_handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False


@contextlib.contextmanager
def step(what: str, expect: str) -> Iterator[None]:
    """Log ``what`` and how long it is expected to take before, and the time taken after."""
    logger.info("%s (not cached; %s) ...", what, expect)
    t0 = time.perf_counter()
    yield
    logger.info("%s: done in %.1f s", what, time.perf_counter() - t0)


def announce_compilation() -> None:
    """Say so when numba has no compiled kernels of this code yet (the first run compiles)."""
    import numba

    folder = numba.config.CACHE_DIR
    if folder and not any(Path(folder).rglob("*.nbi")):
        logger.info("first run of this code: numba compiles the kernels into %s (about 80 s on "
                    "two cores, once)", folder)  # fmt: skip
