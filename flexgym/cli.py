"""``flexgym`` command line.

* ``flexgym`` (or ``flexgym wing``): the HALE wing's nonlinear static deflection under gravity and
  its natural frequencies against the exact beam-theory values, as a table and a plot;
* ``flexgym trim --sigma 1.5 --pdih 0.25``: trim of the HALE for level flight;
* ``flexgym simulate --sigma 1.5 --roll0-deg 10 --time 50``: open-loop coupled flight from the
  trim (banked by roll0), written as CSV and NPZ time histories and a plot.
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


def _trim(args: argparse.Namespace):
    import time

    from flexgym.aeroelastic.trim import trim_hale
    from flexgym.aircraft.hale import build_hale

    ac = build_hale(args.sigma, args.pdih, args.elements)
    t0 = time.perf_counter()
    tr = trim_hale(ac, speed=args.speed)
    wall = time.perf_counter() - t0
    print(f"HALE sigma = {args.sigma}, pdih = {args.pdih}, V = {args.speed} m/s "
          f"({args.elements} elements per semi-span, M = 4, horseshoe wake)")  # fmt: skip
    print(f"  angle of attack   {np.rad2deg(tr.alpha):8.4f} deg")
    print(f"  elevator          {np.rad2deg(tr.elevator):8.4f} deg (trailing edge down > 0)")
    print(f"  thrust/propeller  {tr.thrust:8.4f} N")
    tip = tr.tip_deflection(ac)
    print(f"  tip deflection    {tip:8.4f} m ({tip / 16:.3f} B)")
    print(f"  {tr.iterations} Newton iterations, {wall:.2f} s")
    return ac, tr


def _simulate(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexgym.aero.gusts import OneMinusCosineGust
    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS, CoupledSimulation
    from flexgym.aeroelastic.trim import perturbed_equilibrium
    from flexgym.structure.modal import ModalIntegrator, ModalModel

    ac, tr = _trim(args)
    roll = np.deg2rad(args.roll0_deg)
    st0 = perturbed_equilibrium(ac, tr, roll) if roll else tr.state
    integrator = None
    if args.structure != "nonlinear":
        n_el = 0 if args.structure == "rigid" else args.modes
        modal = ModalModel.build(ac.model, n_elastic=n_el, equilibrium=tr.state)
        fid = "mean-axes" if args.structure == "mean-axes" else "modal"
        integrator = ModalIntegrator(modal, args.dt, fidelity=fid)
    gust = None
    if args.gust_amplitude:
        # vertical 1-cos gust (G is z-down: up is −z) whose front stands 30 m ahead of the nose
        gust = OneMinusCosineGust(args.gust_amplitude, 0.5 * args.gust_length, (0.0, 0.0, -1.0),
                                  front_position=(30.0, 0.0, 0.0)).velocity  # fmt: skip
    sim = CoupledSimulation(ac, tr, dt=args.dt, integrator=integrator, gust=gust)
    sim.reset(initial=st0, roll=roll)
    rows = sim.run(args.time, progress=True)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / (f"hale_{args.structure}_s{args.sigma:g}_p{args.pdih:g}_roll{args.roll0_deg:g}"
                  f"_gust{args.gust_amplitude:g}")  # fmt: skip
    np.savetxt(f"{stem}.csv", rows, delimiter=",", header=",".join(OUTPUT_COLUMNS), comments="")
    np.savez(f"{stem}.npz", rows=rows, columns=np.array(OUTPUT_COLUMNS))
    col = {c: i for i, c in enumerate(OUTPUT_COLUMNS)}
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    t = rows[:, 0]
    ax[0].plot(t, np.rad2deg(rows[:, col["roll"]]))
    ax[0].set(xlabel="t (s)", ylabel="roll (deg)")
    ax[1].plot(rows[:, col["y_g"]], rows[:, col["x_g"]])
    ax[1].set(xlabel="y_G (m)", ylabel="x_G (m)", title="trajectory")
    ax[1].axis("equal")
    ax[2].plot(t, rows[:, col["tip_right"]] / 16, label="right")
    ax[2].plot(t, rows[:, col["tip_left"]] / 16, label="left")
    ax[2].set(xlabel="t (s)", ylabel="tip deflection / B")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(f"{stem}.png", dpi=120)
    print(f"time history: {stem}.csv / .npz, plot: {stem}.png")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="flexgym", description=__doc__)
    sub = parser.add_subparsers(dest="command")
    p = sub.add_parser("wing", help="HALE wing static deflection and modes (default)")
    for q in (parser, p):
        q.add_argument("--sigma", type=float, default=1.0, help="stiffness factor σ")
        q.add_argument("--elements", type=int, default=16, help="three-noded elements")
        q.add_argument("--output", default="results/wing.png", help="plot file")
    for name in ("trim", "simulate"):
        q = sub.add_parser(name, help=f"HALE {name}")
        q.add_argument("--sigma", type=float, default=1.5, help="stiffness factor σ")
        q.add_argument("--pdih", type=float, default=0.25, help="dihedral span fraction")
        q.add_argument("--speed", type=float, default=30.0, help="flight speed (m/s)")
        q.add_argument("--elements", type=int, default=16, help="elements per semi-span")
        if name == "simulate":
            q.add_argument("--roll0-deg", type=float, default=10.0, help="initial bank")
            q.add_argument("--time", type=float, default=50.0, help="duration (s)")
            q.add_argument("--dt", type=float, default=0.05, help="time step (s)")
            q.add_argument("--output", default="results", help="output folder")
            q.add_argument("--structure", default="nonlinear",
                           choices=["nonlinear", "modal", "mean-axes", "rigid"])  # fmt: skip
            q.add_argument("--modes", type=int, default=20, help="elastic modes (modal)")
            q.add_argument(
                "--gust-amplitude",
                type=float,
                default=0.0,
                help="vertical 1-cos gust velocity U_ds (m/s), 0: still air",
            )
            q.add_argument("--gust-length", type=float, default=20.0,
                           help="gust length 2H (m)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.command == "trim":
        _trim(args)
        return 0
    if args.command == "simulate":
        return _simulate(args)
    return _wing(args)


if __name__ == "__main__":
    sys.exit(main())
