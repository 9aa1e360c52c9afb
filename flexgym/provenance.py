"""Where and with what a result was produced: machine, library versions, commit.

Every benchmark and validation script stores this next to its numbers.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
import scipy


def machine_info(repo: str | Path | None = None) -> dict:
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass

    def git(*cmd: str) -> str:
        try:
            return subprocess.run(["git", *cmd], cwd=repo, capture_output=True, text=True,
                                  check=True).stdout.strip()  # fmt: skip
        except (OSError, subprocess.CalledProcessError):
            return "unknown"

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],  # > cpu_count: timings are contended
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "git_commit": git("rev-parse", "HEAD"),
        "git_dirty_files": [ln[3:] for ln in git("status", "--porcelain", "-uno").splitlines()],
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
