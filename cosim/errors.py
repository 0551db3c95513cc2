"""Errors the CLI turns into one line of text and an exit code."""


class UsageError(ValueError):
    """Bad user input: the CLI prints the message and exits 2."""


class SettingError(UsageError):
    """A setting with a bad value. `setting` names it as the library knows it (a `FlightConfig` field such as
    'control_rate_hz', or a dotted one such as 'gust.length_m'); `problem` says what is wrong and what is
    allowed. The library never names a CLI flag: each command maps settings to its own flags."""

    def __init__(self, setting: str, problem: str):
        super().__init__(f"{setting} {problem}")
        self.setting = setting
        self.problem = problem

    def __reduce__(self):
        """Pickled as its two arguments (a pool's worker sends it back to the caller whole)."""
        return type(self), (self.setting, self.problem)


class SimulationError(RuntimeError):
    """A run that had to stop (divergence, failed trim): the CLI prints the message and exits 1."""
