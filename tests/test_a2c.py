"""The A2C lab: its n-step returns by hand, and the loop that feeds it [T, N] rollouts."""

import numpy as np
import pytest
import torch

from spinup_lite.algos import get_lab, train
from spinup_lite.impl import load_impl

SOLUTION = load_impl("a2c", "solutions")


def test_n_step_returns_by_hand():
    # Two envs, three steps, γ = 0.5. Env 0: terminated at step 0, then cut by the
    # rollout's end; env 1: truncated at step 1 (its final state worth 4), then cut.
    data = dict(
        rew=torch.tensor([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]),
        next_val=torch.tensor([[100.0, 9.0], [9.0, 4.0], [8.0, 6.0]]),
        terminated=torch.tensor([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
        done=torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
    )
    ret = SOLUTION.n_step_returns(data, 0.5)
    expected = [
        [1.0, 1 + 0.5 * (2 + 0.5 * 4)],  # a terminal state's value (100) never counts
        [2 + 0.5 * (3 + 0.5 * 8), 2 + 0.5 * 4],
        [3 + 0.5 * 8, 3 + 0.5 * 6],
    ]
    torch.testing.assert_close(ret, torch.tensor(expected))


def rollout_rows(**kwargs):
    settings = dict(epochs=2, steps_per_epoch=200, num_envs=4, n_steps=5, quiet=True, seed=0)
    return train(get_lab("a2c"), SOLUTION, "CartPole-v1", **{**settings, **kwargs})


def test_each_epoch_is_many_updates_on_rollouts_of_n_steps_of_every_env(monkeypatch):
    shapes = []
    real = SOLUTION.update_rule

    def spy(data, *args):
        shapes.append(tuple(data["rew"].shape))
        return real(data, *args)

    monkeypatch.setattr(SOLUTION, "update_rule", spy)
    rows = rollout_rows()
    assert shapes == [(5, 4)] * 20  # 200 steps of 4 envs, 5 each: 10 updates per epoch
    assert [r["TotalEnvInteracts"] for r in rows] == [200, 400]


def test_a_rollout_is_what_the_envs_did(monkeypatch):
    # Inside a path the next value is the next step's own; where a path ends it is
    # flagged, and every rollout's last step ends every env's path.
    seen = []
    real = SOLUTION.update_rule

    def spy(data, *args):
        seen.append({k: v.clone() for k, v in data.items()})
        return real(data, *args)

    monkeypatch.setattr(SOLUTION, "update_rule", spy)
    rollout_rows(epochs=1, steps_per_epoch=400, num_envs=2, n_steps=20)
    episodes_ended = 0
    for data in seen:
        assert (data["done"][-1] == 1).all()
        inside = data["done"][:-1] == 0
        torch.testing.assert_close(data["next_val"][:-1][inside], data["val"][1:][inside])
        assert (data["terminated"] <= data["done"]).all()
        episodes_ended += int(data["terminated"].sum())
    assert episodes_ended > 0  # CartPole's pole fell somewhere in 400 random-ish steps


def test_the_defaults_are_stable_baselines3s():
    lab = get_lab("a2c")
    s = lab.defaults()
    assert lab.num_envs == 8 and s["n_steps"] == 5
    assert (s["lr"], s["vf_coef"], s["ent_coef"]) == (7e-4, 0.5, 0.0)
    assert s["max_grad_norm"] == 0.5 and s["gamma"] == 0.99
    optimizer = torch.optim.RMSprop  # one, over both networks
    from spinup_lite.actor_critic import MLPActorCritic
    from spinup_lite.algos.lab import make_optimizers

    ac = MLPActorCritic(*cartpole_spaces(), (8,))
    (opt,) = make_optimizers(lab, ac, lab.resolve({})).values()
    assert isinstance(opt, optimizer) and opt.defaults["alpha"] == 0.99
    assert sum(len(g["params"]) for g in opt.param_groups) == len(list(ac.parameters()))


def cartpole_spaces():
    import gymnasium as gym

    env = gym.make("CartPole-v1")
    return env.observation_space, env.action_space


@pytest.mark.parametrize("seed", [0, 1])
def test_equal_seeds_give_equal_numbers(seed):
    first = [{k: v for k, v in r.items() if k != "Time"} for r in rollout_rows(seed=seed)]
    again = [{k: v for k, v in r.items() if k != "Time"} for r in rollout_rows(seed=seed)]
    assert first == again and np.isfinite(first[-1]["LossV"])
