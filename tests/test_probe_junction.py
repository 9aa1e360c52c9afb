"""Replay of benchmarks/results/probe_junction.json (verification: the committed probe follows
from today's code), and what it shows: a 2-deg elevator or rudder step moves the vertex forces
at the tail-fin junction by more than the largest force on the wing, while the aircraft's net
force change stays nearly the same at ten times the vortex core radius (internal, equal and
opposite junction forces between nearly coincident vortex segments)."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.probe_junction import OUT, STEP_DEG, step_response, warm_simulation  # noqa: E402


@pytest.fixture(scope="module")
def data():
    return json.loads(OUT.read_text())


def test_the_elevator_step_replays(data):
    sim = warm_simulation().unwrapped.sim
    rc = f"core_radius={sim.uvlm.core_radius:g}"
    base, total0 = step_response(sim, "elevator", 0.0)
    moved, total = step_response(sim, "elevator", np.radians(STEP_DEG))
    ref = data["cases"][rc]["elevator"]
    tail = ref["surfaces"]["tail"]["max_vertex_change"]
    assert np.abs(moved[1] - base[1]).max() == pytest.approx(tail, rel=1e-6)
    np.testing.assert_allclose(total - total0, ref["aircraft_force_change"], rtol=1e-6,
                               atol=1e-9)  # fmt: skip


def test_the_junction_forces_are_large_and_internal(data):
    cases = list(data["cases"].values())
    default, ten = cases[0], cases[1]
    for control in ("elevator", "rudder"):
        s = default[control]["surfaces"]
        # the junction's change exceeds the wing's largest vertex force ...
        assert min(s["tail"]["max_vertex_change"], s["fin"]["max_vertex_change"]) > \
            s["wing"]["max_vertex_force"]
        # ... at the tail root and the fin root (spanwise vertex 4 of 9 and 0 of 5)
        assert s["tail"]["at_vertex_chordwise_spanwise"][1] == 4
        assert s["fin"]["at_vertex_chordwise_spanwise"][1] == 0
        # ten times the core radius: the junction's change falls by more than half, the
        # aircraft's net force change moves by less than 5 % of its size
        s10 = ten[control]["surfaces"]
        assert s10["tail"]["max_vertex_change"] < 0.5 * s["tail"]["max_vertex_change"]
        a, b = (np.array(c[control]["aircraft_force_change"]) for c in (default, ten))
        assert np.abs(a - b).max() < 0.05 * np.abs(a).max()
