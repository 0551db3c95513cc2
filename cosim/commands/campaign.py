"""`cosim campaign FILE`: fly a Monte Carlo campaign (TOML, see `scripts/campaigns/README.md`) and write its tables and report.

Everything is checked before anything flies: the file (every case's settings included), `--executor`
(a Dask address must answer within 10 s), `--workers`, and `--out` (writable; a folder holding finished
chunks needs `--resume`). Finished chunks are kept on Ctrl-C or a lost scheduler (exit 1); `--resume` flies
the rest and gives the same tables as an uninterrupted run. Exit 0 once every flight has a row, failed
flights included: failures are results.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from cosim.errors import UsageError
from cosim.jsonio import write_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=Path, metavar="FILE", help="the campaign (TOML)")
    p.add_argument("--executor", default="local", metavar="local|dask[=tcp://HOST:PORT]",
                   help="local processes (default), a Dask LocalCluster, or a running Dask scheduler")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="worker processes for local and dask (default: all cores; a scheduler has its own)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="output folder (default: ./NAME)")
    p.add_argument("--resume", action="store_true", help="keep the finished chunks in DIR and fly the rest")


def run(args) -> int:
    from cosim.campaign import cases, executors, runner, schema
    from cosim.campaign.store import Store

    campaign = schema.load(args.file)
    flights = cases.flights(campaign)
    kind, address = executors.parse_executor(args.executor)
    if args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    out = args.out if args.out is not None else Path(campaign.name)
    store = Store.open(out, campaign, args.resume)
    chunks = runner.make_chunks(flights, campaign)
    resume = f"cosim campaign {shlex.quote(str(args.file))} --out {shlex.quote(str(out))} --resume"
    try:
        with executors.open_pool(kind, address, args.workers) as pool:
            print(f"cosim campaign {campaign.name}: {campaign.cases} cases x {len(campaign.controllers)} "
                  f"controller(s) = {len(flights)} flights in {len(chunks)} chunks, on {pool.description}",
                  file=sys.stderr)
            report = runner.run_with_progress(chunks, store, pool, f"campaign {campaign.name}")
    except (KeyboardInterrupt, runner.ExecutorLost) as exc:
        table = store.write_tables()
        why = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
        print(f"cosim campaign: {why}; {0 if table is None else table.num_rows} of {len(flights)} flights are "
              f"finished and kept in {out}/; `{resume}` flies the rest", file=sys.stderr)
        return 1
    write_report(store, campaign, report, pool.description)
    return 0


def write_report(store, campaign, report, executor: str) -> dict:
    """cases.parquet/csv, summary.json and the PNGs in the store's folder; prints the summary."""
    from cosim.campaign.plots import write_plots
    from cosim.campaign.report import format_campaign, metric_columns, summarize_campaign

    table = store.write_tables()
    columns = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    inputs = [key for key in campaign.dispersions if key in columns]
    labels = [spec.label for spec in campaign.controllers]
    summary = summarize_campaign(columns, inputs, labels, str(store.dir))
    summary = {"campaign": campaign.name, "file": str(campaign.source), "executor": executor,
               "chunks": {"total": report.chunks_total, "resumed": report.chunks_skipped,
                          "flown": report.chunks_written, "retries": report.retries}, **summary}
    write_json(store.dir / "summary.json", summary)
    paths = write_plots(columns, metric_columns(columns, inputs), inputs, labels, store.dir, campaign.name)
    print(format_campaign(summary))
    print(f"written to {store.dir}/: cases.parquet, cases.csv, summary.json, "
          f"{', '.join(p.name for p in paths)}")
    return summary
