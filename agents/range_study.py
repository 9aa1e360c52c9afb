"""A v1 task over its whole range (``--task roll``, the default, ``gust`` or ``bank``): RL agents
trained on every level and aircraft against the references, in distribution and on the held-out
aircraft.

Roll (RollRecovery-v1):

Controllers, all flown on the same evaluation episodes (seeds EVAL_SEED + i; never a training
or validation seed) at the fast fidelity through the native vector env:

* references: the open loop, the roll LQR family's r = 2, 4, 8 (agents.pareto; the best of
  them per cell is the reference an RL agent must beat, chosen on these episodes, which favours
  the reference) and the three-gain law (agents.classical.tune_roll_feedback);
* PPO trained at the medium level on the nominal aircraft (agents/hyperparams/v1, 5 seeds);
* PPO and SAC trained over every level and the nine training aircraft
  (agents/hyperparams/v1-range, ``difficulty="mixed"``, ``randomize="train"``, 5 seeds each,
  their validation-selected checkpoints), where shipped.

Gust (GustLoadAlleviation-v1): the open loop; the root-moment law and the tuned three-gain
output feedback (agents.classical); the LQG, robust LQG and MPC without preview designed at the
task's settings (agents.policies.gust_references); PPO, SAC and PPO with a 4-frame stack over
every level and the nine training aircraft (agents/hyperparams/v1-range, v1-range-memory; 5 seeds
each), where shipped.

Turbulence (GustLoadAlleviation-Turbulence-v1): the gust references and the LQG whose weights
were searched in turbulence (agents.turbulence_lqg); the same three RL groups, where shipped.

Bank (BankTracking-v1, the maneuver task): the open loop; the two tuned bank-tracking laws
(agents.classical: the medium and the hard design) and the bank LQR family r = 0.5, 1, 4
(agents.pareto.bank_lqr_family); PPO trained at the medium level on the
nominal aircraft (agents/hyperparams/v1); PPO, SAC, PPO with a 4-frame stack and the
Optuna-tuned PPO over every level and the nine training aircraft (agents/hyperparams/v1-range,
v1-range-memory, v1-tuned; 5 seeds each), where shipped.

Cells: each level (easy, medium, hard) x the aircraft set: ``train`` (the nine training
variants) and ``test`` (the eight held-out ones, each beyond its training range); sub-env i flies
variant i mod (number of variants), so 4 episodes per aircraft (36 and 32 episodes a cell).

Statistics, per algorithm over all its seeds (never a best seed): the normalized score
(flexgym.envs.scores: 0 = open loop, 1 = the best reference of the level at the nominal
aircraft) of every episode; rliable's IQM with a 95 % percentile bootstrap (agents.report);
rliable's probability of improvement over the best reference, with seeds as runs and the six
cells as tasks (a reference is one deterministic run); and the performance profile (the
fraction of episodes scoring above τ), computed here because rliable.library does not import
next to pandas 3 (agents/report.py says why).

Writes agents/results/range_study.json and docs/figures/range_profiles.png (gust:
range_study_gust.json, range_profiles_gust.png; bank: range_study_bank.json,
range_profiles_bank.png; turbulence: range_study_turbulence.json, range_profiles_turbulence.png)
and the docs table between the study's markers. Run: ``python -m agents.range_study [--task
gust|bank|turbulence]`` (roll: about 25 minutes on one core).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from flexgym.envs.base import HELD_OUT_VARIANTS, TRAINING_VARIANTS
from flexgym.envs.scores import normalized_score

from agents.batch_eval import episodes_cli, fly_batch, summary
from agents.policies import RLPolicy, rl_runs
from agents.reference_scores import reference_controllers
from agents.report import iqm_ci
from agents.study import RESULTS, ROOT

TASK = "flexgym/RollRecovery-v1"
LEVELS = ("easy", "medium", "hard")
AIRCRAFT = {"train": TRAINING_VARIANTS, "test": HELD_OUT_VARIANTS}
PER_AIRCRAFT = 4
REFERENCES = ("lqr r=2", "lqr r=4", "lqr r=8", "three-gain")
#: run-name prefixes of the RL algorithms compared (agents/trained/<task>/<prefix>-seed<k>)
ALGORITHMS = {"ppo (medium, nominal)": "ppo-modal-reduced",
              "ppo (whole range)": "ppo_range-modal-reduced",
              "sac (whole range)": "sac_range-modal-reduced",
              "ppo with memory (whole range)": "ppo_range-memory-modal-reduced",
              "ppo tuned (whole range)": "ppo_tuned-modal-reduced"}  # fmt: skip
OUT = RESULTS / "range_study.json"
FIGURE = ROOT / "docs" / "figures" / "range_profiles.png"
TAUS = np.linspace(-1.0, 1.5, 51)


@dataclass(frozen=True)
class Study:
    """One task's range study: its references (the best of them per cell is the bar), the RL
    algorithms (name -> run-name prefix), and where its results, figure and docs table go."""

    task: str
    references: tuple[str, ...]  # names in agents.reference_scores.reference_controllers
    algorithms: dict[str, str]
    out: Path
    figure: Path
    marker: str  # the docs/agents.md block <!-- <marker>:begin --> ... <!-- <marker>:end -->


STUDIES = {
    "roll": Study(TASK, REFERENCES, ALGORITHMS, OUT, FIGURE, "range-study"),
    "gust": Study("flexgym/GustLoadAlleviation-v1",
                  ("root-moment", "tuned-feedback", "lqg", "lqg-robust", "mpc"),
                  {"ppo (whole range)": "ppo_range-modal-reduced",
                   "sac (whole range)": "sac_range-modal-reduced",
                   "ppo with memory (whole range)": "ppo_range-memory-modal-reduced"},
                  RESULTS / "range_study_gust.json",
                  ROOT / "docs" / "figures" / "range_profiles_gust.png", "range-study-gust"),
    "turbulence": Study("flexgym/GustLoadAlleviation-Turbulence-v1",
                        ("root-moment", "tuned-feedback", "lqg", "lqg-robust", "mpc",
                         "lqg-turbulence"),
                        {"ppo (whole range)": "ppo_range-modal-reduced",
                         "sac (whole range)": "sac_range-modal-reduced",
                         "ppo with memory (whole range)": "ppo_range-memory-modal-reduced"},
                        RESULTS / "range_study_turbulence.json",
                        ROOT / "docs" / "figures" / "range_profiles_turbulence.png",
                        "range-study-turbulence"),
    "bank": Study("flexgym/BankTracking-v1",
                  ("tuned-feedback", "tuned-feedback-hard", "lqr r=0.5", "lqr r=1", "lqr r=4"),
                  {"ppo (medium, nominal)": "ppo-modal-reduced",
                   "ppo (whole range)": "ppo_range-modal-reduced",
                   "sac (whole range)": "sac_range-modal-reduced",
                   "ppo with memory (whole range)": "ppo_range-memory-modal-reduced",
                   "ppo tuned (whole range)": "ppo_tuned-modal-reduced"},
                  RESULTS / "range_study_bank.json",
                  ROOT / "docs" / "figures" / "range_profiles_bank.png", "range-study-bank"),
}  # fmt: skip


def controllers(study: Study = STUDIES["roll"]) -> dict:
    refs = reference_controllers(study.task)
    out = {"open loop": None, **{name: refs[name] for name in study.references}}
    runs = rl_runs(study.task)
    for algo, prefix in study.algorithms.items():
        for name, path in runs.items():
            if name.rsplit("-seed", 1)[0] == prefix:
                out[f"{algo} seed{name.rsplit('-seed', 1)[1]}"] = RLPolicy(path)
    return out


def fly_cells(policies: dict, episodes_per_aircraft: int = PER_AIRCRAFT, levels=LEVELS,
              task: str = TASK, **env_kwargs) -> dict:  # fmt: skip
    """{cell "<level>/<aircraft>": {controller: {"summary": ..., "scores": [...]}}}."""
    cells: dict = {}
    for level in levels:
        for aircraft, variants in AIRCRAFT.items():
            key = f"{level}/{aircraft}"
            cells[key] = {}
            n = episodes_per_aircraft * len(variants)
            for name, policy in policies.items():
                cells[key][name] = scored_cell(task, level, policy, n, f"{key} {name}",
                                               randomize=aircraft, **env_kwargs)  # fmt: skip
    return cells


def scored_cell(task: str, level: str, policy, episodes: int, label: str,
                **env_kwargs) -> dict:  # fmt: skip
    """{"summary", "scores"} of ``policy`` on the evaluation episodes of one cell (fly_batch's
    episodes, each with its normalized score); one line printed under ``label``."""
    runs = fly_batch(task, policy, episodes, difficulty=level, **env_kwargs)
    scores = [normalized_score(task, level, r) for r in runs["return"]]
    s = summary(runs)
    print(f"{label}: return {s['mean_return']:.1f}, score {np.mean(scores):.3f}, success "
          f"{s['success_rate']:.2f}", flush=True)  # fmt: skip
    return {"summary": s, "scores": scores}


def seeds_of(cells: dict, algo: str) -> list[str]:
    """The controller names of an algorithm group's seeds ("<algo> seed<k>") in ``cells``."""
    return sorted({n for c in cells.values() for n in c if n.startswith(algo + " seed")})


def algorithm_statistics(cells: dict, references=REFERENCES, algorithms=ALGORITHMS) -> dict:
    """Per algorithm: pooled IQM [CI] of the normalized score per cell and over all cells, the
    probability of improvement over the best reference, and its performance profile."""
    from rliable import metrics

    out: dict = {}
    best_ref = {key: max(references, key=lambda r: np.mean(c[r]["scores"]))
                for key, c in cells.items()}  # fmt: skip
    for algo in algorithms:
        members = seeds_of(cells, algo)
        if not members:
            continue
        per_cell, seed_means, ref_means, pooled = {}, [], [], []
        for key, c in cells.items():
            x = np.concatenate([c[m]["scores"] for m in members])
            pooled.append(x)
            iqm, lo, hi = iqm_ci(x)
            ref = best_ref[key]
            per_cell[key] = {"iqm_score": iqm, "ci95": [lo, hi], "best_reference": ref,
                             "best_reference_mean_score": float(np.mean(c[ref]["scores"])),
                             "success_rate": float(np.mean([c[m]["summary"]["success_rate"]
                                                            for m in members]))}  # fmt: skip
            seed_means.append([np.mean(c[m]["scores"]) for m in members])
            ref_means.append(np.mean(c[ref]["scores"]))
        x = np.concatenate(pooled)
        iqm, lo, hi = iqm_ci(x)
        poi = metrics.probability_of_improvement(np.array(seed_means).T,
                                                 np.array(ref_means)[None, :])  # fmt: skip
        profile = [float(np.mean(x > t)) for t in TAUS]
        out[algo] = {"seeds": len(members), "cells": per_cell, "iqm_score_all": iqm,
                     "ci95_all": [lo, hi], "probability_of_improvement": float(poi),
                     "profile": profile}  # fmt: skip
    refs = {}
    for r in references:
        x = np.concatenate([c[r]["scores"] for c in cells.values()])
        refs[r] = {"mean_score_all": float(x.mean()),
                   "profile": [float(np.mean(x > t)) for t in TAUS]}  # fmt: skip
    return {"algorithms": out, "references": refs, "taus": TAUS.tolist()}


def plot(data: dict, figure: Path = FIGURE) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stats = data["statistics"]
    taus = stats["taus"]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for name, s in stats["references"].items():
        ax.plot(taus, s["profile"], "--", lw=1.2, label=name)
    for name, s in stats["algorithms"].items():
        ax.plot(taus, s["profile"], lw=2.2, label=f"{name}, {s['seeds']} seeds pooled")
    ax.set(xlabel="normalized score τ (0 = open loop, 1 = best reference, per level)",
           ylabel="fraction of episodes scoring > τ",
           title=f"{data['task'].split('/')[-1]}, every level, training and held-out aircraft")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure, dpi=120)
    plt.close(fig)


DOC = ROOT / "docs" / "agents.md"


def _markers(marker: str) -> tuple[str, str]:
    return f"<!-- {marker}:begin -->", f"<!-- {marker}:end -->"


BEGIN, END = _markers("range-study")


def markdown_table(data: dict) -> str:
    """The docs' table: per cell, the best reference's mean score and each algorithm's pooled
    IQM [95 % CI] and success rate; then the aggregates over all cells."""
    stats = data["statistics"]["algorithms"]
    algos = list(stats)
    head = "| level / aircraft | best reference (mean score, success) | " + " | ".join(
        f"{a}: IQM score [95 % CI], success" for a in algos) + " |"
    lines = [head, "|" + "---|" * (2 + len(algos))]
    for key, cell in data["cells"].items():
        ref = stats[algos[0]]["cells"][key]["best_reference"]
        row = [key, f"{ref}: {np.mean(cell[ref]['scores']):.3f}, "
                    f"{cell[ref]['summary']['success_rate']:.0%}"]  # fmt: skip
        for a in algos:
            c = stats[a]["cells"][key]
            row.append(f"{c['iqm_score']:.3f} [{c['ci95'][0]:.3f}, {c['ci95'][1]:.3f}], "
                       f"{c['success_rate']:.0%}")  # fmt: skip
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    lines.append("| algorithm | seeds | IQM score, all cells [95 % CI] | "
                 "P(improvement over the best reference) |")  # fmt: skip
    lines.append("|---|---|---|---|")
    for a in algos:
        s = stats[a]
        lo, hi = s["ci95_all"]
        lines.append(f"| {a} | {s['seeds']} | {s['iqm_score_all']:.3f} [{lo:.3f}, {hi:.3f}] | "
                     f"{s['probability_of_improvement']:.2f} |")  # fmt: skip
    return "\n".join(lines)


def doc_block(text: str | None = None, marker: str = "range-study") -> str:
    """The table block of docs/agents.md between a study's markers."""
    text = DOC.read_text() if text is None else text
    begin, end = _markers(marker)
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def write_doc_block(marker: str, table: str, doc: Path = DOC) -> bool:
    """Replace the block between ``marker``'s markers of ``doc`` by ``table`` (False, and
    nothing written, if the doc has no such markers)."""
    text = doc.read_text()
    begin, end = _markers(marker)
    if begin not in text:
        return False
    head, rest = text.split(begin, 1)
    doc.write_text(head + begin + "\n" + table + "\n" + end + rest.split(end, 1)[1])
    return True


def main(argv: list[str] | None = None) -> None:
    import json

    def options(ap) -> None:
        ap.add_argument("--task", choices=sorted(STUDIES), default="roll")
        ap.add_argument("--docs-only", action="store_true",
                        help="redraw the figure and the docs table from the committed results")

    args, prov = episodes_cli(__doc__, PER_AIRCRAFT, argv, options)
    study = STUDIES[args.task]
    if args.docs_only:
        data = json.loads(study.out.read_text())
    else:
        cells = fly_cells(controllers(study), args.episodes, task=study.task)
        data = {"task": study.task, "fidelity": "modal-reduced",
                "episodes_per_aircraft": args.episodes, "cells": cells,
                "statistics": algorithm_statistics(cells, study.references,
                                                   study.algorithms)}  # fmt: skip
        prov.write_json(study.out, data)
    plot(data, study.figure)
    write_doc_block(study.marker, markdown_table(data))
    written = "" if args.docs_only else f"{study.out}, "
    print(f"wrote {written}{study.figure} and the table of {DOC.name}")


if __name__ == "__main__":
    main()
