"""The epoch logger: Spinning Up's console table, progress.txt and config.json (and, when
asked, a one-line progress bar instead of the table, and TensorBoard's event file).

During an epoch, code calls ``logger.store(Key=value)`` any number of times.
At the end of the epoch, ``logger.log_tabular("Key", ...)`` reduces what was
stored (over all MPI processes) to one number per column, and
``dump_tabular()`` prints the table and appends a row to ``progress.txt``.

Only process 0 prints and writes files.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from .heartbeat import Heartbeat
from .mpi import mpi_statistics_scalar, proc_id


def to_json(obj):
    """A JSON-serialisable version of ``obj``: classes and functions become their names."""
    if isinstance(obj, dict):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if isinstance(obj, (bool, int, str)) or obj is None:
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, np.generic):
        return to_json(obj.item())
    if hasattr(obj, "__name__"):
        return obj.__name__
    return str(obj)


class MissingLogKeyError(KeyError):
    """A column was requested that nothing stored during the epoch."""


class EpochLogger:
    """Collects values during an epoch and writes one row per epoch.

    Args:
        output_dir: where ``progress.txt`` and ``config.json`` go; None logs to the console only.
        quiet: print nothing each epoch (the file is still written).
        progress: ``"table"``, the whole table each epoch; ``"bar"``, one line (tqdm's) with
            the last AverageEpRet and the time left, for long runs.
        tensorboard: also write each row to ``<output_dir>/tb`` (``torch.utils.tensorboard``),
            one scalar per column at step TotalEnvInteracts.
        epochs: how many rows the run will write (the bar's length).
        resume: append to the run's progress.txt (a resumed run's), whose columns it keeps.
    """

    def __init__(
        self,
        output_dir: str | None = None,
        quiet: bool = False,
        progress: str = "table",
        tensorboard: bool = False,
        epochs: int | None = None,
        resume: bool = False,
    ):
        if progress not in ("table", "bar"):
            raise ValueError(f"progress must be 'table' or 'bar', not {progress!r}")
        self.output_dir = output_dir
        self.quiet = quiet
        self.is_root = proc_id() == 0
        self.epoch_dict: dict[str, list] = {}
        self.row: dict[str, float] = {}
        self.headers: list[str] | None = None
        self.output_file = None
        self.bar = None
        self.writer = None
        # Between the table's rows, a line now and then while an epoch runs long.
        self.heartbeat = Heartbeat() if self.is_root and progress == "table" and not quiet else None
        if self.is_root and output_dir is not None:
            os.makedirs(output_dir, exist_ok=True)
            path = os.path.join(output_dir, "progress.txt")
            if resume and os.path.isfile(path):
                with open(path) as f:
                    header = f.readline().rstrip("\n")
                self.headers = header.split("\t") if header else None
            self.output_file = open(path, "a" if resume else "w")  # noqa: SIM115
        if self.is_root and progress == "bar" and not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=epochs, unit="epoch", dynamic_ncols=True)
        if self.is_root and tensorboard:
            if output_dir is None:
                raise ValueError("tensorboard needs an output_dir to write its event file to")
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(os.path.join(output_dir, "tb"))

    # -- writing -----------------------------------------------------------------------
    def save_config(self, config: dict) -> None:
        """Write ``config.json``: every setting of the run, readable and JSON-serialisable."""
        if self.is_root and self.output_dir is not None:
            with open(os.path.join(self.output_dir, "config.json"), "w") as f:
                json.dump(to_json(config), f, indent=2, sort_keys=True)
                f.write("\n")

    # -- collecting --------------------------------------------------------------------
    def store(self, **kwargs) -> None:
        """Save values for this epoch; scalars and arrays both extend the list."""
        for key, value in kwargs.items():
            values = self.epoch_dict.setdefault(key, [])
            if np.ndim(value) == 0:
                values.append(float(value))
            else:
                values.extend(np.asarray(value, dtype=np.float64).reshape(-1).tolist())

    def log_tabular(self, key: str, val=None, with_min_and_max=False, average_only=False):
        """Set column ``key`` of this epoch's row.

        With ``val`` given, that is the value. Otherwise the values stored under
        ``key`` are reduced over all processes: ``Average<key>`` and ``Std<key>``
        (plus ``Max`` and ``Min`` with ``with_min_and_max``), or just ``<key>``
        (the mean) with ``average_only``. No stored values give NaN, so an epoch
        in which no episode finished still logs a row.
        """
        if val is not None:
            self._set(key, val)
            return
        if key not in self.epoch_dict:
            raise MissingLogKeyError(
                f"nothing was stored under {key!r} this epoch; call logger.store({key}=...)"
            )
        stats = mpi_statistics_scalar(self.epoch_dict.pop(key), with_min_and_max)
        if average_only:
            self._set(key, stats[0])
            return
        self._set("Average" + key, stats[0])
        self._set("Std" + key, stats[1])
        if with_min_and_max:
            self._set("Max" + key, stats[3])
            self._set("Min" + key, stats[2])

    def _set(self, key, val):
        if self.headers is not None and key not in self.headers:
            raise KeyError(f"column {key!r} was not logged in the first epoch")
        if key in self.row:
            raise KeyError(f"column {key!r} was already set this epoch")
        self.row[key] = float(val)

    def dump_tabular(self) -> dict[str, float]:
        """Print the table, append the row to progress.txt, and start a new row."""
        row, self.row, self.epoch_dict = self.row, {}, {}
        if self.headers is None:
            self.headers = list(row)
            if self.output_file is not None:
                self.output_file.write("\t".join(self.headers) + "\n")
        missing = [k for k in self.headers if k not in row]
        if missing:
            raise KeyError(f"columns {missing} were not logged this epoch")
        if self.is_root:
            if self.bar is not None:
                shown = {k: f"{row[k]:.4g}" for k in ("AverageEpRet", "EpLen") if k in row}
                self.bar.set_postfix(shown, refresh=False)
                self.bar.update(1)
            elif self.heartbeat is not None:
                self.heartbeat.print(format_table(row))
            if self.output_file is not None:
                self.output_file.write("\t".join(f"{row[k]:.6g}" for k in self.headers) + "\n")
                self.output_file.flush()
            if self.writer is not None:
                step = int(row.get("TotalEnvInteracts", row.get("Epoch", 0)))
                for key, value in row.items():
                    self.writer.add_scalar(key, value, global_step=step)
                self.writer.flush()
        return row

    def keep_rows(self, n: int) -> None:
        """Keep progress.txt's first ``n`` rows: a resumed run goes on from its ``n``-th epoch,
        and a row written after the state it resumes from is written again."""
        if self.heartbeat is not None:
            self.heartbeat.epoch = n
        if self.output_file is None:
            return
        path = self.output_file.name
        self.output_file.close()
        with open(path) as f:
            lines = f.readlines()
        with open(path, "w") as f:
            f.writelines(lines[: 1 + n])
        self.output_file = open(path, "a")  # noqa: SIM115

    def collecting(self, done: int, total: int) -> None:
        """The rollout has ``done`` of this process's ``total`` steps (for the heartbeat)."""
        if self.heartbeat is not None:
            self.heartbeat.collecting(done, total)

    def updating(self) -> None:
        """The update runs (for the heartbeat)."""
        if self.heartbeat is not None:
            self.heartbeat.updating()

    def close(self) -> None:
        if self.heartbeat is not None:
            self.heartbeat.stop()
            self.heartbeat = None
        if self.output_file is not None:
            self.output_file.close()
            self.output_file = None
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def format_table(row: dict[str, float]) -> str:
    """The console table: one line per column, like Spinning Up's."""
    width = max(15, *(len(k) for k in row))
    rule = "-" * (width + 19)
    lines = [rule]
    lines += [f"| {k:>{width}} | {v:>14.3g} |" for k, v in row.items()]
    lines.append(rule)
    return "\n".join(lines)
