"""The gust references of issue 20 on GustLoadAlleviation-v1 (medium): designs, evaluation, bound.

Every controller flies the same episodes of ``flexgym/GustLoadAlleviation-v1`` at the medium
level (1-cos gusts of 10-120 m, 1-3 m/s, up and down) at the study's settings (Δt = 0.05 s, one
simulation step per action: agents.lqg.STUDY), with the open-loop reference on, so each episode
gives its peak root-moment reduction. The protocol (agents/study.py, the RL issue): designs are
tuned on the training seeds 0-35 only; the evaluation flies seeds 1000-1029.

Parts (``--part``, each reads what the earlier ones wrote to agents/results/gust_study.json):

* ``design``: on the training seeds at modal-reduced, (1) the three-gain static law
  (root moment, α vane and load factor to both flaps: :func:`three_gain_law`) by Nelder-Mead
  from the one-gain root-moment law; (2) the LQG of agents.lqg without and with preview: a grid
  over the root-moment weight and the gust filter's correlation length at r = 1, then a sweep
  of the control weight r at the grid's best (the effort-performance front); (3) the MPC of
  agents.mpc without and with preview at the chosen LQG's weights (no search of their own).
* ``mpc``: the MPC's own search on the training seeds (its control weight and root-moment
  weight: MPC_R, MPC_MOMENT_WEIGHTS), ``mpc-tuned-*``.
* ``robust``: the no-preview LQG with the Kalman filter's sensor noise (SENSOR_NOISES) chosen
  at the truth on three training gusts, ``lqg-robust-no_preview``.
* ``evaluate``: every design not yet evaluated, the open loop, the shipped v0 gust laws
  (root-moment, tuned-feedback) and the shipped PPO seeds trained at modal-reduced (v0
  medium) on the evaluation seeds at modal-reduced and modal-linear, with the LP bound of
  agents.gust_bound (with preview, from the gust's arrival) on the same 30 gusts.
* ``turbulence``: the best designs, unchanged, in the medium turbulence of
  GustLoadAlleviation-Turbulence-v1 (10 fields, modal-reduced): RMS and peak reductions.
* ``truth``: the best designs on the first ``--truth-episodes`` evaluation gusts at the truth
  (structure and aerodynamics nonlinear) and at modal-reduced on the same gusts (written to
  agents/results/gust_study_truth.json, so that it can run beside ``evaluate``).
* ``plot``: docs/figures/pareto_gust.png from the results, and the docs' tables (printed).

Run ``python -m agents.gust_study`` (all parts; about 50 minutes on the shared 2 cores, 21 of them
the design part and 15 the truth part) or one ``--part``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from agents import lqg
from agents.classical import LinearFeedback, output_feedback
from agents.study import EVAL_SEED, ROOT

RESULTS = ROOT / "agents" / "results" / "gust_study.json"
#: the truth part's results (its own file: it may run beside the evaluation)
TRUTH_RESULTS = ROOT / "agents" / "results" / "gust_study_truth.json"
FIGURE = ROOT / "docs" / "figures" / "pareto_gust.png"
TRAINING_SEEDS = tuple(range(36))
EVAL_SEEDS = tuple(range(EVAL_SEED, EVAL_SEED + 30))
LEVEL = "medium"
#: the LQG grid (root-moment weight, gust correlation length m) and the control-weight sweep
MOMENT_WEIGHTS = (10.0, 30.0, 100.0)
GUST_SCALES = (5.0, 10.0, 20.0)
R_SWEEP = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
#: the three-gain law's gains: (k_M on mean ΔM, k_α, k_n) to both flaps, observation units
THREE_GAINS = ("k_M", "k_alpha", "k_n")
V0_LAWS = ("root-moment", "tuned-feedback")
#: the MPC's horizon (steps of 0.05 s: 1 s, twice the preview's 20 m)
MPC_HORIZON = 20
V0_TRAINED = ROOT / "agents" / "trained" / "flexgym-GustLoadAlleviation-v0"


def three_gain_law(gains, info: dict | None = None) -> LinearFeedback:
    """Both flaps a_f = −(k_M mean ΔM_root + k_α α + k_n Δn_z), elevator at trim: the
    simplest gust law of issue 20 (agents.classical.output_feedback with the other gains 0)."""
    k_m, k_a, k_n = (float(g) for g in gains)
    law = output_feedback((k_m, k_a, k_n, 0.0, 0.0, 0.0))
    law.info = info or dict(zip(THREE_GAINS, (k_m, k_a, k_n)))
    return law


def fly(env, controller, seed: int) -> dict:
    """One episode of seed ``seed``: reduction, peak, effort (mean |a|²/3 over the steps),
    return, termination, the disturbance (the 1-cos gust or the turbulence intensity) and the
    controller's mean compute time per step (ms)."""
    obs, _ = env.reset(seed=seed)
    if hasattr(controller, "reset"):
        controller.reset()
    total, effort, steps, clock, done = 0.0, 0.0, 0, 0.0, False
    while not done:
        t0 = time.perf_counter()
        a = np.asarray(controller(obs), dtype=float)
        clock += time.perf_counter() - t0
        a = np.clip(a, -1.0, 1.0)
        obs, r, term, trunc, info = env.step(a)
        total += r
        effort += float(a @ a) / a.size
        steps += 1
        done = term or trunc
    disturbance = {k: info[k] for k in env.unwrapped.reset_options if k in info}
    return {"seed": seed, **disturbance, "reduction": info["root_bending_reduction"],
            "peak": info["peak_root_bending_increment"],
            "open_loop_peak": info["open_loop_peak_root_bending_increment"], "return": total,
            "effort": effort / steps, "termination": info["termination"],
            "ms_per_step": 1e3 * clock / steps}  # fmt: skip


class WithoutPreview:
    """A controller of the 13 observations flown in the preview env (16: the gust ahead last),
    so that every controller shares one env and its open-loop references."""

    def __init__(self, controller) -> None:
        self.controller = controller

    def reset(self) -> None:
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.controller(np.asarray(obs)[:13])


def summarize(rows: list[dict]) -> dict:
    red = np.array([r["reduction"] for r in rows])
    return {"mean_reduction": float(red.mean()), "min_reduction": float(red.min()),
            "success_rate": float(np.mean([r["reduction"] >= 0.5 and r["termination"] is None
                                           for r in rows])),
            "mean_effort": float(np.mean([r["effort"] for r in rows])),
            "mean_return": float(np.mean([r["return"] for r in rows])),
            "departures": int(sum(r["termination"] is not None for r in rows)),
            "ms_per_step": float(np.mean([r["ms_per_step"] for r in rows])),
            "episodes": len(rows)}  # fmt: skip


def evaluate(env, controller, seeds) -> dict:
    rows = [fly(env, controller, s) for s in seeds]
    return {**summarize(rows), "episodes_detail": rows}


# ---- designs -----------------------------------------------------------------------------------
def tune_three_gain(env, seeds=TRAINING_SEEDS, max_evaluations: int = 60) -> tuple[list, dict]:
    """Nelder-Mead (scipy) on the mean reduction over ``seeds``, from the one-gain law
    (k_M = 0.5, the shipped v0 design) with first steps of 0.25; a departure costs 10."""
    from scipy.optimize import minimize

    history = []

    def score(gains) -> float:
        s = summarize([fly(env, three_gain_law(gains), seed) for seed in seeds])
        history.append({"gains": [float(g) for g in gains], **s})
        print(f"  three-gain {np.round(gains, 3)}: {100 * s['mean_reduction']:.1f} %", flush=True)
        return -s["mean_reduction"] + 10.0 * s["departures"]

    x0 = np.array([0.5, 0.0, 0.0])
    simplex = np.vstack([x0, x0 + 0.25 * np.eye(3)])
    res = minimize(score, x0, method="Nelder-Mead",
                   options={"maxfev": max_evaluations, "initial_simplex": simplex})  # fmt: skip
    best = max((h for h in history if h["departures"] == 0), key=lambda h: h["mean_reduction"])
    return best["gains"], {"history": history, "message": str(res.message),
                           "evaluations": len(history), "training": best}  # fmt: skip


def lqg_kwargs(design: dict) -> dict:
    return {k: design[k] for k in ("r", "gust_scale", "moment_weight", "preview")}


def design_lqg_family(model: dict, envs: dict, seeds=TRAINING_SEEDS) -> dict:
    """Per preview option: the grid at r = 1, its best, the r sweep there (all on ``seeds``)."""
    out = {}
    for preview in (False, True):
        env = envs[preview]
        grid = []
        for mw in MOMENT_WEIGHTS:
            for gs in GUST_SCALES:
                kw = {"r": 1.0, "gust_scale": gs, "moment_weight": mw, "preview": preview}
                s = summarize([fly(env, lqg.design_lqg(model, **kw), seed) for seed in seeds])
                grid.append({**kw, **s})
                print(f"  LQG preview={preview} w_M={mw:g} ℓ={gs:g}: "
                      f"{100 * s['mean_reduction']:.1f} %", flush=True)  # fmt: skip
        best = max((g for g in grid if g["departures"] == 0), key=lambda g: g["mean_reduction"])
        sweep = []
        for r in R_SWEEP:
            kw = {**lqg_kwargs(best), "r": r}
            s = summarize([fly(env, lqg.design_lqg(model, **kw), seed) for seed in seeds])
            sweep.append({**kw, **s})
            print(f"  LQG preview={preview} r={r:g}: {100 * s['mean_reduction']:.1f} %, "
                  f"effort {s['mean_effort']:.4f}", flush=True)  # fmt: skip
        chosen = max((g for g in sweep if g["departures"] == 0), key=lambda g: g["mean_reduction"])
        out["preview" if preview else "no_preview"] = {"grid": grid, "sweep": sweep,
                                                       "chosen": lqg_kwargs(chosen)}  # fmt: skip
    return out


#: the MPC's own search (training seeds): control weight and root-moment weight at the LQG's
#: gust correlation length (a first search, r 0.3-3 and w_M 100-1000, also tried half the
#: preview design's length: no gain, 96.3 % either way; its best lay on both weights' edges)
MPC_R = (0.03, 0.1, 0.3, 1.0, 3.0)
MPC_MOMENT_WEIGHTS = (100.0, 1000.0, 10000.0)


def design_mpc_family(model: dict, env, seeds=TRAINING_SEEDS, lqg_family: dict | None = None):
    """Per preview option: the MPC grid (MPC_R x MPC_MOMENT_WEIGHTS, gust scales as above) on
    ``seeds``; the chosen: the largest mean reduction without departure."""
    from agents.mpc import GustMPC

    out = {}
    for key, fam in lqg_family.items():
        base = fam["chosen"]
        grid = []
        for gs_ in (base["gust_scale"],):
            for mw in MPC_MOMENT_WEIGHTS:
                for r in MPC_R:
                    kw = {"r": r, "gust_scale": gs_, "moment_weight": mw,
                          "preview": base["preview"]}  # fmt: skip
                    c = GustMPC(model, horizon=MPC_HORIZON, **kw)
                    ctl = c if base["preview"] else WithoutPreview(c)
                    s = summarize([fly(env, ctl, seed) for seed in seeds])
                    grid.append({**kw, **s})
                    print(f"  MPC {key} r={r:g} w_M={mw:g} ℓ={gs_:g}: "
                          f"{100 * s['mean_reduction']:.1f} %", flush=True)  # fmt: skip
        chosen = max((g for g in grid if g["departures"] == 0), key=lambda g: g["mean_reduction"])
        out[key] = {"grid": grid, "chosen": lqg_kwargs(chosen), "horizon": MPC_HORIZON}
    return out


def part_mpc(data: dict) -> dict:
    """The MPC search; the evaluation and truth cells of an earlier search are dropped (the
    next ``evaluate`` and ``truth`` fly the new designs)."""
    data["mpc"] = design_mpc_family(lqg.load_model(), preview_env("modal-reduced"),
                                    lqg_family=data["lqg"])  # fmt: skip
    stale = [f"mpc-tuned-{key}" for key in data["mpc"]]
    for fid in data.get("evaluation", {}).values():
        for name in stale:
            fid["controllers"].pop(name, None)
    if TRUTH_RESULTS.exists():
        truth = json.loads(TRUTH_RESULTS.read_text())
        for cells in truth["fidelities"].values():
            for name in stale:
                cells.pop(name, None)
        TRUTH_RESULTS.write_text(json.dumps(truth, indent=1))
    return data


def part_design(data: dict) -> dict:
    model = lqg.load_model()
    envs = {p: lqg.make_env("modal-reduced", open_loop_reference=True, gust_preview=p,
                            difficulty=LEVEL) for p in (False, True)}  # fmt: skip
    gains, tuning = tune_three_gain(envs[False])
    data["three_gain"] = {"gains": dict(zip(THREE_GAINS, gains)), **tuning}
    data["lqg"] = design_lqg_family(model, envs)
    return data


# ---- evaluation ---------------------------------------------------------------------------------
def controllers(data: dict, model: dict) -> dict[str, tuple[object, bool]]:
    """name -> (controller, needs the preview observation)."""
    from agents.policies import RLPolicy

    out: dict[str, tuple[object, bool]] = {
        "open-loop": (output_feedback(np.zeros(6)), False)}  # fmt: skip
    for name in V0_LAWS:
        out[name] = (LinearFeedback.load(V0_TRAINED / "classical" / f"{name}.json"), False)
    out["three-gain"] = (three_gain_law(list(data["three_gain"]["gains"].values())), False)
    for key, fam in data["lqg"].items():
        for row in fam["sweep"]:
            name = f"lqg-{key}-r{row['r']:g}"
            out[name] = (lqg.design_lqg(model, **lqg_kwargs(row)), row["preview"])
    from agents.mpc import GustMPC

    for key, fam in data["lqg"].items():  # the MPC at the chosen LQG's weights
        out[f"mpc-{key}"] = (GustMPC(model, horizon=MPC_HORIZON, **fam["chosen"]),
                             fam["chosen"]["preview"])  # fmt: skip
    if "robust" in data:
        out["lqg-robust-no_preview"] = (lqg.design_lqg(model, **data["robust"]["chosen"]), False)
    for key, fam in data.get("mpc", {}).items():  # and at its own search's
        out[f"mpc-tuned-{key}"] = (GustMPC(model, horizon=fam["horizon"], **fam["chosen"]),
                                   fam["chosen"]["preview"])  # fmt: skip
    for seed in range(3):
        run = V0_TRAINED / f"ppo-modal-reduced-seed{seed}"
        out[f"ppo-v0-modal-reduced-seed{seed}"] = (RLPolicy(run), False)
    return out


def lp_bound(fidelity: str, seeds) -> dict:
    """agents.gust_bound's two bounds on the gusts of ``seeds`` (v1 medium, study settings)."""
    from agents import gust_bound

    env = lqg.make_env(fidelity, difficulty=LEVEL)
    steps = int(round(env.unwrapped.time_limit / env.unwrapped.dt))
    pulses = gust_bound.pulse_responses(env, steps)
    calm = gust_bound.fly(env, np.zeros((steps, 2)), gust_bound.CALM)
    rows = []
    for seed in seeds:
        env.reset(seed=seed)
        g = env.unwrapped.gust_parameters
        rows.append(gust_bound.gust_bound(env, pulses, calm,
                                          (g["gust_length"], g["gust_amplitude"])))  # fmt: skip
    return {"gusts": rows,
            **{f"mean_{k}": float(np.mean([r[k]["reduction"] for r in rows]))
               for k in ("preview", "from_arrival")},
            **{f"mean_{k}_flown": float(np.mean([r[k]["flown_reduction"] for r in rows]))
               for k in ("preview", "from_arrival")}}  # fmt: skip


def preview_env(fidelity: str):
    """The study's env with the preview observation (every controller flies it)."""
    return lqg.make_env(fidelity, open_loop_reference=True, gust_preview=True, difficulty=LEVEL)


def part_evaluate(data: dict, fidelities=("modal-reduced", "modal-linear")) -> dict:
    """Every controller not yet in the results, and the LP bound, at both fidelities."""
    model = lqg.load_model()
    ctl = controllers(data, model)
    data.setdefault("evaluation", {})
    for fid in fidelities:
        env = preview_env(fid)
        cells = data["evaluation"].get(fid, {}).get("controllers", {})
        for name, (c, preview) in ctl.items():
            if name in cells:
                continue
            cells[name] = evaluate(env, c if preview else WithoutPreview(c), EVAL_SEEDS)
            print(f"{fid} {name}: {100 * cells[name]['mean_reduction']:.1f} % (min "
                  f"{100 * cells[name]['min_reduction']:.1f}), effort "
                  f"{cells[name]['mean_effort']:.4f}, {cells[name]['ms_per_step']:.2f} ms/step",
                  flush=True)  # fmt: skip
        bound = data["evaluation"].get(fid, {}).get("lp_bound") or lp_bound(fid, EVAL_SEEDS)
        data["evaluation"][fid] = {"controllers": cells, "lp_bound": bound}
        b = data["evaluation"][fid]["lp_bound"]
        print(f"{fid} LP bound: preview {100 * b['mean_preview']:.1f} %, from arrival "
              f"{100 * b['mean_from_arrival']:.1f} %", flush=True)  # fmt: skip
    return data


def best_names(data: dict) -> list[str]:
    """The controllers flown at the truth: the shipped tuned law, the three-gain law, the
    chosen LQG (without, with preview) and the MPCs if designed."""
    names = ["tuned-feedback", "three-gain"]
    for key, fam in data["lqg"].items():
        names += [f"lqg-{key}-r{fam['chosen']['r']:g}", f"mpc-{key}"]
    names += [f"mpc-tuned-{key}" for key in data.get("mpc", {})]
    names += ["lqg-robust-no_preview"] if "robust" in data else []
    return names


def part_truth(data: dict, episodes: int) -> dict:
    """The truth part's results (written to TRUTH_RESULTS) from the designs in ``data``: the
    controllers of :func:`best_names` not yet flown on these gusts."""
    model = lqg.load_model()
    ctl = controllers(data, model)
    seeds = EVAL_SEEDS[:episodes]
    truth = json.loads(TRUTH_RESULTS.read_text()) if TRUTH_RESULTS.exists() else {}
    if truth.get("seeds") != list(seeds):
        truth = {"seeds": list(seeds), "fidelities": {}}
    for fid in ("modal-reduced", "nonlinear-nonlinear"):
        env = preview_env(fid)
        cells = truth["fidelities"].get(fid, {})
        for name in best_names(data):
            if name in cells:
                continue
            c, preview = ctl[name]
            cells[name] = evaluate(env, c if preview else WithoutPreview(c), seeds)
            print(f"{fid} {name}: {100 * cells[name]['mean_reduction']:.1f} %", flush=True)
        truth["fidelities"][fid] = cells
    return truth


#: the robust no-preview LQG's search: the Kalman filter's assumed sensor noise (observation
#: units), flown at the truth on the first ROBUST_SEEDS training gusts
SENSOR_NOISES = (0.01, 0.1, 0.3)
ROBUST_SEEDS = TRAINING_SEEDS[:3]


def part_robust(data: dict) -> dict:
    """A no-preview LQG that trusts its model less: the chosen no-preview LQG with the filter's
    sensor noise from SENSOR_NOISES, the one with the largest mean reduction at the truth on
    ROBUST_SEEDS (training gusts; the truth is what the no-preview designs lose, docs)."""
    model = lqg.load_model()
    base = data["lqg"]["no_preview"]["chosen"]
    env = preview_env("nonlinear-nonlinear")
    grid = []
    for noise in SENSOR_NOISES:
        c = WithoutPreview(lqg.design_lqg(model, **base, sensor_noise=noise))
        s = summarize([fly(env, c, seed) for seed in ROBUST_SEEDS])
        grid.append({**base, "sensor_noise": noise, **s})
        print(f"  robust LQG sensor noise {noise:g} at the truth: "
              f"{100 * s['mean_reduction']:.1f} %", flush=True)  # fmt: skip
    best = max((g for g in grid if g["departures"] == 0), key=lambda g: g["mean_reduction"])
    data["robust"] = {"grid": grid, "chosen": {**base, "sensor_noise": best["sensor_noise"]},
                      "fidelity": "nonlinear-nonlinear", "seeds": list(ROBUST_SEEDS)}  # fmt: skip
    return data


TURBULENCE_V1 = "flexgym/GustLoadAlleviation-Turbulence-v1"
TURBULENCE_EPISODES = 10


def part_turbulence(data: dict, episodes: int = TURBULENCE_EPISODES) -> dict:
    """The gust designs, unchanged, in the medium von Kármán turbulence (σ_w = 1 m/s, 10 s) at
    modal-reduced on the first ``episodes`` evaluation seeds, and the chosen LQGs with the
    shaping filter's length set to the turbulence's (762 m; no search): RMS and peak
    root-moment reduction against the open loop in the same field (a seed fixes the field)."""
    model = lqg.load_model()
    ctl = controllers(data, model)
    names = ["open-loop", "tuned-feedback", "three-gain", *best_names(data)[2:]]
    from flexgym.envs.base import TURBULENCE_LENGTH_SCALE

    for key, fam in data["lqg"].items():  # the chosen LQG with the turbulence's length scale
        name = f"lqg-{key}-turbulence-scale"
        kw_t = {**fam["chosen"], "gust_scale": TURBULENCE_LENGTH_SCALE}
        ctl[name] = (lqg.design_lqg(model, **kw_t), fam["chosen"]["preview"])
        names.append(name)
    kw = {**lqg.STUDY, **lqg.fidelity_kwargs("modal-reduced")}
    import gymnasium as gym

    env = gym.make(TURBULENCE_V1, max_episode_steps=200, gust_preview=True,
                   open_loop_reference=True, difficulty=LEVEL, **kw)  # fmt: skip
    seeds = EVAL_SEEDS[:episodes]
    rms: dict[str, list[float]] = {}
    cells = {}
    for name in names:
        c, preview = ctl[name]
        rows = []
        for seed in seeds:
            row = fly(env, c if preview else WithoutPreview(c), seed)
            row["rms"] = env.unwrapped._info(env.unwrapped.out, None)["rms_root_bending_increment"]
            rows.append(row)
        rms[name] = [r["rms"] for r in rows]
        cells[name] = {**summarize(rows), "episodes_detail": rows}
    for name, cell in cells.items():
        ratio = np.array(rms[name]) / np.array(rms["open-loop"])
        cell["mean_rms_reduction"] = float(1.0 - ratio.mean())
        print(f"turbulence {name}: RMS {100 * cell['mean_rms_reduction']:.1f} %, peak "
              f"{100 * cell['mean_reduction']:.1f} %", flush=True)  # fmt: skip
    data["turbulence"] = {"env": TURBULENCE_V1, "fidelity": "modal-reduced",
                          "seeds": list(seeds), "controllers": cells}  # fmt: skip
    return data


# ---- the figure and the tables -----------------------------------------------------------------
def gap_by_length(evaluation: dict, split: float = 30.0) -> str:
    """Mean reductions of the best preview and no-preview references and of the LP bound on
    the evaluation gusts up to ``split`` m long and on the longer ones (one line each)."""
    cells, bound = evaluation["controllers"], evaluation["lp_bound"]["gusts"]
    short = np.array([g["gust_length"] <= split for g in bound])
    rows = {
        "LP bound, preview": [g["preview"]["reduction"] for g in bound],
        "LP bound, from arrival": [g["from_arrival"]["reduction"] for g in bound],
        "LP bound, preview, flown": [g["preview"]["flown_reduction"] for g in bound],
    }
    for key in ("preview", "no_preview"):
        names = [n for n in cells if (n.endswith(f"-{key}") or f"-{key}-" in n)
                 and n.startswith(("lqg", "mpc"))]  # fmt: skip
        best = max(names, key=lambda n: cells[n]["mean_reduction"])
        rows[best] = [e["reduction"] for e in cells[best]["episodes_detail"]]
    lines = [
        f"| reduction on | {short.sum()} gusts ≤ {split:g} m | {(~short).sum()} longer |",
        "|---|---|---|",
    ]
    for name, red in rows.items():
        red = np.asarray(red)
        lines.append(f"| {name} | {100 * red[short].mean():.1f} % | "
                     f"{100 * red[~short].mean():.1f} % |")  # fmt: skip
    return "\n".join(lines)


def table(data: dict, truth: dict | None = None) -> str:
    """The docs' tables (markdown) from the results: every controller at both fidelities with
    the LP bound on the same gusts, and the truth part."""
    ev = data["evaluation"]
    fids = list(ev)
    head = (
        ["controller"]
        + [f"{f}: mean / min reduction" for f in fids]
        + ["success (≥ 50 %)", "effort", "ms per step"]
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in ev[fids[0]]["controllers"]:
        cells = [ev[f]["controllers"][name] for f in fids]
        row = [name] + [
            f"{100 * c['mean_reduction']:.1f} / {100 * c['min_reduction']:.1f} %" for c in cells
        ]
        c0 = cells[0]
        row += [
            f"{100 * c0['success_rate']:.0f} %",
            f"{c0['mean_effort']:.4f}",
            f"{c0['ms_per_step']:.2f}",
        ]
        lines.append("| " + " | ".join(row) + " |")
    for key in ("preview", "from_arrival"):
        row = (
            [f"LP bound, {key.replace('_', ' ')}"]
            + [
                f"{100 * ev[f]['lp_bound'][f'mean_{key}']:.1f} % (flown "
                f"{100 * ev[f]['lp_bound'][f'mean_{key}_flown']:.1f} %)"
                for f in fids
            ]
            + ["", "", ""]
        )
        lines.append("| " + " | ".join(row) + " |")
    out = "\n".join(lines) + "\n\n" + gap_by_length(ev[fids[0]])
    if "turbulence" in data:
        lines = ["| controller (turbulence) | RMS reduction | peak (mean / min) | effort |",
                 "|---|---|---|---|"]  # fmt: skip
        for name, c in data["turbulence"]["controllers"].items():
            lines.append(f"| {name} | {100 * c['mean_rms_reduction']:.1f} % | "
                         f"{100 * c['mean_reduction']:.1f} / {100 * c['min_reduction']:.1f} % | "
                         f"{c['mean_effort']:.3f} |")  # fmt: skip
        out += "\n\n" + "\n".join(lines)
    if truth:
        fids = list(truth["fidelities"])
        head = ["controller"] + [f"{f}: mean reduction" for f in fids] + ["loss at the truth"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for name in truth["fidelities"][fids[0]]:
            v = [100 * truth["fidelities"][f][name]["mean_reduction"] for f in fids]
            lines.append(
                f"| {name} | "
                + " | ".join(f"{x:.1f} %" for x in v)
                + f" | {v[0] - v[-1]:+.1f} points |"
            )
        out += "\n\n" + "\n".join(lines)
    return out


def plot(data: dict, path: Path = FIGURE) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ev = data["evaluation"]["modal-reduced"]
    cells = ev["controllers"]
    fig, ax = plt.subplots(figsize=(10.0, 4.8))
    for key, label, color in (("no_preview", "LQG, no preview", "C0"),
                              ("preview", "LQG, preview", "C1")):  # fmt: skip
        pts = [cells[f"lqg-{key}-r{row['r']:g}"] for row in data["lqg"][key]["sweep"]]
        ax.plot(
            [p["mean_effort"] for p in pts],
            [100 * p["mean_reduction"] for p in pts],
            "o-",
            color=color,
            label=f"{label} (r = {R_SWEEP[0]:g}-{R_SWEEP[-1]:g})",
        )
    marks = {"root-moment": "s", "tuned-feedback": "D", "three-gain": "^",
             "lqg-robust-no_preview": "P"}  # fmt: skip
    for name, m in ((n, m) for n, m in marks.items() if n in cells):
        c = cells[name]
        ax.plot(c["mean_effort"], 100 * c["mean_reduction"], m, color="k", label=name)
    for name in (n for n in cells if n.startswith("mpc")):
        c = cells[name]
        ax.plot(c["mean_effort"], 100 * c["mean_reduction"], "*", ms=12, label=name)
    ppo = [cells[n] for n in cells if n.startswith("ppo")]
    ax.plot(
        [p["mean_effort"] for p in ppo],
        [100 * p["mean_reduction"] for p in ppo],
        "x",
        color="C3",
        ms=9,
        label="PPO (v0, modal-reduced seeds)",
    )
    for key, ls in (("preview", "--"), ("from_arrival", ":")):
        ax.axhline(
            100 * ev["lp_bound"][f"mean_{key}"],
            color="grey",
            ls=ls,
            label=f"LP bound, {key.replace('_', ' ')}",
        )
    ax.set_xscale("log")
    ax.set_xlabel("effort: mean |a|²/3 per step")
    ax.set_ylabel("mean peak root-moment reduction (%)")
    ax.set_title("GustLoadAlleviation-v1 medium, 30 evaluation gusts, modal-reduced")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))  # off the points
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> dict:
    from flexgym import provenance

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("all", "design", "mpc", "robust", "evaluate", "turbulence",
                                       "truth", "plot"),
                    default="all")  # fmt: skip
    ap.add_argument("--truth-episodes", type=int, default=5)
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    data = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    # the commit each part ran at (the file's own stamp is the last part's)
    commits = data.setdefault("part_commits", {})
    if "lqg" in data and "git_commit" in data:
        commits.setdefault("design", data["git_commit"])
    if args.part == "plot":
        plot(data)
        truth = json.loads(TRUTH_RESULTS.read_text()) if TRUTH_RESULTS.exists() else None
        print(table(data, truth))
        return data
    prov = provenance.start(ROOT, args.allow_dirty)
    parts = (("design", "mpc", "robust", "evaluate", "turbulence", "truth") if args.part == "all"
             else (args.part,))  # fmt: skip
    for part in parts:
        t0 = time.perf_counter()
        if part == "truth":
            truth = part_truth(data, args.truth_episodes)
            if not isinstance(truth.get("seconds", {}), dict):  # one run's seconds: the first
                truth["seconds"] = {truth.get("git_commit", "first"): truth["seconds"]}
            truth.setdefault("seconds", {})[prov.commit] = time.perf_counter() - t0
            prov.write_json(TRUTH_RESULTS, truth)
            print(f"wrote {TRUTH_RESULTS}", flush=True)
            continue
        data = {"design": part_design, "mpc": part_mpc, "robust": part_robust,
                "evaluate": part_evaluate, "turbulence": part_turbulence}[part](data)  # fmt: skip
        data["part_commits"][part] = prov.commit
        data.setdefault("seconds", {})[part] = time.perf_counter() - t0
        data.update({"env": lqg.GUST_V1, "level": LEVEL, "settings": lqg.STUDY,
                     "training_seeds": [TRAINING_SEEDS[0], TRAINING_SEEDS[-1]],
                     "evaluation_seeds": [EVAL_SEEDS[0], EVAL_SEEDS[-1]]})  # fmt: skip
        prov.write_json(RESULTS, data)
        print(f"wrote {RESULTS} ({part})", flush=True)
    if args.part == "all":
        plot(data)
    return data


if __name__ == "__main__":
    main()
