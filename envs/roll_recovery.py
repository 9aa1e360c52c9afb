"""Roll recovery of the flexible HALE: level the wings from a banked start and hold them."""

from __future__ import annotations

import math

import numpy as np
from flexgym.envs.lateral import (  # noqa: F401  (the scales: re-exported for the v0 users)
    DEG,
    SCALE_ANGLE,
    SCALE_GUST,
    SCALE_RATE,
    SCALE_SPEED,
    SCALE_TIP,
    LateralFlightEnv,
    flight_sensors,
)

from flexgym.aeroelastic.coupled import FlightOutputs

#: initial bank magnitude (deg), sideslip and body-rate bounds (deg, deg/s), per difficulty
STARTS = {
    "easy": {"bank": (5.0, 10.0), "sideslip": 0.0, "rates": 0.0, "noise": False},
    "medium": {"bank": (10.0, 20.0), "sideslip": 2.0, "rates": 1.0, "noise": False},
    "hard": {"bank": (20.0, 40.0), "sideslip": 5.0, "rates": 3.0, "noise": True},
}
#: v1: placed by the fidelity-gap map (docs/fidelity_gap.md): the Eq. 14 models' tip-deflection
#: error passes 10 % from 20 deg of bank at σ = 1.5 and their recovery time runs 0.5-1.2 s late
#: from 40 deg; success needs the wings level within 10 s (the open loop's roll-back takes 20)
STARTS_V1 = {
    "easy": {"bank": (10.0, 20.0), "sideslip": 2.0, "rates": 1.0, "noise": False,
             "recover_within": 10.0},
    "medium": {"bank": (20.0, 40.0), "sideslip": 3.0, "rates": 3.0, "noise": False,
               "recover_within": 10.0},
    "hard": {"bank": (40.0, 55.0), "sideslip": 5.0, "rates": 5.0, "noise": True,
             "recover_within": 10.0},
}  # fmt: skip
SUCCESS_BANK = 1.0 * DEG  # |φ| below this ...
SUCCESS_HOLD = 2.0  # ... for the last 2 s


class RollRecoveryEnv(LateralFlightEnv):
    """
    ## Description
    The flexible HALE aircraft of Hesse, Murua & Palacios (2014) flies trimmed at 30 m/s and
    20 km, but starts banked (the paper's Sec. IV.B.2 case is 10 deg), and at harder levels also
    sideslipping and rotating. Its very flexible wing (σ = 1.5: tips 25 % of the semi-span up
    at trim) couples the roll response with the structure. The agent must bring the wings level
    and hold them, with little control effort and without departing from the flight envelope.
    Physics: geometrically-exact beam (or its modal / mean-axes / rigid reductions) + UVLM.

    ## Action Space
    `Box(-1, 1, (3,), float32)` (4 with `thrust_control=True`), each mapped to a deflection
    about its trim value, δ = δ_trim + a · δ_max, reached through a rate-limited actuator.
    Out-of-range actions are clipped; NaN/inf or a wrong shape raises ValueError.

    | Num | Action | δ_max | rate limit | sign |
    |-----|--------|-------|------------|------|
    | 0 | aileron | 10 deg | 40 deg/s | > 0: right trailing edge up, rolls right (φ grows) |
    | 1 | rudder | 10 deg | 40 deg/s | > 0: trailing edge to port, yaws nose left |
    | 2 | elevator | 5 deg | 40 deg/s | > 0: trailing edge down, pitches nose down |
    | 3 | thrust (option) | 2 N per propeller | 4 N/s | > 0: more thrust |

    ## Observation Space
    `Box(-inf, inf, (13,), float32)` (+1 with thrust, +6 with `gust_preview=True`), measured
    quantities scaled to order one:

    | Num | Observation | scale |
    |-----|-------------|-------|
    | 0 | roll φ | 20 deg |
    | 1 | pitch θ − θ_trim | 20 deg |
    | 2-4 | body rates p, q, r | 10 deg/s |
    | 5 | sideslip β | 20 deg |
    | 6 | angle of attack α − α_trim | 20 deg |
    | 7 | airspeed V − V_trim | 5 m/s |
    | 8-9 | right, left tip deflection − trim | 1 m |
    | 10-12 (13) | previous action | 1 |
    | last 6 (option) | upward, then rightward gust velocity 5, 10, 20 m ahead (a lidar) | 3 m/s |

    At `difficulty="hard"` Gaussian sensor noise (0.2 deg, 0.2 deg/s, 0.1 m/s, 1 cm) is added.

    ## Rewards
    In [0, 1] per step: r = 1 − min(1, c), with
    c = (φ/20°)² (the task) + 0.2 (p/10°/s)² (no rocking) + 0.2 (β/5°)² (coordinated)
    + 0.2 ((θ−θ_trim)/10°)² (keep the flight path) + 0.05 |a|²/n (little effort)
    + 0.05 |a − a_prev|²/n (smooth commands). Non-negative, so ending early never pays.

    ## Starting State
    The trim, banked by |φ0| drawn uniformly from the level's range with a random sign, with
    sideslip and body rates uniform in ± the level's bounds. v1 levels (placed where the
    fidelity-gap map, docs/fidelity_gap.md, finds the fast models' tip-deflection and
    recovery-time errors material) and the v0 ones:

    | version | difficulty | bank (deg) | sideslip (deg) | rates (deg/s) | sensor noise | success |
    |---------|------------|-----------|----------------|---------------|--------------|---------|
    | v1 | easy | 10-20 | ±2 | ±1 | no | level by 10 s |
    | v1 | medium | 20-40 | ±3 | ±3 | no | level by 10 s |
    | v1 | hard | 40-55 | ±5 | ±5 | yes | level by 10 s |
    | v0 | easy | 5-10 | 0 | 0 | no | level for the last 2 s |
    | v0 | medium | 10-20 | ±2 | ±1 | no | level for the last 2 s |
    | v0 | hard | 20-40 | ±5 | ±3 | yes | level for the last 2 s |

    With `turbulence=σ` (m/s, default 0: still air) the air also carries frozen vertical and
    lateral von Kármán turbulence of RMS intensity σ (L = 762 m, from 10 m ahead of the wing root
    with a 30 m ramp), drawn from the env's `np_random` at every reset (`info["turbulence_seed"]`).

    `reset(options={"roll_deg": 10, "sideslip_deg": 0, "rates_deg": (0, 0, 0)})` fixes them
    (a bank beyond the 60 deg limit, a non-finite value or another key raises ValueError).

    ## Episode End
    Terminated (`info["termination"]`): `bank_limit` (|φ| > 60 deg), `pitch_limit` (|θ − θ_trim|
    > 20 deg), `altitude_loss` (> 50 m), `airspeed` (outside 20-40 m/s), `structural_limit` (a tip
    more than B/2 from its undeformed position), `solver_failure` (message in `info["error"]`).
    Truncated at the time limit (default 30 s = 600 steps). `info["is_success"]` (no departure
    and): v1, |φ| < 1 deg from 10 s on (the open loop's own roll-back takes about 20 s); v0,
    |φ| < 1 deg throughout the last 2 s.

    ## Arguments
    `gym.make("flexgym/RollRecovery-v1", structure="modal", aero="reduced", sigma=1.5,
    pdih=0.25, dt=0.05, action_repeat=1, difficulty="medium", thrust_control=False,
    turbulence=0.0, gust_preview=False, randomize=None, render_mode=None,
    max_episode_steps=600)`; the truth is `structure="nonlinear", aero="nonlinear"`; see
    docs/envs.md for all of them (v0: `aero="nonlinear"` by default).

    ## Version History
    * v1: the fast fidelity by default (`aero="reduced"`), the levels above, success = level by
      10 s; `randomize` (domain randomization).
    * v0 (deprecated): initial release; `turbulence` and `gust_preview` added later (defaults:
      the same episodes and observations).
    """

    reset_options = ("roll_deg", "sideslip_deg", "rates_deg")
    levels = {0: STARTS, 1: STARTS_V1}
    default_dt = 0.05
    default_episode_seconds = 30.0

    def _sample_start(self, options: dict) -> dict:
        rng, lvl = self.np_random, self.level
        bank = math.degrees(self.limits.bank)
        if "roll_deg" in options:  # a start beyond the bank limit would end at once
            roll = self.option_number(options, "roll_deg", -bank, bank) * DEG
        else:
            roll = rng.uniform(*lvl["bank"]) * DEG * rng.choice([-1.0, 1.0])
        if "sideslip_deg" in options:
            sideslip = self.option_number(options, "sideslip_deg", -30.0, 30.0) * DEG
        else:
            sideslip = rng.uniform(-1, 1) * lvl["sideslip"] * DEG
        if "rates_deg" in options:
            rates = np.asarray(options["rates_deg"], dtype=float)
            if rates.shape != (3,) or not np.all(np.isfinite(rates)):
                raise ValueError(f"options['rates_deg'] must be three finite body rates (p, q, r "
                                 f"in deg/s), got {options['rates_deg']!r}")  # fmt: skip
            rates = rates * DEG
        else:
            rates = rng.uniform(-1, 1, 3) * lvl["rates"] * DEG
        return self._draw_turbulence({"roll": roll, "sideslip": sideslip, "rates": rates})

    def _observation(self, out: FlightOutputs) -> np.ndarray:
        parts = [self.sensed(out), self._previous_action]
        if self.gust_preview:
            parts.append(self.preview_up_and_right(out))
        return np.concatenate(parts).astype(np.float32)

    def _reward(self, out: FlightOutputs, action: np.ndarray, previous: np.ndarray) -> float:
        n = len(action)
        cost = (
            (out.euler[0] / (20 * DEG)) ** 2
            + 0.2 * (out.rates[0] / (10 * DEG)) ** 2
            + 0.2 * (out.sideslip / (5 * DEG)) ** 2
            + 0.2 * ((out.euler[1] - self.trim_outputs.euler[1]) / (10 * DEG)) ** 2
            + 0.05 * float(action @ action) / n
            + 0.05 * float((action - previous) @ (action - previous)) / n
        )
        return 1.0 - min(1.0, cost)

    def _record(self, out: FlightOutputs) -> None:
        if not self._history:  # the episode's first record
            self._last_large_bank = -math.inf
        super()._record(out)
        if abs(float(out.euler[0])) >= SUCCESS_BANK:
            self._last_large_bank = out.time

    def _info(self, out: FlightOutputs, reason: str | None) -> dict:
        info = super()._info(out, reason)
        within = self.level.get("recover_within")
        if within is None:  # v0: level for the last SUCCESS_HOLD seconds
            held = (out.time >= SUCCESS_HOLD - 1e-9
                    and self._last_large_bank < out.time - SUCCESS_HOLD - 1e-9)  # fmt: skip
        else:  # v1: level by ``within`` seconds and held since (no |φ| >= 1 deg after it)
            held = out.time >= within - 1e-9 and self._last_large_bank < within - 1e-9
        info["is_success"] = bool(held and reason is None)
        if self.turbulence > 0.0:
            info["turbulence_seed"] = self.turbulence_seed
        return info
