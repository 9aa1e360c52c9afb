"""HALE open-loop response to a 10 deg initial roll (Hesse, Murua & Palacios, Sec. IV.B.2).

The trimmed aircraft is banked by 10 deg and its static shape re-solved for the turned gravity
(``perturbed_equilibrium``, inertia relief), then released with the trim controls and thrust and
flown open loop for 50 s with the UVLM (Δt = 0.05 s, 20 wake rows, up to 4 coupling iterations).

Cases (pdih, σ, fidelity): pdih = 1/4 with σ = 25 and 1.5 for the nonlinear beam, the modal model
(20 elastic modes, "linearized" in the paper) and mean axes, the rigid aircraft (the 6 rigid
modes about the σ = 5000 trimmed shape, i.e. σ → ∞), and pdih = 1/2, σ = 1.5 for the three
flexible fidelities. Writes

* ``validation/results/hale_roll_<case>.csv``: the time histories (``OUTPUT_COLUMNS``),
* ``validation/results/hale_roll.json``: final roll and heading, turn radius, altitude change,
  tip deflections and their transient amplitude, wall time per step, machine info, and the
  commit of every case (cases may be run separately with ``--only``; the script refuses to run
  on a tree with uncommitted source changes, see ``flexgym.provenance``),
* ``docs/figures/hale_roll_roll.png`` (Fig. 11), ``hale_roll_trajectory.png`` (Fig. 13),
  ``hale_roll_tip.png`` (Fig. 14/12b).

Usage: ``python validation/hale_roll.py [--jobs 2] [--t-end 50] [--only p0.25_s1.5_nonlinear]
[--plot-only] [--allow-dirty]``
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
from hale_common import (
    COUPLING,
    FIGURES,
    RESULTS,
    RIGID_SIGMA,
    make_integrator,
    roll_start,
    start_provenance,
    tip_over_span,
)

from flexgym import provenance

#: (pdih, σ, fidelity); σ = inf is the rigid aircraft
CASES: list[tuple[float, float, str]] = [
    (0.25, np.inf, "rigid"),
    *[(0.25, s, f) for s in (25.0, 1.5) for f in ("nonlinear", "modal", "mean-axes")],
    *[(0.5, 1.5, f) for f in ("nonlinear", "modal", "mean-axes")],
]
FIDELITY_STYLE = {"nonlinear": "-", "modal": "--", "mean-axes": ":", "rigid": "-."}


def case_name(pdih: float, sigma: float, fidelity: str) -> str:
    """File-name label of one case, e.g. ``p0.25_s1.5_modal``."""
    s = "inf" if not np.isfinite(sigma) else f"{sigma:g}"
    return f"p{pdih:g}_s{s}_{fidelity}"


def fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kåsa) circle through the points: centre (xc, yc) and radius."""
    a = np.c_[2 * x, 2 * y, np.ones_like(x)]
    sol, *_ = np.linalg.lstsq(a, x**2 + y**2, rcond=None)
    xc, yc = sol[0], sol[1]
    return float(xc), float(yc), float(np.sqrt(sol[2] + xc**2 + yc**2))


def summarize(rows: np.ndarray) -> dict:
    """Scalar results of one time history (see module docstring)."""
    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS

    c = {k: i for i, k in enumerate(OUTPUT_COLUMNS)}
    t = rows[:, c["t"]]
    roll = np.rad2deg(rows[:, c["roll"]])
    yaw = np.rad2deg(np.unwrap(rows[:, c["yaw"]]))
    tips = tip_over_span(rows[:, [c["tip_right"], c["tip_left"]]])
    dev = np.abs(tips - tips[0])
    half = t >= 0.5 * t[-1]
    xc, yc, radius = fit_circle(rows[half, c["x_g"]], rows[half, c["y_g"]])
    return {
        "t_end": float(t[-1]),
        "roll_final_deg": float(roll[-1]),
        "roll_min_deg": float(roll.min()),
        "roll_max_deg": float(roll.max()),
        "heading_final_deg": float(yaw[-1]),
        "pitch_final_deg": float(np.rad2deg(rows[-1, c["pitch"]])),
        "altitude_change_m": float(-(rows[-1, c["z_g"]] - rows[0, c["z_g"]])),
        "turn_radius_m": radius,
        "turn_centre_m": [xc, yc],
        "tip_initial_over_B": tips[0].tolist(),
        "tip_final_over_B": tips[-1].tolist(),
        "tip_max_over_B": float(tips.max()),
        "tip_transient_amplitude_over_B": float(dev.max()),
        "coupling_iterations_mean": float(rows[1:, c["coupling_iterations"]].mean()),
    }


def simulate(pdih: float, sigma: float, fidelity: str, t_end: float, dt: float = 0.05,
             progress: bool = False) -> dict:  # fmt: skip
    """Trim, bank, fly (writes nothing): output rows (``OUTPUT_COLUMNS``), failure, timings.

    The one place that defines a roll case; tests/test_replay.py replays its first second."""
    from flexgym.aeroelastic.coupled import CoupledSimulation

    sig = RIGID_SIGMA if fidelity == "rigid" else sigma
    start = roll_start(sig, pdih)
    ac, tr = start.aircraft, start.trim
    t0 = time.perf_counter()
    integ = make_integrator(ac, tr, fidelity, dt)
    build = time.perf_counter() - t0
    sim = CoupledSimulation(ac, tr, dt=dt, integrator=integ, coupling=COUPLING)
    sim.reset(initial=start.initial, roll=start.roll)
    from flexgym.structure import ConvergenceError

    t0 = time.perf_counter()
    rows, failure = [sim.outputs().as_row()], None
    n_steps = int(round(t_end / dt))
    steps = range(n_steps)
    if progress:
        from tqdm.auto import tqdm

        steps = tqdm(steps, desc=case_name(pdih, sigma, fidelity), unit="step")
    for _ in steps:
        try:
            rows.append(sim.step().as_row())
        except ConvergenceError as exc:  # keep the history up to the failure
            failure = str(exc)
            break
    rows = np.array(rows)
    wall = time.perf_counter() - t0
    return {"rows": rows, "failure": failure, "wall": wall, "build": build, "sim": sim,
            "start": start, "sigma_of_shape": sig}  # fmt: skip


def run_case(pdih: float, sigma: float, fidelity: str, t_end: float, dt: float,
             progress: bool, allow_dirty: bool = False) -> dict:  # fmt: skip
    """:func:`simulate`, then write the CSV and return the summary."""
    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS

    prov = start_provenance(allow_dirty)
    run = simulate(pdih, sigma, fidelity, t_end, dt, progress)
    rows, failure, wall, build, sim = (run[k] for k in ("rows", "failure", "wall", "build", "sim"))
    ac, tr, sig = run["start"].aircraft, run["start"].trim, run["sigma_of_shape"]
    name = case_name(pdih, sigma, fidelity)
    stamp = prov.stamp()  # raises if the source changed during the run
    np.savetxt(RESULTS / f"hale_roll_{name}.csv", rows, delimiter=",",
               header=",".join(OUTPUT_COLUMNS), comments="", fmt="%.9g")  # fmt: skip
    out = {
        "pdih": pdih,
        "sigma": None if not np.isfinite(sigma) else sigma,
        "sigma_of_shape": sig,
        "fidelity": fidelity,
        "dt": dt,
        "wake_panels": sim.wake_panels,
        "trim": {
            "alpha_deg": float(np.rad2deg(tr.alpha)),
            "elevator_deg": float(np.rad2deg(tr.elevator)),
            "thrust_N": float(tr.thrust),
            "tip_over_B": float(tip_over_span(tr.tip_deflection(ac))),
        },  # fmt: skip
        "wall_time_s": wall,
        "wall_time_per_step_s": wall / (len(rows) - 1),
        "modal_build_s": build,
        "failure": failure,
        "git_commit": stamp["git_commit"],
        "git_dirty": stamp["git_dirty"],
        **summarize(rows),
    }
    return out


def load_rows(pdih: float, sigma: float, fidelity: str) -> np.ndarray | None:
    """Time history of one case from its CSV (None if not run)."""
    path = RESULTS / f"hale_roll_{case_name(pdih, sigma, fidelity)}.csv"
    if not path.exists():
        return None
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def plot_all() -> list[str]:
    """Figs. 11, 13 and 14 from the CSVs that exist."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS

    c = {k: i for i, k in enumerate(OUTPUT_COLUMNS)}
    data = {(p, s, f): load_rows(p, s, f) for p, s, f in CASES}
    data = {k: v for k, v in data.items() if v is not None}
    rigid = data.get((0.25, np.inf, "rigid"))
    groups = [(0.25, 25.0), (0.25, 1.5), (0.5, 1.5)]
    colours = {25.0: "C0", 1.5: "C3"}

    def label(p: float, s: float, f: str) -> str:
        return f"σ = {s:g}, {f}" if np.isfinite(s) else "rigid"

    files = []
    # Fig. 11: roll angle
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for ax, (p, s) in zip(axes, groups):
        for f in ("nonlinear", "modal", "mean-axes"):
            r = data.get((p, s, f))
            if r is not None:
                ax.plot(r[:, 0], np.rad2deg(r[:, c["roll"]]), FIDELITY_STYLE[f],
                        label=label(p, s, f))  # fmt: skip
        if rigid is not None and p == 0.25:
            ax.plot(rigid[:, 0], np.rad2deg(rigid[:, c["roll"]]), "k-.", label="rigid")
        ax.axhline(0.0, color="0.7", lw=0.5)
        ax.set(xlabel="t (s)", title=f"pdih = {p:g}, σ = {s:g}")
        if ax.lines:
            ax.legend(fontsize=8)
    axes[0].set_ylabel("roll angle φ (deg)")
    fig.suptitle("HALE, 10° initial roll, open loop (cf. paper Fig. 11)")
    fig.tight_layout()
    files.append(str(FIGURES / "hale_roll_roll.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    # Fig. 13: trajectories
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for (p, s, f), r in data.items():
        ax = axes[0] if p == 0.25 else axes[1]
        col = "k" if f == "rigid" else colours[s]
        ax.plot(r[:, c["y_g"]], r[:, c["x_g"]], FIDELITY_STYLE[f], color=col, label=label(p, s, f))
    for ax, p in zip(axes, (0.25, 0.5)):
        ax.set(xlabel="y_G (m)", ylabel="x_G (m)", title=f"trajectory, pdih = {p:g}")
        ax.axis("equal")
        ax.legend(fontsize=8)
    fig.suptitle("HALE, 10° initial roll, 50 s (cf. paper Fig. 13)")
    fig.tight_layout()
    files.append(str(FIGURES / "hale_roll_trajectory.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    # Fig. 14: right-wing tip deflection / B
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, (p, s) in zip(axes, groups):
        for f in ("nonlinear", "modal", "mean-axes"):
            r = data.get((p, s, f))
            if r is not None:
                ax.plot(r[:, 0], tip_over_span(r[:, c["tip_right"]]), FIDELITY_STYLE[f],
                        label=f"{f}, right")  # fmt: skip
                ax.plot(r[:, 0], tip_over_span(r[:, c["tip_left"]]), FIDELITY_STYLE[f],
                        lw=0.8, alpha=0.6, label=f"{f}, left")  # fmt: skip
        ax.set(xlabel="t (s)", ylabel="tip deflection / B", title=f"pdih = {p:g}, σ = {s:g}")
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle("HALE wing-tip vertical deflection (cf. paper Fig. 14 and 12b)")
    fig.tight_layout()
    files.append(str(FIGURES / "hale_roll_tip.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return files


def main() -> None:
    """Run the cases (optionally in parallel), write the JSON summary, draw the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=50.0)
    ap.add_argument("--dt", type=float, default=0.05)
    ap.add_argument("--jobs", type=int, default=1, help="cases run in parallel processes")
    ap.add_argument("--only", nargs="*", help="case names to (re)run, e.g. p0.25_s1.5_modal")
    ap.add_argument("--plot-only", action="store_true")
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = start_provenance(args.allow_dirty)  # refuse before any work on a dirty tree
    RESULTS.mkdir(parents=True, exist_ok=True)
    FIGURES.mkdir(parents=True, exist_ok=True)
    path = RESULTS / "hale_roll.json"
    summary = json.loads(path.read_text()) if path.exists() else {"cases": {}}
    if not args.plot_only:
        todo = [k for k in CASES if not args.only or case_name(*k) in args.only]
        t0 = time.perf_counter()
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futs = {pool.submit(run_case, *k, args.t_end, args.dt, args.jobs == 1,
                                args.allow_dirty): k
                    for k in todo}  # fmt: skip
            for fut in as_completed(futs):
                name = case_name(*futs[fut])
                res = fut.result()
                summary["cases"][name] = res
                if res["failure"]:
                    print(f"{name}: FAILED at t = {res['t_end']:.2f} s: {res['failure']}")
                print(f"{name}: roll(t_end) {res['roll_final_deg']:+.3f} deg, heading "
                      f"{res['heading_final_deg']:+.1f} deg, radius {res['turn_radius_m']:.0f} m,"
                      f" tip transient {res['tip_transient_amplitude_over_B']:.4f} B, "
                      f"{1e3 * res['wall_time_per_step_s']:.1f} ms/step", flush=True)  # fmt: skip
                summary["settings"] = {"dt": args.dt, "t_end": args.t_end, "roll0_deg": 10.0,
                                       "wake_panels": 20, "max_coupling_iterations": 4,
                                       "elements_per_semispan": 16, "chordwise_panels": 4,
                                       "jobs": args.jobs}  # fmt: skip
                prov.write_json(path, summary)
        summary["total_wall_s"] = time.perf_counter() - t0
    for k in CASES:  # histories written by a run whose summary was lost (e.g. an interrupted pool)
        name = case_name(*k)
        rows = load_rows(*k)
        if name not in summary["cases"] and rows is not None:
            summary["cases"][name] = {"pdih": k[0], "sigma": k[1] if np.isfinite(k[1]) else None,
                                      "fidelity": k[2], "wall_time_per_step_s": None,
                                      "failure": None, "git_commit": "unknown",
                                      "git_dirty": True, **summarize(rows)}  # fmt: skip
    commits = {c.get("git_commit", "unknown") for c in summary["cases"].values()}
    if len(commits) > 1:  # e.g. cases re-run with --only after a code change
        print(f"WARNING: hale_roll.json mixes cases from commits {sorted(commits)}")
    prov.write_json(path, summary)
    for f in plot_all():
        print("figure:", f)


if __name__ == "__main__":
    main()
