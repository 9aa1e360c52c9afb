"""Linearized structure -> lattice map against the nonlinear map it linearizes."""

import numpy as np
import pytest

from flexgym.linear.vertex_map import _flat, vertex_jacobians
from flexgym.scenarios.hale import build_simulation


@pytest.fixture(scope="module")
def hale(tmp_path_factory):
    return build_simulation("rigid", sigma=1.5, n_elements_semispan=4,
                            cache_dir=tmp_path_factory.mktemp("map"))  # fmt: skip


def test_linear_map_error_is_second_order(hale):
    # reference: the nonlinear map (AeroStructureMap.vertices); the remainder of a first-order
    # expansion falls 4x per halving of the amplitude (ratios within 3.8-4.2)
    amap, model, st = hale.aircraft.aero_map, hale.aircraft.model, hale.trim.state
    jac = vertex_jacobians(amap, model, st, hale.trim.controls)
    dq = np.random.default_rng(0).standard_normal(jac.structure.shape[1]) * 1e-3
    fn = model.free_nodes

    def remainder(e: float, delta: float) -> float:
        s = st.copy()
        s.pos[fn] += e * dq.reshape(-1, 6)[:, :3]
        s.rot[fn] += e * dq.reshape(-1, 6)[:, 3:]
        c = {**hale.trim.controls, "aileron_right": delta}
        x = _flat(amap.vertices(s, c))
        lin = jac.vertices0.ravel() + e * jac.structure @ dq + delta * jac.controls["aileron_right"]
        return float(np.abs(x - lin).max())

    r = [remainder(e, 0.02 * e) for e in (1.0, 0.5, 0.25)]
    assert 3.8 < r[0] / r[1] < 4.2 and 3.8 < r[1] / r[2] < 4.2, r
    assert r[0] < 1e-4  # and small: the expansion is the right one, not just smooth


def test_only_wing_flaps_move_with_the_aileron(hale):
    jac = vertex_jacobians(hale.aircraft.aero_map, hale.aircraft.model, hale.trim.state)
    moved = np.abs(jac.controls["aileron_left"].reshape(-1, 3)).max(axis=1) > 0
    assert np.all(jac.vertices0[moved, 1] < 0)  # left wing only
    assert moved.sum() > 0
