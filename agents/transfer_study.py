"""Fidelity transfer of the v1 study: every reference and every RL algorithm (its seeds pooled)
flown at every fidelity column, on the nominal aircraft, with the same evaluation episodes.

Controllers: those of the task's range study (agents.range_study.controllers: the open loop,
the references, every shipped RL group's seeds), trained and designed at the fast fidelity
(modal-reduced). Columns (agents.fidelities): the Eq. 14 ones, ``modal-reduced`` (where they
were trained), ``modal-linear``, ``mean-axes-linear``, flown through the native vector env; and
the nonlinear-aerodynamics ones, ``modal-nonlinear``, ``mean-axes-nonlinear`` and the truth
``nonlinear-nonlinear`` (geometrically-exact beam + nonlinear UVLM), flown as Gymnasium's
SyncVectorEnv of the same episodes (about 20 agent steps/s a core: a column of the roll task's
30 controllers x 3 levels x 30 episodes is some 30 CPU-hours, see issue 23 in docs/hale.md).

Cells: level x column, ``--episodes`` (30) episodes each, seeds EVAL_SEED + i (never a
training or validation seed). Each column is one results file,
``agents/results/transfer/<task>__<column>.json`` (so columns fly as separate processes or
Dask tasks, ``--scheduler``, and never write the same file), with every episode's normalized
score (flexgym.envs.scores: 0 = open loop, 1 = the level's best reference on the nominal
aircraft at modal-reduced, so the columns share one scale). The report (``--report-only``, or
after flying) gives per algorithm the IQM of its pooled seeds' scores over the three levels with
a 95 % bootstrap interval (agents.report.iqm_ci) and its change from modal-reduced, and per
reference its mean score, in the docs table between the task's markers.

Run: ``python -m agents.transfer_study --task roll`` (the three Eq. 14 columns: about 30
minutes on one core), ``--columns nonlinear-nonlinear`` for the truth.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.batch_eval import episodes_cli
from agents.fidelities import fidelity_kwargs
from agents.range_study import (
    LEVELS,
    STUDIES,
    Study,
    controllers,
    scored_cell,
    seeds_of,
    write_doc_block,
)
from agents.range_study import doc_block as _doc_block
from agents.report import iqm_ci
from agents.study import RESULTS

COLUMNS = ("modal-reduced", "modal-linear", "mean-axes-linear", "modal-nonlinear",
           "mean-axes-nonlinear", "nonlinear-nonlinear")  # fmt: skip
FAST_COLUMNS = COLUMNS[:3]
#: the column the controllers were trained and designed at: the others' change is from it
HOME = "modal-reduced"
EPISODES = 30
FOLDER = RESULTS / "transfer"


def column_path(task: str, column: str, folder: Path = FOLDER) -> Path:
    if column not in COLUMNS:
        raise ValueError(f"unknown column {column!r}; known: {COLUMNS}")
    return folder / f"{task}__{column}.json"


def fly_column(policies: dict, env_id: str, column: str, episodes: int = EPISODES,
               levels=LEVELS, **env_kwargs) -> dict:  # fmt: skip
    """{level: {controller: {"summary": ..., "scores": [...]}}} at one fidelity column."""
    kw = fidelity_kwargs(column)
    mode = "sync" if kw["aero"] == "nonlinear" else "vector_entry_point"
    cells: dict = {}
    for level in levels:
        cells[level] = {}
        for name, policy in policies.items():
            cells[level][name] = scored_cell(env_id, level, policy, episodes,
                                             f"{column} {level} {name}",
                                             vectorization_mode=mode, **kw, **env_kwargs)
    return cells


def statistics(columns: dict, study: Study) -> dict:
    """Per algorithm and column: the pooled IQM [95 % CI] over every level's episodes, per
    level, and the change from :data:`HOME`; per reference and column its mean score."""
    algos: dict = {}
    for algo in study.algorithms:
        rows = {}
        for column, cells in columns.items():
            seeds = seeds_of(cells, algo)
            if not seeds:
                continue
            per_level = {}
            for level, c in cells.items():
                iqm, lo, hi = iqm_ci(np.concatenate([c[m]["scores"] for m in seeds]))
                per_level[level] = {"iqm_score": iqm, "ci95": [lo, hi],
                                    "success_rate": float(np.mean(
                                        [c[m]["summary"]["success_rate"] for m in seeds]))}
            x = np.concatenate([c[m]["scores"] for c in cells.values() for m in seeds])
            iqm, lo, hi = iqm_ci(x)
            rows[column] = {"seeds": len(seeds), "iqm_score": iqm, "ci95": [lo, hi],
                            "levels": per_level}  # fmt: skip
        if HOME in rows:
            for r in rows.values():
                r["change_from_home"] = r["iqm_score"] - rows[HOME]["iqm_score"]
        if rows:
            algos[algo] = rows
    refs: dict = {}
    for name in ("open loop", *study.references):
        refs[name] = {}
        for column, cells in columns.items():
            if not all(name in c for c in cells.values()):
                continue
            refs[name][column] = {
                "mean_score": float(np.mean([x for c in cells.values()
                                             for x in c[name]["scores"]])),
                "success_rate": float(np.mean([c[name]["summary"]["success_rate"]
                                               for c in cells.values()])),
            }
    return {"algorithms": algos, "references": refs}


def load_columns(task: str, folder: Path = FOLDER) -> dict:
    """{column: cells} of the task's committed column files, in COLUMNS order."""
    out = {}
    for column in COLUMNS:
        path = column_path(task, column, folder)
        if path.exists():
            out[column] = json.loads(path.read_text())["cells"]
    return out


def markdown_table(columns: dict, study: Study) -> str:
    """References' mean scores and algorithms' IQM [CI] (change from modal-reduced) per column."""
    stats = statistics(columns, study)
    cols = list(columns)
    lines = ["| controller | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for name, r in stats["references"].items():
        lines.append(f"| {name} | " + " | ".join(
            f"{r[c]['mean_score']:.3f}, {r[c]['success_rate']:.0%}" if c in r else "–"
            for c in cols) + " |")  # fmt: skip
    for algo, r in stats["algorithms"].items():
        cells = []
        for c in cols:
            if c not in r:
                cells.append("–")
                continue
            lo, hi = r[c]["ci95"]
            change = r[c].get("change_from_home")
            tail = f" ({change:+.3f})" if change is not None and c != HOME else ""
            cells.append(f"{r[c]['iqm_score']:.3f} [{lo:.3f}, {hi:.3f}]{tail}")
        n = max(v["seeds"] for v in r.values())
        lines.append(f"| {algo}, {n} seeds | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def doc_block(task: str) -> str:
    """The task's transfer table in docs/agents.md (between ``transfer-<task>`` markers)."""
    return _doc_block(marker=f"transfer-{task}")


def _fly_and_write(task: str, column: str, episodes: int, prov) -> str:
    study = STUDIES[task]
    cells = fly_column(controllers(study), study.task, column, episodes)
    path = column_path(task, column)
    path.parent.mkdir(parents=True, exist_ok=True)
    prov.write_json(path, {"task": study.task, "column": column, "aircraft": "nominal",
                           "episodes": episodes, "cells": cells})  # fmt: skip
    return str(path)


def main(argv: list[str] | None = None) -> None:
    def options(ap) -> None:
        ap.add_argument("--task", choices=sorted(STUDIES), default="roll")
        ap.add_argument("--columns", nargs="+", choices=COLUMNS, default=list(FAST_COLUMNS))
        ap.add_argument("--report-only", action="store_true",
                        help="the docs table from the committed column files")
        ap.add_argument("--scheduler", default=None,
                        help="fly the columns as Dask tasks ('local' or a scheduler address)")
        ap.add_argument("--workers", type=int, default=2)

    args, prov = episodes_cli(__doc__, EPISODES, argv, options)
    if not args.report_only:
        if args.scheduler:
            from agents.scale_out import cluster, map_tasks

            calls = [((args.task, c, args.episodes, prov), {}) for c in args.columns]
            with cluster(args.scheduler, args.workers) as client:
                written = map_tasks(client, _fly_and_write, calls, desc="columns")
        else:
            written = [_fly_and_write(args.task, c, args.episodes, prov) for c in args.columns]
        print("wrote " + ", ".join(written))
    columns = load_columns(args.task)
    if not columns:
        raise SystemExit(f"no column of {args.task} flown yet: run without --report-only")
    text = markdown_table(columns, STUDIES[args.task])
    print(text)
    if write_doc_block(f"transfer-{args.task}", text):
        print("wrote the table of docs/agents.md")


if __name__ == "__main__":
    main()
