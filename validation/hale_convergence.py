"""Time-step, wake-length and coupling convergence of the HALE roll response.

σ = 1.5, pdih = 1/4, 10° initial roll (as ``hale_roll.py``), nonlinear beam, 20 s. Variants:

* Δt = 0.1, 0.05, 0.025 s at a fixed wake length of 30 m (10, 20, 40 rows of V Δt);
* 10, 20, 40 wake rows at Δt = 0.05 s (15, 30, 60 m);
* 1 (staggered) vs 4 strong-coupling iterations at Δt = 0.05 s, 20 rows.

The damping of the response is measured by fitting the roll history with a sum of damped
exponentials (matrix pencil, :func:`matrix_pencil`): the modes' eigenvalues s = σ ± iω, damping
ratio ζ = −σ/|s| and amplitudes. Writes ``validation/results/hale_convergence.json`` and
``hale_convergence_<variant>.csv`` time histories, and prints the table for ``docs/hale.md``.

Usage: ``python validation/hale_convergence.py [--jobs 2] [--t-end 20]``
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from hale_common import COUPLING, RESULTS, roll_start, start_provenance

from flexgym.provenance import add_dirty_option

#: (name, Δt, wake rows, coupling iterations)
VARIANTS = [
    ("dt0.1_w10_it4", 0.1, 10, 4),
    ("dt0.05_w20_it4", 0.05, 20, 4),
    ("dt0.025_w40_it4", 0.025, 40, 4),
    ("dt0.05_w10_it4", 0.05, 10, 4),
    ("dt0.05_w40_it4", 0.05, 40, 4),
    ("dt0.05_w20_it1", 0.05, 20, 1),
]


def matrix_pencil(y: np.ndarray, dt: float, order: int) -> list[dict]:
    """Fit y_n ≈ Σ_k a_k exp(s_k n Δt) (Hua & Sarkar's matrix pencil); modes by |amplitude|."""
    n = len(y)
    lag = n // 3
    hank = np.array([y[i : i + lag + 1] for i in range(n - lag)])
    _, _, vh = np.linalg.svd(hank, full_matrices=False)
    v = vh[:order].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    basis = z[None, :] ** np.arange(n)[:, None]
    amp, *_ = np.linalg.lstsq(basis, y.astype(complex), rcond=None)
    s = np.log(z) / dt
    modes = []
    for sk, ak in zip(s, amp):
        if sk.imag < -1e-9:  # keep one of each conjugate pair
            continue
        mag = abs(sk)
        scale = 2.0 if sk.imag > 1e-9 else 1.0
        modes.append({"real": float(sk.real), "imag": float(sk.imag),
                      "damping_ratio": float(-sk.real / mag) if mag > 0 else 0.0,
                      "amplitude_deg": float(np.rad2deg(scale * abs(ak)))})  # fmt: skip
    modes.sort(key=lambda m: -m["amplitude_deg"])
    fit = (basis @ amp).real
    rms = float(np.rad2deg(np.sqrt(np.mean((fit - y) ** 2))))
    for m in modes:
        m["fit_rms_deg"] = rms
    return modes


def simulate(dt: float, wake: int, iters: int, t_end: float) -> tuple[np.ndarray, str | None]:
    """One roll run (writes nothing): output rows and the failure message (None if none)."""
    from flexgym.aeroelastic.coupled import CoupledSimulation

    start = roll_start(1.5, 0.25)
    sim = CoupledSimulation(start.aircraft, start.trim, dt=dt, wake_panels=wake,
                            max_coupling_iterations=iters, coupling=COUPLING)  # fmt: skip
    sim.reset(initial=start.initial, roll=start.roll)
    from flexgym.structure import ConvergenceError

    rows, failure = [sim.outputs().as_row()], None
    for _ in range(int(round(t_end / dt))):
        try:
            rows.append(sim.step().as_row())
        except ConvergenceError as exc:  # keep the history up to the failure
            failure = str(exc)
            break
    return np.array(rows), failure


def run_variant(name: str, dt: float, wake: int, iters: int, t_end: float) -> dict:
    """:func:`simulate`; writes its CSV and returns the scalar results."""
    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS

    t0 = time.perf_counter()
    rows, failure = simulate(dt, wake, iters, t_end)
    wall = time.perf_counter() - t0
    np.savetxt(RESULTS / f"hale_convergence_{name}.csv", rows, delimiter=",",
               header=",".join(OUTPUT_COLUMNS), comments="", fmt="%.9g")  # fmt: skip
    return {"name": name, "dt": dt, "wake_panels": wake, "max_coupling_iterations": iters,
            "wall_s": wall, "wall_per_step_s": wall / max(len(rows) - 1, 1), "failure": failure,
            **summarize(rows, dt, wake)}  # fmt: skip


def summarize(rows: np.ndarray, dt: float, wake: int) -> dict:
    """Scalar results and the fitted roll modes of one history."""
    from flexgym.aeroelastic.coupled import OUTPUT_COLUMNS

    c = {k: i for i, k in enumerate(OUTPUT_COLUMNS)}
    t, roll = rows[:, c["t"]], rows[:, c["roll"]]
    at = {f"roll_at_{s:g}s_deg": float(np.rad2deg(np.interp(s, t, roll))) for s in (2, 5, 10)}
    # fit on a common 0.1 s grid so that all variants see the same samples
    grid = np.arange(0.0, t[-1] + 1e-9, 0.1)
    modes = matrix_pencil(np.interp(grid, t, roll), 0.1, 6)
    return {
        "wake_length_m": wake * 30.0 * dt, "t_end": float(t[-1]),
        "roll_final_deg": float(np.rad2deg(roll[-1])), **at,
        "heading_final_deg": float(np.rad2deg(np.unwrap(rows[:, c["yaw"]])[-1])),
        "max_abs_roll_rate_deg_s": float(np.rad2deg(np.abs(rows[:, c["p"]]).max())),
        "tip_final_over_B": float(rows[-1, c["tip_right"]] / 16.0),
        "coupling_iterations_mean": float(rows[1:, c["coupling_iterations"]].mean()),
        "roll_modes": modes,
    }  # fmt: skip


def main() -> None:
    """Run the variants and write the JSON; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="summarize existing CSVs (no wall time) and run only the missing ones",
    )
    add_dirty_option(ap)
    args = ap.parse_args()
    prov = start_provenance(args.allow_dirty)  # refuse before any work on a dirty tree
    t0 = time.perf_counter()
    res: dict[str, dict] = {}
    todo = []
    for name, dt, wake, iters in VARIANTS:
        path = RESULTS / f"hale_convergence_{name}.csv"
        if args.reuse and path.exists():
            rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
            res[name] = {"name": name, "dt": dt, "wake_panels": wake,
                         "max_coupling_iterations": iters, "wall_s": None,
                         "wall_per_step_s": None, "failure": None,
                         **summarize(rows, dt, wake)}  # fmt: skip
        else:
            todo.append((name, dt, wake, iters))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futs = [pool.submit(run_variant, *v, args.t_end) for v in todo]
        for f in futs:
            r = f.result()
            res[r["name"]] = r
    res = [res[v[0]] for v in VARIANTS]
    out = {"case": "sigma 1.5, pdih 1/4, 10 deg roll, nonlinear",
           "total_wall_s": time.perf_counter() - t0, "variants": res}  # fmt: skip
    prov.write_json(RESULTS / "hale_convergence.json", out)
    print(f"{'variant':>17} {'roll(5)':>8} {'roll(10)':>8} {'roll(end)':>9} {'ms/step':>8}  modes")
    for r in res:
        ms = "; ".join(f"s={m['real']:+.4f}{m['imag']:+.4f}i A={m['amplitude_deg']:.2f}"
                       for m in r["roll_modes"][:3])  # fmt: skip
        if r["failure"]:
            print(f"{r['name']:>17} FAILED at t = {r['t_end']:.2f} s: {r['failure']}")
        print(f"{r['name']:>17} {r['roll_at_5s_deg']:8.4f} {r['roll_at_10s_deg']:8.4f} "
              f"{r['roll_final_deg']:9.4f} {1e3 * (r['wall_per_step_s'] or np.nan):8.1f}"
              f"  {ms}")  # fmt: skip


if __name__ == "__main__":
    main()
