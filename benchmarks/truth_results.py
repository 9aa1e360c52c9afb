"""The truth's task metrics before and after the speed work (issue: >= 60 agent steps/s).

A speed-up of the nonlinear UVLM coupling may change the results only within the coupling
tolerance: the roll recovery time and the peak root-moment increment must stay within 1 % of the
values of the code before the optimization. This flies, with ``aero="nonlinear"`` at
``structure="nonlinear"`` and ``"modal"`` (σ = 1.5, the tasks' default Δt, the envelope limits
widened as in the fidelity-gap map), the shipped closed-loop laws of validation/fidelity_gap.py:

* roll: a 20 deg bank start under the roll LQR (12 s), a 30 deg start rolling at 10 deg/s
  (12 s); metrics: the time to recover (|φ| < 1 deg for the rest of the run) and the peak
  root-moment increment over the trim;
* gust: 1-cos gusts (2H = 50 m, U = 2 m/s; 2H = 10 m, U = 5 m/s) under the root-moment feedback
  (4 s); metric: the peak root-moment increment (both wings);

and an RL-like random-command roll episode (new uniform commands every step, seed 0, 6 s):
its peak root-moment increment and final bank, flown also from starts nudged by ±1e-9 deg,
since that episode is ill-conditioned: with the nonlinear beam a 1e-9 deg change of the start
moves its peak by 0.1-0.2 % (measured at c522d53), so it is reported beside the 1 % criterion
(``random_sensitivity``), which applies to the task episodes.

``--baseline`` stores the metrics as the reference (run once, at the code before the speed
work: commit in ``baseline_commit``); without it the metrics are stored as ``current`` with
each one's relative deviation from the baseline (recovery times: relative to the baseline's
time) and ``within_1_percent``, for the runs that ended the same way in both; a run that
failed in one and completed in the other is listed in ``ending_changed`` instead (a peak up
to a solver failure is not comparable). ``--replay`` recomputes the deviations from the
stored runs (tests/test_truth_results.py).

Run: ``python benchmarks/truth_results.py [--baseline]`` (about 6 minutes on one core).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout first

from flexgym import provenance  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "truth_results.json"
FIDELITIES = ("nonlinear-nonlinear", "modal-nonlinear")
#: (name, fidelity-gap task, point)
CASES = (
    ("roll 20 deg", "roll", {"options": {"roll_deg": 20.0, "sideslip_deg": 0.0,
                                         "rates_deg": (0.0, 0.0, 0.0)}, "seconds": 12.0}),
    ("roll 30 deg 10 deg/s", "roll", {"options": {"roll_deg": 30.0, "sideslip_deg": 0.0,
                                                  "rates_deg": (10.0, 0.0, 0.0)},
                                      "seconds": 12.0}),
    ("gust 50 m 2 m/s", "gust", {"options": {"gust_length": 50.0, "gust_amplitude": 2.0},
                                 "seconds": 4.0}),
    ("gust 10 m 5 m/s", "gust", {"options": {"gust_length": 10.0, "gust_amplitude": 5.0},
                                 "seconds": 4.0}),
)  # fmt: skip
RANDOM_SECONDS = 6.0
#: the issue's tolerance on the task metrics
TOLERANCE = 0.01


#: the random-command episode's start nudged by this (deg) to measure how much round-off-sized
#: changes move its metrics (``random_sensitivity``)
NUDGE_DEG = 1e-9


def random_roll(fidelity: str, roll_deg: float = 20.0) -> dict:
    """An RL-like episode: new uniform random commands every agent step."""
    from validation.fidelity_gap import _env

    env = _env("roll", fidelity, 1.5)
    rng = np.random.default_rng(0)
    _, info = env.reset(seed=0, options={"roll_deg": roll_deg, "sideslip_deg": 0.0,
                                         "rates_deg": (0.0, 0.0, 0.0)})  # fmt: skip
    trim = env.trim_outputs.root_bending
    peak, error = 0.0, None
    for _ in range(int(round(RANDOM_SECONDS / env.dt))):
        _, _, terminated, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape)
                                             .astype(np.float32))  # fmt: skip
        peak = max(peak, float(np.abs(info["root_bending"] - trim).max()))
        if terminated:
            error = info.get("error", info["termination"])
            break
    env.close()
    return {"peak_root_moment_increment": peak, "final_bank_deg": float(info["roll_deg"]),
            "error": error}  # fmt: skip


def fly_all() -> dict:
    from validation.fidelity_gap import fly, metrics

    out = {}
    for fidelity in FIDELITIES:
        for name, task, point in CASES:
            t = time.perf_counter()
            run = fly(task, fidelity, 1.5, "closed", point)
            m = metrics(task, run)
            keep = {"peak_root_moment_increment": m["peak_root_moment_increment"],
                    "error": run["error"]}  # fmt: skip
            if task == "roll":
                keep["time_to_recover"] = m["time_to_recover"]
            out[f"{fidelity} {name}"] = keep
            print(f"{fidelity} {name}: {keep} ({time.perf_counter() - t:.0f} s)", flush=True)
        t = time.perf_counter()
        for sign in (1.0, -1.0):  # the same episode from a start nudged by ±NUDGE_DEG
            out[f"{fidelity} random roll nudged {sign:+.0f}"] = random_roll(
                fidelity, 20.0 + sign * NUDGE_DEG)
        out[f"{fidelity} random roll"] = random_roll(fidelity)
        print(f"{fidelity} random: {out[f'{fidelity} random roll']} "
              f"({time.perf_counter() - t:.0f} s)", flush=True)  # fmt: skip
    return out


def random_sensitivity(results: dict) -> dict:
    """Per fidelity: the largest relative change of the random-command episode's metrics when
    its start is nudged by ±NUDGE_DEG (the spread that round-off-sized changes alone cause)."""
    out = {}
    for name in results:
        if not name.endswith(" random roll"):
            continue
        ref, spread = results[name], {}
        for sign in ("+1", "-1"):
            nudged = results.get(f"{name} nudged {sign}")
            if nudged is None or nudged["error"] or ref["error"]:
                continue
            for key in ("peak_root_moment_increment", "final_bank_deg"):
                d = abs(nudged[key] - ref[key]) / max(abs(ref[key]), 1e-12)
                spread[key] = max(spread.get(key, 0.0), d)
        out[name] = spread
    return out


def deviations(baseline: dict, current: dict) -> tuple[dict, dict]:
    """Relative deviation of every metric from the baseline, for the runs that ended the same
    way in both (completed, or failed with the solver); and the runs whose ending changed
    (their metrics are not comparable: a peak up to a failure is not the flight's peak)."""
    dev, changed = {}, {}
    for case, ref in baseline.items():
        if case not in current:
            continue
        new_run = current[case]
        if (ref["error"] is None) != (new_run["error"] is None):
            changed[case] = {"baseline": ref, "current": new_run}
            continue
        for key, value in ref.items():
            if key == "error":
                continue
            new = new_run[key]
            if value is None or new is None:
                dev[f"{case} {key}"] = None if value != new else 0.0
                continue
            dev[f"{case} {key}"] = abs(new - value) / max(abs(value), 1e-12)
    return dev, changed


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", action="store_true", help="store as the reference")
    ap.add_argument("--replay", action="store_true",
                    help="recompute the deviations of the stored runs (no flying)")  # fmt: skip
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    prov = provenance.start(ROOT, args.allow_dirty)
    from flexgym.envs.base import limit_compute_threads

    limit_compute_threads(1)
    old = json.loads(OUT.read_text()) if OUT.exists() else {}
    if args.replay:
        results, commit = old["current"], old["current_commit"]
    else:
        results, commit = fly_all(), provenance.git_commit(ROOT)
    if args.baseline:
        data = {"baseline": results, "baseline_commit": commit}
    else:
        if "baseline" not in old:
            raise SystemExit(f"no baseline in {OUT}: run with --baseline first")
        dev, changed = deviations(old["baseline"], results)
        sensitivity = random_sensitivity(results)
        # the 1 % criterion is the issue's: the task episodes (the random-command episode is
        # reported beside it, with how far round-off-sized changes move it)
        task = {k: d for k, d in dev.items() if " random roll" not in k}
        worst = max((d for d in task.values() if d is not None), default=0.0)
        data = {"baseline": old["baseline"], "baseline_commit": old["baseline_commit"],
                "current": results, "current_commit": commit, "deviation": dev,
                "max_deviation": worst, "tolerance": TOLERANCE,
                "within_1_percent": bool(worst <= TOLERANCE and None not in task.values()),
                "random_sensitivity": sensitivity,
                "ending_changed": changed}  # fmt: skip
        print(f"max deviation {100 * worst:.3f} %; runs that ended differently: {list(changed)}")
    prov.write_json(OUT, data)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
