"""Replay: a short slice of every validation script against the committed results files.

The docs quote validation/results/*; these tests re-run the first part of each script's
computation through the script's own functions (nothing is written) and compare with the stored
files, so that a results file cannot silently stop being what the committed code produces (the
HALE roll results once came from an uncommitted edit, see docs/hale.md "Provenance").

Tolerance ``RTOL`` = 1e-5 of each column's largest magnitude over the slice. Why: the same code
on the same inputs repeats its floating-point operations, so what remains is the files' rounding
(9 significant digits for the HALE, 7 for the FMB: ≤ 5e-8) and, on another machine or library
build, round-off amplified by the iterative solvers (Newton to 1e-9, coupling to 1e-3 but
deterministically). Measured across CPU types (files written on an AVX2 machine, replayed on an
AVX-512 one, 2026-12-20: other SIMD reductions and BLAS kernels in the trim and the modes): up
to 1.1e-6 (the tip accelerations, second differences of the displacements), 6.7e-7 (q) and
3e-7 (altitude), with the same coupling pass counts; the tolerance was 1e-6 until then and
failed there. The changes this test exists to catch are larger: measured on the first
second of the σ = 1.5, pdih = 1/4 nonlinear roll (worst column, relative to its scale), the
momentum projection that produced the old results moves it by 9e-2, one coupling pass instead
of four by 0.2, a coupling tolerance of 1e-4 instead of 1e-3 by 4e-2, a free wake by 0.7,
Newmark α = 0.02 instead of 0.01 by 4e-3, 10 instead of 20 wake rows by 1e-2; 40 instead of 20
moves it by 1.2e-6, which was just caught at 1e-6 and is not at 1e-5: it is below what two CPU
types agree to. A Newton tolerance of 1e-7 instead of 1e-9 changes nothing (Newton converges far
past either). The integer coupling-iteration and Newton-iteration columns may
differ by one in at most 5% of the steps (a convergence test met by a round-off margin); the
momentum projection changed them in most steps.

Besides code-against-file, two file-against-file checks cost nothing: the convergence study's
reference variant is the roll script's σ = 1.5 nonlinear case (same settings, must be the same
numbers), and the FMB σ-sweep's σ = 50 errors must follow from the spiral script's histories.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "validation" / "results"
sys.path.insert(0, str(ROOT / "validation"))

RTOL = 1e-5  # of each column's max |value| over the slice (module docstring)
ABS_FLOOR = 1e-6  # smallest column scale (SI units): below it a column is round-off
ROLL_SLICE_S = 1.0


def _load(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _assert_same(new: np.ndarray, stored: np.ndarray, columns: list[str], counts: set[str],
                 what: str) -> None:  # fmt: skip
    """Float columns within RTOL of the column's scale; iteration ``counts`` (nearly) equal.

    A column's scale is at least ABS_FLOOR: some columns are pure round-off (the FMB's
    out-of-plane rates, 1e-15 rad/s). An iteration count may differ by one in a few steps
    (≤ 5%), where a convergence test is met by a round-off margin on another machine."""
    assert new.shape == stored.shape, f"{what}: shape {new.shape} vs stored {stored.shape}"
    worst = (0.0, "")
    for k, name in enumerate(columns):
        if name in counts:
            d = np.abs(new[:, k] - stored[:, k])
            assert d.max() <= 1 and np.mean(d > 0) <= 0.05, f"{what}: {name} differs"
            continue
        scale = max(float(np.abs(stored[:, k]).max()), ABS_FLOOR)
        err = float(np.abs(new[:, k] - stored[:, k]).max()) / scale
        worst = max(worst, (err, name))
    assert worst[0] <= RTOL, f"{what}: column {worst[1]} differs by {worst[0]:.2e} of its scale"


# ---- HALE roll (validation/hale_roll.py) -------------------------------------------------------
def _roll_cases():
    from hale_roll import CASES, case_name

    return [pytest.param(*c, id=case_name(*c)) for c in CASES]


@pytest.mark.parametrize("pdih, sigma, fidelity", _roll_cases())
def test_hale_roll_first_second_replays(pdih, sigma, fidelity):
    import hale_roll

    name = hale_roll.case_name(pdih, sigma, fidelity)
    columns, stored = _load(RESULTS / f"hale_roll_{name}.csv")
    n = int(round(ROLL_SLICE_S / 0.05))
    run = hale_roll.simulate(pdih, sigma, fidelity, t_end=ROLL_SLICE_S, dt=0.05)
    _assert_same(run["rows"], stored[: n + 1], columns, {"coupling_iterations"}, name)


def test_hale_roll_summary_matches_its_histories():
    # the JSON's per-case summary is the summary of the committed CSV, from one clean commit
    # (the summary was taken from the full-precision rows, the CSV keeps 9 digits: rtol 1e-6)
    import hale_roll

    summary = json.loads((RESULTS / "hale_roll.json").read_text())
    commits = {c["git_commit"] for c in summary["cases"].values()}
    assert len(commits) == 1 and "unknown" not in commits, commits
    assert not any(c["git_dirty"] for c in summary["cases"].values())
    for p, s, f in hale_roll.CASES:
        case = summary["cases"][hale_roll.case_name(p, s, f)]
        for key, value in hale_roll.summarize(hale_roll.load_rows(p, s, f)).items():
            assert np.allclose(case[key], value, rtol=1e-6, atol=1e-9), (p, s, f, key)


# ---- convergence study (validation/hale_convergence.py) ----------------------------------------
@pytest.mark.parametrize("variant", ["dt0.1_w10_it4", "dt0.05_w20_it1"])
def test_hale_convergence_first_second_replays(variant):
    import hale_convergence

    name, dt, wake, iters = next(v for v in hale_convergence.VARIANTS if v[0] == variant)
    columns, stored = _load(RESULTS / f"hale_convergence_{name}.csv")
    rows, failure = hale_convergence.simulate(dt, wake, iters, ROLL_SLICE_S)
    assert failure is None
    n = int(round(ROLL_SLICE_S / dt))
    _assert_same(rows, stored[: n + 1], columns, {"coupling_iterations"}, name)


def test_convergence_reference_is_the_roll_case():
    # dt 0.05 s, 20 wake rows, 4 coupling passes = hale_roll.py's σ = 1.5, pdih = 1/4 nonlinear
    columns, conv = _load(RESULTS / "hale_convergence_dt0.05_w20_it4.csv")
    _, roll = _load(RESULTS / "hale_roll_p0.25_s1.5_nonlinear.csv")
    _assert_same(conv, roll[: len(conv)], columns, {"coupling_iterations"}, "conv vs roll")


# ---- trim sweep (validation/hale_trim_sweep.py) ------------------------------------------------
def test_hale_trim_sweep_first_trim_replays():
    # the sweep's first trim of a pdih is the cold-started stiffest one: replayable alone
    import hale_trim_sweep

    with (RESULTS / "hale_trim.csv").open() as fh:
        stored = next(r for r in csv.DictReader(fh) if float(r["pdih"]) == 0.25)
    sigma = float(stored["sigma"])
    assert sigma == max(hale_trim_sweep.SIGMA)
    tol = json.loads((RESULTS / "hale_trim.json").read_text())["settings"]["tol"]
    (row,) = hale_trim_sweep.sweep((0.25,), (sigma,), tol)
    for key in ("alpha_deg", "elevator_deg", "thrust_N", "tip_m"):
        assert row[key] == pytest.approx(float(stored[key]), rel=RTOL, abs=1e-12), key
    assert row["iterations"] == int(stored["iterations"])


# ---- Patil wing statics (validation/patil_static.py) -------------------------------------------
@pytest.mark.parametrize("gravity", [False, True])
def test_patil_static_reference_case_replays(gravity):
    import patil_static

    settings = json.loads((RESULTS / "patil_static.json").read_text())["settings"]
    with (RESULTS / "patil_static.csv").open() as fh:
        stored = next(r for r in csv.DictReader(fh) if r["span_model"] == "half"
                      and float(r["speed"]) == 25.0 and float(r["alpha_deg"]) == 2.0
                      and int(r["gravity"]) == int(gravity) and int(r["M"]) == 8
                      and int(r["elements"]) == 16)  # fmt: skip
    row = patil_static.solve_case(25.0, 2.0, gravity, 8, 16, settings["rho"], "half")
    for key in ("tip_x", "tip_y", "tip_z_up", "tip_twist_deg", "lift_N", "rigid_lift_N"):
        assert row[key] == pytest.approx(float(stored[key]), rel=RTOL), key


# ---- FMB spiral (validation/fmb_spiral.py) and its σ sweep -------------------------------------
@pytest.mark.parametrize("model", ["nonlinear", "modal", "mean-axes"])
def test_fmb_spiral_first_10_s_replay(model):
    import fmb_spiral

    columns, stored = _load(RESULTS / f"fmb_spiral_{model}_prescribed_pR1.csv")
    meta = json.loads((RESULTS / "fmb_spiral.json").read_text())["cases"][0]
    assert (meta["p_r"], meta["speed"]) == (1.0, "prescribed")
    kw = {k: meta[k] for k in ("sigma", "n_elements", "dt")}
    # results stored before the rename call the Newmark damping "alpha"
    kw["newmark_damping"] = meta["newmark_damping"] if "newmark_damping" in meta else meta["alpha"]
    h = fmb_spiral.RUNNERS[model](p_r=1.0, speed="prescribed", t_end=10.0, **kw)
    rows = fmb_spiral.history_rows(h)
    _assert_same(rows, stored[: len(rows)], columns, {"newton_iterations"}, f"FMB {model}")


def test_fmb_sigma_sweep_follows_from_the_spiral_histories():
    # ε at σ = 50 from the spiral CSVs (7 digits: ε to ~1e-6) = the sweep's stored ε
    from fmb_spiral import relative_error_norm

    _, sweep = _load(RESULTS / "fmb_sigma_sweep.csv")

    class Tip:
        def __init__(self, path: Path) -> None:
            self.tip = _load(path)[1][:, 16:19]

    for p_r in (1, 2, 3, 5):
        nl = Tip(RESULTS / f"fmb_spiral_nonlinear_prescribed_pR{p_r}.csv")
        ma = Tip(RESULTS / f"fmb_spiral_mean-axes_prescribed_pR{p_r}.csv")
        md = Tip(RESULTS / f"fmb_spiral_modal_prescribed_pR{p_r}.csv")
        (row,) = sweep[(sweep[:, 0] == 50.0) & (sweep[:, 1] == p_r)]
        assert relative_error_norm(ma, nl) == pytest.approx(row[2], rel=1e-4)
        assert relative_error_norm(md, nl) == pytest.approx(row[3], rel=1e-4)


# ---- gust time-step study (validation/gust_timestep.py) ----------------------------------------
def test_gust_timestep_coarsest_step_replays(tmp_path):
    import gust_timestep

    stored = json.loads((RESULTS / "gust_timestep.json").read_text())["runs"][0]
    run = gust_timestep.peak_increment(stored["dt"], tmp_path)
    for key in ("peak_root_bending_increment", "peak_time", "peak_load_factor_increment"):
        assert run[key] == pytest.approx(stored[key], rel=RTOL), key


# ---- coupling update (validation/coupling_update.py) ------------------------------------------
@pytest.mark.parametrize("scheme", ["fixed-point", "quasi-newton"])
def test_coupling_update_first_steps_replay(scheme, tmp_path):
    # the modal case's first steps, outputs and pass counts (the quasi-Newton run's first
    # steps already use the pairs of the steps before)
    import coupling_update

    stored = json.loads((RESULTS / "coupling_update.json").read_text())["cases"]["modal"][scheme]
    run = coupling_update.fly("modal", scheme, coupling_update.HEAD, tmp_path)
    _assert_same(run["rows"], np.array(stored["head_rows"]), list(coupling_update.OUTPUTS),
                 set(), scheme)  # fmt: skip
    # a pass count may differ by one in one step (a convergence test met by a round-off margin)
    assert sum(abs(a - b) for a, b in zip(run["head_passes"], stored["head_passes"])) <= 1


# ---- beam statics (validation/beam_static.py) --------------------------------------------------
def test_beam_static_bathe_bolourchi_replays():
    import beam_static

    stored = json.loads((RESULTS / "beam_static.json").read_text())
    path = beam_static.bathe_bolourchi_path(np.linspace(0.0, 600.0, 13))
    assert path[-1] == pytest.approx(stored["bathe_bolourchi_tip_600"], rel=RTOL)


# ---- provenance of every results file ----------------------------------------------------------
RESULT_FOLDERS = ("validation/results", "benchmarks/results", "agents/results",
                  "agents/results/cells", "envs")  # fmt: skip (envs: the reference scores)


def _stamps(path: Path, data: dict) -> set[tuple[str, bool]]:
    """(commit, dirty) of every record of one results file."""
    if path.name == "validation.json":  # per-record provenance (tests/conftest.py)
        return {(r.get("git_commit", "unknown"), r.get("git_dirty", True)) for r in data.values()}
    if path.parent.name == "cells":  # per member: the commit whose code flew its episodes
        members = data.get("provenance", {})
        missing = set(data["runs"]) - set(members)
        return {(m["git_commit"], m["git_dirty"]) for m in members.values()} | {
            (f"<no stamp for member {k}>", True) for k in missing
        }
    return {(data.get("git_commit", "unknown"), data.get("git_dirty", True))}


RESULT_FILES = sorted(
    str(p.relative_to(ROOT)) for folder in RESULT_FOLDERS for p in (ROOT / folder).glob("*.json")
)


#: cells flown before each member was stamped with its commit (the truth-fidelity columns of the
#: evaluation, hours each to re-fly): named in this file, and a cell leaves it when regenerated
UNSTAMPED = ROOT / "agents" / "results" / "cells" / "UNSTAMPED.txt"


def _unstamped() -> set[str]:
    lines = UNSTAMPED.read_text().splitlines() if UNSTAMPED.exists() else []
    return {line.split("#")[0].strip() for line in lines} - {""}


@pytest.mark.parametrize("rel", RESULT_FILES)
def test_results_json_names_a_clean_commit(rel):
    path = ROOT / rel
    data = json.loads(path.read_text())
    if path.parent == UNSTAMPED.parent and path.name in _unstamped():
        assert "provenance" not in data, f"{rel} is stamped now: remove it from {UNSTAMPED.name}"
        return
    for commit, dirty in _stamps(path, data):
        assert len(commit) == 40 and not dirty, f"{rel}: produced by {commit!r}, dirty={dirty}"


def test_the_unstamped_list_names_only_existing_cells():
    missing = [name for name in _unstamped() if not (UNSTAMPED.parent / name).exists()]
    assert not missing, f"{UNSTAMPED.name} names cells that do not exist: {missing}"
