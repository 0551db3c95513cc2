"""Every child process cosim starts ends when cosim ends, however it ends: SIGKILL included.

The child asks to die with its parent, at its start:
- Linux: `prctl(PR_SET_PDEATHSIG, sig)` (`tie_to_parent`): the kernel sends `sig` to the child when its
  parent dies. Then the child compares `os.getppid()` with the parent's pid, which closes the race where the
  parent died before the call (the child would already belong to another parent and never get the signal).
  A foreign program (the `rerun` binary) gets it between fork and exec (`preexec_tied`, for
  `subprocess.Popen`'s `preexec_fn`); exec keeps it. Python children call `tie_to_parent` first thing.
- Elsewhere (no prctl: macOS, the BSDs): a Python child watches its parent from a daemon thread instead
  (`os.getppid()` changes when the parent dies and the child is adopted), every `WATCH_PERIOD_S`, and
  exits. A foreign program has no such fallback there: it is stopped by its owner's clean-up (`close()`,
  the pool's shutdown) but outlives a SIGKILL of cosim; that is the stated limit of those systems.

The death signal belongs to the parent's THREAD: Linux sends it when the thread that forked the child exits,
even while the process lives on. So every child is started from a thread that lives as long as the child is
wanted: the main thread (the web viewer, the background compile, the local pool's first workers, which
`cosim campaign` and `cosim paper` make on their main thread), or a local pool's feeder thread (a worker
started again after one died), which lives until the pool is shut down, when its worker must end anyway.

The children, and how each ends with cosim:
- the web viewer of `--rerun serve` (`rerun --serve-web`, `cosim.sinks.rerun_sink`): the binary itself is
  started (not pip's Python launcher of it, whose own child would escape), tied, and killed with SIGKILL;
- a local pool's workers (`cosim.campaign.executors.LocalPool`): tied, SIGTERM;
- the background compile (`cosim.precompile`): tied, SIGTERM. It was meant to finish alone after a short
  command; the rule wins: it stops with the command that started it, and what it compiled stays cached
  (numba writes each cache file whole, under a temporary name, then renames it), so the next command's
  background compile goes on from there;
- a Dask `LocalCluster`'s processes: distributed ties them itself (each worker process exits when the pipe
  from its parent closes, `distributed.process`);
- multiprocessing's resource tracker (started beside a pool): it exits when the pipe from its parent closes;
- NOT tied: the native viewer of `--rerun spawn` and a `rerun` started without one. It is the user's window,
  opened for the user to look at the flight after it ended, so it is handed over in a session of its own and
  stays until closed; it holds no port the next run needs (a next run connects to it).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from typing import Callable

PR_SET_PDEATHSIG = 1
"""prctl(2)'s option number (linux/prctl.h)."""
WATCH_PERIOD_S = 0.2
"""Where prctl is missing: how often a Python child checks that its parent lives [s]."""


def _load_prctl():
    """libc's `prctl`, or None where there is none (not Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    prctl.restype = ctypes.c_int
    return prctl


_PRCTL = _load_prctl()


def _arm(sig: int, parent_pid: int) -> bool:
    """In the child: ask for `sig` at the parent's death; end now if the parent is already gone. False when
    the call is missing or fails."""
    if _PRCTL is None or _PRCTL(PR_SET_PDEATHSIG, sig, 0, 0, 0) != 0:
        return False
    if os.getppid() != parent_pid:  # the parent died before the call: nobody would send the signal
        os.kill(os.getpid(), sig)
        os._exit(128 + sig)  # in case `sig` is handled or ignored
    return True


def tie_to_parent(parent_pid: int, sig: int = signal.SIGTERM) -> str:
    """In a Python child, first thing: end with the process `parent_pid` (module docstring). Returns how:
    'prctl' or 'watch' (a daemon thread polling the parent's pid)."""
    if _arm(sig, parent_pid):
        return "prctl"
    if os.getppid() != parent_pid:
        os._exit(128 + sig)
    threading.Thread(target=_watch, args=(parent_pid, sig), daemon=True, name="cosim-parent-watch").start()
    return "watch"


def _watch(parent_pid: int, sig: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(WATCH_PERIOD_S)
    os._exit(128 + sig)


def preexec_tied(sig: int = signal.SIGKILL) -> Callable[[], None] | None:
    """For `subprocess.Popen(preexec_fn=...)` of a foreign program: between fork and exec the child asks for
    `sig` at this process's death (exec keeps it). None where prctl is missing (module docstring's limit).
    The function called in the child is looked up here, before the fork, so the child only makes the call."""
    if _PRCTL is None:
        return None
    parent_pid = os.getpid()
    return lambda: _arm(sig, parent_pid) and None
