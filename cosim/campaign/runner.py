"""Fly a campaign's unfinished chunks over an executor and write each one as it arrives.

One code path for every executor: chunks are submitted to a `concurrent.futures.Executor` (a `LocalPool` or
a Dask client's executor) and collected as they complete. A finished chunk is written to the store at once
(atomic rename), so a Ctrl-C, a killed worker or a lost scheduler loses no finished flight. A chunk whose
worker died (`pool.lost`) is submitted again, at most `pool.retries` times; after that its flights are
`error` rows whose reason says so. A chunk that raises anything else is a bug in the worker side and stops
the run (flights that cannot fly are `error` rows already, `cosim.campaign.work`).

The progress bar counts flights, with the failures (diverged or error) beside it.
"""

from __future__ import annotations

import concurrent.futures as cf
import sys
from dataclasses import dataclass, field

from cosim.campaign.cases import Flight
from cosim.campaign.executors import Pool
from cosim.campaign.schema import Campaign
from cosim.campaign.store import Store
from cosim.campaign.work import Chunk, run_chunk


class ExecutorLost(RuntimeError):
    """The executor stopped answering (a dead Dask scheduler): the run stops, finished chunks are kept."""


@dataclass
class RunReport:
    """What a run did: chunk counts, the flights written, retries made and the failures seen."""

    chunks_total: int
    chunks_skipped: int
    chunks_written: int = 0
    flights_written: int = 0
    retries: list[str] = field(default_factory=list)
    failures: int = 0


def make_chunks(flights: list[Flight], campaign: Campaign) -> list[Chunk]:
    """The work units: `chunk_size` consecutive cases under one controller each (one fleet: the flights of a
    fleet share their control law), numbered from 0 case block by case block, controller by controller
    within a block. Fixed by the campaign alone, so a resumed run chunks as an uninterrupted one."""
    n_controllers = len(campaign.controllers)
    chunks = []
    for start in range(0, campaign.cases, campaign.chunk_size):
        cases = range(start, min(start + campaign.chunk_size, campaign.cases))
        for c in range(n_controllers):
            chunks.append(Chunk(len(chunks), tuple(flights[case * n_controllers + c] for case in cases)))
    return chunks


def lost_rows(chunk: Chunk, reason: str) -> list[dict]:
    return [{"id": f.id, "index": f.index, "case": f.case, "controller": f.controller, **f.inputs,
             "status": "error", "reason": reason} for f in chunk.flights]


def run(chunks: list[Chunk], store: Store, pool: Pool, progress=None) -> RunReport:
    """Fly the chunks `store` has not finished; `progress(n_flights, n_failed)` after each written chunk.

    Raises `KeyboardInterrupt` (Ctrl-C) or `ExecutorLost`; the chunks written so far stay written either way.
    """
    done = store.done()
    todo = [chunk for chunk in chunks if chunk.number not in done]
    report = RunReport(chunks_total=len(chunks), chunks_skipped=len(chunks) - len(todo))
    attempts = {chunk.number: 0 for chunk in todo}
    pending = {pool.executor.submit(run_chunk, chunk): chunk for chunk in todo}
    try:
        while pending:
            finished, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                chunk = pending.pop(future)
                rows = _rows(future, chunk, pool, attempts, report)
                if rows is None:
                    pending[pool.executor.submit(run_chunk, chunk)] = chunk
                    continue
                store.write_chunk(chunk.number, rows)
                failed = sum(row["status"] != "completed" for row in rows)
                report.chunks_written += 1
                report.flights_written += len(rows)
                report.failures += failed
                if progress is not None:
                    progress(len(rows), failed)
    finally:
        for future in pending:
            future.cancel()
    return report


def _rows(future: cf.Future, chunk: Chunk, pool: Pool, attempts: dict, report: RunReport) -> list[dict] | None:
    """The chunk's rows, or None to submit it again (its worker died and retries are left)."""
    if future.cancelled():
        raise ExecutorLost(f"chunk {chunk.number} was cancelled by the executor (is the Dask scheduler gone?)")
    exc = future.exception()
    if exc is None:
        return future.result()
    if isinstance(exc, KeyboardInterrupt):
        raise exc
    if isinstance(exc, pool.lost):
        attempts[chunk.number] += 1
        reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")
        if attempts[chunk.number] <= pool.retries:
            report.retries.append(f"chunk {chunk.number}: {reason}; retry {attempts[chunk.number]}")
            print(f"cosim campaign: chunk {chunk.number}: its worker died ({reason}); retrying", file=sys.stderr)
            return None
        return lost_rows(chunk, f"worker lost {attempts[chunk.number]} time(s): {reason}")
    if isinstance(exc, (OSError, cf.CancelledError)) or type(exc).__module__.startswith("distributed"):
        raise ExecutorLost(f"the executor failed chunk {chunk.number}: {type(exc).__name__}: {exc}") from exc
    raise exc


def run_with_progress(chunks: list[Chunk], store: Store, pool: Pool, desc: str) -> RunReport:
    """`run` under a tqdm bar over flights (the finished ones counted in at the start), failures beside it."""
    from tqdm import tqdm

    done = store.done()
    total = sum(len(c.flights) for c in chunks)
    initial = sum(len(c.flights) for c in chunks if c.number in done)
    failed = 0
    with tqdm(total=total, initial=initial, unit="flight", desc=desc, file=sys.stderr, leave=False,
              mininterval=0.5) as bar:
        bar.set_postfix_str("failed 0 (this run)")

        def progress(n: int, n_failed: int) -> None:
            nonlocal failed
            failed += n_failed
            bar.update(n)
            bar.set_postfix_str(f"failed {failed} (this run)")

        return run(chunks, store, pool, progress)
