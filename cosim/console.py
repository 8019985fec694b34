"""The ``cosim`` console script around :func:`cosim.cli.main`: what a process, not a function, must do at exit."""
from __future__ import annotations

import sys

__all__ = ["console", "stdout_to_devnull"]


def stdout_to_devnull() -> None:
    """Point file descriptor 1 at /dev/null, so that the interpreter's last flush of a closed pipe is silent."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real stdout (captured in tests)
        pass


def console() -> None:
    """The ``cosim`` console script: :func:`cosim.cli.main`, then exit with its code.

    After a command stopped by SIGINT or SIGTERM (exit 130 / 143) the process leaves with ``os._exit`` once the
    standard streams are flushed, skipping the interpreter's finalisation: one CI run of the signal test aborted
    there (glibc "corrupted double-linked list", pythonfmu FMUs loaded) after every result had been written and
    the message printed; not reproduced in 80 local runs, cause not found.  Nothing is lost: the results and
    their .partial marks are on disk before ``main`` returns.
    """
    import os

    from .cli import main

    code = main()
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away before our buffered output was written
        stdout_to_devnull()
        code = 141
    if code in (130, 143):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
