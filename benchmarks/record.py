"""Where a benchmark's figures go: results/bench/<name>.json, one record per command line.

Each record holds what was measured (``what``), one sentence with the figures
(``summary``, which README.md's numbers table shows: tools/make_docs.py), the
figures themselves with their spread, the command, the date, the machine (CPU
model, vector extensions, torch's CPU capability, cores) and the versions. A
later run of the same command replaces its record; other commands' stay.
"""

from __future__ import annotations

import datetime
import json
import os
import shlex
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "bench"
PACKAGES = ("torch", "gymnasium", "numpy", "mujoco", "box2d", "mpi4py")


def command() -> str:
    """This process's command line, as a reader would type it from the repository root."""
    script = os.path.relpath(os.path.abspath(sys.argv[0]), ROOT)
    return shlex.join(["python", script, *sys.argv[1:]])


def versions() -> dict:
    found = {"python": sys.version.split()[0]}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return found


def save(name: str, what: str, summary: str, figures: dict) -> Path:
    """Record this run in results/bench/<name>.json (under its command line) and print
    ``summary``. ``figures``: each measured value, as ``{"median": x, "runs": [...]}`` where
    it was repeated."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from spinup_lite.machine import machine

    out = OUT / f"{name}.json"
    records = json.loads(out.read_text()) if out.is_file() else {}
    records[command()] = {
        "what": what,
        "summary": summary,
        "figures": figures,
        "date": datetime.date.today().isoformat(),
        "machine": {**machine(), "cores": os.cpu_count()},
        "versions": versions(),
    }
    OUT.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(records, indent=1, sort_keys=True) + "\n")
    print(f"{summary}\nwrote {out.relative_to(ROOT)}")
    return out


def load_all() -> list[tuple[str, str, dict]]:
    """``(file name, command, record)`` of every record under results/bench/, by file then
    command."""
    rows = []
    for path in sorted(OUT.glob("*.json")):
        for cmd, record in sorted(json.loads(path.read_text()).items()):
            if isinstance(record, dict) and "summary" in record:
                rows.append((path.name, cmd, record))
    return rows
