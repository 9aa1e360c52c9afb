"""Root loci of the HALE's monolithic linear system in σ and pdih (paper Sec. IV.B, Fig. 9-10).

Cases: σ in {1.5, 1.75, 2, 5, 10, 25, 50, 100, 500, 1000, 5000} at pdih = 1/4, and pdih in
{0, 1/8, 1/4, 3/8, 1/2} at σ = 1.5 and 5000; V = 30 m/s, 16 elements per semi-span, M = 4,
Δt = 0.05 s, a wake of 20 rows (30 main-wing chords). Each case: trim (the fidelity factory),
monolithic system about it, the 50 eigenvalues nearest z = 1 by shift-invert, modes named from
their eigenvectors (flexgym.linear.stability). Writes validation/results/root_locus.json
and docs/figures/root_locus_sigma.png, root_locus_pdih.png. ``--elements N`` for a quick run.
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

from flexgym import provenance  # noqa: E402
from flexgym.scenarios.hale import hale_stability  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIGMAS = (1.5, 1.75, 2.0, 5.0, 10.0, 25.0, 50.0, 100.0, 500.0, 1000.0, 5000.0)
PDIHS = (0.0, 0.125, 0.25, 0.375, 0.5)
FLIGHT = ("phugoid", "short period", "Dutch roll", "spiral", "roll subsidence",
          "roll oscillation")  # fmt: skip
MARK = {"phugoid": "o", "short period": "s", "Dutch roll": "^", "spiral": "D",
        "roll subsidence": "v", "roll oscillation": "P"}  # fmt: skip


def run_case(sigma: float, pdih: float, elements: int, cache: str) -> dict:
    t0 = time.perf_counter()
    system, modes = hale_stability(sigma, pdih, n_elements_semispan=elements, k=50,
                                   cache_dir=cache)  # fmt: skip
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
    }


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--elements", type=int, default=16)
    provenance.add_dirty_option(parser)
    args = parser.parse_args()
    prov = provenance.start(ROOT, allow_dirty=args.allow_dirty)
    cache = tempfile.mkdtemp(prefix="flexgym-root-locus-")
    t0 = time.perf_counter()
    by_sigma = [run_case(s, 0.25, args.elements, cache) for s in SIGMAS]
    by_pdih = {s: [run_case(s, p, args.elements, cache) if p != 0.25 else
                   next(c for c in by_sigma if c["sigma"] == s) for p in PDIHS]
               for s in (1.5, 5000.0)}  # fmt: skip
    total = time.perf_counter() - t0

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
            "dt": 0.05,
            "wake_panels": 20,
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
