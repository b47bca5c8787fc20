"""The watcher's one error type: a connection that cannot be parsed or opened."""

from __future__ import annotations

from ..errors import PioInspectError

__all__ = ["WatchError"]


class WatchError(PioInspectError):
    """A connection string is malformed, or its port, host or device cannot be opened.

    The message is one sentence naming the connection, what went wrong and what to do; the CLI
    prints it as ``pio-inspect: error: <message>``.
    """
