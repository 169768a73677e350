"""A student's whole session, in small: train, watch, plot; and a two-process run."""

import json
import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from spinup_lite.actor_critic import MLPActorCritic
from spinup_lite.algos import LABS, get_lab, train
from spinup_lite.checkpoint import load_actor_critic
from spinup_lite.impl import load_impl
from spinup_lite.plot import read_progress

from .helpers import ROOT, TINY, run_script

PPO_COLUMNS = [
    "Epoch",
    "AverageEpRet",
    "StdEpRet",
    "MaxEpRet",
    "MinEpRet",
    "EpLen",
    "AverageVVals",
    "StdVVals",
    "MaxVVals",
    "MinVVals",
    "TotalEnvInteracts",
    "LossPi",
    "LossV",
    "DeltaLossPi",
    "DeltaLossV",
    "Entropy",
    "KL",
    "ClipFrac",
    "StopIter",
    "Time",
]
VPG_COLUMNS = [c for c in PPO_COLUMNS if c not in ("ClipFrac", "StopIter")]


def test_train_test_and_plot_with_the_reference(workdir):
    for algo in ("ppo", "vpg"):
        out = run_script(
            ROOT / "train.py",
            "--env",
            "CartPole-v1",
            "--algo",
            algo,
            "--exp_name",
            f"e2e_{algo}",
            "--impl",
            "solutions",
            *TINY,
            cwd=workdir,
            check=0,
        ).stdout
        assert "TotalEnvInteracts" in out and "Done. Everything is in" in out
        run = workdir / "data" / f"e2e_{algo}" / f"e2e_{algo}_s0"
        table = read_progress(run / "progress.txt")
        assert list(table) == (PPO_COLUMNS if algo == "ppo" else VPG_COLUMNS)
        np.testing.assert_array_equal(table["TotalEnvInteracts"], [400, 800])
        config = json.loads((run / "config.json").read_text())
        assert config["env_id"] == "CartPole-v1" and config["steps_per_epoch"] == 400
        # Relative to where it ran, as a run committed to results/ must be (no machine's path).
        assert config["output_dir"] == f"data/e2e_{algo}/e2e_{algo}_s0"
        assert (run / "model.pt").is_file() and (run / "learning_curve.png").is_file()

    out = run_script(
        ROOT / "test.py",
        "--exp_name",
        "e2e_ppo",
        "--episodes",
        "3",
        "--deterministic",
        cwd=workdir,
        check=0,
    ).stdout
    assert out.count("\nEpisode ") == 3 and "±" in out
    assert "the policy that collected epoch 1, whose AverageEpRet in progress.txt was" in out

    out = run_script(
        "-m",
        "spinup_lite.plot",
        "data/e2e_ppo",
        "data/e2e_vpg",
        "--smooth",
        "2",
        cwd=workdir,
        check=0,
    ).stdout
    png = out.strip().removeprefix("Saved ")
    assert png.endswith(".png") and (workdir / png).is_file()
    result = run_script(
        "-m", "spinup_lite.plot", "data/e2e_ppo", "--value", "NoSuchColumn", cwd=workdir, check=1
    )
    assert "no column 'NoSuchColumn'" in result.stderr


def test_video_recording(workdir):
    run_script(
        ROOT / "train.py",
        "--env",
        "CartPole-v1",
        "--algo",
        "vpg",
        "--exp_name",
        "vid",
        "--impl",
        "solutions",
        "--no_plot",
        *TINY,
        cwd=workdir,
        check=0,
    )
    out = run_script(
        ROOT / "test.py", "--exp_name", "vid", "--episodes", "1", "--video", cwd=workdir, check=0
    ).stdout
    videos = list((workdir / "data" / "vid" / "vid_s0" / "videos").glob("*.mp4"))
    assert videos and "Videos in" in out


def tiny_run(algo, env_id="CartPole-v1", seed=0, **kwargs):
    settings = dict(steps_per_epoch=300, epochs=2, train_v_iters=3, quiet=True, seed=seed)
    if "train_pi_iters" in get_lab(algo).setting_fields():
        settings["train_pi_iters"] = 3
    if get_lab(algo).num_envs > 1:  # A2C's 8 envs: 300 steps would not divide among them
        settings["num_envs"] = 2
    if "n_steps" in get_lab(algo).setting_fields():  # nor would ACKTR's rollouts of 20
        settings["n_steps"] = 5
    # ppo_mb's 32 minibatches would not divide 300 steps either
    if "num_minibatches" in get_lab(algo).setting_fields():
        settings["num_minibatches"] = 4
    return train(get_lab(algo), load_impl(algo, "solutions"), env_id, **{**settings, **kwargs})


def without_time(rows):
    return [{k: v for k, v in row.items() if k != "Time"} for row in rows]


@pytest.mark.parametrize("algo", sorted(LABS))
def test_same_seed_same_numbers(algo):
    first, second = tiny_run(algo), tiny_run(algo)
    assert without_time(first) == without_time(second)
    assert without_time(tiny_run(algo, seed=1)) != without_time(first)


@pytest.mark.parametrize(
    "env_id",
    ["Pendulum-v1", "FrozenLake-v1", "LunarLander-v3", "MountainCarContinuous-v0", "Acrobot-v1"],
)
def test_every_space_in_the_lab_sheet_trains(env_id):
    rows = tiny_run("ppo", env_id)
    assert len(rows) == 2 and np.isfinite(rows[-1]["LossV"])


def test_model_pt_is_the_policy_the_last_row_measured(tmp_path):
    # One epoch: the policy that collected it is the initial one, seeded; the update
    # after it must not be what model.pt holds, or test.py would contradict the table.
    rows = tiny_run("ppo", epochs=1, output_dir=str(tmp_path))
    ac, ckpt = load_actor_critic(str(tmp_path / "model.pt"))
    assert ckpt["epoch"] == 0 and ckpt["AverageEpRet"] == rows[-1]["AverageEpRet"]
    env = gym.make("CartPole-v1")
    torch.manual_seed(0)
    initial = MLPActorCritic(env.observation_space, env.action_space, (32, 32))
    for name, tensor in initial.state_dict().items():
        torch.testing.assert_close(ac.state_dict()[name], tensor)


def test_an_epoch_too_short_for_any_episode_does_not_crash():
    rows = tiny_run("vpg", "Pendulum-v1", steps_per_epoch=50)  # Pendulum episodes are 200 steps
    assert all(np.isnan(r["AverageEpRet"]) for r in rows)
    assert all(np.isfinite(r["AverageVVals"]) for r in rows)


@pytest.mark.mpi
@pytest.mark.parametrize("num_envs", [1, 2])
def test_two_processes_share_an_epoch(workdir, num_envs):
    run_script(
        ROOT / "train.py",
        "--env",
        "CartPole-v1",
        "--algo",
        "ppo",
        "--exp_name",
        "mpi",
        "--impl",
        "solutions",
        "--cpu",
        "2",
        "--num_envs",
        str(num_envs),
        "--no_plot",
        *TINY,
        cwd=workdir,
        check=0,
    )
    run = workdir / "data" / "mpi" / "mpi_s0"
    table = read_progress(run / "progress.txt")
    np.testing.assert_array_equal(table["TotalEnvInteracts"], [400, 800])  # 200 per process
    config = json.loads((run / "config.json").read_text())
    assert (config["num_procs"], config["num_envs"]) == (2, num_envs)
    assert np.isfinite(table["AverageEpRet"]).all()


def readme_env_ids() -> list[str]:
    """Every current Gymnasium id that README.md names (the old ids it maps are left out)."""
    ids = set(re.findall(r"\b[A-Z][A-Za-z0-9]+-v\d+\b", (ROOT / "README.md").read_text()))
    return sorted(i for i in ids if i in gym.envs.registry)


def test_the_readme_names_the_envs_it_advertises():
    ids = readme_env_ids()
    assert {"CartPole-v1", "FrozenLake-v1", "BipedalWalker-v3", "MountainCar-v0"} <= set(ids)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", readme_env_ids())
def test_every_env_the_readme_names_trains_tests_and_records_video(env_id, workdir):
    run_script(
        ROOT / "train.py", "--env", env_id, "--algo", "ppo", "--exp_name", "env",
        "--impl", "solutions", "--no_plot", "--epochs", "1", "--steps_per_epoch", "200",
        "--train_pi_iters", "2", "--train_v_iters", "2", "--max_ep_len", "200",
        cwd=workdir, check=0,
    )  # fmt: skip
    # test.py cuts its episodes where training did (max_ep_len, kept in model.pt): a
    # 200-frame video, not HalfCheetah's 1000 frames rendered in software (two minutes).
    out = run_script(
        ROOT / "test.py", "--exp_name", "env", "--episodes", "1", "--video", cwd=workdir, check=0
    ).stdout
    assert "Episode 0" in out and list((workdir / "data/env/env_s0/videos").glob("*.mp4"))
