"""Continuous atmospheric turbulence (von Karman, Dryden) as frozen 1-D fields.

Each turbulence component is a :class:`~flexgym.aero.gusts.FrozenGust`: a random record
U(s) of one velocity component, generated once (seeded) on a uniform grid of the penetration
coordinate s in [0, record_length] [m], frozen in the air mass, and linearly interpolated at
each point's own s = (P - p0 - w t) . e_f (see :mod:`flexgym.aero.gusts`). Panels spread
along the flight direction therefore see correctly delayed turbulence. U = 0 outside the
record; an optional raised-cosine fade-in over ``ramp_length`` avoids a step at s = 0.

PSD convention (one-sided, spatial)
-----------------------------------
Omega [rad/m] is the spatial frequency; Phi(Omega) is one-sided with

    sigma^2 = integral_0^inf Phi(Omega) dOmega.

The temporal PSD at flight speed V is Phi_t(omega) = Phi(omega / V) / V, omega = Omega V.
With the two-sided S(Omega) = FT of the autocorrelation, S = pi Phi.

Spectra (L = scale length [m], sigma = the RMS intensity [m/s], the argument ``intensity``):

* von Karman, vertical / lateral:
  Phi = sigma^2 (L/pi) [1 + (8/3)(a L Omega)^2] / [1 + (a L Omega)^2]^(11/6)
* von Karman, longitudinal: Phi = sigma^2 (2L/pi) / [1 + (a L Omega)^2]^(5/6)
* Dryden, vertical / lateral: Phi = sigma^2 (L/pi) [1 + 3 (L Omega)^2] / [1 + (L Omega)^2]^2
* Dryden, longitudinal: Phi = sigma^2 (2L/pi) / [1 + (L Omega)^2]

(CS/FAR-25 Appendix G and MIL-HDBK-1797B / MIL-F-8785C forms with one L for all three
components; docs/references.md#E2.) The regulations print a = 1.339, the rounded value of
a = Gamma(1/3) / (sqrt(pi) Gamma(5/6)) = 1.33898...; we use the exact constant
(:data:`VON_KARMAN_A`), for which the spectra integrate to sigma^2 exactly (with 1.339 the
integral is short by 1.1e-5 relative). Defaults L = 762 m (2500 ft, von Karman) and
L = 533.4 m (1750 ft, Dryden, medium/high altitude).

Generation
----------
* Dryden: the rational spectra factor exactly, pi Phi = |H(i Omega)|^2, with
  H_u = sigma sqrt(2L) / (1 + L p) and H_w = sigma sqrt(L) (1 + sqrt(3) L p) / (1 + L p)^2,
  p the Laplace variable in s. Unit white noise through the state-space form is discretized
  exactly in distribution (Van Loan's matrix exponential for the noise covariance), so the
  grid samples are exact samples of the continuous Dryden process. A 40 L burn-in makes the
  record stationary (transient below 1e-15 relative).
* von Karman: FFT synthesis on the periodic grid, U(s_j) = sum_k A_k cos(Omega_k s_j + phi_k),
  Omega_k = 2 pi k / (N ds), A_k = sqrt(2 Phi(Omega_k) dOmega), phi_k uniform random
  (Shinozuka-type spectral representation; ``gaussian=True`` draws Rayleigh amplitudes
  instead, a Gaussian process). The record variance is sum_k Phi(Omega_k) dOmega, i.e.
  sigma^2 less the power beyond Nyquist (pi/ds) and below dOmega / 2.

Randomness: ``seed`` is anything :func:`numpy.random.default_rng` accepts; the same int
seed gives the same field bit for bit on one machine.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.signal
from scipy.special import gamma

from flexgym.aero.gusts import ArrayLike3, FrozenGust, GustSum, _positive, _vector

__all__ = [
    "VON_KARMAN_A",
    "VON_KARMAN_L_DEFAULT",
    "DRYDEN_L_DEFAULT",
    "COMPONENTS",
    "von_karman_psd",
    "dryden_psd",
    "dryden_state_space",
    "dryden_record",
    "von_karman_record",
    "FrozenTurbulence",
    "SpectralTurbulence",
    "VonKarmanTurbulence",
    "DrydenTurbulence",
    "turbulence_field",
]

Component = Literal["vertical", "lateral", "longitudinal"]
COMPONENTS: tuple[str, ...] = ("longitudinal", "lateral", "vertical")

#: a in the von Karman spectra; CS/FAR-25 App. G and MIL-HDBK-1797B print 1.339.
VON_KARMAN_A = float(gamma(1.0 / 3.0) / (math.sqrt(math.pi) * gamma(5.0 / 6.0)))
VON_KARMAN_L_DEFAULT = 762.0  # m, 2500 ft (docs/references.md#E2)
DRYDEN_L_DEFAULT = 533.4  # m, 1750 ft (docs/references.md#E2)


def _check_component(component: str) -> str:
    if component not in COMPONENTS:
        raise ValueError(f"component must be one of {COMPONENTS}, got {component!r}")
    return component


def _check_intensity(intensity: float) -> float:
    s = float(intensity)
    if not math.isfinite(s) or s < 0.0:
        raise ValueError(f"turbulence intensity must be finite and >= 0, got {intensity!r}")
    return s


def _check_omega(omega: np.ndarray) -> np.ndarray:
    w = np.asarray(omega, dtype=float)
    if np.any(w < 0.0) or not np.all(np.isfinite(w)):
        raise ValueError("spatial frequency Omega must be finite and >= 0 (one-sided PSD)")
    return w


# --------------------------------------------------------------------------- spectra
def von_karman_psd(
    omega: np.ndarray, intensity: float, length_scale: float, component: Component = "vertical"
) -> np.ndarray:
    """One-sided von Karman PSD Phi(Omega) [(m/s)^2 / (rad/m)], Omega [rad/m] (module doc)."""
    w = _check_omega(omega)
    sig = _check_intensity(intensity)
    big_l = _positive(length_scale, "length scale L")
    x2 = (VON_KARMAN_A * big_l * w) ** 2
    if _check_component(component) == "longitudinal":
        return sig**2 * (2.0 * big_l / math.pi) / (1.0 + x2) ** (5.0 / 6.0)
    return sig**2 * (big_l / math.pi) * (1.0 + (8.0 / 3.0) * x2) / (1.0 + x2) ** (11.0 / 6.0)


def dryden_psd(
    omega: np.ndarray, intensity: float, length_scale: float, component: Component = "vertical"
) -> np.ndarray:
    """One-sided Dryden PSD Phi(Omega) [(m/s)^2 / (rad/m)], Omega [rad/m] (module doc)."""
    w = _check_omega(omega)
    sig = _check_intensity(intensity)
    big_l = _positive(length_scale, "length scale L")
    x2 = (big_l * w) ** 2
    if _check_component(component) == "longitudinal":
        return sig**2 * (2.0 * big_l / math.pi) / (1.0 + x2)
    return sig**2 * (big_l / math.pi) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


def dryden_state_space(
    intensity: float, length_scale: float, component: Component = "vertical"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dryden shaping filter (A, B, C) in the spatial variable s: x' = A x + B w, U = C x.

    Driven by unit white noise w(s) (E[w(s) w(s')] = delta(s - s')), the output U has the
    two-sided PSD |C (i Omega - A)^-1 B|^2 = pi Phi(Omega) (one-sided Phi of :func:`dryden_psd`).
    """
    sig = _check_intensity(intensity)
    big_l = _positive(length_scale, "length scale L")
    if _check_component(component) == "longitudinal":
        # H_u(p) = sigma sqrt(2L) / (1 + L p)
        return (
            np.array([[-1.0 / big_l]]),
            np.array([[sig * math.sqrt(2.0 * big_l) / big_l]]),
            np.array([[1.0]]),
        )
    # H_w(p) = sigma sqrt(L) (1 + sqrt(3) L p) / (1 + L p)^2, controllable canonical form
    k = sig * math.sqrt(big_l) / big_l**2
    a = np.array([[0.0, 1.0], [-1.0 / big_l**2, -2.0 / big_l]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[k, k * math.sqrt(3.0) * big_l]])
    return a, b, c


def _exact_noise_discretization(
    a: np.ndarray, b: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """Van Loan (1978): Phi = e^{A h}, Q = int_0^h e^{A r} B B^T e^{A^T r} dr; returns (Phi, Q)."""
    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = b @ b.T
    m[n:, n:] = a.T
    e = scipy.linalg.expm(m * h)
    phi = e[n:, n:].T
    q = phi @ e[:n, n:]
    return phi, 0.5 * (q + q.T)


def _rng(seed: object) -> np.random.Generator:
    return np.random.default_rng(seed)  # type: ignore[arg-type]


def _check_grid(n: int, ds: float) -> tuple[int, float]:
    if int(n) != n or n < 2:
        raise ValueError(f"number of samples n must be an integer >= 2, got {n!r}")
    return int(n), _positive(ds, "grid spacing ds")


def dryden_record(
    n: int,
    ds: float,
    intensity: float,
    length_scale: float = DRYDEN_L_DEFAULT,
    component: Component = "vertical",
    seed: object = None,
) -> np.ndarray:
    """``n`` samples, spacing ``ds`` [m], of a stationary Dryden process [m/s] (exact in law)."""
    n, ds = _check_grid(n, ds)
    a, b, c = dryden_state_space(intensity, length_scale, component)
    phi, q = _exact_noise_discretization(a, b, ds)
    # Symmetric square root of Q (Q is ill-conditioned, ~ds^3, for ds << L: no Cholesky).
    lam, vec = np.linalg.eigh(q)
    g = vec * np.sqrt(np.clip(lam, 0.0, None))
    n_burn = int(math.ceil(40.0 * float(length_scale) / ds))
    rng = _rng(seed)
    z = rng.standard_normal((g.shape[1], n_burn + n))
    out = np.zeros(n_burn + n)
    # x_{k+1} = Phi x_k + G z_k, U_k = C x_k; one exact IIR filter per noise channel.
    for j in range(g.shape[1]):
        num, den = scipy.signal.ss2tf(phi, g[:, [j]], c, np.zeros((1, 1)))
        out += scipy.signal.lfilter(num[0], den, z[j])
    return out[n_burn:]


def von_karman_record(
    n: int,
    ds: float,
    intensity: float,
    length_scale: float = VON_KARMAN_L_DEFAULT,
    component: Component = "vertical",
    seed: object = None,
    *,
    gaussian: bool = False,
) -> np.ndarray:
    """``n`` samples, spacing ``ds`` [m], of von Karman turbulence [m/s] by FFT synthesis.

    The periodic FFT grid has N >= n points (fast length); the first n are returned.
    ``gaussian=False``: exact amplitudes, random phases; ``True``: complex-Gaussian
    coefficients (Rayleigh amplitudes), a Gaussian process with the same PSD.
    """
    n, ds = _check_grid(n, ds)
    n_fft = scipy.fft.next_fast_len(n, real=True)
    n_fft += n_fft % 2  # even N: bin N/2 is the Nyquist bin, left empty
    d_omega = 2.0 * math.pi / (n_fft * ds)
    k = np.arange(1, n_fft // 2)
    psd = von_karman_psd(k * d_omega, intensity, length_scale, component)
    rng = _rng(seed)
    coef = np.zeros(n_fft // 2 + 1, dtype=complex)
    if gaussian:
        z = rng.standard_normal((2, k.size))
        coef[1 : n_fft // 2] = np.sqrt(psd * d_omega) * (z[0] + 1j * z[1])
    else:
        phases = rng.uniform(0.0, 2.0 * math.pi, k.size)
        coef[1 : n_fft // 2] = np.sqrt(2.0 * psd * d_omega) * np.exp(1j * phases)
    # irfft(X)_j = (1/N) [X_0 + 2 sum_k Re(X_k e^{i Omega_k s_j})], so X_k = (N/2) c_k.
    x = scipy.fft.irfft(coef * (n_fft / 2.0), n=n_fft)
    return x[:n]


# --------------------------------------------------------------------------- fields
class FrozenTurbulence(FrozenGust):
    """A sampled 1-D record U(s_j), s_j = j ds, frozen in the air mass (linear interpolation).

    ``samples`` [m/s] on s = 0, ds, ..., (n-1) ds; U = 0 outside. ``ramp_length`` [m] >= 0
    multiplies the record by (1 - cos(pi s / ramp_length)) / 2 for s < ramp_length.
    ``placement`` (``front_position``, ``flight_direction``, ``wind``) as
    :class:`~flexgym.aero.gusts.FrozenGust`.
    """

    def __init__(
        self,
        samples: np.ndarray,
        ds: float,
        direction: ArrayLike3,
        *,
        ramp_length: float = 0.0,
        **placement: ArrayLike3,
    ) -> None:
        super().__init__(direction, **placement)
        u = np.array(samples, dtype=float)
        if u.ndim != 1 or u.size < 2 or not np.all(np.isfinite(u)):
            raise ValueError("samples must be a finite 1-D array of at least 2 values")
        self.ds = _positive(ds, "grid spacing ds")
        ramp = float(ramp_length)
        if not math.isfinite(ramp) or ramp < 0.0:
            raise ValueError(f"ramp_length must be finite and >= 0, got {ramp_length!r}")
        self.ramp_length = ramp
        self.s_grid = np.arange(u.size) * self.ds
        if ramp > 0.0:
            r = self.s_grid < ramp
            u[r] *= 0.5 * (1.0 - np.cos(np.pi * self.s_grid[r] / ramp))
        self.samples = u
        self.samples.flags.writeable = False

    @property
    def record_length(self) -> float:
        """Extent of the record along s [m]."""
        return float(self.s_grid[-1])

    def profile(self, s: np.ndarray) -> np.ndarray:
        return np.interp(s, self.s_grid, self.samples, left=0.0, right=0.0)


def _n_samples(record_length: float, ds: float) -> int:
    rl = _positive(record_length, "record_length")
    ds = _positive(ds, "grid spacing ds")
    if ds >= rl:
        raise ValueError(f"grid spacing ds = {ds} m must be smaller than record_length = {rl} m")
    return int(math.ceil(rl / ds)) + 1


@property
def _deprecated_sigma(self) -> float:
    """Deprecated: the RMS intensity, now ``intensity`` (σ is the stiffness factor elsewhere)."""
    warnings.warn("turbulence .sigma is renamed .intensity", DeprecationWarning, stacklevel=2)
    return self.intensity


class SpectralTurbulence(FrozenTurbulence):
    """A frozen record of one turbulence component drawn from a spectrum: the constructor that
    :class:`DrydenTurbulence` and :class:`VonKarmanTurbulence` share.

    Parameters: ``intensity`` RMS intensity σ_w [m/s] (>= 0); ``direction`` unit gust
    direction in G; ``component`` selects the spectrum form ("vertical"/"lateral" or
    "longitudinal"); ``length_scale`` L [m] (None: the subclass's ``default_length_scale``);
    ``record_length`` [m] and ``ds`` [m] the grid; ``seed``; ``ramp_length`` and ``placement``
    as :class:`FrozenTurbulence`. A subclass gives the spectrum (:meth:`psd`) and the draw of
    its record (:meth:`_draw`).
    """

    default_length_scale: float
    sigma = _deprecated_sigma

    def __init__(
        self,
        intensity: float,
        direction: ArrayLike3,
        *,
        component: Component = "vertical",
        length_scale: float | None = None,
        record_length: float = 20000.0,
        ds: float = 0.25,
        seed: object = None,
        ramp_length: float = 0.0,
        **placement: ArrayLike3,
    ) -> None:
        self.intensity = _check_intensity(intensity)
        scale = self.default_length_scale if length_scale is None else length_scale
        self.length_scale = _positive(scale, "length scale L")
        self.component = _check_component(component)
        samples = self._draw(_n_samples(record_length, ds), ds, seed)
        super().__init__(samples, ds, direction, ramp_length=ramp_length, **placement)

    def _draw(self, n: int, ds: float, seed: object) -> np.ndarray:
        """The record U(s_j), j < n, of this component (σ_w, L and component already set)."""
        raise NotImplementedError

    def psd(self, omega: np.ndarray) -> np.ndarray:
        """Analytic one-sided PSD of this component, Phi(Omega)."""
        raise NotImplementedError


class DrydenTurbulence(SpectralTurbulence):
    """Frozen Dryden turbulence component (MIL-HDBK-1797B / MIL-F-8785C spectra).

    Parameters as :class:`SpectralTurbulence`; ``length_scale`` default 533.4 m (1750 ft).
    """

    default_length_scale = DRYDEN_L_DEFAULT

    def _draw(self, n: int, ds: float, seed: object) -> np.ndarray:
        return dryden_record(n, ds, self.intensity, self.length_scale, self.component, seed)

    def psd(self, omega: np.ndarray) -> np.ndarray:
        return dryden_psd(omega, self.intensity, self.length_scale, self.component)  # type: ignore[arg-type]


class VonKarmanTurbulence(SpectralTurbulence):
    """Frozen von Karman turbulence component (CS/FAR-25 App. G, MIL-HDBK-1797B spectra).

    Parameters as :class:`SpectralTurbulence`, with ``length_scale`` default 762 m (2500 ft),
    and ``gaussian`` as :func:`von_karman_record`.
    """

    default_length_scale = VON_KARMAN_L_DEFAULT

    def __init__(self, intensity: float, direction: ArrayLike3, *, gaussian: bool = False,
                 **options) -> None:  # fmt: skip
        self.gaussian = bool(gaussian)
        super().__init__(intensity, direction, **options)

    def _draw(self, n: int, ds: float, seed: object) -> np.ndarray:
        return von_karman_record(n, ds, self.intensity, self.length_scale, self.component, seed,
                                 gaussian=self.gaussian)  # fmt: skip

    def psd(self, omega: np.ndarray) -> np.ndarray:
        return von_karman_psd(omega, self.intensity, self.length_scale, self.component)  # type: ignore[arg-type]


def turbulence_field(
    model: Literal["von_karman", "dryden"],
    intensity: float | Mapping[str, float],
    up: ArrayLike3,
    *,
    components: Sequence[str] = COMPONENTS,
    length_scale: float | None = None,
    record_length: float = 20000.0,
    ds: float = 0.25,
    seed: object = None,
    ramp_length: float = 0.0,
    front_position: ArrayLike3 = (0.0, 0.0, 0.0),
    flight_direction: ArrayLike3 = (1.0, 0.0, 0.0),
    wind: ArrayLike3 = (0.0, 0.0, 0.0),
) -> GustSum:
    """Independent turbulence components summed into one field.

    Directions: longitudinal = e_f, vertical = the part of ``up`` normal to e_f (normalized;
    ``up`` is G's upward direction, e.g. (0, 0, 1) for z-up, (0, 0, -1) for NED), lateral =
    e_f x vertical (to the right of the flight direction, like y_A of the body frame).
    ``intensity`` is one intensity for all components or a mapping component -> intensity.
    Each component draws from its own child of ``np.random.SeedSequence(seed)``.
    """
    if model not in ("von_karman", "dryden"):
        raise ValueError(f"model must be 'von_karman' or 'dryden', got {model!r}")
    e_f = _vector(flight_direction, "flight_direction", unit=True)
    up_v = _vector(up, "up", unit=True)
    vert = up_v - (up_v @ e_f) * e_f
    if np.linalg.norm(vert) < 1e-8:
        raise ValueError("up must not be parallel to flight_direction")
    vert /= np.linalg.norm(vert)
    dirs = {"longitudinal": e_f, "vertical": vert, "lateral": np.cross(e_f, vert)}
    comps = [_check_component(c) for c in components]
    if len(set(comps)) != len(comps) or not comps:
        raise ValueError(f"components must be distinct and non-empty, got {components!r}")
    sig = {c: (intensity[c] if isinstance(intensity, Mapping) else intensity) for c in comps}
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)  # type: ignore[arg-type]
    children = ss.spawn(len(COMPONENTS))  # one child per possible component: stable streams
    cls = VonKarmanTurbulence if model == "von_karman" else DrydenTurbulence
    big_l = (
        length_scale
        if length_scale is not None
        else (VON_KARMAN_L_DEFAULT if model == "von_karman" else DRYDEN_L_DEFAULT)
    )
    fields = [
        cls(
            sig[c],
            dirs[c],
            component=c,  # type: ignore[arg-type]
            length_scale=big_l,
            record_length=record_length,
            ds=ds,
            seed=np.random.default_rng(children[COMPONENTS.index(c)]),
            ramp_length=ramp_length,
            front_position=front_position,
            flight_direction=flight_direction,
            wind=wind,
        )
        for c in comps
    ]
    return GustSum(fields)
