"""PPO-Clip, the training loop (the update itself is the lab: ``labs/ppo.py``).

for k = 0, 1, 2, ...:
    collect trajectories D_k by running pi_k in the environment
    compute rewards-to-go R_t and GAE advantages A_t with the current V
    update_rule: maximise the clipped surrogate over D_k (Adam, early-stopped
                 on KL), then fit V to R_t by mean-squared error
"""

from __future__ import annotations

from torch.optim import Adam

from .common import close_run, collect_experience, end_epoch, start_run


def ppo(
    impl,
    env_id: str,
    hidden_sizes=(32, 32),
    activation: str = "tanh",
    seed: int = 0,
    steps_per_epoch: int = 4000,
    epochs: int = 50,
    gamma: float = 0.99,
    clip_ratio: float = 0.2,
    pi_lr: float = 3e-4,
    vf_lr: float = 1e-3,
    train_pi_iters: int = 80,
    train_v_iters: int = 80,
    lam: float = 0.97,
    max_ep_len: int = 1000,
    target_kl: float = 0.01,
    output_dir: str | None = None,
    quiet: bool = False,
) -> list[dict]:
    """Train PPO-Clip with ``impl.update_rule``; returns the logged rows, one per epoch.

    Args:
        impl: a module with ``loss_pi_fn``, ``loss_v_fn`` and ``update_rule`` (labs/ or solutions/).
        env_id: any Gymnasium id (old ids such as LunarLander-v2 are mapped).
        hidden_sizes, activation: the MLP of both actor and critic.
        steps_per_epoch: env steps per epoch, summed over all MPI processes.
        gamma, lam: discount and GAE-λ.
        clip_ratio: ε in clip(r, 1 − ε, 1 + ε).
        pi_lr, vf_lr: Adam learning rates of the policy and of the value function.
        train_pi_iters, train_v_iters: gradient steps per epoch, each on the full batch.
        target_kl: the policy loop stops once the mean KL exceeds 1.5 × target_kl.
        max_ep_len: episodes are cut (and bootstrapped) after this many steps.
        output_dir: where progress.txt, config.json and model.pt go (None: nowhere).
    """
    config = dict(locals(), algo="ppo", impl=getattr(impl, "__file__", str(impl)))
    run = start_run(config)
    pi_optimizer = Adam(run.ac.pi.parameters(), lr=pi_lr, fused=True)
    vf_optimizer = Adam(run.ac.v.parameters(), lr=vf_lr, fused=True)
    try:
        for epoch in range(epochs):
            collect_experience(run)
            impl.update_rule(
                run.buf.get(),
                pi_optimizer,
                vf_optimizer,
                run.logger,
                run.ac,
                clip_ratio,
                train_pi_iters,
                train_v_iters,
                target_kl,
            )
            end_epoch(run, epoch, extra_columns=("ClipFrac", "StopIter"))
    finally:
        close_run(run)
    return run.history
