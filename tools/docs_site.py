"""The documentation site's generated pages: an mkdocs hook (``hooks:`` in mkdocs.yml).

    mkdocs serve            # the site at http://127.0.0.1:8000, rebuilt as files change
    mkdocs build --strict   # into site/; a broken link or a missing page fails it

At each build, :func:`on_files` adds one page per registered lab
(``labs/<lab>.md``) and the reference's plots, from what the code and results/
already hold, so a page can never drift from them and a lab registered without
a page cannot happen:

- what the student writes: the lab's functions, and the lab module's own
  docstring (labs/<lab>.py), which is its specification and explains every
  logged value;
- the commands to train it and to grade it;
- its checks, visible and hidden, with their points and what each tests
  (``grader.checks.checks_table``, never their values);
- the reference's results: its band on each env it is graded on
  (results/bands.json) and the committed plots.
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _importable() -> None:
    """The repository on the import path: mkdocs loads this file alone, and puts the path
    back as it was once it has."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))


SECTIONS = ("What you write", "Train it", "Grade it", "The checks", "The reference's results")


def lab_docstring(lab: str) -> str:
    """The lab module's docstring, read from labs/<lab>.py without importing it."""
    return ast.get_docstring(ast.parse((ROOT / "labs" / f"{lab}.py").read_text())) or ""


def plot_uri(env_id: str) -> str:
    return f"assets/results/{env_id}.png"


def lab_page(lab: str) -> str:
    """The Markdown of lab ``lab``'s page: the same sections on every lab's."""
    from grader.checks import checks_table
    from grader.curves import CURVE_CHECKS, SEEDS, lab_envs, settings
    from grader.grade import DEFAULT_LABS
    from grader.labs import CHECKS
    from spinup_lite.algos import get_lab

    declared = get_lab(lab)
    envs = lab_envs(lab)
    bands = json.loads((ROOT / "results" / "bands.json").read_text())["labs"][lab]
    grade = "python -m grader" + ("" if lab in DEFAULT_LABS else f" --lab {lab}")
    functions = ", ".join(f"`{f}`" for f in declared.functions)
    rows = [
        "| env | settings (beyond the lab's defaults) | learning score, mean ± sd "
        "| passing needs |",
        "|---|---|---|---|",
    ]
    for env_id in envs:
        band = bands[env_id]
        knobs = ", ".join(f"{k}={v}" for k, v in settings(lab, env_id).items())
        rows.append(
            f"| {env_id} | {knobs} | {band['mean']:.1f} ± {band['sd']:.1f} | "
            f"{band['threshold']:.1f} |"
        )
    plots = "\n\n".join(f"![{env_id}](../{plot_uri(env_id)})" for env_id in envs)
    checks = [c for c in CHECKS + CURVE_CHECKS if c.lab == lab]
    points = sum(c.points for c in checks)
    docstring = lab_docstring(lab).replace("\n", "\n    ")
    return f"""# {declared.title} (`{lab}`)

## {SECTIONS[0]}

In `labs/{lab}.py`: {functions}. The module's docstring is the lab's
specification, and says what each logged value is:

    {docstring}

## {SECTIONS[1]}

```bash
python train.py --env {envs[0]} --algo {lab} --exp_name first_exp_{lab}
python test.py --exp_name first_exp_{lab}
```

## {SECTIONS[2]}

```bash
{grade} --only numbers
{grade}
```

The first grades the functions on frozen batches, in seconds; the second also
trains the lab on {", ".join(envs)} with seeds {", ".join(map(str, SEEDS))} and plays the
policies it saved.

## {SECTIONS[3]}

{points:g} points. A hidden check shows its name, points and what it tests; only the
autograder holds its expected values.

{checks_table(checks)}

## {SECTIONS[4]}

The reference (`solutions/{lab}.py`) over {len(bands[envs[0]]["stats"])} seeds, with the
grading settings; a submission passes a curve check when its learning score,
averaged over the grading seeds, reaches the last column.

{chr(10).join(rows)}

{plots}
"""


def on_files(files, config):
    """mkdocs' hook: add each lab's page and the plots they show."""
    from mkdocs.structure.files import File

    _importable()

    from grader.curves import ENVS
    from spinup_lite.algos import LABS

    for lab in LABS:
        files.append(File.generated(config, f"labs/{lab}.md", content=lab_page(lab)))
    for env_id in ENVS:
        png = ROOT / "results" / f"lesson_10_results_{env_id}.png"
        files.append(File.generated(config, plot_uri(env_id), abs_src_path=str(png)))
    return files
