"""Gymnasium tasks over the flexible HALE (this folder is installed as ``flexgym.envs``).

``import flexgym`` registers them; ``gym.make("flexgym:flexgym/RollRecovery-v1")`` imports
flexgym itself. Ids, defaults and spaces: docs/envs.md. The v1 tasks fly the fast fidelity by
default (modal structure, reduced Eq. 14 aerodynamics; the truth is ``structure="nonlinear",
aero="nonlinear"``); the v0 ids keep the first release's defaults (nonlinear UVLM) and levels,
and Gymnasium warns that they are out of date. Each id also has a native vector env
(``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``, the batched Eq. 14
flight: flexgym/envs/vector.py, docs/linear_flight.md).
"""

from __future__ import annotations

import re

from gymnasium.envs.registration import register, registry


def vector_creator_name(env_id: str) -> str:
    """flexgym/GustLoadAlleviation-Turbulence-v1 -> gust_load_alleviation_turbulence_v1."""
    name, version = env_id.split("/")[1].replace("-", "").rsplit("v", 1)
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower() + f"_v{version}"


#: task name -> (entry point, max_episode_steps, versions)
TASKS = {
    "RollRecovery": ("flexgym.envs.roll_recovery:RollRecoveryEnv", 600, (0, 1)),
    "GustLoadAlleviation": (
        "flexgym.envs.gust_load_alleviation:GustLoadAlleviationEnv", 120, (0, 1)),
    "GustLoadAlleviation-Turbulence": (
        "flexgym.envs.gust_load_alleviation_turbulence:GustLoadAlleviationTurbulenceEnv", 200,
        (0, 1)),
    "BankTracking": ("flexgym.envs.bank_tracking:BankTrackingEnv", 800, (1,)),
}  # fmt: skip
#: what a version's id fixes in the env's arguments (v0: the first release's defaults)
VERSION_KWARGS = {0: {"version": 0, "aero": "nonlinear"}, 1: {"version": 1}}
#: the latest version of each task (what docs and examples use)
LATEST = {name: f"flexgym/{name}-v{max(v)}" for name, (_, _, v) in TASKS.items()}

#: id -> (entry point, max_episode_steps)
ENV_IDS = {f"flexgym/{name}-v{v}": (entry, steps)
           for name, (entry, steps, versions) in TASKS.items() for v in versions}  # fmt: skip
#: id -> its registration kwargs
ENV_KWARGS = {f"flexgym/{name}-v{v}": VERSION_KWARGS[v]
              for name, (_, _, versions) in TASKS.items() for v in versions}  # fmt: skip
#: id -> the native (batched) vector env's creator
VECTOR_ENTRY_POINTS = {env_id: f"flexgym.envs.vector:{vector_creator_name(env_id)}"
                       for env_id in ENV_IDS}  # fmt: skip


def register_envs() -> None:
    """Register every flexgym task with Gymnasium (idempotent)."""
    for env_id, (entry_point, steps) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=steps,
                     kwargs=dict(ENV_KWARGS[env_id]),
                     vector_entry_point=VECTOR_ENTRY_POINTS[env_id])  # fmt: skip


register_envs()
