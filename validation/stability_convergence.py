"""Discretization convergence of the HALE's named modes (issue 22, items 3 and 4).

Time step: σ = 25 and 1.5, pdih = 1/4, 16 elements per semi-span, M = 4, V = 30 m/s, the wake
length kept at 30 chords (rows = 30 c / (V Δt)): Δt = 0.05, 1/40, 1/80, 1/120 s (1/120 s =
c/(M V), wake panels as long as the bound ones), and the wake length at Δt = 1/120 s: 20 chords
(80 rows) against 30. Empennage lattice (σ = 25 and 1.5, Δt = 1/120 s, 80 rows): the tail's
spanwise panels 8 -> 16, the fin's 4 -> 8, and the tail's and fin's chordwise panels 4 -> 8
(the wing keeps M = 4), one at a time; the lateral-directional modes (Dutch roll, spiral, roll).
Each case: trim, monolithic system, 50 eigenvalues, names (flexgym.linear.stability). The
empennage panel counts are module constants of flexgym.aircraft.hale, patched here per case
with a cache of its own (the trim cache keys on the lattice too, but not on these constants'
names). Writes validation/results/stability_convergence.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from hale_common import eigenvalue_text  # this checkout first on the path

from flexgym import provenance
from flexgym.aircraft import hale as hale_aircraft
from flexgym.scenarios.hale import hale_stability

ROOT = Path(__file__).resolve().parents[1]
NAMED = ("phugoid", "short period", "Dutch roll", "spiral", "roll oscillation",
         "roll subsidence")  # fmt: skip
SPEED, CHORD = 30.0, 1.0


@contextmanager
def empennage(tail_span: int = 8, fin_span: int = 4, chordwise: int | None = None):
    """The tail/fin lattice with these panel counts (chordwise: the empennage's own M)."""
    saved = (hale_aircraft.TAIL_SPANWISE_PANELS, hale_aircraft.FIN_SPANWISE_PANELS,
             hale_aircraft.Surface.rectangular)  # fmt: skip
    original = saved[2]

    def rectangular(name, chord, m, n, **kw):
        return original(name, chord, chordwise if chordwise and name != "wing" else m, n, **kw)

    hale_aircraft.TAIL_SPANWISE_PANELS, hale_aircraft.FIN_SPANWISE_PANELS = tail_span, fin_span
    hale_aircraft.Surface.rectangular = rectangular
    try:
        yield
    finally:
        (hale_aircraft.TAIL_SPANWISE_PANELS, hale_aircraft.FIN_SPANWISE_PANELS,
         hale_aircraft.Surface.rectangular) = saved  # fmt: skip


def case(sigma: float, dt: float, rows: int, elements: int, cache: str, **lattice) -> dict:
    t0 = time.perf_counter()
    with empennage(**lattice):
        system, found = hale_stability(sigma, 0.25, n_elements_semispan=elements, dt=dt,
                                       wake_panels=rows, k=50, cache_dir=cache)  # fmt: skip
    named = {m.name: m for m in found if m.name in NAMED}
    return {
        "sigma": sigma, "dt": dt, "wake_rows": rows, "wake_chords": rows * SPEED * dt / CHORD,
        "lattice": lattice, "n_states": system.n_states, "seconds": time.perf_counter() - t0,
        "modes": {n: {"re": m.eigenvalue.real, "im": m.eigenvalue.imag, "damping": m.damping,
                      "frequency": m.frequency} for n, m in named.items()},
    }  # fmt: skip


def change(a: dict, b: dict) -> dict:
    """|Δλ|/|λ| and the damping ratio's relative change of each mode named in both."""
    out = {}
    for n in a["modes"]:
        if n in b["modes"]:
            la = complex(a["modes"][n]["re"], a["modes"][n]["im"])
            lb = complex(b["modes"][n]["re"], b["modes"][n]["im"])
            za, zb = a["modes"][n]["damping"], b["modes"][n]["damping"]
            out[n] = {"eigenvalue": abs(la - lb) / abs(lb),
                      "damping": abs(za - zb) / max(abs(zb), 1e-12)}  # fmt: skip
    return out


def _lam(m: dict | None) -> str:
    return eigenvalue_text(m, 4, 4, 4)


def tables(summary: dict) -> str:
    """The docs/stability.md tables of a stored results file (``--tables``)."""
    out = []
    for key, ts in summary["time_step"].items():
        out += [f"{key}: Δt (wake rows, chords) | " + " | ".join(NAMED[:4]) + " | roll |",
                "|---" * 6 + "|"]  # fmt: skip
        for r in ts["runs"]:
            m = r["modes"]
            roll = m.get("roll oscillation") or m.get("roll subsidence")
            cells = " | ".join(_lam(m.get(n)) for n in NAMED[:4])
            out.append(f"| {r['dt']:.4g} s ({r['wake_rows']}, {r['wake_chords']:g}) | {cells} | "
                       f"{_lam(roll)} |")  # fmt: skip
        out.append("")
        rows = ts["change_against_dt_1/120_30_chords"] + [ts["wake_20_against_30_chords"]]
        labels = [f"Δt = {r['dt']:.4g} s" for r in ts["runs"][:-2]] + ["20-chord wake"]
        out += [f"{key}: change of λ (of ζ) against Δt = 1/120 s, 30 chords | "
                + " | ".join(NAMED[:4]) + " | roll |", "|---" * 6 + "|"]  # fmt: skip
        for label, ch in zip(labels, rows, strict=True):
            roll = ch.get("roll oscillation") or ch.get("roll subsidence")
            cells = [ch.get(n) for n in NAMED[:4]] + [roll]
            out.append(f"| {label} | " + " | ".join(
                "—" if c is None else f"{c['eigenvalue']:.2%} ({c['damping']:.2%})"
                for c in cells) + " |")  # fmt: skip
        out.append("")
    for key, lat in summary["empennage_lattice"].items():
        out += [f"{key}: empennage (baseline {lat['baseline']}), change of λ (of ζ) | "
                "Dutch roll | spiral | roll |", "|---|---|---|---|"]  # fmt: skip
        for label, v in lat.items():
            if label == "baseline":
                continue
            ch = v["change_against_baseline"]
            roll = ch.get("roll oscillation") or ch.get("roll subsidence")
            cells = [ch.get("Dutch roll"), ch.get("spiral"), roll]
            out.append(f"| {label} | " + " | ".join(
                "—" if c is None else f"{c['eigenvalue']:.2%} ({c['damping']:.2%})"
                for c in cells) + " |")  # fmt: skip
        out.append("")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tables", action="store_true",
                        help="print the docs' tables from the stored results; run nothing")
    parser.add_argument("--elements", type=int, default=16)
    parser.add_argument("--sigmas", type=float, nargs="+", default=[25.0, 1.5])
    provenance.add_dirty_option(parser)
    args = parser.parse_args()
    if args.tables:
        path = ROOT / "validation/results/stability_convergence.json"
        print(tables(json.loads(path.read_text())))
        return
    prov = provenance.start(ROOT, allow_dirty=args.allow_dirty)
    t0 = time.perf_counter()
    time_step, lattice = {}, {}
    for sigma in args.sigmas:
        cache = tempfile.mkdtemp(prefix="flexgym-conv-")
        runs = [case(sigma, dt, round(30 * CHORD / (SPEED * dt)), args.elements, cache)
                for dt in (0.05, 1 / 40, 1 / 80, 1 / 120)]  # fmt: skip
        short = case(sigma, 1 / 120, 80, args.elements, cache)
        finest = runs[-1]
        time_step[f"sigma={sigma:g}"] = {
            "runs": runs + [short],
            "change_against_dt_1/120_30_chords": [change(r, finest) for r in runs[:-1]],
            "wake_20_against_30_chords": change(short, finest),
        }
        base = short
        variants = {"tail_spanwise_16": dict(tail_span=16), "fin_spanwise_8": dict(fin_span=8),
                    "empennage_chordwise_8": dict(chordwise=8)}  # fmt: skip
        res = {}
        for label, lat in variants.items():
            r = case(sigma, 1 / 120, 80, args.elements, tempfile.mkdtemp(prefix="flexgym-emp-"),
                     **lat)  # fmt: skip
            res[label] = {"run": r, "change_against_baseline": change(base, r)}
        lattice[f"sigma={sigma:g}"] = {"baseline": "tail 8 x 4, fin 4 x 4 panels", **res}
        key = f"sigma={sigma:g}"
        print(json.dumps({"sigma": sigma, "time_step": time_step[key],
                          "lattice": lattice[key]}, default=float)[:4000])  # fmt: skip
    summary = {
        "settings": {"speed": SPEED, "elements_per_semispan": args.elements,
                     "chordwise_panels": 4, "pdih": 0.25, "eigenvalues": 50},  # fmt: skip
        "total_seconds": time.perf_counter() - t0,
        "time_step": time_step,
        "empennage_lattice": lattice,
    }
    prov.write_json(ROOT / "validation" / "results" / "stability_convergence.json", summary)
    print(json.dumps({"total_seconds": summary["total_seconds"]}))


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
