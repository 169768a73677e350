"""Score a curve run by playing the policies it saved, in the grader's own process.

A training run reports its AverageEpRet from the process that runs the
student's code, and that code could patch the env's rewards, the logger or the
clock. So the curve checks never read it. Instead, the run saves its actor's
weights after a few epochs (``snapshot_epochs``), and the grader, which never
imports student code (nor torch), plays each of them:

- it reads the weights with ``np.load(allow_pickle=False)``, which reads
  arrays and nothing that runs, from an uncompressed ``.npz`` of at most
  5 MB, and refuses any file that is not exactly the actor's weights for the
  settings *it* chose (names, shapes, float32, finite values);
- a run trained with ``norm_obs`` also saves the observation statistics its
  policy has seen, checked the same way, and the grader normalises its
  observations with them, frozen, as test.py does;
- it rebuilds the actor in numpy (``spinup_lite.numpy_policy``) and plays
  ``episodes`` episodes with each, on the grader's own env, sampling actions
  as training does, from seeds that are the same for every run (so a
  student's snapshot and the reference's are played on the same episodes).

A run's score is the mean of those returns over the snapshots and episodes:
the area under its *evaluated* learning curve. All a submission controls is
the weights it trained, which is what is being graded.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path

import numpy as np

from spinup_lite.algos import get_lab
from spinup_lite.envs import make_env
from spinup_lite.numpy_policy import NumpyActor, actor_shapes, normalized

from .sandbox import NotAWorkerFileError, read_worker_file

EVAL_SEED0 = 50_000  # never a training seed: the grading, band and fresh seeds are below
MAX_SNAPSHOT_BYTES = 5_000_000  # the largest actor here is a few hundred kB
OBS_STATS = ("obs_norm.mean", "obs_norm.var")  # a --norm_obs run's snapshot holds these too


class BadSnapshotError(ValueError):
    """A saved policy is missing, or is not the actor's weights."""


def snapshot_epochs(epochs: int, count: int) -> list[int]:
    """The epochs after whose update a run saves its actor: ``count`` of them, evenly
    spaced, the last one the final epoch. For 20 epochs and 4 snapshots: 4, 9, 14, 19."""
    return sorted({max(0, round(epochs * (j + 1) / count) - 1) for j in range(count)})


def snapshot_path(prefix: str, epoch: int) -> Path:
    return Path(f"{prefix}{epoch}.npz")


def save_snapshot(prefix: str, epoch: int, ac, obs_norm=None) -> None:
    """Called in the training process: the actor's weights after ``epoch``'s update, as
    arrays by their ``state_dict`` names, and ``obs_norm``'s statistics (``--norm_obs``)."""
    arrays = {k: v.detach().numpy() for k, v in ac.pi.state_dict().items()}
    if obs_norm is not None:
        arrays.update(zip(OBS_STATS, (obs_norm.rms.mean, obs_norm.rms.var)))
    np.savez(snapshot_path(prefix, epoch), **arrays)


class FrozenNormActor:
    """An actor that sees each observation normalised by the statistics saved with it."""

    def __init__(self, actor: NumpyActor, mean: np.ndarray, var: np.ndarray):
        self.actor, self.mean, self.var = actor, mean, var

    def act(self, obs):
        return self.actor.act(normalized(obs, self.mean, self.var))


def load_actor(path: Path, env, settings: dict, rng: np.random.Generator):
    """The actor of ``settings`` on ``env``, with the weights saved at ``path`` (and, where
    ``settings["norm_obs"]``, the observation statistics saved with them)."""
    if not path.exists():
        raise BadSnapshotError("the run saved no policy (was training cut short?)")
    try:  # the training process wrote it: never read through a link, or a pipe
        data = read_worker_file(path, limit=MAX_SNAPSHOT_BYTES)
    except NotAWorkerFileError as exc:
        raise BadSnapshotError(f"that is not a file the training process wrote ({exc})") from None
    if len(data) > MAX_SNAPSHOT_BYTES:
        raise BadSnapshotError(f"the saved policy is over {MAX_SNAPSHOT_BYTES // 1_000_000} MB")
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:  # no compressed member: no zip bomb
            if any(
                m.compress_type != zipfile.ZIP_STORED or m.file_size > MAX_SNAPSHOT_BYTES
                for m in archive.infolist()
            ):
                raise BadSnapshotError("the saved policy is not the actor's weights")
        with np.load(io.BytesIO(data), allow_pickle=False) as saved:
            state = {name: saved[name] for name in saved.files}
    except BadSnapshotError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever the file holds, it is not the weights
        raise BadSnapshotError(
            f"the saved policy could not be read ({type(exc).__name__})"
        ) from None
    want = {
        name: (shape, np.float32)
        for name, shape in actor_shapes(
            env.observation_space, env.action_space, settings.get("hidden_sizes", [32, 32])
        ).items()
    }
    norm_obs = settings.get("norm_obs", False)
    if norm_obs:
        want.update({name: (env.observation_space.shape, np.float64) for name in OBS_STATS})
    if set(state) != set(want):
        what = " and the observation statistics" if norm_obs else ""
        raise BadSnapshotError(f"the saved policy does not have the actor's parameters{what}")
    for name, value in state.items():
        shape, dtype = want[name]
        if not (value.shape == shape and value.dtype == dtype and bool(np.isfinite(value).all())):
            raise BadSnapshotError(
                f"the saved policy's {name} is not a finite {dtype.__name__} array of the "
                "actor's shape"
            )
    if norm_obs and bool((state["obs_norm.var"] < 0).any()):
        raise BadSnapshotError("the saved policy's observation variance is negative")
    stats = [state.pop(name) for name in OBS_STATS] if norm_obs else None
    activation = settings.get("activation", "tanh")
    actor = NumpyActor.from_arrays(state, env.observation_space, env.action_space, activation, rng)
    return actor if stats is None else FrozenNormActor(actor, *stats)


def play(actor: NumpyActor, env, episodes: int, max_ep_len: int, seed: int) -> list[float]:
    """The return of each of ``episodes`` episodes of ``actor``'s stochastic policy, each
    cut at ``max_ep_len`` steps as in training; env resets seeded ``seed``, ``seed + 1``, ..."""
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, steps, over = 0.0, 0, False
        while not over:
            a, _ = actor.act(obs)
            obs, r, terminated, truncated, _ = env.step(a)
            total += float(r)
            steps += 1
            over = terminated or truncated or steps >= max_ep_len
        returns.append(total)
    return returns


def evaluate_run(job: dict) -> list[list[float]]:
    """The returns of every snapshot of a finished run ``job`` (``curves.make_job``'s):
    one list of ``job['evaluation']['episodes']`` returns per snapshot epoch."""
    prefix = job["evaluation"]["prefix"]

    def saved(epoch, env, settings, rng):
        try:
            return load_actor(snapshot_path(prefix, epoch), env, settings, rng)
        except BadSnapshotError as exc:
            raise BadSnapshotError(f"after epoch {epoch}: {exc}") from None

    return evaluate_policies(job, saved)


def evaluate_policies(job: dict, actor_at) -> list[list[float]]:
    """The returns of the policy ``actor_at(epoch, env, settings, rng)`` gives for each of
    ``job``'s snapshot epochs, played as :func:`evaluate_run` plays a run's (``settings``:
    the lab's, resolved; ``rng``: the actor's sampling)."""
    spec = job["evaluation"]
    lab, given = get_lab(job["lab"]), job["settings"]
    # The lab's settings (norm_obs, max_ep_len, the network's shape), with its defaults.
    settings = {
        **lab.resolve({k: v for k, v in given.items() if k in lab.setting_fields()}),
        "activation": given.get("activation", "tanh"),
    }
    env = make_env(job["env_id"], quiet=True)
    try:
        out = []
        for j, epoch in enumerate(spec["epochs"]):
            seed = EVAL_SEED0 + 1000 * j
            actor = actor_at(epoch, env, settings, np.random.default_rng(seed))
            out.append(play(actor, env, spec["episodes"], settings["max_ep_len"], seed))
        return out
    finally:
        env.close()


def run_score(evaluated: list[list[float]]) -> float:
    """A run's learning score: the mean evaluated return over its snapshots."""
    values = [r for snapshot in evaluated for r in snapshot]
    return float(np.mean(values)) if values and all(map(math.isfinite, values)) else -math.inf
