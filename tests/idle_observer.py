"""Test helpers: an observer that only looks, to subclass with the one hook a test needs; the tick-by-tick loop."""


class Idle:
    """Every `Observer` hook, doing nothing."""

    def on_start(self, run):
        pass

    def on_tick(self, tick):
        pass

    def on_end(self, outcome):
        pass


def tick_by_tick(monkeypatch) -> None:
    """Fly the tick-by-tick loop (`cosim.bridge.Loop._tick`), the fused blocks' oracle: no fused ticks."""
    from cosim.blocks import FusedFlight

    monkeypatch.setattr(FusedFlight, "for_loop", staticmethod(lambda loop, tick, recorder: None))
