"""`cosim.sinks.mavlink_params.GainParams` alone, on a table whose every gain has a range of its own, so that a
bound read from the wrong gain or the wrong side shows (the sink's tests use one range for every gain).

The expected values are the module docstring's layout written out: gains at 0 .. n-1, then `<NAME>_MIN` and
`<NAME>_MAX` per gain in the same order.
"""

from dataclasses import dataclass, field

import pytest

from cosim.gains import GainRange
from cosim.sinks.mavlink_params import PARAM_ID_MAX_CHARS, GainParams, ParamEntry


@dataclass
class Table:
    """A `GainTable` with gain i in [i + 1, 10 (i + 1)], at 2 (i + 1). As the loop's, a request in range is
    queued (`pending`) and takes effect at the next tick boundary (`tick`); `request` returns that value."""

    gain_names: tuple = ("K_1", "BETA_1", "GAMMA")
    values: dict = field(default_factory=dict)
    requests: list = field(default_factory=list)
    pending: dict = field(default_factory=dict)

    def __post_init__(self):
        self.values = {name: 2.0 * (i + 1) for i, name in enumerate(self.gain_names)}

    def names(self):
        return list(self.gain_names)

    def get(self, name):
        return self.values[name]

    def range(self, name):
        i = self.gain_names.index(name)
        return GainRange(float(i + 1), 10.0 * (i + 1))

    def request(self, name, value, sender=""):
        self.requests.append((name, value, sender))
        if value in self.range(name):
            self.pending[name] = value
        return self.pending.get(name, self.values[name])

    def tick(self):
        self.values.update(self.pending)
        self.pending.clear()


LAYOUT = ["K_1", "BETA_1", "GAMMA", "K_1_MIN", "K_1_MAX", "BETA_1_MIN", "BETA_1_MAX", "GAMMA_MIN", "GAMMA_MAX"]
VALUES = [2.0, 4.0, 6.0, 1.0, 10.0, 2.0, 20.0, 3.0, 30.0]


def test_every_parameter_has_its_index_name_and_value():
    params = GainParams(Table())
    assert params.count == len(LAYOUT)
    assert [params.entry(i) for i in range(params.count)] == [
        ParamEntry(name, value, i, len(LAYOUT)) for i, (name, value) in enumerate(zip(LAYOUT, VALUES))]
    assert params.entry(7, value=99.0) == ParamEntry("GAMMA_MIN", 99.0, 7, len(LAYOUT))


def test_a_read_is_by_index_when_it_is_not_negative_else_by_name():
    params = GainParams(Table())
    assert params.request_read("GAMMA", 0) == ParamEntry("K_1", 2.0, 0, 9)  # the index wins
    assert params.request_read("GAMMA", -1) == ParamEntry("GAMMA", 6.0, 2, 9)
    assert params.request_read("BETA_1_MAX", -1) == ParamEntry("BETA_1_MAX", 20.0, 6, 9)
    assert params.request_read("", 8) == ParamEntry("GAMMA_MAX", 30.0, 8, 9)
    assert params.request_read("", 9) is None
    assert params.request_read("NOT_A_GAIN", -1) is None


def test_a_set_in_range_takes_effect_and_one_outside_is_refused_with_the_value_in_effect():
    table = Table()
    params = GainParams(table)
    done = params.set("BETA_1", 20.0, "gcs")  # the upper bound itself is in range
    # the reply carries the value that will be in effect, not the one still read until the tick boundary
    assert done.entry == ParamEntry("BETA_1", 20.0, 1, 9) and not done.refused and table.get("BETA_1") == 4.0
    table.tick()
    for bad in (1.5, 20.5, float("nan")):  # below BETA_1's lower bound (2), above its upper, NaN
        refused = params.set("BETA_1", bad, "gcs")
        assert refused.refused and refused.entry.value == 20.0
    assert not params.set("BETA_1", 2.0, "gcs").refused  # the lower bound too
    assert table.requests[0] == ("BETA_1", 20.0, "gcs")
    assert len(table.requests) == 5


def test_a_set_of_a_bound_is_refused_and_an_unknown_name_unanswered():
    table = Table()
    params = GainParams(table)
    refused = params.set("GAMMA_MAX", 5.0, "gcs")
    assert refused.refused and refused.entry == ParamEntry("GAMMA_MAX", 30.0, 8, 9) and table.requests == []
    assert params.set("NOT_A_GAIN", 5.0, "gcs") is None and table.requests == []


def test_names_longer_than_mavlinks_sixteen_characters_are_refused():
    assert PARAM_ID_MAX_CHARS == 16
    GainParams(Table(gain_names=("A" * 12,)))  # "AAAAAAAAAAAA_MAX" is 16 characters: fits
    with pytest.raises(ValueError, match="at most 16 characters"):
        GainParams(Table(gain_names=("A" * 13,)))
