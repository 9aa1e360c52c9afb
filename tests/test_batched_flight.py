"""Batched Eq. 14 flight (flexgym.linear.batched_flight) against N single flights.

Reference: N independent LinearAeroSimulation's (the batch of one each) flown with the same
starts, controls, thrust and gusts; the single step itself replays the Python-level step it
replaced (tests/data/linear_flight_replay.npz, commit 9728ca3) to 1e-12 relative. A batch member
shares only the flight model with the others, so every output must agree with its single flight
to round-off (tolerance 1e-10 relative to each column's scale; measured: 0 with the loop
product of small batches, which runs the single flight's own code, and see the commit message for
the BLAS product).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from flexgym.aero.gusts import OneMinusCosineGust
from flexgym.linear import batched_flight
from flexgym.linear.batched_flight import BatchedFlight
from flexgym.scenarios.hale import build_simulation

sys.path.insert(0, str(Path(__file__).parent / "data"))
import make_linear_flight_replay as replay  # noqa: E402

KW = {"sigma": 1.5, "n_elements_semispan": 4}
N = 4
STARTS = {
    "roll": np.radians([10.0, -15.0, 5.0, 0.0]),
    "sideslip": np.radians([0.0, 2.0, -3.0, 1.0]),
    "rates": np.array([[0.0, 0.0, 0.0], [0.02, -0.01, 0.0], [0.0, 0.01, 0.01], [-0.03, 0, 0]]),
}


def gusts():
    return [
        None,
        OneMinusCosineGust(1.0, 10.0, (0.0, 0.0, -1.0), front_position=(5.0, 0.0, 0.0)).velocity,
        OneMinusCosineGust(-2.0, 20.0, (0.0, 0.0, -1.0), front_position=(2.0, 0.0, 0.0)).velocity,
        None,
    ]


def commands(k: int) -> tuple[dict, np.ndarray]:
    phase = np.arange(N)
    ctrl = {"aileron": 0.02 * np.sin(0.3 * k + phase), "elevator": 0.01 * np.cos(0.2 * k * phase),
            "rudder": 0.005 * phase * np.sin(0.5 * k)}  # fmt: skip
    return ctrl, 2.0 + 0.5 * phase + (1.0 if k > 10 else 0.0)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("batched")


def _scaled_error(a: np.ndarray, b: np.ndarray, scale: np.ndarray) -> float:
    return float((np.abs(a - b) / scale).max())


@pytest.mark.parametrize("blas", [False, True], ids=["loop-product", "blas-product"])
@pytest.mark.parametrize("aero", ["linear", "reduced"])
def test_batch_matches_single_flights_step_for_step(cache, aero, blas, monkeypatch):
    if blas:  # the one-matrix-product path of large batches, taken here for N = 4
        monkeypatch.setattr(batched_flight, "BLAS_BATCH", 0)
    singles = [build_simulation("modal", aero=aero, cache_dir=cache, **KW) for _ in range(N)]
    batch = BatchedFlight.from_simulation(singles[0], N)
    g = gusts()
    start = [{"roll": STARTS["roll"][i], "sideslip": STARTS["sideslip"][i],
              "rates": STARTS["rates"][i]} for i in range(N)]  # fmt: skip
    ref = [[s.reset(**start[i], gust=g[i]).as_row()] for i, s in enumerate(singles)]
    out = [batch.reset(None, STARTS["roll"], sideslip=STARTS["sideslip"],
                       rates=STARTS["rates"], gust=g).rows]  # fmt: skip
    for k in range(30):
        ctrl, thrust = commands(k)
        if k == 15:  # member 2 restarts mid-run, level and in still air
            ref[2].append(singles[2].reset(roll=0.0, rates=(0.01, 0, 0), gust=None).as_row())
            batch.reset([2], 0.0, rates=(0.01, 0, 0), gust=None)
        for i, s in enumerate(singles):
            c = {name: v[i] for name, v in ctrl.items()}
            ref[i].append(s.step(controls=c, thrust=thrust[i]).as_row())
        out.append(batch.step(ctrl, thrust).rows)
    got = np.array(out)  # (steps, N, 28)
    for i in range(N):
        r = np.array(ref[i])
        if i == 2:  # the reset row is not part of the batch history
            r = np.delete(r, 16, axis=0)
        scale = np.maximum(np.abs(r).max(axis=0), 1e-12)
        err = _scaled_error(got[:, i], r, scale)
        # reference: the single flight; tolerance: round-off (1e-10 relative to the column)
        assert err < 1e-10, (aero, i, err)
    assert not batch.diverged.any()
    assert np.ptp(got[-1, :, 4]) > 0.05  # the members really flew different flights


def test_single_step_replays_the_python_step(cache):
    data = np.load(Path(__file__).parent / "data" / "linear_flight_replay.npz")
    for name, structure, aero, with_gust in replay.CASES:
        sim = build_simulation(structure, aero=aero, cache_dir=cache, **KW)
        # all columns but the Newton iteration count (the correction pass now starts from the
        # first pass's solution: 2 iterations instead of 3, the same converged step)
        cols = [c for c in range(28) if c != 21]
        rows, ref = replay.fly(sim, with_gust)[:, cols], data[name][:, cols]
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-12)
        # reference: the step this compiled one replaced. Tolerance: on the machine type that
        # wrote the file, round-off (measured 8e-15); on another CPU type (AVX-512 against the
        # file's AVX2), the model built there lands apart by its solvers' tolerances (trim,
        # modes) and the rows differ by up to 1.8e-7 of their scale (tip acceleration from the
        # reset row on; the other columns 2.6e-8; measured 2026-12-20)
        assert _scaled_error(rows, ref, scale) < 1e-6, name


def test_a_diverged_member_is_flagged_and_does_not_poison_the_others(cache):
    sim = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    batch = BatchedFlight.from_simulation(sim, 3)
    batch.reset(None, np.radians([5.0, 5.0, 5.0]))
    batch.u[1, 0] = np.nan  # a member whose state has gone bad
    for _ in range(3):
        out = batch.step({"aileron": 0.01})
    assert batch.diverged.tolist() == [False, True, False]
    assert "did not converge" in batch.failures[1]
    assert np.all(np.isfinite(out.rows[[0, 2]]))
    sim.reset(roll=np.radians(5.0))
    for _ in range(3):
        ref = sim.step(controls={"aileron": 0.01}).as_row()
    scale = np.maximum(np.abs(ref), 1e-12)
    assert _scaled_error(out.rows[0], ref, scale) < 1e-10
    assert _scaled_error(out.rows[2], ref, scale) < 1e-10
    batch.reset([1], np.radians(5.0))  # a reset revives it
    assert not batch.diverged.any()


def test_bad_batch_input_is_refused_by_name(cache):
    sim = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    batch = BatchedFlight.from_simulation(sim, 3)
    with pytest.raises(ValueError, match="aileron.*members \\[1\\]"):
        batch.step({"aileron": [0.0, np.nan, 0.0]})
    with pytest.raises(ValueError, match="one value per member"):
        batch.step({"aileron": [0.0, 0.1]})
    with pytest.raises(ValueError, match="unknown control input"):
        batch.step({"flap": 0.1})
    with pytest.raises(ValueError, match="indices must lie"):
        batch.reset([3])
    with pytest.raises(ValueError, match="rates"):
        batch.reset(None, rates=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="batch size"):
        BatchedFlight.from_simulation(sim, 0)


def test_a_moving_gust_front_arrives_on_the_step_it_reaches_the_wing(cache, record):
    """Step n -> n+1 takes the gust at t_(n+1), where the new frame is. A 1-cos front carried by
    the wind toward the aircraft (w = −10 m/s along the flight path: 0.5 m per step) is placed
    so that the leading gust station is 0.1 m past it at t_10: the gusty member must leave the
    calm one at step 10 and not before (sampled at t_9, the front would still be 0.4 m short).
    Reference: the penetration s = (P − p0 − w t)·e_f of the stations' points (module
    docstring of flexgym.aero.gusts), computed here from the calm member's trajectory."""
    from flexgym.rotations import quaternion_to_rotation

    sim = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    batch = BatchedFlight.from_simulation(sim, 2)
    stations = sim.model.station_x
    calm = [batch.reset(None, 0.0, gust=None).rows]
    lead = []  # the largest station x_G at each step (the first to meet a front ahead)
    for _ in range(14):
        calm.append(batch.step({}, None).rows)
        axis = quaternion_to_rotation(batch.quat[0])[:, 0]
        lead.append((batch.position[0] + np.outer(stations, axis))[:, 0].max())
    arrive, wind, past = 10, -10.0, 0.1
    t_arrive = arrive * sim.dt
    front = lead[arrive - 1] - past - wind * t_arrive  # s = 0.1 m at t_10
    gust = OneMinusCosineGust(1.0, 5.0, (0.0, 0.0, -1.0), front_position=(front, 0.0, 0.0),
                              wind=(wind, 0.0, 0.0))  # fmt: skip
    gusty = [batch.reset(None, 0.0, gust=[None, gust.velocity]).rows]
    for _ in range(14):
        gusty.append(batch.step({}, None).rows)
    calm, gusty = np.array(calm), np.array(gusty)  # (steps + 1, members, columns)
    np.testing.assert_array_equal(gusty[:, 0], calm[:, 0])  # the still-air member is unchanged
    scale = np.maximum(np.abs(calm[:, 0]).max(axis=0), 1e-12)
    diff = (np.abs(gusty[:, 1] - calm[:, 1]) / scale).max(axis=1)
    first = int(np.flatnonzero(diff > 1e-7)[0])
    record("batched Eq. 14: step at which a wind-carried gust front reaches the wing", first,
           arrive, 0.0, "penetration s = (P - p0 - w t).e_f of the calm trajectory",
           unit="step", kind="validation")  # fmt: skip
    assert diff[:arrive].max() < 1e-10, diff
    assert diff[arrive] > 1e-7, diff
