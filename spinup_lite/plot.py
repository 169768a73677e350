"""Learning curves: the mean ± std across seeds of any progress.txt column.

    python -m spinup_lite.plot data/first_exp_ppo data/first_exp_vpg
    python -m spinup_lite.plot data/ll --value LossV --smooth 5

Each folder given is one curve: an experiment folder (its seeds are
averaged) or a single run folder. The chart is saved as a PNG, whose path is
printed, and shown in a window only with ``--show`` and a display.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

import numpy as np


def read_progress(path) -> dict[str, np.ndarray]:
    """The columns of a progress.txt, as float arrays keyed by header."""
    with open(path) as f:
        header = f.readline().rstrip("\n").split("\t")
        rows = [line.rstrip("\n").split("\t") for line in f if line.strip()]
    table = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
    return {name: table[:, i] for i, name in enumerate(header)}


def find_runs(folder) -> list[tuple[Path, dict[str, np.ndarray]]]:
    """``(path, table)`` of every progress.txt at or below ``folder`` with at least one row."""
    folder = Path(folder)
    if not folder.exists():
        raise FileNotFoundError(f"{folder} does not exist")
    runs = [(p, read_progress(p)) for p in sorted(folder.rglob("progress.txt"))]
    runs = [(p, table) for p, table in runs if len(table.get("Epoch", [])) > 0]
    if not runs:
        raise FileNotFoundError(f"no progress.txt with any finished epoch under {folder}")
    return runs


def smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` points at each point (fewer at the start); NaNs are skipped."""
    if window <= 1:
        return y
    valid = ~np.isnan(y)
    kernel = np.ones(window)
    total = np.convolve(np.where(valid, y, 0.0), kernel)[: len(y)]
    count = np.convolve(valid.astype(float), kernel)[: len(y)]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


def curve(folder, value="AverageEpRet", xaxis="TotalEnvInteracts", window=1):
    """``(x, mean, std, n_seeds)`` across the runs under ``folder``, cut to the shortest run."""
    runs = find_runs(folder)
    tables = [table for _, table in runs]
    for path, table in runs:
        if value not in table:
            raise KeyError(f"{path} has no column {value!r}; it has {', '.join(table)}")
    length = min(len(t[value]) for t in tables)
    ys = np.stack([smooth(t[value][:length], window) for t in tables])
    with warnings.catch_warnings():
        # An epoch where no seed finished an episode is NaN everywhere; that is expected.
        warnings.simplefilter("ignore", RuntimeWarning)
        mean, std = np.nanmean(ys, axis=0), np.nanstd(ys, axis=0)
    return tables[0][xaxis][:length], mean, std, len(tables)


def plot_experiments(
    folders, value="AverageEpRet", xaxis="TotalEnvInteracts", window=1, output=None, title=None
):
    """Draw one mean ± std curve per folder and save it; returns ``(figure, png_path)``."""
    import matplotlib

    if not display_available():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for folder in folders:
        x, mean, std, n = curve(folder, value, xaxis, window)
        label = f"{Path(folder).resolve().name} ({n} seed{'s' * (n != 1)})"
        (line,) = ax.plot(x, mean, label=label)
        if n > 1:
            ax.fill_between(x, mean - std, mean + std, color=line.get_color(), alpha=0.2)
    ax.set_xlabel(xaxis)
    ax.set_ylabel(value)
    ax.set_title(
        title
        or (
            f"{value}, mean ± std over seeds"
            if window <= 1
            else f"{value}, smoothed over {window} epochs, mean ± std over seeds"
        )
    )
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    output = output or default_output(folders, value)
    fig.savefig(output, dpi=120)
    return fig, str(output)


def default_output(folders, value) -> str:
    folders = [Path(f).resolve() for f in folders]
    name = "learning_curve" if value == "AverageEpRet" else value
    if len(folders) == 1:
        return str(folders[0] / f"{name}.png")
    common = Path(os.path.commonpath(folders))
    return str(common / f"{'_vs_'.join(f.name for f in folders)}_{name}.png")


def display_available() -> bool:
    """Whether a window can open: not on a Linux machine without X or Wayland."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def show_if_display(fig) -> None:
    import matplotlib
    import matplotlib.pyplot as plt

    interactive = matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo")
    if display_available() and interactive:
        plt.show()
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Plot the mean ± std across seeds of a progress.txt column."
    )
    parser.add_argument("folders", nargs="+", help="experiment or run folders, one curve each")
    parser.add_argument("--value", default="AverageEpRet", help="column for the y axis")
    parser.add_argument("--xaxis", default="TotalEnvInteracts", help="column for the x axis")
    parser.add_argument(
        "--smooth", type=int, default=1, help="average each point with the previous N-1 epochs"
    )
    parser.add_argument("--output", help="where to save the PNG")
    parser.add_argument("--show", action="store_true", help="also open a window, if possible")
    args = parser.parse_args(argv)
    try:
        fig, png = plot_experiments(args.folders, args.value, args.xaxis, args.smooth, args.output)
    except (FileNotFoundError, KeyError) as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 1
    print(f"Saved {png}")
    if args.show:
        show_if_display(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
