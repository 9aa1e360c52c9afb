"""Fly many evaluation episodes at once through a task's native vector env (the fast fidelities;
the others through Gymnasium's SyncVectorEnv).

One episode per sub-env, sub-env i from seed ``first_seed + i``; a controller is a callable
obs -> action applied row by row (``None``: the open loop). Returns per-episode arrays: the
return, success, termination, control effort (mean |a|²/n over the agent steps) and, from each
step's info, the time after which the bank stayed below 1 deg (the time to recover; NaN if
the episode departed or ended banked).
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np

from agents.study import EVAL_SEED, RECOVERED_DEG


def fly_batch(env_id: str, policy, episodes: int, first_seed: int = EVAL_SEED,
              vectorization_mode: str = "vector_entry_point",
              **env_kwargs) -> dict[str, np.ndarray]:  # fmt: skip
    """Per-episode results of ``policy`` on ``episodes`` sub-envs (see the module docstring);
    ``vectorization_mode="sync"`` flies them as Gymnasium's SyncVectorEnv (the nonlinear
    aerodynamics, which have no native vector env)."""
    venv = gym.make_vec(env_id, num_envs=episodes, vectorization_mode=vectorization_mode,
                        **env_kwargs)  # fmt: skip
    obs, info = venv.reset(seed=[first_seed + i for i in range(episodes)])
    n_act = venv.single_action_space.shape[0]
    returns, effort = np.zeros(episodes), np.zeros(episodes)
    steps = np.zeros(episodes, int)
    done, success = np.zeros(episodes, bool), np.zeros(episodes, bool)
    termination = np.full(episodes, None, object)
    last_unlevel = np.zeros(episodes)  # time of the last step with |φ| >= 1 deg
    level_at_end = np.zeros(episodes, bool)
    zero = np.zeros(venv.action_space.shape, np.float32)
    rows = per_episode(policy, episodes)
    while not done.all():
        if policy is None:
            actions = zero
        else:
            actions = np.stack([row(o) for row, o in zip(rows, obs)]).astype(np.float32)
        clipped = np.clip(actions, -1.0, 1.0)
        obs, r, term, trunc, info = venv.step(actions)
        live = ~done
        returns += np.where(live, r, 0.0)
        effort += np.where(live, (clipped**2).sum(axis=1) / n_act, 0.0)
        steps += live
        unlevel = live & (np.abs(info["roll_deg"]) >= RECOVERED_DEG)
        last_unlevel[unlevel] = np.asarray(info["time"])[unlevel]
        ended = (term | trunc) & live
        level_at_end[ended] = ~unlevel[ended]
        success[ended] = np.asarray(info["is_success"])[ended]
        termination[ended] = np.asarray(info["termination"], object)[ended]
        done |= ended
    venv.close()
    recovered = np.array([t is None for t in termination]) & level_at_end
    return {"return": returns, "success": success, "termination": termination,
            "effort": effort / np.maximum(steps, 1), "steps": steps,
            "time_to_recover": np.where(recovered, last_unlevel, np.nan)}  # fmt: skip


def per_episode(policy, episodes: int) -> list:
    """One controller per sub-env: a controller with memory (``fresh()``, or a ``reset()`` to
    call before each episode) gets an independent copy per episode; a plain callable is shared."""
    if policy is None:
        return [None] * episodes
    if hasattr(policy, "fresh"):
        return [policy.fresh() for _ in range(episodes)]
    if hasattr(policy, "reset"):
        rows = [copy.deepcopy(policy) for _ in range(episodes)]
        for row in rows:
            row.reset()
        return rows
    return [policy] * episodes


def summary(runs: dict[str, np.ndarray]) -> dict[str, float]:
    """Means over the episodes (the recovery time over the episodes without departure)."""
    ttr = runs["time_to_recover"]
    recovered = np.isfinite(ttr)
    return {
        "mean_return": float(runs["return"].mean()),
        "std_return": float(runs["return"].std()),
        "success_rate": float(runs["success"].mean()),
        "mean_effort": float(runs["effort"].mean()),
        "departures": int(sum(t is not None for t in runs["termination"])),
        "recovered": int(recovered.sum()),
        "mean_time_to_recover": float(ttr[recovered].mean()) if recovered.any() else None,
    }


def episodes_cli(doc: str, default: int, argv: list[str] | None = None, options=None):
    """(args, provenance) of a study script that flies ``--episodes`` evaluation episodes and
    stamps its results (``--allow-dirty``); ``doc``'s first line is its description;
    ``options(parser)`` adds the script's own."""
    import argparse

    from agents.study import ROOT
    from flexgym import provenance

    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=default)
    if options is not None:
        options(ap)
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    return args, provenance.start(ROOT, args.allow_dirty)


def fly_levels(env_id: str, controllers: dict, levels, episodes: int,
               first_seed: int = EVAL_SEED):  # fmt: skip
    """Every controller at every level: {level: {name: summary}} and {level: {name: the
    per-episode returns}}, one line printed per flown cell (episodes from ``first_seed``)."""
    summaries: dict = {}
    returns: dict = {}
    for level in levels:
        summaries[level], returns[level] = {}, {}
        for name, policy in controllers.items():
            runs = fly_batch(env_id, policy, episodes, first_seed, difficulty=level)
            s = summaries[level][name] = summary(runs)
            returns[level][name] = runs["return"]
            print(f"{level} {name}: return {s['mean_return']:.1f}, success "
                  f"{s['success_rate']:.2f}, effort {s['mean_effort']:.4f}",
                  flush=True)  # fmt: skip
    return summaries, returns
