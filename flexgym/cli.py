"""``flexgym`` command line.

``flexgym`` (or ``flexgym wing``): the HALE wing's nonlinear static deflection under gravity and its
natural frequencies against the exact beam-theory values, as a table and a plot.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _wing(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexgym.aircraft.hale import EI_CHORD, EI_FLAP, GJ, GRAVITY, WING_MASS
    from flexgym.aircraft.patil_wing import build_patil_wing
    from flexgym.structure import clamped_modes, solve_static

    w = build_patil_wing(sigma=args.sigma, n_elements=args.elements)
    model = w.model
    g = np.array([0.0, 0.0, GRAVITY])  # A: x forward, y span, z down
    res = solve_static(model, gravity=g, n_load_steps=2)
    tip = res.state.pos[w.nodes[-1]]
    span = model.nodes0[w.nodes[-1], 1]
    print(f"Patil/HALE wing, sigma = {args.sigma}, {args.elements} three-noded elements")
    print(f"static sag under gravity: tip z = {tip[2]:.4f} m ({tip[2] / span:.2%} of span), "
          f"Newton iterations {res.report.total_iterations}")  # fmt: skip
    modes = clamped_modes(model, 6)
    s = args.sigma
    bl = np.array([1.87510407, 4.69409113, 7.85475744])
    flap = bl**2 / span**2 * np.sqrt(EI_FLAP * s / WING_MASS)
    exact = {
        "1st flap": flap[0],
        "2nd flap": flap[1],
        "1st torsion": np.pi / (2 * span) * np.sqrt(GJ * s / 0.1),
        "1st edge": bl[0] ** 2 / span**2 * np.sqrt(EI_CHORD * s / WING_MASS),
        "3rd flap": flap[2],
    }
    ref = sorted(exact.items(), key=lambda kv: kv[1])
    print(f"\n{'mode':<12} {'flexgym rad/s':>14} {'beam theory':>12} {'error':>9}")
    for (name, val), got in zip(ref, modes.frequencies[:5]):
        print(f"{name:<12} {got:14.4f} {val:12.4f} {got / val - 1:9.2e}")
    print(
        "(beam theory: Euler-Bernoulli bending, St Venant torsion; flexgym includes the rotary "
        "inertia J_zz = 0.1 kg m of the chordwise mass, which lowers the edge mode ~0.1 %)"
    )
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    y = res.state.pos[w.nodes, 1]
    ax[0].plot(model.nodes0[w.nodes, 1], 0 * y, "k--", label="undeformed")
    ax[0].plot(y, -res.state.pos[w.nodes, 2], "o-", ms=3, label="under gravity")
    ax[0].set(xlabel="span y (m)", ylabel="height −z (m)", title="static deflection")
    ax[0].legend()
    free = model.node_dof[w.nodes]
    for k in range(3):
        shape = np.r_[0.0, modes.shapes[free[1:] + 2, k]]
        ax[1].plot(model.nodes0[w.nodes, 1], shape / np.abs(shape).max(),
                   label=f"{modes.frequencies[k]:.3f} rad/s")  # fmt: skip
    ax[1].set(xlabel="span y (m)", ylabel="normalized z", title="mode shapes (vertical)")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"\nplot saved to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="flexgym", description=__doc__)
    sub = parser.add_subparsers(dest="command")
    p = sub.add_parser("wing", help="HALE wing static deflection and modes (default)")
    for q in (parser, p):
        q.add_argument("--sigma", type=float, default=1.0, help="stiffness factor σ")
        q.add_argument("--elements", type=int, default=16, help="three-noded elements")
        q.add_argument("--output", default="results/wing.png", help="plot file")
    args = parser.parse_args(argv)
    return _wing(args)


if __name__ == "__main__":
    sys.exit(main())
