"""The aircraft, controls, sensors and disturbances the roll and bank-tracking tasks share."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from flexgym.envs.base import (
    GUST_FRONT,
    PREVIEW_DISTANCES,
    TURBULENCE_LENGTH_SCALE,
    Actuator,
    FlexibleAircraftEnv,
)

from flexgym.aero.turbulence import turbulence_field
from flexgym.aeroelastic.coupled import FlightOutputs

DEG = math.pi / 180.0
# observation scales (value / scale is order one)
SCALE_ANGLE, SCALE_RATE, SCALE_SPEED, SCALE_TIP = 20 * DEG, 10 * DEG, 5.0, 1.0
SCALE_GUST = 3.0  # m/s, the gust preview's scale
#: sensor noise standard deviations in observation units (hard difficulty): attitude, rates,
#: sideslip and alpha, airspeed, tip deflections
_SENSOR_NOISE = np.array([0.2 * DEG / SCALE_ANGLE] * 2 + [0.2 * DEG / SCALE_RATE] * 3
                         + [0.2 * DEG / SCALE_ANGLE] * 2 + [0.1 / SCALE_SPEED]
                         + [0.01 / SCALE_TIP] * 2)  # fmt: skip


def flight_sensors(out: FlightOutputs, trim: FlightOutputs) -> np.ndarray:
    """The ten measured flight quantities of the roll tasks, scaled (the first ten rows of the
    observation table): φ, θ − θ_trim, p, q, r, β, α − α_trim, V − V_trim, tip deflections."""
    x = np.empty(10)  # np.r_ cost more than the reduced-order step itself
    x[0] = out.euler[0] / SCALE_ANGLE
    x[1] = (out.euler[1] - trim.euler[1]) / SCALE_ANGLE
    x[2:5] = out.rates / SCALE_RATE
    x[5] = out.sideslip / SCALE_ANGLE
    x[6] = (out.alpha - trim.alpha) / SCALE_ANGLE
    x[7] = (out.airspeed - trim.airspeed) / SCALE_SPEED
    x[8:10] = (out.tip_deflection - trim.tip_deflection) / SCALE_TIP
    return x


class LateralFlightEnv(FlexibleAircraftEnv):
    """Aileron, rudder and elevator (and optionally thrust) through rate-limited actuators; the
    flight sensors of :func:`flight_sensors`; optional vertical and lateral von Kármán turbulence
    (``turbulence``, m/s RMS) and gust preview (``gust_preview``). A task adds
    ``extra_observations`` entries after the sensors and the previous action (see the tasks)."""

    actuators = (
        Actuator("aileron", 10 * DEG, 40 * DEG),
        Actuator("rudder", 10 * DEG, 40 * DEG),
        Actuator("elevator", 5 * DEG, 40 * DEG),
    )
    #: observation entries a task appends to sensors + previous action (+ preview)
    extra_observations = 0

    def __init__(self, thrust_control: bool = False, turbulence: float = 0.0,
                 gust_preview: bool = False, **kwargs) -> None:  # fmt: skip
        if not (isinstance(turbulence, (int, float)) and not isinstance(turbulence, bool)
                and math.isfinite(turbulence) and 0.0 <= turbulence <= 5.0):  # fmt: skip
            raise ValueError(f"turbulence must be an RMS intensity in [0, 5] m/s, got "
                             f"{turbulence!r}")  # fmt: skip
        self.turbulence = float(turbulence)
        self.turbulence_seed: int | None = None  # drawn at each reset when turbulence > 0
        self.gust_preview = bool(gust_preview)
        if thrust_control:
            self.actuators = (*type(self).actuators, Actuator("thrust", 2.0, 4.0))
        self.thrust_control = bool(thrust_control)
        super().__init__(**kwargs)
        n = (10 + len(self.actuators) + self.extra_observations
             + (2 * len(PREVIEW_DISTANCES) if self.gust_preview else 0))  # fmt: skip
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)

    def _turbulence(self, seed: int):
        """Vertical and lateral von Kármán components of intensity ``turbulence`` (L = 762 m),
        frozen in the air, starting 10 m ahead of the wing root with a 30 m ramp (G is z-down)."""
        return turbulence_field("von_karman", self.turbulence, (0.0, 0.0, -1.0),
                                components=("vertical", "lateral"),
                                length_scale=TURBULENCE_LENGTH_SCALE,
                                record_length=self.turbulence_record_length(), ds=0.5,
                                seed=seed, ramp_length=30.0,
                                front_position=(GUST_FRONT, 0.0, 0.0))  # fmt: skip

    def _draw_turbulence(self, start: dict) -> dict:
        """Add the episode's turbulence to ``start`` (drawn after the start: a seed fixes both)."""
        self.turbulence_seed = None
        if self.turbulence > 0.0:
            self.turbulence_seed = int(self.np_random.integers(2**31 - 1))
            start["gust"] = self._turbulence(self.turbulence_seed).velocity
        return start

    def sensed(self, out: FlightOutputs) -> np.ndarray:
        """The flight sensors with the level's noise (observation rows 0-9)."""
        return flight_sensors(out, self.trim_outputs) + self._noise(_SENSOR_NOISE)

    def preview_up_and_right(self, out: FlightOutputs) -> np.ndarray:
        """The upward, then the rightward (across the track) air velocity at the look-ahead
        points, in units of SCALE_GUST."""
        w, yaw = self.gust_ahead(out), out.euler[2]
        right = np.array([-math.sin(yaw), math.cos(yaw), 0.0])  # G is z-down: y right of x
        return np.r_[-w[:, 2], w @ right] / SCALE_GUST
