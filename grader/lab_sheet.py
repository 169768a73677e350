"""Reproduce the lab sheet's CartPole-v1 transcripts: results/lab_sheet/.

    python -m grader.lab_sheet            # about 5 minutes on 2 cores
    python -m grader.lab_sheet --no_train # rebuild README.md from the runs there

The lab sheet shows PPO at AverageEpRet 500 by epoch 12 and VPG ending at 177
after 50 epochs. Those runs used ``--hid 128 128 --gamma 0.999`` (the preset
``lab_sheet``, see spinup_lite/presets.py), not the defaults the sheet
states. This trains solutions/ with that preset on seeds 0-2, for 50 epochs.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys

from spinup_lite.plot import read_progress
from spinup_lite.presets import PRESETS

from . import curves
from .make_results import RESULTS, SOLUTIONS, run_reference

OUT = RESULTS / "lab_sheet"
SEEDS = (0, 1, 2)
SETTINGS = dict(epochs=50, **PRESETS["lab_sheet"])
SHEET = {"ppo": "AverageEpRet 500 at epoch 12, 500 at epoch 49", "vpg": "177 at epoch 49"}


def run_dir(lab: str, seed: int):
    return OUT / lab / f"seed{seed}"


def train() -> bool:
    jobs = []
    for lab in SHEET:
        shutil.rmtree(OUT / lab, ignore_errors=True)
        jobs += [
            dict(
                curves.make_job(lab, SOLUTIONS / f"{lab}.py", "CartPole-v1", seed,
                                output_dir=str(run_dir(lab, seed))),
                settings=SETTINGS,
                cpu_s=900,
            )
            for seed in SEEDS
        ]  # fmt: skip
    return run_reference(jobs) is not False


def first_epoch_at(returns, level: float = 475.0) -> str:
    hits = [i for i, r in enumerate(returns) if math.isfinite(r) and r >= level]
    return str(hits[0]) if hits else "never"


def readme(student: bool = False) -> str:
    """results/lab_sheet/README.md; with ``student``, the handout's copy, which names no
    instructor's command."""
    rows = ["| lab | seed | AverageEpRet at epoch 49 | first epoch at ≥ 475 | the lab sheet |",
            "|---|---|---|---|---|"]  # fmt: skip
    for lab, sheet in SHEET.items():
        for seed in SEEDS:
            returns = read_progress(run_dir(lab, seed) / "progress.txt")["AverageEpRet"]
            rows.append(
                f"| {lab} | {seed} | {returns[-1]:.1f} | {first_epoch_at(returns)} | {sheet} |"
            )
    flags = "--preset lab_sheet"
    made = "" if student else "\n(`python -m grader.lab_sheet`)"
    measured = "" if student else " (`python benchmarks/learning_cartpole.py`\nmeasures both)"
    return f"""# The lab sheet's transcripts, reproduced

The lab sheet's CartPole-v1 transcripts were made with `--hid 128 128 --gamma 0.999`,
not with the defaults it states (`--hid 32 32`, γ 0.99). `--preset lab_sheet` gives
those settings; these are the reference trained with it for 50 epochs, on seeds 0-2{made}:

{chr(10).join(rows)}

Each run's `progress.txt` is in `<lab>/seed<k>/`. To train one yourself:

    python train.py --env CartPole-v1 --algo ppo --exp_name sheet_ppo {flags}
    python train.py --env CartPole-v1 --algo vpg --exp_name sheet_vpg {flags}

Why the width matters so much for VPG: it takes one Adam step per epoch, and
Adam's step has a fixed size per parameter. With 128 units per layer that step
moves the policy about ten times further than with 32, so 50 steps get much
further. At the stated defaults (32 × 32) VPG ends far lower, as Spinning Up's own
VPG does, while PPO still learns CartPole-v1{measured}.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grader.lab_sheet", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--no_train", action="store_true", help="only rebuild README.md")
    args = parser.parse_args(argv)
    if not args.no_train and not train():
        return 1
    (OUT / "README.md").write_text(readme())
    print(f"Wrote {OUT / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
