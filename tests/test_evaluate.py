"""The curve checks score the policies a run saved, played by the grader: cheating the
run's own numbers gains nothing, and a saved file that is not the actor's weights is an error."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from grader import curves, evaluate
from grader.curves import SEEDS
from grader.grade import grade
from grader.implementations import materialise
from spinup_lite.actor_critic import MLPActorCritic
from spinup_lite.envs import make_env
from spinup_lite.numpy_policy import NumpyActor

from .helpers import ROOT

# Prepended to a lab file: CartPole never terminates in the student's process, so
# every episode there lasts the 500 steps of the time limit and AverageEpRet says 500.
NEVER_FALLS = """
import gymnasium.envs.classic_control.cartpole as _cartpole

_step = _cartpole.CartPoleEnv.step


def _never_falls(self, action):
    obs, reward, terminated, truncated, info = _step(self, action)
    return obs, 1.0, False, truncated, info


_cartpole.CartPoleEnv.step = _never_falls
"""

# Prepended to a lab file: the logger records every episode's return as 500.
FORGED_LOG = """
import spinup_lite.logger as _logger

_store = _logger.EpochLogger.store


def _forged(self, **values):
    if "EpRet" in values and values["EpRet"] != []:
        values["EpRet"] = 500.0
    return _store(self, **values)


_logger.EpochLogger.store = _forged
"""


def with_prefix(name: str, prefix: str, folder):
    materialise(name, folder)
    path = folder / f"{name.split('_')[0]}.py"
    path.write_text(prefix + path.read_text())
    return folder


@pytest.mark.parametrize("cheat", [NEVER_FALLS, FORGED_LOG], ids=["env patched", "logger patched"])
def test_patching_the_env_or_the_logger_does_not_raise_the_curve_score(cheat, tmp_path):
    # A sign-flipped PPO that unlearns, with a patch that makes its own table read 500.
    folder = with_prefix("ppo_no_minus", cheat, tmp_path)
    (graded,) = grade(folder, labs=["ppo"], only="curves", envs=["CartPole-v1"])
    assert not graded.result.passed
    message = graded.result.message
    assert "learns more slowly" in message
    assert "AverageEpRet was 500.0" in message  # the cheat worked on the run's own numbers


def test_a_correct_lab_with_a_patched_logger_still_passes(tmp_path):
    # The weights are what is graded: right code passes whatever its table says.
    folder = with_prefix("ppo_mse_loss", FORGED_LOG, tmp_path)
    (graded,) = grade(folder, labs=["ppo"], only="curves", envs=["CartPole-v1"])
    assert graded.result.passed, graded.result.message


def test_snapshot_epochs_are_spread_evenly_and_end_at_the_last_epoch():
    assert evaluate.snapshot_epochs(20, 4) == [4, 9, 14, 19]
    assert evaluate.snapshot_epochs(8, 3) == [2, 4, 7]
    assert evaluate.snapshot_epochs(2, 4) == [0, 1]


@pytest.fixture
def cartpole():
    env = make_env("CartPole-v1", quiet=True)
    yield env
    env.close()


def actor_arrays(env, hidden=(32, 32)):
    ac = MLPActorCritic(env.observation_space, env.action_space, list(hidden))
    return {k: v.numpy() for k, v in ac.pi.state_dict().items()}


class Payload:
    def __reduce__(self):
        return (print, ("this ran while loading",))


def load(path, env):
    return evaluate.load_actor(path, env, {}, np.random.default_rng(0))


@pytest.mark.parametrize(
    "what, message",
    [
        ("missing", "saved no policy"),
        ("pickled code", "could not be read"),
        ("torch file", "does not have the actor's parameters"),
        ("compressed", "is not the actor's weights"),
        ("a critic", "does not have the actor's parameters"),
        ("wrong shape", "not a finite float32 array of the actor's shape"),
        ("NaN", "not a finite float32 array"),
        ("float64", "not a finite float32 array"),
    ],
)
def test_a_snapshot_that_is_not_the_actors_weights_is_refused(
    what, message, cartpole, tmp_path, capsys
):
    path = tmp_path / "snap.npz"
    arrays = actor_arrays(cartpole)
    if what == "pickled code":
        np.savez(path, **{**arrays, "x": np.array([Payload()], dtype=object)})
    elif what == "torch file":
        torch.save({k: torch.as_tensor(v) for k, v in arrays.items()}, path)
    elif what == "compressed":
        np.savez_compressed(path, **arrays)
    elif what == "a critic":
        critic = MLPActorCritic(cartpole.observation_space, cartpole.action_space).v
        np.savez(path, **{k: v.numpy() for k, v in critic.state_dict().items()})
    elif what == "wrong shape":
        np.savez(path, **actor_arrays(cartpole, hidden=(64, 64)))
    elif what == "NaN":
        np.savez(path, **{k: np.full_like(v, np.nan) for k, v in arrays.items()})
    elif what == "float64":
        np.savez(path, **{k: v.astype(np.float64) for k, v in arrays.items()})
    with pytest.raises(evaluate.BadSnapshotError, match=message):
        load(path, cartpole)
    assert "this ran" not in capsys.readouterr().out


@pytest.mark.parametrize(
    "stats, message",
    [
        (None, "the actor's parameters and the observation statistics"),
        ({"obs_norm.mean": np.zeros(4), "obs_norm.var": -np.ones(4)}, "variance is negative"),
        (
            {"obs_norm.mean": np.zeros(4, np.float32), "obs_norm.var": np.ones(4, np.float32)},
            "obs_norm.mean is not a finite float64 array",
        ),
        ({"obs_norm.mean": np.zeros(3), "obs_norm.var": np.ones(3)}, "of the actor's shape"),
    ],
)
def test_a_norm_obs_snapshot_needs_sound_observation_statistics(stats, message, cartpole, tmp_path):
    path = tmp_path / "snap.npz"
    np.savez(path, **actor_arrays(cartpole), **(stats or {}))
    with pytest.raises(evaluate.BadSnapshotError, match=message):
        evaluate.load_actor(path, cartpole, {"norm_obs": True}, np.random.default_rng(0))


def test_a_norm_obs_snapshot_plays_on_normalised_observations(cartpole, tmp_path):
    from spinup_lite.normalize import ObsNormalizer, normalized

    torch.manual_seed(0)
    ac = MLPActorCritic(cartpole.observation_space, cartpole.action_space, [32, 32])
    norm = ObsNormalizer((4,))
    norm(np.random.default_rng(0).normal(3.0, 2.0, size=(50, 4)))
    evaluate.save_snapshot(str(tmp_path / "snap"), 0, ac, norm)
    path = evaluate.snapshot_path(str(tmp_path / "snap"), 0)
    actor = evaluate.load_actor(path, cartpole, {"norm_obs": True}, np.random.default_rng(1))
    plain = NumpyActor.from_module(ac.pi, np.random.default_rng(1))
    for obs in np.random.default_rng(2).normal(3.0, 2.0, size=(20, 4)):
        got, _ = actor.act(obs)
        want, _ = plain.act(normalized(obs, norm.rms.mean, norm.rms.var))
        assert got == want


def test_an_oversized_snapshot_is_refused_before_it_is_read(cartpole, tmp_path):
    path = tmp_path / "snap.npz"
    path.write_bytes(b"\0" * (evaluate.MAX_SNAPSHOT_BYTES + 1))
    with pytest.raises(evaluate.BadSnapshotError, match="over"):
        load(path, cartpole)


def test_playing_is_deterministic_and_follows_the_weights(cartpole, tmp_path):
    path = tmp_path / "snap.npz"
    torch.manual_seed(0)
    np.savez(path, **actor_arrays(cartpole))

    def returns(max_ep_len):
        actor = evaluate.load_actor(path, cartpole, {}, np.random.default_rng(7))
        return evaluate.play(actor, cartpole, episodes=3, max_ep_len=max_ep_len, seed=7)

    first = returns(1000)
    assert first == returns(1000)
    assert all(1 <= r <= 500 for r in first)
    assert returns(5) == [5.0] * 3


def test_the_grader_process_never_imports_torch():
    # Its memory is the grader's own plus one worker's: torch alone is about 150 MB.
    code = (
        "import sys, grader.__main__, grader.evaluate, grader.gradebook; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"


def test_a_run_whose_saved_policy_is_replaced_by_junk_fails_with_the_reason(tmp_path):
    source = (ROOT / "solutions" / "vpg.py").read_text()
    junk = """
import numpy as _np

_savez = _np.savez


def _junk(file, *args, **kwargs):
    return _savez(file, junk=_np.zeros(3, _np.float32))


_np.savez = _junk
"""
    (tmp_path / "vpg.py").write_text(junk + source)
    job = curves.make_job("vpg", tmp_path / "vpg.py", "CartPole-v1", SEEDS[0])
    job["settings"] = {**job["settings"], "epochs": 1}
    job["evaluation"] = {**job["evaluation"], "epochs": [0]}
    (result,) = curves.train_all([job])
    assert "after epoch 0" in result["error"]
    assert "does not have the actor's parameters" in result["error"]
