"""End-to-end PPO training throughput on the v1 roll task, and where the time goes.

PPO (Stable-Baselines3) trains on ``flexgym/RollRecovery-v1`` at ``modal-reduced`` (modal
structure, reduced aerodynamics) with the shipped whole-range settings
(agents/hyperparams/v1-range/ppo.yml: every level, the nine training aircraft, 36 sub-envs x
128 steps, batch 256, 10 epochs, MLP 64x64) through the native batched vector env
(:class:`agents.vec_adapter.BatchedVecEnv`). Per configuration: env steps per second of the
whole ``learn`` call, and its shares: the vector env's ``step`` (simulation and the tasks'
Python), PPO's gradient updates (``PPO.train``), and the rest (rollout collection: policy
forward passes, the buffer, VecNormalize, VecMonitor). Also the vector env alone (random
actions, no learner) at each sub-env count: the bound the learner's share leaves.

Rows: the info path of before (Gymnasium's stacked arrays, split again into SB3's dicts) against
the sub-envs' own dicts, and torch threads 1 and 2, at the shipped 36 sub-envs; then the sub-env
count (72, 144; n_steps scaled to keep 4608 samples an update, so the updates cost the same).
Each row's median over the rounds is reported, with every round's rate.

Writes benchmarks/results/training.json. Run:
``python benchmarks/bench_training.py [--steps 36864] [--repeats 3]`` (about 3 minutes a round; the
machine must be otherwise idle for the numbers to mean anything: the load average is recorded).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

import numpy as np  # noqa: E402

import flexgym  # noqa: E402, F401
from flexgym import provenance  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "training.json"
ENV_ID = "flexgym/RollRecovery-v1"
CONFIG = Path(__file__).resolve().parents[1] / "agents" / "hyperparams" / "v1-range" / "ppo.yml"
SAMPLES_PER_UPDATE = 4608  # the shipped 36 x 128
TARGET = 5000


def native_env(n_envs: int, stacked: bool = False):
    import gymnasium as gym

    from agents.fidelities import fidelity_kwargs
    from agents.train import load_hyperparams, parse_hyperparams
    from agents.vec_adapter import BatchedVecEnv

    hp = parse_hyperparams(load_hyperparams("ppo", ENV_ID, CONFIG))
    kwargs = {**fidelity_kwargs("modal-reduced"), **hp["env_kwargs"]}
    venv = BatchedVecEnv(gym.make_vec(ENV_ID, num_envs=n_envs,
                                      vectorization_mode="vector_entry_point", **kwargs))
    venv._lists = not stacked  # stacked: Gymnasium's info arrays, split again (the old path)
    return venv, hp


def env_alone(n_envs: int, stacked: bool = False, vector_steps: int = 300) -> float:
    """Env steps/s of the vector env alone under uniform random actions (its resets included)."""
    venv, _ = native_env(n_envs, stacked)
    venv.seed(0)
    venv.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (vector_steps + 30, n_envs, 3))
    for a in actions[:30]:  # warm-up
        venv.step_async(a)
        venv.step_wait()
    t0 = time.perf_counter()
    for a in actions[30:]:
        venv.step_async(a)
        venv.step_wait()
    rate = vector_steps * n_envs / (time.perf_counter() - t0)
    venv.close()
    return rate


def _timed(function, timers: dict, key: str):
    """``function`` that adds its wall time to ``timers[key]``."""

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            timers[key] += time.perf_counter() - t0

    return timed


def measure(n_envs: int, torch_threads: int, steps: int, stacked: bool = False) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(torch_threads)
    venv, hp = native_env(n_envs, stacked)
    timers = {"env": 0.0, "train": 0.0}
    venv.step_wait = _timed(venv.step_wait, timers, "env")
    env = VecNormalize(VecMonitor(venv), **hp["normalize"])
    algo = dict(hp["algo_kwargs"], n_steps=SAMPLES_PER_UPDATE // n_envs)
    model = PPO(hp["policy"], env, seed=0, verbose=0, device="cpu", **algo)
    model.train = _timed(model.train, timers, "train")
    model.learn(SAMPLES_PER_UPDATE)  # warm-up: kernels, first update
    timers.update(env=0.0, train=0.0)
    start = model.num_timesteps
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    done = int(model.num_timesteps - start)  # learn runs whole rollouts
    env.close()
    return {
        "n_envs": n_envs,
        "n_steps_per_env": algo["n_steps"],
        "torch_threads": torch_threads,
        "infos": "stacked and split" if stacked else "per sub-env",
        "env_steps": done,
        "wall_s": wall,
        "env_steps_per_s": done / wall,
        "share_env_step": timers["env"] / wall,
        "share_ppo_update": timers["train"] / wall,
        "share_rollout_rest": 1.0 - (timers["env"] + timers["train"]) / wall,
    }


#: (sub-envs, torch threads, infos stacked and split) of each row
ROWS = ((36, 1, True), (36, 1, False), (36, 2, False), (72, 1, False), (144, 1, False))
ALONE = ((36, True), (36, False), (72, False), (144, False))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8 * SAMPLES_PER_UPDATE)
    ap.add_argument("--repeats", type=int, default=3,
                    help="rounds over all rows, interleaved (the shared cores' speed drifts)")
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(Path(__file__).resolve().parents[1], args.allow_dirty)
    runs: dict[tuple, list[dict]] = {row: [] for row in ROWS}
    alone: dict[tuple, list[float]] = {row: [] for row in ALONE}
    for k in range(args.repeats):
        for n, threads, stacked in ROWS:
            row = measure(n, threads, args.steps, stacked)
            runs[(n, threads, stacked)].append(row)
            print(f"round {k}: N = {n:4d}, torch threads {threads}, infos {row['infos']}: "
                  f"{row['env_steps_per_s']:6.0f} env steps/s (env step "
                  f"{100 * row['share_env_step']:4.1f} %, PPO update "
                  f"{100 * row['share_ppo_update']:4.1f} %)", flush=True)  # fmt: skip
        for n, stacked in ALONE:
            alone[(n, stacked)].append(env_alone(n, stacked))
            print(f"round {k}: N = {n:4d}, the vector env alone{' (stacked)' if stacked else ''}:"
                  f" {alone[(n, stacked)][-1]:6.0f} env steps/s", flush=True)  # fmt: skip

    def median_row(rows: list[dict]) -> dict:
        rates = [r["env_steps_per_s"] for r in rows]
        mid = sorted(rows, key=lambda r: r["env_steps_per_s"])[len(rows) // 2]
        return {**mid, "env_steps_per_s_rounds": rates}

    table = [median_row(rows) for rows in runs.values()]
    env_only = [{"n_envs": n, "infos": "stacked and split" if stacked else "per sub-env",
                 "env_steps_per_s": float(np.median(v)), "rounds": v}
                for (n, stacked), v in alone.items()]  # fmt: skip
    OUT.parent.mkdir(parents=True, exist_ok=True)
    prov.write_json(OUT, {"env_id": ENV_ID, "fidelity": "modal-reduced", "algorithm": "PPO",
                          "config": str(CONFIG.relative_to(CONFIG.parents[3])),
                          "target_env_steps_per_s": TARGET, "repeats": args.repeats,
                          "runs": table, "env_alone": env_only,
                          "shipped": table[1]})  # fmt: skip
    for r in table:
        print(f"median: N = {r['n_envs']:4d}, torch threads {r['torch_threads']}, infos "
              f"{r['infos']}: {r['env_steps_per_s']:6.0f} env steps/s")  # fmt: skip
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
