"""python -m spinup_lite.compare: the same run, digit for digit, or the epoch they part at."""

import json
import shutil

import pytest

from spinup_lite import compare

from .helpers import ROOT, run_script

REFERENCE = ROOT / "results" / "runs" / "CartPole-v1" / "ppo" / "seed0"


@pytest.fixture
def copy(tmp_path):
    folder = tmp_path / "mine"
    shutil.copytree(REFERENCE, folder)
    return folder


def test_the_same_run_is_the_reference_digit_for_digit(copy):
    said = compare.compare(copy, REFERENCE)
    assert said.startswith("The same as the reference for all 20 epochs"), said


@pytest.mark.parametrize(
    ("reproduces", "means"),
    [(True, "comes from the code or the settings"), (False, "That is rounding, not a bug")],
)
def test_a_run_that_parts_names_the_epoch_and_what_it_means_here(
    copy, monkeypatch, reproduces, means
):
    lines = (copy / "progress.txt").read_text().splitlines()
    header = lines[0].split("\t")
    row = lines[1 + 5].split("\t")  # epoch 5
    column = header.index("AverageEpRet")
    row[column] = "123.5"
    lines[1 + 5] = "\t".join(row)
    (copy / "progress.txt").write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(compare, "reproduced_here", lambda: (reproduces, "this machine"))
    said = compare.compare(copy, REFERENCE)
    assert "the same as the reference for epochs 0 to 4; from epoch 5 it differs" in said
    assert "AverageEpRet 123.5 against" in said and means in said


def test_other_settings_are_not_the_same_run(copy):
    config = json.loads((copy / "config.json").read_text())
    (copy / "config.json").write_text(json.dumps({**config, "seed": 1, "epochs": 5}))
    said = compare.compare(copy, REFERENCE)  # a shorter run is fine; another seed is not
    assert said == "Not the same run: the settings differ (seed: yours 1, the reference's 0)."


def test_a_folder_without_a_run_is_a_clear_error(tmp_path):
    result = run_script("-m", "spinup_lite.compare", tmp_path, REFERENCE, cwd=ROOT, check=2)
    assert "error: no progress.txt in" in result.stderr and "Traceback" not in result.stderr
