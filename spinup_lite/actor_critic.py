"""Actor-critic networks that pick their policy head from the environment's spaces.

Shapes, with N the batch size, ``obs_dim`` the observation size and
``act_dim`` the action size:

- ``ac.pi(obs, act=None) -> (pi, logp_a)``: ``obs`` is ``[N, obs_dim]`` (or
  ``[N]`` for a Discrete observation space), ``pi`` a torch distribution
  over actions, ``logp_a`` the log-probability of ``act``, shape ``[N]``, or
  None when ``act`` is not given.
- ``ac.v(obs) -> [N]``: the critic's value estimates.
- ``ac.step(obs) -> (a, v, logp_a)``: one step of acting, as numpy, without
  autograd. ``a`` is a scalar for Discrete actions and ``[act_dim]`` for Box.
- ``ac.act(obs) -> a``: just the action.

Discrete observations (FrozenLake's 16 squares, Taxi's 500 states) are given
to the networks as one-hot vectors. Spinning Up fails on them because it
reads ``observation_space.shape``, which is ``()`` for Discrete, and builds a
network with zero inputs; one-hot encoding turns state ``k`` of ``n`` into an
``n``-long input with a single 1, which an MLP can use.

Image observations (a uint8 ``Box(H, W, C)``: CarRacing's frames, or the stack of
84 × 84 grayscale frames that :mod:`spinup_lite.pixels` makes of them) go through
a CNN first (:class:`NatureCNN`), one torso that the actor and the critic share:
its 512 features are the input of both MLPs. The torso is the actor's
(``ac.pi.net.torso``, among ``ac.pi``'s parameters), so a lab with an optimiser for each
network (PPO, VPG) steps it with the policy's optimiser, and the critic's loss
trains only the critic's own layers: it reads the features detached, so that
its many steps at its own learning rate do not pull the features the policy
acts on (the assignment's reason for a value optimiser of its own). A lab with
one optimiser over the whole actor-critic and one summed loss (``ppo_mb``,
A2C) trains the torso with both losses, as the PPO paper's shared network does
(``critic_trains_torso``).

Box actions have a Gaussian head by default (sampled anywhere on the real line,
then clipped by the env's ``ClipAction``), or, with ``dist="beta"``, a Beta
distribution scaled to the action space's bounds, which never samples outside them.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn
from torch.distributions import Beta, Categorical, Normal

from .spaces import (
    DISTRIBUTIONS,
    SUPPORTED,
    UnsupportedSpaceError,
    action_output,
    check_supported,
    image_shape,
    observation_input,
)

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}

__all__ = [
    "ACTIVATIONS",
    "SUPPORTED",
    "MLPActorCritic",
    "UnsupportedSpaceError",
    "observation_input",
]


class MLP(nn.Module):
    """Fully connected network: ``sizes[0] -> ... -> sizes[-1]``, ``activation`` between layers.

    ``forward`` calls the layers' functional form in one loop: the same maths as
    ``nn.Sequential``, without paying the per-module call cost on every
    environment step.
    """

    def __init__(
        self,
        sizes,
        activation=nn.Tanh,
        one_hot: int | None = None,
        torso: nn.Module | None = None,
        owns_torso: bool = True,
        detach_torso: bool = False,
    ):
        super().__init__()
        self.one_hot = one_hot
        # An image's CNN in front of the layers: a submodule (its weights this network's
        # parameters) only where it is owned; the critic reads the actor's without owning it.
        if torso is None or owns_torso:
            self.torso = torso
        else:
            self.__dict__["torso"] = torso  # not registered: not in parameters() or state_dict
        self.detach_torso = detach_torso
        self.layers = nn.ModuleList(nn.Linear(i, o) for i, o in zip(sizes[:-1], sizes[1:]))
        self.activation = activation()
        # While K-FAC records (spinup_lite.kfac.Recording), a list that each layer's call
        # appends (layer, input, output) to; module hooks would miss the functional calls.
        self.recording: list | None = None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.one_hot is not None:
            x = F.one_hot(x.long(), self.one_hot).float()
        if self.torso is not None:
            x = self.torso(x)
            if self.detach_torso:
                x = x.detach()
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            y = F.linear(x, layer.weight, layer.bias)
            if self.recording is not None:
                self.recording.append((layer, x, y))
            x = self.activation(y) if i < last else y
        return x


class NatureCNN(nn.Module):
    """The DQN paper's convolutional torso: images ``[N, H, W, C]`` -> features ``[N, 512]``.

    Three convolutions, 32 filters 8×8 with stride 4, 64 4×4 stride 2 and 64 3×3
    stride 1, each followed by a ReLU, then a linear layer to 512 and a ReLU (for
    84 × 84 frames, 7 × 7 × 64 = 3136 inputs). The pixels arrive as the env gives
    them, uint8 in 0-255 (so the buffer keeps a quarter of float32's bytes), and
    are scaled to [0, 1] here. One image ``[H, W, C]`` gives ``[512]``.
    """

    features = 512

    def __init__(self, shape: tuple[int, int, int]):
        super().__init__()
        h, w, c = shape
        self.convs = nn.Sequential(
            nn.Conv2d(c, 32, 8, stride=4),
            nn.ReLU(),
            nn.Conv2d(32, 64, 4, stride=2),
            nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            flat = self.convs(torch.zeros(1, c, h, w)).shape[1]
        self.linear = nn.Linear(flat, self.features)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        one = obs.ndim == 3
        x = obs.unsqueeze(0) if one else obs
        # [N, H, W, C] viewed as [N, C, H, W]: torch's channels-last layout, which its
        # convolutions take as it is.
        x = x.permute(0, 3, 1, 2).float() / 255.0
        x = F.relu(self.linear(self.convs(x)))
        return x[0] if one else x


def orthogonal_init(mlp: MLP, last_gain: float) -> None:
    """Orthogonal weights (gain √2, ``last_gain`` for the output layer) and zero biases."""
    for i, layer in enumerate(mlp.layers):
        last = i == len(mlp.layers) - 1
        nn.init.orthogonal_(layer.weight, gain=last_gain if last else 2**0.5)
        nn.init.zeros_(layer.bias)


class Actor(nn.Module):
    def distribution(self, obs: torch.Tensor) -> torch.distributions.Distribution:
        raise NotImplementedError

    def log_prob(self, pi, act: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def entropy(self, pi) -> torch.Tensor:
        """The entropy of the whole action, ``[N]``: a Box action's dimensions summed."""
        raise NotImplementedError

    @property
    def net(self) -> MLP:
        """The network whose outputs parametrise the distribution."""
        raise NotImplementedError

    def forward(self, obs, act=None):
        """Return the action distribution for ``obs`` and, if ``act`` is given, its log-prob."""
        pi = self.distribution(obs)
        logp_a = None if act is None else self.log_prob(pi, act)
        return pi, logp_a


class CategoricalActor(Actor):
    """Discrete actions: the network outputs one logit per action."""

    def __init__(self, obs_in, n_actions, hidden_sizes, activation, one_hot=None, torso=None):
        super().__init__()
        self.logits_net = MLP([obs_in, *hidden_sizes, n_actions], activation, one_hot, torso)

    @property
    def net(self):
        return self.logits_net

    def distribution(self, obs):
        return Categorical(logits=self.logits_net(obs), validate_args=False)

    def log_prob(self, pi, act):
        return pi.log_prob(act)  # act: [N] action indices -> [N]

    def entropy(self, pi):
        return pi.entropy()


class GaussianActor(Actor):
    """Box actions: a diagonal Gaussian whose mean comes from the network.

    The log standard deviation is a learned vector that does not depend on the
    state, initialised at -0.5 (std ≈ 0.61), as in Spinning Up (CleanRL: 0).
    """

    def __init__(
        self, obs_in, act_dim, hidden_sizes, activation, one_hot=None, log_std=-0.5, torso=None
    ):
        super().__init__()
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std)))
        self.mu_net = MLP([obs_in, *hidden_sizes, act_dim], activation, one_hot, torso)

    @property
    def net(self):
        return self.mu_net

    def distribution(self, obs):
        return Normal(self.mu_net(obs), torch.exp(self.log_std), validate_args=False)

    def log_prob(self, pi, act):
        return pi.log_prob(act).sum(axis=-1)  # independent dimensions: [N, act_dim] -> [N]

    def entropy(self, pi):
        return pi.entropy().sum(axis=-1)


class ScaledBeta(Beta):
    """Beta(α, β) stretched from [0, 1] onto ``[low, high]``, dimension by dimension.

    Only its sample, log-density, entropy and mean change (by the affine map's
    ``log(high − low)``); the KL divergence between two of them is that of their
    Beta distributions, which torch's ``kl_divergence`` finds for this subclass.
    """

    EPS = 1e-6  # keeps the log-density finite where float32 rounds a sample onto 0 or 1

    def __init__(self, concentration1, concentration0, low, high):
        super().__init__(concentration1, concentration0, validate_args=False)
        self.low, self.scale = low, high - low

    def rsample(self, sample_shape=()):
        return self.low + self.scale * super().rsample(sample_shape)

    def log_prob(self, value):
        x = ((value - self.low) / self.scale).clamp(self.EPS, 1 - self.EPS)
        return super().log_prob(x) - torch.log(self.scale)

    def entropy(self):
        return super().entropy() + torch.log(self.scale)

    @property
    def mean(self):
        return self.low + self.scale * super().mean


class BetaActor(Actor):
    """Box actions within the action space's bounds: in each dimension, (a − low) / (high − low)
    is Beta(α, β), with α, β = 1 + softplus(the network's two outputs): both at least 1,
    so each density has one peak and none at the bounds (Chou et al., 2017)."""

    def __init__(
        self, obs_in, act_dim, hidden_sizes, activation, low, high, one_hot=None, torso=None
    ):
        super().__init__()
        self.alpha_beta_net = MLP([obs_in, *hidden_sizes, 2 * act_dim], activation, one_hot, torso)
        # Not saved in state_dict: the checkpoint's action space rebuilds them.
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32), persistent=False)
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32), persistent=False)

    @property
    def net(self):
        return self.alpha_beta_net

    def distribution(self, obs):
        alpha, beta = (1.0 + F.softplus(self.alpha_beta_net(obs))).chunk(2, dim=-1)
        return ScaledBeta(alpha, beta, self.low, self.high)

    def log_prob(self, pi, act):
        return pi.log_prob(act).sum(axis=-1)  # [N, act_dim] -> [N]

    def entropy(self, pi):
        return pi.entropy().sum(axis=-1)


class Critic(nn.Module):
    def __init__(self, obs_in, hidden_sizes, activation, one_hot=None, torso=None, detach=True):
        super().__init__()
        self.v_net = MLP(
            [obs_in, *hidden_sizes, 1], activation, one_hot, torso, owns_torso=False,
            detach_torso=detach,
        )  # fmt: skip

    def forward(self, obs):
        return self.v_net(obs).squeeze(-1)  # [N, 1] -> [N]


class MLPActorCritic(nn.Module):
    """A policy ``pi`` and a value function ``v``: two separate MLPs, behind one shared
    CNN for image observations.

    Args:
        observation_space: the env's observation space (Box of one dimension, Discrete,
            or a uint8 image Box(H, W, C)).
        action_space: the env's action space (Discrete, or Box of one dimension).
        hidden_sizes: widths of the hidden layers, shared by actor and critic.
        activation: an ``nn.Module`` class such as ``nn.Tanh``.
        init: ``"default"``, PyTorch's own (Spinning Up's), or ``"orthogonal"``, the
            PPO implementations' (OpenAI Baselines, CleanRL, SB3): orthogonal weights
            with gain √2 and zero biases, the policy's last layer with gain 0.01 (its
            first actions are near uniform, or near the Gaussian's centre), the
            critic's with gain 1.
        log_std: where a Gaussian policy's log standard deviation starts.
        dist: the head for Box actions, ``"gaussian"`` or ``"beta"`` (:class:`BetaActor`).
        critic_trains_torso: for images, whether the critic's loss reaches the shared
            CNN (True where one optimiser steps the whole actor-critic on one loss).
    """

    def __init__(
        self,
        observation_space,
        action_space,
        hidden_sizes=(32, 32),
        activation=nn.Tanh,
        init: str = "default",
        log_std: float = -0.5,
        dist: str = "gaussian",
        critic_trains_torso: bool = False,
    ):
        super().__init__()
        check_supported(observation_space, action_space, dist)
        image = image_shape(observation_space)
        if image is None:
            obs_in, one_hot = observation_input(observation_space)
            torso = None
        else:
            torso, one_hot = NatureCNN(image), None
            obs_in = torso.features
        hidden_sizes = tuple(int(h) for h in hidden_sizes)
        head, act_size = action_output(action_space)
        if dist not in DISTRIBUTIONS:
            raise ValueError(f"dist must be one of {', '.join(DISTRIBUTIONS)}, not {dist!r}")
        common = dict(one_hot=one_hot, torso=torso)
        if head == "discrete":
            self.pi = CategoricalActor(obs_in, act_size, hidden_sizes, activation, **common)
        elif dist == "beta":
            bounds = action_space.low, action_space.high
            self.pi = BetaActor(obs_in, act_size, hidden_sizes, activation, *bounds, **common)
        else:
            self.pi = GaussianActor(
                obs_in, act_size, hidden_sizes, activation, log_std=log_std, **common
            )
        self.v = Critic(obs_in, hidden_sizes, activation, detach=not critic_trains_torso, **common)
        if init == "orthogonal":
            orthogonal_init(self.pi.net, last_gain=0.01)
            orthogonal_init(self.v.v_net, last_gain=1.0)
            if torso is not None:
                for layer in torso.modules():
                    if isinstance(layer, nn.Conv2d | nn.Linear):
                        nn.init.orthogonal_(layer.weight, gain=2**0.5)
                        nn.init.zeros_(layer.bias)
        elif init != "default":
            raise ValueError(f"init must be 'default' or 'orthogonal', not {init!r}")

    def step(self, obs):
        """Sample an action for one observation (or a batch), as numpy: ``(a, v, logp_a)``."""
        with torch.inference_mode():
            obs = torch.as_tensor(obs, dtype=torch.float32)
            pi = self.pi.distribution(obs)
            a = pi.sample()
            logp_a = self.pi.log_prob(pi, a)
            v = self.v(obs)
        return a.numpy(), v.numpy(), logp_a.numpy()

    def act(self, obs, deterministic: bool = False):
        """The action for ``obs``: sampled, or the most likely one when ``deterministic``."""
        if not deterministic:
            with torch.inference_mode():
                obs = torch.as_tensor(obs, dtype=torch.float32)
                return self._as_env_action(self.pi.distribution(obs).sample())
        with torch.inference_mode():
            pi = self.pi.distribution(torch.as_tensor(obs, dtype=torch.float32))
            a = pi.probs.argmax(-1) if isinstance(pi, Categorical) else pi.mean
        return self._as_env_action(a)

    @staticmethod
    def _as_env_action(a: torch.Tensor):
        """numpy, except one Discrete action: a Python int, which every Discrete env takes
        (FrozenLake's step indexes a dict with it and fails on a 0-d array)."""
        if a.ndim == 0 and not torch.is_floating_point(a):
            return int(a)
        return a.numpy()
