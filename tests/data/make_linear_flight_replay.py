"""Write tests/data/linear_flight_replay.npz: Eq. 14 flights recorded with the Python-level step
that the compiled step (flexgym/linear/flight_kernels.py) replaced (commit 9728ca3).

Each case: the HALE at 4 elements per semi-span (σ = 1.5), banked, sideslipping and rotating
at the start, 40 steps of sinusoidal aileron / elevator / rudder commands and a thrust step;
cases with and without a 1-cos gust, modal and mean-axes structures. The rows are
FlightOutputs.as_row() from t = 0. Run from the repository root:
``python tests/data/make_linear_flight_replay.py`` (then commit the npz with the script).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from flexgym.aero.gusts import OneMinusCosineGust  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

#: (name, structure, aero, with a gust)
CASES = (
    ("modal_linear_gust", "modal", "linear", True),
    ("modal_linear_calm", "modal", "linear", False),
    ("mean_axes_linear_gust", "mean-axes", "linear", True),
    ("modal_reduced_gust", "modal", "reduced", True),
)
STEPS = 40
START = {"roll": np.radians(12.0), "sideslip": np.radians(2.0), "rates": (0.02, -0.01, 0.005)}


def gust():
    return OneMinusCosineGust(1.5, 10.0, (0.0, 0.0, -1.0), front_position=(5.0, 0.0, 0.0))


def commands(k: int) -> tuple[dict, float | None]:
    ctrl = {"aileron": 0.02 * np.sin(0.3 * k), "elevator": 0.01 * np.cos(0.2 * k),
            "rudder": 0.015 * np.sin(0.5 * k + 1.0)}  # fmt: skip
    return ctrl, (3.0 if k >= 20 else None)


def fly(sim, with_gust: bool) -> np.ndarray:
    rows = [sim.reset(**START, gust=gust().velocity if with_gust else None).as_row()]
    for k in range(STEPS):
        ctrl, thrust = commands(k)
        rows.append(sim.step(controls=ctrl, thrust=thrust).as_row())
    return np.array(rows)


def main() -> None:
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for name, structure, aero, with_gust in CASES:
            sim = build_simulation(structure, aero=aero, sigma=1.5, n_elements_semispan=4,
                                   cache_dir=cache)  # fmt: skip
            out[name] = fly(sim, with_gust)
            print(name, out[name].shape)
    np.savez(Path(__file__).with_name("linear_flight_replay.npz"), **out)


if __name__ == "__main__":
    main()
