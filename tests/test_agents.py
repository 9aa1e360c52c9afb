"""Baseline agents (agents/): the training entry point, shipped policies, the roll LQR.

References: the training smoke test checks the files RL Zoo users expect and that the saved
model and normalizer load; the reproduction test replays two stored evaluation episodes of a
shipped policy and must match the metrics in agents/results exactly (same seeds, deterministic
policy, deterministic simulation); the LQR test compares against the same start flown open loop.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # agents/ is a top-level folder of the repository, not installed
    sys.path.insert(0, str(ROOT))

from agents.classical import GLA_ID, ROLL_ID  # noqa: E402
from agents.evaluate import make_env, run_episode  # noqa: E402
from agents.policies import TRAINED, RLPolicy, classical_policy, open_loop  # noqa: E402
from agents.study import RESULTS  # noqa: E402
from agents.train import train  # noqa: E402

SMOKE_YML = """
flexgym/RollRecovery-v0:
  n_envs: 1
  n_timesteps: 256
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 64
  n_epochs: 2
  policy_kwargs: "dict(net_arch=[16, 16])"
"""


def _native_conf(tmp_path: Path, **changes) -> Path:
    """A small PPO entry for RollRecovery-v1 through the native vector env (4 aircraft, 512
    steps, 16x16 networks), with ``changes`` over it, written as an RL-Zoo file."""
    import yaml

    entry = {"native_vec_env": True, "n_envs": 4, "n_timesteps": 512, "policy": "MlpPolicy",
             "normalize": "{'norm_obs': True, 'norm_reward': True}", "n_steps": 32,
             "batch_size": 64, "n_epochs": 2, "policy_kwargs": "dict(net_arch=[16, 16])",
             **changes}  # fmt: skip
    conf = tmp_path / "ppo.yml"
    conf.write_text(yaml.safe_dump({"flexgym/RollRecovery-v1": entry}))
    return conf


def test_training_through_the_native_vector_env(tmp_path):
    """native_vec_env: the n_envs aircraft step in one batched vector env (BatchedVecEnv +
    VecMonitor); the run writes the same artefacts, its monitor logs every sub-env's episodes
    with the task metrics, and the policy loads with its statistics."""
    conf = _native_conf(tmp_path)
    out = tmp_path / "run"
    cfg = train("ppo", "flexgym/RollRecovery-v1", out, seed=3, fidelity="modal-linear",
                hyperparams_file=conf, n_evaluations=1, eval_episodes=1,
                env_kwargs={"max_episode_steps": 40, "n_elements_semispan": 4})  # fmt: skip
    assert cfg["timesteps_done"] == 512
    lines = (out / "0.monitor.csv").read_text().splitlines()
    assert "is_success" in lines[1] and len(lines) - 2 >= 4 * 3  # 4 envs x 128 steps / 40
    policy = RLPolicy(out)
    assert policy.normalizer is not None and policy.normalizer.obs_rms.count > 1


def test_checkpoints_are_selected_on_the_same_validation_episodes(tmp_path):
    """The validation protocol: every evaluation flies the same episodes (seeds 10000 + k); with
    a frozen policy (learning rate 0, no normalization) every evaluation therefore scores the
    same returns, the best checkpoint is saved with its statistics in run/best, the config says
    which step it is, and RLPolicy flies it by default."""
    conf = _native_conf(tmp_path, normalize=False, n_epochs=1, learning_rate=0.0)
    out = tmp_path / "run"
    cfg = train("ppo", "flexgym/RollRecovery-v1", out, seed=3, fidelity="modal-linear",
                hyperparams_file=conf, n_evaluations=2, eval_episodes=3,
                env_kwargs={"max_episode_steps": 20, "n_elements_semispan": 4,
                            "difficulty": "easy"})  # fmt: skip
    results = np.load(out / "evaluations.npz")["results"]
    assert results.shape == (2, 3)
    np.testing.assert_array_equal(results[0], results[1])
    assert len(set(results[0])) == 3  # three different episodes, not one seed thrice
    val = cfg["validation"]
    assert val["seeds"] == [10_000, 10_002] and val["episodes"] == 3
    assert val["best_step"] == int(np.load(out / "evaluations.npz")["timesteps"][0])
    assert val["best_mean_return"] == pytest.approx(results[0].mean())
    assert (out / "best" / "best_model.zip").exists()
    assert RLPolicy(out).checkpoint == "best" and RLPolicy(out, "last").checkpoint == "last"


def test_training_smoke(tmp_path):
    """A few hundred PPO steps through agents.train write a loadable policy, its VecNormalize
    statistics, the exact config and a learning curve."""
    conf = tmp_path / "ppo.yml"
    conf.write_text(SMOKE_YML)
    out = tmp_path / "run"
    cfg = train(
        "ppo",
        ROLL_ID,
        out,
        seed=3,
        hyperparams_file=conf,
        n_evaluations=1,
        eval_episodes=1,
        env_kwargs={"max_episode_steps": 40},
    )
    assert cfg["timesteps_done"] == 256 and cfg["hyperparams"]["n_steps"] == 128
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "config.json",
        "learning_curve.csv",
        "learning_curve.png",
        "evaluations.npz",
        "0.monitor.csv",
    ):
        assert (out / name).exists(), name
    header = (out / "0.monitor.csv").read_text().splitlines()[1]
    assert "is_success" in header and "roll_deg" in header  # the task metrics are logged
    policy = RLPolicy(out)
    assert policy.normalizer is not None and policy.normalizer.obs_rms.count > 1
    env = gym.make(ROLL_ID, structure="modal", aero="linear")
    obs, _ = env.reset(seed=0)
    action = policy(obs)
    assert action.shape == (3,) and np.all(np.abs(action) <= 1.0)


def _stored_cell(task: str, controller: str) -> dict:
    path = RESULTS / "cells" / f"{task}__modal-linear__{controller}.json"
    if not path.exists():
        pytest.skip(f"{path.name} not shipped")
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    "task,controller",
    [
        ("roll", "ppo-modal-linear"),
        ("gla", "sac-modal-linear"),
        ("roll", "ppo-modal-reduced"),
        ("gla", "ppo-modal-reduced"),
    ],
)
def test_shipped_policy_reproduces_stored_metrics(task, controller, tmp_path):
    """Seed 0 of a shipped policy, flown on the first two stored evaluation seeds, reproduces
    the stored episode: length, termination, success and the recovery time exactly, the float
    metrics (return, effort, root moments, excursions) to 1e-3 relative.

    Why not bit-exact: on the machine type that flew them, a model built afresh (here, in
    ``tmp_path``) moved them in the last bits (at most 1e-14 relative). Across CPU types (AVX2
    and AVX-512: other SIMD reductions in the fastmath kernels, other BLAS kernels in the
    model's assembly and trim) the round-off grows over the 120-600 closed-loop steps; measured
    on the four policies of this test's kind: up to 7e-6 relative (AVX-512 replaying AVX2
    files, 2026-12-20) and up to 1.8e-4 (AVX2 replaying the AVX-512 files of the gust PPO: its
    pitch excursion, a small difference of angles, 0.17133 against 0.17136 deg, 2026-12-22).
    A real change moves them by more: the same policies sampled stochastically move the return
    alone by 1.2e-3 to 3e-2 relative (measured, 2026-12-22)."""
    cell = _stored_cell(task, controller)
    env_id = ROLL_ID if task == "roll" else GLA_ID
    policy = RLPolicy(TRAINED / env_id.replace("/", "-") / f"{controller}-seed0")
    env = make_env(env_id, "modal-linear", cache_dir=tmp_path)
    for stored in cell["runs"]["0"][:2]:
        got = run_episode(env, policy, stored["seed"])
        for key, value in stored.items():  # the keys the cell was flown with
            if key == "history":
                continue
            if isinstance(value, float) and key != "time_to_recover":
                assert got[key] == pytest.approx(value, rel=1e-3, abs=1e-6), key
            else:
                assert got[key] == value, (key, got[key], value)


def test_lqr_levels_the_wings():
    """The roll LQR (designed on the fast fidelity) brings a 10 deg bank below 1 deg within 3 s
    (it measured 0.39 deg), where the same start flown open loop is still banked by more than
    3 deg (it measured 3.95 deg: the dihedral rolls the aircraft back, but slowly and
    oscillating)."""
    env = gym.make(ROLL_ID, structure="modal", aero="linear", max_episode_steps=60)
    start = {"roll_deg": 10.0, "sideslip_deg": 0.0, "rates_deg": (0.0, 0.0, 0.0)}
    final = {}
    for name, policy in (("lqr", classical_policy(ROLL_ID)), ("open", open_loop())):
        obs, info = env.reset(seed=0, options=start)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(policy(obs))
            done = term or trunc
        assert info["termination"] is None
        final[name] = abs(info["roll_deg"])
    assert final["lqr"] < 1.0 and final["open"] > 3.0, final


def test_tuned_gust_feedback_signs():
    """The tuned load-alleviation law's structure (agents.classical.output_feedback): a root
    moment above trim (k_M > 0) moves both flaps trailing edge up (a < 0, the env's sign table),
    a nose-up pitch rate with k_q > 0 moves the elevator trailing edge up, other sensors are
    ignored."""
    from agents.classical import output_feedback

    obs = np.zeros(13)
    obs[[5, 6]] = 0.5  # both root moments 5 % of the trim moment above it
    np.testing.assert_allclose(output_feedback([1, 0, 0, 0, 0, 0])(obs), [-0.5, -0.5, 0.0])
    obs = np.zeros(13)
    obs[1] = 0.2  # pitch rate 2 deg/s nose up
    obs[[2, 9, 10, 11, 12]] = 1.0  # roll, airspeed and the previous action: not read
    np.testing.assert_allclose(output_feedback([0, 0, 0, 0, 1, 0])(obs), [0.0, 0.0, -0.2])


def test_tuned_gust_feedback_replays_its_design(tmp_path):
    """The shipped tuned law, flown on the four design gusts at the design fidelity with a model
    built afresh, reproduces the design's recorded mean peak reduction and meets its damping
    requirement (ringing at most half the open loop's). Tolerance 1e-7 relative: designed on an
    AVX-512 machine, replayed there to 1e-14 and on AVX2 to 9e-9 (0.73300801 against
    0.73300800, 2026-12-22; see test_shipped_policy_reproduces_stored_metrics); a change of
    one gain by 1 % moves it by 7e-6 (k_θ) to 1.1e-3 (k_n)."""
    from agents.classical import DESIGN_GUSTS, fly_gla, open_loop_law

    law = classical_policy(GLA_ID, "tuned-feedback")
    env = gym.make(GLA_ID, structure="modal", aero="linear", dt=0.05, action_repeat=1,
                   cache_dir=tmp_path)  # fmt: skip
    reductions, ringing = [], []
    for gust in DESIGN_GUSTS:
        peak0 = fly_gla(env, open_loop_law(), gust)["peak_root_bending_increment"]
        run = fly_gla(env, law, gust)
        reductions.append(1.0 - run["peak_root_bending_increment"] / peak0)
        ringing.append(run["late_increment"] / peak0)
    assert np.mean(reductions) == pytest.approx(law.info["mean_reduction"], rel=1e-7)
    assert max(ringing) <= law.info["ringing_limit"]
    # every design gust alleviated (measured: 0.40 for the 10 m gust, 0.80-0.87 for the longer
    # ones), on average far more than the root-moment law's 0.277 on the same gusts
    assert min(reductions) > 0.3 and np.mean(reductions) > 0.5, reductions


def test_demo_main_job(tmp_path, capsys):
    # the README's first command: the shipped policy, the LQR and the open loop from one start;
    # the LQR levels the wings first, the open loop last (docs/agents.md)
    from agents.demo import POLICY_LABEL, main

    runs = main(["--output", str(tmp_path / "demo.png")])
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    t = {name: r["time_to_recover"] for name, r in runs.items()}
    assert t["LQR"] < t[POLICY_LABEL] < t["open loop"]
    # the shipped policy recovers with less effort than the LQR (seed 1000: 0.0116 vs 0.0235)
    assert runs[POLICY_LABEL]["effort"] < runs["LQR"]["effort"]
    assert POLICY_LABEL in capsys.readouterr().out


def test_scale_out_on_a_two_worker_local_cluster(tmp_path):
    """Two evaluation cells fanned out over a 2-worker Dask LocalCluster (agents/scale_out.py)
    write the same episodes as the same cells flown in this process (reference: the serial
    evaluation; the simulation is deterministic across processes), each cell in its own file."""
    pytest.importorskip("distributed")
    from agents.evaluate import evaluate_cell
    from agents.scale_out import cluster, map_tasks

    members = {"-": open_loop()}
    calls = [
        (("roll", "modal-linear", name, members, 1), {"out_dir": tmp_path / "grid"})
        for name in ("open-loop", "open-loop-again")
    ]
    with cluster("local", workers=2) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        paths = map_tasks(client, evaluate_cell, calls, desc="cells")
    assert [p.name for p in paths] == [
        "roll__modal-linear__open-loop.json",
        "roll__modal-linear__open-loop-again.json",
    ]
    serial = evaluate_cell("roll", "modal-linear", "open-loop", members, 1, tmp_path / "serial")
    here = json.loads(serial.read_text())["runs"]["-"][0]
    for path in paths:
        there = json.loads(path.read_text())["runs"]["-"][0]
        assert there == here


def test_scale_out_rejects_bad_settings():
    pytest.importorskip("distributed")
    from agents.scale_out import cluster

    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        with cluster("local", workers=0):
            pass
    with pytest.raises(ValueError, match="scheduler must be 'local' or a scheduler address"):
        with cluster("", workers=2):
            pass


def test_a_cell_keeps_episodes_only_from_the_code_of_now(tmp_path, monkeypatch):
    """Each member of a cell names the commit that flew it; episodes flown by other code are flown
    again, not mixed in under the new stamp (reference: flexgym.provenance's commit of HEAD)."""
    from agents import evaluate
    from flexgym import provenance

    clean = {"git_commit": provenance.git_commit(evaluate.ROOT), "git_dirty": False}
    monkeypatch.setattr(provenance, "commit_stamp", lambda repo: dict(clean))
    members = {"-": open_loop()}
    path = evaluate.evaluate_cell("roll", "modal-linear", "open-loop", members, 1, tmp_path)
    cell = json.loads(path.read_text())
    assert cell["provenance"] == {"-": clean}
    flown = []
    monkeypatch.setattr(evaluate, "run_episode", lambda *a, **k: flown.append(a[2]) or {"x": 1})
    evaluate.evaluate_cell("roll", "modal-linear", "open-loop", members, 2, tmp_path)
    assert flown == [evaluate.EVAL_SEED + 1]  # the first episode is the same code's: kept
    cell["provenance"]["-"]["git_commit"] = "0" * 40  # flown by code this checkout does not know
    path.write_text(json.dumps(cell))
    flown.clear()
    evaluate.evaluate_cell("roll", "modal-linear", "open-loop", members, 2, tmp_path)
    assert flown == [evaluate.EVAL_SEED, evaluate.EVAL_SEED + 1]
    assert json.loads(path.read_text())["provenance"] == {"-": clean}
    flown.clear()  # a full cell of today's code: reused, unless asked to fly it again
    evaluate.evaluate_cell("roll", "modal-linear", "open-loop", members, 2, tmp_path)
    assert flown == []
    evaluate.evaluate_cell("roll", "modal-linear", "open-loop", members, 2, tmp_path, refly=True)
    assert flown == [evaluate.EVAL_SEED, evaluate.EVAL_SEED + 1]


def test_agents_import_outside_the_repository_root(tmp_path):
    """``pip install -e .`` installs the top-level agents/ folder with the project, so the
    baselines import from any working directory (they failed with ModuleNotFoundError)."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    code = "import agents.study; print(agents.study.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith(os.path.join("agents", "study.py"))


def test_the_evaluation_defaults_are_the_committed_cells():
    """``python -m agents.evaluate`` with its defaults flies what the committed (stamped) cells
    hold: the same episodes per member, so the docs' tables are what a rerun gives."""
    from agents.study import RESULTS, episodes_per_member

    checked = 0
    for path in sorted((RESULTS / "cells").glob("*.json")):
        cell = json.loads(path.read_text())
        if "provenance" not in cell:  # flown before stamps (UNSTAMPED.txt)
            continue
        rl = "-" not in cell["runs"]
        want = episodes_per_member(cell["fidelity"], rl)
        assert {len(eps) for eps in cell["runs"].values()} == {want}, path.name
        checked += 1
    assert checked >= 45


def test_the_batched_vec_env_is_what_sb3_sees_from_single_envs(tmp_path):
    """agents.vec_adapter.BatchedVecEnv over the native vector env against SB3's DummyVecEnv of
    the same single envs (reference: SB3's own same-step autoreset): observations, rewards,
    dones, terminal observations and TimeLimit.truncated agree step for step through
    departures and time limits."""
    import math

    import gymnasium as gym
    from flexgym.envs.base import FlightLimits
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.vec_adapter import BatchedVecEnv

    kw = dict(structure="modal", aero="linear", n_elements_semispan=4, cache_dir=tmp_path,
              max_episode_steps=12, limits=FlightLimits(bank=math.radians(15.0)))  # fmt: skip
    n = 3
    native = BatchedVecEnv(gym.make_vec(ROLL_ID, num_envs=n,
                                        vectorization_mode="vector_entry_point", **kw))  # fmt: skip
    dummy = DummyVecEnv([lambda: gym.make(ROLL_ID, **kw) for _ in range(n)])
    native.seed(7)
    dummy.seed(7)
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for k in range(30):
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        native.step_async(a)
        dummy.step_async(a)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = native.step_wait(), dummy.step_wait()
        np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6, err_msg=f"step {k}")
        np.testing.assert_allclose(r1, r2, rtol=1e-6, atol=1e-7, err_msg=f"step {k}")
        np.testing.assert_array_equal(d1, d2)
        for a1, a2 in zip(i1, i2, strict=True):
            assert ("terminal_observation" in a1) == ("terminal_observation" in a2)
            if "terminal_observation" in a2:
                np.testing.assert_allclose(a1["terminal_observation"], a2["terminal_observation"],
                                           rtol=1e-6, atol=1e-6)  # fmt: skip
                assert a1["TimeLimit.truncated"] == a2["TimeLimit.truncated"]
                ends["truncated" if a2["TimeLimit.truncated"] else "terminated"] += 1
            # every info key the single env gives, with its value (the native env hands over
            # the sub-envs' own dicts)
            assert set(a1) == set(a2), (k, set(a1) ^ set(a2))
            for key in set(a2) - {"terminal_observation"}:
                assert str(a1[key]) == str(a2[key]), (k, key, a1[key], a2[key])
    assert ends["terminated"] > 0 and ends["truncated"] > 0, ends


def test_a_frame_stacked_policy_flies_as_it_was_validated(tmp_path):
    """frame_stack (RL Zoo's key): VecFrameStack over the normalized observations in training
    and validation. RLPolicy rebuilds the same stack (zeros before an episode's first
    observation, newest last) from raw observations, one memory per episode flown side by side
    (batch_eval.per_episode): its actions equal the SB3 model's on SB3's own wrapper chain step
    for step, through an episode's end and the auto-reset; and run_episode resets the memory,
    so flying an episode twice gives the same return."""
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    from agents.batch_eval import per_episode
    from agents.train import make_vec

    conf = _native_conf(tmp_path, frame_stack=3, n_timesteps=256,
                        policy_kwargs="dict(net_arch=[16, 16], log_std_init=-1.0)")
    out = tmp_path / "run"
    kwargs = {"max_episode_steps": 12, "n_elements_semispan": 4, "difficulty": "easy"}
    cfg = train("ppo", "flexgym/RollRecovery-v1", out, seed=5, fidelity="modal-linear",
                hyperparams_file=conf, n_evaluations=1, eval_episodes=3,
                env_kwargs=kwargs)  # fmt: skip
    policy = RLPolicy(out)
    assert policy.frame_stack == 3 and policy.checkpoint == "best"
    assert policy.model.observation_space.shape == (3 * 13,)

    venv = make_vec("flexgym/RollRecovery-v1", 3, 10_000, cfg["env_kwargs"], [], None,
                    {"norm_obs": True}, training=False, native=True, frame_stack=3)  # fmt: skip
    norm = unwrap_vec_normalize(venv)
    norm.obs_rms = policy.normalizer.obs_rms
    stacked = venv.reset()
    rows = per_episode(policy, 3)
    ended = 0
    for _ in range(20):  # past the 12-step episodes' ends
        raw = norm.get_original_obs()
        ours = np.stack([row(o) for row, o in zip(rows, raw)])
        theirs = policy.model.predict(stacked, deterministic=True)[0]  # float32, batched
        np.testing.assert_allclose(ours, theirs, rtol=1e-5, atol=1e-8)
        stacked, _, dones, _ = venv.step(ours)
        for row, done in zip(rows, dones):
            if done:
                row.reset()
        ended += int(dones.sum())
    assert ended == 3
    venv.close()

    env = gym.make("flexgym/RollRecovery-v1", **cfg["env_kwargs"])
    first, again = (run_episode(env, policy, 10_001) for _ in range(2))
    assert first["return"] > 0 and first["return"] == again["return"]
    obs, _ = env.reset(seed=10_001)  # without a reset the memory holds the last episode
    remembered = policy(obs)
    policy.reset()
    assert not np.array_equal(remembered, policy(obs))


def test_every_committed_hyperparameter_entry_parses():
    """Every entry of every RL-Zoo file under agents/hyperparams names a registered task and
    parses (what agents.train would do before building anything): a typo in a shipped config
    fails here, not hours into a training queue."""
    import gymnasium as gym
    import yaml

    from agents.train import HYPERPARAMS, parse_hyperparams

    files = sorted(HYPERPARAMS.rglob("*.yml"))
    assert len(files) >= 8
    for path in files:
        for env_id, raw in yaml.safe_load(path.read_text()).items():
            assert env_id in gym.registry, (path, env_id)
            hp = parse_hyperparams(dict(raw))
            assert hp["n_timesteps"] > 0 and hp["n_envs"] >= 1, (path, env_id)
            if hp["native_vec_env"] and hp["env_kwargs"].get("randomize"):
                assert hp["n_envs"] % 9 == 0, (path, env_id)  # every aircraft flown equally
