"""Normalized scores of the v1 tasks: 0 = the open loop (surfaces at trim), 1 = the best reference
controller, per level, on the evaluation seeds at the fast fidelity.

The reference returns are measured by ``python -m agents.reference_scores`` (which flies the open
loop and every reference controller of agents/ on each task and level) and shipped with the
package as ``reference_scores.json``; docs/envs.md tables them. A score above 1 beats the best
reference; the scale is the episode return, so it rewards what the task's reward rewards.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

REFERENCE_FILE = Path(__file__).with_name("reference_scores.json")


@cache
def reference_scores() -> dict:
    """{env id: {difficulty: {"open_loop": mean return, "best": mean return, "best_name": ...,
    "references": {name: mean return}, ...}}} as measured (with its provenance)."""
    if not REFERENCE_FILE.exists():
        raise FileNotFoundError(
            f"{REFERENCE_FILE} is missing: run python -m agents.reference_scores"
        )
    return json.loads(REFERENCE_FILE.read_text())


def normalized_score(env_id: str, difficulty: str, episode_return: float) -> float:
    """(R − R_open) / (R_best − R_open) of an episode return R on a v1 task's level."""
    table = reference_scores()["tasks"]
    if env_id not in table:
        raise ValueError(f"no reference scores for {env_id!r}; known: {sorted(table)}")
    if difficulty not in table[env_id]:
        raise ValueError(f"no reference scores for {env_id} at difficulty {difficulty!r}; "
                         f"known: {sorted(table[env_id])}")  # fmt: skip
    row = table[env_id][difficulty]
    return (float(episode_return) - row["open_loop"]) / (row["best"] - row["open_loop"])
