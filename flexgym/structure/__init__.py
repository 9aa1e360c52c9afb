"""Geometrically-exact composite beam in a moving frame (paper Section II.A, Eq. 1-3)."""

from flexgym.structure.dynamic import NewmarkIntegrator
from flexgym.structure.errors import BeamInputError, ConvergenceError
from flexgym.structure.linear import clamped_modes, tangent_matrices
from flexgym.structure.loads import NodalLoads
from flexgym.structure.model import BeamModel, StructureBuilder
from flexgym.structure.sections import Section
from flexgym.structure.state import BeamState
from flexgym.structure.static import solve_static

__all__ = [
    "BeamInputError",
    "BeamModel",
    "BeamState",
    "ConvergenceError",
    "NewmarkIntegrator",
    "NodalLoads",
    "Section",
    "StructureBuilder",
    "clamped_modes",
    "solve_static",
    "tangent_matrices",
]
