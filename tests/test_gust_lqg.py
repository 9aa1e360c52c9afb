"""The identified gust model, the LQG and the MPC of issue 20 (agents/lqg.py, agents/mpc.py).

References: the ERA against a system known in closed form (its own Markov parameters); the
identified model against the env it was identified from, on flights it was not built from
(the nonlinear rigid body's small-gust linearization: 2 % of the peak root moment); the gust
samples and the preview rows of the augmented model against the env's own preview sensor;
the MPC against the LQG where no limit is active (the constrained LQR with the LQR's terminal
cost is the LQR there); the committed study (agents/results/gust_study.json) replayed on one
evaluation episode per design.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents import gust_study as gs
from agents import lqg


@pytest.fixture(scope="module")
def model():
    return lqg.load_model()


@pytest.fixture(scope="module")
def env():
    return lqg.make_env("modal-reduced", gust_preview=True, open_loop_reference=True)


def test_era_recovers_a_known_system():
    """Markov parameters of a random stable 6-state, 2-input, 3-output system, realized at
    order 6: the realization's Markov parameters equal them to 1e-8 (an exact realization)."""
    rng = np.random.default_rng(1)
    a = rng.standard_normal((6, 6))
    a *= 0.9 / np.abs(np.linalg.eigvals(a)).max()
    b, c = rng.standard_normal((6, 2)), rng.standard_normal((3, 6))
    markov = np.zeros((41, 3, 2))
    for j in range(1, 41):
        markov[j] = c @ np.linalg.matrix_power(a, j - 1) @ b
    ar, br, cr, s = lqg.era(markov, 6)
    again = np.array([cr @ np.linalg.matrix_power(ar, j - 1) @ br for j in range(1, 41)])
    assert np.abs(again - markov[1:]).max() < 1e-8 * np.abs(markov).max()
    assert s[6] < 1e-10 * s[0]  # rank 6
    with pytest.raises(lqg.IdentificationError, match="rank"):
        lqg.era(markov, 8)


def test_identified_model_reproduces_the_env(env, model):
    """The committed model against flights of the env it was not identified from (two 1-cos
    gusts open loop, random rate-limited deflections in a gust): the largest root-moment error
    below 2 % of the flown peak (the small-gust linearization of the nonlinear rigid body;
    measured 0.7-1.6 %); and the Markov parameters identified again equal the committed ones
    (the identification is reproducible from the env alone: 1e-6 of their largest)."""
    errors = lqg.validate(env, model)
    assert max(errors.values()) < 0.02, errors
    markov, dx = lqg.markov_parameters(env, 120)
    stored = np.asarray(model["markov"])
    assert dx == pytest.approx(model["dx"], rel=1e-12)
    assert np.abs(markov - stored).max() < 1e-6 * np.abs(stored).max()


def test_gust_samples_and_preview_rows_match_the_env_sensor(env, model):
    """The env's preview sensor (obs 13-15: the upward gust 5, 10, 20 m ahead / 3 m/s) along a
    1-cos gust equals (a) lqg.gust_samples at the reference point (the 5 m sample) and (b) the
    augmented model's preview rows applied to a delay line holding the gust samples (all
    three): (a) to max|w'| times the track's distance from k Δx (the samples assume the
    trim's ground speed; the gust moves the aircraft by a few cm), plus 1e-5 m/s (float32);
    (b) to that plus the linear interpolation's error bound between the 1.5 m nodes,
    Δx²/8 max|w''| (0.012 m/s here: the 10 m sample lies between two nodes)."""
    length, amp = 30.0, 2.0
    obs, _ = env.reset(seed=0, options={"gust_length": length, "gust_amplitude": amp})
    w = lqg.gust_samples(length, amp, 200, model["dx"])
    _, _, _, c_meas, _, n = lqg.augmented(model, 10.0, preview=True)
    rows = c_meas[-3:]
    n_line = rows.shape[1] - n - 1
    interpolation = model["dx"] ** 2 / 8 * 0.5 * amp * (2 * np.pi / length) ** 2
    for k in range(60):
        x = np.zeros(rows.shape[1])
        x[n : n + n_line] = w[k : k + n_line]
        track = np.pi * amp / length * abs(env.unwrapped.out.position_g[0] - k * model["dx"])
        assert abs(3.0 * obs[13] - w[k]) < track + 1e-5, k
        assert np.abs(3.0 * (rows @ x) - 3.0 * obs[13:16]).max() < track + 1e-5 + interpolation
        obs, *_ = env.step(np.zeros(3))


def test_mpc_equals_the_lqg_where_no_limit_is_active(env, model):
    """On a weak gust (20 m, 0.2 m/s) the LQG's commands stay far inside the limits; the MPC
    with the LQR's terminal cost then solves the same problem: its commands equal the LQG's
    to 2 % of their largest (OSQP's tolerance over the horizon), and on a strong short gust
    (10 m, 3 m/s) it keeps every command within the deflection and rate limits."""
    from agents.mpc import GustMPC

    kw = {"r": 1.0, "gust_scale": 10.0, "moment_weight": 100.0, "preview": True}
    ctl, mpc = lqg.design_lqg(model, **kw), GustMPC(model, horizon=20, **kw)
    for gust, compare in (((20.0, 0.2), True), ((10.0, 3.0), False)):
        obs, _ = env.reset(seed=0, options={"gust_length": gust[0], "gust_amplitude": gust[1]})
        ctl.reset()
        mpc.reset()
        a_lqg, a_mpc = [], []
        for _ in range(60):
            a_lqg.append(ctl(obs))
            a_mpc.append(mpc(obs))
            obs, *_ = env.step(a_mpc[-1] if not compare else a_lqg[-1])
        a_lqg, a_mpc = np.array(a_lqg), np.array(a_mpc)
        if compare:
            assert np.abs(a_lqg).max() < 0.5
            assert np.abs(a_mpc - a_lqg).max() < 0.02 * np.abs(a_lqg).max()
        else:
            assert np.abs(a_mpc).max() <= 1.0 + 1e-3
            steps = np.abs(np.diff(np.vstack([np.zeros(3), a_mpc]), axis=0))
            limit = np.array([0.3, 0.3, 0.6])  # 60 deg/s × 0.05 s over 10, 10, 5 deg
            assert (steps <= limit + 1e-3).all(), steps.max(axis=0)
    assert np.mean(mpc.solve_ms) > 0


def test_bad_inputs_are_refused(model):
    with pytest.raises(ValueError, match="positive"):
        lqg.design_lqg(model, r=0.0)
    ctl = lqg.design_lqg(model, preview=True)
    with pytest.raises(ValueError, match="gust_preview"):
        ctl(np.zeros(13))


def test_committed_study_replays(env, model):
    """The chosen LQG designs (without, with preview), re-designed from the committed model
    and flown on the first evaluation gust, reproduce the committed reduction to 1e-3 (the
    repository's cross-CPU tolerance, docs/agents.md)."""
    data = json.loads(gs.RESULTS.read_text())
    cells = data["evaluation"]["modal-reduced"]["controllers"]
    for key, fam in data["lqg"].items():
        name = f"lqg-{key}-r{fam['chosen']['r']:g}"
        ctl = lqg.design_lqg(model, **gs.lqg_kwargs(fam["chosen"]))
        flown = gs.fly(env, ctl if fam["chosen"]["preview"] else gs.WithoutPreview(ctl),
                       gs.EVAL_SEEDS[0])  # fmt: skip
        stored = cells[name]["episodes_detail"][0]
        assert flown["seed"] == stored["seed"]
        assert flown["reduction"] == pytest.approx(stored["reduction"], abs=1e-3), name


def test_three_gain_law_and_the_preview_adapter():
    """The three-gain law's structure (both flaps −(k_M mean ΔM + k_α α + k_n Δn), elevator
    at trim) on a hand-made observation, and WithoutPreview hands a controller the first 13
    observations of the preview env's 16."""
    law = gs.three_gain_law([1.0, 0.5, 2.0])
    obs = np.zeros(13)
    obs[[0, 4, 5, 6]] = [0.1, 0.2, 0.3, 0.1]  # Δn, α, ΔM_R, ΔM_L
    expected = -(1.0 * 0.2 + 0.5 * 0.2 + 2.0 * 0.1)
    assert np.allclose(law(obs), [expected, expected, 0.0])
    seen = []
    wrapped = gs.WithoutPreview(lambda o: seen.append(np.asarray(o).size) or np.zeros(3))
    wrapped(np.zeros(16))
    assert seen == [13]
