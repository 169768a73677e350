"""The notebook kernel the grader starts: ipykernel, bound to die with the notebook worker.

    python -m grader.kernel -f CONNECTION_FILE

nbclient starts the kernel, so the grader cannot give it the parent-death
signal itself; the kernel takes it here, before running any cell, from the pid
that ``GRADER_KERNEL_PARENT`` names (the notebook worker, which dies with the grader).
"""

from __future__ import annotations

import os
import runpy

from grader.limits import die_with_parent

if __name__ == "__main__":
    die_with_parent(int(os.environ["GRADER_KERNEL_PARENT"]))
    runpy.run_module("ipykernel_launcher", run_name="__main__", alter_sys=True)
