"""A tqdm progress bar that other writers to stderr cannot tear.

While the bar runs, file descriptor 2 is a pipe. What is written to it (Python's `sys.stderr`, and
rerun's own log lines, which its Rust core writes straight to descriptor 2) is read line by line by a
thread and printed above the bar with `tqdm.write`; the bar draws on a duplicate of the real stderr.
Child processes must be started before the bar (the rerun sink opens its viewer first), or they would
write into the pipe.

A `lazy` bar is drawn at its first update only: `cosim fly` loads and trims the aircraft inside the
bar's scope, and a Ctrl-C there must leave one line, not a bar at 0 %.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading

PUMP_JOIN_TIMEOUT_S = 1.0
"""Longest wait for the last lines written to the pipe when the bar closes [s]."""


class _Bar:
    """A tqdm bar made on first use (`lazy`) or at once."""

    def __init__(self, stream, lazy: bool, **tqdm_args) -> None:
        self._stream, self._args, self._bar = stream, tqdm_args, None
        if not lazy:
            self._open()

    def _open(self):
        from tqdm import tqdm

        self._bar = tqdm(file=self._stream, leave=False, mininterval=0.5, **self._args)
        return self._bar

    def update(self, n: int = 1) -> None:
        (self._bar or self._open()).update(n)

    def write(self, line: str) -> None:
        from tqdm import tqdm

        tqdm.write(line, file=self._stream)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


@contextlib.contextmanager
def progress_bar(total: int, unit: str, desc: str, unit_scale: bool = True, lazy: bool = False):
    """Yield a bar of `total` `unit`s (shown as 5.4k/30.0k with `unit_scale`) with an `update(n)` method;
    lines written to stderr meanwhile appear above it."""
    sys.stderr.flush()
    real_fd = os.dup(2)
    real = os.fdopen(real_fd, "w", buffering=1, closefd=False)
    read_fd, write_fd = os.pipe()
    os.dup2(write_fd, 2)
    os.close(write_fd)
    bar = _Bar(real, lazy, total=total, unit=unit, unit_scale=unit_scale, desc=desc)

    def pump() -> None:
        with os.fdopen(read_fd, "r", errors="replace") as pipe:
            for line in pipe:
                bar.write(line.rstrip("\n"))

    thread = threading.Thread(target=pump, name="stderr-above-bar", daemon=True)
    thread.start()
    try:
        yield bar
    finally:
        sys.stderr.flush()
        os.dup2(real_fd, 2)  # the pipe's last write end closes: the pump reads to the end and stops
        thread.join(PUMP_JOIN_TIMEOUT_S)
        bar.close()
        real.close()
        os.close(real_fd)
