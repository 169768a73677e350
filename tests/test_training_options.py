"""The opt-in flags of the core: --norm_obs, --norm_reward, --anneal_lr, model_best.pt,
--tensorboard and --progress bar."""

import dataclasses
import json

import numpy as np
import pytest
import torch

import test as test_script
import train as train_script
from grader import evaluate as grader_evaluate
from spinup_lite.algos import get_lab, train
from spinup_lite.buffer import GAEBuffer
from spinup_lite.checkpoint import load_actor_critic
from spinup_lite.envs import make_env
from spinup_lite.impl import load_impl
from spinup_lite.normalize import ObsNormalizer, RewardScaler, frozen_observations, normalized

from .helpers import register_offset_cartpole

PPO = get_lab("ppo")
SOLUTION = load_impl("ppo", "solutions")

OFFSET = register_offset_cartpole()


def test_observations_are_normalised_by_running_statistics_and_clipped():
    norm = ObsNormalizer((2,))
    batches = [np.array([[1.0, 100.0], [3.0, 300.0]]), np.array([[5.0, 500.0], [7.0, 1e9]])]
    for batch in batches:
        out = norm(batch)
    seen = np.concatenate(batches)
    mean, var = seen.mean(0), seen.var(0)
    np.testing.assert_allclose(norm.rms.mean, mean, rtol=1e-4)
    np.testing.assert_allclose(norm.rms.var, var, rtol=1e-4)
    np.testing.assert_allclose(out[0, 0], (5 - mean[0]) / np.sqrt(var[0]), rtol=1e-4)
    assert out.dtype == np.float32 and np.abs(out).max() <= 10.0  # clipped to ±10
    before = norm.rms.mean.copy()
    norm(np.array([[1e6, 1e6]]), update=False)  # a bootstrap's observation is not counted
    np.testing.assert_array_equal(norm.rms.mean, before)


def test_rewards_are_scaled_by_the_std_of_the_discounted_return_per_env():
    scaler = RewardScaler(num_envs=2, gamma=0.5)
    rew = [np.array([1.0, 10.0]), np.array([1.0, 10.0]), np.array([1.0, 10.0])]
    done = [np.array([False, True]), np.array([False, False]), np.array([False, False])]
    returns_seen, running = [], np.zeros(2)
    for r, d in zip(rew, done):
        out = scaler(r, d)
        running = running * 0.5 + r
        returns_seen.extend(running)
        running[d] = 0.0  # env 1's episode ended: its return starts again
        std = np.sqrt(np.var(returns_seen))
        np.testing.assert_allclose(out, r / std, rtol=1e-3)


def test_frozen_observations_apply_the_saved_statistics_and_never_update_them():
    state = {"mean": torch.tensor([1.0, 0, 0, 0]), "var": torch.tensor([4.0, 1, 1, 1])}
    env = frozen_observations(make_env("CartPole-v1"), state)
    raw = make_env("CartPole-v1")
    for _ in range(3):
        obs, _ = env.reset(seed=3)
        raw_obs, _ = raw.reset(seed=3)
        np.testing.assert_allclose(
            obs, normalized(raw_obs, np.array([1.0, 0, 0, 0]), np.array([4.0, 1, 1, 1]))
        )
    assert frozen_observations(raw, None) is raw


def test_a_norm_obs_policy_tests_as_well_as_it_trained(tmp_path, capsys):
    run = tmp_path / "runs" / "norm" / "norm_s0"
    settings = dict(epochs=12, steps_per_epoch=2000, norm_obs=True, quiet=True, seed=0)
    # The grader's snapshot of the last epoch's policy, as its curve checks save it.
    prefix = str(tmp_path / "snapshot")

    def on_epoch(epoch, ac, obs_norm):
        if epoch == settings["epochs"] - 1:
            grader_evaluate.save_snapshot(prefix, epoch, ac, obs_norm)

    rows = train(
        PPO, SOLUTION, "OffsetCartPole-v0", output_dir=str(run), on_epoch=on_epoch, **settings
    )
    trained = rows[-1]["AverageEpRet"]
    assert trained > 100, rows  # it learned: there is something to reproduce

    ac, ckpt = load_actor_critic(str(run / "model.pt"))
    assert ckpt["settings"]["norm_obs"] is True and ckpt["obs_norm"]["mean"].shape == (4,)
    # The saved statistics are those of what it trained on: near OFFSET, not near 0.
    np.testing.assert_allclose(ckpt["obs_norm"]["mean"].numpy(), OFFSET, atol=2.0)

    argv = ["--exp_name", "norm", "--data_dir", str(tmp_path / "runs"), "--episodes", "10"]
    assert test_script.main(argv) == 0
    tested = float(capsys.readouterr().out.split("EpRet ")[-1].split(" ±")[0])
    assert tested > 0.6 * trained, (tested, trained)

    # The same weights on raw observations fall at once: the statistics are what made it work.
    env = make_env("OffsetCartPole-v0")
    raw_returns, _ = test_script.run_episodes(ac, env, 10, False, seed=0)
    assert np.mean(raw_returns) < 0.5 * tested, (raw_returns, tested)

    # The grader plays its snapshot with the statistics saved in it, as test.py does.
    snapshot = grader_evaluate.snapshot_path(prefix, settings["epochs"] - 1)
    rng = np.random.default_rng(0)
    actor = grader_evaluate.load_actor(snapshot, env, {"norm_obs": True}, rng)
    played = grader_evaluate.play(actor, env, episodes=10, max_ep_len=1000, seed=0)
    assert np.mean(played) > 0.6 * trained, (played, trained)
    # A snapshot of a --norm_obs run is not taken for a plain actor's, nor the reverse.
    with pytest.raises(grader_evaluate.BadSnapshotError, match="actor's parameters"):
        grader_evaluate.load_actor(snapshot, env, {"norm_obs": False}, rng)


def test_norm_reward_scales_the_buffer_but_not_the_logged_return(monkeypatch):
    stored = {}
    real = GAEBuffer.store

    def spy(flag):
        def store(self, obs, act, rew, val, logp):
            stored.setdefault(flag, []).append(np.array(rew, dtype=np.float64))
            return real(self, obs, act, rew, val, logp)

        return store

    rows = {}
    for flag in (False, True):
        monkeypatch.setattr(GAEBuffer, "store", spy(flag))
        settings = dict(epochs=1, steps_per_epoch=400, norm_reward=flag, quiet=True, seed=0)
        rows[flag] = train(PPO, SOLUTION, "Pendulum-v1", **settings)[0]
    # One epoch: the same policy, the same actions, the same episodes.
    assert rows[True]["AverageEpRet"] == rows[False]["AverageEpRet"]
    raw, scaled = np.concatenate(stored[False]), np.concatenate(stored[True])
    assert not np.allclose(raw, scaled)
    ratio = scaled / raw
    assert (ratio > 0).all()  # divided by a positive std, never shifted
    # Pendulum's rewards are about -4 to -10 here; once the statistics have a few steps,
    # the scaled ones are of the order of 1 / (1 - gamma) smaller.
    assert np.abs(raw[100:]).min() > 3 and np.abs(scaled[100:]).max() < 1


@pytest.mark.parametrize("lab, settings", [("ppo", {}), ("a2c", dict(num_envs=2, n_steps=50))])
def test_anneal_lr_decays_every_learning_rate_linearly_to_zero(lab, settings):
    lab = get_lab(lab)
    impl = load_impl(lab.name, "solutions")
    seen = []

    def spy(impl_, data, ctx):
        seen.append({arg: getattr(ctx, arg).param_groups[0]["lr"] for arg in lab.optimizers})
        return lab.update(impl_, data, ctx)

    run = dict(epochs=2, steps_per_epoch=200, anneal_lr=True, quiet=True, seed=0)
    train(dataclasses.replace(lab, update=spy), impl, "CartPole-v1", **{**run, **settings})
    updates = len(seen)
    assert updates == (2 if lab.name == "ppo" else 4)
    for arg, (_, lr_setting, _) in lab.optimizers.items():
        base = lab.defaults()[lr_setting]
        expected = [base * (1 - k / updates) for k in range(updates)]
        assert [s[arg] for s in seen] == pytest.approx(expected)


def test_model_best_holds_the_epoch_with_the_highest_average_return(tmp_path):
    rows = train(PPO, SOLUTION, "CartPole-v1", epochs=6, steps_per_epoch=800, quiet=True,
                 seed=1, output_dir=str(tmp_path))  # fmt: skip
    best = int(np.nanargmax([r["AverageEpRet"] for r in rows]))
    assert best != len(rows) - 1 or rows[-1]["AverageEpRet"] > rows[-2]["AverageEpRet"]
    ckpt = torch.load(tmp_path / "model_best.pt", weights_only=True)
    assert ckpt["epoch"] == best
    assert ckpt["AverageEpRet"] == pytest.approx(rows[best]["AverageEpRet"])


def test_test_py_best_loads_model_best_and_says_which_epoch(tmp_path, capsys):
    out = tmp_path / "runs" / "b" / "b_s0"
    rows = train(PPO, SOLUTION, "CartPole-v1", epochs=5, steps_per_epoch=800, quiet=True,
                 seed=2, output_dir=str(out))  # fmt: skip
    best = int(np.nanargmax([r["AverageEpRet"] for r in rows]))
    argv = ["--exp_name", "b", "--data_dir", str(tmp_path / "runs"), "--episodes", "1"]
    assert test_script.main([*argv, "--best"]) == 0
    assert f"collected epoch {best}," in capsys.readouterr().out
    (out / "model_best.pt").unlink()
    with pytest.raises(SystemExit, match="no model_best.pt"):
        test_script.main([*argv, "--best"])


def test_tensorboard_gets_every_column_of_the_table(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    rows = train(PPO, SOLUTION, "CartPole-v1", epochs=3, steps_per_epoch=400, quiet=True,
                 output_dir=str(tmp_path), tensorboard=True)  # fmt: skip
    events = EventAccumulator(str(tmp_path / "tb"))
    events.Reload()
    assert set(events.Tags()["scalars"]) == set(rows[0])
    for key in rows[0]:
        logged = events.Scalars(key)
        assert [e.step for e in logged] == [400, 800, 1200]
        assert [e.value for e in logged] == pytest.approx([r[key] for r in rows], nan_ok=True)


def test_progress_bar_replaces_the_console_table_but_not_the_file(tmp_path, capsys):
    train(PPO, SOLUTION, "CartPole-v1", epochs=2, steps_per_epoch=400, output_dir=str(tmp_path),
          progress="bar")  # fmt: skip
    out, err = capsys.readouterr()
    assert "AverageEpRet" not in out  # no table on the console
    assert "2/2" in err and "AverageEpRet=" in err  # tqdm's line, with the last return
    lines = (tmp_path / "progress.txt").read_text().splitlines()
    assert len(lines) == 3 and "AverageEpRet" in lines[0]


def test_the_flags_reach_config_json_and_model_pt(tmp_path):
    argv = ["--env", "Pendulum-v1", "--algo", "ppo", "--exp_name", "f", "--impl", "solutions",
            "--data_dir", str(tmp_path), "--epochs", "1", "--steps_per_epoch", "200",
            "--no_plot", "--norm_obs", "--anneal_lr"]  # fmt: skip
    assert train_script.main(argv) == 0
    run = tmp_path / "f" / "f_s0"
    config = json.loads((run / "config.json").read_text())
    assert (config["norm_obs"], config["norm_reward"], config["anneal_lr"]) == (True, False, True)
    ckpt = torch.load(run / "model.pt", weights_only=True)
    assert ckpt["settings"]["norm_obs"] and ckpt["settings"]["anneal_lr"]
    assert not ckpt["settings"]["norm_reward"]


def test_norm_obs_on_a_discrete_observation_space_is_a_clear_error(tmp_path, capsys):
    argv = ["--env", "FrozenLake-v1", "--algo", "ppo", "--exp_name", "f", "--impl",
            "solutions", "--data_dir", str(tmp_path), "--norm_obs"]  # fmt: skip
    with pytest.raises(SystemExit, match="--norm_obs needs a Box observation space"):
        train_script.main(argv)
    assert not (tmp_path / "f").exists()


def test_a_lab_may_have_its_own_defaults_for_the_loop_and_the_network(monkeypatch, tmp_path):
    from spinup_lite.algos import LABS

    @dataclasses.dataclass(frozen=True)
    class Own(PPO.settings):
        steps_per_epoch: int = 2048
        norm_obs: bool = True
        hidden_sizes: tuple[int, ...] = (64, 64)
        init: str = "orthogonal"
        log_std: float = 0.0

    own = dataclasses.replace(PPO, name="ppo_own", settings=Own)
    monkeypatch.setitem(LABS, "ppo_own", own)
    base = ["--env", "CartPole-v1", "--exp_name", "x"]

    def trained_with(algo, *flags):
        args = train_script.parse_args([*base, "--algo", algo, *flags])
        given = train_script.given_settings(args, LABS[algo])
        s = LABS[algo].resolve({k: v for k, v in given.items() if k in Own.__dataclass_fields__})
        return s["steps_per_epoch"], s["norm_obs"], s["hidden_sizes"], s["init"], s["lam"]

    assert trained_with("ppo_own") == (2048, True, (64, 64), "orthogonal", 0.97)
    given = ["--steps_per_epoch", "1000", "--no-norm_obs", "--hid", "16", "--init", "default"]
    assert trained_with("ppo_own", *given) == (1000, False, (16,), "default", 0.97)
    # the others keep Spinning Up's
    assert trained_with("ppo") == (4000, False, (32, 32), "default", 0.97)

    train(own, SOLUTION, "CartPole-v1", epochs=1, steps_per_epoch=200, quiet=True,
          output_dir=str(tmp_path))  # fmt: skip
    config = json.loads((tmp_path / "config.json").read_text())
    network = (config["hidden_sizes"], config["init"], config["log_std"])
    assert network == ([64, 64], "orthogonal", 0.0)
    ac, ckpt = load_actor_critic(str(tmp_path / "model.pt"))
    assert ckpt["ac_kwargs"]["init"] == "orthogonal"
    assert ac.pi.logits_net.layers[0].out_features == 64
