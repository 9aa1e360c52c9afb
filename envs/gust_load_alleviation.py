"""Gust-load alleviation on the flexible HALE: fly through 1-cos gusts with low wing loads."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from flexgym.envs.base import GUST_FRONT, PREVIEW_DISTANCES, Actuator, FlexibleAircraftEnv

from flexgym.aero.gusts import OneMinusCosineGust
from flexgym.aeroelastic.coupled import FlightOutputs

DEG = math.pi / 180.0
#: gust length 2H (m), |U_ds| (m/s), whether down-gusts occur, per difficulty
GUSTS = {
    "easy": {"length": (20.0, 40.0), "amplitude": (0.5, 1.0), "both_signs": False, "noise": False},
    "medium": {"length": (10.0, 80.0), "amplitude": (0.5, 2.0), "both_signs": True, "noise": False},
    "hard": {"length": (10.0, 120.0), "amplitude": (1.0, 3.0), "both_signs": True, "noise": True},
}
#: v1: over the range the fidelity-gap map covers (docs/fidelity_gap.md): open loop the fast
#: models follow the truth's peak root moment within 4.5 % at every gust at σ = 1.5, so the
#: hard level reaches the largest loads (5 m/s: tips 1.8 m up); under feedback and at
#: stiffer wings (σ ≥ 5) the truth parts from Eq. 14 (the `sigma` argument, `randomize`)
GUSTS_V1 = {
    "easy": {"length": (20.0, 80.0), "amplitude": (0.5, 1.5), "both_signs": False,
             "noise": False},
    "medium": {"length": (10.0, 120.0), "amplitude": (1.0, 3.0), "both_signs": True,
               "noise": False},
    "hard": {"length": (10.0, 200.0), "amplitude": (2.0, 5.0), "both_signs": True,
             "noise": True},
}  # fmt: skip
SCALE_N, SCALE_RATE, SCALE_ANGLE, SCALE_ACC, SCALE_SPEED, SCALE_GUST = (
    0.2, 10 * DEG, 20 * DEG, 5.0, 5.0, 3.0)  # fmt: skip
#: sensor noise standard deviations in observation units (hard difficulty): load factor, pitch
#: rate, attitude and alpha, root moments, tip accelerations, airspeed
_SENSOR_NOISE = np.array([0.01 / SCALE_N, 0.2 * DEG / SCALE_RATE] + [0.2 * DEG / SCALE_ANGLE] * 3
                         + [0.1] * 2 + [0.1 / SCALE_ACC] * 2 + [0.1 / SCALE_SPEED])  # fmt: skip


class GustLoadAlleviationEnv(FlexibleAircraftEnv):
    """
    ## Description
    The flexible HALE of Hesse, Murua & Palacios (2014) flies trimmed (30 m/s, 20 km, σ = 1.5:
    tips 25 % of the semi-span up) into a vertical 1-cos gust (CS-25.341 shape) drawn at every
    reset. The agent moves the outboard wing flaps (the ailerons, left and right separately:
    used together they shift the lift inboard and unload the wing root) and the elevator to
    reduce the wing-root bending-moment peaks while holding the flight path.

    ## Action Space
    `Box(-1, 1, (3,), float32)`: δ = δ_trim + a · δ_max through rate-limited actuators; out-of-range
    actions are clipped, NaN/inf or a wrong shape raises ValueError.

    | Num | Action | δ_max | rate limit | sign |
    |-----|--------|-------|------------|------|
    | 0 | left outboard flap (aileron_left) | 10 deg | 60 deg/s | > 0: trailing edge down |
    | 1 | right outboard flap (aileron_right) | 10 deg | 60 deg/s | > 0: trailing edge down |
    | 2 | elevator | 5 deg | 60 deg/s | > 0: trailing edge down, pitches nose down |

    ## Observation Space
    `Box(-inf, inf, (13,), float32)` (16 with `gust_preview=True`): what the aircraft measures.

    | Num | Observation | scale |
    |-----|-------------|-------|
    | 0 | load factor n_z − n_z,trim | 0.2 |
    | 1 | pitch rate q | 10 deg/s |
    | 2 | roll φ | 20 deg |
    | 3 | pitch θ − θ_trim | 20 deg |
    | 4 | angle of attack α − α_trim (vane, includes the gust) | 20 deg |
    | 5-6 | right, left wing-root bending moment − trim (strain gauges) | 0.1 M_trim |
    | 7-8 | right, left wing-tip vertical acceleration | 5 m/s² |
    | 9 | airspeed V − V_trim | 5 m/s |
    | 10-12 | previous action | 1 |
    | 13-15 | (option) gust velocity 5, 10, 20 m ahead (a lidar) | 3 m/s |

    At `difficulty="hard"` Gaussian sensor noise (0.01 g, 0.2 deg/s, 0.2 deg, 1 % M_trim, 0.1 m/s²,
    0.1 m/s) is added.

    ## Rewards
    In [0, 1] per step: r = 1 − min(1, c), with
    c = ½ Σ_wings (ΔM_root / 0.1 M_trim)² (the task: root loads) + 0.5 (Δn_z/0.2)² (ride)
    + 0.2 (Δθ/5°)² + 0.2 (Δh/2 m)² (hold the flight path) + 0.2 (φ/5°)² (stay level)
    + 0.05 |a|²/3 (effort) + 0.05 |a − a_prev|²/3 (smooth commands).

    ## Starting State
    The trim, with a gust whose front stands 10 m ahead of the wing root; its length 2H and
    amplitude U_ds (up, or either sign) are uniform in the level's range:

    | version | difficulty | 2H (m) | U_ds (m/s) | down-gusts | sensor noise |
    |---------|------------|--------|------------|------------|--------------|
    | v1 | easy | 20-80 | 0.5-1.5 | no | no |
    | v1 | medium | 10-120 | 1-3 | yes | no |
    | v1 | hard | 10-200 | 2-5 | yes | yes |
    | v0 | easy | 20-40 | 0.5-1 | no | no |
    | v0 | medium | 10-80 | 0.5-2 | yes | no |
    | v0 | hard | 10-120 | 1-3 | yes | yes |

    The episode (6 s) covers the gust's passage up to 2H of about 120 m; longer gusts are still
    passing at the time limit (pass `max_episode_steps` for longer episodes).

    `reset(options={"gust_length": 20, "gust_amplitude": 1.0})` fixes the gust (a non-positive
    length, a non-finite value or another key raises ValueError).

    ## Episode End
    Terminated for departure (`bank_limit`, `pitch_limit`, `altitude_loss`, `airspeed`,
    `structural_limit`) or `solver_failure` (`info["termination"]`, message in `info["error"]`).
    Truncated at the time limit (default 6 s = 120 agent steps). `info` reports
    `peak_root_bending_increment` (N m, max over the wings and the episode of |M_root − M_trim|);
    with `open_loop_reference=True` also the same gust flown with the controls at trim
    (`open_loop_peak_root_bending_increment`) and `root_bending_reduction` = 1 − peak / open-loop
    peak; `info["is_success"]`: a reduction of at least 50 % with no departure (always False
    without the reference).

    ## Arguments
    `gym.make("flexgym/GustLoadAlleviation-v1", structure="modal", aero="reduced", sigma=1.5,
    pdih=0.25, dt=0.025, action_repeat=2, difficulty="medium", gust_preview=False,
    open_loop_reference=False, randomize=None, render_mode=None, max_episode_steps=120)`; the
    truth is `structure="nonlinear", aero="nonlinear"`; all in docs/envs.md (v0:
    `aero="nonlinear"` by default).
    Δt = 0.025 s from the convergence study validation/gust_timestep.py (docs/envs.md); the agent
    acts every 2 simulation steps (20 Hz).

    ## Version History
    * v1: the fast fidelity by default (`aero="reduced"`), the levels above; `randomize`.
    * v0 (deprecated): initial release.
    """

    actuators = (
        Actuator("aileron_left", 10 * DEG, 60 * DEG),
        Actuator("aileron_right", 10 * DEG, 60 * DEG),
        Actuator("elevator", 5 * DEG, 60 * DEG),
    )
    reset_options = ("gust_length", "gust_amplitude")
    levels = {0: GUSTS, 1: GUSTS_V1}
    default_dt = 0.025
    default_action_repeat = 2
    default_episode_seconds = 6.0

    def __init__(
        self, gust_preview: bool = False, open_loop_reference: bool = False, **kwargs
    ) -> None:
        self.gust_preview = bool(gust_preview)
        self.open_loop_reference = bool(open_loop_reference)
        super().__init__(**kwargs)
        n = 13 + (len(PREVIEW_DISTANCES) if self.gust_preview else 0)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
        self._open_loop_cache: dict[tuple, float] = {}
        self.disturbance = None

    # ---- disturbance ----------------------------------------------------------------------------
    def _sample_disturbance(self, options: dict):
        rng, lvl = self.np_random, self.level
        if "gust_length" in options:
            length = self.option_number(options, "gust_length", 1e-3)
        else:
            length = rng.uniform(*lvl["length"])
        if "gust_amplitude" in options:
            amplitude = self.option_number(options, "gust_amplitude", -20.0, 20.0)
        else:
            amplitude = rng.uniform(*lvl["amplitude"])
            if lvl["both_signs"] and rng.random() < 0.5:
                amplitude = -amplitude
        self.gust_parameters = {"gust_length": length, "gust_amplitude": amplitude}
        # G is z-down: an up-gust blows along −z_G
        return OneMinusCosineGust(amplitude, 0.5 * length, (0.0, 0.0, -1.0),
                                  front_position=(GUST_FRONT, 0.0, 0.0))  # fmt: skip

    def _sample_start(self, options: dict) -> dict:
        self.disturbance = self._sample_disturbance(options)
        self._peak = 0.0
        return {"gust": self.disturbance.velocity}

    def _on_reset(self, out: FlightOutputs) -> None:
        self._reference = None
        if self.open_loop_reference:
            key = (self.structure, self.aero, self.dt, self.variant,
                   *sorted(self.gust_parameters.items()))  # fmt: skip
            if key not in self._open_loop_cache:
                self._open_loop_cache[key] = self._fly_open_loop()
            self._reference = self._open_loop_cache[key]

    def _fly_open_loop(self) -> float:
        """Peak |ΔM_root| of the same gust flown with the controls held at trim."""
        sim, peak = self.sim, 0.0
        sim.reset(gust=self.disturbance.velocity)
        try:
            for _ in range(int(round(self.time_limit / self.dt))):
                out = sim.step()
                peak = max(peak, self._increment(out))
        except Exception:  # an open loop that fails is no reference
            peak = float("nan")
        self.out = sim.reset(gust=self.disturbance.velocity)
        return peak

    def _increment(self, out: FlightOutputs) -> float:
        return float(np.abs(out.root_bending - self.trim_outputs.root_bending).max())

    def _record(self, out: FlightOutputs) -> None:
        super()._record(out)
        if self.disturbance is not None:
            self._peak = max(self._peak, self._increment(out))

    # ---- observation and reward -----------------------------------------------------------------
    def _observation(self, out: FlightOutputs) -> np.ndarray:
        t = self.trim_outputs
        x = np.empty(10)  # np.r_ cost more than the reduced-order step itself
        x[0] = (out.load_factor - t.load_factor) / SCALE_N
        x[1] = out.rates[1] / SCALE_RATE
        x[2] = out.euler[0] / SCALE_ANGLE
        x[3] = (out.euler[1] - t.euler[1]) / SCALE_ANGLE
        x[4] = (out.alpha - t.alpha) / SCALE_ANGLE
        x[5:7] = (out.root_bending - t.root_bending) / self.moment_scale
        x[7:9] = out.tip_acceleration / SCALE_ACC
        x[9] = (out.airspeed - t.airspeed) / SCALE_SPEED
        parts = [x + self._noise(_SENSOR_NOISE), self._previous_action]
        if self.gust_preview:
            parts.append(self._preview(out))
        x = np.concatenate(parts)
        return x.astype(np.float32)

    def _preview(self, out: FlightOutputs) -> np.ndarray:
        return -self.gust_ahead(out)[:, 2] / SCALE_GUST  # upward gust velocity (G is z-down)

    def reward_terms(
        self, out: FlightOutputs, action: np.ndarray, previous: np.ndarray
    ) -> dict[str, float]:
        """The cost terms of a step's reward (1 - min(1, their sum)), by name: root moments,
        load factor, pitch, altitude, roll, effort and action rate (the docstring's formula)."""
        t = self.trim_outputs
        dm = (out.root_bending - t.root_bending) / self.moment_scale
        da = action - previous
        return {
            "root_moment": 0.5 * float(dm @ dm),
            "load_factor": 0.5 * ((out.load_factor - t.load_factor) / SCALE_N) ** 2,
            "pitch": 0.2 * ((out.euler[1] - t.euler[1]) / (5 * DEG)) ** 2,
            "altitude": 0.2 * (float(out.position_g[2]) / 2.0) ** 2,
            "roll": 0.2 * (out.euler[0] / (5 * DEG)) ** 2,
            "effort": 0.05 * float(action @ action) / 3,
            "rate": 0.05 * float(da @ da) / 3,
        }

    def _reward(self, out: FlightOutputs, action: np.ndarray, previous: np.ndarray) -> float:
        return 1.0 - min(1.0, sum(self.reward_terms(out, action, previous).values()))

    def _info(self, out: FlightOutputs, reason: str | None) -> dict:
        info = super()._info(out, reason)
        info["peak_root_bending_increment"] = getattr(self, "_peak", 0.0)
        info.update(getattr(self, "gust_parameters", {}))
        ref = getattr(self, "_reference", None)
        info["is_success"] = False  # needs the open-loop reference (open_loop_reference=True)
        if ref is not None:
            info["open_loop_peak_root_bending_increment"] = ref
            reduction = 1.0 - info["peak_root_bending_increment"] / ref if ref > 0 else 0.0
            info["root_bending_reduction"] = reduction
            ended = out.time >= self.time_limit - 1e-9
            info["is_success"] = bool(ended and reduction >= 0.5 and reason is None)
        return info
