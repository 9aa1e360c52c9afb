"""Cost of the monolithic linear system: assembly, dominant eigenvalues, the σ root locus.

HALE at V = 30 m/s, 16 elements per semi-span, M = 4, Δt = c / (M V) (wake panels as long as
the bound ones) and a wake of 20 main-wing chords (80 rows); targets: assembly <= 5 s, the 50
eigenvalues nearest z = 1 <= 5 s, the σ root locus (11 trims + 11 analyses) <= 60 s. Wall and
CPU (process) times are both recorded: on a shared machine the CPU time is the comparable one.
The root locus is timed twice: one case after another in this process with the trims cached
beforehand (``root_locus_s``, analyses only), and as a user runs it, trims included from an
empty cache, through flexgym.scenarios.root_locus with one worker process per core
(``root_locus_parallel``).
Also the cost against the chordwise panels M (wake fixed at 20 chords) and the wake length
(M = 4). Trims are computed first (cached) and not timed.
Writes benchmarks/results/bench_monolithic.json.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance  # noqa: E402
from flexgym.linear.monolithic import build_monolithic  # noqa: E402
from flexgym.linear.stability import modes  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402
from flexgym.scenarios.root_locus import root_locus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPEED, CHORD = 30.0, 1.0
SIGMAS = (1.5, 1.75, 2.0, 5.0, 10.0, 25.0, 50.0, 100.0, 500.0, 1000.0, 5000.0)


def _case(sigma, elements, m, wake_chords, cache, dt=None, wake_panels=None) -> dict:
    dt = CHORD / (m * SPEED) if dt is None else dt
    rows = int(round(wake_chords * CHORD / (SPEED * dt))) if wake_panels is None else wake_panels
    sim = build_simulation("nonlinear", sigma=sigma, pdih=0.25, n_elements_semispan=elements,
                           chordwise_panels=m, dt=dt, wake_panels=rows,
                           cache_dir=cache)  # fmt: skip
    t0, c0 = time.perf_counter(), time.process_time()
    system = build_monolithic(sim)
    t1, c1 = time.perf_counter(), time.process_time()
    found = modes(system, k=50)
    t2, c2 = time.perf_counter(), time.process_time()
    return {"sigma": sigma, "elements": elements, "M": m, "dt": dt, "wake_rows": rows,
            "n_states": system.n_states, "nnz_E": int(system.E.nnz),
            "assembly_s": t1 - t0, "eigs_50_s": t2 - t1, "modes_found": len(found),
            "assembly_cpu_s": c1 - c0, "eigs_50_cpu_s": c2 - c1}  # fmt: skip


def _parallel_locus(workers: int) -> dict:
    """The σ locus from an empty trim cache (trims included), ``workers`` processes."""
    m = 4
    dt = CHORD / (m * SPEED)
    rows = int(round(20.0 * CHORD / (SPEED * dt)))
    cache = tempfile.mkdtemp(prefix="flexgym-bench-locus-")
    t0 = time.perf_counter()
    points = root_locus([(s, 0.25) for s in SIGMAS], workers=workers, n_elements_semispan=16,
                        chordwise_panels=m, dt=dt, wake_panels=rows, k=50,
                        cache_dir=cache)  # fmt: skip
    wall = time.perf_counter() - t0
    return {"workers": workers, "wall_s": wall, "case_s": [p.seconds for p in points],
            "n_states": points[0].n_states,
            "modes_found": [len(p.modes) for p in points]}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="skip the scaling studies")
    parser.add_argument("--target-only", action="store_true", help="only the target case")
    provenance.add_dirty_option(parser)
    args = parser.parse_args()
    prov = provenance.start(ROOT, allow_dirty=args.allow_dirty)
    cache = tempfile.mkdtemp(prefix="flexgym-bench-mono-")
    out: dict = {}
    if args.target_only:
        build_simulation("nonlinear", sigma=1.5, n_elements_semispan=16, cache_dir=cache)
        out["target_case"] = _case(1.5, 16, 4, 20.0, cache)
        prov.write_json(ROOT / "benchmarks" / "results" / "bench_monolithic_target.json", out)
        print(out)
        return
    for sigma in SIGMAS:  # trims, cached (not timed)
        build_simulation("nonlinear", sigma=sigma, n_elements_semispan=16, cache_dir=cache)
    out["target_case"] = _case(1.5, 16, 4, 20.0, cache)
    t0 = time.perf_counter()
    out["root_locus_cases"] = [_case(s, 16, 4, 20.0, cache) for s in SIGMAS]
    out["root_locus_s"] = time.perf_counter() - t0
    out["root_locus_parallel"] = _parallel_locus(workers=2)
    if not args.quick:
        out["panels"] = [_case(1.5, 16, m, 20.0, cache) for m in (2, 8)]
        out["wake"] = [_case(1.5, 16, 4, w, cache) for w in (10.0, 40.0)]
    prov.write_json(ROOT / "benchmarks" / "results" / "bench_monolithic.json", out)
    for k, v in out.items():
        print(k, v)


if __name__ == "__main__":
    main()
