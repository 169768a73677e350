"""The one training loop that every lab runs; the update inside it is the student's.

for k = 0, 1, 2, ...:                          (one epoch: steps_per_epoch env steps)
    start every env on a fresh episode
    for each rollout of the epoch:            (one per epoch, or A2C's n_steps each)
        (--anneal_lr: every learning rate is its setting × the fraction of updates left)
        collect trajectories D_k by running pi_k in the environment
        compute rewards-to-go R_t and GAE advantages A_t with the current V
        update: the lab's update_rule, on D_k (see spinup_lite/algos/<lab>.py)
    log the epoch's row
"""

from __future__ import annotations

from ..envs import resolve_env_id
from ..pixels import preprocessing
from . import resume as resume_state
from .common import (
    close_run,
    collect_experience,
    end_epoch,
    start_episodes,
    start_run,
    stop_episodes,
)
from .lab import Lab, UpdateContext, anneal_learning_rates, old_policy


def train(
    lab: Lab,
    impl,
    env_id: str,
    activation: str = "tanh",
    seed: int = 0,
    num_envs: int | None = None,
    vector: str = "sync",
    preprocess: bool = True,
    output_dir: str | None = None,
    quiet: bool = False,
    progress: str = "table",
    tensorboard: bool = False,
    on_epoch=None,
    resume: bool = False,
    **settings,
) -> list[dict]:
    """Train ``lab`` with the student's ``impl``; returns the logged rows, one per epoch.

    Args:
        lab: the lab's declaration (``spinup_lite.algos.LABS[name]``).
        impl: a module with the lab's functions (labs/, solutions/ or a student's file).
        env_id: any Gymnasium id (old ids such as LunarLander-v2 are mapped).
        activation: between the hidden layers of both actor and critic (their widths,
            ``hidden_sizes``, are a setting).
        seed: seeds torch, numpy, the env's reset and its action space.
        num_envs, vector: the env copies each process steps together (None: the lab's
            default, ``lab.num_envs``), and how: ``"sync"`` (one after another) or
            ``"async"`` (a subprocess each).
        preprocess: wrap the env in its preprocessing stack, if it has one
            (:data:`spinup_lite.pixels.PREPROCESSING`: CarRacing's crop, grayscale,
            action repeat and frame stack); recorded in config.json and model.pt.
        output_dir: where progress.txt, config.json, model.pt and model_best.pt go
            (None: nowhere).
        quiet: don't print the epoch table.
        progress: ``"table"`` prints the table each epoch; ``"bar"`` one line with an ETA.
        tensorboard: also write the table to ``<output_dir>/tb`` for TensorBoard.
        on_epoch: if given, called as ``on_epoch(epoch, ac, obs_norm)`` after each epoch's
            update, ``obs_norm`` the ``--norm_obs`` statistics or None (the grader saves
            snapshots of the policy with it).
        resume: go on from the state the run in ``output_dir`` saved after its last
            finished epoch (:mod:`spinup_lite.algos.resume`), appending to its progress.txt.
        settings: any of the lab's settings (the fields of ``lab.settings``: a
            :class:`~spinup_lite.algos.lab.LoopSettings`), by name; the rest keep the
            lab's defaults.
    """
    settings = lab.resolve(settings)
    config = dict(
        algo=lab.name,
        impl=getattr(impl, "__file__", str(impl)),
        env_id=env_id,
        activation=activation,
        seed=seed,
        num_envs=lab.num_envs if num_envs is None else num_envs,
        vector=vector,
        preprocess=preprocess,
        wrappers=preprocessing(resolve_env_id(env_id, quiet=True), preprocess),
        output_dir=output_dir,
        quiet=quiet,
        progress=progress,
        tensorboard=tensorboard,
        **{**settings, "hidden_sizes": list(settings["hidden_sizes"])},
    )
    run = start_run(config, rollout_steps=settings.get("n_steps"), lab=lab, resume=resume)
    ctx = UpdateContext.build(lab, run.ac, run.logger, settings)
    first = resume_state.restore(run, ctx) if resume else 0
    batch = lab.batch_of(run.buf)
    updates = settings["epochs"] * run.rollouts_per_epoch
    try:
        for epoch in range(first, settings["epochs"]):
            start_episodes(run)
            measured = None
            for rollout in range(run.rollouts_per_epoch):
                if settings["anneal_lr"]:
                    done = epoch * run.rollouts_per_epoch + rollout
                    anneal_learning_rates(lab, ctx, 1.0 - done / updates)
                collect_experience(run)
                if rollout == run.rollouts_per_epoch - 1 and run.output_dir is not None:
                    # model.pt will hold the policy that collected the epoch's last rollout.
                    measured = {k: v.detach().clone() for k, v in run.ac.state_dict().items()}
                data = batch()
                ctx.pi_old = old_policy(run.ac, data)
                run.logger.updating()
                lab.update(impl, data, ctx)
            stop_episodes(run)
            end_epoch(run, epoch, lab.columns, measured, critic=lab.critic)
            resume_state.save(run, ctx, epoch)
            if on_epoch is not None:
                on_epoch(epoch, run.ac, run.obs_norm)
    finally:
        close_run(run)
    return run.history
