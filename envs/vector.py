"""Native Gymnasium vector environments of the flexgym tasks at the Eq. 14 fidelities.

``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", aero="linear")`` (or
``aero="reduced"``) flies the N sub-environments as one :class:`~flexgym.aeroelastic.
batched_flight.BatchedFlight`: one compiled loop over the aircraft and one aerodynamic matrix
product per simulation step, instead of N simulations. Each sub-environment is the task's own
single env object (its actuators, starts, observation, reward, termination and info code),
whose simulation is one member of the batch; so the results are those of N single envs with
the same seeds and actions, step for step (tests/test_vector_env.py).

With ``randomize="train"`` (or ``"test"``) there is one batch per aircraft of the set, and
sub-env i flies ``variants[i % len(variants)]`` in every episode (the single env draws one per
reset): over the N sub-envs every aircraft is flown equally often, and sub-env i is step for
step the single env with the same seed whenever that env's draw gives the same aircraft (the
draw is made either way, so the starts agree).

Gymnasium 1.x conventions, as ``SyncVectorEnv``: autoreset mode NEXT_STEP (``metadata
["autoreset_mode"]``: the step after a sub-env ends resets it, returns its first observation,
reward 0 and terminated = truncated = False, and ignores its action); ``reset(seed=s)`` seeds
sub-env i with s + i (or a list of seeds), each sub-env keeps its own ``np_random``;
``options["reset_mask"]`` resets a subset; infos are a dict of arrays with ``_key`` masks; the
time limit (``max_episode_steps``) truncates as gym.make's TimeLimit does.

The nonlinear UVLM (``aero="nonlinear"``) has no batched form: use ``vectorization_mode="sync"``
or ``"async"`` for it.
"""

from __future__ import annotations

import copy
import dataclasses

import gymnasium as gym
import numpy as np
from flexgym.envs.base import DEFAULT_AERO
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from flexgym.linear.batched_flight import BatchedFlight, MemberFlight, outputs_from_row

#: the fidelities that have a batched simulation
BATCHED_AERO = ("linear", "reduced")


class FlexibleAircraftVectorEnv(VectorEnv):
    """N sub-environments of one flexgym task on one batched Eq. 14 simulation (one per aircraft
    with ``randomize``: sub-env i flies ``variants[i % len(variants)]`` in every episode)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        env_class: type,
        env_id: str,
        num_envs: int,
        max_episode_steps: int | None = None,
        **env_kwargs,
    ) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        aero = env_kwargs.get("aero", DEFAULT_AERO)
        if aero not in BATCHED_AERO:
            raise ValueError(
                f"the native vector env flies the Eq. 14 fidelities, aero in {BATCHED_AERO}; "
                f"for aero={aero!r} use gym.make_vec({env_id!r}, num_envs={num_envs}, "
                'vectorization_mode="sync") (or "async")'
            )
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(
                'the batched vector env does not render: use vectorization_mode="sync"'
            )
        template = env_class(**env_kwargs)
        variants = template.variants
        if len(variants) > int(num_envs):
            raise ValueError(f"randomize={template.randomize!r} has {len(variants)} aircraft: "
                             f"num_envs must be >= {len(variants)}, got {num_envs}")  # fmt: skip
        # one batch per aircraft (a batch shares one linear model); with randomize, sub-env i
        # flies variants[i % len(variants)] in every episode, not one drawn per reset
        #: (batch, index in it) of each sub-env
        self.member_of = [(i % len(variants), i // len(variants)) for i in range(int(num_envs))]
        self.batches = [
            BatchedFlight.from_simulation(template._flights[v][0],
                                          sum(1 for g, _ in self.member_of if g == k))
            for k, v in enumerate(variants)
        ]  # fmt: skip
        self._groups = [[(i, j) for i, (k, j) in enumerate(self.member_of) if k == g]
                        for g in range(len(variants))]  # fmt: skip
        spec = gym.spec(env_id)
        if max_episode_steps is not None:
            spec = dataclasses.replace(spec, max_episode_steps=int(max_episode_steps))
        self.max_episode_steps = spec.max_episode_steps
        # a sub-env sees the spec gym.make gives a single env: no max_episode_steps (TimeLimit's
        # business, done here in step); with it, the turbulence task drew a record of another
        # length from the same seed than the single env, and flew another field
        member_spec = dataclasses.replace(spec, max_episode_steps=None)
        self.envs = []
        for i in range(int(num_envs)):
            env = copy.copy(template)  # the task's own code and settings; its own state below
            g, j = self.member_of[i]
            variant = variants[g]
            env._flights = {variant: (MemberFlight(self.batches[g], j),
                                      template._flights[variant][1])}  # fmt: skip
            env.fixed_variant = variant  # its aircraft for the whole run
            env.use_variant(variant)
            env._np_random, env._np_random_seed = None, None
            env.spec = member_spec
            if isinstance(getattr(env, "_open_loop_cache", None), dict):
                env._open_loop_cache = {}
            self.envs.append(env)
        self.num_envs = int(num_envs)
        self.single_observation_space = template.observation_space
        self.single_action_space = template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.action_repeat = template.action_repeat
        self.metadata = {**self.metadata, "render_fps": template.metadata["render_fps"]}
        self._obs = np.zeros((self.num_envs, *self.single_observation_space.shape), np.float32)
        self._autoreset = np.zeros(self.num_envs, bool)

    # ---- Gymnasium VectorEnv API ----------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        obs, infos = self.reset_lists(seed=seed, options=options)
        return obs, self._stacked(infos)

    def step(self, actions):
        resetting = self._autoreset.copy()
        obs, rewards, terminated, truncated, infos = self.step_lists(actions)
        # the reset infos first, as SyncVectorEnv adds them (the first value of a key sets its
        # array's dtype)
        order = np.r_[np.flatnonzero(resetting), np.flatnonzero(~resetting)]
        return obs, rewards, terminated, truncated, self._stacked(infos, order)

    # ---- the same with one info dict per sub-env (SB3's form: agents.vec_adapter) --------------
    def reset_lists(self, *, seed=None, options: dict | None = None):
        """:meth:`reset` with the infos as a list of the sub-envs' own dicts ({} where not
        reset): what SB3 takes, without stacking them into arrays and splitting them again."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list must have num_envs={self.num_envs} entries, got "
                                 f"{len(seeds)}")  # fmt: skip
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == bool
                  and mask.shape == (self.num_envs,) and mask.any()):  # fmt: skip
            raise ValueError(f"options['reset_mask'] must be a boolean array of shape "
                             f"({self.num_envs},) with a True value, got {mask!r}")  # fmt: skip
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(mask):
            self._obs[i], infos[i] = self.envs[i].reset(seed=seeds[i], options=options or None)
        self._autoreset[mask] = False
        return self._obs.copy(), infos

    def step_lists(self, actions):
        """:meth:`step` with the infos as a list of the sub-envs' own dicts (see
        :meth:`reset_lists`): a sub-env reset by the autoreset gives its reset info."""
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got "
                             f"{actions.shape}")  # fmt: skip
        n = self.num_envs
        stepping = ~self._autoreset
        # every action checked (NaN, shape) before any sub-env changes
        acts = {i: self.envs[i].begin_step(actions[i]) for i in np.flatnonzero(stepping)}
        rewards = np.zeros(n)
        terminated, truncated = np.zeros(n, bool), np.zeros(n, bool)
        infos: list[dict] = [{} for _ in range(n)]
        for i in np.flatnonzero(self._autoreset):
            self._obs[i], infos[i] = self.envs[i].reset()
        running = stepping.copy()
        for _ in range(self.action_repeat):
            if not running.any():
                break
            self._sim_step(running, acts)
        for i in np.flatnonzero(stepping):
            env = self.envs[i]
            self._obs[i], rewards[i], terminated[i], truncated[i], infos[i] = env.end_step(acts[i])
            if self.max_episode_steps is not None and env.steps >= self.max_episode_steps:
                truncated[i] = True  # gym.make's TimeLimit
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def _stacked(self, infos: list[dict], order=None) -> dict:
        """Gymnasium's dict of arrays with ``_key`` masks, the sub-envs added in ``order``
        (default: by index); a sub-env with an empty dict has none of the keys."""
        out: dict = {}
        for i in range(len(infos)) if order is None else order:
            if infos[i]:
                out = self._add_info(out, infos[i], int(i))
        return out

    def _sim_step(self, running: np.ndarray, acts: dict) -> None:
        """One simulation step of the ``running`` sub-envs (their actuators, then each batch)."""
        for g, b in enumerate(self.batches):
            members = [(i, j) for i, j in self._groups[g] if running[i]]
            if not members:
                continue
            active = np.zeros(b.n, bool)
            controls: dict[str, np.ndarray] = {}
            thrust = None
            for i, j in members:
                active[j] = True
                ctrl, thr = self.envs[i].actuator_inputs(acts[i])
                for name, value in ctrl.items():
                    if name not in controls:
                        controls[name] = b.delta[:, b._ctrl_index[name]].copy()
                    controls[name][j] = value
                if thr is not None:
                    thrust = b.thrust.copy() if thrust is None else thrust
                    thrust[j] = thr
            b.step(controls, thrust, active)
            for i, j in members:
                if b.diverged[j]:  # the single env's message for the same failure
                    done = self.envs[i].record_sim_step(None, f"ConvergenceError: {b.failures[j]}")
                else:
                    # the batch reports a non-finite row as a failure (above)
                    done = self.envs[i].record_sim_step(outputs_from_row(b.rows[j]), checked=True)
                if done:
                    running[i] = False

    @property
    def np_random_seed(self) -> tuple:
        return tuple(env.np_random_seed for env in self.envs)

    def get_attr(self, name: str) -> tuple:
        return tuple(getattr(env, name) for env in self.envs)


def _factory(env_class_path: str, env_id: str):
    module, name = env_class_path.split(":")

    def make(num_envs: int, **kwargs) -> FlexibleAircraftVectorEnv:
        import importlib

        env_class = getattr(importlib.import_module(module), name)
        return FlexibleAircraftVectorEnv(env_class, env_id, num_envs, **kwargs)

    make.__doc__ = f"The batched vector env of {env_id} (FlexibleAircraftVectorEnv)."
    return make


def _register_factories() -> None:
    """One creator per id (flexgym.envs.VECTOR_ENTRY_POINTS names them)."""
    from flexgym.envs import ENV_IDS, VECTOR_ENTRY_POINTS

    for env_id, (entry_point, _) in ENV_IDS.items():
        name = VECTOR_ENTRY_POINTS[env_id].split(":")[1]
        globals()[name] = _factory(entry_point, env_id)


_register_factories()
# the first release's names of the v0 creators
roll_recovery = roll_recovery_v0  # noqa: F821
gust_load_alleviation = gust_load_alleviation_v0  # noqa: F821
gust_load_alleviation_turbulence = gust_load_alleviation_turbulence_v0  # noqa: F821
