"""agents.range_study: a v1 task over its whole range (every level, training and held-out
aircraft). Verification: the committed results follow from their own episodes (normalized
scores from the returns by flexgym.envs.scores, the statistics recomputed), and the pipeline,
flown at a coarse mesh, scores one episode per aircraft of each set in every cell (the
native vector env's aircraft assignment is tested in tests/test_randomization.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from flexgym.envs.base import HELD_OUT_VARIANTS, TRAINING_VARIANTS
from flexgym.envs.scores import normalized_score

from agents.range_study import STUDIES, algorithm_statistics, fly_cells

COARSE = {"structure": "modal", "aero": "linear", "n_elements_semispan": 4,
          "max_episode_steps": 40}  # fmt: skip


@pytest.mark.parametrize("study", ["roll", "gust", "bank", "turbulence"])
def test_committed_results_follow_from_their_episodes(study):
    st = STUDIES[study]
    if not st.out.exists():
        pytest.skip(f"{st.out.name} not produced yet")
    data = json.loads(st.out.read_text())
    assert data["task"] == st.task
    for key, cell in data["cells"].items():
        level, aircraft = key.split("/")
        n = data["episodes_per_aircraft"] * (9 if aircraft == "train" else 8)
        for name, c in cell.items():
            assert len(c["scores"]) == n, (key, name)
            mean = normalized_score(st.task, level, c["summary"]["mean_return"])
            assert np.mean(c["scores"]) == pytest.approx(mean, rel=1e-9, abs=1e-9)
    again = algorithm_statistics(data["cells"], st.references, st.algorithms)
    for algo, s in data["statistics"]["algorithms"].items():
        assert again["algorithms"][algo]["iqm_score_all"] == pytest.approx(s["iqm_score_all"])
        assert again["algorithms"][algo]["probability_of_improvement"] == pytest.approx(
            s["probability_of_improvement"]
        )


@pytest.mark.parametrize("study", ["roll", "gust", "bank", "turbulence"])
def test_the_pipeline_flies_every_cell_on_its_aircraft(study, monkeypatch):
    import agents.range_study as range_study

    task = STUDIES[study].task
    flown = []
    real = range_study.fly_batch
    monkeypatch.setattr(
        range_study,
        "fly_batch",
        lambda env_id, *a, **k: flown.append(env_id) or real(env_id, *a, **k),
    )
    zero = lambda obs: np.zeros(3, np.float32)  # noqa: E731
    full = lambda obs: np.ones(3, np.float32)  # noqa: E731
    cells = fly_cells({"open loop": None, "zero": zero, "full": full}, 1, levels=("easy",),
                      task=task, **COARSE)  # fmt: skip
    assert set(cells) == {"easy/train", "easy/test"}
    for key, variants in (("easy/train", TRAINING_VARIANTS), ("easy/test", HELD_OUT_VARIANTS)):
        c = cells[key]
        assert len(c["zero"]["scores"]) == len(variants)
        # zero action = the open loop, episode for episode (same seeds, same aircraft)
        np.testing.assert_allclose(c["zero"]["scores"], c["open loop"]["scores"])
        assert c["full"]["summary"]["mean_effort"] == pytest.approx(1.0)
        assert c["full"]["summary"]["mean_return"] != c["zero"]["summary"]["mean_return"]
    assert set(flown) == {task}


@pytest.mark.parametrize("study", ["roll", "gust", "bank", "turbulence"])
def test_the_docs_table_is_the_committed_results(study):
    from agents.range_study import doc_block, markdown_table

    st = STUDIES[study]
    if not st.out.exists():
        pytest.skip(f"{st.out.name} not produced yet")
    assert doc_block(marker=st.marker) == markdown_table(json.loads(st.out.read_text()))
