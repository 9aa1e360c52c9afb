"""agents.tune: the Optuna search scores trials on the validation episodes only and writes the
best trial as a loadable RL-Zoo entry (verification of the plumbing; the search's results are
in agents/results/tune_*.json)."""

from __future__ import annotations

import pytest

pytest.importorskip("optuna")

from agents.train import load_hyperparams, parse_hyperparams  # noqa: E402
from agents.tune import TRIAL_SEED, search, write_entry  # noqa: E402

BASE = """
flexgym/RollRecovery-v1:
  native_vec_env: true
  n_envs: 2
  n_timesteps: 256
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[16, 16])"
"""


def test_search_writes_the_best_validation_trial_as_an_rl_zoo_entry(tmp_path, monkeypatch):
    base = tmp_path / "ppo.yml"
    base.write_text(BASE)
    seeds = []
    import agents.tune as tune

    real_train = tune.train

    def spy(*args, **kwargs):
        seeds.append(kwargs["seed"])
        assert kwargs["n_evaluations"] == 2 and kwargs["hyperparams"]["n_epochs"] in (5, 10, 20)
        return real_train(*args, **kwargs)

    monkeypatch.setattr(tune, "train", spy)
    partial = []  # what a search cut short keeps: the trials so far after each one
    result = search("ppo", "flexgym/RollRecovery-v1", trials=3, steps=128, base=base,
                    fidelity="modal-linear", validations=2,
                    env_kwargs={"max_episode_steps": 30, "n_elements_semispan": 4,
                                "difficulty": "easy"}, on_trial=partial.append)  # fmt: skip
    assert [len(p["trials"]) for p in partial] == [1, 2, 3]
    assert partial[-1]["best"] == result["best"] and result["trials_planned"] == 3
    assert partial[0]["best"]["number"] == 0
    assert seeds == [TRIAL_SEED, TRIAL_SEED + 1, TRIAL_SEED + 2]  # never a shipped run's seed
    rows = result["trials"]
    assert len(rows) == 3 and all(r["state"] == "complete" for r in rows)
    best = max(rows, key=lambda r: r["score"])
    assert result["best"]["number"] == best["number"]
    entry = result["best"]["entry"]
    assert entry["learning_rate"] == pytest.approx(best["params"]["learning_rate"])
    path = write_entry("ppo", "flexgym/RollRecovery-v1", result["best"]["entry"], "test",
                       folder=tmp_path / "tuned")  # fmt: skip
    hp = parse_hyperparams(load_hyperparams("ppo", "flexgym/RollRecovery-v1", path))
    assert hp["native_vec_env"] and hp["n_envs"] == 2
    assert hp["algo_kwargs"]["n_steps"] == best["params"]["n_steps"]
    width = best["params"]["net_width"]
    assert hp["algo_kwargs"]["policy_kwargs"]["net_arch"]["pi"] == [width, width]


def test_the_command_line_writes_the_entry_only_after_the_search(tmp_path, monkeypatch):
    """The hyperparameter file is source (flexgym.provenance): written after a trial, it would
    make the next trial's results refuse to write as dirty, which stopped the first bank
    search after one trial. The results JSON is written after every trial, the entry once."""
    import agents.tune as tune

    events = []
    best = {"number": 0, "score": 1.0, "entry": {"n_steps": 64}}

    def fake_search(*args, on_trial, **kwargs):
        for k in range(2):
            on_trial({"trials": [{}] * (k + 1), "best": best})
        events.append("search done")
        return {"trials": [{}, {}], "best": best}

    class Prov:
        def write_json(self, path, data):
            events.append(f"json {len(data['trials'])}")

    monkeypatch.setattr(tune, "search", fake_search)
    monkeypatch.setattr(tune, "RESULTS", tmp_path)
    monkeypatch.setattr(tune.provenance, "start", lambda *a, **k: Prov())
    monkeypatch.setattr(tune, "write_entry", lambda *a, **k: events.append("entry") or "yml")
    tune.main(["--trials", "2"])
    assert events == ["json 1", "json 2", "search done", "json 2", "entry"]


def test_entries_of_two_tasks_keep_both_notes(tmp_path):
    for env_id, note in (("flexgym/RollRecovery-v1", "roll note"),
                         ("flexgym/BankTracking-v1", "bank note"),
                         ("flexgym/RollRecovery-v1", "roll again")):
        path = write_entry("ppo", env_id, {"n_steps": 64}, note, folder=tmp_path)
    text = path.read_text()
    assert "# flexgym/BankTracking-v1: bank note" in text
    assert "# flexgym/RollRecovery-v1: roll again" in text and "roll note" not in text
    assert set(load_hyperparams("ppo", "flexgym/BankTracking-v1", path)) == {"n_steps"}
