"""Where and with what a result was produced: machine, library versions, commit, clean tree.

Every benchmark and validation script stores this next to its numbers, and refuses to write
results from a working tree whose source differs from its commit (``--allow-dirty`` overrides;
the results are then stamped ``"git_dirty": true`` with the changed files). Why: the HALE roll
results committed before this check were produced with an uncommitted edit (the momentum
projection switched on, see docs/hale.md), and nothing in them said so.

"Source" is every tracked file, plus untracked ``*.py`` files, outside :data:`OUTPUT_PATHS`
(results, figures and prose, which the scripts themselves rewrite and which do not change what
the code computes).

Typical use::

    prov = provenance.start(ROOT, allow_dirty=args.allow_dirty)  # before any work
    ...
    prov.write_json(RESULTS / "x.json", summary)  # re-checks, stamps commit and machine
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
import scipy

#: paths (relative to the repository root) whose changes do not make a result "dirty"
OUTPUT_PATHS = (
    "validation/results/",
    "benchmarks/results/",
    "agents/results/",
    "docs/",
    "README.md",
)


class DirtyTreeError(RuntimeError):
    """The working tree's source differs from its commit (or is not a git checkout)."""


def _git(repo: str | Path | None, *cmd: str) -> str | None:
    try:
        out = subprocess.run(["git", *cmd], cwd=repo, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout


def git_commit(repo: str | Path | None) -> str:
    """Full hash of HEAD, or ``"unknown"`` outside a git checkout."""
    out = _git(repo, "rev-parse", "HEAD")
    return out.strip() if out else "unknown"


def source_changes(repo: str | Path | None) -> list[str]:
    """Changed source files (see module docstring), relative to the repository root.

    Outside a git checkout the answer is ``["<not a git checkout>"]``: a result whose source
    cannot be named is treated as dirty.
    """
    out = _git(repo, "status", "--porcelain", "--untracked-files=all")
    if out is None:
        return ["<not a git checkout>"]
    changed = []
    for line in out.splitlines():  # "XY path" or "XY old -> new"; do not strip: X may be " "
        status, path = line[:2], line[3:].split(" -> ")[-1].strip('"')
        if status == "??" and not path.endswith(".py"):
            continue
        if not path.startswith(OUTPUT_PATHS):
            changed.append(path)
    return changed


def source_differs(repo: str | Path | None, a: str, b: str) -> list[str]:
    """Source files (outside :data:`OUTPUT_PATHS`) that differ between commits ``a`` and ``b``.

    Empty when two commits compute the same thing, so results of ``a`` stand for ``b``. An
    unknown commit counts as a difference.
    """
    out = _git(repo, "diff", "--name-only", a, b)
    if out is None:
        return [f"<cannot compare {a!r} with {b!r}>"]
    return [f for f in out.splitlines() if not f.startswith(OUTPUT_PATHS)]


def commit_stamp(repo: str | Path | None) -> dict:
    """``{"git_commit", "git_dirty"}`` of ``repo`` now: the short stamp of one record."""
    return {"git_commit": git_commit(repo), "git_dirty": bool(source_changes(repo))}


def machine_info(repo: str | Path | None = None) -> dict:
    """Platform, CPU, load, library versions, commit and changed source files."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    dirty = source_changes(repo)
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],  # > cpu_count: timings are contended
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "git_commit": git_commit(repo),
        "git_dirty": bool(dirty),
        "git_dirty_files": dirty,
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


@dataclass
class Provenance:
    """The commit a script started from; :meth:`check` refuses to write if that changed."""

    repo: Path
    allow_dirty: bool = False
    #: the code that runs (default: this flexgym package); must lie inside ``repo``
    package: Path | None = None
    commit: str = field(init=False)
    dirty_files: list[str] = field(init=False)

    def __post_init__(self) -> None:
        self.repo = Path(self.repo)
        self.commit = git_commit(self.repo)
        self.dirty_files = source_changes(self.repo)
        # the editable install may point at another checkout than the one whose commit we stamp
        pkg = Path(self.package or Path(__file__).parent).resolve()
        if not pkg.is_relative_to(self.repo.resolve()):
            self.dirty_files.append(f"<code imported from {pkg}, outside the repo>")
        self._refuse_or_warn(self.dirty_files, "at start")

    def _refuse_or_warn(self, dirty: list[str], when: str) -> None:
        if not dirty:
            return
        msg = (
            f"working tree {self.repo} has uncommitted source changes {when} "
            f"({', '.join(dirty[:8])}{' ...' if len(dirty) > 8 else ''}): results would not "
            f"be reproducible from commit {self.commit[:12]}"
        )
        if not self.allow_dirty:
            raise DirtyTreeError(msg + "; commit first, or pass --allow-dirty to stamp them DIRTY")
        print(f"WARNING: {msg}; results are stamped git_dirty = true", file=sys.stderr)

    def check(self) -> None:
        """Raise :class:`DirtyTreeError` if HEAD moved or the source changed since the start."""
        commit = git_commit(self.repo)
        dirty = source_changes(self.repo) + [f for f in self.dirty_files if f.startswith("<")]
        if commit != self.commit:
            msg = f"HEAD moved from {self.commit[:12]} to {commit[:12]} during the run"
            if not self.allow_dirty:
                raise DirtyTreeError(msg)
            print(f"WARNING: {msg}", file=sys.stderr)
        if dirty != self.dirty_files:
            self._refuse_or_warn(dirty, "before writing")
            self.dirty_files = sorted(set(self.dirty_files) | set(dirty))

    def stamp(self) -> dict:
        """Fields every results JSON carries (after :meth:`check`)."""
        self.check()
        info = machine_info(self.repo)
        info["git_commit"] = self.commit
        info["git_dirty"] = bool(self.dirty_files)
        info["git_dirty_files"] = self.dirty_files
        return {"git_commit": self.commit, "git_dirty": bool(self.dirty_files), "machine": info}

    def write_json(self, path: str | Path, data: dict, indent: int = 1, **dump_kw) -> None:
        """Write ``data`` plus :meth:`stamp` (``git_commit``, ``git_dirty``, ``machine``)."""
        out = {**data, **self.stamp()}
        Path(path).write_text(json.dumps(out, indent=indent, **dump_kw))


def start(repo: str | Path, allow_dirty: bool = False, package: Path | None = None) -> Provenance:
    """:class:`Provenance` of a run from ``repo`` (raises :class:`DirtyTreeError` if dirty)."""
    return Provenance(Path(repo), allow_dirty, package)


def start_cli(repo: str | Path, argv: list[str] | None = None) -> Provenance:
    """:func:`start` for a script without its own options: reads ``--allow-dirty`` only."""
    import argparse

    ap = argparse.ArgumentParser(add_help=False)
    add_dirty_option(ap)
    args, _ = ap.parse_known_args(argv)
    return start(repo, args.allow_dirty)


def add_dirty_option(parser) -> None:
    """``--allow-dirty`` for a script's argparse parser."""
    parser.add_argument(
        "--allow-dirty",
        action="store_true",
        help="write results even if the source differs from the commit (stamped git_dirty)",
    )


def best_time(fn: Callable[[], object], n: int) -> float:
    """Best-of-n wall time (after a warm-up): robust to other processes on a shared machine."""
    fn()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.min(ts))
