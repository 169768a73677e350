import subprocess
import sys

import numpy as np
import pytest
import torch

from spinup_lite import mpi

from .helpers import ROOT, script_env


def test_single_process_helpers_are_exact_and_do_not_load_mpi():
    code = (
        "import sys, numpy as np, torch\n"
        "from spinup_lite import mpi\n"
        "net = torch.nn.Linear(2, 2); net.weight.grad = torch.ones(2, 2)\n"
        "w = net.weight.detach().clone()\n"
        "mpi.sync_params(net); mpi.mpi_avg_grads(net)\n"
        "assert torch.equal(net.weight, w) and torch.equal(net.weight.grad, torch.ones(2, 2))\n"
        "assert mpi.proc_id() == 0 and mpi.num_procs() == 1 and mpi.mpi_avg(3.5) == 3.5\n"
        "assert 'mpi4py' not in sys.modules, 'mpi4py was imported in a lone process'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, env=script_env())


def test_statistics_on_one_process():
    x = np.array([1.0, 2.0, 4.0])
    mean, std, lo, hi = mpi.mpi_statistics_scalar(x, with_min_and_max=True)
    assert (mean, lo, hi) == (x.mean(), 1.0, 4.0)
    assert np.isclose(std, x.std())
    assert all(np.isnan(v) for v in mpi.mpi_statistics_scalar([], with_min_and_max=True))


def test_mpi_fork_is_a_no_op_for_one_process():
    mpi.mpi_fork(1)  # would exit the test process otherwise


def test_mpi_avg_grads_leaves_modules_without_grads_alone():
    net = torch.nn.Linear(2, 2)
    mpi.mpi_avg_grads(net)
    assert net.weight.grad is None


@pytest.mark.mpi
def test_helpers_and_buffer_across_two_processes():
    script = ROOT / "tests" / "mpi_scripts" / "check_mpi.py"
    result = subprocess.run(
        [mpi.find_mpiexec(), "-n", "2", sys.executable, str(script)],
        env=script_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.count(": ok") == 2
