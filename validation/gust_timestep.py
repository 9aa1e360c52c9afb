"""Time-step convergence of the HALE's gust response: the simulation step of the gust task.

A 1-cos vertical gust (length 2H = 20 m, U_ds = 1 m/s: small, linear range) meets the trimmed
HALE (σ = 1.5, pdih = 1/4, modal structure with 20 modes, nonlinear UVLM, M = 4). The wake
length is held at 30 m (30 main-wing chords) while Δt shrinks, so only the time step changes.
The peak incremental wing-root bending moment ΔM_peak = max_t (M_root(t) − M_root(0)) is
compared with the Richardson extrapolation Δt → 0 of the finest pair (first order: Newmark with
α = 0.01 and the UVLM's wake shedding are both first-order accurate in Δt in the forcing).

Writes validation/results/gust_timestep.json. Run: ``python validation/gust_timestep.py``.
"""

from __future__ import annotations

import json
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

STEPS = (0.05, 0.025, 0.0125, 0.00625)
WAKE_LENGTH = 30.0  # m
GUST_LENGTH, GUST_AMPLITUDE, FRONT = 20.0, 1.0, 5.0  # m, m/s, m ahead of the wing root
DURATION = 2.5  # s: the gust is crossed in (20 + 5 + 10) m / 30 m/s


def peak_increment(dt: float, cache: Path) -> dict:
    gust = OneMinusCosineGust(GUST_AMPLITUDE, 0.5 * GUST_LENGTH, (0.0, 0.0, -1.0),
                              front_position=(FRONT, 0.0, 0.0))  # fmt: skip
    wake = int(round(WAKE_LENGTH / (30.0 * dt)))
    sim = build_simulation("modal", sigma=1.5, pdih=0.25, dt=dt, cache_dir=cache,
                           wake_panels=wake, gust=gust.velocity, coupling=COUPLING)  # fmt: skip
    o0 = sim.reset()
    t0 = time.perf_counter()
    m = [o0.root_bending[0]]
    n = [o0.load_factor]
    for _ in range(int(round(DURATION / dt))):
        o = sim.step()
        m.append(o.root_bending[0])
        n.append(o.load_factor)
    wall = time.perf_counter() - t0
    m, n = np.array(m), np.array(n)
    k = int(np.argmax(m - m[0]))
    return {"dt": dt, "wake_panels": wake, "peak_root_bending_increment": float(m[k] - m[0]),
            "peak_time": float(k * dt), "peak_load_factor_increment": float((n - n[0]).max()),
            "wall_s": wall, "steps": len(m) - 1}  # fmt: skip


def main() -> None:
    prov = provenance.start_cli(ROOT)  # refuse before any work on a dirty tree
    rows = []
    # a fresh trim cache: build_simulation's on-disk key does not cover the code version, so a
    # persistent cache could hand a result file a trim computed by older code
    with tempfile.TemporaryDirectory() as cache:
        for dt in STEPS:
            rows.append(peak_increment(dt, Path(cache)))
            print(json.dumps(rows[-1]))
    fine, finer = rows[-2]["peak_root_bending_increment"], rows[-1]["peak_root_bending_increment"]
    extrapolated = 2.0 * finer - fine
    for r in rows:
        r["error_vs_extrapolated"] = r["peak_root_bending_increment"] / extrapolated - 1.0
    out = {"case": __doc__.splitlines()[0], "gust_length_m": GUST_LENGTH,
           "gust_amplitude_m_s": GUST_AMPLITUDE, "extrapolated_peak": extrapolated,
           "runs": rows}  # fmt: skip
    prov.write_json(ROOT / "validation" / "results" / "gust_timestep.json", out)
    for r in rows:
        print(
            f"dt {r['dt']:.5f}  dM {r['peak_root_bending_increment']:9.3f} N m  "
            f"error {r['error_vs_extrapolated']:+.2%}  {r['wall_s']:.1f} s"
        )


if __name__ == "__main__":
    main()
