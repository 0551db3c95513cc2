"""Test helper: an observer that only looks, to subclass with the one hook a test needs."""


class Idle:
    """Every `Observer` hook, doing nothing."""

    def on_start(self, run):
        pass

    def on_tick(self, tick):
        pass

    def on_end(self, outcome):
        pass
