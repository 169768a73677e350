import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from torch.distributions import Categorical, Normal

from spinup_lite.actor_critic import MLPActorCritic, UnsupportedSpaceError
from spinup_lite.numpy_policy import NumpyActor, NumpyActorCritic, actor_shapes

BOX4 = spaces.Box(-1, 1, (4,), np.float32)


def test_discrete_actions_shapes_and_log_probs():
    torch.manual_seed(0)
    ac = MLPActorCritic(BOX4, spaces.Discrete(3), hidden_sizes=(8, 8))
    obs, act = torch.randn(5, 4), torch.tensor([0.0, 1, 2, 1, 0])
    pi, logp = ac.pi(obs, act)
    assert isinstance(pi, Categorical) and logp.shape == (5,)
    reference = Categorical(logits=ac.pi.logits_net(obs)).log_prob(act.long())
    torch.testing.assert_close(logp, reference)
    torch.testing.assert_close(pi.probs.sum(-1), torch.ones(5))
    assert ac.pi(obs)[1] is None
    assert ac.v(obs).shape == (5,)
    a, v, lp = ac.step(obs[0].numpy())
    assert a.shape == () and v.shape == () and lp.shape == ()


def test_box_actions_are_a_diagonal_gaussian_with_log_std_minus_half():
    torch.manual_seed(0)
    ac = MLPActorCritic(BOX4, spaces.Box(-2, 2, (2,), np.float32), hidden_sizes=(8,))
    torch.testing.assert_close(ac.pi.log_std.detach(), torch.full((2,), -0.5))
    obs, act = torch.randn(6, 4), torch.randn(6, 2)
    pi, logp = ac.pi(obs, act)
    assert isinstance(pi, Normal) and logp.shape == (6,)
    mu = ac.pi.mu_net(obs)
    reference = sum(Normal(mu[:, i], np.exp(-0.5)).log_prob(act[:, i]) for i in range(2))
    torch.testing.assert_close(logp, reference)
    a, v, lp = ac.step(obs[0].numpy())
    assert a.shape == (2,) and v.shape == () and lp.shape == ()


def test_actor_and_critic_are_separate_networks():
    ac = MLPActorCritic(BOX4, spaces.Discrete(2))
    pi_params = {id(p) for p in ac.pi.parameters()}
    assert pi_params.isdisjoint(id(p) for p in ac.v.parameters())


def test_discrete_observations_are_one_hot_encoded():
    env = gym.make("FrozenLake-v1")
    ac = MLPActorCritic(env.observation_space, env.action_space, hidden_sizes=(8,))
    obs = torch.tensor([0.0, 5.0, 15.0])
    assert ac.v(obs).shape == (3,)
    one_hot = torch.nn.functional.one_hot(obs.long(), 16).float()
    layer = ac.v.v_net.layers[0]
    torch.testing.assert_close(
        ac.v.v_net.layers[1](ac.v.v_net.activation(layer(one_hot))).squeeze(-1), ac.v(obs)
    )
    obs0, _ = env.reset(seed=0)
    a, _, _ = ac.step(obs0)
    assert env.action_space.contains(int(a))


@pytest.mark.parametrize(
    "space, words",
    [
        (spaces.Dict({"a": BOX4}), "Dict"),
        (spaces.Tuple((BOX4, BOX4)), "Tuple"),
        (spaces.MultiDiscrete([2, 3]), "MultiDiscrete"),
        (spaces.MultiBinary(3), "MultiBinary"),
        # An image the CNN takes is (H, W, C); tests/test_pixels.py has the other refusals.
        (spaces.Box(0, 255, (4, 84, 84), np.uint8), "channels-first"),
    ],
)
def test_unsupported_observation_spaces_name_the_space(space, words):
    with pytest.raises(UnsupportedSpaceError, match=words) as err:
        MLPActorCritic(space, spaces.Discrete(2))
    assert "Supported:" in str(err.value)


@pytest.mark.parametrize(
    "space", [spaces.MultiDiscrete([2, 3]), spaces.MultiBinary(2), spaces.Box(-1, 1, (2, 2))]
)
def test_unsupported_action_spaces(space):
    with pytest.raises(UnsupportedSpaceError, match="Action space"):
        MLPActorCritic(BOX4, space)


@pytest.mark.parametrize(
    "obs_space, act_space, activation",
    [
        (BOX4, spaces.Discrete(3), torch.nn.Tanh),
        (BOX4, spaces.Box(-1, 1, (2,), np.float32), torch.nn.ReLU),
        (spaces.Discrete(7), spaces.Discrete(2), torch.nn.ELU),
    ],
)
def test_numpy_policy_matches_the_torch_networks(obs_space, act_space, activation):
    torch.manual_seed(1)
    ac = MLPActorCritic(obs_space, act_space, hidden_sizes=(16, 16), activation=activation)
    fast = NumpyActorCritic(ac, np.random.default_rng(0))
    obs_space.seed(0)
    actions = []
    for _ in range(20):
        obs = np.asarray(obs_space.sample(), dtype=np.float32)
        a, v, logp = fast.step(obs)
        actions.append(a)
        t_obs = torch.as_tensor(obs)
        with torch.no_grad():
            _, ref_logp = ac.pi(t_obs[None], torch.as_tensor(np.asarray(a))[None].float())
            ref_v = ac.v(t_obs[None])
        assert logp == pytest.approx(ref_logp.item(), abs=1e-5)
        assert v == pytest.approx(ref_v.item(), abs=1e-5)
    if isinstance(act_space, spaces.Discrete):
        assert len(set(actions)) > 1  # it samples, rather than always taking the argmax


@pytest.mark.parametrize(
    "obs_space, act_space",
    [
        (BOX4, spaces.Discrete(3)),
        (BOX4, spaces.Box(-1, 1, (2,), np.float32)),
        (spaces.Discrete(7), spaces.Discrete(2)),
    ],
)
def test_the_numpy_actor_rebuilt_from_arrays_is_the_torch_actor(obs_space, act_space):
    # The grader's process rebuilds saved actors this way, without torch.
    torch.manual_seed(2)
    ac = MLPActorCritic(obs_space, act_space, hidden_sizes=(16, 8))
    state = {k: v.numpy() for k, v in ac.pi.state_dict().items()}
    assert actor_shapes(obs_space, act_space, (16, 8)) == {
        k: tuple(v.shape) for k, v in state.items()
    }
    rebuilt = NumpyActor.from_arrays(state, obs_space, act_space, "tanh", np.random.default_rng(3))
    copied = NumpyActorCritic(ac, np.random.default_rng(3))
    obs_space.seed(0)
    for _ in range(20):
        obs = obs_space.sample()
        a, logp = rebuilt.act(obs)
        a_ref, _, logp_ref = copied.step(obs)
        np.testing.assert_array_equal(a, a_ref)
        assert logp == pytest.approx(logp_ref, abs=1e-6)


@pytest.mark.parametrize(
    "obs_space, act_space",
    [
        (BOX4, spaces.Discrete(3)),
        (BOX4, spaces.Box(-1, 1, (2,), np.float32)),
        (spaces.Discrete(7), spaces.Discrete(2)),
    ],
)
def test_a_batch_of_observations_acts_like_the_torch_networks(obs_space, act_space):
    # The rollout of N sub-envs: one forward pass for all N observations.
    torch.manual_seed(4)
    ac = MLPActorCritic(obs_space, act_space, hidden_sizes=(16, 16))
    fast = NumpyActorCritic(ac, np.random.default_rng(0))
    obs_space.seed(0)
    obs = np.array([obs_space.sample() for _ in range(64)], dtype=np.float32)
    a, v, logp = fast.step_batch(obs)
    assert len(a) == len(v) == len(logp) == 64
    with torch.no_grad():
        _, ref_logp = ac.pi(torch.as_tensor(obs), torch.as_tensor(np.asarray(a)).float())
        ref_v = ac.v(torch.as_tensor(obs))
    np.testing.assert_allclose(logp, ref_logp.numpy(), atol=1e-5)
    np.testing.assert_allclose(v, ref_v.numpy(), atol=1e-5)
    if isinstance(act_space, spaces.Discrete):
        assert len(set(a.tolist())) > 1


def test_a_batch_of_one_is_the_single_observation_step_exactly():
    # One env keeps the numbers it always had: same draws from the same generator.
    ac = MLPActorCritic(BOX4, spaces.Discrete(3), hidden_sizes=(8,))
    one, batch = (
        NumpyActorCritic(ac, np.random.default_rng(5)),
        NumpyActorCritic(ac, np.random.default_rng(5)),
    )
    for obs in np.random.default_rng(6).normal(size=(30, 4)).astype(np.float32):
        a, v, logp = one.step(obs)
        a_b, v_b, logp_b = batch.step_batch(obs[None])
        assert (a_b.tolist(), v_b.tolist(), logp_b.tolist()) == ([a], [v], [logp])


def test_batched_sampling_follows_the_policy_distribution():
    torch.manual_seed(0)
    ac = MLPActorCritic(BOX4, spaces.Discrete(3), hidden_sizes=(8,))
    with torch.no_grad():
        ac.pi.logits_net.layers[-1].bias.copy_(torch.tensor([0.0, 1.0, 2.0]))
    obs = np.zeros((20000, 4), np.float32)
    probs = ac.pi(torch.as_tensor(obs[:1]))[0].probs.detach().numpy()[0]
    actions = NumpyActorCritic(ac, np.random.default_rng(0)).step_batch(obs)[0]
    np.testing.assert_allclose(np.bincount(actions, minlength=3) / 20000, probs, atol=0.015)


def test_numpy_policy_samples_from_the_policy_distribution():
    torch.manual_seed(0)
    ac = MLPActorCritic(BOX4, spaces.Discrete(3), hidden_sizes=(8,))
    with torch.no_grad():
        ac.pi.logits_net.layers[-1].bias.copy_(torch.tensor([0.0, 1.0, 2.0]))
    obs = np.zeros(4, np.float32)
    probs = ac.pi(torch.as_tensor(obs))[0].probs.detach().numpy()
    fast = NumpyActorCritic(ac, np.random.default_rng(0))
    counts = np.bincount([fast.step(obs)[0] for _ in range(20000)], minlength=3) / 20000
    np.testing.assert_allclose(counts, probs, atol=0.015)


def test_deterministic_act_takes_the_most_likely_action():
    ac = MLPActorCritic(BOX4, spaces.Box(-1, 1, (2,), np.float32), hidden_sizes=(8,))
    obs = np.ones(4, np.float32)
    mean = ac.pi(torch.as_tensor(obs))[0].mean.detach().numpy()
    np.testing.assert_allclose(ac.act(obs, deterministic=True), mean, rtol=1e-6)


def test_orthogonal_init_is_the_ppo_implementations_and_the_default_is_pytorchs():
    obs, act = spaces.Box(-1, 1, (64,)), spaces.Box(-1, 1, (3,))
    torch.manual_seed(0)
    ac = MLPActorCritic(obs, act, (64, 64), init="orthogonal", log_std=0.0)
    hidden = ac.pi.mu_net.layers[1].weight.detach()  # 64 × 64: orthogonal, gain √2
    torch.testing.assert_close(hidden @ hidden.T, 2.0 * torch.eye(64), atol=1e-4, rtol=0)
    last = ac.pi.mu_net.layers[-1].weight.detach()  # 3 × 64: orthonormal rows × 0.01
    torch.testing.assert_close(last @ last.T, 1e-4 * torch.eye(3), atol=1e-7, rtol=0)
    v_last = ac.v.v_net.layers[-1].weight.detach()
    assert torch.linalg.norm(v_last).item() == pytest.approx(1.0, rel=1e-5)
    assert all((layer.bias == 0).all() for layer in ac.pi.mu_net.layers)
    assert (ac.pi.log_std == 0).all()
    # The default is PyTorch's own initialisation and Spinning Up's log-std, unchanged.
    torch.manual_seed(0)
    plain = MLPActorCritic(obs, act, (64, 64))
    assert (plain.pi.log_std == -0.5).all() and (plain.pi.mu_net.layers[0].bias != 0).any()
    with pytest.raises(ValueError, match="orthogonal"):
        MLPActorCritic(obs, act, init="xavier")


def test_the_entropy_of_a_whole_action_sums_a_boxs_dimensions():
    ac = MLPActorCritic(spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), (8,))
    pi, _ = ac.pi(torch.zeros(5, 3))
    torch.testing.assert_close(ac.pi.entropy(pi), pi.entropy().sum(-1))
    assert ac.pi.entropy(pi).shape == (5,)
    discrete = MLPActorCritic(spaces.Box(-1, 1, (3,)), spaces.Discrete(4), (8,))
    pi, _ = discrete.pi(torch.zeros(5, 3))
    torch.testing.assert_close(discrete.pi.entropy(pi), pi.entropy())
