"""Stable-Baselines3's VecEnv over a flexgym native (batched) Gymnasium vector env.

``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", aero="reduced")`` steps
N aircraft in one compiled call (flexgym/envs/vector.py), but it is a Gymnasium ``VectorEnv``
with next-step autoreset, and SB3 trains on its own ``VecEnv`` API with same-step autoreset: a
finished sub-env is reset in the step that ends it, its last observation goes to
``info["terminal_observation"]``, and ``info["TimeLimit.truncated"]`` (in every step's info)
says whether the time limit ended it. :class:`BatchedVecEnv` does that translation, with a
masked reset of the finished sub-envs (the native env's ``options["reset_mask"]``), so an SB3
algorithm sees exactly what it would see from a ``DummyVecEnv`` of the same single envs, info
dicts included (tests/test_agents.py). It takes flexgym's sub-env info dicts as they are
(``step_lists``/``reset_lists``) rather than Gymnasium's stacked arrays, which it would only
split again: stacking and splitting took a fifth of a 36-env step
(benchmarks/bench_training.py).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn


class BatchedVecEnv(VecEnv):
    """SB3 ``VecEnv`` view of a flexgym native vector env (same-step autoreset)."""

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._seeds: list[int | None] = [None] * self.num_envs
        self._actions: np.ndarray | None = None
        # flexgym's native env (not wrapped) hands over one info dict per sub-env
        self._lists = hasattr(venv, "step_lists") and venv is venv.unwrapped

    def reset(self) -> np.ndarray:
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._seeds = [None] * self.num_envs  # SB3: a seed applies to the next reset only
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._lists:  # the sub-envs' own info dicts, not stacked and split again
            obs, rewards, terminated, truncated, infos = self.venv.step_lists(self._actions)
        else:
            obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
            infos = _split_infos(info, self.num_envs)
        done = terminated | truncated
        for i, info in enumerate(infos):  # every step, as DummyVecEnv sets it
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if done.any():
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = obs[i].copy()
            reset = self.venv.reset_lists if self._lists else self.venv.reset
            fresh, _ = reset(options={"reset_mask": done})
            obs = np.where(done[:, None], fresh, obs)
        return obs, rewards.astype(np.float32), done, infos

    def seed(self, seed: int | None = None) -> list[int | None]:
        self._seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        return self._seeds

    def close(self) -> None:
        self.venv.close()

    # ---- attribute access: the sub-envs are the native env's task objects ---------------------
    def _envs(self, indices) -> list:
        envs = self.venv.unwrapped.envs
        return [envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._envs(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for env in self._envs(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(env, method_name)(*args, **kwargs) for env in self._envs(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._envs(indices)]  # the task objects themselves, unwrapped


def _split_infos(info: dict, n: int) -> list[dict]:
    """Gymnasium's dict of arrays (with ``_key`` masks) as SB3's list of per-env dicts."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get(f"_{key}", np.ones(n, bool))
        if isinstance(value, dict):
            for i, sub in enumerate(_split_infos(value, n)):
                if mask[i]:
                    out[i][key] = sub
            continue
        for i in np.flatnonzero(mask):
            out[i][key] = value[i]
    return out
