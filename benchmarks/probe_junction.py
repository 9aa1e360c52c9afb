"""Where the truth's coupling passes come from: the vertex forces' response to one control step.

The coupling of the truth fidelity (flexgym.aeroelastic.coupled) iterates until the vertex
forces change by less than ``coupling_tol`` (1e-3) of their largest value, surface by surface
summed. This probe takes the RL-like roll episode of bench_truth_step.py (RollRecovery-v1,
``structure="modal"``, ``aero="nonlinear"``, seed 1, 45 random-command agent steps) and, from
its UVLM state, solves one time step with each control deflected 2 deg more (the actuators'
rate limit times Δt: the largest change one agent step can make) against the step without,
the structure held. Per surface it records the largest vertex-force change and where it sits,
the surface's net force change, and the aircraft's; at the default vortex core radius and at
10 and 100 times it.

Writes ``benchmarks/results/probe_junction.json``. Run: ``python benchmarks/probe_junction.py``
(about a minute).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout first

from flexgym import provenance  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "probe_junction.json"
STEP_DEG = 2.0
CORE_FACTORS = (1.0, 10.0, 100.0)


def warm_simulation(seed: int = 1, steps: int = 45):
    """The roll task's truth-aero simulation after ``steps`` random-command agent steps."""
    import gymnasium as gym

    import flexgym  # noqa: F401

    env = gym.make("flexgym/RollRecovery-v1", structure="modal", aero="nonlinear")
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    return env


def step_response(sim, control: str, delta: float):
    """Vertex forces and total force of one UVLM step from the current state, ``control``
    moved by ``delta`` (rad), the structure and the wake as they are; the state restored."""
    uv, st = sim.uvlm, sim.integrator.state
    snap, before = uv.checkpoint(), dict(sim.controls)
    try:
        sim.controls = {**before, control: before[control] + delta}
        _, x_g, v_g = sim._lattice_g(st)
        res = uv.step(x_g, sim.u_ext, velocities=v_g)
        return [f.copy() for f in res.forces.vertex], res.total_force.copy()
    finally:
        uv.restore(snap)
        sim.controls = before


def probe(sim) -> dict:
    names = [s.name for s in sim.aircraft.aero_map.surfaces]
    rc0 = sim.uvlm.core_radius
    out: dict = {}
    try:
        for factor in CORE_FACTORS:
            sim.uvlm.core_radius = rc0 * factor
            base, total0 = step_response(sim, "aileron", 0.0)
            rows = {}
            for control in ("aileron", "elevator", "rudder"):
                moved, total = step_response(sim, control, np.radians(STEP_DEG))
                surfaces = {}
                for name, f0, f1 in zip(names, base, moved, strict=True):
                    d = np.abs(f1 - f0).max(axis=-1)
                    at = np.unravel_index(int(np.argmax(d)), d.shape)
                    surfaces[name] = {
                        "max_vertex_change": float(d.max()),
                        "at_vertex_chordwise_spanwise": [int(i) for i in at],
                        "vertex_rows_columns": list(d.shape),
                        "max_vertex_force": float(np.abs(f0).max()),
                        "net_force_change": (f1 - f0).reshape(-1, 3).sum(axis=0).tolist(),
                    }
                rows[control] = {"surfaces": surfaces,
                                 "aircraft_force_change": (total - total0).tolist()}  # fmt: skip
            out[f"core_radius={rc0 * factor:g}"] = rows
    finally:
        sim.uvlm.core_radius = rc0
    return out


def main(argv: list[str] | None = None) -> None:
    prov = provenance.start_cli(ROOT, argv)
    env = warm_simulation()
    data = {"task": "flexgym/RollRecovery-v1", "structure": "modal", "aero": "nonlinear",
            "step_deg": STEP_DEG, "cases": probe(env.unwrapped.sim)}  # fmt: skip
    for rc, rows in data["cases"].items():
        for control, r in rows.items():
            s = r["surfaces"]
            print(rc, control, {k: round(v["max_vertex_change"], 3) for k, v in s.items()},
                  "aircraft dF", np.round(r["aircraft_force_change"], 3))  # fmt: skip
    prov.write_json(OUT, data)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
