"""Run under ``mpiexec -n 2``: checks the MPI helpers, the buffer's pooled normalisation and
--norm_obs's pooled statistics.

Exits non-zero (with a message) on the first failed check, in any process.
"""

import sys

import numpy as np
import torch

from spinup_lite.buffer import GAEBuffer
from spinup_lite.mpi import (
    mpi_avg,
    mpi_avg_grads,
    mpi_statistics_scalar,
    num_procs,
    proc_id,
    sync_params,
)
from spinup_lite.normalize import ObsNormalizer, RewardScaler


def check(cond, msg):
    if not cond:
        print(f"rank {proc_id()}: FAILED {msg}", flush=True)
        sys.exit(1)


rank = proc_id()
check(num_procs() == 2, f"num_procs() is {num_procs()}")
check(mpi_avg(float(rank)) == 0.5, "mpi_avg of ranks")

# Pooled statistics: rank 0 holds [1, 2], rank 1 holds [3, 4, 5, 6].
x = [1.0, 2.0] if rank == 0 else [3.0, 4.0, 5.0, 6.0]
mean, std, lo, hi = mpi_statistics_scalar(x, with_min_and_max=True)
pooled = np.arange(1.0, 7.0)
check(np.isclose(mean, pooled.mean()) and np.isclose(std, pooled.std()), "pooled mean/std")
check(lo == 1.0 and hi == 6.0, "pooled min/max")
# One process without data (no finished episode there) must not break the others.
mean, std, lo, hi = mpi_statistics_scalar([] if rank == 0 else [2.0, 4.0], True)
check((mean, std, lo, hi) == (3.0, 1.0, 2.0, 4.0), f"stats with an empty process: {mean, std}")
mean, std = mpi_statistics_scalar([])
check(np.isnan(mean) and np.isnan(std), "stats with no data anywhere are NaN")

# Buffer: advantages are normalised with the statistics of both processes together.
buf = GAEBuffer((1,), (), size=3, gamma=0.0, lam=0.0)
for r in [0.0, 1.0, 2.0] if rank == 0 else [10.0, 11.0, 12.0]:
    buf.store([0.0], 0, r, 0.0, 0.0)
buf.finish_path(0.0)
adv = buf.get()["adv"].numpy()
allv = np.array([0.0, 1, 2, 10, 11, 12])
expected = (allv - allv.mean()) / allv.std()
mine = expected[:3] if rank == 0 else expected[3:]
check(np.allclose(adv, mine, atol=1e-5), f"pooled advantage normalisation: {adv} vs {mine}")

# sync_params copies rank 0's weights; mpi_avg_grads averages gradients.
torch.manual_seed(rank)
net = torch.nn.Linear(3, 2)
sync_params(net)
w0 = net.weight.detach().clone()
torch.manual_seed(0)
check(torch.allclose(w0, torch.nn.Linear(3, 2).weight), "sync_params gives rank 0's weights")
for p in net.parameters():
    p.grad = torch.full_like(p, float(rank + 1))
mpi_avg_grads(net)
check(
    all(torch.allclose(p.grad, torch.full_like(p, 1.5)) for p in net.parameters()), "mpi_avg_grads"
)

# --norm_obs: each process counts its own observations, and sync pools them.
norm = ObsNormalizer((1,))
norm(np.array([[0.0], [2.0]]) if rank == 0 else np.array([[4.0], [6.0]]))
norm.sync()
check(
    np.allclose(norm.rms.mean, 3.0, rtol=1e-3) and np.allclose(norm.rms.var, 5.0, rtol=1e-3),
    f"pooled observation statistics: {norm.rms.mean}, {norm.rms.var}",
)
# A second epoch: the pooled statistics are those of all eight observations, as one
# process that saw them all would have.
norm(np.array([[1.0], [3.0]]) if rank == 0 else np.array([[5.0], [13.0]]))
norm.sync()
seen = np.array([0.0, 2, 4, 6, 1, 3, 5, 13])
check(
    np.allclose(norm.rms.mean, seen.mean(), rtol=1e-3)
    and np.allclose(norm.rms.var, seen.var(), rtol=1e-3),
    f"observation statistics pooled over two epochs: {norm.rms.mean}, {norm.rms.var}",
)
# --norm_reward: the discounted returns' statistics are pooled too.
scale = RewardScaler(1, gamma=0.5)
scale(np.array([1.0 if rank == 0 else 3.0]), np.array([False]))
scale.sync()
check(
    np.allclose(scale.rms.mean, 2.0, rtol=1e-3) and np.allclose(scale.rms.var, 1.0, rtol=1e-2),
    f"pooled return statistics: {scale.rms.mean}, {scale.rms.var}",
)
print(f"rank {rank}: ok", flush=True)
