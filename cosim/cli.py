"""The `cosim` command: dispatches to the subcommand modules in `cosim.commands`."""

import argparse
import importlib
import sys

from cosim.errors import SimulationError, UsageError

COMMANDS = {
    "trim": "Trim the JSBSim stand-in and print the operating point.",
    "linearize": "Linearise the stand-in at trim and compare with the paper's Eq. (40).",
    "fly": "Fly the RISE-adaptive controller through the lockstep co-sim bridge.",
    "paper": "Reproduce the paper's Tables 1-3 on its own linear plant.",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, help_text in COMMANDS.items():
        module = importlib.import_module(f"cosim.commands.{name}")
        module.add_arguments(sub.add_parser(name, help=help_text, description=help_text))
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    module = importlib.import_module(f"cosim.commands.{args.command}")
    try:
        return module.run(args)
    except UsageError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"cosim {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
