"""Bank-angle command tracking with wing-load limits: the maneuver task of the flexible HALE."""

from __future__ import annotations

import math

import numpy as np
from flexgym.envs.lateral import DEG, SCALE_ANGLE, LateralFlightEnv

from flexgym.aeroelastic.coupled import FlightOutputs

#: the command schedule per difficulty: |φ_c| of the first bank (deg), the hold between
#: command changes (s), whether the second change reverses the bank (bank-to-bank) before the
#: return to level
COMMANDS = {
    "easy": {"bank": (5.0, 10.0), "hold": (12.0, 16.0), "reversal": False, "noise": False},
    "medium": {"bank": (10.0, 20.0), "hold": (10.0, 13.0), "reversal": True, "noise": False},
    "hard": {"bank": (20.0, 30.0), "hold": (8.0, 11.0), "reversal": True, "noise": True},
}
FIRST_COMMAND = (1.0, 3.0)  # s: when the first bank is commanded
#: wing-root bending-moment increment over trim allowed without penalty (fraction of M_trim)
LOAD_ALLOWABLE = 0.3
#: ... and the one that ends the episode (``load_limit``)
LOAD_ULTIMATE = 0.6
#: tip-deflection increment over trim allowed without penalty (m)
TIP_ALLOWABLE = 1.5
CAPTURE_BANK = 5.0 * DEG  # a command is captured with |φ − φ_c| below this ...
CAPTURE_HOLD = 2.0  # ... for the last 2 s before the next command change (and the end)
SCALE_TIME = 10.0  # s, the time-to-next-command observation's scale
#: the tracking term of the reward, 0.6 (1 − exp(−(e/TRACK_SCALE)²)): bounded, so that the load
#: penalties still count during a large command change, and steep below 10 deg, so that a
#: 5 deg error (0.13 per step) is worth closing (with a quadratic term of scale 45 deg a
#: return-maximizing law settled 5-10 deg off the commands and captured none)
TRACK_SCALE = 10.0 * DEG
TRACK_WEIGHT = 0.6


class BankTrackingEnv(LateralFlightEnv):
    """
    ## Description
    The flexible HALE of Hesse, Murua & Palacios (2014) (σ = 1.5: tips 25 % of the semi-span up
    at trim) flies trimmed at 30 m/s and 20 km and must follow a schedule of bank-angle commands,
    drawn per episode: bank to one side, at harder levels reverse to the other side
    (bank-to-bank), then level the wings. The very flexible wing makes this a maneuver-load
    problem: rolling fast loads the wing roots and bends the tips, so the agent trades tracking
    against the structural loads, which are penalized above an allowable and end the episode
    beyond an ultimate value (maneuver load alleviation). On this aircraft the rudder, not the
    aileron, is the roll control: full aileron alone holds about 2 deg of bank against the
    dihedral's roll-back, while a yaw into the turn rolls it through the dihedral effect; a
    banked glide gains airspeed, which the elevator must hold.

    ## Action Space
    As `flexgym/RollRecovery-v1`: `Box(-1, 1, (3,), float32)` (4 with `thrust_control=True`),
    δ = δ_trim + a · δ_max through rate-limited actuators; out-of-range actions are clipped,
    NaN/inf or a wrong shape raises ValueError.

    | Num | Action | δ_max | rate limit | sign |
    |-----|--------|-------|------------|------|
    | 0 | aileron | 10 deg | 40 deg/s | > 0: right trailing edge up, rolls right (φ grows) |
    | 1 | rudder | 10 deg | 40 deg/s | > 0: trailing edge to port, yaws nose left |
    | 2 | elevator | 5 deg | 40 deg/s | > 0: trailing edge down, pitches nose down |
    | 3 | thrust (option) | 2 N per propeller | 4 N/s | > 0: more thrust |

    ## Observation Space
    `Box(-inf, inf, (19,), float32)` (+1 with thrust, +6 with `gust_preview=True`, which come
    last):

    | Num | Observation | scale |
    |-----|-------------|-------|
    | 0-9 | φ, θ − θ_trim, p, q, r, β, α − α_trim, V − V_trim, tips − trim | as in RollRecovery |
    | 10-12 (13) | previous action | 1 |
    | next 2 | right, left wing-root bending moment − trim (strain gauges) | 0.1 M_trim |
    | next 1 | bank command φ_c | 20 deg |
    | next 1 | tracking error φ_c − φ | 20 deg |
    | next 1 | the next command (φ_c if none follows) | 20 deg |
    | next 1 | time to the next command change (1 if none follows) | 10 s, at most 1 |
    | last 6 (option) | upward, then rightward gust velocity 5, 10, 20 m ahead (a lidar) | 3 m/s |

    At `difficulty="hard"` Gaussian sensor noise is added as in the roll task (not to the
    commands).

    ## Rewards
    In [0, 1] per step: r = 1 − min(1, c), with
    c = 0.6 (1 − exp(−((φ − φ_c)/10°)²)) (the task: bounded, steep below 10°) + 0.2 (β/5°)²
    (coordinated) + 0.2 ((θ−θ_trim)/10°)² (keep the flight path) + Σ_wings 4 max(0,
    |ΔM_root|/(0.3 M_trim) − 1)² (root loads above the allowable) + Σ_tips 4 max(0,
    |Δz_tip|/1.5 m − 1)² (tip deflection above the allowable)
    + 0.05 |a|²/n + 0.05 |a − a_prev|²/n. Non-negative, so ending early never pays.

    ## Starting State
    The trim with the wings level. The command is 0 until t_1 ~ U(1, 3) s, then ±|φ_1| (random
    sign); after a hold it reverses to ∓|φ_1| (medium, hard), and after another hold returns to
    0, where it stays to the end:

    | difficulty | \\|φ_1\\| (deg) | hold (s) | reversal | sensor noise |
    |------------|-----------|----------|----------|--------------|
    | easy | 5-10 | 12-16 | no | no |
    | medium | 10-20 | 10-13 | yes | no |
    | hard | 20-30 | 8-11 | yes | yes |

    `reset(options={"commands": [(t, φ_c deg), ...]})` fixes the schedule (times increasing in
    [0, 40) s, |φ_c| at most 50 deg; another key raises ValueError). With `turbulence=σ` (m/s)
    the air carries vertical and lateral von Kármán turbulence as in the roll task.

    ## Episode End
    Terminated (`info["termination"]`): `load_limit` (a wing-root bending-moment increment
    beyond 0.6 M_trim), the envelope limits of the roll task (`bank_limit` at 60 deg,
    `pitch_limit`, `altitude_loss`, `airspeed`, `structural_limit`) and `solver_failure`.
    Truncated at the time limit (default 40 s = 800 steps). `info` reports `bank_command_deg`,
    `tracking_rms_deg` (the episode so far), `peak_load_ratio` (the largest |ΔM_root| over the
    allowable so far: ≤ 1 is within it) and `is_success`: every command after the start
    captured (|φ − φ_c| < 5 deg throughout the 2 s before the next command change, and before
    the end) with the loads within the allowable and no departure.

    ## Arguments
    `gym.make("flexgym/BankTracking-v1", structure="modal", aero="reduced", sigma=1.5,
    pdih=0.25, dt=0.05, action_repeat=1, difficulty="medium", thrust_control=False,
    turbulence=0.0, gust_preview=False, randomize=None, render_mode=None,
    max_episode_steps=800)`; the truth is `structure="nonlinear", aero="nonlinear"`; see
    docs/envs.md for all of them.

    ## Version History
    * v1: initial release (with the v1 suite: the fast fidelity by default).
    """

    reset_options = ("commands",)
    levels = {1: COMMANDS}
    default_dt = 0.05
    default_episode_seconds = 40.0
    extra_observations = 6

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.commands: tuple[tuple[float, float], ...] = ((0.0, 0.0),)

    # ---- the command schedule -------------------------------------------------------------------
    def _draw_commands(self, options: dict) -> tuple[tuple[float, float], ...]:
        if "commands" in options:
            return self._checked_commands(options["commands"])
        rng, lvl = self.np_random, self.level
        t = rng.uniform(*FIRST_COMMAND)
        bank = rng.uniform(*lvl["bank"]) * rng.choice([-1.0, 1.0])
        schedule = [(0.0, 0.0), (t, bank)]
        if lvl["reversal"]:
            t += rng.uniform(*lvl["hold"])
            schedule.append((t, -bank))
        t += rng.uniform(*lvl["hold"])
        schedule.append((t, 0.0))
        return tuple((float(ti), float(b) * DEG) for ti, b in schedule if ti < self.time_limit)

    def _checked_commands(self, value) -> tuple[tuple[float, float], ...]:
        try:
            rows = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            rows = np.empty(0)
        if (rows.ndim != 2 or rows.shape[1] != 2 or len(rows) == 0
                or not np.all(np.isfinite(rows))):  # fmt: skip
            raise ValueError(f"options['commands'] must be a list of (time s, bank deg) pairs, "
                             f"got {value!r}")  # fmt: skip
        times = rows[:, 0]
        if times[0] < 0 or np.any(np.diff(times) <= 0) or times[-1] >= self.time_limit:
            raise ValueError(f"options['commands'] times must increase within [0, "
                             f"{self.time_limit:g}) s, got {times.tolist()}")  # fmt: skip
        if np.any(np.abs(rows[:, 1]) > 50.0):
            raise ValueError(f"options['commands'] banks must lie within ±50 deg, got "
                             f"{rows[:, 1].tolist()}")  # fmt: skip
        if times[0] > 0:  # level until the first command
            rows = np.vstack([[0.0, 0.0], rows])
        return tuple((float(t), float(b) * DEG) for t, b in rows)

    def command(self, time: float) -> tuple[float, float, float]:
        """(φ_c now, the next φ_c, s to the next change; φ_c and inf if none follows)."""
        current, following, wait = self.commands[0][1], None, math.inf
        for t, bank in self.commands:
            if t <= time + 1e-9:
                current = bank
            else:
                following, wait = bank, t - time
                break
        return current, (current if following is None else following), wait

    # ---- hooks ----------------------------------------------------------------------------------
    def _sample_start(self, options: dict) -> dict:
        self.commands = self._draw_commands(options)
        return self._draw_turbulence({})

    def _record(self, out: FlightOutputs) -> None:
        if not self._history:  # the episode's first record
            self._squared_error, self._samples, self._peak_load = 0.0, 0, 0.0
            self._last_miss = -math.inf  # last time |φ − φ_c| >= CAPTURE_BANK
            self._captured = True  # every finished segment captured so far
            self._segment = 0
        super()._record(out)
        current, _, _ = self.command(out.time)
        segment = sum(t <= out.time + 1e-9 for t, _ in self.commands) - 1
        if segment != self._segment:  # a command change: was the commanded bank captured?
            if self._segment >= 1:  # (the first segment is the start, not a command)
                self._captured &= self._held(out.time)
            self._segment = segment
        error = float(out.euler[0]) - current
        self._squared_error += error * error
        self._samples += 1
        if abs(error) >= CAPTURE_BANK:
            self._last_miss = out.time
        self._peak_load = max(self._peak_load, self._load_ratio(out))

    def _held(self, time: float) -> bool:
        """|φ − φ_c| < CAPTURE_BANK for CAPTURE_HOLD s before ``time`` (the miss at ``time``
        itself, on the new command, does not count)."""
        return self._last_miss < time - CAPTURE_HOLD - 1e-9 and time >= CAPTURE_HOLD - 1e-9

    def _load_ratio(self, out: FlightOutputs) -> float:
        dm = np.abs(out.root_bending - self.trim_outputs.root_bending)
        return float(dm.max() / (LOAD_ALLOWABLE * 10.0 * self.moment_scale))

    def _departure(self, out: FlightOutputs) -> str | None:
        if self._load_ratio(out) > LOAD_ULTIMATE / LOAD_ALLOWABLE:
            return "load_limit"
        return super()._departure(out)

    def _observation(self, out: FlightOutputs) -> np.ndarray:
        current, following, wait = self.command(out.time)
        extra = np.empty(6)
        extra[0:2] = (out.root_bending - self.trim_outputs.root_bending) / self.moment_scale
        extra[2] = current / SCALE_ANGLE
        extra[3] = (current - out.euler[0]) / SCALE_ANGLE
        extra[4] = following / SCALE_ANGLE
        extra[5] = min(1.0, wait / SCALE_TIME)
        parts = [self.sensed(out), self._previous_action, extra]
        if self.gust_preview:
            parts.append(self.preview_up_and_right(out))
        return np.concatenate(parts).astype(np.float32)

    def _reward(self, out: FlightOutputs, action: np.ndarray, previous: np.ndarray) -> float:
        n = len(action)
        t = self.trim_outputs
        current, _, _ = self.command(out.time)
        loads = np.abs(out.root_bending - t.root_bending) / (LOAD_ALLOWABLE * 10.0 *
                                                            self.moment_scale)  # fmt: skip
        tips = np.abs(out.tip_deflection - t.tip_deflection) / TIP_ALLOWABLE
        over = np.maximum(0.0, np.r_[loads, tips] - 1.0)
        cost = (
            TRACK_WEIGHT * (1.0 - math.exp(-(((out.euler[0] - current) / TRACK_SCALE) ** 2)))
            + 0.2 * (out.sideslip / (5 * DEG)) ** 2
            + 0.2 * ((out.euler[1] - t.euler[1]) / (10 * DEG)) ** 2
            + 4.0 * float(over @ over)
            + 0.05 * float(action @ action) / n
            + 0.05 * float((action - previous) @ (action - previous)) / n
        )
        return 1.0 - min(1.0, cost)

    def _info(self, out: FlightOutputs, reason: str | None) -> dict:
        info = super()._info(out, reason)
        current, _, _ = self.command(out.time)
        info["bank_command_deg"] = math.degrees(current)
        n = getattr(self, "_samples", 0)
        info["tracking_rms_deg"] = math.degrees((self._squared_error / n) ** 0.5) if n else 0.0
        info["peak_load_ratio"] = getattr(self, "_peak_load", 0.0)
        ended = out.time >= self.time_limit - 1e-9
        info["is_success"] = bool(ended and reason is None and self._captured
                                  and self._held(out.time) and self._peak_load <= 1.0)  # fmt: skip
        if self.turbulence > 0.0:
            info["turbulence_seed"] = self.turbulence_seed
        return info
