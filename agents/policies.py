"""Controllers as plain callables obs -> action: open loop, the classical designs, shipped RL
policies (SB3 model + frozen VecNormalize statistics)."""

from __future__ import annotations

import copy
import json
import pickle
from collections.abc import Callable
from pathlib import Path

import numpy as np

from agents.classical import (
    BANK_ID,
    GLA_ID,
    ROLL_ID,
    LinearFeedback,
    design_roll_lqr,
    design_root_moment_gain,
    tune_bank_tracking_law,
    tune_output_feedback,
    tune_roll_feedback,
)
from agents.fidelities import env_folder

Policy = Callable[[np.ndarray], np.ndarray]
TRAINED = Path(__file__).resolve().parent / "trained"
#: env kwargs of the whole study per task, on top of the fidelity (see train_all.sh)
STUDY_KWARGS: dict[str, dict] = {ROLL_ID: {}, GLA_ID: {"dt": 0.05, "action_repeat": 1},
                                 BANK_ID: {}}  # fmt: skip
#: the classical designs of each task: name -> designer (run at the study settings)
CLASSICAL: dict[str, dict[str, Callable[[], LinearFeedback]]] = {
    ROLL_ID: {"lqr": design_roll_lqr},
    GLA_ID: {
        "root-moment": lambda: design_root_moment_gain(**STUDY_KWARGS[GLA_ID]),
        "tuned-feedback": lambda: tune_output_feedback(**STUDY_KWARGS[GLA_ID]),
    },
    BANK_ID: {"tuned-feedback": tune_bank_tracking_law,
              "tuned-feedback-hard": lambda: tune_bank_tracking_law(difficulty="hard")},
}

#: designs made for the v1 tasks only (kept out of the v0 evaluation grid of CLASSICAL)
V1_CLASSICAL: dict[str, dict[str, Callable[[], LinearFeedback]]] = {
    ROLL_ID: {"three-gain": tune_roll_feedback},
}


def gust_references(model_file: Path | None = None) -> dict[str, Callable]:
    """The gust task's model-based references without preview (the task's default observations):
    the LQG, the robust LQG (its Kalman filter assumes more sensor noise) and the MPC of
    agents/gust_study.py at the weights chosen there on the training seeds
    (agents/results/gust_study.json), each designed on the model identified at the env's own
    settings (agents/results/gust_model_v1.json: Δt = 0.025 s, two simulation steps per
    action). name -> controller with ``reset()``."""
    from agents import lqg
    from agents.mpc import GustMPC
    from agents.study import RESULTS

    model = lqg.load_model(model_file or lqg.V1_MODEL_FILE)
    study = json.loads((RESULTS / "gust_study.json").read_text())
    def chosen(part: dict) -> dict:  # the chosen weights without the preview flag
        return {k: v for k, v in part["chosen"].items() if k != "preview"}

    mpc = study["mpc"]["no_preview"]
    return {"lqg": lqg.design_lqg(model, **chosen(study["lqg"]["no_preview"])),
            "lqg-robust": lqg.design_lqg(model, **chosen(study["robust"])),
            "mpc": GustMPC(model, horizon=mpc["horizon"], **chosen(mpc))}


def open_loop(action_dim: int = 3) -> Policy:
    """Controls held at trim (zero action)."""
    return lambda obs: np.zeros(action_dim, dtype=np.float32)


def classical_policy(
    env_id: str, name: str | None = None, trained: Path = TRAINED, redesign: bool = False
) -> Policy:
    """A classical design of the task (``name``; default: its first, the LQR or the root-moment
    law), read from ``trained/<env>/classical/<name>.json`` or designed on the fast fidelity
    (and written there) when absent or ``redesign``."""
    designs = {**CLASSICAL[env_id], **V1_CLASSICAL.get(env_id, {})}
    name = name or next(iter(designs))
    if name not in designs:
        raise ValueError(f"no classical design {name!r} for {env_id}; known: {sorted(designs)}")
    path = trained / env_folder(env_id) / "classical" / f"{name}.json"
    if path.exists() and not redesign:
        return LinearFeedback.load(path)
    policy = designs[name]()
    path.parent.mkdir(parents=True, exist_ok=True)
    policy.save(path)
    return policy


class RLPolicy:
    """A shipped SB3 policy: observations normalized with the training run's frozen statistics,
    deterministic actions. A run trained with ``frame_stack`` k has memory: it sees its last k
    normalized observations, zeros before the episode's first, as SB3's VecFrameStack stacks
    them; ``reset()`` starts an episode and ``fresh()`` gives an independent copy (one per
    episode flown side by side) sharing the network."""

    def __init__(self, run_dir: str | Path, checkpoint: str = "best") -> None:
        """``checkpoint``: "best" (the validation-selected one, ``run_dir/best``, where the run
        has it; runs trained before the validation protocol have only their last) or "last"."""
        import stable_baselines3 as sb3

        if checkpoint not in ("best", "last"):
            raise ValueError(f"checkpoint must be 'best' or 'last', got {checkpoint!r}")
        run_dir = Path(run_dir)
        self.config = json.loads((run_dir / "config.json").read_text())
        cls = getattr(sb3, self.config["algo"].upper())
        best = run_dir / "best" / "best_model.zip"
        #: which checkpoint is flown: "best" (validation-selected) or "last"
        self.checkpoint = "best" if checkpoint == "best" and best.exists() else "last"
        folder = run_dir / "best" if self.checkpoint == "best" else run_dir
        self.model = cls.load(best if self.checkpoint == "best" else run_dir / "model.zip",
                              device="cpu")  # fmt: skip
        stats = folder / "vecnormalize.pkl"
        self.normalizer = None
        if stats.exists():
            with open(stats, "rb") as f:
                self.normalizer = pickle.load(f)  # VecNormalize without its venv
            self.normalizer.training = False
        #: how many observations the policy sees (1: none but the current one)
        self.frame_stack = int(self.config["hyperparams"].get("frame_stack", 1))
        self.reset()

    def reset(self) -> None:
        """Forget the episode's observations (call before each episode)."""
        self._stack: np.ndarray | None = None

    def fresh(self) -> RLPolicy:
        """A copy with its own (empty) memory and the same network and statistics."""
        twin = copy.copy(self)
        twin.reset()
        return twin

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if self.normalizer is not None:
            x = self.normalizer.normalize_obs(x).astype(np.float32)
        if self.frame_stack > 1:
            if self._stack is None:
                self._stack = np.zeros(x.size * self.frame_stack, np.float32)
            self._stack = np.concatenate([self._stack[x.size:], x])  # newest last
            x = self._stack
        return self.model.predict(x, deterministic=True)[0]


def rl_runs(env_id: str, trained: Path = TRAINED) -> dict[str, Path]:
    """Shipped runs of a task: run name (<algo>-<fidelity>-seed<k>) -> folder."""
    folder = trained / env_folder(env_id)
    return {p.parent.name: p.parent for p in sorted(folder.glob("*/model.zip"))}
