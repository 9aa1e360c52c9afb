"""End-to-end PPO training throughput through the native vector env, and where the time goes.

PPO (Stable-Baselines3, MLP 64x64, the RollRecovery hyperparameters of
agents/hyperparams/reduced/ppo.yml except the rollout size) trains on
``flexgym/RollRecovery-v0`` at ``modal-reduced`` (modal structure, reduced aerodynamics, the
reference mesh) through :class:`agents.vec_adapter.BatchedVecEnv`: N aircraft stepped in one
compiled call. Reported per N: env steps per second of the whole ``learn`` call, and the share
of it spent in the vector env's ``step`` (simulation, the tasks' Python, the masked resets)
against the rest (SB3's rollout collection, the policy forward passes and the gradient updates).

Writes benchmarks/results/training.json. Run:
``python benchmarks/bench_training.py [--envs 16 64 256] [--steps 32768]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

import gymnasium as gym  # noqa: E402

import flexgym  # noqa: E402, F401
from flexgym import provenance  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "training.json"
ENV_ID = "flexgym/RollRecovery-v0"


def measure(n_envs: int, steps: int, torch_threads: int) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.vec_adapter import BatchedVecEnv

    torch.set_num_threads(torch_threads)
    native = gym.make_vec(ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point",
                          structure="modal", aero="reduced")  # fmt: skip
    venv = BatchedVecEnv(native)
    in_env = [0.0]
    inner = venv.step_wait

    def timed():
        t0 = time.perf_counter()
        try:
            return inner()
        finally:
            in_env[0] += time.perf_counter() - t0

    venv.step_wait = timed
    env = VecNormalize(venv, norm_obs=True, norm_reward=True)
    n_steps = max(8, 4096 // n_envs)  # about 4k samples per update whatever N
    model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=256, n_epochs=10, gamma=0.99,
                gae_lambda=0.95, learning_rate=3e-4, clip_range=0.2, seed=0, verbose=0,
                policy_kwargs=dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64])),
                device="cpu")  # fmt: skip
    model.learn(n_steps * n_envs)  # warm-up: kernels, first update
    in_env[0] = 0.0
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    done = int(model.num_timesteps) - n_steps * n_envs  # learn runs whole rollouts
    env.close()
    return {
        "n_envs": n_envs,
        "n_steps_per_env": n_steps,
        "torch_threads": torch_threads,
        "env_steps": done,
        "wall_s": wall,
        "env_steps_per_s": done / wall,
        "share_in_env_step": in_env[0] / wall,
        "share_in_sb3": 1.0 - in_env[0] / wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, nargs="*", default=[16, 64, 256])
    ap.add_argument("--steps", type=int, default=32768)
    ap.add_argument("--torch-threads", type=int, default=1)
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(Path(__file__).resolve().parents[1], args.allow_dirty)
    rows = []
    for n in args.envs:
        row = measure(n, args.steps, args.torch_threads)
        rows.append(row)
        print(f"N = {n:4d}: {row['env_steps_per_s']:8.0f} env steps/s, "
              f"{100 * row['share_in_env_step']:4.1f} % in the env step", flush=True)  # fmt: skip
    OUT.parent.mkdir(parents=True, exist_ok=True)
    prov.write_json(OUT, {"env_id": ENV_ID, "fidelity": "modal-reduced", "algorithm": "PPO",
                          "target_env_steps_per_s": 5000, "runs": rows})  # fmt: skip
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
