"""Stops — SIGINT (Ctrl-C) and SIGTERM — that are not lost.

A stop raises ``KeyboardInterrupt`` wherever the main thread is when Python handles it (the
``ridge`` command turns SIGTERM into one too: :func:`ridge.cli.main`). Code in between can lose
it: petsc4py 3.22 (Debian 13) turns what a SNES callback raises into the solve's own error,
which a Newton loop takes for a failed step and retries. Two guards, both acting only on
Python handlers (an ignored or default SIGINT keeps its meaning) and only in the main thread
(where Python runs its handlers):

- :func:`held` — around a call that runs Python inside foreign code (a PETSc solve with Python
  callbacks): a stop waits for the call to end, then is handled as it would have been. Under MPI
  every rank holds its stop to the end of the same collective call.
- :func:`watched` — around a study's runs: every stop is also remembered, and ``check()``
  raises it again between runs, so a stop that something swallowed still ends the study once
  the running run has ended.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

#: the signals that stop a run
STOPS = (signal.SIGINT, signal.SIGTERM)


def _replace(handler_for: Callable) -> dict:
    """Each stop's Python handler replaced by ``handler_for(previous)``; the previous ones."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for signum in STOPS:
            handler = signal.getsignal(signum)
            if callable(handler):
                previous[signum] = handler
                signal.signal(signum, handler_for(handler))
    return previous


def _restore(previous: dict) -> None:
    # signal.signal handles a pending signal with the handler it installs: set every handler
    # back before one of them can raise
    pending = None
    for signum, handler in previous.items():
        try:
            signal.signal(signum, handler)
        except KeyboardInterrupt as exc:
            pending = pending or exc
    if pending is not None:
        raise pending


@contextlib.contextmanager
def held() -> Iterator[None]:
    """Within: a stop waits for the block to end, then is handled as it would have been."""
    seen: list[int] = []
    previous = _replace(lambda handler: lambda signum, frame: seen.append(signum))
    try:
        yield
    finally:
        _restore(previous)
        if seen:
            previous[seen[0]](seen[0], None)


@contextlib.contextmanager
def watched() -> Iterator[Callable[[], None]]:
    """Within: stops are handled as before and remembered; the ``check()`` yielded raises the
    first one again (as its handler does) when one was seen, swallowed or not."""
    seen: list[int] = []

    def handler_for(handler):
        def remember(signum, frame):
            seen.append(signum)
            return handler(signum, frame)
        return remember

    previous = _replace(handler_for)

    def check() -> None:
        if seen:
            previous[seen[0]](seen[0], None)

    try:
        yield check
    finally:
        _restore(previous)
