"""Where an agent step at the truth fidelity spends its time (issue: >= 60 agent steps/s).

Flies ``flexgym/RollRecovery-v1`` and ``flexgym/GustLoadAlleviation-v1`` with ``aero="nonlinear"``
at ``structure="nonlinear"`` and ``"modal"`` (σ = 1.5, the tasks' default Δt and wake), with new
random controls every agent step (an RL-like episode), and writes
``benchmarks/results/truth_step.json``:

* agent steps/s of an unprofiled run (after a warm-up that fills the wake), and its mean
  coupling passes (of the last simulation step of each agent step);
* the profiled run's time split into lattice geometry, induced velocities (the Biot-Savart
  kernels: wake on the bound lattice and every vortex on the wake's points), the bound
  influence matrix, the bound-circulation solve, aerodynamic loads, structure <-> aero mapping,
  the structure (beam or modal step, with its sparse solves), the coupling update, and the rest
  (Python and numpy glue), by each function's own time (cProfile ``tottime``);
* the cost growth: simulation steps/s of the nonlinear beam + UVLM HALE (Δt = 0.05 s, random
  controls of 30 % of the limits) at 10, 20, 40 wake rows and at 2, 4, 8 chordwise panels.

Run: ``python benchmarks/bench_truth_step.py`` (about 6 minutes on 2 cores; one thread).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym first
ROOT = Path(__file__).resolve().parents[1]

from flexgym import provenance  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "truth_step.json"
TASKS = ("flexgym/RollRecovery-v1", "flexgym/GustLoadAlleviation-v1")
STRUCTURES = ("nonlinear", "modal")
#: (category, predicate on (file path, function name)), first match wins
CATEGORIES = (
    ("induced velocities (Biot-Savart)", lambda f, n: "biot_savart" in f and "normalwash" not in n),
    ("bound influence matrix", lambda f, n: "biot_savart" in f or "influence" in n),
    ("bound-circulation solve", lambda f, n: ("uvlm" in f and ("factor" in n or "solve" in n
                                                                or "refined" in n))
     or "lu_solve" in n or "getrs" in n or "getrf" in n),
    ("lattice geometry", lambda f, n: "lattice" in f or "grid" in f),
    ("aerodynamic loads", lambda f, n: "forces" in f),
    ("structure <-> aero mapping", lambda f, n: "mapping" in f),
    ("coupling update", lambda f, n: "interface_qn" in f),
    ("structure", lambda f, n: "structure" in f or "scipy/sparse" in f or "_superlu" in n
     or "gstrf" in n or "_sparsetools" in n or "modal" in f),
    ("UVLM step (other)", lambda f, n: "flexgym/aero" in f),
)


def _category(path: str, name: str) -> str:
    for label, match in CATEGORIES:
        if match(path, name):
            return label
    return "Python and numpy glue"


def _env(task: str, structure: str, **kw):
    import gymnasium as gym

    import flexgym  # noqa: F401

    return gym.make(task, structure=structure, aero="nonlinear", **kw)


def steps_per_second(env, steps: int, warmup: int, seed: int = 0) -> tuple[float, float]:
    """Agent steps/s, and the mean coupling passes of the last simulation step of each agent
    step, over the timed stretch."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    shape = env.action_space.shape
    sim = env.unwrapped.sim
    for _ in range(warmup):
        env.step(rng.uniform(-1, 1, shape).astype(np.float32))
    passes = 0
    t = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, shape).astype(np.float32))
        passes += sim.iterations
    return steps / (time.perf_counter() - t), passes / steps


def sim_steps_per_second(steps: int, wake_panels: int = 20, chordwise_panels: int = 4) -> dict:
    """Simulation steps/s of the nonlinear beam + nonlinear UVLM HALE (σ = 1.5, Δt = 0.05 s)
    under random aileron, rudder and elevator commands of 30 % of their limits (full-scale
    random commands drive the beam's Newmark step to non-convergence within seconds at two
    chordwise panels), once the wake is full; a solver failure is reported, not timed."""
    from flexgym.envs.base import default_cache_dir

    from flexgym.scenarios.hale import build_simulation

    sim = build_simulation("nonlinear", aero="nonlinear", sigma=1.5, dt=0.05,
                           wake_panels=wake_panels, chordwise_panels=chordwise_panels,
                           cache_dir=default_cache_dir())  # fmt: skip
    sim.reset()
    rng = np.random.default_rng(0)

    def step():
        c = 0.3 * rng.uniform(-1, 1, 3) * np.radians([10.0, 10.0, 5.0])
        sim.step(controls={"aileron": c[0], "rudder": c[1], "elevator": c[2]})

    try:
        for _ in range(wake_panels + 2):
            step()
        t = time.perf_counter()
        for _ in range(steps):
            step()
    except Exception as exc:  # a solver failure: say so in the results
        return {"steps_per_s": None, "error": f"{type(exc).__name__}: {exc}"}
    return {"steps_per_s": steps / (time.perf_counter() - t), "error": None}


def profile(env, steps: int, warmup: int) -> dict[str, float]:
    """Share of the profiled time per category."""
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    shape = env.action_space.shape
    for _ in range(warmup):
        env.step(rng.uniform(-1, 1, shape).astype(np.float32))
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, shape).astype(np.float32))
    prof.disable()
    stats = pstats.Stats(prof).stats
    totals: dict[str, float] = {}
    for (path, _, name), (_, _, tottime, _, _) in stats.items():
        label = _category(path.replace("\\", "/"), name)
        totals[label] = totals.get(label, 0.0) + tottime
    whole = sum(totals.values())
    return {k: v / whole for k, v in sorted(totals.items(), key=lambda kv: -kv[1])}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=40)
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    prov = provenance.start(ROOT, args.allow_dirty)
    from flexgym.envs.base import limit_compute_threads

    limit_compute_threads(1)
    warmup = 45  # > the gust task's 40 wake rows: the wake is full when the timing starts
    cases = {}
    for task in TASKS:
        for structure in STRUCTURES:
            env = _env(task, structure)
            rate, passes = steps_per_second(env, args.steps, warmup)
            shares = profile(env, args.steps, warmup)
            cases[f"{task} structure={structure}"] = {"agent_steps_per_s": rate,
                                                      "coupling_passes": passes,
                                                      "time_shares": shares}  # fmt: skip
            print(f"{task} {structure}: {rate:.1f} agent steps/s, {passes:.2f} passes; "
                  + ", ".join(f"{k} {100 * v:.0f} %" for k, v in shares.items()), flush=True)
            env.close()
    growth = {"wake_rows": {}, "chordwise_panels": {}}
    for rows in (10, 20, 40):
        growth["wake_rows"][rows] = sim_steps_per_second(args.steps // 2, wake_panels=rows)
        print(f"wake rows {rows}: {growth['wake_rows'][rows]}", flush=True)
    for m in (2, 4, 8):
        growth["chordwise_panels"][m] = sim_steps_per_second(args.steps // 2, chordwise_panels=m)
        print(f"chordwise panels {m}: {growth['chordwise_panels'][m]}", flush=True)
    data = {"cases": cases, "growth": growth, "steps": args.steps, "sigma": 1.5,
            "threads": 1}  # fmt: skip
    prov.write_json(OUT, data)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
