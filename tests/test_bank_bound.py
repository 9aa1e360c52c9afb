"""The bank-tracking bound (agents/bank_bound.py).

Validation of the program against an independent solver: with the rate limit slack, the least
tracking error within the deflection limits is a bounded least-squares problem, which scipy's
``lsq_linear`` (bounded-variable least squares, Stark & Parker 1995) solves on its own; the two
optima agree to 1e-6 relative. With the rate limit binding, the history found respects both
limits and the dual bound lies below the primal value by less than 1e-6 relative (an
interior-point optimum). The replay: the committed bound of the first medium episode is
recomputed from the committed pulse responses, and its history re-flown through the env gives
the stored flown RMS (the simulation is deterministic: 1e-9 relative).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import toeplitz
from scipy.optimize import lsq_linear

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents import bank_bound  # noqa: E402


def _synthetic(n: int = 60):
    """A first-order roll lag to two inputs (rad per rad of a one-step pulse) and a step
    command of 20 deg at step 5."""
    k = np.arange(n)
    pulses = np.vstack([0.05 * (1 - 0.8 ** (k + 1)), -0.02 * (1 - 0.9 ** (k + 1))])
    command = np.where(k >= 5, np.radians(20.0), 0.0)
    return np.zeros(n), command, pulses, np.radians([10.0, 10.0])


def test_the_program_is_bounded_least_squares_when_the_rates_are_slack():
    phi0, command, pulses, dmax = _synthetic()
    n = len(phi0)
    hist, report = bank_bound.least_tracking_error(phi0, command, pulses, dmax, 10 * dmax)
    h = np.hstack([toeplitz(pulses[i], np.zeros(n)) * dmax[i] for i in range(2)])
    ref = lsq_linear(h, command - phi0, bounds=(-1.0, 1.0), method="bvls", tol=1e-12)
    assert np.abs(ref.x).max() == pytest.approx(1.0)  # the deflection limit binds
    reference = 2 * ref.cost  # lsq_linear's cost is ½ |h x − b|²
    assert report["objective"] == pytest.approx(reference, rel=1e-6)
    assert report["dual_objective"] == pytest.approx(reference, rel=1e-6)
    assert np.abs(hist).max() <= dmax.max() * (1 + 1e-9)
    flown = bank_bound.predict(phi0, pulses, hist)  # the history itself tracks that well
    assert np.sum((flown - command) ** 2) == pytest.approx(reference, rel=1e-6)


def test_a_binding_rate_limit_is_respected_and_the_dual_bounds_the_primal():
    phi0, command, pulses, dmax = _synthetic()
    step = np.radians([1.0, 1.0])
    slack, _ = bank_bound.least_tracking_error(phi0, command, pulses, dmax, 10 * dmax)
    hist, report = bank_bound.least_tracking_error(phi0, command, pulses, dmax, step)
    rates = np.abs(np.diff(np.vstack([np.zeros(2), hist]), axis=0))
    assert np.abs(np.diff(np.vstack([np.zeros(2), slack]), axis=0)).max() > 2 * step.max()
    assert (rates <= step * (1 + 1e-6)).all()
    assert np.abs(hist).max() == pytest.approx(dmax.max(), rel=1e-6)  # the full range is used
    assert report["dual_objective"] <= report["objective"] * (1 + 1e-9)
    assert report["dual_objective"] == pytest.approx(report["objective"], rel=1e-6)


@pytest.mark.skipif(not bank_bound.OUT.exists(), reason="bank_bound.json not generated")
def test_the_committed_bound_replays():
    data = json.loads(bank_bound.OUT.read_text())
    level = data["levels"]["medium"]
    row = level["episodes"][0]
    assert level["replay"]["seed"] == row["seed"]
    phi0, pulses = np.array(data["free"]), np.array(data["pulses"])
    dmax, dstep = np.array(data["limit_rad"]), np.array(data["rate_step_rad"])
    steps = data["steps"]
    venv = bank_bound._venv(1, "medium")
    venv.reset(seed=[row["seed"]])
    command = bank_bound.commanded(venv, steps, data["dt"])
    hist, report = bank_bound.least_tracking_error(phi0, command[0], pulses[:2], dmax[:2],
                                                   dstep[:2])  # fmt: skip
    assert report["dual_objective"] == pytest.approx(row["solver"]["dual_objective"], rel=1e-6)
    stored = np.zeros((1, steps, 3))
    stored[0, :, :2] = level["replay"]["history"]
    np.testing.assert_allclose(hist, stored[0, :, :2], rtol=0, atol=1e-5 * dmax.max())
    flown = bank_bound.fly(venv, stored, [row["seed"]])
    venv.close()
    rms = bank_bound.tracking_rms_deg(flown["phi"][0], command[0])
    assert rms == pytest.approx(row["flown_rms_deg"], rel=1e-9)
    summary = level["summary"]
    assert summary["mean_bound_rms_deg"] == pytest.approx(
        np.mean([r["bound_rms_deg"] for r in level["episodes"]]))
    for r in level["episodes"]:  # the bound lies below every shipped law's whole-episode error
        for name, v in r["references_rms_deg"].items():
            if r["references_termination"][name] is None:
                assert r["bound_rms_deg"] <= v, (r["seed"], name)
