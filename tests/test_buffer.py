import numpy as np
import pytest
import torch

from spinup_lite.buffer import GAEBuffer, by_env, discount_cumsum


def test_discount_cumsum_by_hand():
    np.testing.assert_allclose(
        discount_cumsum(np.array([1.0, 2.0, 3.0]), 0.5), [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3]
    )


def fill(buf, rewards, values):
    for r, v in zip(rewards, values):
        buf.store(obs=np.zeros(2), act=0, rew=r, val=v, logp=-0.5)


def test_gae_and_rewards_to_go_by_hand_for_a_terminated_episode():
    gamma, lam = 0.9, 0.5
    buf = GAEBuffer((2,), (), size=3, gamma=gamma, lam=lam)
    fill(buf, rewards=[1.0, 0.0, 2.0], values=[0.5, 1.0, 1.5])
    buf.finish_path(last_val=0.0)
    # deltas: r_t + γ V_{t+1} − V_t, with V_3 = 0 after termination
    d = [1 + 0.9 * 1.0 - 0.5, 0 + 0.9 * 1.5 - 1.0, 2 + 0.9 * 0 - 1.5]  # 1.4, 0.35, 0.5
    adv = [d[0] + 0.45 * d[1] + 0.45**2 * d[2], d[1] + 0.45 * d[2], d[2]]
    ret = [1 + 0.9 * 0 + 0.81 * 2, 0 + 0.9 * 2, 2]
    np.testing.assert_allclose(buf.adv[:, 0], adv, rtol=1e-6)  # [T, N], one sub-env
    np.testing.assert_allclose(buf.ret[:, 0], ret, rtol=1e-6)


def test_truncated_path_bootstraps_from_the_last_value():
    buf = GAEBuffer((2,), (), size=2, gamma=0.9, lam=1.0)
    fill(buf, rewards=[1.0, 1.0], values=[0.0, 0.0])
    buf.finish_path(last_val=10.0)  # cut by a time limit: V(s_T) = 10 stands for the rest
    np.testing.assert_allclose(buf.ret[:, 0], [1 + 0.9 + 0.81 * 10, 1 + 0.9 * 10], rtol=1e-6)
    np.testing.assert_allclose(buf.adv, buf.ret, rtol=1e-6)  # λ = 1 and V = 0: A = R


def test_paths_are_independent():
    buf = GAEBuffer((2,), (), size=4, gamma=0.9, lam=0.9)
    fill(buf, [1.0, 1.0], [0.0, 0.0])
    buf.finish_path(0.0)
    fill(buf, [5.0, 5.0], [0.0, 0.0])
    buf.finish_path(0.0)
    np.testing.assert_allclose(buf.ret[:, 0], [1.9, 1.0, 9.5, 5.0], rtol=1e-6)


def test_get_returns_float32_tensors_with_normalised_advantages():
    buf = GAEBuffer((3,), (2,), size=5, gamma=0.99, lam=0.97)
    for i in range(5):
        buf.store(np.full(3, i), np.ones(2), float(i), 0.1 * i, -1.0)
    buf.finish_path(0.0)
    data = buf.get()
    assert set(data) == {"obs", "act", "ret", "adv", "logp"}
    assert all(t.dtype == torch.float32 for t in data.values())
    assert data["obs"].shape == (5, 3) and data["act"].shape == (5, 2)
    assert data["ret"].shape == data["adv"].shape == data["logp"].shape == (5,)
    assert abs(data["adv"].mean().item()) < 1e-6
    assert abs(data["adv"].std(unbiased=False).item() - 1) < 1e-4


def test_get_refuses_a_partial_or_unfinished_buffer():
    buf = GAEBuffer((2,), (), size=2, gamma=0.99, lam=0.97)
    fill(buf, [1.0], [0.0])
    with pytest.raises(RuntimeError, match="full buffer"):
        buf.get()
    fill(buf, [1.0], [0.0])
    with pytest.raises(RuntimeError, match="finish_path"):
        buf.get()
    with pytest.raises(RuntimeError, match="full"):
        fill(buf, [1.0], [0.0])


def test_each_sub_env_has_its_own_paths_and_gae():
    # Two sub-envs, three steps each: sub-env 0 ends a path after step 0, sub-env 1 runs on.
    buf = GAEBuffer((1,), (), size=6, gamma=0.5, lam=1.0, num_envs=2)
    for t, rewards in enumerate([[1.0, 10.0], [2.0, 20.0], [4.0, 40.0]]):
        buf.store(np.full((2, 1), t), np.zeros(2), rewards, np.zeros(2), np.zeros(2))
        if t == 0:
            buf.finish_path(0.0, env=0)
    buf.finish_path(8.0, env=0)  # cut: steps 1-2 of sub-env 0 bootstrap from 8
    buf.finish_path(0.0, env=1)
    np.testing.assert_allclose(buf.ret[:, 0], [1.0, 2 + 0.5 * 4 + 0.25 * 8, 4 + 0.5 * 8])
    np.testing.assert_allclose(buf.ret[:, 1], [10 + 0.5 * 20 + 0.25 * 40, 20 + 0.5 * 40, 40])
    data = buf.get()
    # Flattened sub-env by sub-env: sub-env 0's three steps, then sub-env 1's.
    np.testing.assert_allclose(data["ret"], [1.0, 6.0, 8.0, 30.0, 40.0, 40.0])
    np.testing.assert_allclose(data["obs"][:, 0], [0, 1, 2, 0, 1, 2])


def test_a_sub_env_with_an_open_path_stops_get():
    buf = GAEBuffer((1,), (), size=4, gamma=0.5, lam=1.0, num_envs=2)
    for _ in range(2):
        buf.store(np.zeros((2, 1)), np.zeros(2), np.ones(2), np.zeros(2), np.zeros(2))
    buf.finish_path(0.0, env=0)
    with pytest.raises(RuntimeError, match="finish_path"):
        buf.get()
    with pytest.raises(ValueError, match="divide evenly"):
        GAEBuffer((1,), (), size=5, gamma=0.5, lam=1.0, num_envs=2)


def two_env_rollout():
    """Three steps of two sub-envs, V(s_t) = t + 1 in sub-env 0 and 10·(t + 1) in sub-env 1.
    Sub-env 0 terminates after step 0 and is cut by the rollout's end after step 2; sub-env
    1 is truncated after step 1 and cut after step 2."""
    buf = GAEBuffer((1,), (), size=6, gamma=0.5, lam=1.0, num_envs=2)
    for t in range(3):
        vals = np.array([t + 1.0, 10.0 * (t + 1)])
        buf.store(np.full((2, 1), t), np.zeros(2), np.ones(2), vals, np.zeros(2))
        if t == 0:
            buf.end_path(0, "terminated", next_val=99.0)  # V of the terminal state: masked
        if t == 1:
            buf.end_path(1, "truncated", next_val=7.0)
    buf.end_path(0, "cut", next_val=5.0)
    buf.end_path(1, "cut", next_val=50.0)
    return buf


def test_the_steps_view_says_how_every_path_ended():
    data = two_env_rollout().get_steps()
    assert data["rew"].shape == (3, 2) and data["obs"].shape == (3, 2, 1)
    # V(s_{t+1}) of the real next state: the next step's own inside a path, else recorded.
    np.testing.assert_allclose(data["next_val"], [[99, 20], [3, 7], [5, 50]])
    np.testing.assert_allclose(data["terminated"], [[1, 0], [0, 0], [0, 0]])
    np.testing.assert_allclose(data["done"], [[1, 0], [0, 1], [1, 1]])
    np.testing.assert_allclose(data["val"][:, 1], [10, 20, 30])


def test_the_flat_view_bootstraps_as_the_paths_ended():
    buf = two_env_rollout()
    np.testing.assert_allclose(buf.ret[:, 0], [1.0, 1 + 0.5 * (1 + 0.5 * 5), 1 + 0.5 * 5])
    np.testing.assert_allclose(buf.ret[:, 1], [1 + 0.5 * (1 + 0.5 * 7), 1 + 0.5 * 7, 1 + 0.5 * 50])


def test_the_episodes_view_drops_the_paths_the_rollout_cut():
    data = two_env_rollout().get_episodes()
    # Sub-env 0's terminated step 0, then sub-env 1's truncated steps 0-1.
    np.testing.assert_allclose(data["obs"][:, 0], [0, 0, 1])
    np.testing.assert_allclose(data["episode_end"], [1, 0, 1])
    assert set(data) == {"obs", "act", "rew", "logp", "episode_end"}


def test_the_gae_view_has_raw_advantages_and_the_lambda_return_target():
    buf = two_env_rollout()
    adv, val = by_env(buf.adv.copy()), by_env(buf.val.copy())
    data = buf.get_gae()
    # Not normalised: sub-env 0's terminated step 0 has δ = 1 − 1 = 0, its last 1 + 0.5·5 − 3.
    np.testing.assert_allclose(data["adv"], adv)
    np.testing.assert_allclose(data["adv"][[0, 2]], [0.0, 1 + 0.5 * 5 - 3])
    np.testing.assert_allclose(data["ret"], adv + val)
    np.testing.assert_allclose(data["val"], [1, 2, 3, 10, 20, 30])
    assert set(data) == {"obs", "act", "adv", "ret", "val", "logp"}


def test_each_view_starts_the_next_rollout_clean():
    buf = two_env_rollout()
    buf.get()
    for t in range(3):
        buf.store(np.zeros((2, 1)), np.zeros(2), np.ones(2), np.zeros(2), np.zeros(2))
    buf.end_path(0, "cut", 0.0)
    buf.end_path(1, "cut", 0.0)
    data = buf.get_steps()
    np.testing.assert_allclose(data["terminated"], 0)
    np.testing.assert_allclose(data["done"], [[0, 0], [0, 0], [1, 1]])
