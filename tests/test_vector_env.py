"""The native (batched) vector env of the flexgym tasks against N single envs.

Reference: Gymnasium's SyncVectorEnv (``vectorization_mode="sync"``) over N single envs made by
gym.make with the same arguments, seeds and actions; it runs each task's code on its own
LinearAeroSimulation, the batched env on members of one BatchedFlight. Both must give the same
observations, rewards, terminations, truncations and infos step for step, across time-limit
truncations, departures and the NEXT_STEP autoresets that follow them (tolerance 1e-12 relative;
measured 0: the members run the single flight's own compiled step).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from flexgym.envs.base import FlightLimits
from gymnasium.vector import AutoresetMode

import flexgym  # noqa: F401  (registers the ids)

N = 3
KW = {"structure": "modal", "aero": "linear", "n_elements_semispan": 4, "sigma": 1.5}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("vector_env")


def _same(a, b, what):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (what, a.shape, b.shape)
    if a.dtype == object or b.dtype == object:
        assert a.tolist() == b.tolist(), (what, a, b)
    else:
        np.testing.assert_allclose(a.astype(float), b.astype(float), rtol=1e-12, atol=1e-12,
                                   err_msg=what)  # fmt: skip


def _same_info(a: dict, b: dict, where: str):
    assert set(a) == set(b), (where, set(a) ^ set(b))
    for k in b:
        if isinstance(b[k], dict):
            _same_info(a[k], b[k], f"{where}/{k}")
        else:
            _same(a[k], b[k], f"{where}/{k}")


@pytest.mark.parametrize(
    "env_id, extra",
    [
        # a bank limit inside the starts (10-20 deg): some members depart, then autoreset
        ("flexgym/RollRecovery-v0", {"limits": FlightLimits(bank=math.radians(15.0))}),
        ("flexgym/GustLoadAlleviation-v0", {}),
        # the turbulence reaches the aircraft at step 7 of 12 (the native env once flew another
        # record there: it drew it for max_episode_steps, the single env for the default length)
        ("flexgym/GustLoadAlleviation-Turbulence-v0", {}),
        ("flexgym/RollRecovery-v0",
         {"limits": FlightLimits(bank=math.radians(15.0)), "turbulence": 1.0,
          "gust_preview": True}),
        # the maneuver task: commands drawn per sub-env; random actions reach a 0.5 deg bank limit
        # in some of the 12-step episodes (a 1 deg one in none)
        ("flexgym/BankTracking-v1",
         {"limits": FlightLimits(bank=math.radians(0.5)), "turbulence": 1.0}),
    ],
)
def test_vector_env_equals_sync_vector_env_step_for_step(cache, env_id, extra):
    kw = dict(KW, cache_dir=cache, difficulty="medium", max_episode_steps=12, **extra)
    batched = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec(env_id, num_envs=N, vectorization_mode="sync", **kw)
    assert batched.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs_b, info_b = batched.reset(seed=7)
    obs_s, info_s = sync.reset(seed=7)
    _same(obs_b, obs_s, "reset obs")
    _same_info(info_b, info_s, "reset")
    drawn = {"flexgym/RollRecovery-v0": lambda: obs_b[:, 0],
             "flexgym/GustLoadAlleviation-v0": lambda: info_b["gust_length"],
             "flexgym/GustLoadAlleviation-Turbulence-v0": lambda: info_b["turbulence_seed"],
             "flexgym/BankTracking-v1": lambda: obs_b[:, 17]}  # the first commanded bank
    start = drawn[env_id]()
    assert np.ptp(start) > 0  # each sub-env drew its own start (bank, gust) from its own seed
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for k in range(30):
        a = rng.uniform(-1, 1, batched.action_space.shape).astype(np.float32)
        rb, rs = batched.step(a), sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), rb[:4], rs[:4]):
            _same(x, y, f"step {k} {name}")
        _same_info(rb[4], rs[4], f"step {k}")
        ends["terminated"] += int(rb[2].sum())
        ends["truncated"] += int(rb[3].sum())
    assert ends["truncated"] > 0, ends  # time limit and its autoreset covered
    if "RollRecovery" in env_id or "BankTracking" in env_id:
        assert ends["terminated"] > 0, ends  # departures and their autoreset covered
    # a masked reset of one sub-env
    mask = np.array([False, True, False])
    _same(batched.reset(seed=3, options={"reset_mask": mask})[0],
          sync.reset(seed=3, options={"reset_mask": mask.copy()})[0], "masked reset")  # fmt: skip
    batched.close()
    sync.close()


def test_vector_env_refuses_the_nonlinear_aero_and_names_the_alternative(cache):
    with pytest.raises(ValueError, match='vectorization_mode="sync"'):
        gym.make_vec("flexgym/RollRecovery-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     structure="modal", aero="nonlinear", cache_dir=cache)  # fmt: skip


def test_vector_env_checks_actions_before_stepping(cache):
    env = gym.make_vec("flexgym/RollRecovery-v0", num_envs=2,
                       vectorization_mode="vector_entry_point", cache_dir=cache, **KW)  # fmt: skip
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(np.zeros((3, 3), np.float32))
    bad = np.zeros((2, 3), np.float32)
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        env.step(bad)
    assert all(e.steps == 0 for e in env.unwrapped.envs)  # nothing moved


def test_vector_env_step_before_reset_is_refused(cache):
    env = gym.make_vec("flexgym/RollRecovery-v0", num_envs=2,
                       vectorization_mode="vector_entry_point", cache_dir=cache, **KW)  # fmt: skip
    with pytest.raises(gym.error.ResetNeeded, match=r"step\(\) before reset\(\)"):
        env.step(np.zeros((2, 3), np.float32))


def test_a_non_finite_member_ends_its_episode_as_a_solver_failure(cache):
    """The sub-envs take the batch's rows without checking them again (the batch reports a
    non-finite row as a failure): a member whose state turns NaN ends its episode with
    termination "solver_failure" and the error in its info, the other sub-envs fly on, and
    nothing raises into the caller."""
    kw = dict(KW, cache_dir=cache, difficulty="medium")
    env = gym.make_vec("flexgym/RollRecovery-v1", num_envs=N,
                       vectorization_mode="vector_entry_point", **kw)  # fmt: skip
    env.reset(seed=0)
    # a NaN position: the dynamics do not read it (no convergence failure), the row does
    env.unwrapped.batches[0].position[1] = np.nan  # member 1 of the one batch = sub-env 1
    obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert terminated.tolist() == [False, True, False]
    assert info["termination"][1] == "solver_failure"
    assert "non-finite" in info["error"][1] and info["_error"].tolist() == [False, True, False]
    assert np.isfinite(obs).all() and np.isfinite(reward).all()
    env.close()
