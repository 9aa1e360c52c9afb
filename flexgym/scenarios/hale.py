"""The paper's HALE (Sec. IV.B) trimmed and flown: the one fidelity factory the CLI, the
validation scripts and the Gymnasium environments use.

* :func:`trim_hale`: level-flight trim at the paper's flight condition (30 m/s, ρ = 0.0899 kg/m³);
* :func:`build_simulation`: a trimmed HALE simulation at a fidelity (structure, aero), through
  :func:`flexgym.fidelity.flight_simulation` (with its trim/mode cache);
* :func:`hale_stability`: the eigenvalues of its monolithic linear system.
"""

from __future__ import annotations

from pathlib import Path

from flexgym.aero import UVLM
from flexgym.aeroelastic.coupled import CoupledSimulation
from flexgym.aeroelastic.trim import TrimError, TrimResult, trim_level_flight
from flexgym.aircraft.hale import (
    AIR_DENSITY,
    CHORDWISE_PANELS,
    FLIGHT_SPEED,
    PAYLOAD,
    HaleAircraft,
    build_hale,
)
from flexgym.constants import GRAVITY
from flexgym.fidelity import (
    check_count,
    check_fidelity,
    check_gravity,
    check_positive,
    check_wake,
    flight_simulation,
)
from flexgym.linear.monolithic import MonolithicSystem, build_monolithic
from flexgym.linear.stability import Mode, modes
from flexgym.structure.errors import ConvergenceError

__all__ = ["build_simulation", "hale_stability", "trim_hale"]


def trim_hale(
    aircraft: HaleAircraft,
    speed: float = FLIGHT_SPEED,
    rho: float = AIR_DENSITY,
    g: float = GRAVITY,
    **options,
) -> TrimResult:
    """Level-flight trim of the HALE at the paper's flight condition unless told otherwise
    (:func:`flexgym.aeroelastic.trim.trim_level_flight`; ``options``: x0, bounds, tol, ...)."""
    return trim_level_flight(aircraft, speed, rho, g, **options)


def build_simulation(
    structure: str = "nonlinear",
    sigma: float = 1.5,
    pdih: float = 0.25,
    n_elements_semispan: int = 16,
    n_modes: int = 20,
    dt: float = 0.05,
    speed: float = FLIGHT_SPEED,
    rho: float = AIR_DENSITY,
    cache_dir: str | Path | None = None,
    aero: str = "nonlinear",
    chordwise_panels: int = CHORDWISE_PANELS,
    gravity: float = GRAVITY,
    payload_mass: float = PAYLOAD,
    **simulation_options,
) -> CoupledSimulation:
    """Trimmed HALE simulation (not yet reset: call ``reset()``, optionally with a bank angle).

    ``sigma``: the stiffness factor σ; ``pdih``: the dihedral fraction; ``structure`` and
    ``aero``: the fidelity (:data:`flexgym.fidelity.STRUCTURES`, ``AERODYNAMICS``);
    ``speed``: the trimmed airspeed (m/s); ``payload_mass``: the root point mass (kg).
    Every argument is checked before any trim is computed. ``simulation_options`` go to
    :class:`CoupledSimulation` (``gust``, ``wake_panels``, ``max_coupling_iterations``, ...);
    with ``wake_end="finite"`` (a wake of ``wake_panels`` rows of V Δt, no closing row) the trim
    is solved with that same wake.
    """
    check_fidelity(structure, aero)
    sigma = check_positive("sigma", sigma)
    pdih = float(pdih)
    if not 0.0 <= pdih <= 0.5:
        raise ValueError(f"pdih must lie in [0, 1/2], got {pdih!r}")
    n_elements_semispan = check_count("n_elements_semispan", n_elements_semispan, 1)
    n_modes = check_count("n_modes", n_modes, 1)
    chordwise_panels = check_count("chordwise_panels", chordwise_panels, 1)
    dt = check_positive("dt", dt)
    speed, rho = check_positive("speed", speed), check_positive("rho", rho)
    gravity = check_gravity(gravity)
    aircraft = build_hale(sigma, pdih, n_elements_semispan, chordwise_panels,
                          payload_mass=payload_mass)  # fmt: skip
    wake = check_wake(simulation_options.get("wake_end", "semi-infinite"),
                      simulation_options.get("wake_panels", CoupledSimulation.wake_panels),
                      dt)  # fmt: skip
    return flight_simulation(
        aircraft,
        lambda: _trim(aircraft, sigma, pdih, speed, rho, gravity, wake),
        structure,
        aero,
        n_modes=n_modes,
        dt=dt,
        gravity=gravity,
        cache_dir=cache_dir,
        cache_key=dict(speed=speed, rho=rho, **({} if wake is None else {"finite": list(wake)})),
        **simulation_options,
    )


#: the softest stiffness factor whose HALE trims at 30 m/s and 20 km (16 elements per semi-span:
#: σ = 0.9 trims with the tips 7.6 m up, σ = 0.8 does not; a softer wing folds under its weight)
SOFTEST_TRIMMED_SIGMA = 0.9


def _trim(aircraft, sigma: float, pdih: float, speed: float, rho: float, gravity: float,
          wake: tuple[int, float] | None = None):  # fmt: skip
    """:func:`trim_level_flight`, whose failure says which σ trim (a TrimError either way);
    ``wake``: (rows, Δt) of a finite wake, None for the semi-infinite one."""
    uv = None
    if wake is not None:
        uv = UVLM(aircraft.aero_map.surfaces, rho=rho, wake_panels=wake[0], wake_end="finite",
                  dt=wake[1])  # fmt: skip
    try:
        return trim_level_flight(aircraft, speed, rho, gravity, uvlm=uv)
    except (TrimError, ConvergenceError) as exc:
        hint = (f"; the HALE trims for sigma >= {SOFTEST_TRIMMED_SIGMA:g} (softer wings fold "
                "under their weight)" if sigma < SOFTEST_TRIMMED_SIGMA else "")  # fmt: skip
        raise TrimError(
            f"the HALE at sigma = {sigma:g}, pdih = {pdih:g}, {speed:g} m/s did not trim: "
            f"{exc}{hint}",
            getattr(exc, "x", None), getattr(exc, "residual", None), getattr(exc, "history", []),
        ) from exc


def hale_stability(
    sigma: float,
    pdih: float,
    *,
    n_elements_semispan: int = 16,
    chordwise_panels: int = 4,
    dt: float = 0.05,
    speed: float = 30.0,
    wake_panels: int = 20,
    k: int = 50,
    cache_dir=None,
    wake_end: str = "semi-infinite",
    reference: list[Mode] | None = None,
) -> tuple[MonolithicSystem, list[Mode]]:
    """Trim the HALE (the fidelity factory), build its monolithic system, return its modes
    (``wake_end``: the wake's end, flexgym.aero.uvlm.WAKE_ENDS, in the trim and the system;
    ``reference``: a neighbouring case's modes to carry the flight-mode names from, see
    :func:`flexgym.linear.stability.modes`)."""
    sim = build_simulation("nonlinear", sigma=sigma, pdih=pdih,
                           n_elements_semispan=n_elements_semispan, dt=dt, speed=speed,
                           chordwise_panels=chordwise_panels, wake_panels=wake_panels,
                           cache_dir=cache_dir, wake_end=wake_end)  # fmt: skip
    system = build_monolithic(sim)
    return system, modes(system, k=min(k, system.n_states - 3), reference=reference)
