"""Gust-load alleviation in continuous von Kármán turbulence (seeded from the env's np_random)."""

from __future__ import annotations

from flexgym.envs.base import GUST_FRONT, TURBULENCE_LENGTH_SCALE
from flexgym.envs.gust_load_alleviation import GustLoadAlleviationEnv

from flexgym.aero.turbulence import VonKarmanTurbulence

#: vertical turbulence intensity σ_w (m/s) per difficulty
INTENSITY = {"easy": {"intensity": 0.3, "noise": False},
             "medium": {"intensity": 0.6, "noise": False},
             "hard": {"intensity": 1.0, "noise": True}}  # fmt: skip
#: v1: the fidelity-gap map (docs/fidelity_gap.md) finds the fast models within 1.3 % of the
#: truth's RMS root moment open loop up to 3 m/s at σ = 1.5; the v1 levels span moderate to
#: severe turbulence
INTENSITY_V1 = {"easy": {"intensity": 0.5, "noise": False},
                "medium": {"intensity": 1.0, "noise": False},
                "hard": {"intensity": 2.0, "noise": True}}  # fmt: skip


class GustLoadAlleviationTurbulenceEnv(GustLoadAlleviationEnv):
    """
    ## Description
    As `flexgym/GustLoadAlleviation-v1`, but the air is continuously turbulent: a frozen vertical
    von Kármán field (length scale 762 m, intensity σ_w by difficulty) drawn from the env's
    `np_random` at every reset, so a seed fixes the whole field. The task is to reduce the
    wing-root bending-moment excursions (RMS and peaks) while holding the flight path.

    ## Action Space, Observation Space, Rewards
    As `flexgym/GustLoadAlleviation-v1` (the preview option then samples the turbulence ahead).

    ## Starting State
    The trim; the turbulence record starts 10 m ahead of the wing root with a 30 m cosine ramp.

    | version | difficulty | σ_w (m/s) | sensor noise |
    |---------|------------|-----------|--------------|
    | v1 | easy | 0.5 | no |
    | v1 | medium | 1.0 | no |
    | v1 | hard | 2.0 | yes |
    | v0 | easy | 0.3 | no |
    | v0 | medium | 0.6 | no |
    | v0 | hard | 1.0 | yes |

    `reset(options={"turbulence_intensity": 0.5})` fixes σ_w (another key raises ValueError).

    ## Episode End
    As `flexgym/GustLoadAlleviation-v1`; truncated at 10 s (200 agent steps). `info` adds
    `rms_root_bending_increment` (N m, both wings, the episode so far).

    ## Arguments
    As `flexgym/GustLoadAlleviation-v1`, `max_episode_steps=200`.

    ## Version History
    * v1: the fast fidelity by default (`aero="reduced"`), the levels above; `randomize`.
    * v0 (deprecated): initial release.
    """

    default_episode_seconds = 10.0
    reset_options = ("turbulence_intensity",)
    levels = {0: INTENSITY, 1: INTENSITY_V1}

    def _sample_disturbance(self, options: dict):
        sigma_w = (
            self.option_number(options, "turbulence_intensity", 0.0, 20.0)
            if "turbulence_intensity" in options
            else self.level["intensity"]
        )
        seed = int(self.np_random.integers(2**31 - 1))
        record = self.turbulence_record_length()
        self.gust_parameters = {"turbulence_intensity": sigma_w, "turbulence_seed": seed}
        self._squares, self._samples = 0.0, 0
        return VonKarmanTurbulence(sigma_w, (0.0, 0.0, -1.0), component="vertical",
                                   length_scale=TURBULENCE_LENGTH_SCALE, record_length=record,
                                   ds=0.5, seed=seed, ramp_length=30.0,
                                   front_position=(GUST_FRONT, 0.0, 0.0))  # fmt: skip

    def _record(self, out) -> None:
        super()._record(out)
        if self.disturbance is not None:
            d = out.root_bending - self.trim_outputs.root_bending
            self._squares += float(d @ d)
            self._samples += 2

    def _info(self, out, reason):
        info = super()._info(out, reason)
        n = getattr(self, "_samples", 0)
        info["rms_root_bending_increment"] = (self._squares / n) ** 0.5 if n else 0.0
        return info
