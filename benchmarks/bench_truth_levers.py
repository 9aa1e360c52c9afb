"""The speed levers of issue 23 switched off and on, interleaved in one process (a shared machine's
load drifts; a fair ratio needs both in the same minutes).

Flies ``flexgym/RollRecovery-v1`` and ``flexgym/GustLoadAlleviation-v1`` at the truth's
aerodynamics (``aero="nonlinear"``) with ``structure="nonlinear"`` and ``"modal"`` (σ = 1.5, the
tasks' default Δt), new random commands every agent step (an RL-like episode, as
bench_truth_step.py), in alternating blocks with every lever off (the code before issue 23) and
on:

* the compiled real-valued structure <-> aero map (``AeroStructureMap``; off: the general path);
* the refined reuse of the UVLM's AIC factorization (``flexgym.aero.uvlm._REFINE_SWEEPS``);
* with ``--wake-reuse`` only (the two opt-in levers, not exact: they move the validation
  trajectories by up to 1.7e-5 of their scale), the reuse of the older wake's induced velocity
  across coupling passes (``CoupledSimulation.reuse_wake_velocity``) and the modal Newton
  restarted from the previous coupling pass (``CoupledSimulation.restart_modal_newton``);
* the nonlinear beam's Newton matrix gathered into a cached CSC layout
  (``BeamModel.sparse_matrix``; off: converted from BSR) and factorized in its natural column
  order (``flexgym.structure.dynamic.NEWTON_COLUMN_ORDER``; off: COLAMD);
* the Newton matrix solved as a banded block bordered by the rigid-body rows
  (``flexgym.structure.dynamic.NEWTON_SOLVER = "banded"``; off: SuperLU);
* a Newton attempt that can still be split into two half steps given 10 iterations
  (``flexgym.structure.dynamic.SPLIT_AFTER``; off: ``max_iterations``, 25).

Writes ``benchmarks/results/truth_levers.json`` (``truth_levers_wake_reuse.json`` with
``--wake-reuse``, ``truth_levers_structure.json`` with ``--only structure``): per case the median
agent steps/s of the blocks with the levers off and on, and their ratio. Run: ``python
benchmarks/bench_truth_levers.py`` (about 10 minutes on one core).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout first

from flexgym import provenance  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "truth_levers.json"
TASKS = ("flexgym/RollRecovery-v1", "flexgym/GustLoadAlleviation-v1")
STRUCTURES = ("nonlinear", "modal")


def switches(env, wake_reuse: bool = False, structure_only: bool = False):
    """(on, off): every default lever of issue 23 on / off in this env's simulation; with
    ``wake_reuse`` "on" includes the two opt-in ones (the reuse of the older wake's velocity,
    the modal Newton restarted from the previous pass); with ``structure_only`` "off" switches
    only the beam's banded Newton solve and early split (``--only structure``)."""
    import flexgym.aero.uvlm as uvlm_module
    import flexgym.structure.dynamic as dynamic
    from flexgym.coupling.mapping import AeroStructureMap

    sim = env.unwrapped.sim
    amap, model = sim.aircraft.aero_map, sim.aircraft.model
    sweeps = uvlm_module._REFINE_SWEEPS
    order = dynamic.NEWTON_COLUMN_ORDER
    solver = dynamic.NEWTON_SOLVER
    split_after = dynamic.SPLIT_AFTER

    def set_levers(on: bool) -> None:
        dynamic.NEWTON_SOLVER = solver if on else "superlu"
        dynamic.SPLIT_AFTER = split_after if on else None
        if structure_only:
            return
        amap._is_real = AeroStructureMap._is_real if on else (lambda state: False)
        sim.restart_modal_newton = on and wake_reuse
        uvlm_module._REFINE_SWEEPS = sweeps if on else 0
        sim.reuse_wake_velocity = on and wake_reuse
        # an empty layout cache is rebuilt on the next call; None entries mean "convert"
        model.__dict__["_csc_layout"] = {} if on else {True: None, False: None}
        dynamic.NEWTON_COLUMN_ORDER = order if on else "COLAMD"

    return (lambda: set_levers(True)), (lambda: set_levers(False))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--blocks", type=int, default=4, help="blocks per setting")
    ap.add_argument("--steps", type=int, default=15, help="timed agent steps per block")
    ap.add_argument("--wake-reuse", action="store_true",
                    help="'on' includes the opt-in CoupledSimulation.reuse_wake_velocity")
    ap.add_argument("--only", choices=("structure",),
                    help="switch only this session's structure levers (banded Newton solve, "
                         "early split); the others stay on")
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    prov = provenance.start(ROOT, args.allow_dirty)
    import gymnasium as gym
    from flexgym.envs.base import limit_compute_threads

    import flexgym  # noqa: F401

    limit_compute_threads(1)
    cases = {}
    for task in TASKS:
        for structure in STRUCTURES:
            env = gym.make(task, structure=structure, aero="nonlinear")
            on, off = switches(env, args.wake_reuse, structure_only=args.only == "structure")
            shape = env.action_space.shape
            rates = {"off": [], "on": []}
            for block in range(2 * args.blocks):
                # off, on, on, off, off, on, ...: each setting as often first as second
                label = ("off", "on")[(block + block // 2) % 2]
                (on if label == "on" else off)()
                rng = np.random.default_rng(block // 2)
                env.reset(seed=block // 2)
                for _ in range(25):  # past the start (the wake starts full, from the trim)
                    env.step(rng.uniform(-1, 1, shape).astype(np.float32))
                t = time.perf_counter()
                for _ in range(args.steps):
                    env.step(rng.uniform(-1, 1, shape).astype(np.float32))
                rates[label].append(args.steps / (time.perf_counter() - t))
            env.close()
            off_rate, on_rate = (float(np.median(rates[k])) for k in ("off", "on"))
            cases[f"{task} structure={structure}"] = {
                "levers_off_steps_per_s": off_rate, "levers_on_steps_per_s": on_rate,
                "speedup": on_rate / off_rate, "blocks": rates}  # fmt: skip
            print(f"{task} {structure}: off {off_rate:.2f}, on {on_rate:.2f} agent steps/s "
                  f"(x{on_rate / off_rate:.2f})", flush=True)  # fmt: skip
    out = OUT.with_name("truth_levers_wake_reuse.json") if args.wake_reuse else OUT
    if args.only:
        out = OUT.with_name(f"truth_levers_{args.only}.json")
    prov.write_json(out, {"cases": cases, "steps_per_block": args.steps, "sigma": 1.5,
                          "threads": 1, "wake_reuse": args.wake_reuse,
                          "only": args.only})  # fmt: skip
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
