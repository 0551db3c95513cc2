"""The requests from the ground (gain changes, repositions): queued while an observer runs between two
blocks of ticks, applied at the next block boundary and recorded with the tick at which they took effect,
boundedly, so that a flood of refused requests cannot grow the record without end.

Every accepted request is kept (each is a change of the flight); refused ones are kept up to
`MAX_REFUSED_RECORDS` and only counted after that (`refused_unrecorded`).
"""

from __future__ import annotations

import dataclasses

MAX_REFUSED_RECORDS = 20


class RequestQueue:
    """Requests queued by `_queue` (each a frozen dataclass with a tick field `k`, -1 while queued) and
    recorded by `_flush(k)` with tick `k`, the first tick flown with them; a subclass says which are refusals
    (`_refused`)."""

    def __init__(self) -> None:
        self._pending: list = []
        self._records: list = []
        self._refused_kept = 0
        self._refused_unrecorded = 0

    def _refused(self, record) -> bool:
        raise NotImplementedError

    def _queue(self, record) -> None:
        self._pending.append(record)

    def _flush(self, k: int) -> list:
        """Record the queued requests with tick `k` and return them (in the order made)."""
        flushed = [dataclasses.replace(record, k=k) for record in self._pending]
        self._pending.clear()
        for record in flushed:
            if self._refused(record):
                if self._refused_kept == MAX_REFUSED_RECORDS:
                    self._refused_unrecorded += 1
                    continue
                self._refused_kept += 1
            self._records.append(record)
        return flushed

    @property
    def pending(self) -> bool:
        return bool(self._pending)

    @property
    def changes(self) -> list:
        """The recorded requests, in the order made."""
        return self._records

    @property
    def refused_unrecorded(self) -> int:
        """Refused requests beyond the first `MAX_REFUSED_RECORDS`: counted, not kept."""
        return self._refused_unrecorded
