"""train.py's and test.py's error paths: each gives a clear message and loses nothing."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

import train
from spinup_lite.algos import LABS, get_lab

from .helpers import ROOT, TINY, run_script, script_env

TRAIN = ROOT / "train.py"


def test_help_explains_every_knob(workdir):
    out = run_script(TRAIN, "--help", cwd=workdir, check=0).stdout
    for flag in (
        "--env",
        "--algo",
        "--exp_name",
        "--hid",
        "--epochs",
        "--seed",
        "--cpu",
        "--steps_per_epoch",
        "--gamma",
        "--lam",
        "--clip_ratio",
        "--target_kl",
        "--impl",
        "--overwrite",
        "--num_envs",
        "--vector",
    ):
        assert flag in out, flag
    assert "default: 50" in out  # epochs


def test_unknown_env_lists_close_matches_and_writes_nothing(workdir):
    result = run_script(
        TRAIN, "--env", "CartPol-v1", "--algo", "ppo", "--exp_name", "x", cwd=workdir, check=1
    )
    assert "Unknown environment id 'CartPol-v1'" in result.stderr
    assert "CartPole-v1" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (workdir / "data").exists()


@pytest.mark.parametrize(
    ("algo", "flags", "says"),
    [
        ("ppo", ["--train_v_iters", "0"], "setting train_v_iters must be at least 1, not 0"),
        ("ppo", ["--gamma", "1.5"], "setting gamma must be between 0 and 1, not 1.5"),
        ("ppo", ["--epochs", "0"], "setting epochs must be at least 1, not 0"),
        # Out of range, these reach the student's code as a math error there: blamed on it.
        ("acktr", ["--kl_clip", "-1"], "setting kl_clip must be above 0, not -1.0"),
        ("acktr", ["--damping", "-1"], "setting damping must be above 0, not -1.0"),
        ("acktr", ["--lr", "0"], "setting lr must be above 0, not 0.0"),
        # A flag of another lab: a typo, or meant for another --algo.
        ("acktr", ["--clip_ratio", "0.3"], "acktr has no setting --clip_ratio; its settings are"),
    ],
)
def test_a_setting_out_of_its_range_is_a_clear_error_that_writes_nothing(
    workdir, algo, flags, says
):
    base = ["--env", "CartPole-v1", "--algo", algo, "--exp_name", "x", "--impl", "solutions"]
    result = run_script(TRAIN, *base, *flags, cwd=workdir, check=1)
    assert f"error: {says}" in result.stderr and "Traceback" not in result.stderr
    assert not (workdir / "data").exists()


def test_unfinished_lab_gets_a_short_message_not_a_traceback(workdir):
    result = run_script(
        TRAIN,
        "--env",
        "CartPole-v1",
        "--algo",
        "ppo",
        "--exp_name",
        "lab",
        *TINY,
        cwd=workdir,
        check=1,
    )
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert 2 <= len(lines) <= 3, result.stderr
    assert "update_rule" in lines[0] or "loss_pi_fn" in lines[0]
    assert "labs/ppo.py" in result.stderr and "--impl solutions" in result.stderr
    # Nothing was trained, so nothing is kept, and the same command can be rerun once fixed.
    assert not (workdir / "data" / "lab").exists()


def test_student_crash_names_the_file_and_line(workdir):
    impl = workdir / "mine"
    impl.mkdir()
    source = (ROOT / "solutions" / "vpg.py").read_text()
    (impl / "vpg.py").write_text(
        source.replace(
            "loss_pi = -(logp * adv).mean()", "loss_pi = -(logp * adv).mean() / undefined"
        )
    )
    result = run_script(
        TRAIN,
        "--env",
        "CartPole-v1",
        "--algo",
        "vpg",
        "--exp_name",
        "c",
        "--impl",
        str(impl),
        *TINY,
        cwd=workdir,
        check=1,
    )
    assert "NameError in loss_pi_fn" in result.stderr
    assert "vpg.py" in result.stderr and "undefined" in result.stderr


def test_existing_run_is_never_overwritten_silently(workdir):
    args = [
        TRAIN,
        "--env",
        "CartPole-v1",
        "--algo",
        "vpg",
        "--exp_name",
        "e",
        "--impl",
        "solutions",
        "--no_plot",
        *TINY,
    ]
    run_script(*args, cwd=workdir, check=0)
    progress = workdir / "data" / "e" / "e_s0" / "progress.txt"
    before = progress.read_text()
    result = run_script(*args, cwd=workdir, check=1)
    assert "already exists" in result.stderr and "--overwrite" in result.stderr
    assert progress.read_text() == before
    run_script(*args, "--overwrite", cwd=workdir, check=0)
    run_script(*args[: -len(TINY)], "--seed", "1", *TINY, cwd=workdir, check=0)  # new seed: ok


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--num_envs", "3"], "does not divide evenly among --cpu 1 × --num_envs 3"),
        (["--num_envs", "0"], "--num_envs and --cpu must be at least 1"),
        (["--vector", "threads"], "invalid choice: 'threads'"),
        (["--algo", "a2c", "--n_steps", "7"], "500 steps per epoch do not divide into rollouts"),
    ],
)
def test_bad_vector_env_flags_are_refused_before_anything_starts(workdir, flags, words):
    result = run_script(
        TRAIN, "--env", "CartPole-v1", "--algo", "ppo", "--exp_name", "v", "--impl",
        "solutions", *flags, cwd=workdir, check=None,
    )  # fmt: skip
    assert result.returncode != 0 and words in result.stderr
    assert "Traceback" not in result.stderr
    assert not (workdir / "data").exists()


def test_hidden_sizes_in_both_spellings(workdir):
    for i, hid in enumerate((["16", "8"], ["[16,8]"])):
        run_script(
            TRAIN,
            "--env",
            "CartPole-v1",
            "--algo",
            "vpg",
            "--exp_name",
            f"h{i}",
            "--impl",
            "solutions",
            "--no_plot",
            "--hid",
            *hid,
            *TINY,
            cwd=workdir,
            check=0,
        )
        ckpt = torch.load(workdir / "data" / f"h{i}" / f"h{i}_s0" / "model.pt")
        assert ckpt["ac_kwargs"]["hidden_sizes"] == [16, 8]


def _default_ctrl_c():
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@pytest.mark.parametrize("cpu", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_ctrl_c_keeps_progress_and_the_latest_model(workdir, cpu):
    cmd = [sys.executable, str(TRAIN), "--env", "CartPole-v1", "--algo", "ppo",
           "--exp_name", "cc", "--impl", "solutions", "--steps_per_epoch", "400",
           "--epochs", "10000", "--train_pi_iters", "5", "--train_v_iters", "5",
           "--cpu", str(cpu)]  # fmt: skip
    # A session of its own, so that the Ctrl-C reaches every process, as from a terminal;
    # and Ctrl-C's default action, as a shell gives it (a pytest-xdist worker may ignore
    # or block SIGINT, and a child inherits both).
    proc = subprocess.Popen(
        cmd,
        cwd=workdir,
        env=script_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_ctrl_c,
    )
    progress = workdir / "data" / "cc" / "cc_s0" / "progress.txt"
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            if progress.exists() and len(progress.read_text().splitlines()) >= 3:
                break
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:  # never leave a 10000-epoch run behind
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Interrupted after" in err and "model.pt" in err
    rows = progress.read_text().splitlines()
    assert len(rows) >= 3 and all(len(r.split("\t")) == len(rows[0].split("\t")) for r in rows)
    ckpt = torch.load(progress.parent / "model.pt")
    assert ckpt["epoch"] >= len(rows) - 2  # the model of the last finished epoch (or later)
    assert os.path.exists(progress.parent / "learning_curve.png")


def test_test_py_lists_existing_runs_for_a_missing_experiment(workdir):
    run_script(
        TRAIN,
        "--env",
        "CartPole-v1",
        "--algo",
        "vpg",
        "--exp_name",
        "there",
        "--impl",
        "solutions",
        "--no_plot",
        *TINY,
        cwd=workdir,
        check=0,
    )
    result = run_script(ROOT / "test.py", "--exp_name", "nothere", cwd=workdir, check=1)
    assert "no trained model for experiment 'nothere'" in result.stderr
    assert "there  (seeds 0)" in result.stderr


def test_a_committed_run_without_its_weights_says_so(workdir):
    # results/ keeps each run's table and config, not its model.pt: say that, not "train first".
    committed = ROOT / "results" / "carracing" / "runs" / "gaussian" / "gaussian_s0"
    run = workdir / "data" / "gaussian" / "gaussian_s0"
    run.mkdir(parents=True)
    for name in ("progress.txt", "config.json"):  # what the repository holds of it
        (run / name).write_bytes((committed / name).read_bytes())
    result = run_script(ROOT / "test.py", "--exp_name", "gaussian", cwd=workdir, check=1)
    assert "gaussian_s0 kept its progress.txt and config.json but not its weights" in result.stderr
    assert "run train.py first" not in result.stderr and "Traceback" not in result.stderr


def test_all_unfinished_functions_are_named_at_once_and_nothing_trains(workdir):
    result = run_script(
        TRAIN, "--env", "CartPole-v1", "--algo", "vpg", "--exp_name", "u", cwd=workdir,
        check=1,
    )  # fmt: skip
    assert "loss_pi_fn, loss_v_fn and update_rule are still TODO" in result.stderr
    assert "--impl solutions" in result.stderr  # solutions/ is there in this repository
    assert "Traceback" not in result.stderr and not (workdir / "data").exists()


def test_a_handout_without_solutions_is_not_told_to_use_them(tmp_path, monkeypatch):
    from spinup_lite import impl

    lab = impl.load_impl("vpg", "labs")
    monkeypatch.setattr(impl, "ROOT", tmp_path)  # a copy with no solutions/ folder
    message = impl.unfinished_message(lab, impl.unfinished("vpg", lab), "vpg")
    assert "still TODO" in message and "--impl solutions" not in message


# Every spelling of a yes/no flag, and the value it means.
BOOL_SPELLINGS = [
    (["--{x}"], True),
    (["--no-{x}"], False),
    (["--{x}", "False"], False),
    (["--{x}", "True"], True),
    (["--{x}=false"], False),
    (["--{x}", "0"], False),
    (["--{x}", "1"], True),
    (["--{x}", "no"], False),
    (["--{x}", "yes"], True),
]


def _bool_settings():
    return [
        (lab.name, name, default)
        for lab in LABS.values()
        for name, default in lab.defaults().items()
        if isinstance(default, bool)
    ]


@pytest.mark.parametrize(("lab", "name", "default"), _bool_settings())
def test_every_bool_setting_of_every_lab_takes_every_spelling(lab, name, default):
    base = ["--env", "Pendulum-v1", "--algo", lab, "--exp_name", "x"]

    def trained_with(*flags):  # what the training loop gets
        given = train.given_settings(train.parse_args([*base, *flags]), get_lab(lab))
        return get_lab(lab).resolve({k: v for k, v in given.items() if k == name})[name]

    assert trained_with() is default
    for spelling, value in BOOL_SPELLINGS:
        assert trained_with(*(word.format(x=name) for word in spelling)) is value, spelling


def test_a_bool_flag_refuses_other_words_and_names_the_accepted_ones(capsys):
    with pytest.raises(SystemExit):
        train.parse_args(["--env", "Pendulum-v1", "--algo", "ppo_mb", "--exp_name", "x",
                          "--clip_vloss", "maybe"])  # fmt: skip
    err = capsys.readouterr().err
    assert "--clip_vloss" in err and "'maybe'" in err and "True or False" in err


def test_the_scripts_own_bool_flags_take_a_value_too():
    base = ["--env", "CartPole-v1", "--algo", "ppo", "--exp_name", "x"]
    args = train.parse_args([*base, "--overwrite", "False", "--tensorboard", "--no_plot", "1"])
    assert (args.overwrite, args.tensorboard, args.no_plot) == (False, True, True)


def test_clip_vloss_false_trains_with_clip_vloss_off(workdir):
    run_script(TRAIN, "--env", "Pendulum-v1", "--algo", "ppo_mb", "--exp_name", "nv",
               "--impl", "solutions", "--no_plot", "--clip_vloss", "False", "--norm_obs", "False",
               "--steps_per_epoch", "256", "--epochs", "1", "--update_epochs", "1",
               cwd=workdir, check=0)  # fmt: skip
    config = json.loads((workdir / "data" / "nv" / "nv_s0" / "config.json").read_text())
    assert config["clip_vloss"] is False and config["norm_obs"] is False
    assert config["norm_reward"] is True  # the lab's default, not given
