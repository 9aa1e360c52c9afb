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
#: the columns of the evaluation grid (docs/agents.md), fastest first
STUDY_FIDELITIES = ("modal-linear", "modal-reduced", "mean-axes-linear", "modal-nonlinear",
                    "mean-axes-nonlinear", "nonlinear-nonlinear")  # fmt: skip


def episodes_per_member(fidelity: str, rl: bool) -> int:
    """The episodes each member of a cell flies, as the committed cells hold them: 50 at the
    Eq. 14 columns and for the classical laws under the nonlinear UVLM, 17 per RL seed there,
    17 for every member at mean-axes-nonlinear (the column flown last)."""
    if fidelity == "mean-axes-nonlinear":
        return 17
    if fidelity.endswith("-nonlinear") and rl:
        return 17
    return 50
