"""Shared by the benchmark scripts: machine facts for every result, and a robust timer."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import time
from collections.abc import Callable

import numba
import numpy as np
import scipy


def machine_info() -> dict:
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        commit = subprocess.check_output(["git", "rev-parse", "HEAD"], text=True).strip()
        dirty = subprocess.check_output(["git", "status", "--porcelain", "-uno"], text=True)
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = "unknown", ""
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],  # > cpu_count: timings are contended
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "git_commit": commit,
        "git_dirty": bool(dirty.strip()),
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def best_time(fn: Callable[[], object], n: int) -> float:
    """Best-of-n wall time (after a warm-up): robust to other processes on a shared machine."""
    fn()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.min(ts))
