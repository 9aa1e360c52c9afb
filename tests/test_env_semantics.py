"""What the tasks do with the simulation's outputs, checked against the tasks' documentation.

The environment's simulation is replaced by a scripted one that returns chosen flight outputs
and records the control inputs it receives, so each rule is checked on known numbers:

* the action -> deflection map, δ = δ_trim + clip(a, -1, 1) · δ_max through a rate limit
  (reference: the δ_max and rate columns of the docstrings' action tables and the trim's
  control settings);
* the departure limits (altitude loss is a loss of height: G is z-down), the end-of-episode
  flags on the last step, and RollRecovery's success rule (|φ| < 1 deg for the last 2 s);
* every reward term and observation component, recomputed here from the documented formulas
  and scales (tolerance: float32 round-off of the observation, 1e-12 for the reward).
"""

from __future__ import annotations

import copy
import math

import gymnasium as gym
import numpy as np
import pytest

import flexgym  # noqa: F401  (registers the ids)

DEG = math.pi / 180.0
SMALL = {"n_elements_semispan": 4, "aero": "linear"}


class ScriptedSim:
    """Stands in for the simulation: ``outputs(n)`` gives the flight outputs after n steps."""

    def __init__(self, real, outputs):
        self.trim, self.dt = real.trim, real.dt
        self.outputs_after = outputs
        self.inputs: list[tuple[dict, float | None]] = []

    def reset(self, **start):
        self.n, self.start = 0, start
        self.inputs.clear()
        return self.outputs_after(0)

    def u_ext(self, points, t):
        """The disturbance the task passed at reset (the gust tasks' lidar reads it)."""
        return self.start["gust"](points, t)

    def step(self, controls=None, thrust=None):
        self.n += 1
        self.inputs.append((dict(controls or {}), thrust))
        return self.outputs_after(self.n)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("env_semantics")


def scripted(env_id, cache, outputs=None, **kw):
    """The unwrapped task with a scripted simulation (``outputs``: n, trim outputs -> outputs)."""
    env = gym.make(env_id, cache_dir=cache, **SMALL, **kw).unwrapped
    trim = env.trim_outputs
    dt = env.dt

    def after(n):
        out = copy.deepcopy(trim)
        out.time = n * dt
        return outputs(n, out) if outputs else out

    env.sim = ScriptedSim(env.sim, after)
    return env


# ---- actions ------------------------------------------------------------------------------------
#: (control, δ_max, rate limit) from the action tables of the docstrings
GUST_TABLE = [("aileron_left", 10 * DEG, 60 * DEG), ("aileron_right", 10 * DEG, 60 * DEG),
              ("elevator", 5 * DEG, 60 * DEG)]  # fmt: skip
ROLL_TABLE = [("aileron", 10 * DEG, 40 * DEG), ("rudder", 10 * DEG, 40 * DEG),
              ("elevator", 5 * DEG, 40 * DEG)]  # fmt: skip


@pytest.mark.parametrize(
    "env_id, table",
    [("flexgym/GustLoadAlleviation-v0", GUST_TABLE), ("flexgym/RollRecovery-v0", ROLL_TABLE)],
)
def test_action_maps_to_a_rate_limited_deflection_about_the_trim(env_id, table, cache):
    env = scripted(env_id, cache)
    trim = {c: env.sim.trim.controls.get(c, 0.0) for c, _, _ in table}
    assert abs(trim["elevator"]) > 0.1 * DEG  # a trim offset this test can see
    env.reset(seed=0)
    action = np.array([0.3, -0.5, 0.7])
    env.step(action)
    first = env.sim.inputs[0][0]
    for (control, limit, rate), a in zip(table, action, strict=True):
        move = np.clip(a * limit, -rate * env.dt, rate * env.dt)  # one step of the servo
        assert first[control] == pytest.approx(trim[control] + move, abs=1e-12), control
    for _ in range(20):  # long enough for every servo to arrive
        env.step(action)
    last = env.sim.inputs[-1][0]
    for (control, limit, _), a in zip(table, action, strict=True):
        assert last[control] == pytest.approx(trim[control] + a * limit, abs=1e-12), control


def test_out_of_range_actions_are_clipped_not_scaled(cache):
    env = scripted("flexgym/GustLoadAlleviation-v0", cache)
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.array([5.0, -7.0, 1.5]))
    last = env.sim.inputs[-1][0]
    trim = env.sim.trim.controls
    assert last["aileron_left"] == pytest.approx(trim.get("aileron_left", 0.0) + 10 * DEG)
    assert last["aileron_right"] == pytest.approx(trim.get("aileron_right", 0.0) - 10 * DEG)
    assert last["elevator"] == pytest.approx(trim["elevator"] + 5 * DEG)


# ---- ends of episodes ---------------------------------------------------------------------------
@pytest.mark.parametrize("down, ends", [(51.0, True), (-51.0, False), (49.0, False)])
def test_altitude_loss_is_a_loss_of_height(down, ends, cache):
    """G is z-down: 51 m lower (z_G = +51) departs at the 50 m limit; 51 m higher does not."""

    def outputs(n, out):
        if n:
            out.position_g = np.array([30.0 * out.time, 0.0, down])
        return out

    env = scripted("flexgym/RollRecovery-v0", cache, outputs)
    env.reset(seed=0, options={"roll_deg": 0.0, "sideslip_deg": 0.0, "rates_deg": (0, 0, 0)})
    _, _, terminated, _, info = env.step(np.zeros(3))
    assert terminated == ends and info["termination"] == ("altitude_loss" if ends else None)
    assert info["altitude_change"] == pytest.approx(-down)


def test_a_departure_on_the_last_step_terminates_and_does_not_truncate(cache):
    steps = 3

    def outputs(n, out):
        if n == steps:
            out.euler = out.euler + np.array([70 * DEG, 0.0, 0.0])
        return out

    env = scripted("flexgym/RollRecovery-v0", cache, outputs)
    env.time_limit = steps * env.dt  # what max_episode_steps = 3 sets at reset
    env.spec = None  # keep it: the unwrapped env's own rule (the batched vector env uses it)
    env.reset(seed=0, options={"roll_deg": 0.0, "sideslip_deg": 0.0, "rates_deg": (0, 0, 0)})
    flags = [env.step(np.zeros(3))[2:4] for _ in range(steps)]
    assert flags == [(False, False), (False, False), (True, False)]


def test_roll_success_needs_the_wings_level_for_the_last_two_seconds(cache):
    """|φ| = 1.5 deg until t = 1 s, 0.5 deg after: success first at t > 3 s (the last 2 s
    include t = 1 s up to t = 3 s inclusive)."""

    def outputs(n, out):
        out.euler = out.euler.copy()
        out.euler[0] = (1.5 if out.time <= 1.0 + 1e-9 else 0.5) * DEG
        return out

    env = scripted("flexgym/RollRecovery-v0", cache, outputs)
    env.reset(seed=0, options={"roll_deg": 1.5, "sideslip_deg": 0.0, "rates_deg": (0, 0, 0)})
    success = {}
    for _ in range(80):
        _, _, terminated, _, info = env.step(np.zeros(3))
        assert not terminated
        success[round(info["time"], 6)] = info["is_success"]
    assert not any(v for t, v in success.items() if t <= 3.0)
    assert all(v for t, v in success.items() if t > 3.0 + 1e-6)


# ---- rewards and observations -------------------------------------------------------------------
def _perturbed(rng):
    """Outputs n steps after reset: the trim plus seeded random deviations of every quantity."""

    def outputs(n, out):
        if n == 0:
            return out
        r = np.random.default_rng([rng, n])
        out.position_g = out.position_g + r.normal(0.0, 1.0, 3)
        out.euler = out.euler + r.normal(0.0, 3 * DEG, 3)
        out.rates = out.rates + r.normal(0.0, 3 * DEG, 3)
        out.airspeed = out.airspeed + r.normal(0.0, 1.0)
        out.alpha = out.alpha + r.normal(0.0, 1 * DEG)
        out.sideslip = out.sideslip + r.normal(0.0, 2 * DEG)
        out.tip_deflection = out.tip_deflection + r.normal(0.0, 0.2, 2)
        out.tip_acceleration = out.tip_acceleration + r.normal(0.0, 2.0, 2)
        out.root_bending = out.root_bending * (1.0 + r.normal(0.0, 0.05, 2))
        out.load_factor = out.load_factor + r.normal(0.0, 0.1)
        return out

    return outputs


def test_roll_reward_and_observation_follow_the_documented_formulas(cache):
    env = scripted("flexgym/RollRecovery-v0", cache, _perturbed(1))
    t = env.trim_outputs
    env.reset(seed=0, options={"roll_deg": 0.0, "sideslip_deg": 0.0, "rates_deg": (0, 0, 0)})
    previous = np.zeros(3)
    for k in range(4):
        a = np.array([0.4, -0.2, 0.1]) * (k + 1) / 2
        obs, reward, *_ = env.step(a)
        o = env.sim.outputs_after(env.sim.n)
        a = np.clip(a, -1, 1)
        cost = ((o.euler[0] / (20 * DEG)) ** 2 + 0.2 * (o.rates[0] / (10 * DEG)) ** 2
                + 0.2 * (o.sideslip / (5 * DEG)) ** 2
                + 0.2 * ((o.euler[1] - t.euler[1]) / (10 * DEG)) ** 2
                + 0.05 * np.sum(a**2) / 3 + 0.05 * np.sum((a - previous) ** 2) / 3)  # fmt: skip
        assert reward == pytest.approx(1.0 - min(1.0, cost), abs=1e-12)
        want = np.r_[o.euler[0] / (20 * DEG), (o.euler[1] - t.euler[1]) / (20 * DEG),
                     o.rates / (10 * DEG), o.sideslip / (20 * DEG),
                     (o.alpha - t.alpha) / (20 * DEG),
                     (o.airspeed - t.airspeed) / 5.0, (o.tip_deflection - t.tip_deflection) / 1.0,
                     a]  # fmt: skip (the last action: the one this step applied)
        np.testing.assert_allclose(obs, want, rtol=1e-6, atol=1e-6)
        previous = a


def test_gust_reward_and_observation_follow_the_documented_formulas(cache):
    env = scripted("flexgym/GustLoadAlleviation-v0", cache, _perturbed(2), gust_preview=True)
    t = env.trim_outputs
    m_scale = 0.1 * np.abs(t.root_bending).mean()  # "0.1 M_trim"
    env.reset(seed=0, options={"gust_length": 20.0, "gust_amplitude": 1.0})
    gust = env.disturbance
    previous = np.zeros(3)
    for k in range(4):
        a = np.array([0.3, 0.5, -0.2]) * (k + 1) / 2
        obs, reward, *_ = env.step(a)
        o = env.sim.outputs_after(env.sim.n)
        a = np.clip(a, -1, 1)
        dm = (o.root_bending - t.root_bending) / m_scale
        terms = {"root_moment": 0.5 * np.sum(dm**2),
                 "load_factor": 0.5 * ((o.load_factor - t.load_factor) / 0.2) ** 2,
                 "pitch": 0.2 * ((o.euler[1] - t.euler[1]) / (5 * DEG)) ** 2,
                 "altitude": 0.2 * (o.position_g[2] / 2.0) ** 2,
                 "roll": 0.2 * (o.euler[0] / (5 * DEG)) ** 2,
                 "effort": 0.05 * np.sum(a**2) / 3,
                 "rate": 0.05 * np.sum((a - previous) ** 2) / 3}  # fmt: skip
        assert reward == pytest.approx(1.0 - min(1.0, sum(terms.values())), abs=1e-12)
        assert env.reward_terms(o, a, previous) == pytest.approx(terms, rel=1e-12, abs=1e-15)
        # the lidar: the upward gust 5, 10, 20 m ahead of the aircraft along its track
        yaw = o.euler[2]
        ahead = o.position_g + np.outer([5.0, 10.0, 20.0], [np.cos(yaw), np.sin(yaw), 0.0])
        up = np.array([-gust.velocity(p[None], o.time)[0, 2] for p in ahead])
        want = np.r_[(o.load_factor - t.load_factor) / 0.2, o.rates[1] / (10 * DEG),
                     o.euler[0] / (20 * DEG), (o.euler[1] - t.euler[1]) / (20 * DEG),
                     (o.alpha - t.alpha) / (20 * DEG), dm, o.tip_acceleration / 5.0,
                     (o.airspeed - t.airspeed) / 5.0, a, up / 3.0]  # fmt: skip
        np.testing.assert_allclose(obs, want, rtol=1e-6, atol=1e-6)
        previous = a


# ---- misuse is refused by name ------------------------------------------------------------------
def test_step_before_reset_is_refused(cache):
    env = scripted("flexgym/RollRecovery-v0", cache)
    with pytest.raises(gym.error.ResetNeeded, match=r"step\(\) before reset\(\)"):
        env.step(np.zeros(3))


@pytest.mark.parametrize(
    "options, error, match",
    [
        ({"bank_deg": 10.0}, ValueError, r"unknown reset options \['bank_deg'\].*roll_deg"),
        ({"roll_deg": 200.0}, ValueError, r"options\['roll_deg'\] must be finite and in \[-60"),
        ({"roll_deg": "ten"}, ValueError, r"options\['roll_deg'\] must be a number"),
        ({"rates_deg": (1.0, 2.0)}, ValueError, r"options\['rates_deg'\] must be three"),
        ([("roll_deg", 10.0)], TypeError, "reset options must be a dict or None, got list"),
    ],
)
def test_bad_reset_options_are_refused_by_name(options, error, match, cache):
    env = scripted("flexgym/RollRecovery-v0", cache)
    with pytest.raises(error, match=match):
        env.reset(seed=0, options=options)


def test_bad_gust_options_are_refused_by_name(cache):
    env = scripted("flexgym/GustLoadAlleviation-v0", cache)
    with pytest.raises(ValueError, match=r"options\['gust_length'\] must be finite"):
        env.reset(seed=0, options={"gust_length": -5.0})
    with pytest.raises(ValueError, match=r"unknown reset options \['roll_deg'\]"):
        env.reset(seed=0, options={"roll_deg": 5.0})


def test_a_complex_action_is_refused(cache):
    env = scripted("flexgym/RollRecovery-v0", cache)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be real"):
        env.step(np.array([0.1 + 0.2j, 0.0, 0.0]))
    assert env.sim.inputs == []  # nothing flown


def test_roll_gust_preview_reads_the_turbulence_ahead(cache):
    """gust_preview=True on RollRecovery in turbulence: the last six observations are the upward
    and the rightward air velocity 5, 10, 20 m ahead on the track (scale 3 m/s), recomputed here
    from the env's own turbulence field and the scripted outputs."""
    env = scripted("flexgym/RollRecovery-v0", cache, _perturbed(3), turbulence=1.5,
                   gust_preview=True)  # fmt: skip
    assert env.observation_space.shape == (19,)
    env.reset(seed=4)
    field = env.sim.start["gust"]
    for _ in range(12):  # the turbulence starts 10 m ahead of the wing root
        obs, *_ = env.step(np.zeros(3))
    o = env.sim.outputs_after(env.sim.n)
    yaw = o.euler[2]
    pts = o.position_g + np.outer([5.0, 10.0, 20.0], [np.cos(yaw), np.sin(yaw), 0.0])
    w = field(pts, o.time)
    want = np.r_[-w[:, 2], w @ np.array([-np.sin(yaw), np.cos(yaw), 0.0])] / 3.0
    assert np.abs(want).max() > 1e-3  # the air ahead is not still
    np.testing.assert_allclose(obs[-6:], want, rtol=1e-5, atol=1e-6)
