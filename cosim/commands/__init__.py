"""One module per `cosim` subcommand; each has `add_arguments(parser)` and `run(args) -> int`."""
