"""Root loci of the HALE's monolithic linear system in σ and pdih (paper Sec. IV.B, Fig. 9-10).

Cases: σ in {1.5, 1.75, 2, 5, 10, 25, 50, 100, 500, 1000, 5000} at pdih = 1/4, and pdih in
{0, 1/8, 1/4, 3/8, 1/2} at σ = 1.5 and 5000; V = 30 m/s, 16 elements per semi-span, M = 4,
Δt = c/(M V) = 1/120 s, a wake of 120 rows (30 main-wing chords): the discretization
validation/stability_convergence.py finds converged for the named modes (docs/stability.md).
Each case: trim (the fidelity factory), monolithic system about it, the 50 eigenvalues nearest
z = 1 by shift-invert, modes named from their eigenvectors (flexgym.linear.stability). Along
each locus the flight-mode names are carried from the neighbouring case by the correlation of
the rigid motion (continuity): the σ sweep from σ = 5000 down, the pdih sweeps from pdih = 1/4
outwards. Writes validation/results/root_locus.json and docs/figures/root_locus_sigma.png,
root_locus_pdih.png. ``--elements N`` (and ``--dt``, ``--wake-panels``) for a quick run.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from hale_common import eigenvalue_text  # noqa: E402  (this checkout first on the path)

from flexgym import provenance  # noqa: E402
from flexgym.scenarios.hale import hale_stability  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIGMAS = (1.5, 1.75, 2.0, 5.0, 10.0, 25.0, 50.0, 100.0, 500.0, 1000.0, 5000.0)
PDIHS = (0.0, 0.125, 0.25, 0.375, 0.5)
FLIGHT = ("phugoid", "short period", "Dutch roll", "spiral", "roll subsidence",
          "roll oscillation")  # fmt: skip
MARK = {"phugoid": "o", "short period": "s", "Dutch roll": "^", "spiral": "D",
        "roll subsidence": "v", "roll oscillation": "P"}  # fmt: skip


def run_case(sigma: float, pdih: float, args, cache: str, reference=None) -> dict:
    t0 = time.perf_counter()
    system, modes = hale_stability(sigma, pdih, n_elements_semispan=args.elements, k=50,
                                   dt=args.dt, wake_panels=args.wake_panels, cache_dir=cache,
                                   reference=reference)  # fmt: skip
    return {
        "sigma": sigma,
        "pdih": pdih,
        "n_states": system.n_states,
        "seconds": time.perf_counter() - t0,
        "modes": [
            {
                "name": m.name,
                "re": m.eigenvalue.real,
                "im": m.eigenvalue.imag,
                "frequency": m.frequency,
                "damping": m.damping,
                "rigid_fraction": m.rigid_fraction,
                "symmetric_fraction": m.symmetric_fraction,
            }
            for m in modes
        ],  # fmt: skip
        "_modes": modes,
    }


def sweep(values, start, run) -> list[dict]:
    """``run(value, reference)`` over ``values`` (sorted), from ``start`` outwards, each case
    named by continuity from its neighbour towards ``start``."""
    values = sorted(values)
    i0 = values.index(start)
    out = {start: run(start, None)}
    for seq in (values[i0 + 1 :], values[:i0][::-1]):
        prev = out[start]
        for v in seq:
            out[v] = prev = run(v, prev["_modes"])
    return [out[v] for v in values]


def _mode(case: dict, name: str) -> dict | None:
    return next((m for m in case["modes"] if m["name"] == name), None)


def _locus(ax, cases: list[dict], key: str, names, cmap="viridis", label_fmt="{:g}") -> None:
    vals = [c[key] for c in cases]
    colors = plt.get_cmap(cmap)(np.linspace(0, 1, len(cases)))
    for name in names:
        pts = [(_mode(c, name), col) for c, col in zip(cases, colors)]
        xs = [m["re"] for m, _ in pts if m]
        ys = [m["im"] for m, _ in pts if m]
        ax.plot(xs, ys, "-", color="0.7", lw=0.8)
        for m, col in pts:
            if m:
                ax.plot(m["re"], m["im"], MARK[name], color=col, ms=6)
        if xs:
            ax.annotate(name, (xs[-1], ys[-1]), fontsize=7, xytext=(4, 4),
                        textcoords="offset points")  # fmt: skip
    ax.axvline(0, color="k", lw=0.6)
    ax.grid(alpha=0.3)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, len(cases) - 1))
    cb = plt.colorbar(sm, ax=ax, ticks=range(len(cases)))
    cb.ax.set_yticklabels([label_fmt.format(v) for v in vals], fontsize=7)
    cb.set_label(key)


def _lam(m: dict | None, digits: int = 3) -> str:
    return eigenvalue_text(m, digits, 3, digits + 1)


def tables(summary: dict) -> str:
    """The docs/stability.md tables of a stored results file (``--tables``)."""
    names = ("phugoid", "short period", "Dutch roll", "spiral")
    out = ["| σ (pdih 1/4) | " + " | ".join(names) + " | roll |", "|---" * 6 + "|"]
    for c in summary["sigma_sweep"]:
        roll = _mode(c, "roll oscillation") or _mode(c, "roll subsidence")
        out.append(f"| {c['sigma']:g} | " + " | ".join(_lam(_mode(c, n), 4 if n == "phugoid"
                   else 3) for n in names) + f" | {_lam(roll)} |")  # fmt: skip
    out += ["", "| pdih | σ = 5000: Dutch roll / spiral / phugoid | "
            "σ = 1.5: Dutch roll / spiral / phugoid |", "|---|---|---|"]  # fmt: skip
    sweeps = summary["pdih_sweep"]
    for a, b in zip(sweeps["sigma=5000"], sweeps["sigma=1.5"], strict=True):
        trio = ("Dutch roll", "spiral", "phugoid")
        cells = [" / ".join(_lam(_mode(c, n), 4 if n == "phugoid" else 3) for n in trio)
                 for c in (a, b)]  # fmt: skip
        out.append(f"| {a['pdih']:g} | {cells[0]} | {cells[1]} |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tables", action="store_true",
                        help="print the docs' tables from the stored results; run nothing")
    parser.add_argument("--elements", type=int, default=16)
    parser.add_argument("--dt", type=float, default=1.0 / 120.0)
    parser.add_argument("--wake-panels", type=int, default=120)
    provenance.add_dirty_option(parser)
    args = parser.parse_args()
    if args.tables:
        print(tables(json.loads((ROOT / "validation/results/root_locus.json").read_text())))
        return
    prov = provenance.start(ROOT, allow_dirty=args.allow_dirty)
    cache = tempfile.mkdtemp(prefix="flexgym-root-locus-")
    t0 = time.perf_counter()
    by_sigma = sweep(SIGMAS, 5000.0, lambda s, ref: run_case(s, 0.25, args, cache, ref))
    at_quarter = {c["sigma"]: c for c in by_sigma}
    by_pdih = {s: sweep(PDIHS, 0.25, lambda p, ref, s=s: at_quarter[s] if p == 0.25 else
                        run_case(s, p, args, cache, ref)) for s in (1.5, 5000.0)}  # fmt: skip
    total = time.perf_counter() - t0
    for c in by_sigma + by_pdih[1.5] + by_pdih[5000.0]:
        c.pop("_modes", None)

    fig, ax = plt.subplots(1, 2, figsize=(13, 5))
    _locus(ax[0], by_sigma, "sigma", FLIGHT)
    ax[0].set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)", title="σ sweep, pdih = 1/4 (cf. Fig. 9a)")
    _locus(ax[1], by_sigma, "sigma", ("phugoid", "spiral"))
    ax[1].set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)", title="zoom: phugoid, spiral (Fig. 9b)",
              xlim=(-0.15, 0.03), ylim=(-0.02, 0.35))  # fmt: skip
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "root_locus_sigma.png", dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(2, 2, figsize=(13, 9))
    for row, s in enumerate((5000.0, 1.5)):
        _locus(ax[row, 0], by_pdih[s], "pdih", ("Dutch roll", "spiral", "phugoid"), "plasma")
        ax[row, 0].set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)", xlim=(-0.45, 0.05),
                       title=f"pdih sweep, σ = {s:g} (cf. Fig. 10a)")  # fmt: skip
        _locus(ax[row, 1], by_pdih[s], "pdih", ("phugoid", "spiral"), "plasma")
        ax[row, 1].set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)",
                       title=f"zoom, σ = {s:g} (cf. Fig. 10b)", xlim=(-0.2, 0.05),
                       ylim=(-0.02, 0.35))  # fmt: skip
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "root_locus_pdih.png", dpi=120)
    plt.close(fig)

    summary = {
        "settings": {
            "speed": 30.0,
            "elements_per_semispan": args.elements,
            "chordwise_panels": 4,
            "dt": args.dt,
            "wake_panels": args.wake_panels,
            "names": "flight modes carried along each locus by rigid-motion correlation",
            "eigenvalues": 50,
        },  # fmt: skip
        "total_seconds": total,
        "sigma_sweep": by_sigma,
        "pdih_sweep": {f"sigma={s:g}": cases for s, cases in by_pdih.items()},
    }
    prov.write_json(ROOT / "validation" / "results" / "root_locus.json", summary)
    for c in by_sigma + by_pdih[1.5] + by_pdih[5000.0]:
        line = [f"sigma={c['sigma']:<7g} pdih={c['pdih']:<6g}"]
        for name in FLIGHT:
            m = _mode(c, name)
            if m:
                line.append(f"{name}: {m['re']:+.4f}{m['im']:+.4f}j")
        print("  ".join(line))
    print(json.dumps({"total_seconds": total}))


if __name__ == "__main__":
    main()
