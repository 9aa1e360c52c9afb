"""Bad input gets a clear, typed error that names the problem (no silent NaN)."""

import numpy as np
import pytest

from flexgym.structure import (
    BeamInputError,
    ConvergenceError,
    NodalLoads,
    Section,
    StructureBuilder,
    solve_static,
)

GOOD = dict(ea=1e4, ga_y=1e4, ga_z=1e4, gj=1.0, ei_y=1.0, ei_z=1.0, mass_per_length=1.0)


def test_section_matrices_are_checked():
    s = np.eye(6)
    s[0, 1] = 0.5
    with pytest.raises(BeamInputError, match="not symmetric"):
        Section(s, np.eye(6))
    with pytest.raises(BeamInputError, match="positive definite"):
        Section(-np.eye(6), np.eye(6))
    with pytest.raises(BeamInputError, match="indefinite"):
        Section(np.eye(6), -np.eye(6))
    with pytest.raises(BeamInputError, match="6x6"):
        Section(np.eye(5), np.eye(6))


def test_geometry_errors_name_the_problem():
    sec = Section.from_properties(**GOOD)
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    with pytest.raises(BeamInputError, match="zero-length"):
        b.add_straight_beam(n0, [0, 0, 0], 2, sec, [0, 1, 0])
    b.add_straight_beam(n0, [1, 0, 0], 2, sec, [0, 1, 0])
    lone = b.add_node([5, 0, 0])
    b.add_straight_beam(lone, [6, 0, 0], 1, sec, [0, 1, 0])
    b.clamp(n0)
    with pytest.raises(BeamInputError, match="disconnected"):
        b.build()
    with pytest.raises(BeamInputError, match="finite"):
        StructureBuilder().add_node([0, np.nan, 0])


def test_missing_reference_node_and_parallel_y_vector():
    sec = Section.from_properties(**GOOD)
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    b.add_straight_beam(n0, [1, 0, 0], 2, sec, [0, 1, 0])
    with pytest.raises(BeamInputError, match="reference node"):
        b.build()
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    b.add_straight_beam(n0, [1, 0, 0], 2, sec, [1, 0, 0])
    b.clamp(n0)
    with pytest.raises(BeamInputError, match="parallel"):
        b.build()


def test_nan_load_and_failed_newton_are_typed():
    sec = Section.from_properties(**GOOD)
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    ids = b.add_straight_beam(n0, [1, 0, 0], 4, sec, [0, 1, 0])
    b.clamp(n0)
    model = b.build()
    loads = NodalLoads(model.n_nodes)
    loads.dead_force[ids[-1]] = [0, 0, np.nan]
    with pytest.raises(BeamInputError, match="not finite at nodes"):
        solve_static(model, loads)
    # an absurd follower moment with no load stepping and no cutbacks cannot converge: the error
    # carries the last state and residual
    loads = NodalLoads(model.n_nodes)
    loads.follower_moment[ids[-1]] = [0, 50.0, 0]
    with pytest.raises(ConvergenceError) as err:
        solve_static(model, loads, max_iterations=3, max_cutbacks=0)
    assert err.value.state is not None and err.value.residual is not None
    assert len(err.value.history) > 0
