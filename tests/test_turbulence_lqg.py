"""agents.turbulence_lqg: the turbulence task's LQG search. Verification: the committed choice is
the grid's best design without a departure, on the training seeds; the design carries the
chosen weights; the search pipeline flies the training seeds (never the evaluation seeds) of
every level at a coarse mesh."""

from __future__ import annotations

import json

import pytest

from agents import turbulence_lqg
from agents.study import EVAL_SEED

COARSE = {"structure": "modal", "aero": "linear", "n_elements_semispan": 4,
          "max_episode_steps": 10}  # fmt: skip


def test_committed_choice_is_the_best_design_without_departure():
    if not turbulence_lqg.OUT.exists():
        pytest.skip("agents/results/turbulence_lqg.json not produced yet")
    data = json.loads(turbulence_lqg.OUT.read_text())
    ok = [r for r in data["grid"] if r["departures"] == 0]
    best = max(ok, key=lambda r: r["mean_return"])
    assert data["chosen"] == best["weights"]
    assert data["training_seeds"][1] < EVAL_SEED
    info = turbulence_lqg.design().info
    assert {k: info[k] for k in data["chosen"]} == data["chosen"]


def test_search_flies_the_training_seeds_of_every_level(monkeypatch):
    flown = []
    real = turbulence_lqg.fly_batch

    def spy(env_id, policy, episodes, first_seed, **kwargs):
        flown.append((env_id, first_seed, episodes, kwargs["difficulty"]))
        return real(env_id, policy, episodes, first_seed=first_seed, **kwargs)

    monkeypatch.setattr(turbulence_lqg, "fly_batch", spy)
    grid = {"gust_scale": (762.0,), "r": (10.0, 100.0), "moment_weight": (1.0,),
            "sensor_noise": (0.3,)}  # fmt: skip
    data = turbulence_lqg.search(2, grid, refine=False, **COARSE)
    assert len(data["grid"]) == 2 and data["chosen"] in [r["weights"] for r in data["grid"]]
    assert {f[0] for f in flown} == {turbulence_lqg.TASK}
    assert {f[1] for f in flown} == {0} and {f[2] for f in flown} == {2}
    assert sorted({f[3] for f in flown}) == sorted(turbulence_lqg.LEVELS)
    assert len(flown) == 3 * 3  # the open loop and two designs, at every level


def test_refinement_brackets_the_best_design():
    grid = turbulence_lqg.refinement({"gust_scale": 762.0, "r": 100.0, "moment_weight": 1.0,
                                      "sensor_noise": 0.3})  # fmt: skip
    assert grid == {"gust_scale": (254.0, 762.0), "r": (33.3, 100.0, 300.0),
                    "moment_weight": (0.333, 1.0, 3.0), "sensor_noise": (0.1, 0.3, 0.9)}


def test_reward_terms_add_up_to_the_episode_reward():
    """The decomposition's terms, summed, are the cost the env's rewards charged (every step's
    cost is below the reward's clip at 1 here); the open loop spends no effort."""
    import gymnasium as gym
    import numpy as np

    kwargs = {**COARSE, "max_episode_steps": 12}
    controller = lambda obs: np.array([0.4, -0.3, 0.2])  # noqa: E731
    controller.reset = lambda: None
    terms = turbulence_lqg.reward_terms(controller, "medium", 2, **kwargs)
    env = gym.make(turbulence_lqg.TASK, difficulty="medium", **kwargs)
    rewards = []
    for seed in (0, 1):
        env.reset(seed=seed)
        for _ in range(12):
            rewards.append(env.step(np.array([0.4, -0.3, 0.2], np.float32))[1])
    assert max(rewards) < 1.0 and min(rewards) > 0.0
    assert sum(terms.values()) == pytest.approx(1.0 - np.mean(rewards), rel=1e-6)
    assert terms["effort"] == pytest.approx(0.05 * (0.16 + 0.09 + 0.04) / 3, rel=1e-6)
    open_loop = turbulence_lqg.reward_terms(None, "medium", 1, **kwargs)
    assert open_loop["effort"] == 0.0 and open_loop["rate"] == 0.0
