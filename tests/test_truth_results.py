"""Replay of benchmarks/results/truth_results.json: the speed work of issue 23 left the truth's
task metrics within 1 % of the code before it (the issue's tolerance, on the roll recovery time
and the peak root-moment increment), and the stored deviations follow from the stored runs."""

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.truth_results import (  # noqa: E402
    OUT,
    TOLERANCE,
    deviations,
    random_sensitivity,
)


def test_stored_deviations_replay_and_are_within_one_percent():
    data = json.loads(OUT.read_text())
    dev, changed = deviations(data["baseline"], data["current"])
    assert dev == data["deviation"] and changed == data["ending_changed"]
    assert data["tolerance"] == TOLERANCE == 0.01
    task = {k: d for k, d in dev.items() if " random roll" not in k}
    assert data["within_1_percent"] and max(task.values()) <= TOLERANCE
    # the random-command episode: its nudged-start spread is what the JSON says
    assert random_sensitivity(data["current"]) == data["random_sensitivity"]
    # the roll recovery times (agent-step resolution, 0.05 s) are unchanged
    assert all(v == 0.0 for k, v in dev.items() if k.endswith("time_to_recover"))
    # a run may only change its ending from a solver failure to a completed flight
    assert all(c["baseline"]["error"] and c["current"]["error"] is None for c in changed.values())
