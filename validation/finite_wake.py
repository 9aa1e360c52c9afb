"""The HALE's trim and flight modes with a finite wake against the semi-infinite default.

The default wake ends in a closing row about a kilometre long (semi-infinite); codes that
truncate their wake end it after its rows (``wake_end="finite"``, docs/aero.md "How the wake
ends"). Cases: σ in {25, 1.5} at pdih = 1/4, V = 30 m/s, 16 elements per semi-span, M = 4,
Δt = 0.05 s (V Δt = 1.5 main-wing chords); the semi-infinite wake of 20 rows (the root loci'
setting) and finite wakes of 10, 20, 40 and 80 rows (15-120 m, i.e. 0.5-4 spans of 32 m).
Each case: the trim solved with its wake, the monolithic system about it, the 50 eigenvalues
nearest z = 1, the named flight modes (flexgym.linear.stability). Expected: the finite wake
lacks lift (a horseshoe starting at L), so it trims at a larger angle of attack, and every
quantity tends to the semi-infinite value as L grows. Writes validation/results/
finite_wake.json. ``--elements N`` for a quick run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance  # noqa: E402
from flexgym.linear.monolithic import build_monolithic  # noqa: E402
from flexgym.linear.stability import modes  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIGMAS = (25.0, 1.5)
DT, SEMI_ROWS = 0.05, 20
FINITE_ROWS = (10, 20, 40, 80)
FLIGHT = ("phugoid", "short period", "Dutch roll", "spiral", "roll subsidence",
          "roll oscillation")  # fmt: skip


def run_case(sigma: float, wake_end: str, rows: int, elements: int, cache: str) -> dict:
    """Trim, monolithic system and flight modes of one wake."""
    t0 = time.perf_counter()
    sim = build_simulation("nonlinear", sigma=sigma, pdih=0.25, n_elements_semispan=elements,
                           chordwise_panels=4, dt=DT, wake_panels=rows, wake_end=wake_end,
                           cache_dir=cache)  # fmt: skip
    system = build_monolithic(sim)
    found = modes(system, k=50)
    flight = {m.name: {"re": m.eigenvalue.real, "im": m.eigenvalue.imag,
                       "frequency": m.frequency, "damping": m.damping}
              for m in found if m.name in FLIGHT}  # fmt: skip
    return {"sigma": sigma, "wake_end": wake_end, "wake_rows": rows,
            "wake_length_m": rows * DT * sim.trim.speed, "alpha_deg": np.rad2deg(sim.trim.alpha),
            "thrust_n": sim.trim.thrust, "elevator_deg": np.rad2deg(sim.trim.elevator),
            "n_states": system.n_states, "modes": flight,
            "seconds": time.perf_counter() - t0}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--elements", type=int, default=16, help="elements per semi-span")
    provenance.add_dirty_option(parser)
    args = parser.parse_args()
    prov = provenance.start(ROOT, allow_dirty=args.allow_dirty)
    cache = tempfile.mkdtemp(prefix="flexgym-finite-wake-")
    cases = []
    for sigma in SIGMAS:
        for end, rows in [("semi-infinite", SEMI_ROWS), *(("finite", r) for r in FINITE_ROWS)]:
            c = run_case(sigma, end, rows, args.elements, cache)
            cases.append(c)
            dr = c["modes"].get("Dutch roll", {})
            print(f"sigma {sigma:g} {end:13s} {rows:3d} rows ({c['wake_length_m']:5.1f} m): "
                  f"alpha {c['alpha_deg']:.4f} deg, Dutch roll {dr.get('re', np.nan):+.4f} "
                  f"{dr.get('im', np.nan):+.4f}j, {c['seconds']:.1f} s", flush=True)  # fmt: skip
    summary = {"settings": {"pdih": 0.25, "speed": 30.0, "elements": args.elements,
                            "chordwise_panels": 4, "dt": DT, "k": 50},
               "cases": cases}  # fmt: skip
    prov.write_json(ROOT / "validation" / "results" / "finite_wake.json", summary)


if __name__ == "__main__":
    main()
