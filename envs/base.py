"""Machinery shared by the flexgym tasks: fidelity, actuators, sensors, limits, rendering.

A task subclass says which control surfaces the agent moves, what it observes, how it is
rewarded and how an episode starts; this class turns that into a Gymnasium environment over the
trimmed HALE simulation of :func:`flexgym.scenarios.hale.build_simulation` (the one
fidelity factory of the project). Every step:

1. the action (checked: shape and finite values) is clipped to [-1, 1] and mapped to deflection
   targets δ = δ_trim + a · δ_max about the trim;
2. for ``action_repeat`` simulation steps of ``dt`` the actuators move toward the targets at most
   ``rate limit · dt`` per step (first-order rate-limited servos), and the aircraft is advanced;
3. a solver failure ends the episode (``terminated``, reason and message in ``info``), a flight
   outside the envelope ends it with the limit's name, and the episode is truncated at its time
   limit.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from flexgym.aeroelastic.coupled import CoupledSimulation, FlightOutputs
from flexgym.aircraft.hale import FLIGHT_SPEED, PAYLOAD, SEMI_SPAN
from flexgym.fidelity import check_fidelity
from flexgym.scenarios.hale import SOFTEST_TRIMMED_SIGMA, build_simulation

#: the task versions: v0 (the first release: nonlinear UVLM by default, its level tables) and
#: v1 (the fast fidelity by default, levels placed by the fidelity-gap map: docs/fidelity_gap.md)
VERSIONS = (0, 1)
#: ``difficulty=MIXED``: every episode's level drawn uniformly from the task's table at reset
#: (training over the whole range; ``info["difficulty"]`` names the level flown)
MIXED = "mixed"
#: the aerodynamics an env flies when none is named (v1: the balanced-truncated Eq. 14 model)
DEFAULT_AERO = "reduced"
#: the gust preview's look-ahead distances (m ahead of the wing root along the flight track)
PREVIEW_DISTANCES = (5.0, 10.0, 20.0)
#: where every task's gust or turbulence starts at reset: m ahead of the wing root (0.33 s of
#: calm flight first)
GUST_FRONT = 10.0
#: turbulence length scale L (m), the MIL-HDBK-1797 / CS-25 value (2500 ft)
TURBULENCE_LENGTH_SCALE = 762.0


@dataclass(frozen=True)
class Actuator:
    """One control input: its name in the simulation, deflection limit and rate limit."""

    control: str  # "aileron", "aileron_left", "elevator", ... or "thrust"
    limit: float  # rad (N for thrust) about the trim value
    rate: float  # rad/s (N/s for thrust)


@dataclass(frozen=True)
class AircraftVariant:
    """One aircraft of the domain randomization, relative to the env's nominal one: stiffness
    σ × ``stiffness``, dihedral fraction pdih + ``dihedral``, payload × ``payload``, trimmed
    airspeed × ``airspeed``."""

    stiffness: float = 1.0
    dihedral: float = 0.0
    payload: float = 1.0
    airspeed: float = 1.0


NOMINAL = AircraftVariant()
#: ``randomize="train"``: one of these per episode (the nominal aircraft and each parameter
#: moved alone to either end of its training range: σ × 0.85-1.35, pdih ± 0.05, payload × 0.8-1.2,
#: airspeed 28-32 m/s at the nominal 30 m/s)
TRAINING_VARIANTS = (
    NOMINAL,
    AircraftVariant(stiffness=0.85), AircraftVariant(stiffness=1.35),
    AircraftVariant(dihedral=-0.05), AircraftVariant(dihedral=0.05),
    AircraftVariant(payload=0.8), AircraftVariant(payload=1.2),
    AircraftVariant(airspeed=28 / 30), AircraftVariant(airspeed=32 / 30),
)  # fmt: skip
#: ``randomize="test"``: held out, each parameter beyond its training range (σ × 0.75 and 2,
#: pdih ± 0.1, payload × 0.6 and 1.4, airspeed 26 and 34 m/s at the nominal 30 m/s)
HELD_OUT_VARIANTS = (
    AircraftVariant(stiffness=0.75), AircraftVariant(stiffness=2.0),
    AircraftVariant(dihedral=-0.1), AircraftVariant(dihedral=0.1),
    AircraftVariant(payload=0.6), AircraftVariant(payload=1.4),
    AircraftVariant(airspeed=26 / 30), AircraftVariant(airspeed=34 / 30),
)  # fmt: skip
VARIANT_SETS = {"train": TRAINING_VARIANTS, "test": HELD_OUT_VARIANTS}


@dataclass(frozen=True)
class FlightLimits:
    """Departure limits: the episode terminates beyond any of them."""

    bank: float = math.radians(60.0)
    pitch: float = math.radians(20.0)  # about the trim pitch
    altitude_loss: float = 50.0  # m
    airspeed: tuple[float, float] = (20.0, 40.0)  # m/s
    tip_deflection: float = 0.5 * SEMI_SPAN  # m, either tip, from the undeformed shape


def default_cache_dir() -> Path:
    """Trim/mode cache: $FLEXGYM_CACHE, else ~/.cache/flexgym."""
    env = os.environ.get("FLEXGYM_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "flexgym"


def limit_compute_threads(n: int) -> None:
    """Numba and BLAS threads of this process (one per worker in vectorized training)."""
    import numba
    from threadpoolctl import threadpool_limits

    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    threadpool_limits(int(n), user_api="blas")


class FlexibleAircraftEnv(gym.Env):
    """Base class; see the task classes for the documented spaces, rewards and episodes."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    actuators: tuple[Actuator, ...] = ()
    #: the keys ``reset(options=...)`` takes (each task documents them)
    reset_options: tuple[str, ...] = ()
    #: version -> difficulty -> the level's settings (each task documents its table); every
    #: level has ``noise``: whether Gaussian sensor noise is added
    levels: dict[int, dict[str, dict]] = {}
    default_dt = 0.05
    default_action_repeat = 1
    default_episode_seconds = 30.0

    def __init__(
        self,
        structure: str = "modal",
        aero: str = DEFAULT_AERO,
        sigma: float = 1.5,
        pdih: float = 0.25,
        dt: float | None = None,
        action_repeat: int | None = None,
        difficulty: str = "medium",
        version: int = 1,
        render_mode: str | None = None,
        n_modes: int = 20,
        n_elements_semispan: int = 16,
        cache_dir: str | Path | None = None,
        compute_threads: int | None = 1,
        limits: FlightLimits | None = None,
        randomize: str | None = None,
    ) -> None:
        # every argument is checked here, before the (possibly slow) trim
        check_fidelity(structure, aero)
        if version not in self.levels:
            raise ValueError(f"version must be one of {sorted(self.levels)} for "
                             f"{type(self).__name__}, got {version!r}")  # fmt: skip
        if difficulty != MIXED and difficulty not in self.levels[version]:
            raise ValueError(f"difficulty must be one of {[*self.levels[version], MIXED]} for "
                             f"{type(self).__name__}-v{version}, got {difficulty!r}")  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be positive and finite, got {sigma!r}")
        if not (isinstance(pdih, (int, float)) and 0.0 <= pdih <= 0.5):
            raise ValueError(f"pdih must lie in [0, 1/2], got {pdih!r}")
        dt = self.default_dt if dt is None else dt
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= 0.1):
            raise ValueError(f"dt must lie in (0, 0.1] s, got {dt!r}")
        repeat = self.default_action_repeat if action_repeat is None else action_repeat
        if isinstance(repeat, bool) or int(repeat) != repeat or repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        if randomize is not None and randomize not in VARIANT_SETS:
            raise ValueError(f"randomize must be None or one of {sorted(VARIANT_SETS)}, got "
                             f"{randomize!r}")  # fmt: skip
        if compute_threads is not None:
            limit_compute_threads(compute_threads)
        self.structure, self.aero = structure, aero
        self.sigma, self.pdih, self.difficulty = float(sigma), float(pdih), difficulty
        self.version = int(version)
        #: the level's settings (``levels[version][difficulty]``; with ``difficulty="mixed"``
        #: the episode's level, drawn at each reset, named by ``self.episode_difficulty``)
        self.episode_difficulty = next(iter(self.levels[self.version])) if (
            difficulty == MIXED) else difficulty
        self.level = self.levels[self.version][self.episode_difficulty]
        self.dt, self.action_repeat = float(dt), int(repeat)
        self.render_mode = render_mode
        self.limits = limits or FlightLimits()
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / (self.dt * repeat)))}
        # wake length held at 30 main-wing chords whatever Δt (validation/gust_timestep.py)
        wake = max(10, int(round(30.0 / (30.0 * self.dt))))
        self.randomize = randomize
        self.variants = VARIANT_SETS[randomize] if randomize else (NOMINAL,)
        for v in self.variants:  # checked before any trim
            if self.sigma * v.stiffness < SOFTEST_TRIMMED_SIGMA:
                raise ValueError(f"sigma = {self.sigma:g} puts the randomized stiffness "
                                 f"{self.sigma * v.stiffness:g} below the softest that trims, "
                                 f"{SOFTEST_TRIMMED_SIGMA:g}")  # fmt: skip
            if not 0.0 <= self.pdih + v.dihedral <= 0.5:
                raise ValueError(f"pdih = {self.pdih:g} leaves the randomized dihedral fraction "
                                 f"{self.pdih + v.dihedral:g} outside [0, 1/2]")  # fmt: skip
        self._flights: dict[AircraftVariant, tuple[CoupledSimulation, FlightOutputs]] = {}
        for v in self.variants:  # built (or loaded from the cache) now, not in a reset
            sim = build_simulation(
                structure, aero=aero, sigma=self.sigma * v.stiffness,
                pdih=self.pdih + v.dihedral, dt=self.dt, n_modes=n_modes,
                n_elements_semispan=n_elements_semispan,
                cache_dir=default_cache_dir() if cache_dir is None else cache_dir,
                wake_panels=wake, speed=FLIGHT_SPEED * v.airspeed,
                payload_mass=PAYLOAD * v.payload,
            )  # fmt: skip
            self._flights[v] = (sim, sim.reset())
        #: with ``randomize``: the aircraft every episode flies instead of the drawn one (set by
        #: the native vector env, whose sub-env flies one batch); the draw is still made, so a
        #: seed gives the same start whatever the aircraft
        self.fixed_variant: AircraftVariant | None = None
        self.use_variant(self.variants[0])
        n = len(self.actuators)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self._deflection = self._trim_surface.copy()
        self._previous_action = np.zeros(n)
        self.time_limit = self.default_episode_seconds
        self._history: list[tuple[float, float]] = []
        self._failed = False
        self._reason: str | None = None
        self._error: str | None = None
        self._was_reset = False

    # ---- the aircraft ---------------------------------------------------------------------------
    def use_variant(self, variant: AircraftVariant) -> None:
        """Fly ``variant`` (one of ``self.variants``) from the next reset on: its simulation,
        trim outputs and trim deflections."""
        self.variant = variant
        self.sim, self.trim_outputs = self._flights[variant]
        self._trim_surface = np.array([self._trim_value(a.control) for a in self.actuators])

    @property
    def moment_scale(self) -> float:
        """0.1 M_trim: the scale of the root bending-moment observations (N m)."""
        return 0.1 * float(np.abs(self.trim_outputs.root_bending).mean())

    def aircraft_parameters(self) -> dict[str, float]:
        """The flown aircraft's σ, pdih, payload mass (kg) and trimmed airspeed (m/s)."""
        v = self.variant
        return {
            "sigma": self.sigma * v.stiffness,
            "pdih": self.pdih + v.dihedral,
            "payload_mass": PAYLOAD * v.payload,
            "airspeed": FLIGHT_SPEED * v.airspeed,
        }

    # ---- actuators ------------------------------------------------------------------------------
    def _trim_value(self, control: str) -> float:
        if control == "thrust":
            return float(self.sim.trim.thrust)
        return float(self.sim.trim.controls.get(control, 0.0))

    def _check_options(self, options) -> dict:
        """``reset``'s options as a dict, refused by name if they are not a mapping of the
        task's documented keys (each value is checked where the task uses it)."""
        if options is None:
            return {}
        if not isinstance(options, Mapping):
            raise TypeError(f"reset options must be a dict or None, got {type(options).__name__}")
        unknown = sorted(set(options) - set(self.reset_options))
        if unknown:
            raise ValueError(f"unknown reset options {unknown} for {type(self).__name__}; it "
                             f"takes {list(self.reset_options)}")  # fmt: skip
        return dict(options)

    @staticmethod
    def option_number(options: dict, key: str, low: float = -math.inf,
                      high: float = math.inf) -> float:  # fmt: skip
        """``options[key]`` as a finite float in [low, high], or a ValueError naming it."""
        value = options[key]
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"options[{key!r}] must be a number, got {value!r}") from None
        if not (math.isfinite(x) and low <= x <= high):
            raise ValueError(f"options[{key!r}] must be finite and in [{low:g}, {high:g}], "
                             f"got {value!r}")  # fmt: skip
        return x

    def _check_action(self, action) -> np.ndarray:
        if np.iscomplexobj(action):
            raise ValueError(f"action must be real, got a complex array: {action}")
        a = np.asarray(action, dtype=float)
        if a.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {np.shape(action)}"
            )
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            names = [self.actuators[i].control for i in bad]
            raise ValueError(f"action has non-finite components {bad.tolist()} ({names}): {a}")
        return np.clip(a, -1.0, 1.0)  # documented: out-of-range actions are clipped

    def _advance_actuators(self, action: np.ndarray) -> None:
        target = self._trim_surface + action * np.array([a.limit for a in self.actuators])
        step = np.array([a.rate for a in self.actuators]) * self.dt
        self._deflection = self._deflection + np.clip(target - self._deflection, -step, step)

    def _sim_inputs(self) -> tuple[dict[str, float], float | None]:
        controls, thrust = {}, None
        for act, value in zip(self.actuators, self._deflection):
            if act.control == "thrust":
                thrust = float(value)
            else:
                controls[act.control] = float(value)
        return controls, thrust

    # ---- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self._check_options(options)  # before anything changes
        super().reset(seed=seed)
        if len(self.variants) > 1:  # the episode's aircraft, drawn first: a seed fixes all
            drawn = self.variants[int(self.np_random.integers(len(self.variants)))]
            self.use_variant(self.fixed_variant or drawn)
        if self.difficulty == MIXED:  # then the episode's level, uniformly over the table
            names = list(self.levels[self.version])
            self.episode_difficulty = names[int(self.np_random.integers(len(names)))]
            self.level = self.levels[self.version][self.episode_difficulty]
        start = self._sample_start(options)
        self._deflection = self._trim_surface.copy()
        self._previous_action = np.zeros(len(self.actuators))
        self._history = []
        self._failed = False
        self.steps = 0
        self.out = self.sim.reset(**start)
        self._was_reset = True
        self._on_reset(self.out)  # may fly a reference and reset again (it sets self.out)
        self._record(self.out)
        return self._observation(self.out), self._info(self.out, reason=None)

    def step(self, action):
        a = self.begin_step(action)  # raises before anything changes
        for _ in range(self.action_repeat):
            controls, thrust = self.actuator_inputs(a)
            try:
                out = self.sim.step(controls=controls, thrust=thrust)
            except Exception as exc:  # any solver failure ends the episode, never the training
                self.record_sim_step(None, f"{type(exc).__name__}: {exc}")
                break
            if self.record_sim_step(out):
                break
        return self.end_step(a)

    # ---- the phases of a step (shared with the batched vector env, flexgym.envs.vector) -------
    def begin_step(self, action) -> np.ndarray:
        """Check the action (clipped to [-1, 1]) before anything changes."""
        if not self._was_reset:
            raise gym.error.ResetNeeded(
                f"{type(self).__name__}.step() before reset(): call reset() first"
            )
        a = self._check_action(action)
        if self._failed:
            raise RuntimeError("the episode has ended with a solver failure: call reset()")
        self._reason, self._error = None, None
        return a

    def actuator_inputs(self, action: np.ndarray) -> tuple[dict[str, float], float | None]:
        """Move the actuators one simulation step toward the action's targets; the inputs."""
        self._advance_actuators(action)
        return self._sim_inputs()

    def record_sim_step(
        self, out: FlightOutputs | None, error: str | None = None, checked: bool = False
    ) -> bool:
        """Take one simulation step's outputs (or its solver error); True: the agent step ends
        here (solver failure or departure). ``checked``: the outputs are known finite (the
        batched simulation checks its rows and reports a non-finite one as a failure), which
        spares the check here (building the row costs as much as a reduced-order step)."""
        if error is None and not checked and not np.all(np.isfinite(out.as_row())):
            error = "non-finite flight outputs"
        if error is not None:
            self._reason, self._error = "solver_failure", error
            self._failed = True
            return True
        self.out = out
        self._record(out)
        self._reason = self._departure(out)
        return self._reason is not None

    def end_step(self, action: np.ndarray):
        """Reward, termination, truncation and info of the agent step (Gymnasium's tuple)."""
        reason, prev = self._reason, self._previous_action
        self.steps += 1
        self._previous_action = action
        out = self.out
        terminated = reason is not None
        reward = 0.0 if self._failed else self._reward(out, action, prev)
        truncated = (not terminated) and out.time >= self.time_limit - 1e-9
        info = self._info(out, reason)
        if self._error is not None:
            info["error"] = self._error
        if self.render_mode == "rgb_array":
            self._frame = None
        return self._observation(out), float(reward), terminated, truncated, info

    # ---- limits ---------------------------------------------------------------------------------
    def _departure(self, out: FlightOutputs) -> str | None:
        lim = self.limits
        if abs(out.euler[0]) > lim.bank:
            return "bank_limit"
        if abs(out.euler[1] - self.trim_outputs.euler[1]) > lim.pitch:
            return "pitch_limit"
        if out.position_g[2] > lim.altitude_loss:  # G is z-down
            return "altitude_loss"
        if not lim.airspeed[0] <= out.airspeed <= lim.airspeed[1]:
            return "airspeed"
        if np.abs(out.tip_deflection).max() > lim.tip_deflection:
            return "structural_limit"
        return None

    # ---- hooks for the tasks --------------------------------------------------------------------
    def _sample_start(self, options: dict) -> dict:
        raise NotImplementedError

    def _on_reset(self, out: FlightOutputs) -> None:
        pass

    def _record(self, out: FlightOutputs) -> None:
        self._history.append((out.time, float(out.euler[0])))

    def _observation(self, out: FlightOutputs) -> np.ndarray:
        raise NotImplementedError

    def _reward(self, out: FlightOutputs, action: np.ndarray, previous: np.ndarray) -> float:
        raise NotImplementedError

    def _info(self, out: FlightOutputs, reason: str | None) -> dict:
        controls, thrust = self._sim_inputs()
        return {
            "time": out.time,
            "termination": reason,
            "roll_deg": math.degrees(out.euler[0]),
            "pitch_deg": math.degrees(out.euler[1]),
            "root_bending": out.root_bending.copy(),
            "tip_deflection": out.tip_deflection.copy(),
            "load_factor": out.load_factor,
            "altitude_change": -float(out.position_g[2]),
            "coupling_converged": out.coupling_converged,
            **({"aircraft": self.aircraft_parameters()} if self.randomize else {}),
            **({"difficulty": self.episode_difficulty} if self.difficulty == MIXED else {}),
            "deflections": dict(controls, **({"thrust": thrust} if thrust is not None else {})),
        }

    def turbulence_record_length(self) -> float:
        """m of air a turbulence record must cover: the episode at 30 m/s, with a margin."""
        return 30.0 * self.time_limit + 200.0

    def gust_ahead(self, out: FlightOutputs) -> np.ndarray:
        """(len(PREVIEW_DISTANCES), 3) air velocity in G at the look-ahead points on the
        horizontal track (what a forward-looking lidar measures)."""
        yaw = out.euler[2]
        ahead = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        pts = out.position_g[None] + np.outer(PREVIEW_DISTANCES, ahead)
        return np.asarray(self.sim.u_ext(pts, out.time), dtype=float)

    def _noise(self, scale: np.ndarray) -> np.ndarray:
        if not self.level["noise"]:
            return np.zeros_like(scale)
        return scale * self.np_random.standard_normal(scale.shape)

    # ---- rendering ------------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from flexgym.envs.render import draw_aircraft

        return draw_aircraft(self.sim, self._history, title=type(self).__name__)
