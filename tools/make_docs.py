"""Write the docs' generated sections from what the code says.

Each section sits between ``<!-- generated: NAME (python tools/make_docs.py) -->``
and ``<!-- end of generated: NAME -->`` in its file; everything outside the
markers is prose, kept as it is.

- README.md ``flags``: train.py's flags, from its parser and from the labs'
  declarations (``train.setting_rows``), so a flag, its default for each lab and
  its help are said once.
- README.md ``benchmarks``: each benchmark's latest figures, from what it wrote
  to results/bench/ (benchmarks/record.py).
- grader/README.md ``sealed``: each lab's sealed grading on one core against
  Gradescope's default machine (``benchmarks/deployment.py --part sealed``);
  ``load``: a lab's curve grading, quiet and beside CPU hogs
  (``benchmarks/grading_under_load.py``).

    python tools/make_docs.py          # rewrite the sections
    python tools/make_docs.py --check  # exit 1 if one is out of date (a test runs this)
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: tools/ is on the path, the root is not
    sys.path.insert(0, str(ROOT))


def begin(name: str) -> str:
    return f"<!-- generated: {name} (python tools/make_docs.py) -->"


def end(name: str) -> str:
    return f"<!-- end of generated: {name} -->"


def cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def flag_table() -> str:
    """train.py's flags: the script's own, then every setting with each lab's default."""
    import train

    parser = train.build_parser()
    settings = {row.flag: row for row in train.setting_rows()}
    rows = ["| flag | default | meaning |", "|---|---|---|"]
    for action in parser._actions:  # argparse keeps them in the order they were added
        if not action.option_strings or action.help == argparse.SUPPRESS:
            continue
        flag = action.option_strings[0]
        if flag == "-h":
            continue
        row = settings.get(flag)
        meaning = row.help if row else action.help
        if row and row.kind is bool:  # the script's own say so in their help
            meaning += f" (`--no-{row.name}`: off)"
        given = re.search(r"\s*\(default: ([^()]*)\)$", meaning)
        if row:
            default = row.defaults
        elif action.required:
            default = "(required)"
        elif given:  # a default that depends on the lab: its help says it
            default, meaning = given.group(1), meaning[: given.start()]
        elif action.default in (None, argparse.SUPPRESS):
            default = "none"
        else:
            default = action.default
        if action.choices and not any(str(c) in action.help for c in action.choices):
            meaning += " (" + ", ".join(f"`{c}`" for c in action.choices) + ")"
        rows.append(f"| `{flag}` | {cell(default)} | {cell(meaning)} |")
    return "\n".join(rows)


def bench_table(only: str | None = None) -> str:
    """Every benchmark's latest figures, from results/bench/*.json (benchmarks/record.py);
    only those of file ``only``, if given."""
    from benchmarks import record

    rows = ["| what | command | result | measured on |", "|---|---|---|---|"]
    for name, command, r in record.load_all():
        if only is not None and name != only:
            continue
        m = r["machine"]
        where = f"{r['date']}, {m['cpu']} ({m['cores']} cores, torch {m['torch_cpu_capability']})"
        rows.append(f"| {cell(r['what'])} | `{command}` | {cell(r['summary'])} | {cell(where)} |")
    if len(rows) == 2:
        rows.append("| (no benchmark has been run yet) | | | |")
    return "\n".join(rows)


def sealed_table() -> str:
    """Each lab's sealed grading on one core, from results/bench/deployment_sealed.json
    (benchmarks/deployment.py --part sealed), against Gradescope's default machine."""
    from benchmarks import record

    rows = [
        "| labs | one core | at half a CPU | peak memory | score | on Gradescope's default "
        "(1/2 vCPU, 768 MB, 10 min) |",
        "|---|---|---|---|---|---|",
    ]
    for name, command, r in record.load_all():
        if name != "deployment_sealed.json":
            continue
        for labs, f in r["figures"].items():
            fits = f["wall_s"] <= 300 and f["peak_mb"] <= 600
            verdict = "fits" if fits else "needs 1 CPU or a longer timeout"
            if f["peak_mb"] > 600:
                verdict = "needs more memory"
            rows.append(
                f"| {labs} | {f['wall_s']:.0f} s | about {2 * f['wall_s']:.0f} s | "
                f"{f['peak_mb']:.0f} MB | {f['score']:g}/{f['max_score']:g} | {verdict} |"
            )
        rows.append(f"| (`{command}`, {r['date']}, {r['machine']['cpu']}) | | | | | |")
    if len(rows) == 2:
        rows.append("| (not measured yet: `python benchmarks/deployment.py --part sealed`) |")
    return "\n".join(rows)


SECTIONS = {
    ("README.md", "flags"): flag_table,
    ("README.md", "benchmarks"): bench_table,
    ("grader/README.md", "sealed"): sealed_table,
    ("grader/README.md", "load"): lambda: bench_table("grading_under_load.json"),
}


def rewritten(text: str, name: str, body: str, path: str) -> str:
    head, found, rest = text.partition(begin(name))
    if not found or end(name) not in rest:
        raise SystemExit(f"error: {path} has no markers for the generated section {name!r}")
    tail = rest.split(end(name), 1)[1]
    return f"{head}{begin(name)}\n{body}\n{end(name)}{tail}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only say what is out of date")
    args = parser.parse_args(argv)
    stale = []
    for (path, name), make in SECTIONS.items():
        file = ROOT / path
        text = file.read_text()
        new = rewritten(text, name, make(), path)
        if new != text:
            stale.append(f"{path} ({name})")
            if not args.check:
                file.write_text(new)
    if args.check and stale:
        print("out of date: " + ", ".join(stale) + "; run python tools/make_docs.py")
        return 1
    print("wrote " + ", ".join(stale) if stale else "the generated sections are up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
