"""The rollout ends paths the Gymnasium way: 0 after `terminated`, V(s) after a cut, in
every sub-env of a vector env."""

import functools

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from spinup_lite.algos import get_lab, train
from spinup_lite.algos.common import collect_experience, start_episodes, start_run, stop_episodes
from spinup_lite.envs import _sub_env, sub_env_seeds
from spinup_lite.impl import load_impl

GAMMA, VALUE = 0.5, 4.0


class Corridor(gym.Env):
    """Reward 1 a step; after 3 steps the episode terminates or is truncated."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, ending="terminated", render_mode=None):
        self.ending, self.t = ending, 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        over = self.t == 3
        return (
            np.zeros(1, np.float32),
            1.0,
            over and self.ending == "terminated",
            over and self.ending == "truncated",
            {},
        )


gym.register("CorridorTerminated-v0", entry_point=Corridor, kwargs={"ending": "terminated"})
gym.register("CorridorTruncated-v0", entry_point=Corridor, kwargs={"ending": "truncated"})


def rollout(env_id, steps, max_ep_len=1000, num_envs=1):
    config = dict(
        env_id=env_id,
        seed=0,
        hidden_sizes=[4],
        activation="tanh",
        steps_per_epoch=steps,
        gamma=GAMMA,
        lam=1.0,
        output_dir=None,
        quiet=True,
        max_ep_len=max_ep_len,
        num_envs=num_envs,
        vector="sync",
    )
    run = start_run(config)
    with torch.no_grad():  # a critic that says V(s) = 4 everywhere
        last = run.ac.v.v_net.layers[-1]
        last.weight.zero_()
        last.bias.fill_(VALUE)
    start_episodes(run)
    collect_experience(run)
    return run


@pytest.mark.parametrize(
    "env_id, bootstrap", [("CorridorTerminated-v0", 0.0), ("CorridorTruncated-v0", VALUE)]
)
def test_episode_end(env_id, bootstrap):
    run = rollout(env_id, steps=6)
    expected_last = 1 + GAMMA * bootstrap
    ret = run.buf.ret[:, 0]  # [T, N] with one sub-env
    np.testing.assert_allclose(ret[[2, 5]], expected_last, rtol=1e-6)
    np.testing.assert_allclose(ret[0], 1 + GAMMA + GAMMA**2 * expected_last, rtol=1e-6)
    assert run.logger.epoch_dict["EpRet"] == [3.0, 3.0]
    assert run.logger.epoch_dict["EpLen"] == [3.0, 3.0]


def test_max_ep_len_and_epoch_end_bootstrap_but_only_max_ep_len_counts_as_an_episode():
    run = rollout("CorridorTerminated-v0", steps=3, max_ep_len=2)
    # steps 0-1: cut by max_ep_len (bootstrap); step 2: cut by the end of the epoch (bootstrap)
    np.testing.assert_allclose(
        run.buf.ret[:, 0],
        [1 + GAMMA * (1 + GAMMA * VALUE), 1 + GAMMA * VALUE, 1 + GAMMA * VALUE],
        rtol=1e-6,
    )
    assert run.logger.epoch_dict["EpLen"] == [2.0]


class Clock(gym.Env):
    """Observes its own step count, (t / 10, 1); reward 1 a step. It terminates after
    ``terminate_at`` steps if that is given; its registration may add a time limit."""

    observation_space = gym.spaces.Box(-10, 10, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, terminate_at=None, render_mode=None):
        self.terminate_at, self.t = terminate_at, 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        return np.array([self.t / 10, 1.0], np.float32)

    def step(self, action):
        self.t += 1
        return self._obs(), 1.0, self.t == self.terminate_at, False, {}


gym.register("ClockForever-v0", entry_point=Clock)
gym.register("ClockTerminates-v0", entry_point=Clock, kwargs={"terminate_at": 3})
gym.register("ClockTimeLimit-v0", entry_point=Clock, max_episode_steps=4)

# Four sub-envs, 7 steps each, max_ep_len 5. Each way a path can end happens in a
# sub-env other than the first, and every path's end is listed, as
# (sub-env, first step, last step, how it ends, the clock at its last observation):
# "terminated" bootstraps 0, the others V((clock / 10, 1)).
SUB_ENVS = ["ClockForever-v0", "ClockTerminates-v0", "ClockTimeLimit-v0", "ClockForever-v0"]
PATHS = [
    (0, 0, 4, "max_ep_len", 5),
    (0, 5, 6, "epoch end", 2),
    (1, 0, 2, "terminated", 3),
    (1, 3, 5, "terminated", 3),
    (1, 6, 6, "epoch end", 1),
    (2, 0, 3, "time limit", 4),
    (2, 4, 6, "epoch end", 3),
    (3, 0, 4, "max_ep_len", 5),
    (3, 5, 6, "epoch end", 2),
]


def mixed_rollout():
    """One epoch of a run whose four sub-envs end their episodes differently."""
    config = dict(
        env_id="ClockForever-v0",
        seed=0,
        hidden_sizes=[8],
        activation="tanh",
        steps_per_epoch=28,
        gamma=GAMMA,
        lam=1.0,
        output_dir=None,
        quiet=True,
        max_ep_len=5,
        num_envs=4,
        vector="sync",
    )
    run = start_run(config)
    mixed = SyncVectorEnv(
        [functools.partial(_sub_env, env_id, 5) for env_id in SUB_ENVS],
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    # The same kind of vector env as the run's own, with other sub-envs in it.
    assert mixed.metadata["autoreset_mode"] == run.env.metadata["autoreset_mode"]
    run.env.close()
    run.env = mixed
    start_episodes(run)
    collect_experience(run)
    return run


def test_every_way_a_path_ends_bootstraps_right_in_every_sub_env():
    run = mixed_rollout()
    critic = run.ac.v

    def value(clock):
        with torch.no_grad():
            return critic(torch.tensor([[clock / 10, 1.0]])).item()

    # The critic is random, so a path that bootstrapped from the wrong observation (the
    # reset one, which an autoreset puts in its place) would show.
    assert abs(value(5) - value(0)) > 1e-3 and abs(value(4) - value(0)) > 1e-3
    for env, first, last, ending, clock in PATHS:
        after = 0.0 if ending == "terminated" else value(clock)
        steps = np.arange(first, last + 1)
        expected = [
            sum(GAMMA**k for k in range(last - t + 1)) + GAMMA ** (last - t + 1) * after
            for t in steps
        ]
        np.testing.assert_allclose(
            run.buf.ret[steps, env], expected, rtol=1e-5, err_msg=f"{ending} in sub-env {env}"
        )
        # And each step stored the observation it acted on.
        np.testing.assert_allclose(run.buf.obs[steps, env, 0], (steps - first) / 10, atol=1e-6)
    # Episodes that ended count, in any order; paths cut by the epoch's end do not.
    assert sorted(run.logger.epoch_dict["EpLen"]) == [3.0, 3.0, 4.0, 5.0, 5.0]
    assert sorted(run.logger.epoch_dict["EpRet"]) == [3.0, 3.0, 4.0, 5.0, 5.0]


def test_with_several_envs_episodes_run_on_into_the_next_epoch():
    run = mixed_rollout()
    run.buf.get()
    stop_episodes(run)
    start_episodes(run)
    collect_experience(run)
    # Each env's first observation is where its cut path stopped: clocks 2, 1, 3 and 2.
    np.testing.assert_allclose(run.buf.obs[0, :, 0], [0.2, 0.1, 0.3, 0.2], atol=1e-6)


def test_with_one_env_every_epoch_starts_afresh():
    run = rollout("ClockForever-v0", steps=7, max_ep_len=5)
    run.buf.get()
    assert run.buf.obs[0, 0, 0] == 0
    stop_episodes(run)
    start_episodes(run)
    collect_experience(run)
    np.testing.assert_allclose(run.buf.obs[:, 0, 0], [0, 0.1, 0.2, 0.3, 0.4, 0, 0.1], atol=1e-6)


def test_the_batch_is_flattened_sub_env_by_sub_env():
    run = mixed_rollout()
    data = run.buf.get()
    assert data["obs"].shape == (28, 2) and data["ret"].shape == (28,)
    # Sub-env 1's seven steps come second, its paths whole: clocks 0 1 2 0 1 2 0.
    np.testing.assert_allclose(data["obs"][7:14, 0], [0, 0.1, 0.2, 0, 0.1, 0.2, 0], atol=1e-6)


def short_run(**kwargs):
    kwargs = {"seed": 1, "epochs": 2, "steps_per_epoch": 400, "quiet": True, **kwargs}
    return [
        {k: v for k, v in row.items() if k != "Time"}
        for row in train(get_lab("ppo"), load_impl("ppo", "solutions"), "CartPole-v1", **kwargs)
    ]


def test_equal_seeds_give_equal_numbers_with_several_envs_and_other_seeds_do_not():
    first = short_run(num_envs=4)
    assert short_run(num_envs=4) == first
    assert short_run(num_envs=4, seed=2) != first
    assert short_run(num_envs=1) != first  # four envs are not one env four times


def test_async_envs_give_the_numbers_of_sync_ones():
    assert short_run(num_envs=2, vector="async") == short_run(num_envs=2, vector="sync")


def test_each_sub_env_has_its_own_seed():
    seeds = sub_env_seeds(7, 16)
    assert seeds[0] == 7 and len(set(seeds)) == 16
    assert set(seeds) & set(sub_env_seeds(8, 16)) == set()  # another run's seed shares none
    run = rollout("CartPole-v1", steps=40, num_envs=4)
    assert len({tuple(obs) for obs in run.buf.obs[0]}) == 4  # four different first states
