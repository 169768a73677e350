"""A network's parameters as one flat vector: the plumbing of second-order methods.

TRPO's conjugate gradient and line search work on θ as a single [P] vector
(P, the number of parameters, summed over every weight and bias). These
helpers turn a module's parameters, or their gradients, into that vector and
back, in the order of ``module.parameters()``.
"""

from __future__ import annotations

import torch
from torch.nn.utils import parameters_to_vector, vector_to_parameters


def flat_grad(y: torch.Tensor, params, **kwargs) -> torch.Tensor:
    """The gradient of the scalar ``y`` with respect to ``params``, as one [P] vector.

    ``kwargs`` go to ``torch.autograd.grad``: ``create_graph=True`` makes the
    result differentiable again (a Hessian-vector product needs that).
    """
    grads = torch.autograd.grad(y, list(params), **kwargs)
    return torch.cat([g.reshape(-1) for g in grads])


def get_flat_params(module: torch.nn.Module) -> torch.Tensor:
    """``module``'s parameters as one [P] vector (a copy, outside the graph)."""
    return parameters_to_vector(module.parameters()).detach().clone()


def set_flat_params(module: torch.nn.Module, flat: torch.Tensor) -> None:
    """Write the [P] vector ``flat`` into ``module``'s parameters.

    ``vector_to_parameters`` makes each parameter a view of the vector it is
    given, so it is given a copy: a later write into ``flat`` leaves the network alone.
    """
    vector_to_parameters(flat.detach().clone(), module.parameters())
