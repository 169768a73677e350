"""The frozen batches the numbers checks run on, and how to rebuild their networks.

A case is a dict of plain tensors and numbers (it loads with ``weights_only=True``):

    {"obs_space": {...}, "act_space": {...}, "hidden_sizes": [16, 16],
     "state_dict": {...},                        # the frozen actor-critic
     "data": {"obs", "act", "adv", "logp", "ret"},  # float32 tensors, N rows
                                                 # (a [T, N] rollout: see _steps_case;
                                                 # with "val": see _gae_case)
     "old_state_dict": {...}}  # some cases: the old policy that collected the batch

``build_cases()`` makes them from fixed seeds; ``python -m grader.make_expected``
stores them in grader/data/cases.pt together with the reference's outputs.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces

from spinup_lite.actor_critic import MLPActorCritic
from spinup_lite.checkpoint import space_from_dict, space_to_dict

from .checks import SEALED

N = 256  # samples per batch

# The precision the numbers checks run in. Cases are stored in float32 (the training loop's
# dtype) and cast exactly to float64 in the worker; there, rounding differences between CPUs,
# kernels and thread counts are ~1e-12 relative even after CG amplifies them, against
# tolerances of 1e-4 (tests/test_portability.py measures both).
DTYPE = torch.float64

DISCRETE = (spaces.Box(-3, 3, (4,), np.float32), spaces.Discrete(2))  # shaped like CartPole
BOX = (spaces.Box(-3, 3, (3,), np.float32), spaces.Box(-2, 2, (2,), np.float32))


def build_ac(case: dict, weights: str = "state_dict") -> MLPActorCritic:
    """The frozen actor-critic of ``case`` (``weights="old_state_dict"``: its old policy's),
    in the dtype of its weights."""
    ac = MLPActorCritic(
        space_from_dict(case["obs_space"]), space_from_dict(case["act_space"]), case["hidden_sizes"]
    )
    ac.to(next(iter(case[weights].values())).dtype)
    ac.load_state_dict(case[weights])
    return ac


def in_dtype(value, dtype: torch.dtype):
    """A case (or any nest of dicts and tensors) with every floating tensor cast to ``dtype``.

    float32 -> float64 is exact, so the frozen batches are the same numbers in both.
    """
    if isinstance(value, dict):
        return {k: in_dtype(v, dtype) for k, v in value.items()}
    if isinstance(value, list):
        return [in_dtype(v, dtype) for v in value]
    if isinstance(value, torch.Tensor) and value.is_floating_point():
        return value.to(dtype)
    return value


def _packed(obs_space, act_space, ac, data: dict, **extra) -> dict:
    """A case as stored: the spaces, the frozen network's weights, the batch as float32."""
    return {
        "obs_space": space_to_dict(obs_space),
        "act_space": space_to_dict(act_space),
        "hidden_sizes": [16, 16],
        "state_dict": ac.state_dict(),
        **extra,
        "data": {k: v.detach().float().contiguous() for k, v in data.items()},
    }


def _case(
    obs_space,
    act_space,
    seed: int,
    log_ratio=None,
    adv_sign: float | None = None,
    confidence: float = 1.0,
):
    """A batch from the frozen network ``seed``.

    ``log_ratio``: None draws logp_old around the current logp (some ratios
    clipped, most not); a number sets log(ratio) = log_ratio everywhere (0: every
    ratio is exactly 1). ``adv_sign`` makes every advantage positive or negative.
    ``confidence`` scales a Discrete actor's last layer: above 1, a policy surer of
    its actions, whose KL grows faster than its quadratic model.
    """
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    ac = MLPActorCritic(obs_space, act_space, (16, 16))
    if confidence != 1.0:
        with torch.no_grad():
            ac.pi.logits_net.layers[-1].weight.mul_(confidence)
            ac.pi.logits_net.layers[-1].bias.mul_(confidence)
    obs = torch.randn(N, obs_space.shape[0], generator=gen)
    with torch.no_grad():
        pi, _ = ac.pi(obs)
        act = pi.sample()
        logp = ac.pi.log_prob(pi, act)
    if log_ratio is None:
        logp_old = logp + 0.3 * torch.randn(N, generator=gen)
    else:
        logp_old = logp - log_ratio
    adv = torch.randn(N, generator=gen)
    if adv_sign is not None:
        adv = adv_sign * (adv.abs() + 0.1)
    ret = 5 * torch.randn(N, generator=gen) + 2
    data = dict(obs=obs, act=act.float(), adv=adv, logp=logp_old.float(), ret=ret)
    return _packed(obs_space, act_space, ac, data)


def _kl_case(obs_space, act_space, seed: int, scale: float = 0.15):
    """A batch collected by an old policy that differs from the frozen network.

    The old network is the frozen one with its actor's weights moved by ``scale``
    times Gaussian noise; it sampled the actions, and ``logp`` is its log-prob of
    them, as in a real epoch. The case stores it as ``old_state_dict``, from which
    the grader builds ``pi_old``.
    """
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    ac = MLPActorCritic(obs_space, act_space, (16, 16))
    old = MLPActorCritic(obs_space, act_space, (16, 16))
    old.load_state_dict(ac.state_dict())
    with torch.no_grad():
        for p in old.pi.parameters():
            p.add_(scale * torch.randn(p.shape, generator=gen))
        obs = torch.randn(N, obs_space.shape[0], generator=gen)
        pi_old, _ = old.pi(obs)
        act = pi_old.sample()
        logp_old = old.pi.log_prob(pi_old, act)
    data = dict(
        obs=obs,
        act=act.float(),
        adv=torch.randn(N, generator=gen),
        logp=logp_old,
        ret=5 * torch.randn(N, generator=gen) + 2,
    )
    return _packed(obs_space, act_space, ac, data, old_state_dict=old.state_dict())


def _gae_case(obs_space, act_space, seed: int):
    """A batch as ``GAEBuffer.get_gae()`` gives it, from the frozen network ``seed``.

    The advantages are raw (mean 1, sd 3: normalising them changes the loss), ``val`` is
    the critic's value at collection time, V(obs) moved by noise of sd 0.4 (so that
    clipping the new value to within 0.2 of it bites for most steps, not all), and
    ``ret`` is the λ-return target ``adv + val``.
    """
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    ac = MLPActorCritic(obs_space, act_space, (16, 16))
    obs = torch.randn(N, obs_space.shape[0], generator=gen)
    with torch.no_grad():
        pi, _ = ac.pi(obs)
        act = pi.sample()
        logp = ac.pi.log_prob(pi, act)
        val = ac.v(obs) + 0.4 * torch.randn(N, generator=gen)
    adv = 3 * torch.randn(N, generator=gen) + 1
    data = dict(
        obs=obs,
        act=act.float(),
        adv=adv,
        ret=adv + val,
        val=val,
        logp=logp + 0.3 * torch.randn(N, generator=gen),
    )
    return _packed(obs_space, act_space, ac, data)


# The [T, N] rollouts of the A2C checks: T steps of N envs. Where episodes end in them,
# per env: (step, terminated) pairs; env 0's episode runs through.
T_STEPS, N_ENVS = 16, 4
ENDS = {1: [(4, True), (11, True)], 2: [(7, False)], 3: [(2, True), (9, False)]}


def _steps_case(obs_space, act_space, seed: int, ends=ENDS):
    """A rollout of ``T_STEPS`` steps of ``N_ENVS`` envs from the frozen network ``seed``, laid
    out as ``GAEBuffer.get_steps()`` gives it, with episodes ending mid-rollout (``ends``).

    ``next_val`` is V of the next step's state inside a path, a fresh value where a
    path ends (the final state of a truncated episode, or the state after the
    rollout) and a large one at a terminal state, whose value a correct return masks.
    """
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    ac = MLPActorCritic(obs_space, act_space, (16, 16))
    obs = torch.randn(T_STEPS, N_ENVS, obs_space.shape[0], generator=gen)
    with torch.no_grad():
        pi, _ = ac.pi(obs)
        act = pi.sample()
        logp = ac.pi.log_prob(pi, act)
        val = ac.v(obs)
    terminated = torch.zeros(T_STEPS, N_ENVS)
    done = torch.zeros(T_STEPS, N_ENVS)
    done[-1] = 1.0
    next_val = torch.zeros(T_STEPS, N_ENVS)
    next_val[:-1] = val[1:]
    next_val[-1] = 3 * torch.randn(N_ENVS, generator=gen)
    for env, env_ends in ends.items():
        for t, term in env_ends:
            done[t, env] = 1.0
            terminated[t, env] = float(term)
            next_val[t, env] = (20.0 if term else 0.0) + 3 * torch.randn((), generator=gen)
    data = dict(
        obs=obs,
        act=act.float(),
        rew=torch.randn(T_STEPS, N_ENVS, generator=gen) + 1.0,
        val=val,
        logp=logp,
        next_val=next_val,
        terminated=terminated,
        done=done,
    )
    return _packed(obs_space, act_space, ac, data)


def _episodes_case(obs_space, act_space, seed: int, lengths=(5, 17, 1, 9, 32)):
    """Whole episodes of the given lengths, one after another, laid out as
    ``GAEBuffer.get_episodes()`` gives them, from the frozen network ``seed``."""
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    ac = MLPActorCritic(obs_space, act_space, (16, 16))
    steps = sum(lengths)
    obs = torch.randn(steps, obs_space.shape[0], generator=gen)
    with torch.no_grad():
        pi, _ = ac.pi(obs)
        act = pi.sample()
        logp = ac.pi.log_prob(pi, act)
    episode_end = torch.zeros(steps)
    episode_end[torch.cumsum(torch.tensor(lengths), 0) - 1] = 1.0
    data = dict(
        obs=obs,
        act=act.float(),
        rew=torch.randn(steps, generator=gen) + 1.0,
        logp=logp,
        episode_end=episode_end,
    )
    return _packed(obs_space, act_space, ac, data)


def _spd_system(n: int, seed: int, condition: float = 30.0) -> dict:
    """A symmetric positive-definite system ``{"A": [n, n], "b": [n]}`` (float32) whose
    eigenvalues are spread evenly from 1 to ``condition``, for conjugate gradient."""
    gen = torch.Generator().manual_seed(seed)
    q, _ = torch.linalg.qr(torch.randn(n, n, generator=gen, dtype=torch.float64))
    a = q @ torch.diag(torch.linspace(1.0, condition, n, dtype=torch.float64)) @ q.T
    a = (a + a.T) / 2
    return {"A": a.float().contiguous(), "b": torch.randn(n, generator=gen).contiguous()}


def _spd(n: int, gen, scale: float) -> torch.Tensor:
    """A symmetric positive-definite [n, n] matrix of mean eigenvalue about ``scale``."""
    m = torch.randn(n, n + 4, generator=gen, dtype=torch.float64)
    return (scale * m @ m.T / (n + 4)).float()


def _kfac_case(seed: int, batch: int, n_in: int, n_out: int, g_scale: float) -> dict:
    """The inputs of the K-FAC functions of the ACKTR lab, for one layer [n_out, n_in + 1].

    ``a`` [batch, n_in] and ``g`` [batch, n_out] are what a layer saw and got back (g of
    sd ``g_scale``, as the gradients of a log-likelihood are small beside the inputs);
    ``A`` and ``G`` are factors of such scales, ``A_old``/``G_old`` older running averages
    of them; ``grad`` is a layer gradient, and ``grads``/``nat_grads`` the gradients and
    natural gradients of a whole network (two layers and a log_std), as lists.
    """
    gen = torch.Generator().manual_seed(seed)
    a = torch.randn(batch, n_in, generator=gen) + 0.3
    g = g_scale * torch.randn(batch, n_out, generator=gen)
    A, G = _spd(n_in + 1, gen, 1.0), _spd(n_out, gen, g_scale**2)
    shapes = [(n_out, n_in + 1), (n_in, n_out + 1), (n_out,)]
    grads = [torch.randn(s, generator=gen) for s in shapes]
    # Natural gradients are the gradients through a positive-definite map: ⟨grad, nat⟩ > 0.
    nat_grads = [x * (1.0 + torch.rand(x.shape, generator=gen)) * 40.0 for x in grads]
    return {
        "a": a,
        "g": g.contiguous(),
        "A": A,
        "G": G,
        "A_old": _spd(n_in + 1, gen, 1.0),
        "G_old": _spd(n_out, gen, g_scale**2),
        "grad": torch.randn(n_out, n_in + 1, generator=gen) * g_scale,
        "grads": grads,
        "nat_grads": nat_grads,
    }


# The autograder's own batches: every case again, built the same way from other seeds,
# named ``SEALED + name`` (grader/checks.py).
SEALED_SEED_OFFSET = 1000


def build_cases() -> dict[str, dict]:
    """Every frozen batch, by name (and the linear systems that conjugate gradient solves),
    and each one's sealed twin."""
    handout = _cases(seed_offset=0)
    sealed = _cases(seed_offset=SEALED_SEED_OFFSET)
    return {**handout, **{SEALED + name: case for name, case in sealed.items()}}


def _cases(seed_offset: int) -> dict[str, dict]:
    def seed(n: int) -> int:
        return n + seed_offset

    return {
        "discrete": _case(*DISCRETE, seed=seed(1)),
        "box": _case(*BOX, seed=seed(2)),
        "ratio_one": _case(*DISCRETE, seed=seed(3), log_ratio=0.0),
        "above_pos": _case(*DISCRETE, seed=seed(4), log_ratio=0.7, adv_sign=1.0),
        "above_neg": _case(*DISCRETE, seed=seed(5), log_ratio=0.7, adv_sign=-1.0),
        "below_pos": _case(*BOX, seed=seed(6), log_ratio=-0.7, adv_sign=1.0),
        "below_neg": _case(*BOX, seed=seed(7), log_ratio=-0.7, adv_sign=-1.0),
        "kl_discrete": _kl_case(*DISCRETE, seed=seed(8), scale=0.5),
        "kl_box": _kl_case(*BOX, seed=seed(9), scale=0.1),
        "confident": _case(*DISCRETE, seed=seed(3), log_ratio=0.0, confidence=5.0),
        "spd8": _spd_system(8, seed=seed(10)),
        "spd20": _spd_system(20, seed=seed(11)),
        "steps_discrete": _steps_case(*DISCRETE, seed=seed(12)),
        "steps_box": _steps_case(*BOX, seed=seed(13)),
        "steps_no_ends": _steps_case(*DISCRETE, seed=seed(14), ends={}),
        "episodes_discrete": _episodes_case(*DISCRETE, seed=seed(15)),
        "episodes_box": _episodes_case(*BOX, seed=seed(16), lengths=(12, 3, 25)),
        "gae_discrete": _gae_case(*DISCRETE, seed=seed(17)),
        "gae_box": _gae_case(*BOX, seed=seed(18)),
        # Later rollouts, for an update called on a new batch each time.
        "gae_discrete_2": _gae_case(*DISCRETE, seed=seed(21)),
        "gae_discrete_3": _gae_case(*DISCRETE, seed=seed(22)),
        "kfac_narrow": _kfac_case(seed=seed(19), batch=64, n_in=4, n_out=3, g_scale=0.05),
        "kfac_wide": _kfac_case(seed=seed(20), batch=40, n_in=7, n_out=2, g_scale=0.01),
    }
