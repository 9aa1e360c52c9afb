"""Helpers shared by the HALE validation scripts and the coupled benchmark.

* :func:`machine_info`, :func:`start_provenance`: machine, library versions, commit and the
  clean-tree check for the JSON records (``flexgym.provenance``);
* :func:`make_integrator`: the integrator of one structure model (``STRUCTURES``: "nonlinear",
  "modal", "mean-axes", "rigid") for :class:`flexgym.aeroelastic.coupled.CoupledSimulation`;
* :func:`roll_start`: the trimmed HALE and the paper's banked start (Sec. IV.B.2).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from flexgym import provenance  # noqa: E402
from flexgym.aeroelastic.trim import TrimResult, perturbed_equilibrium  # noqa: E402
from flexgym.aircraft.hale import SEMI_SPAN, HaleAircraft, build_hale  # noqa: E402
from flexgym.scenarios.hale import trim_hale  # noqa: E402
from flexgym.structure import BeamState  # noqa: E402

RESULTS = ROOT / "validation" / "results"
FIGURES = ROOT / "docs" / "figures"

from flexgym.fidelity import (  # noqa: E402
    modal_model,
    structure_integrator,
)

#: the coupling update every committed nonlinear-UVLM result here was flown with: the plain
#: block Gauss-Seidel iteration (the library's default is now the quasi-Newton update, which
#: converges to the same solution with fewer passes; docs/hale.md §3). Kept so that the files
#: stay what these scripts produce.
COUPLING = "fixed-point"

N_MODES = 20  # elastic modes of the modal and mean-axes models
#: σ whose trimmed shape the rigid aircraft keeps (σ → ∞: the undeformed shape, to 1e-4 B)
RIGID_SIGMA = 5000.0


def machine_info() -> dict:
    """Where and with what a result was produced (see flexgym.provenance)."""
    return provenance.machine_info(ROOT)


def start_provenance(allow_dirty: bool = False) -> provenance.Provenance:
    """Clean-tree check of this repository (raises DirtyTreeError unless ``allow_dirty``)."""
    return provenance.start(ROOT, allow_dirty)


def make_integrator(aircraft: HaleAircraft, trim: TrimResult, structure: str, dt: float):
    """Integrator of one structure model through the factory's own functions (None: nonlinear)."""
    modal = modal_model(aircraft, trim, structure, N_MODES)  # raises for an unknown structure
    return structure_integrator(structure, modal, dt)


@dataclass
class RollStart:
    """Trimmed aircraft and its banked initial state."""

    aircraft: HaleAircraft
    trim: TrimResult
    initial: BeamState
    roll: float  # rad
    trim_wall_s: float


def roll_start(
    sigma: float, pdih: float, roll_deg: float = 10.0, n_elements_semispan: int = 16
) -> RollStart:
    """Build and trim the HALE, then re-solve its static shape banked by ``roll_deg`` (the same
    start as ``CoupledSimulation.reset(roll=..., equilibrium=True)``)."""
    ac = build_hale(sigma, pdih, n_elements_semispan)
    t0 = time.perf_counter()
    tr = trim_hale(ac)
    wall = time.perf_counter() - t0
    roll = np.deg2rad(roll_deg)
    st0 = perturbed_equilibrium(ac, tr, roll) if roll else tr.state
    return RollStart(ac, tr, st0, roll, wall)


def tip_over_span(value: np.ndarray) -> np.ndarray:
    """Tip deflection as a fraction of the semi-span B."""
    return np.asarray(value) / SEMI_SPAN


def eigenvalue_text(m: dict | None, re_digits: int, im_digits: int, real_digits: int) -> str:
    """A stored mode's eigenvalue (``{"re", "im"}``) as the docs' tables write it: "—" when
    the mode was not found, a real root with ``real_digits`` decimals."""
    if m is None:
        return "—"
    if m["im"] == 0.0:
        return f"{m['re']:+.{real_digits}f}"
    return f"{m['re']:+.{re_digits}f} ± {m['im']:.{im_digits}f}i"
