"""Failure of a campaign's flights over two chosen inputs, from its output folder.

`cosim campaign` draws `failures.png` over the two inputs that explain failure most; this draws it over the
two you name, completed flights coloured by a third input if given (`cosim.campaign.plots.failure_scatter`).

Usage: python scripts/plot_failures.py DIR X Y [--group KEY] [--where KEY=VALUE] [--out PNG]
e.g.   python scripts/plot_failures.py gust_envelope gust.magnitude_mps gust.length_m --where gust.direction=east
"""

import argparse
import sys
from pathlib import Path

import pyarrow.parquet as pq

from cosim.campaign.plots import failure_scatter


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path)
    parser.add_argument("x")
    parser.add_argument("y")
    parser.add_argument("--group", default=None)
    parser.add_argument("--where", default=None, metavar="KEY=VALUE", help="only the flights with this input value")
    parser.add_argument("--out", type=Path, default=None, help="default: DIR/failures_X_Y.png")
    args = parser.parse_args(argv)
    table = pq.read_table(args.dir / "cases.parquet")
    where_key, _, where_value = (args.where or "").partition("=")
    for key in (args.x, args.y, args.group, where_key or None):
        if key is not None and key not in table.column_names:
            parser.error(f"{key} is not a column of {args.dir}/cases.parquet")
    columns = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    if where_key:
        keep = columns[where_key].astype(str) == where_value
        columns = {name: values[keep] for name, values in columns.items()}
    out = args.out or args.dir / f"failures_{args.x}_{args.y}.png"
    failed = int((columns["status"] != "completed").sum())
    where = f", {args.where}" if args.where else ""
    failure_scatter(columns, args.x, args.y, out, f"{args.dir.name}{where}: {failed} of {len(columns['status'])} "
                                                  f"flights failed", args.group)
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
