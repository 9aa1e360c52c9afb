"""Deterministic gust velocity fields for the UVLM (1-cos, sharp-edged) and their algebra.

Every field is a :class:`GustField`: ``velocity(points, t)`` maps inertial (frame G) points,
shape ``(n, 3)``, at time ``t`` [s] to the gust velocity at those points in G, shape ``(n, 3)``
[m/s], vectorized over the points. ``field(points, t)`` is an alias. Fields add: ``g1 + g2``
(or ``sum([g1, g2, ...])``) is a :class:`GustSum`; :class:`ZeroGust` is the neutral element.

Frozen-gust convention (used by every 1-D gust and by :mod:`flexgym.aero.turbulence`)
----------------------------------------------------------------------------------------
The gust is a plane pattern *frozen in the air mass* (Taylor's hypothesis):

* ``front_position`` p0 [m, G]: a point on the gust front (the plane where the pattern starts,
  s = 0) at t = 0;
* ``flight_direction`` e_f (unit, G; default +x_G): the direction the aircraft flies; the
  gust planes are normal to it;
* ``wind`` w [m/s, G; default 0]: uniform velocity of the air mass, which carries the front,
  p_front(t) = p0 + w t.

The penetration distance of a point P at time t is

    s(P, t) = (P - p0 - w t) . e_f                                                   [m]

so s > 0 for points that have passed the front: a point further forward along e_f has the
larger s and meets the gust first. The field is u(P, t) = U(s(P, t)) d, with d the unit
gust direction and U the 1-D profile (U = 0 for s < 0). A panel rigidly carried at flight
speed V along e_f, a distance dx behind another, sees the same history delayed by dx / V.
The mean wind w only transports the pattern: ``velocity`` returns the gust perturbation
alone; add ``UniformWind(w)`` to the sum if the UVLM should also see the mean wind.

The frame G itself (z up or down) is the caller's: gust directions are given explicitly.

References
----------
* CS-25.341(a) / 14 CFR 25.341(a) (Amdt. 25-141): discrete 1-cos gust, U_ref table,
  gust-gradient range, flight-profile alleviation factor F_g.
* docs/references.md#E1 (the values above, with sources).
* ISA / U.S. Standard Atmosphere 1976 for :func:`isa_density_ratio`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence

import numpy as np

__all__ = [
    "GustField",
    "ZeroGust",
    "UniformWind",
    "GustSum",
    "FrozenGust",
    "OneMinusCosineGust",
    "SharpEdgedGust",
    "reference_gust_velocity",
    "flight_profile_alleviation_factor",
    "design_gust_velocity",
    "isa_density_ratio",
    "GUST_GRADIENT_MIN_M",
    "GUST_GRADIENT_MAX_M",
    "RHO0_ISA",
]

ArrayLike3 = Sequence[float] | np.ndarray

#: CS-25.341(a)(3) gust-gradient range, metric form [m] (30-350 ft in FAR 25.341).
GUST_GRADIENT_MIN_M = 9.0
GUST_GRADIENT_MAX_M = 107.0
#: ISA sea-level density [kg/m^3]; EAS = TAS * sqrt(rho / RHO0_ISA).
RHO0_ISA = 1.225

# CS-25.341(a)(5)(i) reference gust velocity U_ref, EAS, V_B..V_C (docs/references.md#E1):
# linear between these altitude breakpoints.
_UREF_ALT_M = np.array([0.0, 4572.0, 18288.0])
_UREF_EAS = np.array([17.07, 13.41, 6.36])


# --------------------------------------------------------------------------- input checks
def _check_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points contain NaN or infinite coordinates")
    return p


def _check_time(t: float) -> float:
    tt = float(t)
    if not math.isfinite(tt):
        raise ValueError(f"time t must be finite, got {t!r}")
    return tt


def _vector(v: ArrayLike3, name: str, *, unit: bool = False) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite components")
    if unit:
        n = float(np.linalg.norm(a))
        if n == 0.0:
            raise ValueError(f"{name} must be a non-zero vector")
        a = a / n
    return a


def _finite(x: float, name: str) -> float:
    xx = float(x)
    if not math.isfinite(xx):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return xx


def _positive(x: float, name: str) -> float:
    xx = _finite(x, name)
    if xx <= 0.0:
        raise ValueError(f"{name} must be > 0, got {x!r}")
    return xx


# --------------------------------------------------------------------------- base classes
class GustField(ABC):
    """A gust velocity field u(P, t) in the inertial frame G [m/s]."""

    def velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        """Gust velocity at ``points`` (shape (n, 3), frame G, [m]) at time ``t`` [s].

        Returns an ``(n, 3)`` array in G [m/s]. Raises ``ValueError`` for a wrong shape,
        non-finite points or a non-finite time.
        """
        return self._velocity(_check_points(points), _check_time(t))

    def __call__(self, points: np.ndarray, t: float) -> np.ndarray:
        return self.velocity(points, t)

    @abstractmethod
    def _velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        """Checked-input kernel: ``points`` is a finite float (n, 3) array."""

    def __add__(self, other: GustField) -> GustField:
        if not isinstance(other, GustField):
            return NotImplemented
        return GustSum([self, other])

    def __radd__(self, other: object) -> GustField:
        # Lets the builtin sum() start from 0.
        if isinstance(other, int) and other == 0:
            return self
        return NotImplemented


class ZeroGust(GustField):
    """The zero field (calm air)."""

    def _velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        return np.zeros_like(points)

    def __repr__(self) -> str:
        return "ZeroGust()"


class UniformWind(GustField):
    """A steady uniform wind ``w`` [m/s, G], the same at every point and time."""

    def __init__(self, wind: ArrayLike3) -> None:
        self.wind = _vector(wind, "wind")

    def _velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        return np.broadcast_to(self.wind, points.shape).copy()

    def __repr__(self) -> str:
        return f"UniformWind({self.wind.tolist()})"


class GustSum(GustField):
    """Superposition u = sum_i u_i of gust fields (nested sums are flattened)."""

    def __init__(self, fields: Iterable[GustField]) -> None:
        flat: list[GustField] = []
        for f in fields:
            if not isinstance(f, GustField):
                raise ValueError(f"GustSum accepts GustField objects only, got {type(f)!r}")
            flat.extend(f.fields if isinstance(f, GustSum) else [f])
        self.fields: tuple[GustField, ...] = tuple(flat)

    def _velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        out = np.zeros_like(points)
        for f in self.fields:  # loop over fields (few), not over points
            out += f._velocity(points, t)
        return out

    def __repr__(self) -> str:
        return f"GustSum({list(self.fields)!r})"


class FrozenGust(GustField):
    """A 1-D gust profile U(s) frozen in the air mass: u(P, t) = U(s(P, t)) d.

    Parameters
    ----------
    direction : 3-vector, G
        Gust velocity direction d (normalized here; the profile carries the magnitude).
    front_position : 3-vector, G [m]
        p0, a point of the gust front (s = 0) at t = 0. Default origin.
    flight_direction : 3-vector, G
        e_f, the aircraft's flight direction (normalized). Default +x_G.
    wind : 3-vector, G [m/s]
        w, uniform air-mass velocity carrying the front. Default zero.

    s(P, t) = (P - p0 - w t) . e_f, see the module docstring.
    """

    def __init__(
        self,
        direction: ArrayLike3,
        *,
        front_position: ArrayLike3 = (0.0, 0.0, 0.0),
        flight_direction: ArrayLike3 = (1.0, 0.0, 0.0),
        wind: ArrayLike3 = (0.0, 0.0, 0.0),
    ) -> None:
        self.direction = _vector(direction, "direction", unit=True)
        self.front_position = _vector(front_position, "front_position")
        self.flight_direction = _vector(flight_direction, "flight_direction", unit=True)
        self.wind = _vector(wind, "wind")

    def penetration(self, points: np.ndarray, t: float) -> np.ndarray:
        """Penetration distance s(P, t) = (P - p0 - w t) . e_f [m] of each point, shape (n,)."""
        p = _check_points(points)
        return self._penetration(p, _check_time(t))

    def _penetration(self, points: np.ndarray, t: float) -> np.ndarray:
        return (points - (self.front_position + self.wind * t)) @ self.flight_direction

    @abstractmethod
    def profile(self, s: np.ndarray) -> np.ndarray:
        """Gust magnitude U(s) [m/s] along the penetration coordinate s [m] (vectorized)."""

    def _velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        u = self.profile(self._penetration(points, t))
        return u[:, None] * self.direction[None, :]


# --------------------------------------------------------------------------- discrete gusts
class OneMinusCosineGust(FrozenGust):
    """Discrete 1-cos gust, CS-25.341(a) / FAR 25.341(a) shape.

    U(s) = (U_ds / 2) (1 - cos(pi s / H))  for 0 <= s <= 2H,  else 0,

    with U_ds the design (peak) gust velocity [m/s, TAS], H the gust gradient [m] (distance to
    the peak; the gust length is 2H). This constructor takes U_ds directly and accepts any
    H > 0 (HALE studies use U_ds as a fraction of the flight speed, docs/references.md#E1);
    :meth:`from_cs25` applies the regulatory amplitude and the 9-107 m range. ``amplitude``
    may be negative (a down-gust along ``direction``). ``placement``: the frozen-gust keywords
    ``front_position``, ``flight_direction``, ``wind`` of :class:`FrozenGust`, which alone
    defines them (an unknown keyword is a TypeError there).
    """

    def __init__(
        self,
        amplitude: float,
        gradient: float,
        direction: ArrayLike3,
        **placement: ArrayLike3,
    ) -> None:
        super().__init__(direction, **placement)
        self.amplitude = _finite(amplitude, "gust amplitude U_ds")
        self.gradient = _positive(gradient, "gust gradient H")

    @property
    def length(self) -> float:
        """Gust length 2H [m]."""
        return 2.0 * self.gradient

    def profile(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        inside = (s >= 0.0) & (s <= 2.0 * self.gradient)
        return np.where(
            inside, 0.5 * self.amplitude * (1.0 - np.cos(np.pi * s / self.gradient)), 0.0
        )

    @classmethod
    def from_cs25(
        cls,
        gradient: float,
        altitude: float,
        direction: ArrayLike3,
        *,
        alleviation_factor: float = 1.0,
        density_ratio: float = 1.0,
        **placement: ArrayLike3,
    ) -> OneMinusCosineGust:
        """1-cos gust with the CS-25.341(a) design velocity, see :func:`design_gust_velocity`.

        Raises ``ValueError`` if H is outside 9-107 m or the altitude outside 0-18288 m.
        """
        u_ds = design_gust_velocity(
            gradient, altitude, alleviation_factor=alleviation_factor, density_ratio=density_ratio
        )
        return cls(u_ds, gradient, direction, **placement)

    def __repr__(self) -> str:
        return (
            f"OneMinusCosineGust(amplitude={self.amplitude}, gradient={self.gradient}, "
            f"direction={self.direction.tolist()})"
        )


class SharpEdgedGust(FrozenGust):
    """Sharp-edged (step) gust: U(s) = U0 for s >= 0, else 0 (Kussner-function tests).

    ``amplitude`` U0 [m/s]; ``placement`` as :class:`FrozenGust`. U(0) = U0.
    """

    def __init__(
        self,
        amplitude: float,
        direction: ArrayLike3,
        **placement: ArrayLike3,
    ) -> None:
        super().__init__(direction, **placement)
        self.amplitude = _finite(amplitude, "gust amplitude U0")

    def profile(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.where(s >= 0.0, self.amplitude, 0.0)

    def __repr__(self) -> str:
        return f"SharpEdgedGust(amplitude={self.amplitude}, direction={self.direction.tolist()})"


# --------------------------------------------------------------------------- CS-25.341(a)
def reference_gust_velocity(altitude: float) -> float:
    """CS-25.341(a)(5)(i) reference gust velocity U_ref [m/s, EAS] (V_B to V_C).

    17.07 m/s at sea level, linear to 13.41 m/s at 4572 m, linear to 6.36 m/s at 18288 m
    (56 -> 44 -> 20.86 ft/s EAS at 0 / 15,000 / 60,000 ft; docs/references.md#E1). Raises
    ``ValueError`` outside 0-18288 m: above it (e.g. HALE at 20 km) the rule gives nothing,
    use :class:`OneMinusCosineGust` with a chosen amplitude instead.
    """
    h = _finite(altitude, "altitude")
    if h < _UREF_ALT_M[0] or h > _UREF_ALT_M[-1]:
        raise ValueError(
            f"altitude {h} m is outside the CS-25.341 U_ref table (0-18288 m); "
            "give the gust amplitude directly instead (e.g. a fraction of the flight speed)"
        )
    return float(np.interp(h, _UREF_ALT_M, _UREF_EAS))


def flight_profile_alleviation_factor(
    altitude: float, z_mo: float, mlw: float, mtow: float, mzfw: float
) -> float:
    """Flight-profile alleviation factor F_g of CS-25.341(a)(6) (docs/references.md#E1).

    F_g0 = (F_gz + F_gm) / 2 at sea level, with F_gz = 1 - Z_mo / 76200 m,
    F_gm = sqrt(R2 tan(pi R1 / 4)), R1 = MLW / MTOW, R2 = MZFW / MTOW; F_g rises linearly
    with altitude to 1 at Z_mo (maximum operating altitude [m]) and is 1 above it.
    Masses in any one unit.
    """
    h = _finite(altitude, "altitude")
    z_mo = _positive(z_mo, "maximum operating altitude Z_mo")
    mlw = _positive(mlw, "MLW")
    mtow = _positive(mtow, "MTOW")
    mzfw = _positive(mzfw, "MZFW")
    r1, r2 = mlw / mtow, mzfw / mtow
    if r1 > 1.0 or r2 > 1.0:
        raise ValueError(f"need MLW <= MTOW and MZFW <= MTOW, got R1={r1:.4g}, R2={r2:.4g}")
    if h < 0.0:
        raise ValueError(f"altitude must be >= 0 m, got {h}")
    f_gz = 1.0 - z_mo / 76200.0
    f_gm = math.sqrt(r2 * math.tan(math.pi * r1 / 4.0))
    f_g0 = 0.5 * (f_gz + f_gm)
    return 1.0 if h >= z_mo else f_g0 + (1.0 - f_g0) * h / z_mo


def design_gust_velocity(
    gradient: float,
    altitude: float,
    *,
    alleviation_factor: float = 1.0,
    density_ratio: float = 1.0,
) -> float:
    """CS-25.341(a) design gust velocity U_ds [m/s].

    U_ds,EAS = U_ref(altitude) * F_g * (H / 107 m)^(1/6)       (H in m; FAR: (H / 350 ft)^(1/6))

    returned as TAS: U_ds = U_ds,EAS / sqrt(density_ratio), density_ratio = rho / rho0 with
    rho0 = 1.225 kg/m^3 (ISA sea level); the default 1 returns EAS. F_g from
    :func:`flight_profile_alleviation_factor` (default 1, no alleviation).
    Raises ``ValueError`` if H is outside 9-107 m (CS-25.341(a)(3)).
    """
    h_grad = _finite(gradient, "gust gradient H")
    if not GUST_GRADIENT_MIN_M <= h_grad <= GUST_GRADIENT_MAX_M:
        raise ValueError(
            f"gust gradient H = {h_grad} m is outside the CS-25.341(a) range "
            f"{GUST_GRADIENT_MIN_M:g}-{GUST_GRADIENT_MAX_M:g} m (30-350 ft); "
            "use OneMinusCosineGust(amplitude, H, ...) for a non-regulatory gust"
        )
    f_g = _positive(alleviation_factor, "alleviation factor F_g")
    if f_g > 1.0:
        raise ValueError(f"alleviation factor F_g must be in (0, 1], got {f_g}")
    sig = _positive(density_ratio, "density ratio rho/rho0")
    u_eas = reference_gust_velocity(altitude) * f_g * (h_grad / GUST_GRADIENT_MAX_M) ** (1.0 / 6.0)
    return u_eas / math.sqrt(sig)


def isa_density_ratio(altitude: float) -> float:
    """ISA density ratio rho / rho0 for 0-20000 m geometric altitude (US Std. Atm. 1976).

    The geometric altitude h is converted to geopotential H = r0 h / (r0 + h),
    r0 = 6356766 m; troposphere T = 288.15 K - 6.5 K/km H to H = 11 km, isothermal
    216.65 K above. rho(20 km) = 0.08891 kg/m^3.
    """
    h = _finite(altitude, "altitude")
    if not 0.0 <= h <= 20000.0:
        raise ValueError(f"isa_density_ratio covers 0-20000 m, got {h} m")
    r0 = 6356766.0
    hg = r0 * h / (r0 + h)  # geopotential altitude [m]
    g0, r_air, lapse, t0 = 9.80665, 287.05287, 0.0065, 288.15
    expo = g0 / (r_air * lapse) - 1.0  # rho ~ T^(g/(R lambda) - 1) in a linear-lapse layer
    if hg <= 11000.0:
        return (1.0 - lapse * hg / t0) ** expo
    t11 = t0 - lapse * 11000.0
    return (t11 / t0) ** expo * math.exp(-g0 * (hg - 11000.0) / (r_air * t11))
