"""The output folder of a campaign: written chunk by chunk as results arrive, so nothing finished is lost.

    DIR/campaign.toml          the campaign file as given, verbatim
    DIR/campaign.json          where it came from and the top-level overrides (with campaign.toml: the campaign)
    DIR/chunks/chunk-NNNNNN.parquet
                               one per finished chunk, written under a temporary name and renamed (atomic)
    DIR/cases.parquet, cases.csv
                               every row so far, by flight index, assembled from the chunks
    DIR/summary.json, DIR/*.png the report (`cosim.campaign.report`, `cosim.campaign.plots`)

Resuming reads the finished chunks and flies the others; the chunks are numbered by the campaign
(`chunk_size` consecutive flights each), so the final table does not depend on how often the campaign was
stopped. The columns come in a fixed order: `id`, `index`, `case`, `controller`, the inputs, `status`,
`reason`, then the metrics in the order the first chunk with metrics gives them; a column that is only the
None of a nested table (`hold.after_gust` of flights that diverged before its window, whose others have
`hold.after_gust.*`) is dropped.
"""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from cosim.campaign import schema
from cosim.campaign.schema import Campaign
from cosim.errors import UsageError
from cosim.jsonio import dumps
from cosim.plants.base import CHANNEL_KEYS

CHUNK_DIR = "chunks"
WALL_COLUMNS = ("wall_s", *CHANNEL_KEYS)
"""Columns that measure the machine, not the flight (its wall time, which way JSBSim was called): left out
when two runs are compared."""


def _atomic_write(path: Path, write) -> None:
    """`write(tmp_path)`, then rename it to `path` (a reader sees the old file or the whole new one)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write(tmp)
    os.replace(tmp, path)


class Store:
    """The folder `out_dir` of one campaign."""

    def __init__(self, out_dir: Path):
        self.dir = Path(out_dir)
        self.chunks = self.dir / CHUNK_DIR

    @classmethod
    def open(cls, out_dir: Path, campaign: Campaign, resume: bool) -> Store:
        """Create or reopen `out_dir` for `campaign`: a `UsageError` (naming --out / --resume) if it is not
        writable, or holds another campaign, or finished chunks without `resume`."""
        store = cls(out_dir)
        try:
            store.chunks.mkdir(parents=True, exist_ok=True)
            probe = store.dir / f".write-test.{os.getpid()}"
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            raise UsageError(f"--out {out_dir} is not writable: {exc.strerror or exc}")
        done = store.done()
        if done and not resume:
            raise UsageError(f"--out {out_dir} already holds {len(done)} finished chunks of a campaign: add --resume "
                             "to finish it, or choose another --out")
        if (store.dir / "campaign.toml").exists():
            if store.campaign_text() != (campaign.text, campaign.overrides):
                raise UsageError(f"--out {out_dir} holds another campaign (its campaign.toml or overrides differ): "
                                 "choose another --out")
        else:
            _atomic_write(store.dir / "campaign.toml", lambda p: p.write_text(campaign.text))
            meta = {"source": str(campaign.source), "overrides": campaign.overrides}
            _atomic_write(store.dir / "campaign.json", lambda p: p.write_text(dumps(meta) + "\n"))
        for stale in store.chunks.glob(".*.tmp"):
            stale.unlink()
        return store

    def campaign_text(self) -> tuple[str, dict]:
        import json

        meta = json.loads((self.dir / "campaign.json").read_text())
        return (self.dir / "campaign.toml").read_text(), meta["overrides"]

    def campaign(self) -> Campaign:
        """The campaign this folder holds (what `cosim fly --from-case` reflies from)."""
        if not (self.dir / "campaign.toml").is_file():
            raise UsageError(f"{self.dir} holds no campaign (no campaign.toml)")
        text, overrides = self.campaign_text()
        return schema.from_text(text, self.dir / "campaign.toml", overrides)

    def chunk_path(self, number: int) -> Path:
        return self.chunks / f"chunk-{number:06d}.parquet"

    def done(self) -> set[int]:
        """Numbers of the finished chunks."""
        return {int(p.stem.partition("-")[2]) for p in self.chunks.glob("chunk-*.parquet")}

    def write_chunk(self, number: int, rows: list[dict]) -> None:
        names = list(dict.fromkeys(name for row in rows for name in row))  # an error row has no metrics
        table = pa.table({name: [row.get(name) for row in rows] for name in names})
        _atomic_write(self.chunk_path(number), lambda p: pq.write_table(table, p))

    def table(self) -> pa.Table | None:
        """Every finished row, by flight index (None before the first chunk)."""
        parts = [pq.read_table(self.chunk_path(n)) for n in sorted(self.done())]
        if not parts:
            return None
        table = pa.concat_tables(parts, promote_options="default").sort_by("index")
        names = table.column_names
        placeholders = [name for name in names if table.column(name).null_count == table.num_rows
                        and any(other.startswith(name + ".") for other in names)]
        table = table.drop_columns(placeholders)  # a nested table that was None where it had no value
        lead = [name for name in ("id", "index", "case", "controller") if name in table.column_names]
        inputs = [key for key in (*schema.INPUTS, "seed") if key in table.column_names]
        rest = [name for name in table.column_names if name not in (*lead, *inputs, "status", "reason")]
        return table.select([*lead, *inputs, "status", "reason", *rest])

    def write_tables(self) -> pa.Table | None:
        """Assemble `cases.parquet` and `cases.csv` from the finished chunks; returns the table."""
        table = self.table()
        if table is not None:
            _atomic_write(self.dir / "cases.parquet", lambda p: pq.write_table(table, p))
            _atomic_write(self.dir / "cases.csv", lambda p: pa_csv.write_csv(table, p))
        return table
