"""The requests from the ground (gain changes, repositions): queued while an observer runs between two
blocks of ticks, applied at the next block boundary and recorded with the tick at which they took effect,
boundedly, so that no stream of requests, accepted or refused, can grow the record without end.

Each kind (accepted, refused) goes to a `CappedLog`: the first `RECORDS_KEPT` requests of the kind and the
last `RECORDS_KEPT` (a ring) are kept, the ones in between only counted (`accepted_unrecorded`,
`refused_unrecorded`). So a flight keeps at most `4 * RECORDS_KEPT` records of each queue, whatever it is
sent; the first accepted change (from which `cosim.analysis.metrics` judges a degraded flight) and the last
ones (the gains in force at the end) are always among them.
"""

from __future__ import annotations

import dataclasses
import heapq
from collections import deque

RECORDS_KEPT = 20
"""Of each kind of request, the first this many and the last this many are recorded."""


class CappedLog:
    """A bounded record of a stream of items: the first `n` kept, the last `n` in a ring, and those in
    between counted only (`unrecorded`); at most `2 n` items are held, whatever the length of the stream."""

    def __init__(self, n: int = RECORDS_KEPT) -> None:
        self.n = n
        self.count = 0
        """Items added, recorded or not."""
        self._first: list = []
        self._last: deque = deque(maxlen=n)

    def add(self, item) -> None:
        self.count += 1
        if len(self._first) < self.n:
            self._first.append(item)
        else:
            self._last.append(item)

    @property
    def unrecorded(self) -> int:
        """Items added but no longer held (between the first `n` and the last `n`)."""
        return self.count - len(self._first) - len(self._last)

    def items(self) -> list:
        """The items held, in the order added: the first `n`, then the last `n`."""
        return self._first + list(self._last)


class RequestQueue:
    """Requests queued by `_queue` (each a frozen dataclass with a tick field `k`, -1 while queued) and
    recorded by `_flush(k)` with tick `k`, the first tick flown with them, each kind in its `CappedLog`; a
    subclass says which are refusals (`_refused`)."""

    def __init__(self) -> None:
        self._pending: list = []
        self._made = 0
        self._accepted = CappedLog()
        self._refused_log = CappedLog()

    def _refused(self, record) -> bool:
        raise NotImplementedError

    def _queue(self, record) -> None:
        self._pending.append(record)

    def _flush(self, k: int) -> list:
        """Record the queued requests with tick `k` and return them (in the order made)."""
        flushed = [dataclasses.replace(record, k=k) for record in self._pending]
        self._pending.clear()
        for record in flushed:
            (self._refused_log if self._refused(record) else self._accepted).add((self._made, record))
            self._made += 1
        return flushed

    @property
    def pending(self) -> bool:
        return bool(self._pending)

    @property
    def changes(self) -> list:
        """The recorded requests of both kinds, in the order made."""
        return [record for _, record in heapq.merge(self._accepted.items(), self._refused_log.items(),
                                                   key=lambda pair: pair[0])]

    @property
    def accepted_unrecorded(self) -> int:
        """Accepted requests counted, not kept (between the first and the last `RECORDS_KEPT`)."""
        return self._accepted.unrecorded

    @property
    def refused_unrecorded(self) -> int:
        """Refused requests counted, not kept (between the first and the last `RECORDS_KEPT`)."""
        return self._refused_log.unrecorded


def unrecorded_note(unrecorded: int) -> str:
    """The summary's note on requests counted but not kept: '' when every request was recorded."""
    return f" ({unrecorded} counted, not recorded)" if unrecorded else ""
