"""`cosim.compiled.first_compile_announced`: one notice when numba first compiles within it, none outside."""

import numba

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
