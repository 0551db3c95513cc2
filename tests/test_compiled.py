"""`cosim.compiled`: one notice when numba first compiles within `first_compile_announced`, none outside; a
change to a source drops the cached machine code that compiled it in (`drop_stale_caches`)."""

import os
import subprocess
import sys
import textwrap

import numba
import pytest

from cosim import compiled


def test_the_first_compile_within_is_announced_once():
    said = []
    with compiled.first_compile_announced(said.append):
        assert said == []  # entering compiles nothing

        @numba.njit(cache=False)
        def double(x):
            return 2 * x

        @numba.njit(cache=False)
        def halve(x):
            return x / 2

        assert double(3) == 6 and double(1.5) == 3.0 and halve(4.0) == 2.0  # three compiles
    assert said == [compiled.FIRST_COMPILE_NOTICE]

    @numba.njit(cache=False)
    def triple(x):
        return 3 * x

    said.clear()
    with compiled.first_compile_announced(said.append):
        pass
    assert triple(2) == 6 and said == []  # a compile after the block is not announced


def test_without_numba_nothing_is_announced(monkeypatch):
    monkeypatch.setattr(compiled, "numba", None)
    said = []
    with compiled.first_compile_announced(said.append):
        @numba.njit(cache=False)
        def triple(x):
            return 3 * x

        assert triple(2) == 6
    assert said == []


_CALLEE = """
import numba

@numba.njit(cache=True)
def offset(x):
    return x + {offset}
"""
_CALLER = """
import numba
from pkg.callee import offset

@numba.njit(cache=True)
def doubled(x):
    return 2.0 * offset(x)
"""
_RUN = """
import sys
from pathlib import Path
from cosim.compiled import drop_stale_caches
if sys.argv[1] == "drop":
    drop_stale_caches([Path("pkg")])
from pkg.caller import doubled
print(doubled(1.0))
"""


def _doubled(where, drop: bool) -> float:
    """`doubled(1.0)` of the package in `where`, in a fresh process, caches dropped first if `drop`."""
    out = subprocess.run([sys.executable, "-c", _RUN, "drop" if drop else "keep"], cwd=where, check=True,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": f"{where}{os.pathsep}"
                                                              f"{os.environ.get('PYTHONPATH', '')}"})
    return float(out.stdout)


def _write_package(where, offset: float) -> None:
    pkg = where / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(textwrap.dedent(_CALLER))
    callee = pkg / "callee.py"
    mtime = callee.stat().st_mtime_ns if callee.exists() else None
    callee.write_text(textwrap.dedent(_CALLEE.format(offset=offset)))
    if mtime is not None:  # a later modification time, even where the clock's steps are coarse
        os.utime(callee, ns=(mtime + 10**9, mtime + 10**9))


@pytest.mark.slow
def test_a_changed_callee_is_compiled_anew_into_its_cached_caller(tmp_path):
    _write_package(tmp_path, 1.0)
    assert _doubled(tmp_path, drop=True) == 4.0
    assert list((tmp_path / "pkg" / "__pycache__").glob("caller.doubled-*.nbc"))  # the caller is cached
    _write_package(tmp_path, 10.0)
    assert _doubled(tmp_path, drop=False) == 4.0  # numba alone: the cached caller runs the old callee
    assert _doubled(tmp_path, drop=True) == 22.0
    assert not compiled.drop_stale_caches([tmp_path / "pkg"])  # unchanged since: the caches stay
    assert list((tmp_path / "pkg" / "__pycache__").glob("caller.doubled-*.nbc"))
