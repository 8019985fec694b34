"""Ctrl-C and SIGTERM as requests to stop, not as exceptions inside an FMU.

Python's default SIGINT handler raises ``KeyboardInterrupt`` wherever the interpreter happens to be, which is
often inside a pythonfmu FMU's ``do_step``: the FMU then reports ``fmi2Fatal`` and the interrupt looks like an
FMU crash.  :class:`StopSignals` replaces the handlers of SIGINT and SIGTERM for the duration of a command with
ones that only record the signal; the run's progress callback (:meth:`StopSignals.guard`) raises
``KeyboardInterrupt`` between two communication steps, where the master turns it into a partial result, and
the command stops before its next run.  A second Ctrl-C raises at once (a user who presses twice wants out).
"""
from __future__ import annotations

import signal
from types import FrameType
from typing import Callable

__all__ = ["StopSignals"]

_NAMES = {signal.SIGINT: "interrupted (SIGINT)", signal.SIGTERM: "terminated (SIGTERM)"}


class StopSignals:
    """Record SIGINT and SIGTERM while the ``with`` block runs.

    Attributes
    ----------
    received : int or None
        The first signal received, None while none was.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        for sig in _NAMES:
            try:
                self._previous[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: keep the defaults
                pass
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.received == signal.SIGINT and signum == signal.SIGINT:
            raise KeyboardInterrupt  # the second Ctrl-C
        if self.received is None:
            self.received = signum

    @property
    def requested(self) -> bool:
        """True once a stop was requested."""
        return self.received is not None

    @property
    def exit_code(self) -> int:
        """The conventional exit status of the signal: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + int(self.received or signal.SIGINT)

    @property
    def description(self) -> str:
        """``interrupted (SIGINT)`` or ``terminated (SIGTERM)``."""
        return _NAMES.get(self.received, "interrupted")

    def guard(self, progress: Callable[[float, float], None] | None) -> Callable[[float, float], None]:
        """A progress callback that first raises ``KeyboardInterrupt`` once a stop was requested."""

        def checked(t: float, stop: float) -> None:
            if self.received is not None:
                raise KeyboardInterrupt
            if progress is not None:
                progress(t, stop)

        return checked
