"""benchmarks/continuous.py: how a run is made and how the report reads it."""

import importlib.util
import json

import numpy as np
import pytest

from .helpers import ROOT


@pytest.fixture
def bench(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("continuous", ROOT / "benchmarks/continuous.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "OUT", tmp_path)  # the tests never touch results/
    return module


def test_one_epoch_above_the_target_is_not_reaching_it(bench):
    steps = list(range(1, 11))
    spike = {"steps": steps, "returns": [0, 0, 0, 0, 300, 0, 0, 0, 0, 0]}
    assert bench.first_reaching(spike, 250) is None
    # The mean of the last FINAL_EPOCHS epochs first reaches 250 over epochs 4-8.
    rising = {"steps": steps, "returns": [0, 0, 0, 200, 260, 260, 260, 270, 280, 290]}
    assert bench.FINAL_EPOCHS == 5
    assert bench.first_reaching(rising, 250) == 8
    # Epochs without a finished episode (NaN) are left out of the window's mean.
    gaps = {"steps": steps, "returns": [np.nan] * 4 + [260] + [np.nan] * 5}
    assert bench.first_reaching(gaps, 250) == 5
    assert bench.first_reaching({"steps": steps, "returns": [np.nan] * 10}, -1e9) is None


def test_a_run_plays_the_envs_own_episodes_and_is_resumed_once_complete(bench):
    """BipedalWalker-v3's time limit is 1600 steps, longer than the core's max_ep_len of 1000:
    the benchmark keeps the env's, so its returns are those of whole episodes."""
    assert bench.episode_limit("BipedalWalker-v3") == 1600
    steps = 2048  # one ppo_mb epoch
    assert not bench.complete("BipedalWalker-v3", "ppo_mb", 0, steps)
    summary = bench.train_one("ppo_mb", "BipedalWalker-v3", 0, steps, "runs")
    run = bench.run_dir("BipedalWalker-v3", "ppo_mb", 0)
    assert json.loads((run / "config.json").read_text())["max_ep_len"] == 1600
    assert summary["steps"] == [2048] and np.isfinite(summary["seconds"])
    assert not (run / "model.pt").exists()  # the tables are what the benchmark keeps
    assert bench.complete("BipedalWalker-v3", "ppo_mb", 0, steps)
    assert not bench.complete("BipedalWalker-v3", "ppo_mb", 0, 2 * steps)


def test_the_committed_table_is_what_the_committed_runs_give(bench, monkeypatch):
    # results/continuous/README.md is written by --report from runs/; a hand edit, or a
    # run added without rewriting the report, fails here.
    monkeypatch.setattr(bench, "OUT", ROOT / "results" / "continuous")
    runs = bench.finished_runs()
    assert ("HalfCheetah-v5", "ppo_mb") in runs and ("Pendulum-v1", "a2c") in runs
    readme = (ROOT / "results" / "continuous" / "README.md").read_text()
    assert bench.results_table(runs) in readme
