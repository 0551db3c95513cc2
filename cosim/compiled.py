"""Compiling the loop's numeric inner parts (the paper plant's steps) with numba.

`jit(fn)` is `numba.njit(cache=True)(fn)`: compiled on first call, the machine code cached beside the
source for later processes. Without numba it is `fn` itself, the same Python arithmetic, run by the
interpreter: the same results, only slower. (The controller has its own switch, `controller.kernel`,
because its compiled step has a separate numpy reference.)
"""

from __future__ import annotations

from typing import Callable

try:
    import numba
except Exception:  # any failure to import: no compiler on this machine
    numba = None


def jit(fn: Callable) -> Callable:
    """`fn` compiled by numba (cached), or `fn` unchanged where numba is not importable."""
    return fn if numba is None else numba.njit(cache=True)(fn)


def jit_part(fn: Callable) -> Callable:
    """`jit` for a part of compiled calls, written apart only to be shared by them (`cosim.fleet_law`):
    compiled into each caller at numba's own level (`inline="always"`) rather than compiled alone and linked,
    which LLVM optimises once alone and once more in each caller. Measured on a fresh cache, four rounds each:
    a first paper-plant fleet took 12.6-16.4 s (mean 14.1) instead of 14.6-19.8 s (mean 17.1); the fused
    single flights (`cosim.blocks`) showed no difference, so their parts stay linked. The arithmetic is the
    same, in the same order."""
    return fn if numba is None else numba.njit(cache=True, inline="always")(fn)


FIRST_COMPILE_NOTICE = ("compiling the numeric kernels for this machine, once: the first flight after an install "
                        "takes about 10 s longer, later flights load them from the cache")


def announce_first_compile(write: Callable[[str], None]) -> None:
    """Have `write(FIRST_COMPILE_NOTICE)` called once, when numba first compiles in this process: on a fresh
    install (or after a source change), not when it loads cached code. Uses numba's event API; nothing
    without numba."""
    if numba is None:
        return
    from numba.core import event

    class _FirstCompile(event.Listener):
        said = False  # stays registered (removing it while numba notifies could skip another listener)

        def on_start(self, _event) -> None:
            if not self.said:
                self.said = True
                write(FIRST_COMPILE_NOTICE)

        def on_end(self, _event) -> None:
            pass

    event.register("numba:compile", _FirstCompile())
