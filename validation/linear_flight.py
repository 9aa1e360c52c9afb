"""Eq. 14 against the nonlinear aerodynamics: the 10-deg roll and a 1-cos gust at each aero model.

Modal structure (20 modes) on the paper's HALE (16 elements per semi-span, M = 4, wake of 30
chords) for aero = nonlinear (UVLM on the moving lattice, the reference), linear (Eq. 10 frozen
in the body frame, Eq. 14 coupling) and reduced (its balanced truncation):

* roll: σ = 25 and 1.5, pdih = 1/4, banked 10 deg from the trim shape, controls at trim, 20 s
  (Δt = 0.05 s): roll at 5, 10, 20 s and the largest roll difference to the nonlinear run;
* gust: σ = 1.5, a 20 m, 1 m/s vertical 1-cos gust (Δt = 0.025 s, the gust task's step): peak
  incremental root bending moment and load factor.

Writes validation/results/linear_flight.json and docs/figures/linear_flight.png.
Run: ``python validation/linear_flight.py [--no-reduced]`` (refuses a dirty tree;
``--allow-dirty`` stamps it). The reduced model's accuracy against the linear one is also checked
by tests/test_linear_flight.py at a coarser mesh.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hale_common import COUPLING  # noqa: E402

from flexgym import provenance  # noqa: E402
from flexgym.aero.gusts import OneMinusCosineGust  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

AEROS = ("nonlinear", "linear", "reduced")


def _build(aero: str, sigma: float, dt: float, cache: Path, **kw):
    if aero == "nonlinear":
        kw["coupling"] = COUPLING
    t0 = time.perf_counter()
    sim = build_simulation("modal", aero=aero, sigma=sigma, pdih=0.25, dt=dt, cache_dir=cache,
                           wake_panels=int(round(1.0 / dt)), **kw)  # fmt: skip
    return sim, time.perf_counter() - t0


def roll_case(sigma: float, cache: Path, duration: float = 20.0) -> dict:
    out = {}
    for aero in AEROS:
        sim, build = _build(aero, sigma, 0.05, cache)
        sim.reset(roll=np.radians(10.0))
        t0 = time.perf_counter()
        rows = np.array([np.r_[o.time, np.degrees(o.euler[0]), o.root_bending[0]]
                         for o in (sim.step() for _ in range(int(duration / 0.05)))])  # fmt: skip
        out[aero] = {"build_s": build, "step_ms": 1e3 * (time.perf_counter() - t0) / len(rows),
                     "time": rows[:, 0].tolist(), "roll_deg": rows[:, 1].tolist(),
                     "root_bending": rows[:, 2].tolist()}  # fmt: skip
        if aero == "reduced":
            out[aero]["order"] = sim.model.plant.order
    ref = np.array(out["nonlinear"]["roll_deg"])
    for aero in AEROS:
        r = np.array(out[aero]["roll_deg"])
        out[aero]["max_roll_difference_deg"] = float(np.abs(r - ref).max())
        for t in (5.0, 10.0, 20.0):
            out[aero][f"roll_at_{t:g}s"] = float(r[int(round(t / 0.05)) - 1])
    return out


def gust_case(cache: Path) -> dict:
    out = {}
    gust = OneMinusCosineGust(1.0, 10.0, (0.0, 0.0, -1.0), front_position=(10.0, 0.0, 0.0))
    for aero in AEROS:
        sim, build = _build(aero, 1.5, 0.025, cache, gust=gust.velocity)
        o0 = sim.reset()
        t0 = time.perf_counter()
        rows = np.array([np.r_[o.time, o.root_bending[0] - o0.root_bending[0],
                               o.load_factor - o0.load_factor]
                         for o in (sim.step() for _ in range(120))])  # fmt: skip
        out[aero] = {"build_s": build, "step_ms": 1e3 * (time.perf_counter() - t0) / len(rows),
                     "time": rows[:, 0].tolist(), "root_bending_increment": rows[:, 1].tolist(),
                     "peak_root_bending_increment": float(rows[:, 1].max()),
                     "peak_load_factor_increment": float(rows[:, 2].max())}  # fmt: skip
    return out


def figure(res: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    for k, sigma in enumerate(("25", "1.5")):
        for aero, style in zip(res["aeros"], ("k-", "C0--", "C1:")):
            r = res["roll"][sigma][aero]
            ax[k].plot(r["time"], r["roll_deg"], style, label=aero)
        ax[k].set(title=f"10-deg roll, σ = {sigma}", xlabel="t (s)", ylabel="roll (deg)")
        ax[k].legend()
    for aero, style in zip(res["aeros"], ("k-", "C0--", "C1:")):
        g = res["gust"][aero]
        ax[2].plot(g["time"], g["root_bending_increment"], style, label=aero)
    ax[2].set(title="20 m 1-cos gust, σ = 1.5", xlabel="t (s)", ylabel="ΔM root (N m)")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "linear_flight.png", dpi=110)


def main() -> None:
    global AEROS
    if "--no-reduced" in sys.argv:  # the reduced model's first build at this size takes minutes
        sys.argv.remove("--no-reduced")
        AEROS = AEROS[:2]
    prov = provenance.start_cli(ROOT)
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp)
        res = {"roll": {f"{s:g}": roll_case(s, cache) for s in (25.0, 1.5)},
               "gust": gust_case(cache), "aeros": list(AEROS)}  # fmt: skip
    prov.write_json(ROOT / "validation" / "results" / "linear_flight.json", res)
    figure(res)
    for s, r in res["roll"].items():
        for aero in AEROS:
            print(
                f"sigma {s:>4} {aero:9s} roll(10 s) {r[aero]['roll_at_10s']:7.3f} deg  "
                f"max diff {r[aero]['max_roll_difference_deg']:.3f} deg  "
                f"{r[aero]['step_ms']:.2f} ms/step, build {r[aero]['build_s']:.1f} s"
            )
    for aero in AEROS:
        g = res["gust"][aero]
        print(
            f"gust {aero:9s} peak dM {g['peak_root_bending_increment']:.2f} N m, "
            f"peak dn {g['peak_load_factor_increment']:.4f}"
        )


if __name__ == "__main__":
    main()
