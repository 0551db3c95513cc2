"""The `cosim` command: dispatches to the subcommand modules in `cosim.commands`.

Errors become one line: a `UsageError` exits 2 (a `SettingError` is shown under the flag of the
subcommand whose destination matches the setting's name, `gust.length_m` -> `--gust-length-m`), a
`SimulationError` exits 1.
"""

import argparse
import importlib
import sys

from cosim.errors import SettingError, SimulationError, UsageError

COMMANDS = {
    "trim": "Trim the JSBSim stand-in and print the operating point.",
    "linearize": "Linearise the stand-in at trim and compare with the paper's Eq. (40).",
    "fly": "Fly the RISE-adaptive controller through the lockstep co-sim bridge.",
    "paper": "Reproduce the paper's Tables 1-3 on its own linear plant.",
}


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    """The top-level parser and one subparser per command."""
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    subparsers = {}
    for name, help_text in COMMANDS.items():
        module = importlib.import_module(f"cosim.commands.{name}")
        subparsers[name] = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(subparsers[name])
    return parser, subparsers


def flag_of(parser: argparse.ArgumentParser, setting: str) -> str:
    """The option of `parser` whose destination is `setting` (dots as underscores), else the setting's name."""
    dest = setting.replace(".", "_")
    for action in parser._actions:  # argparse keeps its actions here; there is no public accessor
        if action.dest == dest and action.option_strings:
            return max(action.option_strings, key=len)
    return setting


def main(argv=None) -> int:
    parser, subparsers = build_parser()
    args = parser.parse_args(argv)
    module = importlib.import_module(f"cosim.commands.{args.command}")
    try:
        return module.run(args)
    except SettingError as exc:
        print(f"cosim {args.command}: error: {flag_of(subparsers[args.command], exc.setting)} {exc.problem}",
              file=sys.stderr)
        return 2
    except UsageError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"cosim {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
