"""The controller's gains as MAVLink parameters (the parameter micro-service), without any I/O.

Parameter `i` is `gains.names()[i]` (`K_1..K_4`, `BETA_1..BETA_4`, `LAMBDA_1..LAMBDA_4`, `GAMMA`), every one
`MAV_PARAM_TYPE_REAL32`. Values travel as float32: a `PARAM_SET` of 300.03 asks the loop for the float32
nearest to it, and `PARAM_VALUE` reports the float64 in effect rounded to float32.

- `PARAM_REQUEST_LIST` -> every parameter, in index order.
- `PARAM_REQUEST_READ` -> one parameter, by `param_index` when it is >= 0, else by `param_id`.
- `PARAM_SET` -> `gains.request(name, value)`; the reply carries the value in effect, which is the old
  one when the loop refused the request (not finite, not positive).
An unknown name or index gets no reply, as the protocol allows: a ground station then times out on it.
"""

from __future__ import annotations

from dataclasses import dataclass

from cosim.observer import GainTable

PARAM_ID_MAX_CHARS = 16
"""MAVLink's `param_id` is char[16], not NUL-terminated when full."""


@dataclass(frozen=True)
class ParamEntry:
    """One `PARAM_VALUE` to send: `name`, `value` (the gain in effect), `index` of `count`."""

    name: str
    value: float
    index: int
    count: int


class GainParams:
    """Answers the parameter protocol from a `GainTable`; the names are fixed at construction."""

    def __init__(self, gains: GainTable):
        self._gains = gains
        self._names = tuple(gains.names())
        self._index = {name: i for i, name in enumerate(self._names)}
        too_long = [name for name in self._names if len(name) > PARAM_ID_MAX_CHARS]
        if too_long:
            raise ValueError(f"MAVLink parameter names are at most {PARAM_ID_MAX_CHARS} characters: {too_long}")

    @property
    def count(self) -> int:
        return len(self._names)

    def _entry(self, index: int, value: float | None = None) -> ParamEntry:
        name = self._names[index]
        return ParamEntry(name, self._gains.get(name) if value is None else value, index, len(self._names))

    def request_list(self) -> list[ParamEntry]:
        """`PARAM_REQUEST_LIST`: every parameter with its current value."""
        return [self._entry(i) for i in range(len(self._names))]

    def request_read(self, param_id: str, param_index: int) -> ParamEntry | None:
        """`PARAM_REQUEST_READ`: by index when `param_index >= 0`, else by name; None when unknown."""
        if param_index >= 0:
            return self._entry(param_index) if param_index < len(self._names) else None
        index = self._index.get(param_id)
        return None if index is None else self._entry(index)

    def set(self, param_id: str, value: float) -> ParamEntry | None:
        """`PARAM_SET`: ask the loop for `value`; the entry holds the value in effect. None when unknown."""
        index = self._index.get(param_id)
        if index is None:
            return None
        return self._entry(index, self._gains.request(param_id, float(value)))
