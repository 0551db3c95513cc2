"""Compiling the loop's numeric inner parts (the paper plant's steps) with numba.

`jit(fn)` is `numba.njit(cache=True)(fn)`: compiled on first call, the machine code cached beside the
source for later processes. Without numba it is `fn` itself, the same Python arithmetic, run by the
interpreter: the same results, only slower. (The controller has its own switch, `controller.kernel`,
because its compiled step has a separate numpy reference.) `first_compile_announced` lets a command say
so when a compile starts, which happens only on a fresh install.
"""

from __future__ import annotations

import contextlib
from typing import Callable, Iterator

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
                        "takes 10-15 s longer, and the other kinds of flight compile in the background meanwhile "
                        "(cosim.precompile); later flights load them from the cache")


@contextlib.contextmanager
def first_compile_announced(write: Callable[[str], None]) -> Iterator[None]:
    """Within the block, `write(FIRST_COMPILE_NOTICE)` is called once when numba first compiles: on a fresh
    install (or after a source change), not when it loads cached code. Uses numba's event API; nothing
    without numba."""
    if numba is None:
        yield
        return
    from numba.core import event

    class _FirstCompile(event.Listener):
        said = False

        def on_start(self, _event) -> None:
            if not self.said:
                self.said = True
                write(FIRST_COMPILE_NOTICE)

        def on_end(self, _event) -> None:
            pass

    with event.install_listener("numba:compile", _FirstCompile()):
        yield
