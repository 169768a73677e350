"""What a run needs to go on where it stopped (``train.py --exp_name X --resume``).

model.pt holds the policy that collected an epoch. At each epoch's end, after its row,
every process also saves the rest to its run folder (``resume.pt``; ``resume_<rank>.pt``
for the others under MPI): the networks after the update, the optimisers, the lab's
state (``ctx.state``), the observation and reward statistics, every random stream (the
acting policy's, torch's, numpy's, Python's, each env's), the best return so far, the
rows logged and the epoch. A resumed run starts at the next epoch, and progress.txt gets
its next rows.

With one env per process every epoch starts its episodes afresh, so the resumed run is
the uninterrupted one, bit for bit on the same machine. With several, episodes run on
from one epoch into the next: the envs themselves are saved where they can be (the
classic-control envs pickle), and otherwise the resumed run starts its episodes afresh,
and says so.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import random
import time

import numpy as np
import torch

from ..mpi import proc_id


def state_path(output_dir: str) -> str:
    rank = proc_id()
    return os.path.join(output_dir, "resume.pt" if rank == 0 else f"resume_{rank}.pt")


def optimizers(ctx) -> dict:
    return {k: v for k, v in vars(ctx).items() if isinstance(v, torch.optim.Optimizer)}


def _pickled_env(env) -> bytes | None:
    """The vector env with its sub-envs' state, where it pickles (in this process only)."""
    if env.num_envs == 1 or not hasattr(env, "envs"):
        return None  # one env starts each epoch afresh; an async env's are elsewhere
    try:
        return pickle.dumps(env)
    except Exception:  # noqa: BLE001 - Box2D, MuJoCo: their state does not pickle
        return None


def save(run, ctx, epoch: int) -> None:
    """Save what the run needs to go on at ``epoch + 1`` (see the module's docstring)."""
    if run.output_dir is None or not run.resumable:
        return
    env = _pickled_env(run.env)
    state = {
        "next_epoch": epoch + 1,
        "ac": run.ac.state_dict(),
        "optimizers": {k: opt.state_dict() for k, opt in optimizers(ctx).items()},
        "lab_state": ctx.state,
        "obs_norm": run.obs_norm,
        "reward_scale": run.reward_scale,
        "rng": run.rng.bit_generator.state,
        "torch_rng": torch.get_rng_state(),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "env_rngs": [g.bit_generator.state for g in run.env.get_attr("np_random")],
        "env": env,
        "episodes": run.episodes if env is not None else None,
        "best_ret": run.best_ret,
        "history": run.history,
        "elapsed": time.time() - run.start_time,
    }
    path = state_path(run.output_dir)
    try:
        torch.save(state, path + ".part")
    except Exception as exc:  # noqa: BLE001 - e.g. a lambda the lab keeps in ctx.state
        # Resuming is a convenience: a state that cannot be saved must not stop the run.
        with contextlib.suppress(FileNotFoundError):
            os.remove(path + ".part")
        run.resumable = False
        if run.logger.is_root:
            print(f"Note: this run cannot be resumed: its state does not save ({exc}).")
        return
    os.replace(path + ".part", path)  # a kill while saving leaves the last epoch's


def restore(run, ctx) -> int:
    """Put the saved state back into ``run`` and ``ctx``; the epoch to go on from."""
    path = state_path(run.output_dir)
    state = torch.load(path, weights_only=False)  # this run's own file, written by save()
    run.ac.load_state_dict(state["ac"])
    for name, opt in optimizers(ctx).items():
        opt.load_state_dict(state["optimizers"][name])
    ctx.state = state["lab_state"]
    run.obs_norm, run.reward_scale = state["obs_norm"], state["reward_scale"]
    run.rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    np.random.set_state(state["numpy_rng"])
    random.setstate(state["python_rng"])
    if state["env"] is not None:
        run.env.close()
        run.env, run.episodes = pickle.loads(state["env"]), state["episodes"]
    else:
        generators = []
        for saved in state["env_rngs"]:
            g = np.random.default_rng()
            g.bit_generator.state = saved
            generators.append(g)
        run.env.set_attr("np_random", generators)
        if run.env.num_envs > 1 and run.logger.is_root:
            print(
                "Note: this env's state cannot be saved, so the resumed run starts its "
                "episodes afresh (the same kind of run, not the same numbers).",
                flush=True,
            )
    run.best_ret, run.history = state["best_ret"], state["history"]
    run.start_time = time.time() - state["elapsed"]
    run.logger.keep_rows(state["next_epoch"])
    return state["next_epoch"]


def saved_epochs(output_dir: str) -> int | None:
    """How many epochs the run in ``output_dir`` saved a resume state after (None: none)."""
    path = os.path.join(output_dir, "resume.pt")
    if not os.path.isfile(path):
        return None
    return torch.load(path, weights_only=False)["next_epoch"]
