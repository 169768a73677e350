"""Pixels: CarRacing's preprocessing stack, the CNN actor-critic, the Beta head, and a
training run from frames that test.py replays with the same stack."""

import json
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from torch.distributions import Beta, kl_divergence

from spinup_lite.actor_critic import MLPActorCritic, NatureCNN, ScaledBeta
from spinup_lite.buffer import GAEBuffer
from spinup_lite.checkpoint import load_actor_critic, policy_env, save_checkpoint
from spinup_lite.envs import make_env
from spinup_lite.numpy_policy import has_numpy_version
from spinup_lite.pixels import apply_stack, frames_per_action, preprocessing
from spinup_lite.spaces import UnsupportedSpaceError

from .helpers import ROOT, run_script

CAR = "CarRacing-v3"
CAR_ACTIONS = spaces.Box(np.array([-1, 0, 0], np.float32), np.ones(3, np.float32))


def image(shape, dtype=np.uint8):
    return spaces.Box(0, 255, shape, dtype)


def test_carracings_stack_gives_four_84_by_84_grayscale_frames_channels_last():
    env = make_env(CAR, wrappers=preprocessing(CAR))
    assert env.observation_space.shape == (84, 84, 4)
    assert env.observation_space.dtype == np.uint8
    first, _ = env.reset(seed=3)
    # An episode's first stack repeats its first frame (FrameStackObservation's padding)...
    assert all(np.array_equal(first[..., 0], first[..., k]) for k in range(4))
    obs, *_ = env.step(np.array([0.0, 1.0, 0.0], np.float32))
    # ...and each step shifts the stack by one frame, the newest last.
    assert np.array_equal(obs[..., :3], first[..., 1:])
    env.close()


def test_the_stack_crops_skips_and_repeats_as_it_says():
    raw = gym.make(CAR)
    raw_obs, _ = raw.reset(seed=5)
    for _ in range(50):  # the skipped zoom-in
        raw_obs, *_ = raw.step(np.zeros(3, np.float32))
    wrapped = apply_stack(gym.make(CAR), preprocessing(CAR)[:3])  # skip, crop, grayscale
    obs, _ = wrapped.reset(seed=5)
    gray = np.sum(raw_obs[:84, 6:90] * np.array([0.2125, 0.7154, 0.0721]), axis=-1).astype(np.uint8)
    assert np.array_equal(obs, gray)  # GrayscaleObservation's weights, on the cropped frame
    assert frames_per_action(preprocessing(CAR)) == 4
    assert frames_per_action(preprocessing(CAR, preprocess=False)) == 1


def test_an_unknown_preprocessing_step_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown preprocessing step 'blur'.*grayscale"):
        apply_stack(gym.make(CAR), [["blur", {}]])


@pytest.mark.parametrize(
    ("space", "says"),
    [
        (image((4, 84, 84)), "looks channels-first"),
        (image((84, 84)), "one channel without its channel axis"),
        (image((4, 84, 84, 1)), "a stack of images"),
        (image((84, 84, 3), np.float32), "takes uint8 pixels"),
        (image((24, 24, 3)), "smaller than the CNN's smallest, 36 × 36"),
        (spaces.Dict({"a": spaces.Discrete(2)}), "is not supported"),
        (spaces.Box(-1, 1, (3, 4)), "neither a vector nor an image"),
    ],
)
def test_observations_the_cnn_cant_take_are_refused_with_the_reason(space, says):
    with pytest.raises(UnsupportedSpaceError, match=says):
        MLPActorCritic(space, CAR_ACTIONS)


def test_the_cnn_takes_raw_colour_frames_and_stacked_grayscale_ones():
    for shape in ((96, 96, 3), (84, 84, 4)):
        ac = MLPActorCritic(image(shape), CAR_ACTIONS, (16,))
        obs = torch.randint(0, 256, (5, *shape), dtype=torch.uint8)
        pi, logp = ac.pi(obs, torch.zeros(5, 3))
        assert pi.mean.shape == (5, 3) and logp.shape == (5,) and ac.v(obs).shape == (5,)
        assert ac.v(obs[0]).shape == ()  # one image, no batch axis
        assert not has_numpy_version(ac)  # acting goes through torch (TorchActing)
    # uint8 pixels and the same values as floats are one input: the scaling is inside.
    cnn = NatureCNN((84, 84, 4))
    frames = torch.randint(0, 256, (2, 84, 84, 4), dtype=torch.uint8)
    assert torch.equal(cnn(frames), cnn(frames.float()))


@pytest.mark.parametrize("critic_trains_torso", [False, True])
def test_the_torso_is_the_actors_and_the_critic_trains_it_only_with_one_loss(critic_trains_torso):
    ac = MLPActorCritic(
        image((84, 84, 4)), CAR_ACTIONS, (16,), critic_trains_torso=critic_trains_torso
    )
    torso = set(map(id, ac.pi.net.torso.parameters()))
    assert torso <= set(map(id, ac.pi.parameters()))  # the policy's optimiser steps it
    assert not torso & set(map(id, ac.v.parameters()))  # a critic's optimiser never does
    assert sum(1 for k in ac.state_dict() if ".torso." in k) == len(torso)  # saved once
    ac.v(torch.randint(0, 256, (3, 84, 84, 4), dtype=torch.uint8)).sum().backward()
    reached = [p.grad is not None for p in ac.pi.net.torso.parameters()]
    assert all(reached) if critic_trains_torso else not any(reached)


def test_the_beta_head_samples_within_the_bounds_with_a_scaled_density():
    low, high = torch.tensor([-1.0, 0.0, 0.0]), torch.tensor([1.0, 1.0, 1.0])
    a, b = torch.tensor([[2.0, 1.5, 3.0]]), torch.tensor([[2.5, 1.0, 1.2]])
    pi = ScaledBeta(a, b, low, high)
    x = pi.sample((2000,))
    assert bool(((x >= low) & (x <= high)).all())
    act = torch.tensor([[0.3, 0.2, 0.9]])
    unit = (act - low) / (high - low)
    expected = Beta(a, b).log_prob(unit) - torch.log(high - low)
    assert torch.allclose(pi.log_prob(act), expected)
    assert torch.allclose(pi.entropy(), Beta(a, b).entropy() + torch.log(high - low))
    assert torch.allclose(pi.mean, low + (high - low) * a / (a + b))
    other = ScaledBeta(b, a, low, high)
    assert torch.allclose(kl_divergence(pi, other), kl_divergence(Beta(a, b), Beta(b, a)))
    with pytest.raises(UnsupportedSpaceError, match="head for Box actions"):
        MLPActorCritic(spaces.Box(-1, 1, (4,)), spaces.Discrete(3), dist="beta")


def test_the_buffer_keeps_frames_as_uint8():
    buf = GAEBuffer((84, 84, 4), (3,), 4, 0.99, 0.95)
    frame = np.full((84, 84, 4), 200, np.uint8)
    for _ in range(4):
        buf.store(frame, np.zeros(3), 1.0, 0.0, 0.0)
    buf.finish_path(0.0)
    assert buf.obs.dtype == np.float32  # the default: vectors
    buf = GAEBuffer((84, 84, 4), (3,), 4, 0.99, 0.95, obs_dtype=np.uint8)
    for _ in range(4):
        buf.store(frame, np.zeros(3), 1.0, 0.0, 0.0)
    buf.finish_path(0.0)
    data = buf.get_gae()
    assert data["obs"].dtype == torch.uint8 and int(data["obs"].max()) == 200
    assert data["adv"].dtype == torch.float32


def test_the_stack_goes_through_model_pt_and_replays_the_same_observations(tmp_path):
    stack = preprocessing(CAR)
    env = make_env(CAR, wrappers=stack)
    ac = MLPActorCritic(env.observation_space, CAR_ACTIONS, (16,), dist="beta")
    path = str(tmp_path / "model.pt")
    spaces_of = SimpleNamespace(observation_space=env.observation_space, action_space=CAR_ACTIONS)
    save_checkpoint(
        path, ac, {"hidden_sizes": [16], "dist": "beta"}, spaces_of, env_id=CAR, wrappers=stack
    )
    loaded, ckpt = load_actor_critic(path)
    assert ckpt["wrappers"] == stack
    assert ckpt["observation_space"]["low"] == 0.0  # one number, not 28 224 of them
    replay = policy_env(ckpt)
    assert replay.observation_space == env.observation_space
    obs, _ = env.reset(seed=7)
    again, _ = replay.reset(seed=7)
    for _ in range(3):
        assert np.array_equal(obs, again)
        action = loaded.act(obs, deterministic=True)
        obs, *_ = env.step(action)
        again, *_ = replay.step(action)
    with torch.no_grad():
        frames = torch.as_tensor(obs[None])
        assert torch.equal(loaded.pi.distribution(frames).mean, ac.pi.distribution(frames).mean)


def test_ppo_mb_trains_from_pixels_and_test_py_replays_it_on_video(workdir):
    """The student's lab, unchanged, on CarRacing's frames: 2 epochs of 256 steps."""
    run_script(
        ROOT / "train.py", "--env", CAR, "--algo", "ppo_mb", "--exp_name", "car",
        "--impl", "solutions", "--epochs", "2", "--steps_per_epoch", "256",
        "--num_minibatches", "4", "--dist", "beta", "--no_plot",
        cwd=workdir, check=0, timeout=600,
    )  # fmt: skip
    run = workdir / "data" / "car" / "car_s0"
    config = json.loads((run / "config.json").read_text())
    assert config["wrappers"] == preprocessing(CAR) and config["norm_obs"] is False
    assert len((run / "progress.txt").read_text().splitlines()) == 3
    out = run_script(
        ROOT / "test.py", "--exp_name", "car", "--episodes", "1", "--video",
        cwd=workdir, check=0, timeout=600,
    ).stdout  # fmt: skip
    assert "Episode 0" in out and list((run / "videos").glob("*.mp4"))


def test_lesson_10_ppo_and_raw_frames_train_too(workdir):
    """ppo (two optimisers: the torso is the policy's) on CarRacing's raw colour frames."""
    run_script(
        ROOT / "train.py", "--env", CAR, "--algo", "ppo", "--exp_name", "raw",
        "--impl", "solutions", "--epochs", "1", "--steps_per_epoch", "64", "--max_ep_len", "64",
        "--train_pi_iters", "2", "--train_v_iters", "2", "--no-preprocess", "--no_plot",
        cwd=workdir, check=0, timeout=600,
    )  # fmt: skip
    config = json.loads((workdir / "data/raw/raw_s0/config.json").read_text())
    assert config["wrappers"] == [] and config["preprocess"] is False
    ckpt = torch.load(workdir / "data/raw/raw_s0/model.pt", weights_only=True)
    assert ckpt["observation_space"]["shape"] == [96, 96, 3]
    assert ckpt["ac_kwargs"]["critic_trains_torso"] is False


@pytest.mark.parametrize(
    ("flags", "says"),
    [
        (["--env", CAR, "--algo", "acktr"], "the acktr lab does not train on images"),
        (["--env", "CartPole-v1", "--algo", "ppo", "--dist", "beta"], "a head for Box actions"),
    ],
)
def test_train_py_refuses_a_network_it_cant_build_before_writing_anything(flags, says, workdir):
    result = run_script(
        ROOT / "train.py", *flags, "--exp_name", "x", "--impl", "solutions", cwd=workdir, check=1
    )
    assert says in result.stderr and "Traceback" not in result.stderr
    assert not (workdir / "data").exists()


def test_the_committed_carracing_report_is_what_its_runs_give():
    from benchmarks.carracing import OUT, report_text, runs, summarise

    summaries = [summarise(run) for run in runs()]
    assert summaries, "results/carracing/runs holds no run"
    assert (OUT / "README.md").read_text() == report_text(summaries)
    assert max(s["frames"] for s in summaries) >= 500_000
    for s in summaries:
        assert (OUT / f"{s['dist']}.mp4").is_file(), f"{s['dist']} run's video"
    # What README.md quotes of each head's run (its lines joined: the words may wrap).
    readme = " ".join((ROOT / "README.md").read_text().split())
    for s in summaries:
        assert f"{s['frames']:,} frames" in readme
        assert f"`--dist {s['dist']}`, {s['wall_minutes']:.0f} minutes" in readme
        assert f"**{s['final_return']:.1f}**" in readme
    heads = {s["dist"]: s["final_return"] for s in summaries}
    assert "the clipped Gaussian, the default, learns much faster" in readme
    assert heads["gaussian"] > 2 * heads["beta"]


def test_train_itself_refuses_images_for_a_lab_without_them_before_writing(tmp_path):
    from spinup_lite.algos import get_lab, train
    from spinup_lite.impl import load_impl

    out = tmp_path / "run"
    with pytest.raises(UnsupportedSpaceError, match="the acktr lab does not train on images"):
        train(get_lab("acktr"), load_impl("acktr", "solutions"), CAR, output_dir=str(out))
    assert not out.exists()
