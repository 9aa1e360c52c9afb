"""Task versions: v1 (fast fidelity by default, the map-placed levels) beside the deprecated v0.

References: the documented defaults and level tables (docs/envs.md); Gymnasium's own
out-of-date warning for an older version of an id.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from flexgym.envs import ENV_IDS, LATEST
from flexgym.envs.roll_recovery import STARTS, STARTS_V1

import flexgym  # noqa: F401  (registers the ids)
from agents.classical import ROLL_ID
from agents.policies import classical_policy

SMALL = {"structure": "modal", "aero": "linear", "n_elements_semispan": 4}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("versions")


def test_every_task_has_a_v1_and_only_the_old_ones_a_v0():
    assert set(LATEST.values()) <= set(ENV_IDS)
    assert all(i.endswith("-v1") for i in LATEST.values())
    assert {i for i in ENV_IDS if i.endswith("-v0")} == {
        "flexgym/RollRecovery-v0", "flexgym/GustLoadAlleviation-v0",
        "flexgym/GustLoadAlleviation-Turbulence-v0"}  # fmt: skip


def test_v1_defaults_to_the_fast_fidelity_and_v0_to_the_nonlinear_uvlm(cache):
    v1 = gym.make("flexgym/RollRecovery-v1", n_elements_semispan=4, cache_dir=cache)
    assert (v1.unwrapped.structure, v1.unwrapped.aero, v1.unwrapped.version) == (
        "modal", "reduced", 1)  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        v0 = gym.make("flexgym/RollRecovery-v0", n_elements_semispan=4, cache_dir=cache)
    assert any("out of date" in str(w.message) for w in caught)
    assert (v0.unwrapped.aero, v0.unwrapped.version) == ("nonlinear", 0)


@pytest.mark.parametrize("env_id, table", [("flexgym/RollRecovery-v1", STARTS_V1),
                                           ("flexgym/RollRecovery-v0", STARTS)])  # fmt: skip
def test_each_version_draws_its_own_levels(cache, env_id, table):
    env = gym.make(env_id, difficulty="medium", cache_dir=cache, **SMALL)
    lo, hi = table["medium"]["bank"]
    banks = [abs(env.reset(seed=s)[1]["roll_deg"]) for s in range(12)]
    assert all(lo - 1e-9 <= b <= hi + 1e-9 for b in banks), banks


def test_v1_success_needs_the_wings_level_by_10_s(cache):
    """The open loop rolls back by itself in about 20 s: a v0 success (level for the last 2 s)
    but not a v1 one; the LQR levels the wings in a few seconds: both."""
    lqr = classical_policy(ROLL_ID, "lqr")
    options = {"roll_deg": 15.0, "sideslip_deg": 0.0, "rates_deg": (0.0, 0.0, 0.0)}
    outcome = {}
    for env_id in ("flexgym/RollRecovery-v1", "flexgym/RollRecovery-v0"):
        env = gym.make(env_id, cache_dir=cache, **SMALL)
        for name, law in (("open", lambda o: np.zeros(3, np.float32)), ("lqr", lqr)):
            obs, _ = env.reset(seed=0, options=options)
            done = False
            while not done:
                obs, _, term, trunc, info = env.step(law(obs))
                done = term or trunc
            outcome[env_id[-2:], name] = info["is_success"]
    assert outcome == {("v1", "open"): False, ("v1", "lqr"): True,
                       ("v0", "open"): True, ("v0", "lqr"): True}, outcome  # fmt: skip


def test_a_version_or_level_outside_the_tables_is_refused_by_name(cache):
    with pytest.raises(ValueError, match="version must be one of \\[0, 1\\]"):
        gym.make("flexgym/RollRecovery-v1", version=2, cache_dir=cache, **SMALL)
    with pytest.raises(ValueError, match="difficulty must be one of .* RollRecoveryEnv-v1"):
        gym.make("flexgym/RollRecovery-v1", difficulty="extreme", cache_dir=cache, **SMALL)
    with pytest.raises(ValueError, match="version must be one of \\[1\\]"):
        gym.make("flexgym/BankTracking-v1", version=0, cache_dir=cache, **SMALL)
    assert math.isfinite(STARTS_V1["hard"]["recover_within"])
