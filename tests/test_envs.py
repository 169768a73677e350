import functools

import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

from spinup_lite.envs import (
    OneEnv,
    UnknownEnvError,
    _sub_env,
    make_env,
    make_vector_env,
    resolve_env_id,
)


@pytest.mark.parametrize(
    "old, new",
    [
        ("LunarLander-v2", "LunarLander-v3"),
        ("Pendulum-v0", "Pendulum-v1"),
        ("FrozenLake-v0", "FrozenLake-v1"),
        ("BipedalWalker-v2", "BipedalWalker-v3"),
    ],
)
def test_lab_sheet_ids_map_to_current_ones_with_a_notice(old, new, capsys):
    assert resolve_env_id(old) == new
    notice = capsys.readouterr().err.strip().splitlines()
    assert len(notice) == 1 and old in notice[0] and new in notice[0]


def test_current_ids_pass_through_quietly(capsys):
    assert resolve_env_id("CartPole-v1") == "CartPole-v1"
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "typo, suggestion",
    [
        ("CartPol-v1", "CartPole-v1"),
        ("cartpole-v1", "CartPole-v1"),
        ("LunarLander-v9", "LunarLander-v3"),
    ],
)
def test_unknown_ids_list_the_closest_matches(typo, suggestion):
    with pytest.raises(UnknownEnvError, match="Did you mean") as err:
        resolve_env_id(typo)
    assert suggestion in str(err.value)


def test_continuous_actions_are_clipped_by_a_wrapper():
    env = make_env("Pendulum-v1")
    env.reset(seed=0)
    env.step(env.unwrapped.action_space.high * 100)  # no error: the wrapper clipped it
    assert isinstance(env.unwrapped.action_space, spaces.Box)


def same(ours, theirs, where):
    """Equal values, types and dtypes, through the dicts and object arrays of infos."""
    if isinstance(theirs, dict):
        assert set(ours) == set(theirs), where
        for key in theirs:
            same(ours[key], theirs[key], f"{where}[{key!r}]")
    elif isinstance(theirs, tuple):
        assert isinstance(ours, tuple) and len(ours) == len(theirs), where
        for i, (a, b) in enumerate(zip(ours, theirs)):
            same(a, b, f"{where}[{i}]")
    elif isinstance(theirs, np.ndarray) and theirs.dtype == object:
        assert ours.shape == theirs.shape, where
        for a, b in zip(ours, theirs):
            same(a, b, where)
    elif theirs is None:
        assert ours is None, where
    else:
        np.testing.assert_array_equal(ours, theirs, err_msg=where)
        assert np.asarray(ours).dtype == np.asarray(theirs).dtype, where


@pytest.mark.parametrize(
    "env_id, max_ep_len",
    [("CartPole-v1", 30), ("FrozenLake-v1", 1000), ("Pendulum-v1", 50), ("LunarLander-v3", 1000)],
)
def test_one_env_steps_exactly_as_gymnasiums_sync_vector_env(env_id, max_ep_len):
    make = functools.partial(_sub_env, env_id, max_ep_len)
    ours, theirs = OneEnv(make), SyncVectorEnv([make], autoreset_mode=AutoresetMode.SAME_STEP)
    assert ours.metadata["autoreset_mode"] == theirs.metadata["autoreset_mode"]
    for name in ("observation_space", "action_space", "single_observation_space"):
        assert getattr(ours, name) == getattr(theirs, name), name
    same(ours.reset(seed=[3]), theirs.reset(seed=[3]), "reset")
    theirs.action_space.seed(0)
    ends = 0
    for t in range(400):
        actions = theirs.action_space.sample()
        got, want = ours.step(actions), theirs.step(actions)
        same(got, want, f"step {t}")
        ends += bool(want[2][0] or want[3][0])
        if t == 200:  # a reset of the masked sub-env, as the end of an epoch does
            mask = np.array([True])
            same(
                ours.reset(options={"reset_mask": mask}),
                theirs.reset(options={"reset_mask": mask}),
                "mask",
            )
    assert ends >= 2  # episodes ended, and autoreset, along the way
    ours.close()
    theirs.close()


def test_vector_envs_are_sync_or_async_and_one_sync_env_is_the_fast_one():
    assert isinstance(make_vector_env("CartPole-v1"), OneEnv)
    assert isinstance(make_vector_env("CartPole-v1", 3), SyncVectorEnv)
    envs = make_vector_env("CartPole-v1", 2, "async")
    assert isinstance(envs, AsyncVectorEnv) and envs.num_envs == 2
    envs.close()
    with pytest.raises(ValueError, match="--vector must be one of sync, async"):
        make_vector_env("CartPole-v1", 2, "threads")


def test_max_ep_len_cuts_an_episode_as_a_time_limit_does():
    envs = make_vector_env("Pendulum-v1", 2, max_ep_len=7)  # Pendulum's own limit is 200
    envs.reset(seed=0)
    for t in range(7):
        _, _, terminated, truncated, infos = envs.step(envs.action_space.sample())
    assert truncated.all() and not terminated.any() and infos["_final_obs"].all()
