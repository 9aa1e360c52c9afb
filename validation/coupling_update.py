"""Coupling update: quasi-Newton (IQN-ILS) against the plain fixed point, under RL-like input.

The HALE at the reference discretization (σ = 1.5, pdih = 1/4, 16 elements per semi-span, M = 4,
20 wake rows, Δt = 0.05 s), banked 10°, flown for ``--steps`` steps with a new random aileron
(right and left separately) and elevator command every step, uniform within ±5° of the trim
deflections, as an RL agent's exploration does. Each structure is flown three times on the same
commands: ``fixed-point`` and ``quasi-newton`` at the default tolerance (1e-3, at most 4 passes)
and the tightly converged reference (fixed point, tolerance 1e-7, at most 40 passes). Reported:
mean coupling passes per step, steps that ended unconverged, and the largest difference from the
reference over the run, per output, relative to that output's largest magnitude (the coupling
error left at the tolerance; the outputs are roll, pitch, body rates, tip deflections, root
bending moments).

Second study (``nonlinear_sensitivity``): the nonlinear beam for 60 steps, the same commands,
converged to 1e-9 (up to 60 passes), to 1e-7, and by the quasi-Newton update to 1e-5, compared
with the 1e-9 run: how far apart tightly converged solutions of this structure drift.

Writes validation/results/coupling_update.json. Run: ``python validation/coupling_update.py``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flexgym import provenance  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

OUT = ROOT / "validation" / "results" / "coupling_update.json"
HEAD = 10  # steps stored in full for tests/test_replay.py
OUTPUTS = ("roll", "pitch", "p", "q", "r", "tip_right", "tip_left", "root_bending_right",
           "root_bending_left")  # fmt: skip
SCHEMES = {
    "fixed-point": {"coupling": "fixed-point"},
    "quasi-newton": {"coupling": "quasi-newton"},
    "reference": {"coupling": "fixed-point", "coupling_tol": 1e-7, "max_coupling_iterations": 40},
}
#: the nonlinear beam's sensitivity: how far apart tightly converged runs are over a short run
#: (compared with the tightest, "tight-1e-9")
SENSITIVITY = {
    "tight-1e-9": {"coupling": "fixed-point", "coupling_tol": 1e-9, "max_coupling_iterations": 60},
    "reference": SCHEMES["reference"],
    "quasi-newton-1e-5": {"coupling": "quasi-newton", "coupling_tol": 1e-5},
}
SENSITIVITY_STEPS = 60


def commands(steps: int, seed: int = 0) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    names = ("aileron_right", "aileron_left", "elevator")
    return [dict(zip(names, np.deg2rad(row))) for row in rng.uniform(-5, 5, (steps, 3))]


def fly(structure: str, scheme: str, steps: int, cache: Path, schemes: dict = SCHEMES) -> dict:
    sim = build_simulation(structure, sigma=1.5, pdih=0.25, dt=0.05, wake_panels=20,
                           cache_dir=cache, **schemes[scheme])  # fmt: skip
    sim.reset(roll=np.deg2rad(10.0))
    trim = dict(sim.controls)  # the commands are increments on the trim deflections
    rows, passes, unconverged = [], [], 0
    t0 = time.perf_counter()
    for c in commands(steps):
        o = sim.step(controls={k: trim.get(k, 0.0) + v for k, v in c.items()})
        rows.append(np.r_[o.euler[:2], o.rates, o.tip_deflection, o.root_bending])
        passes.append(o.iterations)
        unconverged += not o.coupling_converged
    wall = time.perf_counter() - t0
    return {"rows": np.array(rows), "passes": float(np.mean(passes)),
            "unconverged_steps": int(unconverged), "ms_per_step": 1e3 * wall / steps,
            "head_passes": passes[:HEAD]}  # fmt: skip


def compare(runs: dict, reference: str, structure: str) -> dict:
    """Per run: passes, unconverged steps, time, and the error against ``reference``."""
    ref = runs[reference]["rows"]
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-12)
    case = {}
    for scheme, run in runs.items():
        err = np.abs(run["rows"] - ref).max(axis=0) / scale
        case[scheme] = {k: v for k, v in run.items() if k != "rows"}
        case[scheme]["error_vs_reference"] = dict(zip(OUTPUTS, err.tolist()))
        case[scheme]["max_error_vs_reference"] = float(err.max())
        case[scheme]["head_rows"] = run["rows"][:HEAD].tolist()
        print(f"{structure:9s} {scheme:17s} passes {run['passes']:.2f}  "
              f"unconverged {run['unconverged_steps']:3d}  max error {err.max():.2e}  "
              f"{run['ms_per_step']:.1f} ms/step")  # fmt: skip
    return case


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--structures", nargs="+", default=["modal", "nonlinear"])
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(ROOT, args.allow_dirty)  # refuse before any work on a dirty tree
    out = {"settings": {"steps": args.steps, "sigma": 1.5, "pdih": 0.25, "dt": 0.05,
                        "wake_panels": 20, "commands": "trim + uniform ±5° aileron_right, "
                        "aileron_left, elevator, seed 0", "schemes": SCHEMES},
           "outputs": OUTPUTS, "cases": {}}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for structure in args.structures:
            runs = {s: fly(structure, s, args.steps, Path(tmp)) for s in SCHEMES}
            out["cases"][structure] = compare(runs, "reference", structure)
        runs = {s: fly("nonlinear", s, SENSITIVITY_STEPS, Path(tmp), SENSITIVITY)
                for s in SENSITIVITY}  # fmt: skip
        out["nonlinear_sensitivity"] = {"steps": SENSITIVITY_STEPS, "schemes": SENSITIVITY,
                                        **compare(runs, "tight-1e-9", "nonlinear")}  # fmt: skip
    prov.write_json(OUT, out)
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
