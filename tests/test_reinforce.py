"""The REINFORCE lab: its returns by hand, and the loop that feeds it whole episodes."""

import pytest
import torch

from spinup_lite.algos import get_lab, train
from spinup_lite.impl import load_impl

SOLUTION = load_impl("reinforce", "solutions")


def test_returns_to_go_by_hand_stop_at_each_episodes_end():
    # Two episodes back to back, γ = 0.5: [1, 2, 3] and [4, 5].
    data = dict(
        rew=torch.tensor([1.0, 2.0, 3.0, 4.0, 5.0]),
        episode_end=torch.tensor([0.0, 0.0, 1.0, 0.0, 1.0]),
    )
    ret = SOLUTION.discounted_returns(data, 0.5)
    expected = [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3.0, 4 + 0.5 * 5, 5.0]
    torch.testing.assert_close(ret, torch.tensor(expected))


def rows_and_batches(monkeypatch, **kwargs):
    batches = []
    real = SOLUTION.update_rule

    def spy(data, *args):
        batches.append({k: v.clone() for k, v in data.items()})
        return real(data, *args)

    monkeypatch.setattr(SOLUTION, "update_rule", spy)
    settings = dict(epochs=2, steps_per_epoch=300, quiet=True, seed=0)
    rows = train(get_lab("reinforce"), SOLUTION, "CartPole-v1", **{**settings, **kwargs})
    return rows, batches


@pytest.mark.parametrize("num_envs", [1, 3])
def test_the_batch_is_the_episodes_that_ended_and_the_cut_ones_are_dropped(monkeypatch, num_envs):
    rows, batches = rows_and_batches(monkeypatch, num_envs=num_envs)
    assert len(batches) == 2
    for row, data in zip(rows, batches, strict=True):
        ends = data["episode_end"]
        assert ends[-1] == 1  # the batch ends on an episode's last step: nothing cut is left
        ended_steps = int(ends.sum()) * row["EpLen"]  # the episodes that ended, whole
        if num_envs == 1:
            # Every epoch starts afresh: the episodes that ended are the batch.
            assert len(ends) == pytest.approx(ended_steps)
        else:
            # Episodes run on across epochs: the head of one that began in the previous
            # epoch is not in this one's batch (its returns-to-go need only what follows).
            assert len(ends) <= ended_steps
        assert len(ends) < 300  # the epoch's cut paths (one per env) were dropped


def test_its_table_has_no_value_columns(monkeypatch):
    rows, _ = rows_and_batches(monkeypatch, epochs=1)
    assert not [k for k in rows[0] if "V" in k.replace("KL", "")]
    assert {"LossPi", "DeltaLossPi", "KL", "Entropy", "AverageEpRet"} <= set(rows[0])


def test_an_epoch_with_no_ended_episode_skips_the_update_and_says_so(monkeypatch):
    # 8 steps of CartPole end no episode: there is nothing to weigh by a return.
    torch.manual_seed(0)
    with pytest.warns(UserWarning, match="no episode ended"):
        rows, batches = rows_and_batches(monkeypatch, epochs=2, steps_per_epoch=8)
    assert batches == []  # the student's update_rule was never called on an empty batch
    assert all(r["LossPi"] != r["LossPi"] for r in rows)  # NaN
