"""The open-loop roll episode that departed at `mean-axes-nonlinear` only, flown at four fidelities.

Why: in the fidelity-transfer table (docs/agents.md) the roll task's open loop left the
airspeed envelope (20-40 m/s) in 4 of 17 evaluation episodes at `mean-axes-nonlinear` and in
none at any other column, while the environments built the paper-FMB mean-axes geometry (each
free-free mode without its rigid part). This script flies the first of them (evaluation seed
1004, medium level: banked −10°, small sideslip and rates, surfaces held at trim) at
`mean-axes-nonlinear` (now the drift-consistent geometry, ``ModalIntegrator.frame_drift =
True``: each mode's rigid part added to the lattice, docs/hale.md "Mean-axes geometry"),
`modal-nonlinear`, `nonlinear-nonlinear` (the truth) and `mean-axes-linear`, and at
`mean-axes-nonlinear` with the old geometry (``frame_drift=False``) three times: as the
environments flew it, with the fixed-point coupling update instead of the quasi-Newton one, and
converged to 1e-6 (up to 30 passes) instead of 1e-3 (up to 4); and `mean-axes-linear` with the
drift as well (no difference expected: the Eq. 14 maps are assembled once). It records
every 20th agent step's airspeed, pitch, tip deflections (right, left), coupling passes and the
termination, so one can see where the flights part and whether the coupling scheme or its
tolerance matters.

Writes validation/results/mean_axes_departure.json. Run:
``python validation/mean_axes_departure.py`` (about 3 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402

import envs  # noqa: E402, F401  (registers the ids)
from envs.base import default_cache_dir  # noqa: E402
from flexgym import provenance  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

OUT = ROOT / "validation" / "results" / "mean_axes_departure.json"
SEED = 1004  # agents.evaluate.EVAL_SEED + 4: the first departing episode
EVERY = 20  # agent steps between stored samples

#: (label, structure, aero, CoupledSimulation options replacing the env's defaults)
RUNS = [
    ("mean-axes-nonlinear", "mean-axes", "nonlinear", None),
    ("modal-nonlinear", "modal", "nonlinear", None),
    ("nonlinear-nonlinear", "nonlinear", "nonlinear", None),
    ("mean-axes-linear", "mean-axes", "linear", None),
    # the paper-FMB geometry, the envs' default until the drift-consistent one replaced it
    ("mean-axes-nonlinear, frame_drift=False", "mean-axes", "nonlinear", {"frame_drift": False}),
    ("mean-axes-nonlinear, frame_drift=False, fixed-point coupling", "mean-axes", "nonlinear",
     {"frame_drift": False, "coupling": "fixed-point"}),
    ("mean-axes-nonlinear, frame_drift=False, coupling to 1e-6", "mean-axes", "nonlinear",
     {"frame_drift": False, "coupling_tol": 1e-6, "max_coupling_iterations": 30}),
    ("mean-axes-linear, frame_drift=True", "mean-axes", "linear", {"frame_drift": True}),
]  # fmt: skip


def fly(structure: str, aero: str, options: dict | None) -> dict:
    env = gym.make("flexgym/RollRecovery-v0", structure=structure, aero=aero)
    u = env.unwrapped
    options = dict(options or {})
    drift = options.pop("frame_drift", None)  # None: the env's own mean-axes geometry
    if options:  # the env's own simulation, rebuilt with other coupling settings
        u.sim = build_simulation(structure, aero=aero, sigma=1.5, pdih=0.25, dt=u.dt,
                                 cache_dir=default_cache_dir(), wake_panels=u.sim.wake_panels,
                                 **options)  # fmt: skip
        u.trim_outputs = u.sim.reset()
    if drift is not None:  # with (True) or without (False) each mode's rigid part
        u.sim.integrator.frame_drift = drift
        u.trim_outputs = u.sim.reset()
    env.reset(seed=SEED)
    rows, k, termination = [], 0, None
    while True:
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
        k += 1
        o = u.out
        if k % EVERY == 0 or term or trunc:
            rows.append([k, o.time, o.airspeed, float(np.degrees(o.euler[1])),
                         *o.tip_deflection.tolist(), int(o.iterations)])  # fmt: skip
        if term or trunc:
            termination = info.get("termination") if term else "truncated"
            break
    env.close()
    return {"columns": ["agent_step", "time", "airspeed", "pitch_deg", "tip_right", "tip_left",
                        "coupling_passes"], "rows": rows, "end": termination}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(ROOT, args.allow_dirty)
    out = {"seed": SEED, "task": "flexgym/RollRecovery-v0", "controls": "trim (zero action)"}
    for label, structure, aero, options in RUNS:
        run = fly(structure, aero, options)
        a = np.array(run["rows"])
        run["airspeed_range"] = [float(a[:, 2].min()), float(a[:, 2].max())]
        run["largest_tip_difference"] = float(np.abs(a[:, 4] - a[:, 5]).max())
        out[label] = run
        print(f"{label}: end {run['end']} at t = {a[-1, 1]:.2f} s, airspeed "
              f"{run['airspeed_range'][0]:.2f}-{run['airspeed_range'][1]:.2f} m/s, "
              f"|tip right − left| ≤ {run['largest_tip_difference']:.3f} m",
              flush=True)  # fmt: skip
    OUT.parent.mkdir(exist_ok=True)
    prov.write_json(OUT, out)


if __name__ == "__main__":
    main()
