"""Evaluate every controller of the flexgym baselines across simulation fidelities.

    python -m agents.evaluate                      # everything, then the report
    python -m agents.evaluate --task roll --fidelity modal-nonlinear --controllers lqr
    python -m agents.evaluate --report-only        # merge the cells into JSON, docs, figures

Each (task, fidelity, controller) cell flies the same fixed evaluation seeds (``EVAL_SEED`` + i)
and is written to ``agents/results/cells/<task>__<fidelity>__<controller>.json``; the report
merges the cells into ``agents/results/results.json``, the tables of ``docs/agents.md``
(between its ``results`` markers) and ``docs/figures/agents_*.png``. An RL controller is the set
of its seeds (``ppo-modal-linear`` = seeds 0-2), each flying every evaluation episode.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from flexgym.envs.gust_load_alleviation import GustLoadAlleviationEnv
from flexgym.envs.roll_recovery import RollRecoveryEnv

import flexgym  # noqa: F401  (registers the ids)
from agents.classical import GLA_ID
from agents.fidelities import fidelity_kwargs
from agents.policies import STUDY_KWARGS, RLPolicy, classical_policy, open_loop, rl_runs
from agents.study import (
    EVAL_SEED,
    EXCURSIONS,
    RECOVERED_DEG,
    RESULTS,
    ROOT,
    STUDY_FIDELITIES,
    TASKS,
    episodes_per_member,
)
from flexgym import provenance


def make_env(env_id: str, fidelity: str, **env_kwargs) -> gym.Env:
    """The evaluation env of a task at a fidelity (GLA with its open-loop reference)."""
    extra = {"open_loop_reference": True} if env_id == GLA_ID else {}
    return gym.make(
        env_id, **fidelity_kwargs(fidelity), **STUDY_KWARGS[env_id], **extra, **env_kwargs
    )


def run_episode(env: gym.Env, policy, seed: int, record: bool = False) -> dict:
    """One episode from ``reset(seed=seed)``: return, length, termination, success, effort
    (mean of |a|²/n over the agent steps), control rate (mean of |a_k − a_{k−1}|²/n), the largest
    altitude change (m), pitch change (deg) and tip deflection (m, |z| of either tip in the body
    frame) over the episode, and the task metrics; ``record`` keeps φ(t) (and, GLA, the mean
    root-moment increment of both wings)."""
    if hasattr(policy, "reset"):  # a controller with memory starts the episode empty
        policy.reset()
    obs, info = env.reset(seed=seed)
    phi0, theta0 = info["roll_deg"], info["pitch_deg"]
    total, effort, rate, steps, done = 0.0, 0.0, 0.0, 0, False
    times, rolls = [0.0], [phi0]
    gla = isinstance(env.unwrapped, GustLoadAlleviationEnv)  # any version, turbulence too
    roll = isinstance(env.unwrapped, RollRecoveryEnv)
    trim_moment = env.unwrapped.trim_outputs.root_bending if gla else None
    moments = [0.0]  # GLA: the mean root-moment increment of both wings (N m)
    excursion = dict.fromkeys(EXCURSIONS, 0.0)
    previous = None
    while not done:
        action = np.asarray(policy(obs), dtype=np.float32)
        obs, r, term, trunc, info = env.step(action)
        a = np.clip(action, -1.0, 1.0)  # what the env flies
        total += r
        effort += float(a @ a) / a.size
        if previous is not None:  # the first command is measured from trim by effort already
            rate += float((a - previous) @ (a - previous)) / a.size
        previous = a
        steps += 1
        times.append(info["time"])
        rolls.append(info["roll_deg"])
        if gla:
            moments.append(float(np.mean(info["root_bending"] - trim_moment)))
        for key, value in (
            ("altitude_excursion_m", abs(info["altitude_change"])),
            ("pitch_excursion_deg", abs(info["pitch_deg"] - theta0)),
            ("max_tip_deflection_m", float(np.max(np.abs(info["tip_deflection"])))),
        ):
            excursion[key] = max(excursion[key], value)
        done = term or trunc
    out = {
        "seed": seed,
        "return": total,
        "length": steps,
        "termination": info["termination"],
        "success": bool(info.get("is_success", False)),
        "effort": effort / steps,
        "control_rate": rate / max(1, steps - 1),
        **excursion,
    }
    if roll:
        out.update(roll_metrics(np.array(times), np.array(rolls), info["termination"]))
    elif gla:
        for key in (
            "peak_root_bending_increment",
            "open_loop_peak_root_bending_increment",
            "root_bending_reduction",
            "gust_length",
            "gust_amplitude",
        ):
            out[key] = float(info[key])
    if record:
        out["history"] = {"time": times, "roll_deg": rolls}
        if gla:
            out["history"]["root_moment_increment"] = moments
    return out


def roll_metrics(times: np.ndarray, roll: np.ndarray, termination: str | None) -> dict:
    """Initial bank, time to recover (first time after which |φ| < 1 deg for the rest of the
    episode; None if never or departed) and overshoot (largest bank past level, deg)."""
    above = np.flatnonzero(np.abs(roll) >= RECOVERED_DEG)
    recover = None
    if termination is None:
        recover = (
            0.0
            if above.size == 0
            else (float(times[above[-1] + 1]) if above[-1] + 1 < len(times) else None)
        )
    overshoot = max(0.0, float(np.max(-np.sign(roll[0]) * roll)))
    return {
        "initial_roll_deg": float(roll[0]),
        "time_to_recover": recover,
        "overshoot_deg": overshoot,
    }


def controllers(env_id: str, names: list[str] | None = None) -> dict[str, dict]:
    """name -> {seed label -> policy}: open-loop, the classical designs (``None``: loaded in the
    cell), each RL group."""
    from agents.policies import CLASSICAL

    out = {"open-loop": {"-": open_loop()}, **{name: {"-": None} for name in CLASSICAL[env_id]}}
    for run, folder in rl_runs(env_id).items():
        group, seed = run.rsplit("-seed", 1)
        out.setdefault(group, {})[seed] = folder
    if names:  # the names of another task are skipped, so one list can serve both tasks
        out = {k: v for k, v in out.items() if k in names}
        if not out:
            raise ValueError(f"none of the controllers {names} exists for {env_id}")
    return out


def cell_path(task: str, fidelity: str, name: str, out_dir: Path = RESULTS / "cells") -> Path:
    return out_dir / f"{task}__{fidelity}__{name}.json"


def kept_episodes(path: Path, members: dict, episodes: int, refly: bool = False):
    """(runs, stamps, old cell) a cell starts from: per member, the episodes already flown by
    code whose source is today's (same seeds, deterministic), else none."""
    stamp = provenance.commit_stamp(ROOT)
    old = json.loads(path.read_text()) if path.exists() else {"runs": {}, "wall_time_s": 0.0}
    old_stamps = {} if refly else old.get("provenance", {})
    runs, stamps = {}, {}
    for label in members:
        was = old_stamps.get(label)
        if (
            label in old["runs"]
            and was
            and not was["git_dirty"]
            and not stamp["git_dirty"]
            and not provenance.source_differs(ROOT, was["git_commit"], stamp["git_commit"])
        ):
            runs[label], stamps[label] = old["runs"][label][:episodes], was
        else:
            runs[label], stamps[label] = [], stamp
    return runs, stamps, old


def evaluate_cell(
    task: str,
    fidelity: str,
    name: str,
    members: dict,
    episodes: int,
    out_dir: Path = RESULTS / "cells",
    refly: bool = False,
) -> Path:
    """Fly one (task, fidelity, controller) cell and write it; returns the file. Episodes that
    today's code already flew are kept (:func:`kept_episodes`) unless ``refly``."""
    env_id = TASKS[task]
    path = cell_path(task, fidelity, name, out_dir)
    runs, stamps, old = kept_episodes(path, members, episodes, refly)
    if refly:
        old["wall_time_s"] = 0.0
    if all(len(runs[k]) == episodes for k in members):
        return path
    env = make_env(env_id, fidelity)
    start = time.perf_counter()
    for label, member in members.items():
        flown = runs.setdefault(label, [])
        if len(flown) == episodes:
            continue
        if member is None:
            policy = classical_policy(env_id, name)
        elif isinstance(member, Path):
            policy = RLPolicy(member)
        else:
            policy = member
        for i in range(len(flown), episodes):
            flown.append(run_episode(env, policy, EVAL_SEED + i, record=(i == 0)))
    env.close()
    cell = {
        "task": task,
        "env_id": env_id,
        "fidelity": fidelity,
        "controller": name,
        "env_kwargs": {**fidelity_kwargs(fidelity), **STUDY_KWARGS[env_id]},
        "episodes_per_member": episodes,
        "eval_seeds": [EVAL_SEED + i for i in range(episodes)],
        "wall_time_s": round(old["wall_time_s"] + time.perf_counter() - start, 1),
        "runs": runs,
        # per member: the commit whose code flew its episodes (tests/test_replay.py checks it)
        "provenance": stamps,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    # atomic: a reader (the report, another worker) sees the old cell or the new one, never half
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(cell, indent=0, default=_json_default))
    os.replace(tmp, path)
    return path


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(type(x))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", choices=sorted(TASKS), nargs="*", default=sorted(TASKS))
    p.add_argument("--fidelity", nargs="*", default=list(STUDY_FIDELITIES))
    p.add_argument("--controllers", nargs="*", default=None)
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="per member and cell (default: agents.study.episodes_per_member)",
    )
    p.add_argument("--report-only", action="store_true")
    p.add_argument(
        "--refly",
        action="store_true",
        help="fly every episode again instead of keeping those today's code flew",
    )
    p.add_argument("--no-report", action="store_true")
    p.add_argument(
        "--scheduler",
        default=None,
        help="fan the cells out over Dask: 'local' (a local cluster) or a scheduler address "
        "(agents/scale_out.py); default: one process, cell after cell",
    )
    p.add_argument("--workers", type=int, default=2, help="local cluster processes (default 2)")
    provenance.add_dirty_option(p)
    a = p.parse_args(argv)
    provenance.start(ROOT, a.allow_dirty)  # refuse before any work on a dirty tree
    if a.workers < 1:
        p.error(f"--workers must be >= 1, got {a.workers}")
    import torch

    torch.set_num_threads(1)
    if not a.report_only:
        calls = []
        for task in a.task:
            for fid in a.fidelity:
                for name, members in controllers(TASKS[task], a.controllers).items():
                    rl = any(isinstance(m, Path) for m in members.values())
                    n = a.episodes or episodes_per_member(fid, rl)
                    calls.append(((task, fid, name, members, n), {"refly": a.refly}))
                    runs, stamps, _ = kept_episodes(cell_path(task, fid, name), members, n,
                                                    a.refly)  # fmt: skip
                    todo = sum(n - len(r) for r in runs.values())
                    commits = sorted({s["git_commit"][:10] for s in stamps.values()})
                    print(f"{'reuse' if todo == 0 else 'fly  '} {task}/{fid}/{name}: "
                          f"{n} episodes x {len(members)} ({todo} to fly; code of "
                          f"{', '.join(commits)})", flush=True)  # fmt: skip
        if a.scheduler:
            from agents.scale_out import cluster, map_tasks

            with cluster(a.scheduler, a.workers) as client:
                paths = map_tasks(client, evaluate_cell, calls, desc="cells")
        else:
            paths = [evaluate_cell(*args, **kw) for args, kw in calls]
        for path, (args, _) in zip(paths, calls, strict=True):
            print(f"{path.name}: {args[4]} episodes x {len(args[3])}", flush=True)
    if not a.no_report:
        from agents.report import write_report

        write_report(a.allow_dirty)


if __name__ == "__main__":
    main()
