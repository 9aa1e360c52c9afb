"""Train one SB3 agent on a flexgym task from an RL-Zoo-format hyperparameter file.

    python -m agents.train --algo ppo --env flexgym/RollRecovery-v0 --fidelity modal-linear \
        --seed 0 --out agents/trained/flexgym-RollRecovery-v0/ppo-modal-linear-seed0

The yml entry (``agents/hyperparams/<algo>.yml``, key = env id) is read as RL Zoo reads it:
``n_envs``, ``n_timesteps``, ``policy``, ``normalize`` (bool or a dict string for VecNormalize),
``env_wrapper`` (a dotted class path or a list of them), ``frame_stack`` (the last k
observations, stacked by VecFrameStack over the normalized ones, as RL Zoo does: a policy with
memory), ``env_kwargs`` and ``policy_kwargs`` (dict strings) and the rest passed to the
algorithm; ``lin_<x>`` values become linear
schedules. Every env is wrapped in a Monitor recording the task metrics (``INFO_KEYWORDS``); a
ValidationCallback scores the deterministic policy on fixed validation episodes during training
and keeps the best checkpoint in ``best/``. Written to ``--out``: ``model.zip``,
``vecnormalize.pkl``, ``config.json`` (the exact configuration, wall time, steps/s),
``monitor.csv`` files, ``evaluations.npz``, ``learning_curve.csv`` and ``learning_curve.png``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.fidelities import INFO_KEYWORDS, fidelity_kwargs
from flexgym import provenance

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"
ALGOS = ("ppo", "sac")


#: validation episodes (checkpoint selection) use seeds VALIDATION_SEED + k, the same at every
#: evaluation of every run; training sub-envs start from seeds seed + i (i < n_envs, seed < 100)
#: and the evaluation (agents.study.EVAL_SEED) from 1000 + k
VALIDATION_SEED = 10_000
#: the folder of a run holding its validation-selected checkpoint (best_model.zip and the
#: VecNormalize statistics it was validated with)
BEST = "best"


def _validation_classes():
    """ValidationCallback and SaveNormalization (built on first use: SB3 imports torch)."""
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class ValidationCallback(EvalCallback):
        """EvalCallback scoring every checkpoint on the same validation episodes: the eval env
        is re-seeded with ``validation_seed`` before each evaluation."""

        def __init__(self, eval_env, validation_seed: int, **kwargs) -> None:
            super().__init__(eval_env, **kwargs)
            self.validation_seed = int(validation_seed)
            self.best_step: int | None = None

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(self.validation_seed)
                best = self.best_mean_reward
                keep = super()._on_step()
                if self.best_mean_reward > best:
                    self.best_step = int(self.num_timesteps)
                return keep
            return super()._on_step()

        def selection(self) -> dict:
            """What was selected: the step and mean validation return of the best checkpoint."""
            last = self.validation_seed + self.n_eval_episodes - 1
            return {"seeds": [self.validation_seed, last],
                    "episodes": self.n_eval_episodes, "best_step": self.best_step,
                    "best_mean_return": float(self.best_mean_reward)}  # fmt: skip

    class SaveNormalization(BaseCallback):
        """On a new best checkpoint: save the VecNormalize statistics it was validated with."""

        def __init__(self, path: Path) -> None:
            super().__init__()
            self.path = Path(path)

        def _on_step(self) -> bool:
            norm = self.model.get_vec_normalize_env()
            if norm is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                norm.save(str(self.path))
            return True

    class Relay(BaseCallback):
        """After each validation: hand (steps, mean return) to a function; False stops."""

        def __init__(self, function: Callable[[int, float], bool]) -> None:
            super().__init__()
            self.function = function

        def _on_step(self) -> bool:
            return bool(self.function(int(self.num_timesteps), float(self.parent.last_mean_reward)))

    return ValidationCallback, SaveNormalization, Relay


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The yml entry of ``env_id`` in ``<algo>.yml`` (or ``path``), unparsed."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    path = Path(path) if path else HYPERPARAMS / f"{algo}.yml"
    with open(path) as f:
        table = yaml.safe_load(f)
    if env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(table)}")
    return dict(table[env_id])


def _linear_schedule(initial: float):
    return lambda progress_remaining: progress_remaining * initial


def _import(dotted: str):
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def parse_hyperparams(raw: dict[str, Any]) -> dict[str, Any]:
    """Split an RL Zoo entry into (env settings, algorithm kwargs) the way rl_zoo3 does."""
    hp = dict(raw)
    out: dict[str, Any] = {
        # flexgym's own key (not RL Zoo's): step the n_envs aircraft through the native
        # batched vector env (agents.vec_adapter.BatchedVecEnv) instead of a DummyVecEnv
        "native_vec_env": bool(hp.pop("native_vec_env", False)),
        "n_envs": int(hp.pop("n_envs", 1)),
        "n_timesteps": int(float(hp.pop("n_timesteps"))),
        "policy": hp.pop("policy", "MlpPolicy"),
        # RL Zoo's env_kwargs (a dict, or a dict literal as a string); the command line's
        # --env-kwargs go over them
        "env_kwargs": _literal(hp.pop("env_kwargs", {})),
        # RL Zoo's frame_stack: the policy sees the last k (normalized) observations
        "frame_stack": int(hp.pop("frame_stack", 1)),
    }
    if out["frame_stack"] < 1:
        raise ValueError(f"frame_stack must be a positive integer, got {out['frame_stack']}")
    normalize = hp.pop("normalize", False)
    if isinstance(normalize, str):
        normalize = eval(normalize, {})  # RL Zoo's convention: a dict literal as a string
    out["normalize"] = normalize
    wrapper = hp.pop("env_wrapper", None)
    out["env_wrapper"] = [wrapper] if isinstance(wrapper, str) else list(wrapper or [])
    if "policy_kwargs" in hp and isinstance(hp["policy_kwargs"], str):
        import torch.nn as nn

        hp["policy_kwargs"] = eval(hp["policy_kwargs"], {"nn": nn, "dict": dict})
    for key in ("learning_rate", "clip_range"):
        value = hp.get(key)
        if isinstance(value, str) and value.startswith("lin_"):
            hp[key] = _linear_schedule(float(value[4:]))
    for key in ("buffer_size", "batch_size", "n_steps", "learning_starts", "train_freq"):
        if key in hp and isinstance(hp[key], float):
            hp[key] = int(hp[key])
    out["algo_kwargs"] = hp
    return out


def _literal(value):
    return eval(value, {"dict": dict}) if isinstance(value, str) else dict(value)


def make_env_factory(
    env_id: str, env_kwargs: dict[str, Any], wrappers: list[str], monitor_file: str | None
):
    """A thunk building one Monitor-wrapped env (SB3's make_vec_env takes a callable)."""

    def build():
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        import flexgym  # noqa: F401  (registers the ids)

        env = gym.make(env_id, **env_kwargs)
        env = Monitor(env, monitor_file, info_keywords=INFO_KEYWORDS.get(env_id, ()))
        for dotted in wrappers:
            env = _import(dotted)(env)
        return env

    return build


def make_vec(
    env_id: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict[str, Any],
    wrappers: list[str],
    monitor_dir: Path | None,
    normalize,
    training: bool = True,
    native: bool = False,
    vec_monitor: bool = False,
    frame_stack: int = 1,
):
    """DummyVecEnv of ``n_envs`` seeded envs (one process: the machine's cores are shared), or
    with ``native`` the task's batched vector env through BatchedVecEnv and a VecMonitor,
    wrapped in VecNormalize when ``normalize`` asks for it and then in VecFrameStack when
    ``frame_stack`` > 1 (RL Zoo's order: the statistics are those of one observation)."""
    from stable_baselines3.common.vec_env import (
        DummyVecEnv,
        VecFrameStack,
        VecMonitor,
        VecNormalize,
    )

    if native:
        import gymnasium as gym

        from agents.vec_adapter import BatchedVecEnv

        if wrappers:
            raise ValueError(f"native_vec_env takes no env_wrapper, got {wrappers}")
        file = str(monitor_dir / "0") if monitor_dir is not None else None
        venv = BatchedVecEnv(gym.make_vec(env_id, num_envs=n_envs,
                                          vectorization_mode="vector_entry_point", **env_kwargs))
        venv = VecMonitor(venv, file, info_keywords=INFO_KEYWORDS.get(env_id, ()))  # fmt: skip
    else:
        thunks = []
        for rank in range(n_envs):
            file = str(monitor_dir / f"{rank}") if monitor_dir is not None else None
            thunks.append(make_env_factory(env_id, env_kwargs, wrappers, file))
        venv = DummyVecEnv(thunks)
        if vec_monitor:  # the wrapper chain of a native training env (SB3 syncs VecNormalize
            venv = VecMonitor(venv)  # statistics by walking both chains in step)
    venv.seed(seed)
    if normalize:
        kwargs = normalize if isinstance(normalize, dict) else {}
        if not training:
            kwargs = {**kwargs, "norm_reward": False}
        venv = VecNormalize(venv, training=training, **kwargs)
    if frame_stack > 1:
        venv = VecFrameStack(venv, frame_stack)
    return venv


def train(
    algo: str,
    env_id: str,
    out: str | Path,
    seed: int = 0,
    fidelity: str = "modal-linear",
    n_timesteps: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    n_evaluations: int = 20,
    eval_episodes: int = 10,
    hyperparams_file: str | Path | None = None,
    tensorboard: str | None = None,
    hyperparams: dict[str, Any] | None = None,
    after_validation: Callable[[int, float], bool] | None = None,
) -> dict[str, Any]:
    """Train and save one agent; returns the config written to ``out/config.json``.

    ``hyperparams``: an RL Zoo entry given directly (instead of the file's); ``after_validation``
    is called with (env steps, mean validation return) after each validation and stops the
    run by returning False (the Optuna pruner of agents.tune)."""
    import stable_baselines3 as sb3
    import torch

    ValidationCallback, SaveNormalization, Relay = _validation_classes()
    torch.set_num_threads(1)  # one core per run: the machine is shared
    stamp = provenance.commit_stamp(Path(__file__).resolve().parents[1])  # before writing
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    raw = dict(hyperparams) if hyperparams is not None else load_hyperparams(algo, env_id,
                                                                             hyperparams_file)
    hp = parse_hyperparams(raw)
    steps = int(n_timesteps) if n_timesteps is not None else hp["n_timesteps"]
    kwargs = {**fidelity_kwargs(fidelity), **hp["env_kwargs"], **(env_kwargs or {})}
    venv = make_vec(env_id, hp["n_envs"], seed, kwargs, hp["env_wrapper"], out, hp["normalize"],
                    native=hp["native_vec_env"], frame_stack=hp["frame_stack"])  # fmt: skip
    # the validation episodes: the same seeds at every evaluation (one sub-env per episode
    # through the native env, so episode k always has seed VALIDATION_SEED + k)
    eval_env = make_vec(
        env_id, eval_episodes if hp["native_vec_env"] else 1, VALIDATION_SEED, kwargs,
        hp["env_wrapper"], None, hp["normalize"], training=False, native=hp["native_vec_env"],
        frame_stack=hp["frame_stack"],
    )
    freq = max(1, steps // (n_evaluations * hp["n_envs"]))
    callback = ValidationCallback(
        eval_env,
        validation_seed=VALIDATION_SEED,
        n_eval_episodes=eval_episodes,
        eval_freq=freq,
        log_path=str(out),
        best_model_save_path=str(out / BEST),
        callback_on_new_best=SaveNormalization(out / BEST / "vecnormalize.pkl"),
        callback_after_eval=Relay(after_validation) if after_validation else None,
        deterministic=True,
        verbose=0,
    )
    cls = getattr(sb3, algo.upper())
    model = cls(
        hp["policy"],
        venv,
        seed=seed,
        verbose=0,
        device="cpu",
        tensorboard_log=tensorboard,
        **hp["algo_kwargs"],
    )
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=callback)
    wall = time.perf_counter() - start
    model.save(out / "model.zip")
    if hp["normalize"]:  # the VecNormalize under any VecFrameStack
        model.get_vec_normalize_env().save(str(out / "vecnormalize.pkl"))
    config = {
        "algo": algo,
        "env_id": env_id,
        "fidelity": fidelity,
        "env_kwargs": kwargs,
        "seed": seed,
        "hyperparams": raw,
        "n_timesteps": steps,
        "timesteps_done": int(model.num_timesteps),
        "wall_time_s": round(wall, 1),
        "steps_per_s": round(model.num_timesteps / wall, 1),
        "eval": {"n_evaluations": n_evaluations, "episodes": eval_episodes,
                 "seed": VALIDATION_SEED},  # fmt: skip
        "validation": callback.selection(),
        "versions": _versions(),
        "machine": platform.node(),
        **stamp,
    }
    (out / "config.json").write_text(json.dumps(config, indent=1, default=str))
    venv.close()
    eval_env.close()
    from agents.curves import write_learning_curve

    write_learning_curve(out, title=f"{algo.upper()} {env_id} {fidelity} seed {seed}")
    return config


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "numpy": np.__version__,
    }


def _parse_kv(items: list[str]) -> dict[str, Any]:
    """RL Zoo's ``key:value`` syntax, values as Python literals (``aero:"'linear'"``)."""
    import ast

    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep:
            raise ValueError(f"env kwarg must be key:value, got {item!r}")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--algo", choices=ALGOS, required=True)
    p.add_argument("--env", required=True)
    p.add_argument("--fidelity", default="modal-linear")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="several seeds: one run each in OUT/<algo>-<fidelity>-seed<k> (with --scheduler, "
        "in parallel over Dask)",
    )
    p.add_argument("--out", required=True)
    p.add_argument("-n", "--n-timesteps", type=int, default=None)
    p.add_argument("--env-kwargs", nargs="*", default=[])
    p.add_argument("--n-evaluations", type=int, default=20,
                   help="validations during training (checkpoint selection)")
    p.add_argument("--eval-episodes", type=int, default=10,
                   help=f"validation episodes per evaluation, seeds {VALIDATION_SEED} + k")
    p.add_argument("--conf-file", default=None)
    p.add_argument("--tensorboard-log", default=None)
    p.add_argument(
        "--scheduler", default=None, help="'local' or a Dask scheduler address (agents/scale_out)"
    )
    p.add_argument("--workers", type=int, default=2, help="local cluster processes (default 2)")
    a = p.parse_args(argv)
    options = dict(
        fidelity=a.fidelity,
        n_timesteps=a.n_timesteps,
        env_kwargs=_parse_kv(a.env_kwargs),
        n_evaluations=a.n_evaluations,
        eval_episodes=a.eval_episodes,
        hyperparams_file=a.conf_file,
        tensorboard=a.tensorboard_log,
    )
    if a.seeds is None:
        calls = [((a.algo, a.env, a.out), {"seed": a.seed, **options})]
    else:
        out = Path(a.out)
        calls = [
            ((a.algo, a.env, out / f"{a.algo}-{a.fidelity}-seed{k}"), {"seed": k, **options})
            for k in a.seeds
        ]
    if a.scheduler:
        from agents.scale_out import cluster, map_tasks

        with cluster(a.scheduler, a.workers) as client:
            configs = map_tasks(client, train, calls, desc="training runs")
    else:
        configs = [train(*args, **kwargs) for args, kwargs in calls]
    keys = ("algo", "env_id", "seed", "timesteps_done", "wall_time_s", "steps_per_s")
    for cfg in configs:
        print(json.dumps({k: cfg[k] for k in keys}))


if __name__ == "__main__":
    main()
