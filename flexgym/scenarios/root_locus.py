"""Root loci of the HALE: :func:`~flexgym.scenarios.hale.hale_stability` over a list of
(σ, pdih) cases, each trimmed and analysed on its own, fanned out to worker processes.

The cases are independent (a trim, a monolithic system, its shift-invert eigenvalues), so the
locus scales with the cores: one case per process at a time, one BLAS and one numba thread per
process (two threads per case on two cores measured no faster, ``benchmarks/bench_threads.py``).
Trims go through the fidelity factory's cache, whose writes are atomic, so concurrent workers
share it safely. Results come back in the order of the cases, whatever order they finish in.
Each case is named on its own (the frozen-shape seed of :func:`flexgym.linear.stability.modes`);
carrying names along a locus by continuity needs the cases in sequence
(``hale_stability(..., reference=previous)``, as validation/root_locus.py does).
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from flexgym.linear.stability import Mode


@dataclass(frozen=True)
class LocusPoint:
    """One analysed case: its σ, pdih, state count, wall time (trim included) and modes."""

    sigma: float
    pdih: float
    n_states: int
    seconds: float
    modes: list[Mode]


def locus_point(sigma: float, pdih: float, keep_vectors: bool = False, **kwargs) -> LocusPoint:
    """Trim, assemble and analyse one case (``kwargs``: hale_stability's); the eigenvectors are
    dropped unless ``keep_vectors`` (thousands of complex entries per mode)."""
    from flexgym.scenarios.hale import hale_stability

    t0 = time.perf_counter()
    system, found = hale_stability(sigma, pdih, **kwargs)
    if not keep_vectors:
        found = [replace(m, vector=np.empty(0, complex)) for m in found]
    return LocusPoint(float(sigma), float(pdih), system.n_states, time.perf_counter() - t0, found)


def _worker_init() -> None:
    from flexgym import threads

    threads.set_threads(blas=1, numba=1)


def _case(args: tuple) -> LocusPoint:
    sigma, pdih, keep_vectors, kwargs = args
    return locus_point(sigma, pdih, keep_vectors, **kwargs)


def root_locus(
    cases: Sequence[tuple[float, float]],
    *,
    workers: int | None = None,
    keep_vectors: bool = False,
    progress: bool = False,
    **kwargs,
) -> list[LocusPoint]:
    """:func:`locus_point` of every (σ, pdih) in ``cases``, in that order. ``workers``: processes
    (default: one per core, at most one per case; 1 runs in this process); ``kwargs``:
    hale_stability's (elements, panels, Δt, wake, k, cache_dir)."""
    points = [(float(s), float(p)) for s, p in cases]
    if not points:
        raise ValueError("root_locus needs at least one (sigma, pdih) case")
    for s, p in points:
        if not (np.isfinite(s) and s > 0.0 and np.isfinite(p)):
            raise ValueError(
                f"each case needs a finite sigma > 0 and a finite pdih, got ({s}, {p})"
            )
    if workers is None:
        workers = min(len(points), os.cpu_count() or 1)
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    jobs = [(s, p, keep_vectors, kwargs) for s, p in points]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc="root locus", unit="case")
    out: list[LocusPoint] = []
    if workers == 1:
        for job in jobs:
            out.append(_case(job))
            if bar is not None:
                bar.update()
    else:
        # spawn: a fresh interpreter per worker (no forked numba/BLAS thread pools)
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(int(workers), mp_context=ctx, initializer=_worker_init) as pool:
            for point in pool.map(_case, jobs):
                out.append(point)
                if bar is not None:
                    bar.update()
    if bar is not None:
        bar.close()
    return out
