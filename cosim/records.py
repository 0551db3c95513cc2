"""The record of requests from the ground (gain changes, repositions): bounded, so that a flood of refused
requests cannot grow it without end.

Every accepted request is kept (each is a change of the flight); refused ones are kept up to
`MAX_REFUSED_RECORDS` and only counted after that (`refused_unrecorded`).
"""

from __future__ import annotations

MAX_REFUSED_RECORDS = 20


class RequestRecord:
    """`records` (in the order made) and `refused_unrecorded`, filled by `add`."""

    def __init__(self) -> None:
        self.records: list = []
        self.refused_unrecorded = 0
        self._refused_kept = 0

    def add(self, record, refused: bool) -> None:
        if refused:
            if self._refused_kept == MAX_REFUSED_RECORDS:
                self.refused_unrecorded += 1
                return
            self._refused_kept += 1
        self.records.append(record)
