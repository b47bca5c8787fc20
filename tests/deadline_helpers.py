"""A wall-clock bound for tests that could block (sockets, FIFOs): SIGALRM fails the test instead
of hanging the suite."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def deadline(seconds: int, what: str = "the test") -> Iterator[None]:
    """Raise :class:`TimeoutError` in the body when it runs longer than ``seconds`` [s]."""

    def expired(signum: int, frame: object) -> None:
        raise TimeoutError(f"{what} exceeded {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
