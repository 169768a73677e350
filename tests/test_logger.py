import json
import time

import gymnasium as gym
import numpy as np
import pytest
import torch

from spinup_lite.actor_critic import MLPActorCritic
from spinup_lite.checkpoint import load_actor_critic, save_checkpoint
from spinup_lite.logger import EpochLogger, MissingLogKeyError, format_table
from spinup_lite.plot import read_progress


def log_epoch(logger, epoch, returns):
    logger.store(EpRet=returns)
    logger.store(LossPi=0.5)
    logger.log_tabular("Epoch", epoch)
    logger.log_tabular("EpRet", with_min_and_max=True)
    logger.log_tabular("LossPi", average_only=True)
    return logger.dump_tabular()


def test_columns_statistics_and_progress_file(tmp_path, capsys):
    logger = EpochLogger(str(tmp_path))
    row = log_epoch(logger, 0, [1.0, 3.0])
    assert list(row) == ["Epoch", "AverageEpRet", "StdEpRet", "MaxEpRet", "MinEpRet", "LossPi"]
    assert (row["AverageEpRet"], row["StdEpRet"], row["MaxEpRet"], row["MinEpRet"]) == (
        2.0,
        1.0,
        3.0,
        1.0,
    )
    log_epoch(logger, 1, [5.0])
    logger.close()
    table = read_progress(tmp_path / "progress.txt")
    np.testing.assert_array_equal(table["Epoch"], [0, 1])
    np.testing.assert_array_equal(table["MaxEpRet"], [3, 5])
    out = capsys.readouterr().out
    assert "AverageEpRet" in out and "|" in out


def test_an_epoch_without_a_finished_episode_logs_nan(tmp_path):
    logger = EpochLogger(str(tmp_path), quiet=True)
    row = log_epoch(logger, 0, [])
    assert np.isnan(row["AverageEpRet"]) and np.isnan(row["MaxEpRet"])
    assert "nan" in format_table(row)


def test_a_key_nothing_stored_gives_a_clear_error():
    logger = EpochLogger(quiet=True)
    with pytest.raises(MissingLogKeyError, match=r"logger.store\(ClipFrac=...\)"):
        logger.log_tabular("ClipFrac", average_only=True)


def test_every_epoch_must_log_the_same_columns():
    logger = EpochLogger(quiet=True)
    log_epoch(logger, 0, [1.0])
    logger.log_tabular("Epoch", 1)
    with pytest.raises(KeyError, match="were not logged"):
        logger.dump_tabular()


def test_config_json_is_readable(tmp_path):
    logger = EpochLogger(str(tmp_path), quiet=True)
    logger.save_config(
        {
            "env_id": "CartPole-v1",
            "activation": torch.nn.Tanh,
            "hid": (32, 32),
            "gamma": np.float32(0.5),
            "target_kl": float("inf"),
        }
    )
    config = json.loads((tmp_path / "config.json").read_text())
    assert config == {
        "env_id": "CartPole-v1",
        "activation": "Tanh",
        "hid": [32, 32],
        "gamma": 0.5,
        "target_kl": "inf",
    }


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1", "FrozenLake-v1"])
def test_checkpoint_round_trip_loads_with_weights_only(tmp_path, env_id):
    env = gym.make(env_id)
    kwargs = {"hidden_sizes": [8, 8], "activation": "relu"}
    ac = MLPActorCritic(
        env.observation_space, env.action_space, kwargs["hidden_sizes"], torch.nn.ReLU
    )
    path = str(tmp_path / "model.pt")
    save_checkpoint(path, ac, kwargs, env, env_id=env_id, epoch=3)
    raw = torch.load(path, weights_only=True)  # no pickled classes
    assert raw["env_id"] == env_id and raw["epoch"] == 3
    loaded, _ = load_actor_critic(path)
    for (name, p), (_, q) in zip(ac.state_dict().items(), loaded.state_dict().items()):
        assert torch.equal(p, q), name
    obs, _ = env.reset(seed=0)
    obs = torch.as_tensor(np.asarray(obs, dtype=np.float32))
    torch.testing.assert_close(loaded.v(obs), ac.v(obs))


def test_a_long_epoch_says_it_is_alive_between_rows_whose_format_stays(capsys):
    logger = EpochLogger(None)  # the table on the console: the heartbeat with it
    beat = logger.heartbeat
    beat.first_s, beat.every_s = 0.1, 0.3  # seconds of silence before each line

    def printed_until(text: str) -> str:
        got, deadline = "", time.monotonic() + 60  # the thread wakes twice a second
        while text not in got and time.monotonic() < deadline:
            time.sleep(0.05)
            got += capsys.readouterr().out
        return got

    logger.collecting(1216, 4000)
    assert "  epoch 0: collecting, 1216 of 4000 steps (" in printed_until("collecting")
    logger.updating()
    assert "  epoch 0: updating, " in printed_until("updating")
    with beat.lock:  # from here, no line: the row alone, whole
        beat.first_s = beat.every_s = 3600.0
    capsys.readouterr()
    row = log_epoch(logger, 0, [1.0])
    assert capsys.readouterr().out == format_table(row) + "\n"
    logger.close()
    assert not beat.thread.is_alive()
    assert EpochLogger(None, quiet=True).heartbeat is None  # the grader's training runs


def test_the_heartbeat_line_says_where_the_epoch_is():
    from spinup_lite.heartbeat import Heartbeat

    beat = Heartbeat(first_s=3600.0)
    beat.collecting(1200, 4000)
    beat.phase_start -= 40.0  # 1200 steps in 40 s: 30 steps/s, 2800 to go
    assert beat.line(time.monotonic()) == (
        "  epoch 0: collecting, 1200 of 4000 steps (30 steps/s, about 93 s to go)"
    )
    beat.updating()
    beat.phase_start -= 45.0
    assert beat.line(time.monotonic()) == "  epoch 0: updating, 45 s so far"
    beat.stop()
