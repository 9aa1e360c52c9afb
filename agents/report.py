"""Merge the evaluation cells into results JSON, the tables of docs/agents.md and figures.

IQM is rliable's ``metrics.aggregate_iqm``; its confidence interval is a percentile bootstrap
over the runs (each evaluation episode of each seed is one run, resampled with replacement,
``BOOTSTRAP_REPS`` times, fixed seed). rliable's own ``library.get_interval_estimates`` cannot
be imported next to pandas 3 (its dependency ``arch`` fails at import:
``deprecate_kwarg() missing 1 required positional argument``), so the bootstrap is done here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from rliable import metrics

from agents.policies import TRAINED
from agents.study import EXCURSIONS, RESULTS, ROOT, TASKS
from flexgym import provenance

DOC = ROOT / "docs" / "agents.md"
FIGURES = ROOT / "docs" / "figures"
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
BOOTSTRAP_REPS = 2000
FIDELITY_ORDER = [
    "modal-linear",
    "modal-reduced",
    "mean-axes-linear",
    "modal-nonlinear",
    "mean-axes-nonlinear",
    "rigid-nonlinear",
    "nonlinear-nonlinear",
]


def iqm_ci(scores, reps: int = BOOTSTRAP_REPS, seed: int = 0) -> tuple[float, float, float]:
    """IQM of the runs and its 95 % percentile-bootstrap interval."""
    x = np.asarray(scores, dtype=float)
    rng = np.random.default_rng(seed)
    boot = [metrics.aggregate_iqm(x[rng.integers(0, len(x), len(x))]) for _ in range(reps)]
    return float(metrics.aggregate_iqm(x)), *map(float, np.percentile(boot, [2.5, 97.5]))


def load_cells(folder: Path = RESULTS / "cells") -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


def score(task: str, episode: dict) -> float:
    """The transfer table's per-episode score: roll, return per step of the full episode
    (a departure scores the steps it flew); GLA, the peak root-moment reduction vs open loop."""
    if task == "roll":
        return episode["return"] / 600.0
    return episode["root_bending_reduction"]


def summarize(cell: dict) -> dict:
    """Aggregates of one cell over all its members' episodes."""
    eps = [e for runs in cell["runs"].values() for e in runs]
    ret = np.array([e["return"] for e in eps])
    s = {
        "controller": cell["controller"],
        "fidelity": cell["fidelity"],
        "members": len(cell["runs"]),
        "episodes": len(eps),
        "success_rate": float(np.mean([e["success"] for e in eps])),
        "departures": int(sum(e["termination"] is not None for e in eps)),
        "return_mean": float(ret.mean()),
        "return_std": float(ret.std()),
        "effort_mean": float(np.mean([e["effort"] for e in eps])),
        "score_iqm_ci": iqm_ci([score(cell["task"], e) for e in eps]),
    }
    for key in ("control_rate", *EXCURSIONS):  # recorded since 2026-12-20 (evaluate.py)
        values = [e[key] for e in eps if key in e]
        s[f"{key}_mean"] = float(np.mean(values)) if len(values) == len(eps) else None
    if cell["task"] == "roll":
        rec = [e["time_to_recover"] for e in eps]
        ok = [r for r in rec if r is not None]
        s["recovered_within_15s"] = float(np.mean([r is not None and r <= 15.0 for r in rec]))
        s["time_to_recover_median"] = float(np.median(ok)) if ok else None
        s["overshoot_mean_deg"] = float(np.mean([e["overshoot_deg"] for e in eps]))
    else:
        red = np.array([e["root_bending_reduction"] for e in eps])
        s["peak_increment_mean"] = float(np.mean([e["peak_root_bending_increment"] for e in eps]))
        s["open_loop_peak_mean"] = float(
            np.mean([e["open_loop_peak_root_bending_increment"] for e in eps])
        )
        s["reduction_mean"], s["reduction_min"] = float(red.mean()), float(red.min())
    return s


def training_table() -> list[dict]:
    rows = []
    for cfg in sorted(TRAINED.glob("*/*/config.json")):
        c = json.loads(cfg.read_text())
        curve = cfg.parent / "evaluations.npz"
        last = float(np.load(curve)["results"][-1].mean()) if curve.exists() else math.nan
        rows.append(
            {
                "env_id": c["env_id"],
                "run": cfg.parent.name,
                "timesteps": c["timesteps_done"],
                "wall_time_s": c["wall_time_s"],
                "steps_per_s": c["steps_per_s"],
                "final_eval_return": last,
            }
        )
    return rows


def per_seed(cells: list[dict]) -> list[dict]:
    """The RL cells split by seed (the target asks about the best agent, not the mean one)."""
    rows = []
    for c in cells:
        if len(c["runs"]) == 1 and "-" in c["runs"]:
            continue
        for seed, eps in c["runs"].items():
            one = summarize({**c, "runs": {seed: eps}})
            rows.append({"task": c["task"], "seed": seed, **one})
    return rows


def write_report(allow_dirty: bool = False) -> dict:
    """results.json, the figures and the table in docs/agents.md, from the stored cells."""
    prov = provenance.start(ROOT, allow_dirty)
    cells = load_cells()
    summaries = {task: [summarize(c) for c in cells if c["task"] == task] for task in TASKS}
    seeds = per_seed(cells)
    result = {
        "summaries": summaries,
        "training": training_table(),
        "bootstrap": {"reps": BOOTSTRAP_REPS, "interval": 0.95, "seed": 0},
        # the commits whose code flew the episodes summarized here
        "cell_commits": sorted(
            {m["git_commit"] for c in cells for m in c.get("provenance", {}).values()}
        ),
        # cells flown before episodes were stamped with their commit (agents/results/cells/
        # UNSTAMPED.txt): their code is not named
        "unstamped_cells": [_cell_name(c) for c in cells if "provenance" not in c],
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    prov.write_json(RESULTS / "results.json", result)
    FIGURES.mkdir(parents=True, exist_ok=True)
    figures(cells, summaries)
    if DOC.exists():
        text = DOC.read_text()
        if BEGIN in text and END in text:
            head, rest = text.split(BEGIN, 1)
            tail = rest.split(END, 1)[1]
            body = tables(summaries, result["training"], seeds) + provenance_note(result)
            DOC.write_text(head + BEGIN + "\n" + body + END + tail)
    return result


def _cell_name(cell: dict) -> str:
    return f"{cell['task']}__{cell['fidelity']}__{cell['controller']}"


def provenance_note(result: dict) -> str:
    """Which code flew the episodes of the tables above."""
    commits = ", ".join(f"`{c[:10]}`" for c in result["cell_commits"]) or "none"
    lines = ["", f"Episodes flown by commit {commits}."]
    old = result["unstamped_cells"]
    if old:
        fids = sorted({name.split("__")[1] for name in old})
        lines.append(
            f"{len(old)} cells ({', '.join(fids)}) were flown before each episode was stamped "
            "with its commit (listed in `agents/results/cells/UNSTAMPED.txt`); re-flying them "
            "at the current truth speed takes hours per fidelity."
        )
    return "\n".join(lines) + "\n"


def _fmt(x, spec=".2f") -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _fidelities(summaries) -> list[str]:
    present = {s["fidelity"] for rows in summaries.values() for s in rows}
    return [f for f in FIDELITY_ORDER if f in present]


def _controllers(rows) -> list[str]:
    names = list(dict.fromkeys(s["controller"] for s in rows))
    order = {"open-loop": 0, "lqr": 1, "root-moment": 1, "tuned-feedback": 1}
    return sorted(names, key=lambda n: (order.get(n, 2), n))


def _design_fidelity(name: str) -> str:
    """The fidelity a controller was trained or designed at (RL groups: <algo>-<fidelity>)."""
    if name == "open-loop":
        return "–"
    algo, _, fidelity = name.partition("-")
    return fidelity if algo in ("ppo", "sac") else "modal-linear"


def _seed_table(seeds) -> list[str]:
    lines = [
        "### RL policies seed by seed",
        "",
        "| task | controller | seed | fidelity | episodes | success | roll: recovered <= 15 s "
        "| roll: t_recover median (s) | gust: reduction mean | effort | departures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = sorted(
        seeds,
        key=lambda r: (r["task"], r["controller"], r["seed"], FIDELITY_ORDER.index(r["fidelity"])),
    )
    for r in order:
        if r["task"] == "roll":
            task = f"{r['recovered_within_15s']:.0%} | {_fmt(r['time_to_recover_median'])} | – | "
        else:
            task = f"– | – | {r['reduction_mean']:.1%} | "
        lines.append(
            f"| {r['task']} | {r['controller']} | {r['seed']} | {r['fidelity']} | "
            f"{r['episodes']} | {r['success_rate']:.0%} | {task}"
            f"{r['effort_mean']:.4f} | {r['departures']} |"
        )
    return [*lines, ""]


def _excursion_table(summaries: dict) -> list[str]:
    """Flight path, structure and control rate of the cells whose every episode records them."""
    lines = [
        "### Flight path, wing and control rate (means over the episodes)",
        "",
        "| task | controller | fidelity | episodes | altitude excursion (m) | pitch excursion "
        "(deg) | largest tip deflection (m) | control rate (mean \\|Δa\\|²/n) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for task in TASKS:
        for name in _controllers(summaries[task]):
            for s in sorted(
                (r for r in summaries[task] if r["controller"] == name),
                key=lambda r: FIDELITY_ORDER.index(r["fidelity"]),
            ):
                if s["altitude_excursion_m_mean"] is None:
                    continue
                lines.append(
                    f"| {task} | {name} | {s['fidelity']} | {s['episodes']} | "
                    f"{s['altitude_excursion_m_mean']:.2f} | {s['pitch_excursion_deg_mean']:.2f} | "
                    f"{s['max_tip_deflection_m_mean']:.3f} | {s['control_rate_mean']:.4f} |"
                )
    return [*lines, ""] if len(lines) > 4 else []


def tables(summaries: dict, training: list[dict], seeds: list[dict] = ()) -> str:
    """The generated Markdown: per-cell metrics, transfer tables, per-seed RL rows, training."""
    lines = []
    fids = _fidelities(summaries)
    lines += [
        "### Roll recovery (medium), per controller and evaluation fidelity",
        "",
        "| controller | fidelity | seeds x episodes | success | recovered <= 15 s | "
        "return mean ± sd | t_recover median (s) | overshoot (deg) | effort | departures |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in _controllers(summaries["roll"]):
        for f in fids:
            s = next(
                (r for r in summaries["roll"] if r["controller"] == name and r["fidelity"] == f),
                None,
            )
            if s is None:
                continue
            lines.append(
                f"| {name} | {f} | {s['members']} x {s['episodes'] // s['members']} | "
                f"{s['success_rate']:.0%} | {s['recovered_within_15s']:.0%} | "
                f"{s['return_mean']:.1f} ± {s['return_std']:.1f} | "
                f"{_fmt(s['time_to_recover_median'])} | {s['overshoot_mean_deg']:.2f} | "
                f"{s['effort_mean']:.4f} | {s['departures']} |"
            )
    lines += [
        "",
        "### Gust load alleviation (medium), per controller and evaluation fidelity",
        "",
        "| controller | fidelity | seeds x episodes | success (>= 50 %) | "
        "peak ΔM_root mean (N m) | open-loop peak (N m) | reduction mean | reduction min | "
        "effort | departures |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in _controllers(summaries["gla"]):
        for f in fids:
            s = next(
                (r for r in summaries["gla"] if r["controller"] == name and r["fidelity"] == f),
                None,
            )
            if s is None:
                continue
            lines.append(
                f"| {name} | {f} | {s['members']} x {s['episodes'] // s['members']} | "
                f"{s['success_rate']:.0%} | {s['peak_increment_mean']:.1f} | "
                f"{s['open_loop_peak_mean']:.1f} | {s['reduction_mean']:.1%} | "
                f"{s['reduction_min']:.1%} | {s['effort_mean']:.4f} | {s['departures']} |"
            )
    for task, what in (
        ("roll", "return per step (1 = level, still, no effort, full 30 s)"),
        ("gla", "peak root-moment reduction vs open loop"),
    ):
        lines += [
            "",
            f"### Fidelity transfer, {task}: IQM [95 % CI] of the {what}",
            "",
            "rows: controller and the fidelity it was trained / designed at; columns: "
            "evaluation fidelity",
            "",
            "| controller (design fidelity) | " + " | ".join(fids) + " |",
            "|---|" + "---|" * len(fids),
        ]
        for name in _controllers(summaries[task]):
            cells = []
            for f in fids:
                s = next(
                    (r for r in summaries[task] if r["controller"] == name and r["fidelity"] == f),
                    None,
                )
                cells.append(
                    "–" if s is None else "{:.3f} [{:.3f}, {:.3f}]".format(*s["score_iqm_ci"])
                )
            design = _design_fidelity(name)
            lines.append(f"| {name} ({design}) | " + " | ".join(cells) + " |")
    lines += [
        "",
        "### Training runs",
        "",
        "| env | run | steps | wall time (s) | steps/s | last eval return |",
        "|---|---|---|---|---|---|",
    ]
    lines[-5:-5] = _seed_table(seeds)  # before the training table's five header lines
    lines[-5:-5] = _excursion_table(summaries)
    for t in training:
        lines.append(
            f"| {t['env_id']} | {t['run']} | {t['timesteps']} | {t['wall_time_s']} | "
            f"{t['steps_per_s']} | {_fmt(t['final_eval_return'], '.1f')} |"
        )
    return "\n".join(lines) + "\n"


def figures(cells: list[dict], summaries: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # learning curves: evaluation return of every run, both tasks
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ax, env_id in zip(axes, TASKS.values()):
        folder = TRAINED / env_id.replace("/", "-")
        groups: dict[str, int] = {}  # one colour per <algo>-<fidelity>, its seeds alike
        for run in sorted(folder.glob("*/evaluations.npz")):
            d = np.load(run)
            group = run.parent.name.rsplit("-seed", 1)[0]
            first = group not in groups
            groups.setdefault(group, len(groups))
            style = "-" if run.parent.name.startswith("ppo") else "--"
            ax.plot(
                d["timesteps"],
                d["results"].mean(axis=1),
                style,
                color=f"C{groups[group]}",
                marker="o",
                ms=3,
                label=f"{group} (each seed)" if first else None,
            )
        ax.set_xscale("log")  # budgets from 5k to 400k steps
        ax.set_title(env_id, fontsize=9)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(FIGURES / "agents_learning_curves.png", dpi=90)
    plt.close(fig)

    # roll time history: first evaluation episode, first member of each controller
    roll = [c for c in cells if c["task"] == "roll"]
    fids = [f for f in FIDELITY_ORDER if any(c["fidelity"] == f for c in roll)]
    if fids:
        fig, axes = plt.subplots(1, len(fids), figsize=(4.5 * len(fids), 3.2), squeeze=False)
        for ax, f in zip(axes[0], fids):
            for c in sorted((c for c in roll if c["fidelity"] == f), key=lambda c: c["controller"]):
                first = next(iter(c["runs"].values()))[0]
                h = first["history"]
                ax.plot(h["time"], h["roll_deg"], label=c["controller"])
            ax.axhspan(-1, 1, color="0.9")
            ax.set_title(f"roll, {f}, seed {first['seed']}", fontsize=9)
            ax.set_xlabel("time (s)")
            ax.set_ylabel("bank φ (deg)")
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(FIGURES / "agents_roll_time_history.png", dpi=90)
        plt.close(fig)

    # gust time history: first evaluation episode of each controller's first member, against
    # the open loop (cells whose first episode recorded the root moment)
    gla = [c for c in cells if c["task"] == "gla" and c["fidelity"] == "modal-linear"]
    gla = [c for c in gla if "root_moment_increment" in next(iter(c["runs"].values()))[0].get(
        "history", {})]  # fmt: skip
    if gla:
        fig, ax = plt.subplots(figsize=(8.5, 3.4))
        order = _controllers(gla)
        for c in sorted(gla, key=lambda c: order.index(c["controller"])):
            first = next(iter(c["runs"].values()))[0]
            h = first["history"]
            style = {"lw": 2.0, "color": "k"} if c["controller"] == "open-loop" else {}
            ax.plot(h["time"], h["root_moment_increment"], label=c["controller"], **style)
        ax.set_title(
            f"gust, modal-linear, seed {first['seed']} (2H = {first['gust_length']:.0f} m, "
            f"U_ds = {first['gust_amplitude']:.2f} m/s)",
            fontsize=9,
        )
        ax.set_xlabel("time (s)")
        ax.set_ylabel("mean root-moment increment (N m)")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        fig.savefig(FIGURES / "agents_gust_time_history.png", dpi=90)
        plt.close(fig)

    # transfer heat maps
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, task in zip(axes, TASKS):
        rows = summaries[task]
        if not rows:
            ax.axis("off")
            continue
        names, fl = (
            _controllers(rows),
            [f for f in FIDELITY_ORDER if any(r["fidelity"] == f for r in rows)],
        )
        grid = np.full((len(names), len(fl)), np.nan)
        for r in rows:
            grid[names.index(r["controller"]), fl.index(r["fidelity"])] = r["score_iqm_ci"][0]
        im = ax.imshow(grid, cmap="viridis", aspect="auto")
        for i in range(len(names)):
            for j in range(len(fl)):
                if not np.isnan(grid[i, j]):
                    ax.text(
                        j, i, f"{grid[i, j]:.2f}", ha="center", va="center", color="w", fontsize=8
                    )
        # slanted: the column names are longer than the columns are wide
        ax.set_xticks(range(len(fl)), fl, fontsize=7, rotation=30, ha="right",
                      rotation_mode="anchor")  # fmt: skip
        ax.set_yticks(range(len(names)), names, fontsize=7)
        ax.set_xlabel("evaluation fidelity")
        ax.set_title(
            f"{task}: IQM " + ("return/step" if task == "roll" else "reduction"), fontsize=9
        )
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(FIGURES / "agents_transfer.png", dpi=90)
    plt.close(fig)
