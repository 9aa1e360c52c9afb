"""The earliest recovery the roll task's actuators allow (agents/roll_bound.py).

References: the stored tables (agents/results/roll_bound_<level>.json, written by
``python -m agents.roll_bound --level <level>``) are replayed from their own stored pulse
responses and free response (first medium and hard episodes): the bisection must find the
stored m*, the program must be infeasible one step earlier (m* is the earliest), and the
history it returns must meet the actuator bounds and hold |φ| ≤ 1 deg from m* on the linear
model (checked by an independent superposition, not by the program). The rate limit must bind
(dropping it shortens T*). Mutation-checked: with the rate-limit rows dropped from the program
the medium replay finds m* = 41 against the stored 42 and fails.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from agents import roll_bound as rb

TOL = 1e-6  # of the 1 deg band and of δ_max: HiGHS's feasibility tolerance is 1e-7


@pytest.mark.parametrize("level", rb.LEVELS)
def test_recovery_bound_replays_the_stored_table(level):
    """The first episode of the level: the stored m* (exactly: the programs are deterministic),
    the earliest (infeasible one step before), its history admissible and holding the band on
    an independent superposition, and the rate limit binding (the stored T* without it)."""
    stored = json.loads(rb.OUT.with_name(f"roll_bound_{level}.json").read_text())
    pulses = np.array(stored["pulses"])
    dmax, dstep = np.array(stored["limit_rad"]), np.array(stored["rate_step_rad"])
    d = stored["levels"][level]
    phi0 = np.array(d["replay"]["phi0"])
    row = next(r for r in d["episodes"] if r["seed"] == d["replay"]["seed"])
    m = rb.min_recovery_step(phi0, pulses, dmax, dstep)
    assert m == row["m_star"], (m, row["m_star"])
    assert m > 0 and not rb.feasible(phi0, pulses, dmax, dstep, m - 1)
    history = rb.least_deflection(phi0, pulses, dmax, dstep, m)
    phi = rb.predict(phi0, pulses, history)
    assert np.abs(phi[m:]).max() <= math.radians(rb.RECOVERED_DEG) * (1 + TOL)
    assert np.all(np.abs(history) <= dmax * (1 + TOL))
    steps = np.diff(np.vstack([np.zeros(3), history]), axis=0)
    assert np.all(np.abs(steps) <= dstep * (1 + TOL) + 1e-12)
    # the rate limit binds: without it the wings could be level earlier
    free = rb.min_recovery_step(phi0, pulses, dmax, dstep, rate_limited=False)
    assert free < m
    assert rb.recovery_time(free, stored["dt"]) == row["t_star_without_rate_limit"]


def test_an_episode_without_a_bound_is_listed_not_averaged():
    """A program HiGHS gives no answer to (hard seed 1024: the interior-point method past its
    60 s, the dual simplex past its 120 s) leaves its episode without a bound: the level's
    summary names it and averages the others only."""
    rows = [{"seed": 1000, "t_star": 2.0, "flown_time_to_recover": 5.0, "model_error_max_deg": 1.0},
            {"seed": 1001, "error": "feasibility program from step 47 failed (status 1)"},
            {"seed": 1002, "t_star": 3.0, "flown_time_to_recover": 7.0,
             "model_error_max_deg": 2.0}]  # fmt: skip
    s = rb.level_summary(rows)
    assert s["mean_t_star"] == 2.5 and s["max_t_star"] == 3.0
    assert s["mean_flown_time_to_recover"] == 6.0 and s["max_model_error_deg"] == 2.0
    assert s["episodes_bounded"] == 2 and s["episodes_without_bound"] == [1001]
