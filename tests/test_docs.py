"""The docs' generated sections are what tools/make_docs.py writes from the code."""

import re
import subprocess
import sys

import pytest

import train
from tools import make_docs

from .helpers import ROOT


def test_every_generated_section_is_up_to_date():
    result = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "make_docs.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_flag_table_has_every_flag_and_each_labs_default():
    table = make_docs.flag_table()
    flags = [a.option_strings[0] for a in train.build_parser()._actions if a.option_strings]
    for flag in flags:
        if flag.startswith("--no-") or flag == "-h":
            continue  # a bool's off switch is named in its row
        assert f"| `{flag}` |" in table, flag
    assert "| `--lam` | 0.97; ppo_mb 0.95; acktr 1 |" in table
    assert "`--no-clip_vloss`: off" in table and "ppo_mb" in table.split("| `--algo` |")[1]


def test_a_file_without_its_markers_is_an_error_not_a_silent_skip():
    with pytest.raises(SystemExit, match="X.md has no markers for the generated section 'flags'"):
        make_docs.rewritten("no markers here", "flags", "body", "X.md")


def test_no_committed_file_names_a_folder_of_the_machine_it_was_made_on():
    """Committed runs and figures hold paths relative to the repository, or none: the folder a
    run was made in (its config.json's impl and output_dir) means nothing on another machine."""
    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    data = [f for f in files if f.endswith((".json", ".jsonl", ".csv", ".txt"))]
    machine = re.compile(r'"(/tmp|/work|/home|/root|/Users)/')
    assert len(data) > 100  # results/ among them
    assert [f for f in data if machine.search((ROOT / f).read_text(errors="replace"))] == []
