"""Per-episode domain randomization (``randomize="train"`` / ``"test"``) of the flexgym tasks.

References: the documented variant tables (envs/base.py, docs/envs.md); level-flight mechanics for
the trims (lift = weight: a heavier payload needs more lift, so larger root bending moments; a
faster trim needs a smaller angle of attack); the variant is drawn from the env's np_random, so
a seed fixes it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from flexgym.envs.base import HELD_OUT_VARIANTS, NOMINAL, TRAINING_VARIANTS
from flexgym.envs.roll_recovery import STARTS_V1

import flexgym  # noqa: F401  (registers the ids)

KW = {"structure": "modal", "aero": "linear", "n_elements_semispan": 4}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("randomization")


@pytest.fixture(scope="module")
def train_env(cache):
    env = gym.make("flexgym/RollRecovery-v1", randomize="train", cache_dir=cache, **KW)
    yield env
    env.close()


def _params(v):
    return {"sigma": 1.5 * v.stiffness, "pdih": 0.25 + v.dihedral,
            "payload_mass": 50.0 * v.payload, "airspeed": 30.0 * v.airspeed}  # fmt: skip


def test_episodes_fly_the_documented_training_variants_drawn_by_the_seed(train_env):
    documented = [_params(v) for v in TRAINING_VARIANTS]
    seen = []
    for seed in range(30):
        _, info = train_env.reset(seed=seed)
        assert info["aircraft"] in documented
        seen.append(documented.index(info["aircraft"]))
        # the trim is the variant's own: the observed airspeed change is zero at the start
        u = train_env.unwrapped
        assert u.trim_outputs.airspeed == pytest.approx(info["aircraft"]["airspeed"], rel=1e-3)
    assert len(set(seen)) >= 7  # 30 draws from 9 variants
    _, a = train_env.reset(seed=11)
    train_env.reset(seed=12)
    _, b = train_env.reset(seed=11)
    assert a["aircraft"] == b["aircraft"]


def test_the_variants_trims_follow_level_flight_mechanics(train_env):
    u = train_env.unwrapped
    trims = {}
    for v in TRAINING_VARIANTS:
        u.use_variant(v)
        trims[v] = u.trim_outputs
    light, heavy = TRAINING_VARIANTS[5], TRAINING_VARIANTS[6]  # payload x 0.8, x 1.2
    assert light.payload < 1.0 < heavy.payload
    assert np.all(trims[heavy].root_bending > trims[NOMINAL].root_bending)
    assert np.all(trims[NOMINAL].root_bending > trims[light].root_bending)
    slow, fast = TRAINING_VARIANTS[7], TRAINING_VARIANTS[8]  # 28 and 32 m/s
    assert trims[slow].alpha > trims[NOMINAL].alpha > trims[fast].alpha
    u.use_variant(NOMINAL)


def test_held_out_variants_lie_outside_every_training_range():
    fields = ("stiffness", "dihedral", "payload", "airspeed")
    for name in fields:
        train = [getattr(v, name) for v in TRAINING_VARIANTS]
        lo, hi = min(train), max(train)
        for v in HELD_OUT_VARIANTS:
            x = getattr(v, name)
            assert x == getattr(NOMINAL, name) or not lo <= x <= hi, (name, x)
        # and each held-out variant moves exactly one parameter
    for v in HELD_OUT_VARIANTS:
        assert sum(getattr(v, f) != getattr(NOMINAL, f) for f in fields) == 1


def test_without_randomize_the_episodes_are_unchanged(cache):
    """No variant draw without randomize: the same starts as before the option existed."""
    plain = gym.make("flexgym/RollRecovery-v1", cache_dir=cache, **KW)
    obs, info = plain.reset(seed=5)
    assert "aircraft" not in info
    rng = np.random.default_rng(5)  # the start's own draws: bank, sign, sideslip, rates
    bank = rng.uniform(*STARTS_V1["medium"]["bank"]) * rng.choice([-1.0, 1.0])
    assert info["roll_deg"] == pytest.approx(bank, rel=1e-9)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"randomize": "all"}, "randomize must be None or one of"),
        ({"randomize": "test", "sigma": 1.0}, "below the softest that trims"),
        ({"randomize": "test", "pdih": 0.45}, "outside \\[0, 1/2\\]"),
    ],
)
def test_bad_randomization_is_refused_before_any_trim(cache, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("flexgym/RollRecovery-v1", cache_dir=cache, **{**KW, **kwargs})


def test_the_native_vector_env_flies_each_aircraft_as_the_single_env_does(cache, train_env):
    """Verification: with randomize, sub-env i of the native vector env flies
    TRAINING_VARIANTS[i % 9] in every episode, and step for step as the single env with the same
    seed wherever that env drew the same aircraft (same start, observations and rewards to
    1e-9: one batch per aircraft, the same Eq. 14 model)."""
    n = len(TRAINING_VARIANTS) + 2  # sub-envs 0 and 9, 1 and 10 share an aircraft
    venv = gym.make_vec("flexgym/RollRecovery-v1", num_envs=n,
                        vectorization_mode="vector_entry_point", randomize="train",
                        cache_dir=cache, **KW)  # fmt: skip
    single = train_env.unwrapped
    assert [venv.unwrapped.envs[i].variant for i in range(n)] == [
        TRAINING_VARIANTS[i % len(TRAINING_VARIANTS)] for i in range(n)]
    # seeds whose single-env draw gives sub-env i's aircraft
    seeds = []
    for i in range(n):
        s = 100 * i
        while True:
            single.reset(seed=s)
            if single.variant == TRAINING_VARIANTS[i % len(TRAINING_VARIANTS)]:
                break
            s += 1
        seeds.append(s)
    obs, info = venv.reset(seed=seeds)
    np.testing.assert_allclose(info["aircraft"]["airspeed"],
                               [30.0 * TRAINING_VARIANTS[i % 9].airspeed for i in range(n)])
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, (25, n, venv.single_action_space.shape[0]))
    flown = [obs]
    rewards = []
    for a in actions:
        obs, r, *_ = venv.step(a)
        flown.append(obs)
        rewards.append(r)
    for i in (0, 4, 9, 10):  # the nominal aircraft twice, a dihedral variant, sigma x 0.85 twice
        o, _ = train_env.reset(seed=seeds[i])
        assert train_env.unwrapped.variant == venv.unwrapped.envs[i].variant
        np.testing.assert_allclose(o, flown[0][i], atol=1e-9)
        for k, a in enumerate(actions):
            o, r, *_ = train_env.step(a[i])
            np.testing.assert_allclose(o, flown[k + 1][i], rtol=1e-7, atol=1e-9)
            assert r == pytest.approx(rewards[k][i], rel=1e-7, abs=1e-9)
    venv.close()


def test_the_native_vector_env_needs_a_sub_env_per_aircraft(cache):
    with pytest.raises(ValueError, match="has 9 aircraft: num_envs must be >= 9"):
        gym.make_vec("flexgym/RollRecovery-v1", num_envs=2, vectorization_mode="vector_entry_point",
                     randomize="train", cache_dir=cache, **KW)  # fmt: skip


def test_mixed_difficulty_draws_every_level_and_flies_its_table(cache):
    """difficulty="mixed": each episode's level drawn uniformly from the v1 table at reset and
    named in info; the start lies in that level's documented bank range (envs/roll_recovery.py)."""
    env = gym.make("flexgym/RollRecovery-v1", difficulty="mixed", cache_dir=cache, **KW)
    seen = {}
    for seed in range(30):
        _, info = env.reset(seed=seed)
        level = info["difficulty"]
        lo, hi = STARTS_V1[level]["bank"]
        assert lo - 1e-9 <= abs(info["roll_deg"]) <= hi + 1e-9
        assert env.unwrapped.level is STARTS_V1[level]
        seen[level] = seen.get(level, 0) + 1
    assert set(seen) == set(STARTS_V1) and min(seen.values()) >= 5  # uniform: 10 each expected
    _, a = env.reset(seed=7)
    _, b = env.reset(seed=7)
    assert a["difficulty"] == b["difficulty"] and a["roll_deg"] == b["roll_deg"]
    env.close()
