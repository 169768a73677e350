"""labs/ is generated from solutions/, and each unfinished function says so by name."""

import importlib.util
import subprocess
import sys

import gymnasium as gym
import pytest
import torch

from spinup_lite.actor_critic import MLPActorCritic
from spinup_lite.impl import load_impl
from spinup_lite.logger import EpochLogger

from .helpers import ROOT

sys.path.insert(0, str(ROOT))
from tools.make_labs import strip_solutions  # noqa: E402


def test_labs_are_in_sync_with_solutions():
    result = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "make_labs.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr


def test_strip_solutions_replaces_each_region_with_a_named_todo():
    source = (
        "def f(x):\n    y = 1\n    ### BEGIN SOLUTION\n    return x + y\n"
        "    ### END SOLUTION\n\n\ndef g():\n    ### BEGIN SOLUTION\n    pass\n"
        "    ### END SOLUTION\n"
    )
    out = strip_solutions(source, "labs/m.py")
    assert "return x + y" not in out and "    y = 1\n" in out
    assert 'raise NotImplementedError("f in labs/m.py' in out
    assert 'raise NotImplementedError("g in labs/m.py' in out
    namespace = {}
    exec(out, namespace)
    with pytest.raises(NotImplementedError, match="^f in"):
        namespace["f"](1)


def test_strip_solutions_rejects_unbalanced_markers():
    with pytest.raises(ValueError, match="never closed"):
        strip_solutions("def f():\n    ### BEGIN SOLUTION\n    pass\n", "x.py")


def batch(env_id="CartPole-v1", n=16):
    env = gym.make(env_id)
    ac = MLPActorCritic(env.observation_space, env.action_space, (8,))
    obs = torch.randn(n, env.observation_space.shape[0])
    act = torch.randint(0, 2, (n,)).float()
    data = dict(
        obs=obs, act=act, adv=torch.randn(n), ret=torch.randn(n), logp=ac.pi(obs, act)[1].detach()
    )
    return ac, data


@pytest.mark.parametrize("algo", ["ppo", "vpg"])
def test_every_lab_function_raises_not_implemented_error_naming_itself(algo):
    lab = load_impl(algo, "labs")
    ac, data = batch()
    opt = torch.optim.Adam(ac.parameters())
    calls = {
        "loss_pi_fn": lambda: (
            lab.loss_pi_fn(data, ac, 0.2) if algo == "ppo" else lab.loss_pi_fn(data, ac)
        ),
        "loss_v_fn": lambda: lab.loss_v_fn(data, ac),
        "update_rule": lambda: (
            lab.update_rule(data, opt, opt, EpochLogger(quiet=True), ac, 0.2, 80, 80, 0.01)
            if algo == "ppo"
            else lab.update_rule(data, opt, opt, EpochLogger(quiet=True), ac, 80)
        ),
    }
    for name, call in calls.items():
        with pytest.raises(NotImplementedError, match=f"{name} in labs/{algo}.py"):
            call()


@pytest.mark.parametrize("algo", ["ppo", "vpg"])
def test_solutions_import_only_what_the_labs_keep(algo):
    # The lab is the solution minus its regions; both must import cleanly on their own.
    for folder in ("labs", "solutions"):
        spec = importlib.util.spec_from_file_location(
            f"check_{folder}", ROOT / folder / f"{algo}.py"
        )
        spec.loader.exec_module(importlib.util.module_from_spec(spec))
