"""Failure of a campaign's flights over two chosen inputs, from its output folder.

`cosim campaign` draws `failures.png` over the two inputs that explain failure most; this draws it over the
two you name, completed flights coloured by a third input if given (`cosim.campaign.plots.failure_scatter`).

Usage: python scripts/plot_failures.py DIR X Y [--group KEY] [--out PNG]
e.g.   python scripts/plot_failures.py gust_envelope gust.magnitude_mps gust.length_m --group gust.direction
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
    parser.add_argument("--out", type=Path, default=None, help="default: DIR/failures_X_Y.png")
    args = parser.parse_args(argv)
    table = pq.read_table(args.dir / "cases.parquet")
    for key in (args.x, args.y, args.group):
        if key is not None and key not in table.column_names:
            parser.error(f"{key} is not a column of {args.dir}/cases.parquet")
    columns = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    out = args.out or args.dir / f"failures_{args.x}_{args.y}.png"
    failed = int((columns["status"] != "completed").sum())
    failure_scatter(columns, args.x, args.y, out, f"{args.dir.name}: {failed} of {len(columns['status'])} "
                                                  f"flights failed", args.group)
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
