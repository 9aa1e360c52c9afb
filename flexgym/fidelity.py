"""Fidelity factory: one call gives a trimmed, ready-to-fly simulation of an aircraft at a fidelity.

A *fidelity* is a pair (structure, aero) of model choices (docs/formulation.md 7):

* ``structure``: ``nonlinear`` (geometrically-exact beam, Eq. 3), ``modal`` (linear-flexible /
  nonlinear-rigid on free-free modes about the trim, Eq. 8-9), ``mean-axes`` (Eq. 15-16) and
  ``rigid`` (the six rigid modes about the trimmed shape);
* ``aero``: ``nonlinear`` (the UVLM on the deformed, moving lattice), ``linear`` (the linear
  UVLM of Eq. 10 on the trimmed lattice frozen in the body frame, coupled monolithically to the
  modal structure with the nonlinear rigid body: Eq. 14, flexgym.linear.flight) and
  ``reduced`` (its balanced truncation); the last two need a modal structure.

:func:`flight_simulation` takes any :class:`flexgym.coupling.Aircraft` and its trim;
:func:`flexgym.scenarios.hale.build_simulation` is the paper's HALE through it.

The trim and the modal tensors are the expensive parts of a start; with ``cache_dir`` they are
stored on disk and reloaded, so that a thousand resets cost one trim. The cache key covers every
input that changes them (the aircraft's own arrays, the discretization, speed, density, gravity,
a format version and a digest of the engine's source code); files are written atomically
(write, then rename), a file that cannot be read is recomputed, and concurrent workers filling
one cache never see a partial file.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flexgym import progress
from flexgym.aero.uvlm import WAKE_ENDS
from flexgym.aeroelastic.coupled import CoupledSimulation
from flexgym.aeroelastic.trim import TrimResult
from flexgym.constants import GRAVITY
from flexgym.coupling.aircraft import Aircraft
from flexgym.structure import BeamState
from flexgym.structure.modal import ModalIntegrator, ModalModel

#: structure models (the ``structure`` argument everywhere)
STRUCTURES = ("nonlinear", "modal", "mean-axes", "rigid")
#: aerodynamics models (the ``aero`` argument everywhere)
AERODYNAMICS = ("nonlinear", "linear", "reduced")
#: aerodynamics models offered (linear and reduced: the Eq. 14 flight model, modal structures)
AVAILABLE_AERODYNAMICS = AERODYNAMICS
#: bump when the trim or modal computation changes, so old cache files are not reused
CACHE_VERSION = 2

#: what the cache did in this process, by kind: {"trim": {"hit": n, "miss": n, "bad": n}, ...}
cache_stats: dict[str, dict[str, int]] = {}


def _count(kind: str, event: str) -> None:
    cache_stats.setdefault(kind, {"hit": 0, "miss": 0, "bad": 0})[event] += 1


def aircraft_fingerprint(aircraft: Aircraft) -> str:
    """Digest of every array that defines the aircraft (structure, masses, lattices, controls)."""
    h = hashlib.sha1()

    def add(obj) -> None:
        for name in sorted(vars(obj)):
            value = getattr(obj, name)
            if isinstance(value, np.ndarray) and value.dtype != object:
                h.update(name.encode())
                h.update(np.ascontiguousarray(value).tobytes())
            elif isinstance(value, (int, float, str)):
                h.update(f"{name}={value!r}".encode())

    add(aircraft.model)
    for att in aircraft.aero_map.attachments:
        add(att)
        add(att.surface)
        for name, gain in sorted(att.gains().items()):
            h.update(name.encode())
            h.update(gain.tobytes())
    return h.hexdigest()


_CODE_VERSION: str | None = None


def code_version() -> str:
    """Digest of the engine's source (every flexgym/**/*.py): part of every cache key, so a
    cached trim or model is never reused by code that would compute it differently."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        root = Path(__file__).resolve().parent
        h = hashlib.sha1()
        for path in sorted(root.rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
        _CODE_VERSION = h.hexdigest()[:16]
    return _CODE_VERSION


def _key(**params) -> str:
    return hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:20]


def atomic_save(path: Path, write: Callable[[Path], None]) -> None:
    """Write a file through ``write(tmp)`` into the same folder, then rename it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


_BAD_FILE = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)


def _load_or_none(kind: str, path: Path, load: Callable[[Path], object]):
    if not path.exists():
        _count(kind, "miss")
        return None
    try:
        if not zipfile.is_zipfile(path):  # numpy would call it "pickled data"
            raise ValueError("not a flexgym cache file (an .npz archive); garbage or truncated")
        obj = load(path)
    except _BAD_FILE as exc:  # corrupt, truncated or foreign: recompute and overwrite
        warnings.warn(f"{kind} cache file {path} unreadable: {exc}; recomputing it", stacklevel=3)
        _count(kind, "bad")
        return None
    _count(kind, "hit")
    return obj


def save_trim(path: Path, trim: TrimResult) -> None:
    st = trim.state

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, x=[trim.alpha, trim.elevator, trim.thrust, trim.speed, trim.rho],
                     residual=trim.residual, pos=st.pos, rot=st.rot, beta=st.beta,
                     iterations=trim.iterations,
                     wake_length=np.nan if trim.wake_length is None else trim.wake_length,
                     )  # fmt: skip

    atomic_save(Path(path), write)


def load_trim(path: Path, aircraft: Aircraft) -> TrimResult:
    with np.load(path) as d:
        st = BeamState.undeformed(aircraft.model.nodes0)
        if d["pos"].shape != st.pos.shape:
            raise ValueError(f"{path}: cached trim belongs to a different structure")
        st.pos[:], st.rot[:], st.beta = d["pos"], d["rot"], d["beta"].copy()
        a, e, t, v, rho = (float(x) for x in d["x"])
        residual, iterations = d["residual"].copy(), int(d["iterations"])
        wake = float(d["wake_length"]) if "wake_length" in d else np.nan
    return TrimResult(a, e, t, st, None, [], residual, iterations, v, rho, [],
                      tuple(aircraft.aero_map.controls),
                      None if np.isnan(wake) else wake)  # fmt: skip


def check_positive(name: str, value) -> float:
    """``value`` as a positive finite float, or ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return v


def check_count(name: str, value, minimum: int) -> int:
    """``value`` as an integer >= ``minimum``, or ValueError naming ``name``."""
    if isinstance(value, bool) or int(value) != value or int(value) < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_gravity(value) -> float:
    """Gravity (m/s²) as a finite float >= 0, or ValueError."""
    g = float(value)
    if not (math.isfinite(g) and g >= 0.0):
        raise ValueError(f"gravity must be >= 0 and finite, got {value!r}")
    return g


def check_wake(wake_end: str, wake_panels, dt: float) -> tuple[int, float] | None:
    """(rows, Δt) of a finite wake, None for the semi-infinite one (the trim's wake key)."""
    if wake_end not in WAKE_ENDS:
        raise ValueError(f"wake_end must be one of {WAKE_ENDS}, got {wake_end!r}")
    rows = check_count("wake_panels", wake_panels, 1)
    return (rows, float(dt)) if wake_end == "finite" else None


def check_fidelity(structure: str, aero: str) -> None:
    """Raise ValueError for an unknown or not (yet) offered structure/aerodynamics pairing."""
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, got {structure!r}")
    if aero not in AERODYNAMICS:
        raise ValueError(f"aero must be one of {AERODYNAMICS}, got {aero!r}")
    if aero not in AVAILABLE_AERODYNAMICS:
        raise ValueError(f"aero={aero!r} is not available; available: {AVAILABLE_AERODYNAMICS}")
    if aero != "nonlinear" and structure == "nonlinear":
        raise ValueError(
            f"aero={aero!r} linearizes the aerodynamics on the trimmed lattice frozen in the body "
            "frame: it needs a modal structure (modal, mean-axes or rigid), not the nonlinear "
            "beam, whose large deformations the frozen lattice would not follow"
        )


def structure_integrator(structure: str, modal: ModalModel | None, dt: float,
                         frame_drift: bool = False):  # fmt: skip
    """The integrator of one structure fidelity (None for ``nonlinear``: the coupled simulation
    then builds the geometrically-exact beam's Newmark integrator); ``modal`` holds the modes
    about the trim (6 rigid ones only for ``rigid``). ``frame_drift``: the mean-axes geometry
    with each elastic mode's frame motion (:class:`ModalIntegrator`)."""
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, got {structure!r}")
    if structure == "nonlinear":
        return None
    variant = "mean-axes" if structure == "mean-axes" else "modal"
    return ModalIntegrator(modal, dt, structure=variant, frame_drift=frame_drift)


def modal_model(
    aircraft: Aircraft,
    trim: TrimResult,
    structure: str,
    n_modes: int,
    cache: Path | None = None,
    key: dict | None = None,
) -> ModalModel | None:
    """The free-free modes about the trim that a structure model flies on (None: ``nonlinear``):
    ``n_modes`` elastic modes (none for ``rigid``) plus the six rigid-body modes. With ``cache``
    (a folder) and ``key`` (the parameters of the trim) they are stored there and reloaded."""
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, got {structure!r}")
    if structure == "nonlinear":
        return None
    n_el = 0 if structure == "rigid" else n_modes
    modal = None
    if cache is not None:
        modal_file = cache / f"modes_{_key(**(key or {}), n_modes=n_el)}.npz"
        modal = _load_or_none("modes", modal_file, lambda p: ModalModel.load(p, aircraft.model))
    if modal is None:
        with progress.step("computing the modes and modal tensors", "seconds"):
            modal = ModalModel.build(aircraft.model, n_elastic=n_el, equilibrium=trim.state)
        if cache is not None:
            atomic_save(modal_file, lambda tmp: modal.save(tmp))
    return modal


def flight_simulation(
    aircraft: Aircraft,
    trim: TrimResult | Callable[[], TrimResult],
    structure: str = "nonlinear",
    aero: str = "nonlinear",
    n_modes: int = 20,
    dt: float = 0.05,
    gravity: float = GRAVITY,
    cache_dir: str | Path | None = None,
    cache_key: dict | None = None,
    **simulation_options,
):
    """Simulation of ``aircraft`` about its trim at one fidelity (not yet reset).

    ``trim``: the trim, or a function computing it (called only when the cache has none).
    ``cache_key``: the parameters the trim depends on beyond the aircraft and gravity (speed,
    density, ...), part of every cache file name. ``simulation_options`` go to
    :class:`CoupledSimulation` or :class:`~flexgym.linear.flight.
    LinearAeroSimulation` (``gust``, ``wake_panels``, ...).
    """
    check_fidelity(structure, aero)
    n_modes = check_count("n_modes", n_modes, 1)
    dt, gravity = check_positive("dt", dt), check_gravity(gravity)
    progress.announce_compilation()
    cache = Path(cache_dir) if cache_dir is not None else None
    base = dict(aircraft=aircraft_fingerprint(aircraft), **(cache_key or {}), g=gravity,
                version=CACHE_VERSION, code=code_version())  # fmt: skip
    if isinstance(trim, TrimResult):
        trim_result = trim
    else:
        trim_result = None
        if cache is not None:
            cache.mkdir(parents=True, exist_ok=True)
            trim_file = cache / f"trim_{_key(**base)}.npz"
            trim_result = _load_or_none("trim", trim_file, lambda p: load_trim(p, aircraft))
        if trim_result is None:
            with progress.step("trimming the aircraft", "seconds"):
                trim_result = trim()
            if cache is not None:
                save_trim(trim_file, trim_result)
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    modal = modal_model(aircraft, trim_result, structure, n_modes, cache, base)
    # mean axes under the nonlinear UVLM: the drift-consistent geometry (docs/hale.md "Mean-axes
    # geometry"); the paper-FMB reading fed the UVLM modes without their rigid part, grew a
    # 6.6 Hz oscillation at sigma = 1.5 and ran the airspeed away (validation/
    # mean_axes_departure.py). The Eq. 14 flights assemble their maps once: no difference there
    integrator = structure_integrator(structure, modal, dt, frame_drift=aero == "nonlinear")
    if aero == "nonlinear":
        return CoupledSimulation(aircraft, trim_result, dt=dt, integrator=integrator,
                                 gravity=gravity, **simulation_options)  # fmt: skip
    from flexgym.linear.flight import (
        LinearAeroSimulation,
        build_flight_model,
        load_flight_model,
        save_flight_model,
    )

    n_el = 0 if structure == "rigid" else n_modes
    wake = int(simulation_options.pop("wake_panels", 20))
    wake_end = simulation_options.pop("wake_end", "semi-infinite")
    order = simulation_options.pop("order", None)
    flight = None
    if cache is not None:
        ends = {} if wake_end == "semi-infinite" else {"wake_end": wake_end}
        key = _key(**base, n_modes=n_el, dt=dt, wake=wake, aero=aero, order=order, **ends)
        flight_file = cache / f"flight_{key}.npz"
        flight = _load_or_none("flight", flight_file, load_flight_model)
    if flight is None:
        expect = "about a minute" if aero == "linear" else "one to two minutes: balanced truncation"
        with progress.step(f"building the Eq. 14 flight model, aero={aero}", expect):
            flight = build_flight_model(aircraft, trim_result, integrator, dt, wake, aero, order,
                                        gravity, wake_end=wake_end)  # fmt: skip
        if cache is not None:
            atomic_save(flight_file, lambda tmp: save_flight_model(tmp, flight))
    return LinearAeroSimulation(aircraft, trim_result, integrator, dt=dt, aero=aero,
                                gravity=gravity, model=flight, **simulation_options)  # fmt: skip
