"""The fidelity-gap map: where the fast models stop following the truth, on each task's metric.

For each task (roll recovery, 1-cos gust, von Kármán turbulence) this flies a sweep of the
disturbance at three stiffnesses (σ = 1.5, 5, 25) with every fast fidelity (Eq. 14 at
``modal-linear``, its balanced truncation ``modal-reduced``, the mean-axes Eq. 14
``mean-axes-linear``), with ``modal-nonlinear`` (the modal structure under the nonlinear UVLM,
which splits the error into its structural and its aerodynamic part) and with the truth
``nonlinear-nonlinear`` (geometrically-exact beam + nonlinear UVLM), open loop (surfaces at
trim) and under one fixed closed-loop law (the shipped roll LQR; the shipped root-moment
feedback for the gust tasks, both designed at ``modal-linear``, σ = 1.5). Every run starts from
the same trim as the task's own episodes, with the task's Δt, and with the envelope limits
widened so that no fidelity's flight is cut short by a limit another one does not reach.

Metrics (each from the recorded agent-step outputs, the same signals the tasks observe):

* roll: the bank trajectory (its largest difference from the truth's, relative to the initial
  bank), the time to recover (|φ| < 1 deg for the rest of the run; closed loop), and the peak
  tip-deflection and root-moment increments over the trim;
* gust and turbulence: the peak and RMS wing-root bending-moment increments (both wings) and the
  peak tip-deflection increment.

A fast fidelity's error on a metric is |fast − truth| / |truth| (recovery time: |fast − truth|
in s); it is *material* above ``MATERIAL`` (10 %, or 1 s of recovery time). The truth runs are
fanned out over Dask (``agents.scale_out``), one worker process per core.

Writes validation/results/fidelity_gap.json; ``validation/plot_fidelity_gap.py`` draws
docs/figures/fidelity_gap.png and docs/fidelity_gap.md quotes it. Run:
``python validation/fidelity_gap.py --workers 2`` (about 40 minutes on 2 cores);
``--quick`` flies one point per task at the fast fidelities only (a smoke run).
``--tasks bank`` maps the maneuver task (bank-to-bank schedules of 10, 20, 30 deg under the
shipped bank-tracking law; closed loop only; its tracking RMS is the headline metric) into
validation/results/fidelity_gap_bank.json.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flexgym import provenance  # noqa: E402

OUT = ROOT / "validation" / "results" / "fidelity_gap.json"
TRUTH = "nonlinear-nonlinear"
#: the fidelities compared with the truth: the fast ones, then the structural-only reduction
FIDELITIES = ("modal-linear", "modal-reduced", "mean-axes-linear", "modal-nonlinear")
FAST = ("modal-linear", "modal-reduced", "mean-axes-linear")
SIGMAS = (1.5, 5.0, 25.0)
LOOPS = ("open", "closed")
#: relative error above which a fast model's task metric counts as materially wrong
MATERIAL = 0.10
MATERIAL_RECOVERY_S = 1.0
#: roll starts: (initial bank deg, initial roll rate deg/s, same sign as the bank)
ROLL_STARTS = ((5.0, 0.0), (20.0, 0.0), (40.0, 0.0), (55.0, 0.0), (30.0, 10.0))
ROLL_SECONDS = 20.0
#: 1-cos gusts: (length 2H m, amplitude U_ds m/s)
GUSTS = tuple((h, u) for h in (10.0, 50.0, 200.0) for u in (0.5, 2.0, 5.0))
#: vertical von Kármán intensities σ_w (m/s), one seeded field each (10 s)
TURBULENCE = (0.5, 1.5, 3.0)
TURBULENCE_SEED = 0
#: the closed-loop laws (shipped designs of the v0 tasks: their observations are the v1 ones)
#: bank-tracking schedules: |φ_1| (deg) commanded at 1 s, reversed at 11 s, level at 21 s
BANK_COMMANDS = (10.0, 20.0, 30.0)
#: the tasks of the first map (fidelity_gap.json) and of the maneuver task's (..._bank.json)
TASKS = ("roll", "gust", "turbulence")
LAWS = {"roll": ("flexgym-RollRecovery-v0", "lqr"),
        "bank": ("flexgym-BankTracking-v1", "tuned-feedback"),
        "gust": ("flexgym-GustLoadAlleviation-v0", "root-moment"),
        "turbulence": ("flexgym-GustLoadAlleviation-v0", "root-moment")}  # fmt: skip


def loops(task: str) -> tuple[str, ...]:
    """The loops a task is flown in (the maneuver task has no open-loop meaning: closed only)."""
    return ("closed",) if task == "bank" else LOOPS


def output_file(tasks) -> Path:
    """fidelity_gap.json for the first map's tasks, fidelity_gap_<tasks>.json otherwise."""
    return OUT if tuple(tasks) == TASKS else OUT.with_name(f"fidelity_gap_{'_'.join(tasks)}.json")


def points(task: str, quick: bool = False) -> list[dict]:
    """The disturbance points of a task (reset options and run length)."""
    if task == "bank":
        banks = BANK_COMMANDS[1:2] if quick else BANK_COMMANDS
        times = (0.5, 2.0, 3.0) if quick else (1.0, 11.0, 21.0)
        return [{"options": {"commands": list(zip(times, (b, -b, 0.0)))},
                 "seconds": 4.0 if quick else 30.0} for b in banks]  # fmt: skip
    if task == "roll":
        starts = ROLL_STARTS[1:2] if quick else ROLL_STARTS
        return [{"options": {"roll_deg": b, "sideslip_deg": 0.0, "rates_deg": (p, 0.0, 0.0)},
                 "seconds": 4.0 if quick else ROLL_SECONDS} for b, p in starts]  # fmt: skip
    if task == "gust":
        gusts = GUSTS[1:2] if quick else GUSTS
        # the gust passes the tail ~ (front + 2H + 30 m) / 30 m/s after the start, then 2 s more
        return [{"options": {"gust_length": h, "gust_amplitude": u},
                 "seconds": 2.0 if quick else max(6.0, (10.0 + h + 30.0) / 30.0 + 2.0)}
                for h, u in gusts]  # fmt: skip
    levels = TURBULENCE[:1] if quick else TURBULENCE
    return [{"options": {"turbulence_intensity": s}, "seconds": 2.0 if quick else 10.0}
            for s in levels]  # fmt: skip


def _env(task: str, fidelity: str, sigma: float):
    from flexgym.envs.bank_tracking import BankTrackingEnv
    from flexgym.envs.base import FlightLimits
    from flexgym.envs.gust_load_alleviation import GustLoadAlleviationEnv
    from flexgym.envs.gust_load_alleviation_turbulence import GustLoadAlleviationTurbulenceEnv
    from flexgym.envs.roll_recovery import RollRecoveryEnv

    from agents.fidelities import fidelity_kwargs

    cls = {"roll": RollRecoveryEnv, "gust": GustLoadAlleviationEnv, "bank": BankTrackingEnv,
           "turbulence": GustLoadAlleviationTurbulenceEnv}[task]  # fmt: skip
    # wide limits: a run ends only when its solver fails
    wide = FlightLimits(bank=math.radians(89.0), pitch=math.radians(60.0), altitude_loss=1e4,
                        airspeed=(5.0, 80.0), tip_deflection=1e3)  # fmt: skip
    return cls(**fidelity_kwargs(fidelity), sigma=sigma, limits=wide)


def warm(task: str, fidelity: str, sigma: float) -> str:
    """Build (and cache) the trim, modes and linear models of one configuration."""
    _env(task, fidelity, sigma).close()
    return f"{task} {fidelity} sigma={sigma}"


def fly(task: str, fidelity: str, sigma: float, loop: str, point: dict) -> dict:
    """One run: the histories of bank (deg), tip-deflection and root-moment increments (both
    sides) at every agent step, and how it ended."""
    from agents.classical import LinearFeedback

    env = _env(task, fidelity, sigma)
    env.time_limit = point["seconds"]
    policy = None
    if loop == "closed":
        folder, name = LAWS[task]
        policy = LinearFeedback.load(ROOT / "agents" / "trained" / folder / "classical" /
                                     f"{name}.json")  # fmt: skip
    obs, info = env.reset(seed=TURBULENCE_SEED, options=point["options"])
    trim = env.trim_outputs
    rows, error = [], None

    def record(info: dict) -> None:
        rows.append([info["time"], info["roll_deg"],
                     *(info["tip_deflection"] - trim.tip_deflection),
                     *(info["root_bending"] - trim.root_bending),
                     info.get("bank_command_deg", 0.0)])  # fmt: skip

    record(info)
    steps = int(round(point["seconds"] / (env.dt * env.action_repeat)))
    zero = np.zeros(env.action_space.shape, np.float32)
    for _ in range(steps):
        action = zero if policy is None else policy(obs)
        obs, _, terminated, _, info = env.step(action)
        record(info)
        if terminated:
            error = info.get("error", info["termination"])
            break
    env.close()
    return {"history": rows, "error": error}


def metrics(task: str, run: dict) -> dict:
    """The task metrics of one run (see the module docstring)."""
    h = np.array(run["history"])
    t, phi, tip, moment = h[:, 0], h[:, 1], h[:, 2:4], h[:, 4:6]
    out = {"completed": run["error"] is None,
           "peak_tip_deflection_increment": float(np.abs(tip).max()),
           "peak_root_moment_increment": float(np.abs(moment).max()),
           "rms_root_moment_increment": float(np.sqrt(np.mean(moment**2)))}  # fmt: skip
    if task == "roll":
        above = np.flatnonzero(np.abs(phi) >= 1.0)
        recovered = above.size == 0 or above[-1] + 1 < len(t)
        out["time_to_recover"] = (
            (float(t[above[-1] + 1]) if above.size else 0.0)
            if (recovered and run["error"] is None)
            else None
        )
        out["final_bank_deg"] = float(phi[-1])
    if task == "bank":
        out["tracking_rms_deg"] = float(np.sqrt(np.mean((phi - h[:, 6]) ** 2)))
    return out


def errors(task: str, fast: dict, truth: dict) -> dict:
    """A fidelity's errors against the truth on each metric (relative, recovery time in s)."""
    out = {}
    for key in ("peak_tip_deflection_increment", "peak_root_moment_increment",
                "rms_root_moment_increment"):  # fmt: skip
        ref = truth["metrics"][key]
        out[key] = abs(fast["metrics"][key] - ref) / ref if ref > 0 else None
    if task == "roll":
        a, b = np.array(fast["history"]), np.array(truth["history"])
        n = min(len(a), len(b))
        phi0 = abs(b[0, 1])
        out["bank_trajectory"] = float(np.abs(a[:n, 1] - b[:n, 1]).max() / phi0)
        ta, tb = fast["metrics"]["time_to_recover"], truth["metrics"]["time_to_recover"]
        out["time_to_recover_s"] = (abs(ta - tb) if ta is not None and tb is not None else
                                    (0.0 if ta is None and tb is None else math.inf))  # fmt: skip
    if task == "bank":
        ref = truth["metrics"]["tracking_rms_deg"]
        out["tracking_rms_deg"] = abs(fast["metrics"]["tracking_rms_deg"] - ref) / ref
    return out


def material(task: str, err: dict) -> bool:
    """Whether any task metric's error is material (``MATERIAL``, ``MATERIAL_RECOVERY_S``)."""
    keys = {"roll": ["bank_trajectory", "time_to_recover_s"],
            "bank": ["tracking_rms_deg", "peak_root_moment_increment"]}.get(
        task, ["peak_root_moment_increment", "rms_root_moment_increment"])  # fmt: skip
    keys.append("peak_tip_deflection_increment")
    for k in keys:
        limit = MATERIAL_RECOVERY_S if k == "time_to_recover_s" else MATERIAL
        if err.get(k) is not None and err[k] > limit:
            return True
    return False


def plan(tasks, sigmas, fidelities, quick: bool) -> list[tuple]:
    """Every run: (task, fidelity, sigma, loop, point index, point)."""
    runs = []
    for task in tasks:
        for sigma in sigmas:
            for loop in loops(task):
                for i, point in enumerate(points(task, quick)):
                    for fid in fidelities:
                        runs.append((task, fid, sigma, loop, i, point))
    return runs


def assemble(tasks, sigmas, fidelities, runs, results, quick: bool) -> dict:
    """The map: per task, sigma, loop and point, each fidelity's metrics and errors."""
    flown = {(r[0], r[1], r[2], r[3], r[4]): res for r, res in zip(runs, results)}
    out = {}
    for task in tasks:
        cells = []
        for sigma in sigmas:
            for loop in loops(task):
                for i, point in enumerate(points(task, quick)):
                    cell = {"sigma": sigma, "loop": loop, **point["options"],
                            "seconds": point["seconds"], "fidelities": {}}  # fmt: skip
                    for fid in fidelities:
                        run = flown[(task, fid, sigma, loop, i)]
                        run["metrics"] = metrics(task, run)
                        cell["fidelities"][fid] = {"metrics": run["metrics"],
                                                   "error": run["error"]}  # fmt: skip
                    truth = flown.get((task, TRUTH, sigma, loop, i))
                    if truth is not None and truth["error"] is None:
                        for fid in fidelities:
                            if fid == TRUTH:
                                continue
                            run = flown[(task, fid, sigma, loop, i)]
                            err = errors(task, run, truth)
                            cell["fidelities"][fid]["errors"] = err
                            cell["fidelities"][fid]["material"] = material(task, err)
                    cells.append(cell)
        out[task] = cells
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default="local", help="'local' or a Dask scheduler address")
    ap.add_argument("--quick", action="store_true",
                    help="one point per task, fast fidelities, sigma 1.5 (prints, writes nothing"
                         " unless --out)")  # fmt: skip
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--tasks", nargs="+", default=list(TASKS),
                    choices=["roll", "gust", "turbulence", "bank"],
                    help="tasks to map (default: the first map's; 'bank' writes "
                    "fidelity_gap_bank.json)")  # fmt: skip
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    prov = provenance.start(ROOT, args.allow_dirty)
    from agents.scale_out import cluster, map_tasks

    tasks = tuple(args.tasks)
    sigmas = SIGMAS[:1] if args.quick else SIGMAS
    fidelities = (FAST if args.quick else FIDELITIES) + (() if args.quick else (TRUTH,))
    runs = plan(tasks, sigmas, fidelities, args.quick)
    with cluster(args.scheduler, args.workers) as client:
        # the roll and bank tasks share Δt (one cached model), the gust tasks another
        configs = sorted({(r[0] if r[0] in ("roll", "bank") else "gust", r[1], r[2])
                          for r in runs})  # fmt: skip
        map_tasks(client, warm, [(c, {}) for c in configs], desc="models")
        # the expensive (nonlinear UVLM) runs first, so the cheap ones fill the tail
        order = sorted(range(len(runs)), key=lambda k: runs[k][1] not in (TRUTH, "modal-nonlinear"))
        flown = map_tasks(client, fly, [(runs[k][:4] + (runs[k][5],), {}) for k in order],
                          desc="runs")  # fmt: skip
    results = [None] * len(runs)
    for k, res in zip(order, flown):
        results[k] = res
    data = {"truth": TRUTH, "fidelities": list(fidelities), "sigmas": list(sigmas),
            "material": {"relative": MATERIAL, "recovery_s": MATERIAL_RECOVERY_S},
            "laws": {k: "/".join(v) for k, v in LAWS.items()},
            "map": assemble(tasks, sigmas, fidelities, runs, results, args.quick)}  # fmt: skip
    out = args.out or (None if args.quick else output_file(tasks))
    if out is not None:
        out.parent.mkdir(exist_ok=True)
        prov.write_json(out, data)
        print(f"wrote {out}")
    else:
        import json

        print(json.dumps(data["map"], indent=1, default=float)[:4000])


if __name__ == "__main__":
    main()
