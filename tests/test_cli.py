"""The ``flexgym`` command line: one smoke run per subcommand and its error handling.

Smoke runs use small models (4 elements per semi-span, 4 modes, two 0.1 s steps) and write only
into ``tmp_path`` (the working directory is moved there too, so a default output path cannot
land in the source tree). The reference for the printed numbers is the library call the
subcommand wraps, to the printed precision.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from flexgym.cli import main

SMALL_HALE = ["--elements-semispan", "4"]
SHORT_RUN = [*SMALL_HALE, "--structure", "modal", "--modes", "4", "--time", "0.2", "--dt", "0.1"]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err  # one line naming the cause
    return err


# ---- smoke runs -------------------------------------------------------------------------------
def test_wing_writes_plot_and_table(tmp_path, capsys):
    out = tmp_path / "plots" / "wing.png"
    assert main(["wing", "--elements", "4", "--output", str(out)]) == 0
    text = capsys.readouterr().out
    assert out.stat().st_size > 0
    assert "1st flap" in text and "static sag" in text


def test_no_subcommand_is_wing(tmp_path, capsys):
    # `flexgym --elements 4 ...` without a subcommand is the documented default, `wing`
    out = tmp_path / "w.png"
    assert main(["--elements", "4", "--output", str(out)]) == 0
    assert out.exists()
    assert "Patil/HALE wing" in capsys.readouterr().out


def test_trim_prints_the_library_trim(capsys):
    from flexgym.aircraft.hale import build_hale
    from flexgym.scenarios.hale import trim_hale

    assert main(["trim", "--sigma", "3", *SMALL_HALE]) == 0
    text = capsys.readouterr().out
    assert "sigma = 3.0" in text  # the subcommand's own option, not a default
    ref = trim_hale(build_hale(3.0, 0.25, 4))
    assert f"{np.rad2deg(ref.alpha):8.4f} deg" in text
    assert f"{ref.thrust:8.4f} N" in text


def test_trim_rigid_dihedral_member(capsys):
    from flexgym.aircraft.hale import build_hale
    from flexgym.scenarios.hale import trim_hale

    assert main(["trim", *SMALL_HALE, "--dihedral-member", "rigid"]) == 0
    text = capsys.readouterr().out
    ac = build_hale(1.5, 0.25, 4, dihedral_member="rigid")
    assert "rigid dihedral member" in text
    assert f"{trim_hale(ac).tip_deflection(ac):8.4f} m" in text


def _history(folder, amplitude: str = "0"):
    return np.loadtxt(
        folder / f"hale_modal_s1.5_p0.25_roll10_gust{amplitude}.csv", delimiter=",", skiprows=1
    )


def test_simulate_writes_histories(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", *SHORT_RUN, "--output", str(out)]) == 0
    rows = _history(out)
    assert rows.shape[0] == 3  # t = 0, 0.1, 0.2
    np.testing.assert_allclose(rows[:, 0], [0.0, 0.1, 0.2])
    assert (out / "hale_modal_s1.5_p0.25_roll10_gust0.npz").exists()
    assert (out / "hale_modal_s1.5_p0.25_roll10_gust0.png").exists()
    assert list(tmp_path.iterdir()) == [out]  # nothing written anywhere else


def test_gust_front_option_moves_the_front(tmp_path):
    """Reference: still air. A front 30 m ahead is not reached in 0.2 s at 30 m/s, so the
    history equals still air's (to round-off); a front 1 m ahead of the root is reached by
    the first step and changes the angle of attack."""
    main(["simulate", *SHORT_RUN, "--output", str(tmp_path / "still")])
    for front in ("30", "1"):
        main(["simulate", *SHORT_RUN, "--output", str(tmp_path / front),
              "--gust-amplitude", "3", "--gust-front", front])  # fmt: skip
    still, far, near = (_history(tmp_path / "still"), _history(tmp_path / "30", "3"),
                        _history(tmp_path / "1", "3"))  # fmt: skip
    alpha = 11
    np.testing.assert_allclose(far, still, rtol=0, atol=1e-12)
    assert near[-1, alpha] - still[-1, alpha] > 0.01  # rad: an up-gust raises alpha


# ---- errors: one line, a non-zero exit, checked before any computation ----------------------
def test_flutter_prints_the_sweep(capsys):
    """Smoke run of ``flexgym flutter`` on a coarse Patil wing: one line per speed and the
    crossings as the library reports them (reference: flutter_sweep with the same settings)."""
    from flexgym.scenarios.flutter import flutter_sweep

    argv = ["flutter", "--speeds", "20:40:10", "--elements", "4", "--panels", "2",
            "--wake-chords", "5"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.count("least-stable lambda") == 3
    res = flutter_sweep([20.0, 30.0, 40.0], chordwise_panels=2, wake_chords=5.0, n_elements=4)
    assert f"flutter: {res.describe('flutter')}; divergence: {res.describe('divergence')}" in text


def test_flutter_goland_wing(capsys):
    """``flexgym flutter --wing goland`` on a coarse lattice: the Goland wing's density and
    mirrored root, and the crossings of flutter_sweep with the same settings (reference)."""
    from flexgym.scenarios.flutter import flutter_sweep

    argv = ["flutter", "--wing", "goland", "--speeds", "60:180:60", "--elements", "4",
            "--panels", "2", "--wake-chords", "5"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "goland wing" in text and "root symmetry plane" in text and "rho = 1.02" in text
    assert text.count("least-stable lambda") == 3
    res = flutter_sweep([60.0, 120.0, 180.0], wing="goland", chordwise_panels=2,
                        wake_chords=5.0, n_elements=4)  # fmt: skip
    assert res.crossing("flutter") is not None
    assert f"flutter: {res.describe('flutter')}; divergence: {res.describe('divergence')}" in text


def test_flutter_takes_the_density_and_the_time_step_cap(capsys):
    """``--rho`` reaches the sweep (printed, and the crossing is flutter_sweep's at that
    density); ``--max-phase`` too: uncapped, the sweep warns of its lost torsion branch."""
    from flexgym.scenarios.flutter import LostBranchWarning, flutter_sweep

    argv = ["flutter", "--speeds", "20:40:10", "--elements", "4", "--panels", "2",
            "--wake-chords", "5", "--rho", "0.12"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "rho = 0.12 kg/m^3" in text
    res = flutter_sweep([20.0, 30.0, 40.0], chordwise_panels=2, wake_chords=5.0, n_elements=4,
                        rho=0.12)  # fmt: skip
    assert f"flutter: {res.describe('flutter')}" in text
    with pytest.warns(LostBranchWarning):
        main([*argv[:2], "5:40:5", *argv[3:], "--max-phase", "1000"])


def test_flutter_takes_the_wake_end(capsys):
    """``--wake-end finite`` reaches the sweep: printed, and the crossing is flutter_sweep's
    with the finite wake, which differs from the semi-infinite wake's at 2 chords."""
    from flexgym.scenarios.flutter import flutter_sweep

    argv = ["flutter", "--speeds", "26:36:2", "--elements", "4", "--panels", "2",
            "--wake-chords", "2", "--wake-end", "finite"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "wake 2 chords (finite)" in text
    kw = dict(chordwise_panels=2, wake_chords=2.0, n_elements=4)
    speeds = np.arange(26.0, 37.0, 2.0)
    finite = flutter_sweep(speeds, wake_end="finite", **kw).describe("flutter")
    assert finite != flutter_sweep(speeds, **kw).describe("flutter")
    assert f"flutter: {finite}" in text


def test_stability_prints_modes_and_plot(tmp_path, capsys):
    """Smoke run of ``flexgym stability`` on a small HALE; the table's first flight-dynamics
    rows are the library's own modes (reference: hale_stability with the same arguments)."""
    from flexgym.scenarios.hale import hale_stability

    args = ["--sigma", "25", "--elements-semispan", "4", "--wake-panels", "8", "--dt", "0.05",
            "--eigenvalues", "16"]  # fmt: skip
    assert main(["stability", *args, "--output", str(tmp_path / "st")]) == 0
    text = capsys.readouterr().out
    assert "phugoid" in text and "Dutch roll" in text and "spiral" in text
    assert (tmp_path / "st" / "stability_s25_p0.25.png").stat().st_size > 0
    _, modes = hale_stability(25.0, 0.25, n_elements_semispan=4, wake_panels=8, k=16)
    dutch = next(m for m in modes if m.name == "Dutch roll")
    assert f"{dutch.eigenvalue.real:11.5f} {dutch.eigenvalue.imag:11.5f}" in text


def test_stability_convergence_prints_the_change_at_half_the_step(tmp_path, capsys):
    """``--convergence`` solves again at Δt/2 with twice the wake rows and prints each flight
    mode's eigenvalue there (reference: hale_stability with those arguments)."""
    from flexgym.scenarios.hale import hale_stability

    args = ["--sigma", "25", "--elements-semispan", "4", "--wake-panels", "8", "--dt", "0.05",
            "--eigenvalues", "16"]  # fmt: skip
    assert main(["stability", *args, "--convergence", "--output", str(tmp_path / "st")]) == 0
    text = capsys.readouterr().out
    assert "discretization error: each flight mode at dt = 0.05 s against dt = 0.025 s" in text
    _, fine = hale_stability(25.0, 0.25, n_elements_semispan=4, wake_panels=16, k=16, dt=0.025)
    dutch = next(m for m in fine if m.name == "Dutch roll")
    rows = [ln for ln in text.splitlines() if "->" in ln]
    line = next(ln for ln in rows if ln.strip().startswith("Dutch roll"))
    assert f"-> {dutch.eigenvalue.real:+10.5f} {dutch.eigenvalue.imag:+10.5f}j" in line


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["trim", "--elements-semispan", "-4"], r"--elements-semispan: must be >= 3, got -4"),
        (["wing", "--elements", "0"], r"--elements: must be >= 1, got 0"),
        (["simulate", "--time", "0"], r"--time: must be > 0, got 0"),
        (["simulate", "--time", "0.01", "--dt", "0.05"], r"shorter than one time step"),
        (["simulate", "--dt", "-1"], r"--dt: must be > 0"),
        (["trim", "--sigma", "nan"], r"--sigma: must be finite"),
        (["trim", "--pdih", "0.7"], r"--pdih: must lie in \[0, 0.5\]"),
        (["simulate", "--gust-front", "-5"], r"--gust-front: must be >= 0"),
        (["simulate", "--structure", "wobbly"], r"invalid choice: 'wobbly'"),
        (["--sigma", "3", "trim"], r"options go after the subcommand: write 'flexgym trim "),
        (["trim", "--bogus", "1"], r"unrecognized arguments: --bogus"),
        (["trim", "--dihedral-member", "stiff"], r"invalid choice: 'stiff'"),
        (["stability", "--pdih", "0.6"], r"--pdih: must lie in \[0, 0.5\]"),
        (["stability", "--wake-panels", "1"], r"--wake-panels: must be >= 2"),
        (["flutter", "--speeds", "30:20:1"], r"STOP must be >= START"),
        (["flutter", "--wing", "goland", "--sigma", "2"], r"--sigma: the Goland wing has no"),
        (["flutter", "--speeds", "30:30:1"], r"--speeds: need at least two speeds"),
        (["flutter", "--wing", "boeing"], r"invalid choice: 'boeing'"),
    ],
)
def test_bad_arguments(argv, match, capsys):
    assert main(argv) == 2
    err = _error_line(capsys)
    assert re.search(match, err), err


def test_unwritable_output_is_refused_before_the_run(tmp_path, capsys, monkeypatch):
    import flexgym.scenarios.hale as hale_scenario

    def no_trim(*args, **kwargs):
        raise AssertionError("the trim ran before the output folder was checked")

    # the name build_simulation calls (patching it in flexgym.aeroelastic.trim would not reach it)
    monkeypatch.setattr(hale_scenario, "trim_level_flight", no_trim)
    blocker = tmp_path / "a-file"
    blocker.write_text("")  # a folder cannot be made under a file, even by root
    assert main(["simulate", "--output", str(blocker / "out")]) == 2
    err = _error_line(capsys)
    assert re.search(r"output folder '.*a-file/out' is not writable: ", err), err


def test_failed_computation_is_one_line_exit_1(capsys):
    # 2 m/s is far below the HALE's minimum speed: the trim leaves its bounds (TrimError)
    assert main(["trim", *SMALL_HALE, "--speed", "2"]) == 1
    err = _error_line(capsys)
    assert err.startswith("flexgym: error: TrimError: no trim within bounds")


def test_console_exit_status_and_message():
    """The installed entry point (`python -m flexgym.cli`) exits non-zero with the line."""
    proc = subprocess.run(
        [sys.executable, "-m", "flexgym.cli", "trim", "--elements-semispan", "-4"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "flexgym trim: argument --elements-semispan: must be >= 3, got -4 (see 'flexgym trim -h')"
    )


def test_rollout_writes_csv_and_gif(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FLEXGYM_CACHE", str(tmp_path / "cache"))
    csv_file, gif = tmp_path / "roll.csv", tmp_path / "roll.gif"
    argv = [
        "rollout",
        "flexgym/RollRecovery-v0",
        "--structure",
        "rigid",
        "--elements-semispan",
        "4",
        "--max-steps",
        "12",
        "--policy",
        "random",
        "--csv",
        str(csv_file),
        "--gif",
        str(gif),
    ]
    assert main(argv) == 0
    rows = csv_file.read_text().splitlines()
    assert len(rows) == 13 and rows[0].startswith("step,time,reward,roll_deg")
    assert gif.read_bytes()[:6] == b"GIF89a"
    assert "12 steps" in capsys.readouterr().out


def test_rollout_flies_the_fidelity_it_is_given(tmp_path, capsys, monkeypatch):
    """``--aero reduced`` reaches the env: the episode is the one gym.make flies at that
    fidelity (reference: the same seed and zero policy flown here), and a nonlinear beam on the
    frozen lattice is refused by name before any trim."""
    import gymnasium as gym

    monkeypatch.setenv("FLEXGYM_CACHE", str(tmp_path / "cache"))
    csv_file = tmp_path / "roll.csv"
    argv = ["rollout", "flexgym/RollRecovery-v0", "--structure", "modal", "--aero", "reduced",
            "--elements-semispan", "4", "--max-steps", "5", "--csv", str(csv_file)]  # fmt: skip
    assert main(argv) == 0
    assert "aero reduced" in capsys.readouterr().out
    rows = np.loadtxt(csv_file, delimiter=",", skiprows=1)
    env = gym.make("flexgym/RollRecovery-v0", structure="modal", aero="reduced",
                   n_elements_semispan=4, max_episode_steps=5,
                   cache_dir=tmp_path / "cache")  # fmt: skip
    env.reset(seed=0)
    rewards = [env.step(np.zeros(3))[1] for _ in range(5)]
    np.testing.assert_allclose(rows[:, 2], rewards, rtol=1e-6)
    bad = ["rollout", "flexgym/RollRecovery-v0", "--structure", "nonlinear", "--aero", "linear",
           "--csv", str(csv_file)]  # fmt: skip
    assert main(bad) == 2
    assert "needs a modal structure" in _error_line(capsys)


def test_rollout_rejects_unknown_ids_and_policies(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FLEXGYM_CACHE", str(tmp_path / "cache"))
    assert main(["rollout", "flexgym/Nope-v0", "--csv", str(tmp_path / "a.csv")]) == 2
    assert "unknown env id 'flexgym/Nope-v0'" in capsys.readouterr().err
    argv = [
        "rollout",
        "flexgym/RollRecovery-v0",
        "--structure",
        "rigid",
        "--elements-semispan",
        "4",
        "--policy",
        "nowhere.zip",
        "--csv",
        str(tmp_path / "a.csv"),
    ]
    assert main(argv) == 1
    assert "policy must be 'zero', 'random' or a saved model file" in capsys.readouterr().err


def test_old_elements_option_still_works_with_a_warning():
    """``--elements`` on the HALE subcommands is the old name of ``--elements-semispan``."""
    from flexgym.cli import build_parser

    with pytest.warns(FutureWarning, match="--elements is renamed --elements-semispan"):
        args = build_parser().parse_args(["trim", "--elements", "6"])
    assert args.elements == 6
    assert build_parser().parse_args(["trim", "--elements-semispan", "6"]).elements == 6


def test_rollout_defaults_to_the_ids_fidelity(tmp_path, capsys, monkeypatch):
    """Without --aero, v1 flies its fast default (reduced) and v0 the nonlinear UVLM, as
    gym.make does for each id."""
    monkeypatch.setenv("FLEXGYM_CACHE", str(tmp_path / "cache"))
    csv_file = tmp_path / "roll.csv"
    base = ["--structure", "modal", "--elements-semispan", "4", "--max-steps", "2",
            "--csv", str(csv_file)]  # fmt: skip
    assert main(["rollout", "flexgym/BankTracking-v1", *base]) == 0
    assert "aero reduced" in capsys.readouterr().out
    assert main(["rollout", "flexgym/RollRecovery-v0", *base]) == 0
    assert "aero nonlinear" in capsys.readouterr().out


def test_stability_takes_the_wake_end(tmp_path, capsys):
    """``--wake-end finite`` reaches the trim and the system (reference: hale_stability with a
    finite wake, whose Dutch roll differs from the semi-infinite wake's); its choices are the
    solver's."""
    from flexgym.aero.uvlm import WAKE_ENDS
    from flexgym.cli import UsageError, build_parser
    from flexgym.scenarios.hale import hale_stability

    for end in WAKE_ENDS:
        assert build_parser().parse_args(["stability", "--wake-end", end]).wake_end == end
    assert build_parser().parse_args(["stability"]).wake_end == "semi-infinite"
    with pytest.raises(UsageError, match="invalid choice: 'none'"):
        build_parser().parse_args(["stability", "--wake-end", "none"])
    args = ["--sigma", "25", "--elements-semispan", "4", "--wake-panels", "8", "--dt", "0.05",
            "--eigenvalues", "16", "--wake-end", "finite"]  # fmt: skip
    assert main(["stability", *args, "--output", str(tmp_path / "st")]) == 0
    text = capsys.readouterr().out
    assert "8 wake rows (finite)" in text
    kw = dict(n_elements_semispan=4, wake_panels=8, k=16)
    _, finite = hale_stability(25.0, 0.25, wake_end="finite", **kw)
    _, semi = hale_stability(25.0, 0.25, **kw)
    dutch = [next(m for m in ms if m.name == "Dutch roll").eigenvalue for ms in (finite, semi)]
    assert abs(dutch[0] - dutch[1]) > 1e-4
    assert f"{dutch[0].real:11.5f} {dutch[0].imag:11.5f}" in text
