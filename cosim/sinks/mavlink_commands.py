"""COMMAND_LONG and COMMAND_INT: a table of handlers by MAV_CMD id, which other modules extend.

The sink turns each command addressed to it, from its trusted ground station, into a `Command` and asks
`CommandTable.dispatch`, then answers COMMAND_ACK with the result, addressed to the sender. A command
with no handler gets `MAV_RESULT_UNSUPPORTED`; a handler that raises gets `MAV_RESULT_FAILED` (the
flight goes on). To serve a new command, register a handler:

    sink.commands.register(mavlink2.MAV_CMD_DO_REPOSITION, handler)

where `handler(command) -> int` returns a MAV_RESULT and may send replies with `command.reply(message)`.
Handlers run inside the observer, between two controller ticks: they may queue something for the loop
(as PARAM_SET queues a gain) but never touch the plant or the law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from pymavlink.dialects.v20 import common as mavlink2


@dataclass(frozen=True)
class Command:
    """One command. `params` are param1..param7; for COMMAND_INT, slots 5 and 6 hold its integer `x`, `y`
    (1e7 deg for global frames) and slot 7 its `z`; `frame` is COMMAND_INT's MAV_FRAME (None for
    COMMAND_LONG). `sender` names the ground station; `reply(message)` sends a message to the link."""

    command_id: int
    params: tuple[float, ...]
    frame: int | None
    sender: str
    reply: Callable[[Any], None]

    @classmethod
    def from_message(cls, message, sender: str, reply: Callable[[Any], None]) -> Command:
        m = message
        if m.get_type() == "COMMAND_INT":
            params, frame = (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z), m.frame
        else:
            params, frame = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7), None
        return cls(m.command, params, frame, sender, reply)


CommandHandler = Callable[[Command], int]


class CommandTable:
    """MAV_CMD id -> handler."""

    def __init__(self) -> None:
        self._handlers: dict[int, CommandHandler] = {}

    def register(self, command_id: int, handler: CommandHandler) -> None:
        """Serve `command_id` with `handler` (replacing any earlier one)."""
        self._handlers[command_id] = handler

    def supported(self) -> tuple[int, ...]:
        return tuple(sorted(self._handlers))

    def dispatch(self, command: Command) -> int:
        """The MAV_RESULT of `command`."""
        handler = self._handlers.get(command.command_id)
        if handler is None:
            return mavlink2.MAV_RESULT_UNSUPPORTED
        try:
            return handler(command)
        except Exception:  # noqa: BLE001 - a handler's failure is the ground station's answer, not a crash
            return mavlink2.MAV_RESULT_FAILED
