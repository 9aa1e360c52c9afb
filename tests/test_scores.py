"""The v1 tasks' normalized scores (flexgym.envs.scores) and their shipped reference returns.

Verification: the score is (R − R_open)/(R_best − R_open) of the shipped table, 0 at the open
loop and 1 at the best reference; the table covers every v1 id and level, names its best
reference truly, and two rows replay (the open loop of RollRecovery-v1, medium, and the best
model-based gust reference at medium, re-flown on the same evaluation seeds: tolerance 1e-9
relative).
"""

from __future__ import annotations

import pytest
from flexgym.envs import LATEST
from flexgym.envs.scores import normalized_score, reference_scores

from agents.batch_eval import fly_batch, summary
from agents.reference_scores import LEVELS

TABLE = reference_scores()


def test_the_table_covers_every_v1_task_and_level():
    assert set(TABLE["tasks"]) == set(LATEST.values())
    for env_id, rows in TABLE["tasks"].items():
        assert set(rows) == set(LEVELS), env_id
        for row in rows.values():
            best = max(row["references"], key=row["references"].get)
            assert row["best_name"] == best and row["best"] == row["references"][best]
            assert row["open_loop"] == row["open_loop_run"]["mean_return"]


def test_scores_are_zero_at_the_open_loop_and_one_at_the_best_reference():
    for env_id, rows in TABLE["tasks"].items():
        for level, row in rows.items():
            assert normalized_score(env_id, level, row["open_loop"]) == pytest.approx(0.0)
            assert normalized_score(env_id, level, row["best"]) == pytest.approx(1.0)
            mid = 0.5 * (row["open_loop"] + row["best"])
            assert normalized_score(env_id, level, mid) == pytest.approx(0.5)


def test_unknown_ids_and_levels_are_refused_by_name():
    with pytest.raises(ValueError, match="no reference scores for 'flexgym/RollRecovery-v0'"):
        normalized_score("flexgym/RollRecovery-v0", "medium", 1.0)
    with pytest.raises(ValueError, match="at difficulty 'extreme'"):
        normalized_score(LATEST["RollRecovery"], "extreme", 1.0)


def test_the_open_loop_row_replays():
    env_id = LATEST["RollRecovery"]
    stored = TABLE["tasks"][env_id]["medium"]["open_loop_run"]
    again = summary(fly_batch(env_id, None, TABLE["episodes"], difficulty="medium"))
    assert again["mean_return"] == pytest.approx(stored["mean_return"], rel=1e-9)
    assert again["success_rate"] == stored["success_rate"]


def test_the_gust_references_are_the_model_based_designs_and_replay():
    """The gust task's 1 comes from the strongest references: the table holds the LQG, robust
    LQG and MPC of agents.policies.gust_references beside the static laws, and the medium
    level's best one, rebuilt from the committed data (gust_model_v1.json, gust_study.json)
    and re-flown on the same seeds, replays its mean return (tolerance 1e-9 relative)."""
    from agents.policies import gust_references

    env_id = LATEST["GustLoadAlleviation"]
    for level in LEVELS:
        assert {"lqg", "lqg-robust", "mpc"} <= set(TABLE["tasks"][env_id][level]["references"])
    row = TABLE["tasks"][env_id]["medium"]
    laws = gust_references()
    name = max((n for n in row["references"] if n in laws), key=row["references"].get)
    again = summary(fly_batch(env_id, laws[name], TABLE["episodes"], difficulty="medium"))
    assert again["mean_return"] == pytest.approx(row["references"][name], rel=1e-9)
