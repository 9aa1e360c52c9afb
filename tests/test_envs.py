"""The Gymnasium suite: conformance, seeding, termination, bad input, vectorization, actions.

Small aircraft (4 elements per semi-span) keep these fast; the physics is the full model's.
"""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from flexgym.envs import ENV_IDS
from flexgym.envs.base import FlightLimits
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import flexgym  # noqa: F401  (registers the ids)
from flexgym.fidelity import STRUCTURES
from flexgym.structure import ConvergenceError

SMALL = {"n_elements_semispan": 4}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("env_cache")


def make(env_id="flexgym/RollRecovery-v0", cache=None, **kw):
    return gym.make(env_id, cache_dir=cache, **SMALL, **kw)


@pytest.mark.parametrize("structure", STRUCTURES)
def test_roll_recovery_passes_the_checkers_at_every_structure(structure, cache):
    env = make(structure=structure, cache=cache)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)


@pytest.mark.parametrize("aero", ["linear", "reduced"])
def test_fast_fidelities_pass_the_checkers(aero, cache):
    for env_id in ENV_IDS:
        env = make(env_id, cache=cache, structure="modal", aero=aero)
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)


def test_sb3_subproc_vec_env(cache):
    from stable_baselines3.common.vec_env import SubprocVecEnv

    make(cache=cache).reset(seed=0)  # kernels have run in the parent
    fns = [lambda: make(cache=cache, structure="modal", aero="linear") for _ in range(2)]
    venv = SubprocVecEnv(fns, start_method="fork")
    try:
        venv.seed(3)
        obs = venv.reset()
        obs, rew, done, info = venv.step(np.zeros((2, 3)))
        assert obs.shape == (2, 13) and np.all(np.isfinite(rew)) and not done.any()
    finally:
        venv.close()


@pytest.mark.parametrize("env_id", [e for e in ENV_IDS if "Roll" not in e])
def test_gust_tasks_pass_the_checkers(env_id, cache):
    env = make(env_id, cache=cache, gust_preview=True)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)


def test_make_without_prior_import():
    # a fresh interpreter: the "module:id" form imports flexgym, which registers the ids
    code = (
        "import gymnasium as gym; e = gym.make('flexgym:flexgym/RollRecovery-v0', "
        "n_elements_semispan=4, structure='rigid'); print(e.spec.max_episode_steps)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("600")


def test_a_second_checkout_imports_its_own_envs(tmp_path):
    """Another checkout on PYTHONPATH (a git worktree) runs its own envs/ with its own flexgym/,
    not the folder the editable install maps flexgym.envs to."""
    root = Path(__file__).resolve().parents[1]
    for name in ("flexgym", "envs"):
        shutil.copytree(root / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(root / "pyproject.toml", tmp_path)
    code = "import flexgym, flexgym.envs.base as b; print(flexgym.__file__); print(b.__file__)"
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, env=env, cwd=tmp_path.parent)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert all(line.startswith(str(tmp_path)) for line in out.stdout.split()), out.stdout


def _episode(env_id: str, seed: int, n: int, cache) -> np.ndarray:
    env = make(env_id, cache=cache)
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    rng = np.random.default_rng(seed)
    for _ in range(n):
        obs, r, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        rows.append(np.r_[obs, r])
    return np.concatenate(rows)


def test_same_seed_gives_bit_identical_episodes_across_processes(cache):
    code = (
        "import sys, numpy as np; sys.path.insert(0, 'tests'); import test_envs as t; "
        f"np.save(sys.argv[1], t._episode('flexgym/GustLoadAlleviation-v0', 7, 5, {str(cache)!r}))"
    )
    outs = []
    for k in range(2):
        path = cache / f"episode_{k}.npy"
        res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                             text=True, timeout=300)  # fmt: skip
        assert res.returncode == 0, res.stderr
        outs.append(np.load(path))
    here = _episode("flexgym/GustLoadAlleviation-v0", 7, 5, cache)
    assert np.array_equal(outs[0], outs[1]) and np.array_equal(outs[0], here)
    other = _episode("flexgym/GustLoadAlleviation-v0", 8, 5, cache)
    assert not np.array_equal(here, other)  # the seed matters


def test_reset_replays_the_first_episode(cache):
    # nothing of an episode (controls, thrust, disturbance, actuator state) leaks into the next
    env = make("flexgym/GustLoadAlleviation-v0", cache=cache)
    first = [env.reset(seed=3)[0]]
    for _ in range(4):
        first.append(env.step(np.array([1.0, -1.0, 1.0]))[0])
    env.reset(seed=11)
    for _ in range(3):
        env.step(np.array([-1.0, 1.0, -1.0]))
    again = [env.reset(seed=3)[0]]
    for _ in range(4):
        again.append(env.step(np.array([1.0, -1.0, 1.0]))[0])
    assert np.array_equal(np.array(first), np.array(again))


def test_reset_takes_the_bank_angle(cache):
    env = make(cache=cache)
    _, info = env.reset(
        seed=0, options={"roll_deg": 12.0, "sideslip_deg": 0, "rates_deg": [0, 0, 0]}
    )
    assert info["roll_deg"] == pytest.approx(12.0, abs=1e-9)
    _, info = env.reset(seed=0, options={"roll_deg": -7.0})
    assert info["roll_deg"] == pytest.approx(-7.0, abs=1e-9)


@pytest.mark.parametrize(
    "limits, reason",
    [
        (FlightLimits(bank=np.radians(10.1)), "bank_limit"),
        (FlightLimits(pitch=1e-5), "pitch_limit"),
        (FlightLimits(altitude_loss=-1.0), "altitude_loss"),
        (FlightLimits(airspeed=(30.5, 40.0)), "airspeed"),
        (FlightLimits(tip_deflection=0.1), "structural_limit"),
    ],
)
def test_every_departure_terminates_with_its_name(limits, reason, cache):
    env = make(cache=cache, limits=limits)
    env.reset(seed=0, options={"roll_deg": 10.0, "sideslip_deg": 0.0, "rates_deg": [0, 0, 5]})
    for _ in range(40):
        _, _, terminated, truncated, info = env.step(np.array([-1.0, 0.0, 0.0]))
        if terminated:
            break
    assert terminated and not truncated and info["termination"] == reason


def test_solver_failure_terminates_and_the_env_stays_resettable(cache, monkeypatch):
    env = make(cache=cache)
    env.reset(seed=0)
    sim = env.unwrapped.sim

    def fail(*a, **k):
        raise ConvergenceError("forced Newton failure")

    monkeypatch.setattr(sim, "step", fail)
    obs, reward, terminated, truncated, info = env.step(np.zeros(3))
    assert terminated and info["termination"] == "solver_failure"
    assert "forced Newton failure" in info["error"] and np.all(np.isfinite(obs))
    monkeypatch.undo()
    env.reset(seed=0)
    assert not env.step(np.zeros(3))[2]


def test_time_limit_truncates(cache):
    env = make(cache=cache, max_episode_steps=3)
    env.reset(seed=0, options={"roll_deg": 5.0})
    flags = [env.step(np.zeros(3))[2:4] for _ in range(3)]
    assert flags[-1] == (False, True) and flags[0] == (False, False)


def test_bad_actions(cache):
    env = make(cache=cache)
    env.reset(seed=0)
    t0 = env.unwrapped.sim.integrator.state.time
    with pytest.raises(ValueError, match=r"non-finite components \[1\] \(\['rudder'\]\)"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4))
    assert env.unwrapped.sim.integrator.state.time == t0  # unchanged
    env.step(np.array([5.0, 0.0, 0.0]))  # clipped to +1: 10 deg at 40 deg/s from 0
    assert env.unwrapped.sim.controls["aileron"] == pytest.approx(np.radians(40.0) * 0.05)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"sigma": 0.0}, "sigma must be positive"),
        ({"structure": "flexible"}, "structure must be one of"),
        ({"aero": "potential"}, "aero must be one of"),
        ({"aero": "linear", "structure": "nonlinear"}, "needs a modal structure"),
        ({"pdih": 0.7}, r"pdih must lie in \[0, 1/2\]"),
        ({"difficulty": "extreme"}, "difficulty must be one of"),
        ({"dt": -0.01}, "dt must lie in"),
        ({"action_repeat": 0}, "action_repeat must be an integer"),
    ],
)
def test_bad_keyword_arguments_raise_before_any_trim(kwargs, match, tmp_path, monkeypatch):
    import flexgym.scenarios.hale as hale_scenario

    monkeypatch.setattr(hale_scenario, "trim_level_flight",
                        lambda *a, **k: pytest.fail("trimmed anyway"))  # fmt: skip
    with pytest.raises(ValueError, match=match):
        gym.make("flexgym/RollRecovery-v0", cache_dir=tmp_path, **kwargs)


def test_pickle_round_trip(cache):
    env = make(cache=cache).unwrapped
    env.reset(seed=5)
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(np.array([0.3, 0.1, -0.2]))[0]
    b = clone.step(np.array([0.3, 0.1, -0.2]))[0]
    assert np.array_equal(a, b)


def test_async_vector_env_after_the_parent_ran_the_kernels(cache):
    make(cache=cache).reset(seed=0)  # the parent has now run numba's parallel kernels
    envs = gym.make_vec("flexgym/RollRecovery-v0", num_envs=2, vectorization_mode="async",
                        vector_kwargs={"context": "fork"}, cache_dir=cache, **SMALL)  # fmt: skip
    try:
        obs, _ = envs.reset(seed=[1, 2])
        obs2, rew, term, trunc, _ = envs.step(np.zeros((2, 3)))
        assert obs.shape == (2, 13) and np.all(np.isfinite(obs2)) and not term.any()
        assert not np.array_equal(obs[0], obs[1])
    finally:
        envs.close()


def _roll_response(cache, action) -> float:
    env = make(cache=cache, structure="rigid")
    env.reset(seed=0, options={"roll_deg": 0.0, "sideslip_deg": 0.0, "rates_deg": [0, 0, 0]})
    for _ in range(10):
        _, _, _, _, info = env.step(np.asarray(action, dtype=float))
    st = env.unwrapped.out
    return st


def test_action_signs(cache):
    # documented signs (RollRecoveryEnv docstring): +aileron rolls right (φ and p grow),
    # +elevator (trailing edge down) pitches nose down, +rudder yaws nose left (r < 0)
    neutral = _roll_response(cache, [0, 0, 0])
    ail = _roll_response(cache, [0.5, 0, 0])
    elev = _roll_response(cache, [0, 0, 0.5])
    rud = _roll_response(cache, [0, 0.5, 0])
    assert ail.euler[0] - neutral.euler[0] > np.radians(0.1) and ail.rates[0] > 0
    assert elev.euler[1] - neutral.euler[1] < -np.radians(0.1) and elev.rates[1] < 0
    assert rud.rates[2] - neutral.rates[2] < -np.radians(0.05)


def test_symmetric_flaps_unload_both_wing_roots(cache):
    # trailing edge up on both outboard flaps moves lift inboard: both root moments fall,
    # equally (symmetry); one flap alone changes its own side the most. (Modal structure: the
    # root moment is measured from the strain, which a rigid structure does not have.)
    env = make("flexgym/GustLoadAlleviation-v0", cache=cache, structure="modal")
    kw = {"options": {"gust_length": 20.0, "gust_amplitude": 0.0}}
    env.reset(seed=0, **kw)
    m0 = env.unwrapped.trim_outputs.root_bending
    for _ in range(3):
        info = env.step(np.array([-1.0, -1.0, 0.0]))[4]
    d = info["root_bending"] - m0
    assert d[0] < -5.0 and d[1] < -5.0 and abs(d[0] - d[1]) < 1e-3 * abs(d[0])
    env.reset(seed=0, **kw)
    for _ in range(3):
        info = env.step(np.array([0.0, -1.0, 0.0]))[4]
    d = info["root_bending"] - m0
    assert d[0] < d[1] < 0.0  # right flap: the right root unloads more


def test_render_rgb_array(cache):
    env = make(cache=cache, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(3))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 5  # something is drawn
    assert env.metadata["render_fps"] == 20


def test_soak_random_actions_never_throw(cache):
    # short version of benchmarks/soak_envs.py: random actions, frequent resets, no exception
    env = make("flexgym/GustLoadAlleviation-v0", cache=cache, structure="rigid",
               difficulty="hard", max_episode_steps=10)  # fmt: skip
    env.reset(seed=0)
    for _ in range(60):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and 0.0 <= r <= 1.0
        if term or trunc:
            env.reset()


def test_roll_recovery_in_turbulence_is_seeded_and_felt(cache):
    """turbulence=σ: vertical and lateral von Kármán air drawn from the env's np_random, so a seed
    fixes the episode (reference: the same seed flown twice) and another seed changes it; the
    still-air default flies without a gust field."""

    def fly(seed, **kw):
        env = make(cache=cache, aero="linear", **kw)
        env.reset(seed=seed, options={"roll_deg": 10.0, "sideslip_deg": 0.0,
                                      "rates_deg": (0, 0, 0)})  # fmt: skip
        rows = [env.step(np.zeros(3)) for _ in range(30)]
        return np.array([r[0] for r in rows]), rows[-1][4], env

    a, info_a, _ = fly(5, turbulence=1.0)
    b, _, _ = fly(5, turbulence=1.0)
    c, info_c, _ = fly(6, turbulence=1.0)
    calm, info_calm, env = fly(5)
    np.testing.assert_array_equal(a, b)
    assert info_a["turbulence_seed"] != info_c["turbulence_seed"]
    assert np.abs(a - c).max() > 1e-3 and np.abs(a - calm).max() > 1e-3
    assert "turbulence_seed" not in info_calm and env.unwrapped.sim.gust is None
    with pytest.raises(ValueError, match=r"turbulence must be an RMS intensity in \[0, 5\]"):
        make(cache=cache, aero="linear", turbulence=-1.0)
