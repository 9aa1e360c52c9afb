"""agents.transfer_study: every controller at every fidelity column on the same episodes.
Verification: the Eq. 14 columns fly through the native vector env and the nonlinear-aero ones
through SyncVectorEnv, episode for episode as one env flown by hand; the statistics pool the
seeds and measure each column's change from modal-reduced; the docs table is the committed
columns'."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from flexgym.envs.scores import normalized_score

from agents.range_study import STUDIES
from agents.study import EVAL_SEED
from agents.transfer_study import (
    HOME,
    column_path,
    doc_block,
    fly_column,
    load_columns,
    markdown_table,
    statistics,
)

COARSE = {"n_elements_semispan": 4}
TASK = "flexgym/RollRecovery-v1"


def test_an_eq14_column_scores_every_controller_on_the_same_episodes():
    zero = lambda obs: np.zeros(3, np.float32)  # noqa: E731
    full = lambda obs: np.ones(3, np.float32)  # noqa: E731
    cells = fly_column({"open loop": None, "zero": zero, "full": full}, TASK, "mean-axes-linear",
                       episodes=2, levels=("easy",), max_episode_steps=20, **COARSE)  # fmt: skip
    c = cells["easy"]
    np.testing.assert_allclose(c["zero"]["scores"], c["open loop"]["scores"])
    assert c["full"]["summary"]["mean_effort"] == pytest.approx(1.0)
    assert c["full"]["scores"] != c["zero"]["scores"]


def test_the_truth_column_flies_each_episode_as_one_env_by_hand():
    steps = 3
    policy = lambda obs: np.array([0.5, -0.2, 0.1], np.float32)  # noqa: E731
    cells = fly_column({"law": policy}, TASK, "nonlinear-nonlinear", episodes=2,
                       levels=("easy",), max_episode_steps=steps, **COARSE)  # fmt: skip
    for i, got in enumerate(cells["easy"]["law"]["scores"]):
        env = gym.make(TASK, structure="nonlinear", aero="nonlinear", difficulty="easy",
                       max_episode_steps=steps, **COARSE)  # fmt: skip
        obs, _ = env.reset(seed=EVAL_SEED + i)
        total = 0.0
        for _ in range(steps):
            obs, r, term, trunc, _ = env.step(policy(obs))
            total += r
            if term or trunc:
                break
        env.close()
        assert got == pytest.approx(normalized_score(TASK, "easy", total), rel=1e-12)


def _cells(shift: float) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for level in ("easy", "hard"):
        out[level] = {}
        for name in ("open loop", *STUDIES["roll"].references):
            out[level][name] = {"scores": list(rng.uniform(0, 1, 4)),
                                "summary": {"success_rate": 0.5}}  # fmt: skip
        for seed in range(2):
            out[level][f"ppo (whole range) seed{seed}"] = {
                "scores": list(0.8 + shift + 0.01 * rng.standard_normal(4)),
                "summary": {"success_rate": 1.0}}
    return out


def test_statistics_pool_the_seeds_and_measure_the_change_from_home():
    stats = statistics({HOME: _cells(0.0), "modal-linear": _cells(-0.2)}, STUDIES["roll"])
    ppo = stats["algorithms"]["ppo (whole range)"]
    assert ppo[HOME]["seeds"] == 2 and ppo[HOME]["iqm_score"] == pytest.approx(0.8, abs=0.02)
    assert ppo["modal-linear"]["change_from_home"] == pytest.approx(-0.2, abs=0.02)
    assert ppo[HOME]["change_from_home"] == 0.0
    assert "sac (whole range)" not in stats["algorithms"]  # no seeds flown: no row
    table = markdown_table({HOME: _cells(0.0), "modal-linear": _cells(-0.2)}, STUDIES["roll"])
    assert "| ppo (whole range), 2 seeds |" in table and "(-0.2" in table


def test_unknown_columns_are_refused():
    with pytest.raises(ValueError, match="unknown column"):
        column_path("roll", "modal-exact")


@pytest.mark.parametrize("task", ["roll", "gust", "bank"])
def test_the_docs_table_is_the_committed_columns(task):
    columns = load_columns(task)
    if not columns:
        pytest.skip(f"no column of {task} committed yet")
    assert doc_block(task) == markdown_table(columns, STUDIES[task])
