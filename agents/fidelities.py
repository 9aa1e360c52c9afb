"""Named simulation fidelities (environment keyword arguments) used for training and evaluation."""

from __future__ import annotations

#: name -> env kwargs. "modal-linear" is the fast fidelity (Eq. 14: modal structure + linear
#: UVLM + nonlinear rigid body); the others replace the aerodynamics or the structure.
FIDELITIES: dict[str, dict[str, str]] = {
    "modal-linear": {"structure": "modal", "aero": "linear"},
    "modal-reduced": {"structure": "modal", "aero": "reduced"},
    "mean-axes-linear": {"structure": "mean-axes", "aero": "linear"},
    "modal-nonlinear": {"structure": "modal", "aero": "nonlinear"},
    "mean-axes-nonlinear": {"structure": "mean-axes", "aero": "nonlinear"},
    "rigid-nonlinear": {"structure": "rigid", "aero": "nonlinear"},
    "nonlinear-nonlinear": {"structure": "nonlinear", "aero": "nonlinear"},
}

#: Monitor info keywords per task: the task metrics that every episode's last info carries
INFO_KEYWORDS: dict[str, tuple[str, ...]] = {
    "flexgym/RollRecovery-v0": ("is_success", "roll_deg"),
    "flexgym/GustLoadAlleviation-v0": ("peak_root_bending_increment",),
    "flexgym/GustLoadAlleviation-Turbulence-v0": ("peak_root_bending_increment",),
    "flexgym/RollRecovery-v1": ("is_success", "roll_deg"),
    "flexgym/BankTracking-v1": ("is_success", "tracking_rms_deg", "peak_load_ratio"),
}


def fidelity_kwargs(name: str) -> dict[str, str]:
    """Env kwargs of a named fidelity (ValueError naming the known ones otherwise)."""
    if name not in FIDELITIES:
        raise ValueError(f"unknown fidelity {name!r}; known: {sorted(FIDELITIES)}")
    return dict(FIDELITIES[name])


def run_name(algo: str, fidelity: str, seed: int) -> str:
    """Folder name of one trained policy: <algo>-<fidelity>-seed<k>."""
    return f"{algo}-{fidelity}-seed{seed}"


def env_folder(env_id: str) -> str:
    """The env id with its slashes replaced, usable as a folder name."""
    return env_id.replace("/", "-")
