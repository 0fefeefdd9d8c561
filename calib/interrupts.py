"""Ctrl-C while YADE runs are in flight: noticed at safe points, not raised anywhere."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

__all__ = ["interrupt_at_safe_points"]


@contextlib.contextmanager
def interrupt_at_safe_points() -> Iterator[Callable[[], bool]]:
    """While runs are in flight, Ctrl-C sets a flag the loop checks instead of raising anywhere.

    A KeyboardInterrupt raised wherever the main thread happens to be can land between a
    lock's acquire and its ``try`` (the progress bar's, a logging handler's): the cleanup that
    follows then waits for that lock forever (``calib run`` hung after Ctrl-C, now and then).
    Yields a function telling whether Ctrl-C was pressed; the caller raises KeyboardInterrupt
    at a point of its choosing. Outside the main thread (no signals there) it never fires.
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    pressed = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pressed.set())
    try:
        yield pressed.is_set
    finally:
        signal.signal(signal.SIGINT, previous)
