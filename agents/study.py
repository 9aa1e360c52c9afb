"""What the evaluation study is: where its results live, its tasks, its evaluation seeds and the
excursions every episode records. Shared by the evaluator (:mod:`agents.evaluate`) and the
report (:mod:`agents.report`), which imports it rather than the evaluator."""

from __future__ import annotations

from pathlib import Path

from agents.classical import GLA_ID, ROLL_ID

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "agents" / "results"
TASKS = {"roll": ROLL_ID, "gla": GLA_ID}
EVAL_SEED = 1000  # evaluation episodes use seeds EVAL_SEED + i (training used 0-2 and 10000+)
RECOVERED_DEG = 1.0
#: the largest excursions of an episode that run_episode records
EXCURSIONS = ("altitude_excursion_m", "pitch_excursion_deg", "max_tip_deflection_m")
