"""The TRPO lab's reference pieces against the mathematics they stand for: the Fisher-vector
product against the Hessian of the KL formed explicitly, conjugate gradient against a direct
solve, and the plumbing helpers."""

import pytest
import torch

from grader.cases import build_ac, build_cases
from spinup_lite.algos.lab import old_policy
from spinup_lite.flat import flat_grad, get_flat_params, set_flat_params
from spinup_lite.impl import load_impl

CASES = build_cases()
TRPO = load_impl("trpo", "solutions")


def explicit_kl_hessian(ac, data, old) -> torch.Tensor:
    """∇²KL̄ at the actor's current parameters, [P, P], formed with autograd (fine for a
    network this small, never in training)."""
    params = dict(ac.pi.named_parameters())
    names, shapes = list(params), [p.shape for p in params.values()]
    sizes = [p.numel() for p in params.values()]

    def kl_at(flat):
        weights = {n: c.view(s) for n, c, s in zip(names, torch.split(flat, sizes), shapes)}
        pi = torch.func.functional_call(ac.pi, weights, (data["obs"],))[0]
        kl = torch.distributions.kl_divergence(old, pi)
        return (kl.sum(-1) if kl.dim() > 1 else kl).mean()

    return torch.autograd.functional.hessian(kl_at, get_flat_params(ac.pi))


@pytest.mark.parametrize("case", ["ratio_one", "box", "kl_discrete"])
@pytest.mark.parametrize("damping", [0.1, 0.5])
def test_the_fisher_vector_product_is_the_kl_hessian_times_v(case, damping):
    ac = build_ac(CASES[case])
    data = CASES[case]["data"]
    old = old_policy(build_ac(CASES[case], "old_state_dict") if case == "kl_discrete" else ac, data)
    hessian = explicit_kl_hessian(ac, data, old)
    size = hessian.shape[0]
    for seed in range(3):
        v = torch.randn(size, generator=torch.Generator().manual_seed(seed))
        got = TRPO.fisher_vector_product(data, ac, old, v, damping)
        want = hessian @ v + damping * v
        torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-6)


def test_at_the_old_policy_the_kl_hessian_is_the_fisher_matrix():
    # F = E[∇log π(a|s) ∇log π(a|s)ᵀ], a ~ π: for a Categorical, summed over the actions.
    ac = build_ac(CASES["ratio_one"])
    obs = CASES["ratio_one"]["data"]["obs"][:32]
    data = {"obs": obs}
    hessian = explicit_kl_hessian(ac, data, old_policy(ac, data))
    params = list(ac.pi.parameters())
    fisher = torch.zeros_like(hessian)
    for s in obs:
        pi, _ = ac.pi(s[None])
        for a in range(pi.probs.shape[-1]):
            g = flat_grad(pi.log_prob(torch.tensor([a])).sum(), params, retain_graph=True)
            fisher += pi.probs[0, a].detach() * torch.outer(g, g)
    torch.testing.assert_close(hessian, fisher / len(obs), rtol=1e-3, atol=1e-6)


@pytest.mark.parametrize("system", ["spd8", "spd20"])
def test_conjugate_gradient_solves_in_as_many_iterations_as_dimensions(system):
    a, b = CASES[system]["A"].double(), CASES[system]["b"].double()
    x = TRPO.conjugate_gradient(lambda v: a @ v, b, len(b))
    torch.testing.assert_close(x, torch.linalg.solve(a, b), rtol=1e-5, atol=1e-6)


def test_conjugate_gradients_error_shrinks_with_every_iteration():
    # CG minimises the A-norm of the error over a growing space: it never grows.
    a, b = CASES["spd20"]["A"].double(), CASES["spd20"]["b"].double()
    exact = torch.linalg.solve(a, b)
    errors = []
    for k in range(1, 21):
        e = TRPO.conjugate_gradient(lambda v: a @ v, b, k) - exact
        errors.append(float(e @ a @ e))
    assert all(later <= earlier + 1e-12 for earlier, later in zip(errors, errors[1:]))
    assert errors[-1] < 1e-9 < errors[0]


def test_parameters_go_out_as_a_vector_and_back_unchanged():
    ac = build_ac(CASES["box"])
    theta = get_flat_params(ac.pi)
    assert theta.shape == (sum(p.numel() for p in ac.pi.parameters()),)
    set_flat_params(ac.pi, theta + 1.0)
    assert torch.equal(get_flat_params(ac.pi), theta + 1.0)
    theta[0] = 99.0  # a copy: writing into it leaves the network alone
    assert get_flat_params(ac.pi)[0] != 99.0


def test_writing_into_the_vector_given_leaves_the_network_alone():
    ac = build_ac(CASES["box"])
    theta = get_flat_params(ac.pi)
    set_flat_params(ac.pi, theta)
    theta += 1.0
    assert not torch.equal(get_flat_params(ac.pi), theta)
