"""What every flight simulation shares: input checks, the start state, air data, marching.

Used by :class:`~flexgym.aeroelastic.coupled.CoupledSimulation` (nonlinear aerodynamics) and
:class:`~flexgym.linear.flight.LinearAeroSimulation` (Eq. 14), so that both accept and
reject the same inputs and start from the same state.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from flexgym.aeroelastic.trim import TrimResult
from flexgym.rotations import euler_to_quaternion
from flexgym.structure import BeamState


def check_controls(controls: dict | None, known: Iterable[str]) -> dict[str, float]:
    """Control inputs (rad) by name, checked: known names, finite values."""
    known = list(known)
    out = {}
    for name, value in (controls or {}).items():
        if name not in known:
            raise ValueError(f"unknown control input {name!r}; the aircraft has {known}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"control input {name!r} must be finite, got {value!r}")
        out[name] = v
    return out


def trim_controls(trim: TrimResult, names: Iterable[str]) -> dict[str, float]:
    """Every control input of the aircraft at its trim value (zero unless the trim set it)."""
    return {**dict.fromkeys(names, 0.0), **trim.controls}


def check_thrust(thrust: float | None) -> float | None:
    """Thrust per propeller (N), checked finite; None keeps the current value."""
    if thrust is None:
        return None
    t = float(thrust)
    if not math.isfinite(t):
        raise ValueError(f"thrust must be finite, got {thrust!r}")
    return t


def start_state(
    trim: TrimResult,
    initial: BeamState | None,
    roll: float,
    sideslip: float,
    rates: np.ndarray | tuple,
) -> BeamState:
    """The trimmed shape (or ``initial``) at pitch α_trim banked by ``roll``, its air velocity
    turned by ``sideslip``, body rates ``rates`` (p, q, r), at the origin of G at t = 0."""
    for name, v in (("roll", roll), ("sideslip", sideslip)):
        if not math.isfinite(float(v)):
            raise ValueError(f"{name} must be finite, got {v!r}")
    rates = np.asarray(rates, dtype=float)
    if rates.shape != (3,) or not np.all(np.isfinite(rates)):
        raise ValueError(f"rates must be 3 finite values (p, q, r), got {rates!r}")
    st = (initial if initial is not None else trim.state).copy()
    st.quat = euler_to_quaternion(np.array([roll, trim.alpha, 0.0]))
    st.position_g = np.zeros(3)
    st.time = 0.0
    speed = float(np.linalg.norm(st.beta[:3]))
    a = trim.alpha
    cb, sb = math.cos(sideslip), math.sin(sideslip)
    st.beta = np.r_[speed * np.array([math.cos(a) * cb, sb, math.sin(a) * cb]), rates]
    return st


def air_data(v_a: np.ndarray, c_ag: np.ndarray, wind_g: np.ndarray) -> tuple[float, float, float]:
    """(airspeed, α, β) of the air velocity at the origin of A (v_A in A, wind in G)."""
    v_air = v_a - c_ag @ wind_g
    speed = float(np.linalg.norm(v_air))
    alpha = float(np.arctan2(v_air[2], v_air[0]))
    beta = float(np.arcsin(np.clip(v_air[1] / max(speed, 1e-12), -1, 1)))
    return speed, alpha, beta


def wrap_near(angle: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """``angle`` shifted by multiples of 2π to lie within π of ``previous``."""
    return previous + (angle - previous + np.pi) % (2.0 * np.pi) - np.pi


def root_element(aircraft, wing: str) -> int:
    """The element of ``wing`` ("right_wing" / "left_wing") that starts at the reference node."""
    root, tip_side = aircraft.reference_node, getattr(aircraft, wing)[1]
    for e, nodes in enumerate(aircraft.model.element_nodes()):
        if nodes[0] == root and tip_side in nodes:
            return e
    raise ValueError(f"no {wing} root element")


def march(sim, duration: float, progress: bool = False, callback=None, desc: str = "flight"):
    """Step ``sim`` for ``duration`` seconds; the output rows (OUTPUT_COLUMNS) from t = 0."""
    n = int(round(duration / sim.dt))
    rows = [sim.outputs().as_row()]
    it = range(n)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=desc, unit="step")
    for _ in it:
        out = sim.step()
        rows.append(out.as_row())
        if callback is not None:
            callback(sim, out)
    return np.array(rows)
