"""Vanilla policy gradient (REINFORCE with a learned baseline), the training loop.

The update is the lab: ``labs/vpg.py``.

    for k = 0, 1, 2, ...:
        collect trajectories D_k by running pi_k in the environment
        compute rewards-to-go R_t and GAE advantages A_t with the current V
        update_rule: one gradient step on  -mean(log pi(a_t|s_t) A_t),
                     then fit V to R_t by mean-squared error
"""

from __future__ import annotations

from torch.optim import Adam

from .common import close_run, collect_experience, end_epoch, start_run


def vpg(
    impl,
    env_id: str,
    hidden_sizes=(32, 32),
    activation: str = "tanh",
    seed: int = 0,
    steps_per_epoch: int = 4000,
    epochs: int = 50,
    gamma: float = 0.99,
    pi_lr: float = 3e-4,
    vf_lr: float = 1e-3,
    train_v_iters: int = 80,
    lam: float = 0.97,
    max_ep_len: int = 1000,
    output_dir: str | None = None,
    quiet: bool = False,
) -> list[dict]:
    """Train VPG with ``impl.update_rule``; returns the logged rows, one per epoch.

    The arguments mean what they mean for :func:`spinup_lite.algos.ppo.ppo`;
    VPG takes exactly one policy step per epoch, so it has no train_pi_iters,
    clip_ratio or target_kl.
    """
    config = dict(locals(), algo="vpg", impl=getattr(impl, "__file__", str(impl)))
    run = start_run(config)
    pi_optimizer = Adam(run.ac.pi.parameters(), lr=pi_lr, fused=True)
    vf_optimizer = Adam(run.ac.v.parameters(), lr=vf_lr, fused=True)
    try:
        for epoch in range(epochs):
            collect_experience(run)
            impl.update_rule(
                run.buf.get(), pi_optimizer, vf_optimizer, run.logger, run.ac, train_v_iters
            )
            end_epoch(run, epoch)
    finally:
        close_run(run)
    return run.history
