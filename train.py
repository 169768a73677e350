"""Train a lab (PPO, VPG, ...) with your code (labs/) or the reference (solutions/).

    python train.py --env CartPole-v1 --algo ppo --exp_name first_exp_ppo
    python train.py --env LunarLander-v3 --algo ppo --exp_name ll --cpu 2
    python train.py --env CartPole-v1 --algo ppo --exp_name ref --impl solutions

Everything goes to data/<exp_name>/<exp_name>_s<seed>/: progress.txt (one
row per epoch), config.json, model.pt (the last epoch's policy), model_best.pt
(the policy of the epoch with the highest AverageEpRet), learning_curve.png
(unless --no_plot) and, with --tensorboard, tb/.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import typing
from dataclasses import dataclass
from types import ModuleType

from spinup_lite.actor_critic import ACTIVATIONS
from spinup_lite.algos import LABS, get_lab, train
from spinup_lite.algos.common import epoch_layout
from spinup_lite.algos.lab import Lab, LabContractError, LoopSettings, described
from spinup_lite.algos.resume import saved_epochs
from spinup_lite.cli import add_bool_flag
from spinup_lite.envs import VECTOR_MODES, UnknownEnvError, make_env, resolve_env_id
from spinup_lite.impl import ROOT as IMPL_ROOT
from spinup_lite.impl import (
    ImplError,
    display_path,
    explain_error,
    load_impl,
    unfinished,
    unfinished_message,
)
from spinup_lite.logger import MissingLogKeyError
from spinup_lite.mpi import mpi_fork, proc_id
from spinup_lite.normalize import check_normalizable
from spinup_lite.pixels import preprocessing
from spinup_lite.presets import PRESETS
from spinup_lite.spaces import image_shape


def parse_hidden_sizes(words: list[str]) -> list[int]:
    """Accept ``--hid 64 64``, ``--hid [64,64]`` and ``--hid "[64, 64]"``."""
    sizes = [int(n) for n in re.findall(r"-?\d+", " ".join(map(str, words)))]
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"--hid needs positive layer widths, got {words}")
    return sizes


def lab_defaults(of) -> str:
    """``of(lab)`` for most labs, then the labs that differ: "32 32; ppo_mb 64 64"."""
    values = [str(of(lab)) for lab in LABS.values()]
    most = max(set(values), key=values.count)
    return most + "".join(f"; {n} {v}" for n, v in zip(LABS, values) if v != most)


def build_parser(resuming: bool = False) -> argparse.ArgumentParser:
    """train.py's flags; ``resuming`` (--resume): the env and the lab come from the run."""
    parser = argparse.ArgumentParser(
        description="Train a lab's algorithm on a Gymnasium environment, Spinning Up style.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--env",
        required=not resuming,
        help="Gymnasium id, e.g. CartPole-v1; the lab sheet's old ids (LunarLander-v2, "
        "Pendulum-v0, ...) are mapped to today's, with a notice",
    )
    parser.add_argument(
        "--algo",
        required=not resuming,
        choices=sorted(LABS),
        help="the lab: " + ", ".join(f"{n} ({lab.title})" for n, lab in LABS.items()),
    )
    parser.add_argument("--exp_name", required=True, help="name of the experiment folder")
    parser.add_argument(
        "--act",
        default="tanh",
        choices=sorted(ACTIVATIONS),
        help="activation between hidden layers",
    )
    parser.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        help="start from a named set of settings: lab_sheet is --hid 128 128 --gamma 0.999, "
        "what the lab sheet's transcripts were made with; flags given too win",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument(
        "--cpu",
        type=int,
        default=1,
        help="number of processes (MPI); each collects a share of the steps",
    )
    parser.add_argument(
        "--num_envs",
        type=int,
        help="copies of the env each process steps together, acting on all of them at once "
        "(Gymnasium's vector envs); steps_per_epoch is split among them "
        f"(default: {lab_defaults(lambda lab: lab.num_envs)})",
    )
    parser.add_argument(
        "--vector",
        choices=sorted(VECTOR_MODES),
        default="sync",
        help="how the copies step: sync (one after another, in this process) or async "
        "(a subprocess each: worth it for envs whose step is slow)",
    )
    add_bool_flag(
        parser,
        "--preprocess",
        True,
        "wrap an env observed through pixels in its preprocessing (spinup_lite/pixels.py: "
        "CarRacing's crop to 84×84, grayscale, action repeat 4 and 4-frame stack)",
    )
    # The student handout ships no solutions/: its --help offers none.
    reference = "solutions (the reference), " if (IMPL_ROOT / "solutions").is_dir() else ""
    parser.add_argument(
        "--impl",
        default="labs",
        help=f"whose update_rule to run: labs (yours), {reference}or a folder holding <algo>.py",
    )
    parser.add_argument("--data_dir", default="data", help="where experiment folders go")
    add_bool_flag(
        parser, "--overwrite", False, "replace an existing run folder instead of stopping"
    )
    add_bool_flag(
        parser,
        "--resume",
        False,
        "go on with the run --exp_name (and --seed, --data_dir) from its last finished epoch, "
        "with the settings it started with: python train.py --exp_name X --resume",
    )
    add_bool_flag(
        parser,
        "--no_plot",
        False,
        "don't save or show the learning curve at the end",
        negation=False,
    )
    parser.add_argument(
        "--progress",
        choices=("table", "bar"),
        default="table",
        help="what the console shows each epoch: Spinning Up's table, or one line with the "
        "last AverageEpRet and the time left (progress.txt gets the table either way)",
    )
    add_bool_flag(
        parser,
        "--tensorboard",
        False,
        "also write every column of the table to <run>/tb for TensorBoard "
        "(tensorboard --logdir data)",
    )
    add_setting_flags(parser)
    return parser


def add_setting_flags(parser) -> None:
    """One flag per setting of the loop and of every lab, with each lab's default in its help."""
    groups = {
        "loop": parser.add_argument_group(
            "settings of every lab (Spinning Up's defaults, unless a lab has its own)"
        ),
        "lab": parser.add_argument_group(
            "settings of some labs (each lab's default given; one that the chosen --algo does "
            "not have is an error)"
        ),
    }
    for row in setting_rows():
        add_setting_flag(groups[row.group], row)


# A setting whose flag is not its name.
FLAGS = {"hidden_sizes": "hid"}


def flag_of(name: str) -> str:
    """The flag's name (and args' attribute) of setting ``name``: ``hid`` for hidden_sizes."""
    return FLAGS.get(name, name)


@dataclass(frozen=True)
class SettingRow:
    """One setting as train.py offers it: its flag's help, and its default for each lab."""

    name: str  # the setting's (the field of the labs' settings dataclasses)
    flag: str  # "--hid"
    group: str  # "loop": every lab has it; "lab": only some labs do
    kind: type  # its field's type: bool, int, float, str or tuple (of layer widths)
    choices: tuple | None
    defaults: str  # "0.97; ppo_mb 0.95", or "ppo 0.2, ppo_mb 0.2"
    help: str


def show(value) -> str:
    if isinstance(value, bool | str):
        return str(value)
    if isinstance(value, tuple):
        return " ".join(map(str, value))
    return f"{value:g}"


def setting_rows() -> list[SettingRow]:
    """Every setting of the loop, then every lab's own, from the labs' settings dataclasses:
    what the flags and README's flag table (python tools/make_docs.py) both say."""
    by_name: dict[str, list] = {}  # name -> [(lab, its default)], in the order declared
    for lab in LABS.values():
        for name, value in lab.defaults().items():
            by_name.setdefault(name, []).append((lab, value))
    rows = []
    for name, by_lab in by_name.items():
        first = by_lab[0][0]
        kind = typing.get_type_hints(first.settings)[name]
        kind = tuple if typing.get_origin(kind) is tuple else kind
        helps = {lab.name: described(lab.settings, name)["help"] for lab, _ in by_lab}
        if len(set(helps.values())) == 1:
            text = helps[first.name]
        else:
            text = "; ".join(f"{lab}: {h}" for lab, h in helps.items())
        if name in LoopSettings.__dataclass_fields__:
            loop = getattr(LoopSettings, name)
            own = [f"; {lab.name} {show(v)}" for lab, v in by_lab if v != loop]
            group, defaults = "loop", show(loop) + "".join(own)
        else:
            group, defaults = "lab", ", ".join(f"{lab.name} {show(v)}" for lab, v in by_lab)
        choices = described(first.settings, name).get("choices")
        rows.append(SettingRow(name, f"--{flag_of(name)}", group, kind, choices, defaults, text))
    return sorted(rows, key=lambda row: row.group != "loop")


def add_setting_flag(group, row: SettingRow) -> None:
    """The flag of one setting, read as its field's type: a yes/no setting takes --x,
    --x False and --no-x (spinup_lite.cli.add_bool_flag), layer widths --hid 64 64 or
    --hid [64,64] (parse_hidden_sizes, in main). SUPPRESS: a flag that was not given takes
    the chosen lab's own default (parse_args)."""
    text = f"{row.help} (default: {row.defaults})"
    if row.kind is bool:
        add_bool_flag(group, row.flag, argparse.SUPPRESS, text)
    elif row.kind is tuple:
        group.add_argument(row.flag, nargs="+", metavar="N", default=argparse.SUPPRESS, help=text)
    else:
        group.add_argument(
            row.flag, type=row.kind, choices=row.choices, default=argparse.SUPPRESS, help=text
        )


def run_dir(args) -> str:
    return os.path.join(args.data_dir, args.exp_name, f"{args.exp_name}_s{args.seed}")


def completed_epochs(output_dir: str) -> int:
    """Rows in progress.txt (0 when there is none)."""
    try:
        with open(os.path.join(output_dir, "progress.txt")) as f:
            return max(0, sum(1 for line in f if line.strip()) - 1)
    except FileNotFoundError:
        return 0


@dataclass
class Start:
    """What a run starts from, resolved once from the command line: the lab, the settings
    the command line gives it, the implementation (the student's module, or the
    reference), and the run's folder. The rest of the start is handed this."""

    lab: Lab
    settings: dict
    impl: ModuleType
    output_dir: str


def prepare(args) -> Start:
    """The run's :class:`Start`, after every check that can fail fast, before any process
    starts or any file is written (:func:`check_before_start`). In a process that
    ``mpi_fork`` started, the parent has made those checks and said what it had to say:
    the lab and its code are only looked up."""
    lab = get_lab(args.algo)
    settings = given_settings(args, lab)
    if os.environ.get("SPINUP_LITE_IN_MPI") == "1":
        args.env = resolve_env_id(args.env, quiet=True)
        impl = load_impl(args.algo, args.impl)
    else:
        impl = check_before_start(args, lab, settings)
    return Start(lab, settings, impl, run_dir(args))


def check_before_start(args, lab: Lab, settings: dict) -> ModuleType:
    """Every check that can fail fast, before any process starts or any file is written.

    Returns the loaded implementation.
    """
    others = other_labs_flags(args, lab)
    if others:  # --clip_ratio with --algo acktr: a typo, or a flag meant for another lab
        own = [f"--{flag_of(name)}" for name in lab.setting_fields()]
        sys.exit(
            f"error: {args.algo} has no setting {', '.join(others)}; its settings are "
            f"{', '.join(own)}"
        )
    try:  # a number out of its range (--epochs 0, --gamma 1.5)
        lab.resolve(settings)
    except (TypeError, ValueError) as exc:
        sys.exit(f"error: {exc}")
    if args.num_envs is None:
        args.num_envs = lab.num_envs
    own = lab.defaults()
    # A2C's epoch is a whole number of rollouts of n_steps; the other labs' is one.
    n_steps = getattr(args, "n_steps", own["n_steps"]) if "n_steps" in own else None
    try:
        epoch_layout(args.steps_per_epoch, args.cpu, args.num_envs, n_steps)
    except ValueError as exc:
        sys.exit(f"error: {exc}")
    try:
        args.env = resolve_env_id(args.env)
    except UnknownEnvError as exc:
        sys.exit(f"error: {exc}")
    env = make_env(args.env, quiet=True, wrappers=preprocessing(args.env, args.preprocess))
    env.close()
    try:
        lab.check_spaces(env.observation_space, env.action_space, args.dist)
        # Images ignore --norm_obs (start_run says so): the CNN scales its pixels itself.
        if args.norm_obs and image_shape(env.observation_space) is None:
            check_normalizable(env.observation_space)
    except ValueError as exc:
        sys.exit(f"error: {exc}")
    try:
        impl = load_impl(args.algo, args.impl)
    except ImplError as exc:
        sys.exit(f"error: {exc}")
    todo = unfinished(lab, impl)
    if todo:
        sys.exit(unfinished_message(impl, todo, args.algo))
    out = run_dir(args)
    if args.resume:
        done = saved_epochs(out)
        if done is None:
            sys.exit(
                f"error: {display_path(out)} holds no state to resume from (a run saves one at "
                "each epoch's end; this one finished none, or was made before --resume)"
            )
        if done >= args.epochs:
            sys.exit(f"error: {display_path(out)} has finished all its {args.epochs} epochs")
        print(f"Resuming {display_path(out)} at epoch {done} of {args.epochs}.", flush=True)
        return impl
    if os.path.exists(out):
        if not args.overwrite:
            sys.exit(
                f"error: {out} already exists ({completed_epochs(out)} epochs logged), and "
                "runs are never overwritten silently.\nUse another --exp_name or --seed, "
                "or add --overwrite to replace it."
            )
        shutil.rmtree(out)
    return impl


def given_settings(args, lab: Lab) -> dict:
    """The settings of ``lab`` that the command line gives (a preset's included)."""
    given = vars(args)
    return {name: given[flag_of(name)] for name in lab.setting_fields() if flag_of(name) in given}


def other_labs_flags(args, lab: Lab) -> list[str]:
    """The flags given that are settings of other labs, not of ``lab``."""
    given, own = vars(args), lab.setting_fields()
    return [
        row.flag for row in setting_rows() if row.name not in own and flag_of(row.name) in given
    ]


def algo_kwargs(args, start: Start) -> dict:
    """The arguments of :func:`spinup_lite.algos.train` for this run."""
    return dict(
        start.settings,
        env_id=args.env,
        activation=args.act,
        seed=args.seed,
        num_envs=args.num_envs,
        vector=args.vector,
        preprocess=args.preprocess,
        output_dir=start.output_dir,
        resume=args.resume,
        progress=args.progress,
        tensorboard=args.tensorboard,
    )


def remove_if_empty(output_dir: str) -> None:
    """Remove a run folder in which no epoch finished: there is nothing in it to keep."""
    if completed_epochs(output_dir) == 0 and os.path.isdir(output_dir):
        shutil.rmtree(output_dir)
        parent = os.path.dirname(output_dir)
        if os.path.isdir(parent) and not os.listdir(parent):
            os.rmdir(parent)


# What --resume may be given with: where the run is, and how the console shows it.
RESUME_FLAGS = {
    "--exp_name",
    "--seed",
    "--data_dir",
    "--resume",
    "--no_plot",
    "--progress",
    "--help",
}


def resumed_settings(argv: list[str]) -> dict | None:
    """With --resume, the flags' values that the run's config.json records (None without)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--exp_name")
    pre.add_argument("--seed", type=int, default=0)
    pre.add_argument("--data_dir", default="data")
    add_bool_flag(pre, "--resume", False, "")
    known, _ = pre.parse_known_args(argv)
    if not known.resume:
        return None
    if known.exp_name is None:
        sys.exit("error: --resume needs the --exp_name of the run to go on with")
    others = sorted({w.split("=")[0] for w in argv if w.startswith("--")} - RESUME_FLAGS)
    if others:
        sys.exit(
            f"error: --resume goes on with the settings the run started with; leave out "
            f"{', '.join(others)}"
        )
    config_file = os.path.join(run_dir(known), "config.json")
    if not os.path.isfile(config_file):
        sys.exit(f"error: nothing to resume: no run at {display_path(run_dir(known))}")
    with open(config_file) as f:
        config = json.load(f)
    given = {
        "env": config["env_id"], "algo": config["algo"], "act": config["activation"],
        "num_envs": config["num_envs"], "vector": config["vector"],
        "preprocess": config["preprocess"], "impl": config["impl"], "cpu": config["num_procs"],
        "tensorboard": config["tensorboard"],
    }  # fmt: skip
    lab = get_lab(config["algo"])
    given |= {flag_of(name): config[name] for name in lab.setting_fields() if name in config}
    return given


def parse_args(argv=None):
    """The command line, with a --preset's settings as defaults that explicit flags override
    (with --resume: the run's own settings)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    resumed = resumed_settings(argv)
    parser = build_parser(resuming=resumed is not None)
    if resumed is not None:
        parser.set_defaults(**resumed)
    args = parser.parse_args(argv)
    if args.preset:
        parser.set_defaults(**{flag_of(k): v for k, v in PRESETS[args.preset].items()})
        args = parser.parse_args(argv)
    # The loop's settings are read before training (the epoch's layout, --norm_obs's
    # check): the ones not given take the lab's defaults.
    defaults = get_lab(args.algo).defaults()
    for name in LoopSettings.__dataclass_fields__:
        if not hasattr(args, flag_of(name)):
            setattr(args, flag_of(name), defaults[name])
    try:
        args.hid = parse_hidden_sizes(args.hid)
    except argparse.ArgumentTypeError as exc:
        parser.error(str(exc))
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    start = prepare(args)
    mpi_fork(args.cpu)
    root = proc_id() == 0

    out, impl = start.output_dir, start.impl
    try:
        train(start.lab, impl, **algo_kwargs(args, start))
    except KeyboardInterrupt:
        if root:
            n = completed_epochs(out)
            print(
                f"\nInterrupted after {n} epoch(s). Kept {display_path(out)}: progress.txt "
                f"has {n} row(s)"
                + (
                    " and model.pt holds the last finished epoch; "
                    f"python train.py {resume_flags(args)} goes on from there."
                    if n
                    else "."
                ),
                file=sys.stderr,
            )
            if n and not args.no_plot:
                save_curve(out, show=False)
        return 130
    except LabContractError as exc:
        if root:
            remove_if_empty(out)
            print(f"error: in {display_path(impl.__file__)}, {exc}", file=sys.stderr)
        return 1
    except MissingLogKeyError as exc:
        if root:
            remove_if_empty(out)
            print(
                f"error: update_rule in {display_path(impl.__file__)} did not log a value: "
                f"{exc.args[0]}",
                file=sys.stderr,
            )
        return 1
    except Exception as exc:
        message = explain_error(exc, impl)
        if message is None:
            raise
        if root:
            remove_if_empty(out)
            print(message, file=sys.stderr)
        return 1

    if root:
        print(f"\nDone. Everything is in {display_path(out)}:")
        print("  progress.txt  one row per epoch (tab-separated)")
        print("  config.json   the settings of this run")
        print(
            f"  model.pt      the trained actor-critic (python test.py --exp_name {args.exp_name})"
        )
        print(
            "  model_best.pt the policy of the epoch with the highest AverageEpRet "
            f"(python test.py --exp_name {args.exp_name} --best)"
        )
        if args.tensorboard:
            print(
                f"  tb/           TensorBoard's event file (tensorboard --logdir {args.data_dir})"
            )
        if not args.no_plot:
            png = save_curve(out, show=True)
            print(f"  {os.path.basename(png)}  AverageEpRet against TotalEnvInteracts")
    return 0


def resume_flags(args) -> str:
    """The flags that resume this run."""
    words = ["--exp_name", args.exp_name]
    words += ["--seed", str(args.seed)] if args.seed != 0 else []
    words += ["--data_dir", args.data_dir] if args.data_dir != "data" else []
    return " ".join([*words, "--resume"])


def save_curve(out: str, show: bool) -> str:
    from spinup_lite.plot import plot_experiments, show_if_display

    fig, png = plot_experiments([out], output=os.path.join(out, "learning_curve.png"))
    if show:
        show_if_display(fig)
    return png


if __name__ == "__main__":
    sys.exit(main())
