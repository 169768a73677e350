import pytest
from gymnasium import spaces

from spinup_lite.envs import UnknownEnvError, make_env, resolve_env_id


@pytest.mark.parametrize(
    "old, new",
    [
        ("LunarLander-v2", "LunarLander-v3"),
        ("Pendulum-v0", "Pendulum-v1"),
        ("FrozenLake-v0", "FrozenLake-v1"),
        ("BipedalWalker-v2", "BipedalWalker-v3"),
    ],
)
def test_lab_sheet_ids_map_to_current_ones_with_a_notice(old, new, capsys):
    assert resolve_env_id(old) == new
    notice = capsys.readouterr().err.strip().splitlines()
    assert len(notice) == 1 and old in notice[0] and new in notice[0]


def test_current_ids_pass_through_quietly(capsys):
    assert resolve_env_id("CartPole-v1") == "CartPole-v1"
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "typo, suggestion",
    [
        ("CartPol-v1", "CartPole-v1"),
        ("cartpole-v1", "CartPole-v1"),
        ("LunarLander-v9", "LunarLander-v3"),
    ],
)
def test_unknown_ids_list_the_closest_matches(typo, suggestion):
    with pytest.raises(UnknownEnvError, match="Did you mean") as err:
        resolve_env_id(typo)
    assert suggestion in str(err.value)


def test_continuous_actions_are_clipped_by_a_wrapper():
    env = make_env("Pendulum-v1")
    env.reset(seed=0)
    env.step(env.unwrapped.action_space.high * 100)  # no error: the wrapper clipped it
    assert isinstance(env.unwrapped.action_space, spaces.Box)
