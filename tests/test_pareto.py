"""The roll effort/return front (agents/pareto.py): designs from committed data, results replay.

Verification: the family's r = 4 member is the shipped LQR itself (the same Riccati solution on
the same committed model and weights; tolerance 1e-9), and one stored row re-flies to 1e-9
(the same evaluation seeds through the native vector env at modal-reduced).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.batch_eval import fly_batch, summary
from agents.classical import ROLL_ID
from agents.pareto import OUT, TASK, lqr_family
from agents.policies import classical_policy


def test_the_family_contains_the_shipped_lqr():
    shipped = classical_policy(ROLL_ID, "lqr")
    family = lqr_family((4.0,))
    np.testing.assert_allclose(family["lqr r=4"].gain, shipped.gain, rtol=1e-9, atol=1e-12)


def test_a_stored_row_replays():
    data = json.loads(OUT.read_text())
    stored = data["levels"]["medium"]["lqr r=16"]
    again = summary(fly_batch(TASK, lqr_family((16.0,))["lqr r=16"], data["episodes"],
                              difficulty="medium"))  # fmt: skip
    assert again["mean_return"] == pytest.approx(stored["mean_return"], rel=1e-9)
    assert again["recovered"] == stored["recovered"]
