"""A numpy copy of an actor-critic, for acting quickly, and for acting without torch.

During a rollout (an epoch, or A2C's n_steps) the policy is fixed, and each
environment step needs one forward pass on one observation (or on N, one per
sub-env of a vector env). For a network this small, torch spends most of its
time on per-call overhead (tens of microseconds a step); the same maths in
numpy takes a few. So each rollout copies the weights once and acts with
:class:`NumpyActorCritic`. The samples come from the same distributions as
``ac.pi``, and ``tests/test_actor_critic.py`` checks that the log-probs and
values agree with the torch networks.

The grader plays the policies a training run saved with :class:`NumpyActor`,
in its own process, which never imports torch: :func:`actor_shapes` says which
arrays a saved actor must hold (the names and shapes of
``ac.pi.state_dict()``), and :meth:`NumpyActor.from_arrays` rebuilds it from them.
"""

from __future__ import annotations

import math

import numpy as np

from .spaces import action_output, observation_input

ACTIVATIONS = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
}
_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)
_NETS = {"discrete": "logits_net", "box": "mu_net"}  # the actor's network, by action head
CLIP, EPS = 10.0, 1e-8  # --norm_obs's rule (spinup_lite/normalize.py)


def normalized(obs: np.ndarray, mean: np.ndarray, var: np.ndarray) -> np.ndarray:
    """The one observation-normalisation rule, in training, in testing and in the grader."""
    return np.clip((obs - mean) / np.sqrt(var + EPS), -CLIP, CLIP).astype(np.float32)


def actor_shapes(observation_space, action_space, hidden_sizes) -> dict[str, tuple[int, ...]]:
    """The actor's parameters, by the names ``MLPActorCritic(...).pi.state_dict()`` gives them,
    with their shapes (a Linear layer's weight is ``[out, in]``)."""
    obs_in, _ = observation_input(observation_space)
    head, act_size = action_output(action_space)
    sizes = [obs_in, *map(int, hidden_sizes), act_size]
    shapes = {"log_std": (act_size,)} if head == "box" else {}
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        shapes[f"{_NETS[head]}.layers.{i}.weight"] = (n_out, n_in)
        shapes[f"{_NETS[head]}.layers.{i}.bias"] = (n_out,)
    return shapes


def has_numpy_version(ac) -> bool:
    """Whether :class:`NumpyActorCritic` can copy ``ac``: MLPs on vector (or one-hot)
    observations, with a categorical or Gaussian policy; not a CNN, nor a Beta head."""
    nets = (ac.v.v_net, getattr(ac.pi, "logits_net", None) or getattr(ac.pi, "mu_net", None))
    return all(net is not None and net.torso is None for net in nets)


class NumpyMLP:
    """The forward pass of an :class:`~spinup_lite.actor_critic.MLP`, for one input or a
    batch ``[N, ...]`` of them.

    ``weights[i]`` is layer i's weight as ``[in, out]`` (the transpose of torch's).
    """

    def __init__(self, weights, biases, activation: str, one_hot: int | None):
        self.weights, self.biases = weights, biases
        self.activation = ACTIVATIONS[activation]
        self.one_hot = one_hot

    @classmethod
    def from_module(cls, mlp) -> NumpyMLP:
        """A copy of the torch ``mlp``'s current weights."""
        return cls(
            [layer.weight.detach().numpy().T.copy() for layer in mlp.layers],
            [layer.bias.detach().numpy().copy() for layer in mlp.layers],
            type(mlp.activation).__name__.lower(),  # nn.Tanh -> "tanh"
            mlp.one_hot,
        )

    @classmethod
    def from_arrays(cls, params: dict, net: str, activation: str, one_hot) -> NumpyMLP:
        """From ``params``'s arrays ``<net>.layers.<i>.weight`` and ``.bias``, i = 0, 1, ..."""
        count = sum(
            1 for name in params if name.startswith(f"{net}.layers.") and name.endswith(".weight")
        )
        layers = [f"{net}.layers.{i}" for i in range(count)]
        return cls(
            [np.asarray(params[f"{layer}.weight"]).T.copy() for layer in layers],
            [np.asarray(params[f"{layer}.bias"]).copy() for layer in layers],
            activation,
            one_hot,
        )

    def __call__(self, x):
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if i == 0 and self.one_hot is not None:
                # A one-hot input selects one row of the first layer (a batch, one row each).
                x = w[np.asarray(x).astype(np.intp)] + b
            else:
                x = x @ w + b
            if i < last:
                x = self.activation(x)
        return x


class NumpyActor:
    """``act(obs) -> (a, logp_a)`` like the torch actor's sampling, drawing from ``rng``.

    ``log_std`` is given for a Gaussian actor (Box actions), None for a categorical one.
    """

    def __init__(self, net: NumpyMLP, log_std, rng: np.random.Generator):
        self.net, self.rng = net, rng
        if log_std is None:
            self.sample = self._categorical
        else:
            self.log_std = np.asarray(log_std, dtype=np.float32)
            self.std = np.exp(self.log_std)
            self.sample = self._gaussian

    @classmethod
    def from_module(cls, pi, rng: np.random.Generator) -> NumpyActor:
        """A copy of the torch actor ``pi`` (``ac.pi``)."""
        if hasattr(pi, "logits_net"):
            return cls(NumpyMLP.from_module(pi.logits_net), None, rng)
        if hasattr(pi, "mu_net"):
            return cls(NumpyMLP.from_module(pi.mu_net), pi.log_std.detach().numpy(), rng)
        raise TypeError(f"no numpy version of {type(pi).__name__}")

    @classmethod
    def from_arrays(
        cls, params: dict, observation_space, action_space, activation: str, rng
    ) -> NumpyActor:
        """From the actor's parameters as arrays, by name (:func:`actor_shapes`'s)."""
        _, one_hot = observation_input(observation_space)
        head, _ = action_output(action_space)
        net = NumpyMLP.from_arrays(params, _NETS[head], activation, one_hot)
        return cls(net, params["log_std"] if head == "box" else None, rng)

    def _categorical(self, logits):
        # Inverse-CDF sampling in plain Python: for a handful of actions this is
        # several times faster than a chain of numpy calls on tiny arrays.
        logits = logits.tolist()
        top = max(logits)
        weights = [math.exp(x - top) for x in logits]
        total = sum(weights)
        u = self.rng.random() * total
        a = len(weights) - 1
        for i, w in enumerate(weights):
            u -= w
            if u < 0:
                a = i
                break
        return a, logits[a] - top - math.log(total)

    def _gaussian(self, mu):
        noise = self.rng.standard_normal(mu.shape).astype(np.float32)
        a = mu + self.std * noise
        logp = np.sum(-0.5 * noise**2 - self.log_std) - _LOG_SQRT_2PI * len(mu)
        return a, logp

    def act(self, obs):
        return self.sample(self.net(np.asarray(obs, dtype=np.float32)))

    def sample_batch(self, out):
        """``(a [N, ...], logp [N])`` from the network's outputs ``[N, ...]`` for N observations."""
        n = len(out)
        if self.sample == self._categorical:
            top = out.max(axis=1, keepdims=True)
            weights = np.exp((out - top).astype(np.float64))
            total = weights.sum(axis=1)
            u = self.rng.random(n) * total
            # Inverse CDF, as _categorical: the first action whose cumulative weight passes u.
            a = np.minimum((np.cumsum(weights, axis=1) <= u[:, None]).sum(axis=1), out.shape[1] - 1)
            return a, out[np.arange(n), a] - top[:, 0] - np.log(total)
        noise = self.rng.standard_normal(out.shape).astype(np.float32)
        logp = np.sum(-0.5 * noise**2 - self.log_std, axis=1) - _LOG_SQRT_2PI * out.shape[1]
        return out + self.std * noise, logp


class NumpyActorCritic:
    """``step(obs) -> (a, v, logp_a)`` like :meth:`MLPActorCritic.step`, sampling with ``rng``."""

    def __init__(self, ac, rng: np.random.Generator):
        self.actor = NumpyActor.from_module(ac.pi, rng)
        self.v_net = NumpyMLP.from_module(ac.v.v_net)

    def step(self, obs):
        obs = np.asarray(obs, dtype=np.float32)
        a, logp = self.actor.sample(self.actor.net(obs))
        return a, float(self.v_net(obs)[0]), float(logp)

    def value_batch(self, obs):
        """``v [N]`` for a batch of observations ``[N, ...]``; it samples nothing."""
        return self.v_net(np.asarray(obs, dtype=np.float32))[:, 0].astype(np.float64)

    def step_batch(self, obs):
        """``(a [N, ...], v [N], logp [N])`` for a batch of N observations ``[N, ...]``, one
        forward pass for all of them.

        One observation goes through :meth:`step`: on a single row its plain-Python
        sampling is faster, and a run with one env keeps the numbers it always had.
        """
        obs = np.asarray(obs, dtype=np.float32)
        if len(obs) == 1:
            a, v, logp = self.step(obs[0])
            return np.asarray([a]), np.array([v]), np.array([logp])
        a, logp = self.actor.sample_batch(self.actor.net(obs))
        return a, self.value_batch(obs), logp.astype(np.float64)
