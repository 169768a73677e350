"""Helpers for running one experiment across several processes with MPI.

Every function here is exact and free with a single process: mpi4py is only
imported when the script was started under ``mpiexec`` (that is what
``--cpu N`` does through :func:`mpi_fork`). So a student who never passes
``--cpu`` never loads MPI at all.

Data parallelism works like Spinning Up's: each process runs its own copy of
the environment and collects ``steps_per_epoch / N`` steps, the gradients are
averaged across processes before each optimiser step, and the parameters
start identical (:func:`sync_params`), so they stay identical.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from functools import cache

import numpy as np
import torch

# Environment variables that MPI launchers set in each process they start.
_SIZE_VARS = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS", "PMIX_SIZE")


@cache
def _comm():
    """The world communicator, or None when this is a lone process."""
    if not any(int(os.environ.get(var, "1")) > 1 for var in _SIZE_VARS):
        return None
    from mpi4py import MPI

    return MPI.COMM_WORLD


def proc_id() -> int:
    """Rank of this process (0 for a lone process)."""
    comm = _comm()
    return 0 if comm is None else comm.Get_rank()


def num_procs() -> int:
    """Number of processes taking part in the run."""
    comm = _comm()
    return 1 if comm is None else comm.Get_size()


def find_mpiexec() -> str:
    """Path of ``mpiexec``: the one next to this Python first (the mpich wheel), then PATH."""
    beside_python = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    if os.access(beside_python, os.X_OK):
        return beside_python
    found = shutil.which("mpiexec") or shutil.which("mpirun")
    if found is None:
        raise RuntimeError(
            "--cpu needs mpiexec, and none was found. Install it into this environment with "
            "'pip install mpich mpi4py' (no system MPI needed)."
        )
    return found


def mpi_fork(n: int) -> None:
    """Re-launch the current script under ``mpiexec -n n`` and exit when it ends.

    Call it first thing in a script. With ``n <= 1``, or inside a process that
    was already launched this way, it does nothing. The parent passes Ctrl-C on
    and waits for the children, so they can save their work before the shell
    prompt comes back.
    """
    if n <= 1 or os.environ.get("SPINUP_LITE_IN_MPI") == "1":
        return
    env = dict(os.environ, SPINUP_LITE_IN_MPI="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [find_mpiexec(), "-n", str(n), sys.executable, *sys.argv]
    # mpiexec runs in a session of its own and gets Ctrl-C from us, once: it forwards it to
    # the workers, which save and exit. (Left in the terminal's process group, mpiexec and
    # the workers each get the signal directly and can race into a hang.) The workers
    # never read stdin.
    proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, start_new_session=True)
    while True:
        try:
            sys.exit(proc.wait())
        except KeyboardInterrupt:
            proc.send_signal(signal.SIGINT)  # a second Ctrl-C makes mpiexec abort at once


def mpi_sum(x):
    """Sum of a scalar or array over all processes."""
    comm = _comm()
    if comm is None:
        return x
    scalar = np.isscalar(x)
    buf = np.asarray(x, dtype=np.float64).reshape(-1)
    out = np.empty_like(buf)
    comm.Allreduce(buf, out)
    return out[0] if scalar else out.reshape(np.shape(x))


def mpi_avg(x):
    """Average of a scalar, array or tensor over all processes (a tensor stays a tensor)."""
    if _comm() is None:
        return x
    if isinstance(x, torch.Tensor):
        return torch.as_tensor(mpi_sum(x.detach().numpy()) / num_procs(), dtype=x.dtype)
    return mpi_sum(x) / num_procs()


def mpi_statistics_scalar(x, with_min_and_max: bool = False):
    """Mean and std (and optionally min and max) of ``x`` pooled over all processes.

    Returns NaN statistics, rather than raising, when no process holds any data,
    for example when no episode finished during an epoch.
    """
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    total, n = mpi_sum(np.array([x.sum(), len(x)]))
    if n == 0:
        return (np.nan,) * (4 if with_min_and_max else 2)
    mean = total / n
    std = np.sqrt(mpi_sum(np.sum((x - mean) ** 2)) / n)
    if not with_min_and_max:
        return mean, std
    local_min = x.min() if len(x) else np.inf
    local_max = x.max() if len(x) else -np.inf
    comm = _comm()
    if comm is not None:
        from mpi4py import MPI

        local_min = comm.allreduce(local_min, op=MPI.MIN)
        local_max = comm.allreduce(local_max, op=MPI.MAX)
    return mean, std, local_min, local_max


def mpi_avg_grads(module: torch.nn.Module) -> None:
    """Replace each parameter's gradient by its average over all processes (in place).

    All gradients travel in one flat float32 message, not one message per tensor.
    """
    comm = _comm()
    if comm is None:
        return
    grads = [p.grad for p in module.parameters() if p.grad is not None]
    if not grads:
        return
    flat = torch.cat([g.reshape(-1) for g in grads])
    buf = flat.numpy()
    from mpi4py import MPI

    comm.Allreduce(MPI.IN_PLACE, buf, op=MPI.SUM)
    flat /= comm.Get_size()
    offset = 0
    for g in grads:
        g.copy_(flat[offset : offset + g.numel()].view_as(g))
        offset += g.numel()


def sync_params(module: torch.nn.Module) -> None:
    """Copy process 0's parameters to every other process."""
    comm = _comm()
    if comm is None:
        return
    with torch.no_grad():
        for p in module.parameters():
            data = p.data.numpy()
            comm.Bcast(data, root=0)
