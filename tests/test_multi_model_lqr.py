"""agents.multi_model_lqr: the one roll gain for the nine training aircraft.

Reference (validation): python-control's ``dlqr`` (the discrete Riccati equation), which the
multi-model design must reproduce for one model, since the LQR gain minimizes tr(P X0) for every
X0 > 0. Verification: the analytic gradient against central differences, the cost's infinite
value for a destabilizing gain, the committed models' replay."""

from __future__ import annotations

import numpy as np
import pytest

control = pytest.importorskip("control")

from agents.multi_model_lqr import (  # noqa: E402
    MODELS_FILE,
    Q_DIAG,
    DesignError,
    cost_and_gradient,
    design,
    identify_models,
    load_models,
)


def test_one_model_gives_the_riccati_gain():
    """From a perturbed start the optimizer must walk back to dlqr's gain (tolerance 1e-5 of
    its largest entry: L-BFGS stops at a relative cost reduction of round-off)."""
    a, b = load_models()[0]
    k_ref = np.asarray(control.dlqr(a, b, np.diag(Q_DIAG), 4.0 * np.eye(2))[0])
    k, info = design([(a, b)], 4.0, k0=1.05 * k_ref)
    assert np.abs(k - k_ref).max() < 1e-5 * np.abs(k_ref).max()
    assert info["cost"] <= info["start_cost"]


def test_gradient_matches_central_differences():
    models = load_models()[:3]
    q, r, x0 = np.diag(Q_DIAG), 2.0 * np.eye(2), np.eye(6)
    k = np.asarray(control.dlqr(*models[0], q, r)[0])
    _, g = cost_and_gradient(k, models, q, r, x0)
    h, fd = 1e-6, np.zeros_like(k)
    for idx in np.ndindex(k.shape):
        e = np.zeros_like(k)
        e[idx] = h
        fd[idx] = (cost_and_gradient(k + e, models, q, r, x0)[0]
                   - cost_and_gradient(k - e, models, q, r, x0)[0]) / (2 * h)  # fmt: skip
    # off the optimum of the three models the gradient is not small: a real comparison
    assert np.abs(g).max() > 1e-2
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(g).max())


def test_a_destabilizing_gain_costs_infinity_and_cannot_start_a_design():
    a, b = load_models()[0]
    q, r = np.diag(Q_DIAG), np.eye(2)
    k_bad = -10.0 * np.asarray(control.dlqr(a, b, q, r)[0])
    assert cost_and_gradient(k_bad, [(a, b)], q, r, np.eye(6))[0] == np.inf
    with pytest.raises(DesignError, match="does not stabilize"):
        design([(a, b)], 1.0, k0=k_bad)


def test_the_multi_model_gain_is_no_worse_on_the_nine_models_and_stabilizes_each():
    models = load_models()
    assert len(models) == 9
    k, info = design(models, 8.0)
    assert info["cost"] <= info["start_cost"]
    assert max(info["closed_loop_spectral_radii"]) < 1.0
    q, r = np.diag(Q_DIAG), 8.0 * np.eye(2)
    k_nominal = np.asarray(control.dlqr(*models[0], q, r)[0])
    # each model's own Riccati gain is a lower bound on its cost: the mean of those bounds is
    # the best any one gain could do
    bound = np.mean([cost_and_gradient(np.asarray(control.dlqr(a, b, q, r)[0]), [(a, b)], q, r,
                                       np.eye(6))[0] for a, b in models])  # fmt: skip
    j_nominal = cost_and_gradient(k_nominal, models, q, r, np.eye(6))[0]
    assert bound <= info["cost"] <= j_nominal


def test_the_committed_nominal_model_replays():
    """Re-identify the nominal aircraft (the first committed model) on today's code: the same
    record gives the same least-squares model (tolerance 1e-8 of the entries' scale)."""
    import json

    from flexgym.envs.base import NOMINAL

    committed = json.loads(MODELS_FILE.read_text())["models"][0]
    fresh = identify_models(variants=(NOMINAL,), fidelity=json.loads(
        MODELS_FILE.read_text())["fidelity"])[0]  # fmt: skip
    for key in ("A", "B"):
        ref = np.array(committed[key])
        assert np.abs(np.array(fresh[key]) - ref).max() < 1e-8 * np.abs(ref).max()


def test_committed_comparison_agrees_with_the_range_study_and_the_designs():
    """agents/results/multi_model_lqr.json: its nominal family flew the range study's episodes
    (agents/results/range_study.json, another commit and run: the same mean scores to 1e-12),
    and its designs are today's (the same optimum cost to 1e-9)."""
    import json

    from agents.multi_model_lqr import family
    from agents.study import RESULTS

    data = json.loads((RESULTS / "multi_model_lqr.json").read_text())
    study = json.loads((RESULTS / "range_study.json").read_text())["cells"]
    for key, cell in data["cells"].items():
        for name in ("lqr r=2", "lqr r=4", "lqr r=8"):
            assert cell[name]["mean_score"] == pytest.approx(
                np.mean(study[key][name]["scores"]), abs=1e-12)
    for name, law in family().items():
        r = name.split(" ")[1]
        assert law.info["cost"] == pytest.approx(data["designs"][r]["multi_model"]["cost"],
                                                 rel=1e-9)  # fmt: skip
