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
