"""What a run or a measurement was made on: the CPU, its vector extensions, torch's kernels.

Runs reproduce bit for bit only where these match (``SAME_MACHINE``): another CPU's
kernels round differently, and training amplifies the difference. results/machine.json
lists the machines the committed runs reproduce on.
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

# What has to match for a run to reproduce bit for bit.
SAME_MACHINE = ("cpu", "arch", "torch", "torch_cpu_capability")
REPRODUCED_ON = Path(__file__).resolve().parents[1] / "results" / "machine.json"


def cpuinfo(*keys: str) -> str:
    """The value of /proc/cpuinfo's first line that starts with one of ``keys`` ("" where
    there is none, or no /proc/cpuinfo)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return ""
    return next((ln.partition(":")[2].strip() for ln in lines if ln.startswith(keys)), "")


def cpu_flags() -> set[str]:
    return set(cpuinfo("flags", "Features").split())


def machine() -> dict:
    """What a measurement was made on: the CPU, its vector extensions, torch's kernels."""
    import torch  # here: reading results/machine.json needs no torch

    model = cpuinfo("model name")
    flags = cpu_flags()
    return {
        "cpu": model or platform.processor() or platform.machine(),
        "arch": platform.machine(),
        "vector": sorted(f for f in flags if f in {"avx2", "avx512f", "asimd", "sve"}),
        "torch": torch.__version__,
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "python": platform.python_version(),
    }


def same_machine(a: dict, b: dict) -> bool:
    return all(a.get(k) == b.get(k) for k in SAME_MACHINE)


def reproduced_here() -> tuple[bool, str]:
    """Whether this machine is one the committed runs reproduce on, and a sentence saying
    which machines those are."""
    here = machine()
    known = (
        json.loads(REPRODUCED_ON.read_text())["reproduced_on"] if REPRODUCED_ON.is_file() else []
    )
    names = "; ".join(
        f"{m['cpu']} ({m['torch_cpu_capability']}, torch {m['torch']})" for m in known
    )
    return any(same_machine(here, m) for m in known), (
        f"results/ reproduces bit for bit on {names or 'no recorded machine'}; this is "
        f"{here['cpu']} ({here['torch_cpu_capability']}, torch {here['torch']})"
    )
