"""A line now and then while an epoch runs long: that the run is alive, and how far along it is.

An epoch's row is printed when the epoch ends. From pixels (CarRacing) an epoch
takes minutes, and a silent terminal looks like a hang. While no row has been
printed for ``FIRST_S`` seconds, and then every ``EVERY_S``, a daemon thread
prints what the run is doing, between the table's rows, which keep their format:

      epoch 3: collecting, 1216 of 4000 steps (36 steps/s, about 77 s to go)
      epoch 3: updating, 45 s so far

The loop only tells it where it is (:meth:`Heartbeat.collecting`,
:meth:`Heartbeat.updating`): an attribute or two per call, so the rollout's cost
per step does not change. Under MPI, process 0's share of the steps is counted.
"""

from __future__ import annotations

import threading
import time

FIRST_S = 8.0  # the first line, this long after the last thing printed (a row, the start)
EVERY_S = 25.0  # then one this often, until the epoch's row


class Heartbeat:
    def __init__(self, first_s: float = FIRST_S, every_s: float = EVERY_S):
        self.first_s, self.every_s = first_s, every_s
        self.lock = threading.Lock()  # one print at a time: a line never cuts into a row
        self.epoch = 0
        self.phase: str | None = None
        self.done = self.total = 0
        self.phase_start = self.last_print = time.monotonic()
        self.beats = 0  # lines since the last row
        self.stopped = threading.Event()
        self.thread = threading.Thread(target=self._run, name="heartbeat", daemon=True)
        self.thread.start()

    # -- what the loop says ------------------------------------------------------------------
    def collecting(self, done: int, total: int) -> None:
        """``done`` of this epoch's ``total`` steps (of this process) are collected."""
        if self.phase != "collecting":
            self.phase, self.phase_start = "collecting", time.monotonic()
        self.done, self.total = done, total

    def updating(self) -> None:
        self.phase, self.phase_start = "updating", time.monotonic()

    def print(self, text: str) -> None:
        """Print ``text`` (an epoch's row): the next epoch starts, and its silence with it."""
        with self.lock:
            print(text, flush=True)
            self.last_print, self.beats = time.monotonic(), 0
            self.epoch += 1
            self.phase = None

    def stop(self) -> None:
        self.stopped.set()
        self.thread.join(timeout=2)

    # -- the thread --------------------------------------------------------------------------
    def line(self, now: float) -> str:
        """What the run is doing, as the heartbeat prints it."""
        so_far = now - self.phase_start
        if self.phase == "collecting":
            rate = self.done / so_far if so_far > 0 else 0.0
            eta = f", about {(self.total - self.done) / rate:.0f} s to go" if rate > 0 else ""
            return (
                f"  epoch {self.epoch}: collecting, {self.done} of {self.total} steps "
                f"({rate:.0f} steps/s{eta})"
            )
        return f"  epoch {self.epoch}: {self.phase}, {so_far:.0f} s so far"

    def _run(self) -> None:
        while not self.stopped.wait(0.5):
            with self.lock:
                now = time.monotonic()
                wait = self.first_s if self.beats == 0 else self.every_s
                if self.phase is not None and now - self.last_print >= wait:
                    print(self.line(now), flush=True)
                    self.last_print, self.beats = now, self.beats + 1
