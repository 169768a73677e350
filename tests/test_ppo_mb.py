"""The ppo_mb lab: minibatches, CleanRL's defaults, and the losses by hand."""

import json

import pytest
import torch

import train as train_script
from spinup_lite.algos import get_lab, train
from spinup_lite.algos.lab import make_optimizers
from spinup_lite.algos.ppo_mb import minibatch_indices
from spinup_lite.impl import load_impl

LAB = get_lab("ppo_mb")
SOLUTION = load_impl("ppo_mb", "solutions")


def test_minibatches_cover_the_rollout_once_per_pass_and_reshuffle():
    torch.manual_seed(0)
    minibatches = minibatch_indices(64, 4)
    first, second = minibatches(), minibatches()
    for batches in (first, second):
        assert [len(b) for b in batches] == [16] * 4
        assert sorted(torch.cat(batches).tolist()) == list(range(64))
    assert not torch.equal(torch.cat(first), torch.cat(second))
    with pytest.raises(ValueError, match="do not split"):
        minibatch_indices(60, 8)


def test_the_order_depends_on_the_seed_not_on_what_the_student_draws():
    torch.manual_seed(3)
    a = minibatch_indices(32, 4)
    torch.rand(100)  # the student's code draws from the global RNG in between
    order_a = torch.cat(a())
    torch.manual_seed(3)
    b = minibatch_indices(32, 4)
    assert torch.equal(order_a, torch.cat(b()))


def test_the_losses_by_hand():
    from gymnasium import spaces

    from spinup_lite.actor_critic import MLPActorCritic

    torch.manual_seed(0)
    ac = MLPActorCritic(spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), (8,))
    obs, act = torch.randn(6, 3), torch.randn(6, 2)
    with torch.no_grad():
        _, logp = ac.pi(obs, act)
        v = ac.v(obs)
    adv = torch.tensor([1.0, -2.0, 3.0, 0.5, -1.0, 2.0])
    data = dict(obs=obs, act=act, adv=adv, logp=logp - 0.3, val=v + 0.5, ret=v + 1.0)
    loss_pi, info = SOLUTION.loss_pi_fn(data, ac, 0.2, 0.0)
    # ratio = e^0.3 = 1.35 > 1.2 everywhere: min(r A, clip(r) A) = 1.2 A where A > 0, r A below.
    a = (adv - adv.mean()) / (adv.std() + 1e-8)
    r = torch.exp(torch.tensor(0.3))
    expected = -torch.where(a > 0, 1.2 * a, r * a).mean()
    torch.testing.assert_close(loss_pi, expected)
    assert info["cf"] == 1.0
    # V is 0.5 below val_old: clipped, it can only come 0.2 of the way; ret is 1 above V.
    clipped = SOLUTION.loss_v_fn(data, ac, 0.2, True)
    torch.testing.assert_close(clipped, torch.tensor(0.5 * 1.0))  # max(1², (1 − 0.3)²)
    data["ret"] = v - 0.5  # below V: the clipped value (V + 0.3) is further from it
    torch.testing.assert_close(SOLUTION.loss_v_fn(data, ac, 0.2, True), torch.tensor(0.5 * 0.64))
    torch.testing.assert_close(SOLUTION.loss_v_fn(data, ac, 0.2, False), torch.tensor(0.5 * 0.25))


def test_an_update_takes_epochs_times_minibatches_steps(monkeypatch):
    steps = []
    real = torch.optim.Adam.step

    def spy(self, *args, **kwargs):
        steps.append(1)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.Adam, "step", spy)
    train(LAB, SOLUTION, "Pendulum-v1", epochs=2, steps_per_epoch=256, num_minibatches=4,
          update_epochs=3, quiet=True)  # fmt: skip
    assert len(steps) == 2 * 3 * 4


def test_the_defaults_are_cleanrls(tmp_path):
    s = LAB.defaults()
    assert (s["steps_per_epoch"], s["lam"], s["gamma"]) == (2048, 0.95, 0.99)
    assert (s["update_epochs"], s["num_minibatches"]) == (10, 32)
    assert (s["lr"], s["clip_ratio"], s["ent_coef"]) == (3e-4, 0.2, 0.0)
    assert (s["hidden_sizes"], s["init"], s["log_std"]) == ((64, 64), "orthogonal", 0.0)
    assert (s["vf_coef"], s["max_grad_norm"], s["clip_vloss"]) == (0.5, 0.5, True)
    assert s["norm_obs"] and s["norm_reward"] and s["anneal_lr"]
    argv = ["--env", "Pendulum-v1", "--algo", "ppo_mb", "--exp_name", "d", "--impl", "solutions",
            "--data_dir", str(tmp_path), "--epochs", "1", "--no_plot"]  # fmt: skip
    assert train_script.main(argv) == 0
    config = json.loads((tmp_path / "d" / "d_s0" / "config.json").read_text())
    assert config["steps_per_epoch"] == 2048 and config["lam"] == 0.95
    assert config["hidden_sizes"] == [64, 64] and config["init"] == "orthogonal"
    assert config["norm_obs"] is True
    ckpt = torch.load(tmp_path / "d" / "d_s0" / "model.pt", weights_only=True)
    assert ckpt["obs_norm"] is not None


def test_a_flag_given_beats_the_labs_default_and_other_labs_keep_spinning_ups(tmp_path):
    args = train_script.parse_args(["--env", "Pendulum-v1", "--algo", "ppo_mb", "--exp_name",
                                    "x", "--steps_per_epoch", "1024", "--no-norm_obs"])  # fmt: skip
    assert args.steps_per_epoch == 1024 and args.norm_obs is False and args.lam == 0.95
    args = train_script.parse_args(["--env", "Pendulum-v1", "--algo", "ppo", "--exp_name", "x"])
    expected = (4000, 0.97, False, [32, 32])
    assert (args.steps_per_epoch, args.lam, args.norm_obs, args.hid) == expected


def test_one_adam_with_eps_1e5_over_both_networks():
    from gymnasium import spaces

    from spinup_lite.actor_critic import MLPActorCritic

    ac = MLPActorCritic(spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), (8,))
    (opt,) = make_optimizers(LAB, ac, LAB.resolve({})).values()
    assert opt.defaults["eps"] == 1e-5
    assert sum(p.numel() for g in opt.param_groups for p in g["params"]) == sum(
        p.numel() for p in ac.parameters()
    )
