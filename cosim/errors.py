"""Errors the CLI turns into one line of text and an exit code."""


class UsageError(ValueError):
    """Bad user input: the CLI prints the message and exits 2."""


class SimulationError(RuntimeError):
    """A run that had to stop (divergence, failed trim): the CLI prints the message and exits 1."""
