"""A tqdm progress bar that other writers to stderr cannot tear.

While the bar runs, file descriptor 2 is a pipe. What is written to it (Python's `sys.stderr`, and
rerun's own log lines, which its Rust core writes straight to descriptor 2) is read line by line by a
thread and printed above the bar with `tqdm.write`; the bar draws on a duplicate of the real stderr.

A child process started inside the bar's scope writes into the pipe too (`cosim paper`'s workers, and the
resource tracker that multiprocessing starts beside them, which lives as long as this process), so the
pipe's end cannot mark the bar's close: the bar writes `_CLOSED`, a line of its own, into the pipe, and
closes once the thread has read it, every line written before it printed above the bar. The thread then
forwards what the children write later straight to stderr. (Waiting for the pipe's end instead cost
`cosim paper` its whole timeout, 1 s, at every run.)

A `lazy` bar is drawn at its first update only: `cosim fly` loads and trims the aircraft inside the
bar's scope, and a Ctrl-C there must leave one line, not a bar at 0 %.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading

PUMP_JOIN_TIMEOUT_S = 1.0
"""Longest wait for the thread to read the lines written to the pipe before the bar closes [s]."""
_CLOSED = "\x00cosim: the progress bar closes\n"
"""The line that marks the bar's close in the pipe (module docstring)."""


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
    bar = _Bar(real, lazy, total=total, unit=unit, unit_scale=unit_scale, desc=desc)
    end_read, lock = threading.Event(), threading.Lock()
    above = True  # lines go above the bar until it closes, then straight to stderr

    def pump() -> None:
        with os.fdopen(read_fd, "r", errors="replace") as pipe:
            for line in pipe:
                text, end, _ = line.partition(_CLOSED)
                with lock:
                    if not end or text:
                        if above:
                            bar.write(text.rstrip("\n"))
                        else:
                            sys.stderr.write(text)
                            sys.stderr.flush()
                if end:
                    end_read.set()

    thread = threading.Thread(target=pump, name="stderr-above-bar", daemon=True)
    thread.start()
    try:
        yield bar
    finally:
        sys.stderr.flush()
        os.dup2(real_fd, 2)
        os.write(write_fd, _CLOSED.encode())
        os.close(write_fd)
        end_read.wait(PUMP_JOIN_TIMEOUT_S)
        with lock:
            above = False
            bar.close()
            real.close()
            os.close(real_fd)
