"""The maneuver task (flexgym/BankTracking-v1): commands, observation, reward, limits, success.

References: the task's documented tables (docs/envs.md); every observed and rewarded quantity is
recomputed here from the simulation's own outputs (FlightOutputs) with the documented formulas
(tolerance: float32 rounding of the observation, 1e-12 on the reward).
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from flexgym.envs.bank_tracking import (
    COMMANDS,
    LOAD_ALLOWABLE,
    LOAD_ULTIMATE,
    TIP_ALLOWABLE,
    BankTrackingEnv,
)

import flexgym  # noqa: F401  (registers the ids)

KW = {"structure": "modal", "aero": "linear", "n_elements_semispan": 4}
DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    e = gym.make("flexgym/BankTracking-v1", cache_dir=tmp_path_factory.mktemp("bank"), **KW)
    yield e
    e.close()


@pytest.mark.parametrize("difficulty", list(COMMANDS))
def test_drawn_schedules_follow_the_level_table(tmp_path_factory, difficulty):
    e = BankTrackingEnv(difficulty=difficulty, cache_dir=tmp_path_factory.mktemp("lv"), **KW)
    lvl = COMMANDS[difficulty]
    signs = set()
    for seed in range(20):
        e.reset(seed=seed)
        times = [t for t, _ in e.commands]
        banks = [b / DEG for _, b in e.commands]
        assert times[0] == 0.0 and banks[0] == 0.0  # level at the start
        assert 1.0 <= times[1] <= 3.0
        assert lvl["bank"][0] <= abs(banks[1]) <= lvl["bank"][1]
        signs.add(np.sign(banks[1]))
        if lvl["reversal"]:
            assert banks[2] == -banks[1]  # bank-to-bank
        assert banks[-1] == 0.0  # back to level
        holds = np.diff(times[1:])
        assert np.all((holds >= lvl["hold"][0]) & (holds <= lvl["hold"][1]))
        assert len(banks) == (4 if lvl["reversal"] else 3)
    assert signs == {-1.0, 1.0}
    # the same seed, the same schedule
    e.reset(seed=3)
    first = e.commands
    e.reset(seed=4)
    e.reset(seed=3)
    assert e.commands == first


def test_observation_and_reward_recomputed_from_the_flight_outputs(env):
    u = env.unwrapped
    obs, _ = env.reset(seed=0, options={"commands": [(0.2, 20.0), (0.6, -10.0)]})
    rng = np.random.default_rng(1)
    prev = np.zeros(3)
    for k in range(16):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        a = a.astype(float)
        out, trim = u.out, u.trim_outputs
        t = out.time
        current = 0.0 if t < 0.2 - 1e-9 else (20 * DEG if t < 0.6 - 1e-9 else -10 * DEG)
        following = 20 * DEG if t < 0.2 - 1e-9 else -10 * DEG
        wait = 0.2 - t if t < 0.2 - 1e-9 else (0.6 - t if t < 0.6 - 1e-9 else math.inf)
        m = 0.1 * np.abs(trim.root_bending).mean()
        expected = np.r_[
            out.euler[0] / (20 * DEG), (out.euler[1] - trim.euler[1]) / (20 * DEG),
            out.rates / (10 * DEG), out.sideslip / (20 * DEG),
            (out.alpha - trim.alpha) / (20 * DEG),
            (out.airspeed - trim.airspeed) / 5.0, out.tip_deflection - trim.tip_deflection, a,
            (out.root_bending - trim.root_bending) / m, current / (20 * DEG),
            (current - out.euler[0]) / (20 * DEG),
            (current if wait == math.inf else following) / (20 * DEG), min(1.0, wait / 10.0),
        ]  # fmt: skip
        np.testing.assert_allclose(obs, expected, rtol=1e-6, atol=1e-6, err_msg=f"step {k}")
        loads = np.abs(out.root_bending - trim.root_bending) / (LOAD_ALLOWABLE * 10 * m)
        tips = np.abs(out.tip_deflection - trim.tip_deflection) / TIP_ALLOWABLE
        over = np.maximum(0.0, np.r_[loads, tips] - 1.0)
        cost = (0.6 * (1 - math.exp(-(((out.euler[0] - current) / (10 * DEG)) ** 2)))
                + 0.2 * (out.sideslip / (5 * DEG)) ** 2
                + 0.2 * ((out.euler[1] - trim.euler[1]) / (10 * DEG)) ** 2
                + 4.0 * over @ over + 0.05 * a @ a / 3
                + 0.05 * (a - prev) @ (a - prev) / 3)  # fmt: skip
        assert r == pytest.approx(1.0 - min(1.0, cost), abs=1e-12)
        assert info["bank_command_deg"] == pytest.approx(current / DEG)
        prev = a


def test_the_rudder_rolls_this_aircraft_toward_a_commanded_bank(env):
    """Sign convention in use: rudder > 0 yaws the nose left, and the dihedral wing then rolls
    left; a rudder-led P law on the tracking error banks toward the command (right and left)."""
    for bank in (20.0, -20.0):
        obs, _ = env.reset(seed=0, options={"commands": [(0.0, bank)]})
        for _ in range(100):  # 5 s
            err = obs[16]
            obs, *_ = env.step(np.array([err, -err, 0.0], np.float32))
        assert np.sign(env.unwrapped.out.euler[0]) == np.sign(bank)
        assert abs(env.unwrapped.out.euler[0]) > 5 * DEG


def test_success_needs_every_command_captured_and_the_loads_within_the_allowable(env):
    u = env.unwrapped
    u.time_limit = 3.0  # a short episode (restored below)
    try:
        # no command after the start: trim is level, so holding trim captures it
        env.reset(seed=0, options={"commands": [(0.0, 0.0)]})
        for _ in range(60):
            *_, info = env.step(np.zeros(3, np.float32))
        assert info["is_success"] and info["peak_load_ratio"] < 1.0
        # the start is not a command: a change at 1 s (before 2 s of level flight could count
        # as a capture) to the same level bank is still a success
        env.reset(seed=0, options={"commands": [(0.0, 0.0), (1.0, 0.0)]})
        for _ in range(60):
            *_, info = env.step(np.zeros(3, np.float32))
        assert info["is_success"]
        # a 20 deg command that trim never reaches
        env.reset(seed=0, options={"commands": [(0.0, 0.0), (0.5, 20.0)]})
        for _ in range(60):
            *_, info = env.step(np.zeros(3, np.float32))
        assert not info["is_success"] and info["tracking_rms_deg"] > 10.0
        # loads over the allowable spoil a captured schedule
        env.reset(seed=0, options={"commands": [(0.0, 0.0)]})
        for _ in range(59):
            env.step(np.zeros(3, np.float32))
        u._peak_load = 1.2
        *_, info = env.step(np.zeros(3, np.float32))
        assert not info["is_success"] and info["peak_load_ratio"] == 1.2
    finally:
        u.time_limit = 40.0


def test_root_load_beyond_the_ultimate_terminates(env):
    u = env.unwrapped
    env.reset(seed=0)
    trim = u.trim_outputs
    m_trim = np.abs(trim.root_bending).mean()
    over = dataclasses.replace(
        trim, root_bending=trim.root_bending + (LOAD_ULTIMATE + 0.01) * m_trim
    )
    under = dataclasses.replace(
        trim, root_bending=trim.root_bending + (LOAD_ULTIMATE - 0.01) * m_trim
    )
    assert u._departure(over) == "load_limit"
    assert u._departure(under) is None


@pytest.mark.parametrize(
    "commands, match",
    [
        ("level", "list of \\(time s, bank deg\\) pairs"),
        ([(0.0, 10.0, 1.0)], "pairs"),
        ([(2.0, 10.0), (1.0, 0.0)], "times must increase"),
        ([(0.0, 60.0)], "within ±50 deg"),
        ([(0.0, float("nan"))], "pairs"),
        ([(41.0, 10.0)], "times must increase within"),
    ],
)
def test_bad_command_schedules_are_refused_by_name(env, commands, match):
    with pytest.raises(ValueError, match=match):
        env.reset(options={"commands": commands})


def test_loads_and_tips_above_the_allowable_are_penalized(env):
    """At trim the reward is 1; a root moment 10 % over the allowable on both wings costs
    4 (0.1² + 0.1²) = 0.08, a tip 20 % over it 4 · 0.2² = 0.16 (the documented formula)."""
    u = env.unwrapped
    env.reset(seed=0, options={"commands": [(0.0, 0.0)]})
    trim, zero = u.trim_outputs, np.zeros(3)
    m_trim = np.abs(trim.root_bending).mean()
    assert u._reward(trim, zero, zero) == pytest.approx(1.0, abs=1e-12)
    loaded = dataclasses.replace(trim, root_bending=trim.root_bending
                                 + 1.1 * LOAD_ALLOWABLE * m_trim)  # fmt: skip
    assert u._reward(loaded, zero, zero) == pytest.approx(1.0 - 0.08, abs=1e-9)
    bent = dataclasses.replace(trim, tip_deflection=trim.tip_deflection
                               + np.array([1.2 * TIP_ALLOWABLE, 0.0]))  # fmt: skip
    assert u._reward(bent, zero, zero) == pytest.approx(1.0 - 0.16, abs=1e-9)
