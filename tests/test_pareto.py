"""The roll and bank effort/return fronts (agents/pareto.py): designs from committed data,
results replay.

Verification: the roll family's r = 4 member is the shipped LQR itself (the same Riccati
solution on the same committed model and weights; tolerance 1e-9), and one stored row of each
front re-flies to 1e-9 (the same evaluation seeds through the native vector env at
modal-reduced). The bank LQR's feedforward holds the model's steady bank exactly (1e-9), and its
closed loop on the model settles on the command (1e-6 after 60 s).

Validation of the model's steady bank against flight mechanics: in a steady level turn the
body yaw rate is r = g sin φ cos θ / V, g φ / V to first order (a linear model's
prediction), 6.54 deg/s per 20 deg of bank at the trim's 30 m/s. The identified model is a
least-squares fit of a four-state model to an excitation record, not a derivation, so its
steady turn is held to 10 % (measured 2.8 % low).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.batch_eval import fly_batch, summary
from agents.classical import BANK_ID, ROLL_ID
from agents.pareto import BANK_OUT, OUT, TASK, bank_lqr_family, lateral_model, lqr_family
from agents.policies import classical_policy


def test_the_family_contains_the_shipped_lqr():
    shipped = classical_policy(ROLL_ID, "lqr")
    family = lqr_family((4.0,))
    np.testing.assert_allclose(family["lqr r=4"].gain, shipped.gain, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    "task, out, family, r",
    [(TASK, OUT, lqr_family, 16.0), (BANK_ID, BANK_OUT, bank_lqr_family, 4.0)],
    ids=["roll", "bank"],
)
def test_a_stored_row_replays(task, out, family, r):
    if not out.exists():
        pytest.skip(f"{out.name} not produced yet")
    data = json.loads(out.read_text())
    name = f"lqr r={r:g}"
    stored = data["levels"]["medium"][name]
    again = summary(fly_batch(task, family((r,))[name], data["episodes"], difficulty="medium"))
    assert again["mean_return"] == pytest.approx(stored["mean_return"], rel=1e-9)
    assert again["recovered"] == stored["recovered"]
    assert again["success_rate"] == stored["success_rate"]


def test_the_bank_lqr_holds_the_models_steady_bank_and_tracks_on_the_model():
    _, a, b, _ = lateral_model()
    law = bank_lqr_family((1.0,))["lqr r=1"]
    steady = law.info["steady_bank_per_unit_command"]
    xi, u = np.array(steady["xi"]), np.array(steady["u"])
    np.testing.assert_allclose(a @ xi + b @ u, xi, atol=1e-9)
    assert xi[0] == pytest.approx(1.0, abs=1e-12)
    # two surfaces hold one bank: a one-parameter family, of which the least-norm member
    n, m = b.shape
    lhs = np.vstack([np.hstack([a - np.eye(n), b]), np.eye(1, n + m)])
    assert np.linalg.matrix_rank(lhs) == n + m - 1
    null = np.linalg.svd(lhs)[2][-1]
    assert abs(null @ np.r_[xi, u]) < 1e-9  # no component along the family's direction
    # the linear closed loop on the model, one unit of bank commanded from level flight
    obs = np.zeros(19)
    obs[15] = 1.0  # φ_c / 20 deg
    state = np.zeros(a.shape[0])
    for _ in range(1200):  # 60 s at the task's 0.05 s
        obs[[0, 2, 4, 5, 10, 11]] = state
        action = law(obs)
        assert abs(action[2]) < 1e-12  # no ΔV, Δθ in a lateral model: the elevator rests
        state = a @ state + b @ action[:2]
    np.testing.assert_allclose(state, xi, atol=1e-6)


def test_the_bank_models_steady_turn_is_the_flight_mechanics_one():
    import math

    xi = np.array(bank_lqr_family((1.0,))["lqr r=1"].info["steady_bank_per_unit_command"]["xi"])
    phi = math.radians(20.0)  # one observation unit of bank
    r_turn = math.degrees(9.81 * phi / 30.0)  # deg/s, first order
    assert xi[2] * 10.0 == pytest.approx(r_turn, rel=0.10)  # r observed in units of 10 deg/s
    assert xi[2] > 0  # a right bank turns right


def test_the_bank_references_are_the_top_of_the_training_sweep():
    """The bank task's LQR references (agents.reference_scores) include the r with the best
    medium + hard return on the training seeds, and none lies off the top of that sweep."""
    from agents.pareto import BANK_TRAINING_OUT
    from agents.reference_scores import MODEL_BASED

    data = json.loads(BANK_TRAINING_OUT.read_text())
    assert data["seeds"] == "0..11"  # training seeds: disjoint from the evaluation's 1000+
    total = {name: sum(data["levels"][lv][name]["mean_return"] for lv in ("medium", "hard"))
             for name in data["levels"]["medium"] if name.startswith("lqr")}  # fmt: skip
    chosen = set(MODEL_BASED[BANK_ID]())
    assert max(total, key=total.get) in chosen
    best = max(total.values())
    assert all(total[name] > best - 10.0 for name in chosen)  # within 1 % of the best
