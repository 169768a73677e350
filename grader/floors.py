"""The policies that learn nothing, played as a curve check plays a run: each check's floor.

    python -m grader.floors

A curve check passes a run whose learning score (the mean evaluated return of
its snapshots, grader/evaluate.py) reaches the band's threshold. The check
means something only where a policy that learned nothing stays below it. This
plays, for every lab and each env that grades it, with the lab's settings and
the very episodes a run's snapshots are played on, the policies that ignore
their observation at the extremes of what such a policy can do:

- Discrete actions: each action always, and each action with equal chance;
- Box actions: the zero action, each bound (every dimension at its low, or at
  its high end), and a Gaussian around zero whose sd is half the range.

The untrained network is the calibration's "policy never moves" mutant
(``python -m grader.calibrate``): it is trained and played at the grading
seeds. The floor of a check is the best of these scores; its margin is the
threshold minus the floor, and a check whose margin is not above ``MARGIN``
is one that a policy that learned nothing reaches or comes within ``MARGIN`` of. Such a
check's points
count only once the lab's update passes on frozen batches
(``Check.requires``), but it does not tell learning from none on its own.

Writes results/calibration/floors.json and the table in grader/README.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from gymnasium import spaces

from spinup_lite.algos import LABS
from spinup_lite.envs import make_env
from spinup_lite.numpy_policy import NumpyActor, actor_shapes

from .curves import BANDS, evaluation, lab_envs, settings
from .evaluate import evaluate_policies, run_score

OUT = BANDS.parent / "calibration" / "floors.json"
README = Path(__file__).resolve().parent / "README.md"
BEGIN, END = "<!-- floors: python -m grader.floors -->", "<!-- end of floors -->"
# How far above the best policy that learns nothing a threshold must be (in the env's
# return) for the check to tell learning from none.
MARGIN = 10.0
CERTAIN = 30.0  # a logit this far above the others: the action is taken every time
STILL = -20.0  # a log-std this low: the mean action is taken, to float precision


def still_policies(observation_space, action_space, hidden_sizes) -> dict[str, dict]:
    """``{name: the actor's parameters}`` for each policy that ignores its observation:
    every weight zero, the action (or its distribution) set by the last layer's bias."""
    shapes = actor_shapes(observation_space, action_space, hidden_sizes)
    last = [name for name in shapes if name.endswith(".bias")][-1]

    def policy(bias, log_std=None) -> dict:
        params = {name: np.zeros(shape, np.float32) for name, shape in shapes.items()}
        params[last] = np.asarray(bias, np.float32)
        if log_std is not None:
            params["log_std"] = np.full(shapes["log_std"], log_std, np.float32)
        return params

    if isinstance(action_space, spaces.Discrete):
        n = int(action_space.n)
        out = {f"action {k} always": policy(CERTAIN * np.eye(n)[k]) for k in range(n)}
        return {**out, "uniform random": policy(np.zeros(n))}
    low, high = action_space.low, action_space.high
    half_range = (high - low) / 2
    return {
        "zero action": policy(np.zeros_like(low), STILL),
        "low bound": policy(low, STILL),
        "high bound": policy(high, STILL),
        "Gaussian, sd half the range": policy((low + high) / 2, float(np.log(half_range).mean())),
    }


def floor_scores(lab: str, env_id: str) -> dict[str, float]:
    """Each still policy's learning score on ``lab``'s curve check on ``env_id``: played on
    the episodes a run's snapshots are played on."""
    job = dict(
        lab=lab, env_id=env_id, settings=settings(lab, env_id), evaluation=evaluation(lab, env_id)
    )
    env = make_env(env_id, quiet=True)
    names = list(still_policies(env.observation_space, env.unwrapped.action_space, [1]))
    env.close()

    def score(name: str) -> float:
        def actor_at(epoch, env, resolved, rng):
            # The bounds are the env's own: the ClipAction around it makes its space unbounded.
            obs, act = env.observation_space, env.unwrapped.action_space
            params = still_policies(obs, act, resolved["hidden_sizes"])[name]
            return NumpyActor.from_arrays(params, obs, act, resolved["activation"], rng)

        return run_score(evaluate_policies(job, actor_at))

    return {name: score(name) for name in names}


def floors(labs=LABS) -> dict:
    """``{"<lab> <env>": {"threshold", "scores", "floor", "best", "margin", "tells"}}``."""
    bands = json.loads(BANDS.read_text())["labs"]
    out = {}
    for lab in labs:
        for env_id in lab_envs(lab):
            scores = floor_scores(lab, env_id)
            best = max(scores, key=scores.get)
            threshold = bands[lab][env_id]["threshold"]
            margin = threshold - scores[best]
            out[f"{lab} {env_id}"] = {
                "threshold": threshold,
                "scores": scores,
                "best": best,
                "floor": scores[best],
                "margin": margin,
                "tells": bool(math.isfinite(margin) and margin > MARGIN),
            }
    return out


def markdown(measured: dict) -> str:
    rows = [
        "| lab, env | threshold | best policy that learns nothing | its score | margin |",
        "|---|---|---|---|---|",
    ]
    for key, f in measured.items():
        mark = "" if f["tells"] else " **(passes it)**" if f["margin"] <= 0 else " **(too close)**"
        rows.append(
            f"| {key} | {f['threshold']:.1f} | {f['best']} | {f['floor']:.1f} | "
            f"{f['margin']:.1f}{mark} |"
        )
    return "\n".join(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grader.floors", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--lab", choices=list(LABS), action="append")
    args = parser.parse_args(argv)
    measured = floors(args.lab or LABS)
    if not args.lab:
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(measured, indent=1) + "\n")
        text = README.read_text()
        if BEGIN in text:
            head, rest = text.split(BEGIN, 1)
            tail = rest.split(END, 1)[1]
            README.write_text(f"{head}{BEGIN}\n{markdown(measured)}\n{END}{tail}")
    print(markdown(measured))
    return 0


if __name__ == "__main__":
    sys.exit(main())
