"""``flexgym`` command line.

* ``flexgym wing --sigma 1 --elements 16`` (``flexgym`` alone: the same with the defaults): the
  HALE wing's nonlinear static deflection under gravity and its natural frequencies against the
  exact beam-theory values, as a table and a plot;
* ``flexgym trim --sigma 1.5 --pdih 0.25``: trim of the HALE for level flight;
* ``flexgym simulate --sigma 1.5 --roll0-deg 10 --time 50``: open-loop coupled flight from the
  trim (banked by roll0), written as CSV and NPZ time histories and a plot;
* ``flexgym stability --sigma 1.5 --pdih 0.25``: eigenvalues of the monolithic linear system
  about the trim (Eq. 12), the named modes as a table and an eigenvalue plot;
* ``flexgym flutter --speeds 20:45:1``: flutter/divergence speed sweep of a clamped wing
  (monolithic clamped system): the Patil wing (default) or ``--wing goland``.

Every option belongs to a subcommand and goes after it (``flexgym trim --sigma 3``); an option
before the subcommand is an error rather than silently overridden by the subcommand's default.
Arguments are checked before any computation (ranges, a writable output folder); an error prints
one line naming the cause and exits with status 2 (bad arguments) or 1 (the computation
failed). ``FLEXGYM_TRACEBACK=1`` re-raises instead, for debugging.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

SUBCOMMANDS = ("wing", "trim", "simulate", "rollout", "stability", "flutter")


class UsageError(Exception):
    """Bad command-line arguments (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    # argparse prints the usage block and exits; we want one line, raised to main()
    def error(self, message: str):  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} -h')")


# ---- argument types: each rejects a bad value with a message naming the rule ------------------
def _number(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return x


def _positive(text: str) -> float:
    x = _number(text)
    if x <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return x


def _non_negative(text: str) -> float:
    x = _number(text)
    if x < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return x


def _dihedral_fraction(text: str) -> float:
    x = _number(text)
    if not 0.0 <= x <= 0.5:
        raise argparse.ArgumentTypeError(f"must lie in [0, 0.5], got {text}")
    return x


def _count(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {n}")
        return n

    return parse


def _speed_range(text: str) -> tuple[float, float, float]:
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected START:STOP:STEP, got {text!r}")
    a, b, c = (_positive(p) for p in parts)
    if b < a:
        raise argparse.ArgumentTypeError(f"STOP must be >= START, got {text!r}")
    return a, b, c


def _check_writable(folder: Path) -> None:
    """Create ``folder`` if needed and prove a file can be written there (before a long run)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".flexgym-write-test-"):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise UsageError(f"output folder '{folder}' is not writable: {reason}") from None


# ---- subcommands ------------------------------------------------------------------------------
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


def _print_trim(args: argparse.Namespace, ac, tr, wall: float) -> None:
    from flexgym.aircraft.hale import SEMI_SPAN

    reading = ac.structure.info.get("dihedral_member", "flexible")
    print(f"HALE sigma = {args.sigma}, pdih = {args.pdih} ({reading} dihedral member), "
          f"V = {args.speed} m/s ({args.elements} elements per semi-span, M = 4, "
          "horseshoe wake)")  # fmt: skip
    print(f"  angle of attack   {np.rad2deg(tr.alpha):8.4f} deg")
    print(f"  elevator          {np.rad2deg(tr.elevator):8.4f} deg (trailing edge down > 0)")
    print(f"  thrust/propeller  {tr.thrust:8.4f} N")
    tip = tr.tip_deflection(ac)
    print(f"  tip deflection    {tip:8.4f} m ({tip / SEMI_SPAN:.3f} B)")
    print(f"  {tr.iterations} Newton iterations, {wall:.2f} s")


def _trim(args: argparse.Namespace):
    import time

    from flexgym.aircraft.hale import build_hale
    from flexgym.scenarios.hale import trim_hale

    ac = build_hale(args.sigma, args.pdih, args.elements, dihedral_member=args.dihedral_member)
    t0 = time.perf_counter()
    tr = trim_hale(ac, speed=args.speed)
    _print_trim(args, ac, tr, time.perf_counter() - t0)
    return ac, tr


def _simulate(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import time

    import matplotlib.pyplot as plt

    from flexgym.aero.gusts import OneMinusCosineGust
    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS
    from flexgym.aircraft.hale import SEMI_SPAN
    from flexgym.scenarios.hale import build_simulation

    gust = None
    if args.gust_amplitude:
        # vertical 1-cos gust (G is z-down: up is −z). At t = 0 the wing root (origin of A) is
        # at the origin of G and the aircraft flies along +x_G, so the front at x_G = gust_front
        # stands that far ahead of the wing root (the wing's leading edge is half a chord ahead)
        gust = OneMinusCosineGust(args.gust_amplitude, 0.5 * args.gust_length, (0.0, 0.0, -1.0),
                                  front_position=(args.gust_front, 0.0, 0.0)).velocity  # fmt: skip
    t0 = time.perf_counter()
    # the one fidelity factory (as the environments and validation scripts use)
    sim = build_simulation(args.structure, sigma=args.sigma, pdih=args.pdih,
                           n_elements_semispan=args.elements, n_modes=args.modes, dt=args.dt,
                           speed=args.speed, gust=gust)  # fmt: skip
    _print_trim(args, sim.aircraft, sim.trim, time.perf_counter() - t0)
    # the paper's banked start: the static shape re-solved for the banked gravity
    sim.reset(roll=np.deg2rad(args.roll0_deg), equilibrium=True)
    rows = sim.run(args.time, progress=True)
    out = Path(args.output)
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
    ax[2].plot(t, rows[:, col["tip_right"]] / SEMI_SPAN, label="right")
    ax[2].plot(t, rows[:, col["tip_left"]] / SEMI_SPAN, label="left")
    ax[2].set(xlabel="t (s)", ylabel="tip deflection / B")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(f"{stem}.png", dpi=120)
    print(f"time history: {stem}.csv / .npz, plot: {stem}.png")
    return 0


def _stability(args: argparse.Namespace) -> int:
    import time

    from flexgym.linear.stability import mode_table, plot_modes
    from flexgym.scenarios.hale import hale_stability

    _stability_discretization(args)
    t0 = time.perf_counter()
    system, modes = hale_stability(
        args.sigma, args.pdih, n_elements_semispan=args.elements, chordwise_panels=args.panels,
        dt=args.dt, speed=args.speed, wake_panels=args.wake_panels, k=args.eigenvalues,
        wake_end=args.wake_end,
    )  # fmt: skip
    print(f"HALE sigma = {args.sigma}, pdih = {args.pdih}, V = {args.speed} m/s: monolithic "
          f"system of {system.n_states} states ({args.elements} elements per semi-span, "
          f"M = {args.panels}, {args.wake_panels} wake rows ({args.wake_end}), "
          f"dt = {args.dt} s), "
          f"{len(modes)} modes near z = 1 in {time.perf_counter() - t0:.1f} s")  # fmt: skip
    print(mode_table(modes))
    if args.convergence:
        _print_convergence(args, modes)
    out = Path(args.output) / f"stability_s{args.sigma:g}_p{args.pdih:g}.png"
    plot_modes(modes, out, f"HALE σ = {args.sigma:g}, pdih = {args.pdih:g}")
    print(f"eigenvalue plot: {out}")
    return 0


#: the stability command's default wake length (main-wing chords): 20 moves the short period
#: and the roll by 10-15 % against 30 (validation/stability_convergence.py)
STABILITY_WAKE_CHORDS = 30.0


def _stability_discretization(args: argparse.Namespace) -> None:
    """Defaults: Δt = c/(M V) (wake panels as long as the bound ones) and a 30-chord wake, the
    discretization validation/stability_convergence.py finds converged for the named modes
    (docs/stability.md, "Discretization")."""
    from flexgym.aircraft.hale import CHORD

    if args.dt is None:
        args.dt = CHORD / (args.panels * args.speed)
    if args.wake_panels is None:
        args.wake_panels = max(2, round(STABILITY_WAKE_CHORDS * CHORD / (args.speed * args.dt)))


#: the flight-dynamics names whose discretization error --convergence reports
_FLIGHT_MODES = ("phugoid", "short period", "Dutch roll", "roll oscillation", "spiral",
                 "roll subsidence")  # fmt: skip


def _print_convergence(args: argparse.Namespace, modes) -> None:
    """Each flight mode again at Δt/2 (twice the wake rows: the same wake length, and twice the
    chordwise panels' time resolution), and the relative change: the table's discretization
    error in time."""
    from flexgym.scenarios.hale import hale_stability

    _, fine = hale_stability(
        args.sigma, args.pdih, n_elements_semispan=args.elements, chordwise_panels=args.panels,
        dt=args.dt / 2, speed=args.speed, wake_panels=2 * args.wake_panels, k=args.eigenvalues,
        wake_end=args.wake_end,
    )  # fmt: skip
    by_name = {m.name: m for m in fine}
    print(f"discretization error: each flight mode at dt = {args.dt:g} s against dt = "
          f"{args.dt / 2:g} s ({2 * args.wake_panels} wake rows)")  # fmt: skip
    for m in modes:
        if m.name not in _FLIGHT_MODES:
            continue
        f = by_name.get(m.name)
        if f is None:
            print(f"  {m.name:18s} {m.eigenvalue.real:+10.5f} {m.eigenvalue.imag:+10.5f}j   "
                  f"not named at dt/2")  # fmt: skip
            continue
        change = abs(m.eigenvalue - f.eigenvalue) / max(abs(f.eigenvalue), 1e-12)
        dz = abs(m.damping - f.damping)
        print(f"  {m.name:18s} {m.eigenvalue.real:+10.5f} {m.eigenvalue.imag:+10.5f}j -> "
              f"{f.eigenvalue.real:+10.5f} {f.eigenvalue.imag:+10.5f}j   |dλ|/|λ| = "
              f"{change:.2%}, d zeta = {dz:.4f}")  # fmt: skip


def _flutter(args: argparse.Namespace) -> int:
    from flexgym.scenarios.flutter import flutter_sweep

    start, stop, step = args.speeds or FLUTTER_SPEEDS[args.wing]
    speeds = np.arange(start, stop + 1e-9, step)
    if speeds.size < 2:
        raise UsageError(f"--speeds: need at least two speeds, got {start:g}:{stop:g}:{step:g}")
    if args.wing == "goland" and args.sigma != 1.0:
        raise UsageError("--sigma: the Goland wing has no stiffness factor (Patil wing only)")
    mirrored = None if args.root == "default" else args.root == "symmetry"
    res = flutter_sweep(speeds, wing=args.wing, chordwise_panels=args.panels,
                        wake_chords=args.wake_chords, n_elements=args.elements, sigma=args.sigma,
                        mirrored=mirrored, rho=args.rho, max_phase=args.max_phase,
                        wake_end=args.wake_end)  # fmt: skip
    root = "symmetry plane" if res.settings["mirrored"] else "free"
    print(f"{args.wing} wing sigma = {args.sigma}, {args.elements} elements, M = {args.panels}, "
          f"wake {args.wake_chords:g} chords ({args.wake_end}), root {root}, "
          f"rho = {res.rho} kg/m^3")  # fmt: skip
    for v, lam in zip(res.speeds, res.critical):
        print(f"  V = {v:6.2f} m/s  least-stable lambda = {lam.real:+9.4f} {lam.imag:+9.4f}j")
    print(f"flutter: {res.describe('flutter')}; divergence: {res.describe('divergence')}")
    return 0


#: default sweeps (m/s) around each wing's flutter speed
FLUTTER_SPEEDS = {"patil": (20.0, 45.0, 1.0), "goland": (50.0, 200.0, 5.0)}


# ---- parser -----------------------------------------------------------------------------------
class _RenamedOption(argparse.Action):
    """An old option name: stores into the new option's destination, with a FutureWarning."""

    def __init__(self, *args, new: str, **kwargs) -> None:
        self.new = new
        super().__init__(*args, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        warnings.warn(f"{option_string} is renamed {self.new}", FutureWarning, stacklevel=2)
        setattr(namespace, self.dest, values)


def _semispan_elements(q: argparse.ArgumentParser, minimum: int, help_text: str) -> None:
    """``--elements-semispan`` (and its old name ``--elements``, hidden) into ``elements``."""
    q.add_argument("--elements-semispan", dest="elements", type=_count(minimum), default=16,
                   help=help_text)  # fmt: skip
    q.add_argument("--elements", dest="elements", type=_count(minimum), action=_RenamedOption,
                   new="--elements-semispan", help=argparse.SUPPRESS)  # fmt: skip


def _wake_end_option(parser: argparse.ArgumentParser) -> None:
    """``--wake-end`` (flexgym.aero.uvlm.WAKE_ENDS; not imported here: the CLI starts light)."""
    parser.add_argument("--wake-end", choices=("semi-infinite", "finite"),
                        default="semi-infinite",
                        help="semi-infinite (default: the oldest row is a long closing row) or "
                        "finite (the wake ends after its rows, as in codes that truncate it)",
                        )  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    from flexgym import __version__

    parser = _Parser(prog="flexgym", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("--version", action="version", version=f"flexgym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{" + ",".join(SUBCOMMANDS) + "}")
    p = sub.add_parser("wing", help="HALE wing static deflection and modes (the default)")
    p.add_argument("--sigma", type=_positive, default=1.0, help="stiffness factor σ (> 0)")
    p.add_argument("--elements", type=_count(1), default=16,
                   help="three-noded elements of the whole wing (>= 1)")  # fmt: skip
    p.add_argument("--output", default="results/wing.png", help="plot file")
    for name in ("trim", "simulate"):
        q = sub.add_parser(name, help=f"HALE {name}")
        q.add_argument("--sigma", type=_positive, default=1.5, help="stiffness factor σ (> 0)")
        q.add_argument("--pdih", type=_dihedral_fraction, default=0.25,
                       help="dihedral span fraction, in [0, 0.5]")  # fmt: skip
        q.add_argument("--speed", type=_positive, default=30.0, help="flight speed (m/s, > 0)")
        # at least one element in each of the three segments (propeller, inner, dihedral)
        _semispan_elements(q, 3, "elements per semi-span (>= 3)")
        if name == "trim":  # (simulate builds through the fidelity factory: flexible only)
            q.add_argument("--dihedral-member", default="flexible", choices=["flexible", "rigid"],
                           help="reading of the paper's dihedral members")  # fmt: skip
        if name != "simulate":
            continue
        q.add_argument("--roll0-deg", type=_number, default=10.0, help="initial bank (deg)")
        q.add_argument("--time", type=_positive, default=50.0, help="duration (s, > 0)")
        q.add_argument("--dt", type=_positive, default=0.05, help="time step (s, > 0)")
        q.add_argument("--output", default="results", help="output folder")
        q.add_argument("--structure", default="nonlinear",
                       choices=["nonlinear", "modal", "mean-axes", "rigid"])  # fmt: skip
        q.add_argument("--modes", type=_count(1), default=20,
                       help="elastic modes (modal, mean-axes; >= 1)")  # fmt: skip
        gust_help = {
            "amplitude": "vertical 1-cos gust velocity U_ds (m/s, up > 0); 0: still air",
            "length": "gust length 2H (m, > 0)",
            "front": "gust front distance ahead of the wing root at t = 0 (m, >= 0)",
        }
        q.add_argument("--gust-amplitude", type=_number, default=0.0, help=gust_help["amplitude"])
        q.add_argument("--gust-length", type=_positive, default=20.0, help=gust_help["length"])
        q.add_argument("--gust-front", type=_non_negative, default=30.0, help=gust_help["front"])
    q = sub.add_parser("stability", help="eigenvalues of the linear monolithic HALE system")
    q.add_argument("--sigma", type=_positive, default=1.5, help="stiffness factor σ (> 0)")
    q.add_argument("--pdih", type=_dihedral_fraction, default=0.25,
                   help="dihedral span fraction, in [0, 0.5]")  # fmt: skip
    q.add_argument("--speed", type=_positive, default=30.0, help="flight speed (m/s, > 0)")
    _semispan_elements(q, 3, "elements per semi-span (>= 3)")
    q.add_argument("--panels", type=_count(1), default=4, help="chordwise panels M (>= 1)")
    q.add_argument("--wake-panels", type=_count(2), default=None,
                   help="wake rows (>= 2; default: a 30-chord wake)")  # fmt: skip
    _wake_end_option(q)
    q.add_argument("--dt", type=_positive, default=None,
                   help="time step (s, > 0; default c/(M V): 1/120 s at M = 4, 30 m/s)")
    q.add_argument("--eigenvalues", type=_count(4), default=50,
                   help="eigenvalues nearest z = 1 (>= 4)")  # fmt: skip
    q.add_argument("--convergence", action="store_true",
                   help="also solve at dt/2 (twice the wake rows) and print each flight mode's "
                   "change: the discretization error of the table")  # fmt: skip
    q.add_argument("--output", default="results", help="output folder")
    q = sub.add_parser("flutter", help="flutter/divergence sweep of a clamped wing")
    q.add_argument("--wing", default="patil", choices=["patil", "goland"],
                   help="the Patil 16-m wing or the Goland wing")  # fmt: skip
    q.add_argument("--speeds", type=_speed_range, default=None,
                   help="START:STOP:STEP in m/s (default 20:45:1; Goland 50:200:5)")  # fmt: skip
    q.add_argument("--sigma", type=_positive, default=1.0,
                   help="stiffness factor σ (> 0; Patil wing only)")  # fmt: skip
    q.add_argument("--elements", type=_count(1), default=16,
                   help="elements per semi-span (>= 1)")  # fmt: skip
    q.add_argument("--root", default="default", choices=["default", "symmetry", "free"],
                   help="lattice root: a symmetry plane (mirrored wing) or a free edge; default "
                   "free for Patil, symmetry for Goland")  # fmt: skip
    q.add_argument("--panels", type=_count(1), default=8, help="chordwise panels M (>= 1)")
    q.add_argument("--wake-chords", type=_positive, default=20.0, help="wake length (chords)")
    _wake_end_option(q)
    q.add_argument("--rho", type=_positive, default=None,
                   help="air density (kg/m^3, > 0; default the wing's own)")  # fmt: skip
    q.add_argument("--max-phase", type=_positive, default=0.2,
                   help="time-step cap: ω Δt of the highest followed mode (rad, > 0)")  # fmt: skip
    r = sub.add_parser("rollout", help="fly one episode of a Gymnasium task, record CSV / GIF")
    r.add_argument("env_id", help="e.g. flexgym/RollRecovery-v1")
    r.add_argument("--policy", default="zero", help="zero | random | path to a saved SB3 model")
    r.add_argument("--seed", type=_count(0), default=0, help="episode seed (>= 0)")
    r.add_argument("--structure", default="modal",
                   choices=["nonlinear", "modal", "mean-axes", "rigid"])  # fmt: skip
    r.add_argument("--aero", default=None, choices=["nonlinear", "linear", "reduced"],
                   help="aerodynamics: the nonlinear UVLM, or Eq. 14's linear / reduced lattice "
                   "(modal or mean-axes structure; about 100x faster); default: the id's "
                   "(v1: reduced, v0: nonlinear)")  # fmt: skip
    r.add_argument("--difficulty", default="medium", choices=["easy", "medium", "hard"])
    _semispan_elements(r, 3, "elements per semi-span (>= 3)")
    r.add_argument("--max-steps", type=_count(1), default=None, help="agent steps (>= 1)")
    r.add_argument("--csv", default="results/rollout.csv", help="time-history file")
    r.add_argument("--gif", default=None, help="animation file (optional)")
    return parser


def _rollout(args: argparse.Namespace) -> int:
    from flexgym.envs import ENV_IDS, ENV_KWARGS
    from flexgym.envs.base import DEFAULT_AERO
    from flexgym.envs.rollout import rollout
    from flexgym.fidelity import check_fidelity

    if args.env_id not in ENV_IDS:
        raise UsageError(f"flexgym rollout: unknown env id {args.env_id!r}; have {list(ENV_IDS)}")
    if args.aero is None:
        args.aero = ENV_KWARGS[args.env_id].get("aero", DEFAULT_AERO)
    kw = {"max_episode_steps": args.max_steps} if args.max_steps else {}
    try:
        check_fidelity(args.structure, args.aero)  # e.g. a nonlinear beam on a frozen lattice
    except ValueError as exc:
        raise UsageError(f"--aero {args.aero} with --structure {args.structure}: {exc}") from None
    res = rollout(args.env_id, args.policy, args.seed, csv_path=args.csv, gif_path=args.gif,
                  structure=args.structure, aero=args.aero, difficulty=args.difficulty,
                  n_elements_semispan=args.elements, **kw)  # fmt: skip
    info = res["info"]
    print(f"{args.env_id} ({args.structure}, aero {args.aero}, {args.difficulty}), policy "
          f"{args.policy}, "
          f"seed {args.seed}: {res['length']} steps, return {res['return']:.2f}, "
          f"end: {res['termination'] or 'time limit'}")  # fmt: skip
    for key in ("roll_deg", "is_success", "peak_root_bending_increment"):
        if key in info:
            print(f"  {key:30s} {info[key]}")
    print(f"time history: {args.csv}" + (f", animation: {args.gif}" if args.gif else ""))
    return 0


def _split_leading_options(argv: list[str]) -> list[str]:
    """Resolve where the subcommand stands: options before it are refused, none means ``wing``.

    Every option of ours takes a value, so a token after an option (``--sigma 3``) is its value
    and not the subcommand.
    """
    i = 0
    stop = ("-h", "--help", "--version")
    while i < len(argv) and argv[i].startswith("-") and argv[i] not in stop:
        i += 1 if "=" in argv[i] else 2
    if i == 0:
        return argv
    if i < len(argv) and argv[i] in SUBCOMMANDS:
        before = " ".join(argv[:i])
        raise UsageError(f"flexgym: options go after the subcommand: write 'flexgym {argv[i]} "
                         f"{before}', not 'flexgym {before} {argv[i]}'")  # fmt: skip
    return ["wing", *argv]


def _check_run(args: argparse.Namespace) -> None:
    """Checks that span several arguments or touch the file system, before any computation."""
    if args.command == "simulate":
        if args.time < args.dt:
            raise UsageError(f"flexgym simulate: --time {args.time:g} is shorter than one time "
                             f"step --dt {args.dt:g}")  # fmt: skip
        _check_writable(Path(args.output))
    elif args.command == "wing":
        _check_writable(Path(args.output).parent)
    elif args.command == "stability":
        _check_writable(Path(args.output))
    elif args.command == "rollout":
        for f in (args.csv, args.gif):
            if f:
                _check_writable(Path(f).parent)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 failed run, 2 bad arguments)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = os.environ.get("FLEXGYM_TRACEBACK", "") not in ("", "0")
    try:
        args = build_parser().parse_args(_split_leading_options(argv))
        if args.command is None:
            args = build_parser().parse_args(["wing"])
        _check_run(args)
        run = {"wing": _wing, "trim": _trim, "simulate": _simulate, "rollout": _rollout,
               "stability": _stability, "flutter": _flutter}  # fmt: skip
        run = run[args.command]
        run(args)
    except UsageError as exc:
        if debug:
            raise
        print(exc, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flexgym: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a failed computation: solver errors carry their own diagnostics
        if debug:
            raise
        print(f"flexgym: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
