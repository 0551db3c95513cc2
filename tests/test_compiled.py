"""`cosim.compiled.announce_first_compile`: one notice when numba first compiles, none when it does not."""

import numba

from cosim import compiled


def test_the_first_compile_is_announced_once():
    said = []
    compiled.announce_first_compile(said.append)
    assert said == []  # registering compiles nothing

    @numba.njit(cache=False)
    def double(x):
        return 2 * x

    @numba.njit(cache=False)
    def halve(x):
        return x / 2

    assert double(3) == 6 and double(1.5) == 3.0 and halve(4.0) == 2.0  # three compiles
    assert said == [compiled.FIRST_COMPILE_NOTICE]


def test_without_numba_nothing_is_announced(monkeypatch):
    monkeypatch.setattr(compiled, "numba", None)
    said = []
    compiled.announce_first_compile(said.append)

    @numba.njit(cache=False)
    def triple(x):
        return 3 * x

    assert triple(2) == 6
    assert said == []
