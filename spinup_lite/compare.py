"""Is your run the reference's, digit for digit? If not, from which epoch do they differ?

    python -m spinup_lite.compare data/ref_ppo/ref_ppo_s0 results/runs/CartPole-v1/ppo/seed0

Two runs with the same settings and seed write the same progress.txt on a machine that the
reference runs reproduce on (results/machine.json). On another CPU the kernels round
differently, training amplifies it, and the curves part after a few epochs: that is
rounding, not a bug. The same distribution of curves is what to expect there, so compare
the curve with the reference's band (results/, or the grader) instead.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .machine import reproduced_here
from .plot import NOT_SETTINGS, read_progress

# What changes where or how a run is shown, not its numbers; and its length, unless the
# learning rate anneals over it: a shorter run is compared on the epochs it has.
NOT_COMPARED = NOT_SETTINGS - {"seed", "num_procs"} | {"progress", "tensorboard", "epochs"}
UNTIMED = "Time"  # the one column that differs between identical runs


def settings_differ(run: Path, reference: Path) -> list[str]:
    """The settings (config.json) in which the two runs differ, each as a phrase: of those
    both record (a run made before a setting existed has its default)."""
    mine, theirs = (json.loads((p / "config.json").read_text()) for p in (run, reference))
    ignored = NOT_COMPARED - ({"epochs"} if mine.get("anneal_lr") else set())
    keys = sorted((mine.keys() & theirs.keys()) - ignored)
    return [
        f"{k}: yours {mine.get(k)!r}, the reference's {theirs.get(k)!r}"
        for k in keys
        if mine.get(k) != theirs.get(k)
    ]


def first_difference(run: Path, reference: Path) -> tuple[int, str] | None:
    """The first epoch whose row differs between the two progress.txt files, and how (None:
    the same rows, over the epochs both have)."""
    mine, theirs = (read_progress(p / "progress.txt") for p in (run, reference))
    columns = [c for c in theirs if c in mine and c != UNTIMED]
    epochs = min(len(mine[columns[0]]), len(theirs[columns[0]]))
    for epoch in range(epochs):
        for c in columns:
            a, b = mine[c][epoch], theirs[c][epoch]
            if not (a == b or (np.isnan(a) and np.isnan(b))):
                return epoch, f"{c} {a:.6g} against {b:.6g}"
    return None


def compare(run: Path, reference: Path) -> str:
    """What :func:`main` prints: the verdict, and what it means on this machine."""
    differ = settings_differ(run, reference)
    if differ:
        return "Not the same run: the settings differ (" + "; ".join(differ) + ")."
    epochs = len(read_progress(run / "progress.txt")["Epoch"])
    found = first_difference(run, reference)
    if found is None:
        return (
            f"The same as the reference for all {epochs} epochs of your run, digit for digit "
            "(as progress.txt records them)."
        )
    epoch, how = found
    if epoch:
        verdict = f"the same as the reference for epochs 0 to {epoch - 1}; from epoch {epoch}"
        verdict = f"Your run is {verdict} it differs ({how})."
    else:
        verdict = f"Your run differs from the reference from epoch 0 ({how})."
    here, which = reproduced_here()
    if here:
        return (
            f"{verdict} {which}: here the two must agree, so the difference comes from the "
            "code or the settings."
        )
    return (
        f"{verdict} {which}: another CPU's kernels round differently and training amplifies "
        "it, so runs part after a few epochs. That is rounding, not a bug: compare your curve "
        "with the reference's band instead (results/README.md, python -m grader)."
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m spinup_lite.compare", description=__doc__.splitlines()[0]
    )
    parser.add_argument("run", help="your run's folder (holding progress.txt and config.json)")
    parser.add_argument("reference", help="the reference run's folder, e.g. results/runs/...")
    args = parser.parse_args(argv)
    for folder in (args.run, args.reference):
        for name in ("progress.txt", "config.json"):
            if not (Path(folder) / name).is_file():
                print(f"error: no {name} in {folder}", file=sys.stderr)
                return 2
    print(compare(Path(args.run), Path(args.reference)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
