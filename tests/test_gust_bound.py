"""The best peak root-moment reduction the gust task's actuators allow (agents/gust_bound.py).

References: the linearity the linear program assumes is checked against the flown env (the
error of superposed pulse responses must shrink in proportion to the deflection amplitude, as a
quadratic nonlinearity's does); the stored table (agents/results/gust_bound.json, written by
``python -m agents.gust_bound``) is replayed on its shortest and strongest gust.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents import gust_bound as gb

GUST = (10.0, 2.0)  # the hardest gust of the stored table


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    env = gb.make_env(cache_dir=tmp_path_factory.mktemp("gust_bound"))
    env.reset(seed=0)
    steps = int(round(env.unwrapped.time_limit / env.unwrapped.dt))
    return env, gb.pulse_responses(env, steps), gb.fly(env, np.zeros((steps, 2)), gb.CALM)


def test_superposition_error_is_first_order_in_the_deflections(setup):
    """Flown minus superposed ΔM_root, over the deflections' own ΔM_root, for random
    rate-limited histories of 0.1 and 0.2 of δ_max in still air: below 1 % and 2 % (measured
    0.62 % and 1.25 %) and doubling with the amplitude (ratio 1.8-2.2; measured 2.00): the
    linearization is consistent, the rest is the quadratic nonlinearity. Without the
    still-air drift removed from the pulse responses the error was 15 % at every amplitude."""
    env, pulses, _ = setup
    small = gb.superposition_error(env, pulses, gb.CALM, scale=0.1)
    large = gb.superposition_error(env, pulses, gb.CALM, scale=0.2)
    assert small < 0.01 and large < 0.02, (small, large)
    assert 1.8 < large / small < 2.2, (small, large)


def test_bound_replays_the_stored_table(setup):
    """The (10 m, 2 m/s) gust: the program's reductions and the flown ones reproduce the stored
    table to 1e-4 relative (an env flight moves by ~1e-6 across CPU types); knowing the gust
    in advance can only help (preview ≥ from the arrival); the flown least-deflection history
    reaches the program's reduction within one percentage point (the superposition error)."""
    env, pulses, calm = setup
    stored = next(r for r in json.loads(gb.RESULTS.read_text())["gusts"]
                  if (r["gust_length"], r["gust_amplitude"]) == GUST)  # fmt: skip
    got = gb.gust_bound(env, pulses, calm, GUST)
    assert got["arrival_step"] == stored["arrival_step"]
    for variant in ("preview", "from_arrival"):
        for key in ("reduction", "chosen_reduction", "flown_reduction"):
            assert got[variant][key] == pytest.approx(stored[variant][key], rel=1e-4), (
                variant, key)  # fmt: skip
        assert abs(got[variant]["flown_reduction"] - got[variant]["chosen_reduction"]) < 0.01
    assert got["preview"]["reduction"] >= got["from_arrival"]["reduction"] - 1e-9
