"""Speed of the compiled Eq. 14 step: single aircraft and batches of N, and where the time goes.

The HALE (σ = 1.5, modal structure with 20 elastic + 6 rigid modes, Δt = 0.05 s, 20 wake rows)
at ``--elements`` per semi-span (default 16, the reference mesh, M = 4):

* single aircraft (LinearAeroSimulation.step with a new aileron command every step), aero =
  linear and reduced: steps/s (best of 3 batches, wall clock and process CPU time) and the
  split of one step into the Newton passes (batch_calm_step), the aerodynamic product
  (product_rows) and the output row (batch_outputs), each timed alone on the same state, the
  rest being Python;
* batches (BatchedFlight.step, every member its own aileron command) for N in ``--sizes``, with
  1 and 2 numba threads (``--threads``): aircraft-steps/s and the fractions of the step in the
  Newton kernel, the aerodynamic product (one BLAS product for N > 8) and the outputs kernel,
  timed by wrappers around them; aero = reduced at every N, linear up to N = 64.

The reduced model's first build at the reference mesh takes minutes (dense balancing of ~1,800
states), then it is cached (FLEXGYM_CACHE, else ~/.cache/flexgym). Wall-clock numbers depend on
the machine's load (recorded in the JSON's ``machine``); the CPU time is less sensitive to it.

Writes benchmarks/results/batched.json. Run: ``python benchmarks/bench_batched.py``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance, threads  # noqa: E402
from flexgym.linear import batched_flight as bf  # noqa: E402
from flexgym.linear import flight_kernels as fk  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "batched.json"


def _best(run, n: int, batches: int = 3) -> tuple[float, float]:
    """(wall, cpu) seconds per call of ``run(k)``, best of ``batches`` batches of ``n``."""
    wall, cpu = np.inf, np.inf
    for _ in range(batches):
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(n):
            run(k)
        wall = min(wall, (time.perf_counter() - t0) / n)
        cpu = min(cpu, (time.process_time() - c0) / n)
    return wall, cpu


def single(sim, n: int) -> dict:
    sim.reset(roll=np.radians(10.0))
    wall, cpu = _best(lambda k: sim.step(controls={"aileron": 0.01 * np.sin(0.3 * k)}), n)
    b = sim._batch
    act = np.ones(1, bool)
    d_ctrl = b.delta - b._trim_ctrl

    def newton(_):
        fk.batch_calm_step(b._P, act, b.y.copy(), b.u.copy(), b.a.copy(), b.quat.copy(),
                           b.position.copy(), b.cx, d_ctrl, b._rates, b.thrust, b._zero_gust,
                           b._w.copy(), b._iterations.copy())  # fmt: skip

    out = np.empty((1, b._r + 3 + b.n_modes))
    parts = {
        "newton_kernel": _best(newton, n)[1],
        "aero_product": _best(lambda _: fk.product_rows(b._split, b.x, b._w, out), n)[1],
        "outputs_kernel": _best(lambda _: b._outputs(np.array([0])), n)[1],
    }
    parts["python"] = max(cpu - sum(parts.values()), 0.0)
    return {"steps_per_s_wall": 1.0 / wall, "steps_per_s_cpu": 1.0 / cpu, "step_us_cpu": cpu * 1e6,
            "aero_states": sim.model.plant.order, "newton_iterations_per_step": 3 + sim.iterations,
            "cpu_us": {k: v * 1e6 for k, v in parts.items()},
            "fractions": {k: v / cpu for k, v in parts.items()}}  # fmt: skip


class _Timer:
    """Wall time spent in the wrapped callables, by name."""

    def __init__(self) -> None:
        self.t: dict[str, float] = {}

    def wrap(self, owner, name: str, label: str):
        inner = getattr(owner, name)

        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return inner(*a, **k)
            finally:
                self.t[label] = self.t.get(label, 0.0) + time.perf_counter() - t0

        setattr(owner, name, timed)
        return inner


def batched(sim, n: int, numba_threads: int, steps: int) -> dict:
    threads.set_threads(numba=numba_threads)
    b = bf.BatchedFlight.from_simulation(sim, n)
    b.reset(None, np.radians(np.linspace(-10.0, 10.0, n)))
    phase = np.arange(n)
    b.step({"aileron": 0.01 * np.sin(phase)})  # warm-up (compiles the parallel kernel once)
    timer = _Timer()
    saved = [(fk, "batch_calm_step_parallel", timer.wrap(fk, "batch_calm_step_parallel",
                                                          "newton_kernel")),
             (fk, "batch_calm_full", timer.wrap(fk, "batch_calm_full", "fused_kernel")),
             (b, "_product", timer.wrap(b, "_product", "aero_product")),
             (b, "_outputs", timer.wrap(b, "_outputs", "outputs_kernel"))]  # fmt: skip
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(steps):
        b.step({"aileron": 0.01 * np.sin(0.3 * k + phase)})
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    for owner, name, inner in saved:
        if owner is fk:
            setattr(owner, name, inner)
    assert not b.diverged.any()
    fr = {k: v / wall for k, v in timer.t.items()}
    fr["python"] = max(1.0 - sum(fr.values()), 0.0)
    threads.set_threads(numba=None)
    return {"n": n, "numba_threads": numba_threads, "steps": steps,
            "aircraft_steps_per_s_wall": n * steps / wall,
            "aircraft_steps_per_s_cpu": n * steps / cpu, "fractions_of_wall": fr}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, default=16, help="elements per semi-span")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256, 1024])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument(
        "--aircraft-steps",
        type=int,
        default=4096,
        help="aircraft-steps per batch measurement (at least 3 batch steps)",
    )
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(OUT.parents[2], args.allow_dirty)  # refuse if the source is dirty
    cache = Path(os.environ.get("FLEXGYM_CACHE", Path.home() / ".cache" / "flexgym"))
    out = {"elements_per_semispan": args.elements, "single": {}, "batched": []}
    for aero, n_single in (("linear", 400), ("reduced", 4000)):
        t0 = time.perf_counter()
        sim = build_simulation("modal", aero=aero, sigma=1.5, n_elements_semispan=args.elements,
                               cache_dir=cache)  # fmt: skip
        build = time.perf_counter() - t0
        row = {"build_or_load_s": build, **single(sim, n_single)}
        out["single"][aero] = row
        print(f"single {aero:8s} {row['steps_per_s_wall']:8.0f} steps/s wall, "
              f"{row['steps_per_s_cpu']:8.0f} cpu; {row['cpu_us']}", flush=True)  # fmt: skip
        for n in args.sizes:
            if aero == "linear" and n > 64:
                continue
            for t in args.threads:
                steps = max(3, args.aircraft_steps // n)
                r = {"aero": aero, **batched(sim, n, t, steps)}
                out["batched"].append(r)
                print(f"batch {aero:8s} N={n:5d} threads={t}: "
                      f"{r['aircraft_steps_per_s_wall']:9.0f} aircraft-steps/s wall "
                      f"({r['aircraft_steps_per_s_cpu']:9.0f} cpu) "
                      f"{ {k: round(v, 3) for k, v in r['fractions_of_wall'].items()} }",
                      flush=True)  # fmt: skip
    OUT.parent.mkdir(exist_ok=True)
    prov.write_json(OUT, out)


if __name__ == "__main__":
    main()
