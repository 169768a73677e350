"""train.py --resume: a run goes on from its last finished epoch, as if it had never stopped."""

import numpy as np
import pytest

from spinup_lite.plot import read_progress

from .helpers import ROOT, run_script

TRAIN = ROOT / "train.py"
SMALL = ["--env", "CartPole-v1", "--algo", "ppo", "--steps_per_epoch", "400", "--epochs", "5",
         "--no_plot"]  # fmt: skip

# The reference, killed (SIGKILL: no handler runs) inside its third update, mid-epoch 2.
KILLED_IN_THE_THIRD_UPDATE = """
import functools as _functools, os as _os, signal as _signal

_calls = __file__ + ".calls"


def _killed_in_the_third(update_rule):
    @_functools.wraps(update_rule)
    def wrapped(*args, **kwargs):
        n = int(open(_calls).read()) if _os.path.exists(_calls) else 0
        open(_calls, "w").write(str(n + 1))
        if n == 2:
            _os.kill(_os.getpid(), _signal.SIGKILL)
        return update_rule(*args, **kwargs)

    return wrapped


update_rule = _killed_in_the_third(update_rule)
"""


def test_a_run_killed_mid_epoch_resumes_from_its_last_finished_epoch_bit_for_bit(workdir):
    killer = workdir / "killer"
    killer.mkdir()
    (killer / "ppo.py").write_text((ROOT / "solutions" / "ppo.py").read_text()
                                   + KILLED_IN_THE_THIRD_UPDATE)  # fmt: skip
    run_script(TRAIN, *SMALL, "--exp_name", "whole", "--impl", "solutions", cwd=workdir, check=0)
    killed = run_script(TRAIN, *SMALL, "--exp_name", "cut", "--impl", killer, cwd=workdir)
    assert killed.returncode == -9
    cut = workdir / "data" / "cut" / "cut_s0"
    assert len(read_progress(cut / "progress.txt")["Epoch"]) == 2  # epochs 0 and 1 finished
    resumed = run_script(TRAIN, "--exp_name", "cut", "--resume", "--no_plot", cwd=workdir,
                         check=0)  # fmt: skip
    assert "Resuming data/cut/cut_s0 at epoch 2 of 5." in resumed.stdout
    whole = read_progress(workdir / "data" / "whole" / "whole_s0" / "progress.txt")
    again = read_progress(cut / "progress.txt")
    assert list(again) == list(whole) and len(again["Epoch"]) == 5
    for column in whole:
        if column != "Time":  # the only column that differs between identical runs
            np.testing.assert_array_equal(again[column], whole[column], err_msg=column)
    assert np.all(np.diff(again["Time"]) > 0)  # the clock goes on from where it stopped


@pytest.mark.parametrize(
    ("flags", "says"),
    [
        (["--exp_name", "none"], "error: nothing to resume: no run at data/none/none_s0"),
        (["--exp_name", "done", "--epochs", "9"], "leave out --epochs"),
        (["--exp_name", "done"], "error: data/done/done_s0 has finished all its 2 epochs"),
    ],
)
def test_resume_says_plainly_what_it_cannot_do(workdir, flags, says):
    run_script(TRAIN, *SMALL[:-3], "--epochs", "2", "--no_plot", "--exp_name", "done",
               "--impl", "solutions", cwd=workdir, check=0)  # fmt: skip
    result = run_script(TRAIN, *flags, "--resume", cwd=workdir, check=1)
    assert says in result.stderr and "Traceback" not in result.stderr


def test_a_state_that_cannot_be_saved_leaves_the_run_going_unresumable(tmp_path, capsys):
    # A lab state holding a lambda does not pickle: the run trains on, and says so.
    import copy

    from spinup_lite.algos import get_lab, train
    from spinup_lite.impl import load_impl

    lab = copy.copy(get_lab("ppo_kl"))
    first = lab.initial_state
    object.__setattr__(lab, "initial_state", lambda s: {**first(s), "f": lambda x: x})
    rows = train(lab, load_impl("ppo_kl", "solutions"), "CartPole-v1", epochs=2,
                 steps_per_epoch=400, quiet=True, output_dir=str(tmp_path))  # fmt: skip
    assert len(rows) == 2 and (tmp_path / "model.pt").is_file()
    assert not list(tmp_path.glob("resume*"))
    assert capsys.readouterr().out.count("this run cannot be resumed") == 1
