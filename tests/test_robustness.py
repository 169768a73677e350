"""The robustness evaluation: perturbations that do what they say, seeded numbers, clear errors."""

import json

import numpy as np
import pytest

from spinup_lite import evaluate, perturbations
from spinup_lite.algos import get_lab, train
from spinup_lite.envs import make_env
from spinup_lite.impl import load_impl

from .helpers import register_offset_cartpole

register_offset_cartpole()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A PPO policy trained with --norm_obs on CartPole with offset observations, and the
    AverageEpRet of its last epoch."""
    data = tmp_path_factory.mktemp("runs")
    settings = dict(epochs=12, steps_per_epoch=2000, norm_obs=True, quiet=True, seed=0)
    rows = train(get_lab("ppo"), load_impl("ppo", "solutions"), "OffsetCartPole-v0",
                 output_dir=str(data / "rob" / "rob_s0"), **settings)  # fmt: skip
    return data, rows[-1]["AverageEpRet"]


def run_evaluate(data, *flags):
    argv = ["--exp_name", "rob", "--data_dir", str(data), "--episodes", "10", *flags]
    assert evaluate.main(argv) == 0
    return json.loads((data / "rob" / "rob_s0" / "robustness" / "robustness.json").read_text())


def test_the_unperturbed_evaluation_reproduces_the_training_return(trained):
    data, train_return = trained
    assert train_return > 100  # it learned
    report = run_evaluate(data, "--perturb", "obs_noise", "--levels", "0", "--success", "100")
    (level,) = report["perturbations"]["obs_noise"]["levels"]
    assert level["mean"] > 0.6 * train_return, (level, train_return)
    assert level["success"] == np.mean(np.array(level["returns"]) >= 100)


def test_strong_action_noise_lowers_the_return_and_the_png_is_drawn(trained):
    data, _ = trained
    report = run_evaluate(data, "--perturb", "action_noise", "--levels", "0", "0.8")
    none, strong = report["perturbations"]["action_noise"]["levels"]
    assert strong["mean"] < 0.7 * none["mean"], (none, strong)  # 80% of actions random
    assert report["success_threshold"] == 475.0  # CartPole's reward_threshold
    png = data / "rob" / "rob_s0" / "robustness" / "robustness.png"
    assert png.stat().st_size > 10_000


def test_the_same_command_gives_the_same_numbers(trained):
    data, _ = trained
    flags = ("--perturb", "obs_noise", "action_noise", "--levels", "0", "0.3")
    first, second = run_evaluate(data, *flags), run_evaluate(data, *flags)
    assert first["perturbations"] == second["perturbations"]
    # ... and the noise is there: another test seed gives other numbers.
    other = run_evaluate(data, *flags, "--test_seed", "5")
    assert other["perturbations"] != first["perturbations"]


def test_an_unknown_perturbation_is_an_error_that_lists_the_known(trained, capsys):
    data, _ = trained
    with pytest.raises(SystemExit, match="has no perturbation wind") as exc:
        evaluate.main(["--exp_name", "rob", "--data_dir", str(data), "--perturb", "wind"])
    assert "obs_noise" in str(exc.value) and "action_noise" in str(exc.value)
    with pytest.raises(perturbations.UnknownPerturbationError, match="(?s)gravity.*wind"):
        perturbations.lookup("LunarLander-v3", ["g"])  # Pendulum's, not the lander's


def test_physics_perturbations_set_the_envs_own_parameters():
    def built(env_id, name, strength):
        (p,) = perturbations.lookup(env_id, [name])
        env = make_env(env_id, **p.make_kwargs(strength))
        return p.wrap(env, strength, np.random.default_rng(0)).unwrapped

    lander = built("LunarLander-v3", "wind", 10.0)
    assert lander.enable_wind and lander.wind_power == 10.0 and lander.turbulence_power == 0.0
    assert built("LunarLander-v3", "gravity", -5.0).world.gravity[1] == pytest.approx(-5.0)
    assert built("LunarLanderContinuous-v3", "turbulence", 1.0).turbulence_power == 1.0
    pendulum = built("Pendulum-v1", "l", 1.5)
    assert (pendulum.l, pendulum.g, pendulum.m) == (1.5, 10.0, 1.0)
    assert built("Pendulum-v1", "g", 12.5).g == 12.5
    cart = built("CartPole-v1", "masspole", 0.4)
    assert cart.polemass_length == pytest.approx(0.4 * 0.5)  # derived values follow
    assert cart.total_mass == pytest.approx(1.4)


def test_mujoco_masses_and_frictions_scale_from_the_model_as_built():
    base = make_env("Hopper-v5").unwrapped.model
    mass, friction = base.body_mass.copy(), base.geom_friction.copy()
    inertia = base.body_inertia.copy()
    for factor in (0.5, 1.5):
        (p,) = perturbations.lookup("Hopper-v5", ["mass"])
        model = p.wrap(make_env("Hopper-v5"), factor, None).unwrapped.model
        # a denser body: its inertia scales with its mass
        np.testing.assert_allclose(model.body_mass, mass * factor)
        np.testing.assert_allclose(model.body_inertia, inertia * factor)
        (p,) = perturbations.lookup("Hopper-v5", ["friction"])
        model = p.wrap(make_env("Hopper-v5"), factor, None).unwrapped.model
        np.testing.assert_allclose(model.geom_friction, friction * factor)
    assert set(perturbations.for_env("Walker2d-v5")) >= {"mass", "friction", "obs_noise"}


def test_noise_has_the_strength_it_is_given():
    rng = np.random.default_rng(0)
    clean = make_env("CartPole-v1")
    noisy = perturbations.ObservationNoise(make_env("CartPole-v1"), 0.3, rng)
    diffs = [noisy.reset(seed=s)[0] - clean.reset(seed=s)[0] for s in range(400)]
    assert np.std(diffs) == pytest.approx(0.3, rel=0.1)

    env = perturbations.ActionNoise(make_env("CartPole-v1"), 0.5, rng)
    changed = np.mean([env.action(0) != 0 for _ in range(4000)])
    assert changed == pytest.approx(0.25, abs=0.03)  # random half the time, right half of that
    box = perturbations.ActionNoise(make_env("Pendulum-v1"), 0.1, rng)  # range [-2, 2]
    pushes = [box.action(np.zeros(1))[0] for _ in range(4000)]
    assert np.std(pushes) == pytest.approx(0.1 * 2.0, rel=0.1)


def test_video_records_episodes_at_the_strongest_level(trained):
    data, _ = trained
    run_evaluate(data, "--perturb", "action_noise", "--levels", "0", "0.4", "--video",
                 "--video_episodes", "1")  # fmt: skip
    videos = data / "rob" / "rob_s0" / "robustness" / "videos"
    assert [p.name for p in videos.iterdir()] == ["action_noise_0.4"]
    assert len(list((videos / "action_noise_0.4").glob("*.mp4"))) == 1
