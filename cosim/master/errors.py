"""Errors of the co-simulation master.

Every error the master raises towards a user is a :class:`CosimError` whose
``str()`` is one line naming the thing that is wrong, so a CLI can print it as
it is.

* :class:`ConfigurationError` -- the system description is wrong (unknown
  component or variable, type mismatch, input connected to input, ...).
  Raised before any FMU is instantiated.
* :class:`SimulationError` -- an FMU call failed while the system ran. It
  names the component, the FMI function, the simulation time and the FMU's own
  last log message(s).
"""

from __future__ import annotations

__all__ = ["CosimError", "ConfigurationError", "SimulationError", "format_time", "one_line"]

#: FMI 2.0 status codes by value.
FMI2_STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
#: FMI 3.0 status codes by value.
FMI3_STATUS_NAMES = ("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal")


def one_line(text: str, max_length: int = 300) -> str:
    """Collapse a (possibly multi-line) message into one trimmed line.

    Parameters
    ----------
    text : str
        The message.
    max_length : int
        Longer messages are cut and end in ``...``.

    Returns
    -------
    str
        Lines joined with ``": "``, runs of blanks collapsed to one space.
    """
    parts = [" ".join(line.split()) for line in str(text).splitlines()]
    line = ": ".join(p for p in parts if p)
    if len(line) > max_length:
        line = line[: max_length - 3] + "..."
    return line


def format_time(t: float) -> str:
    """Format a simulation time for messages: up to 9 decimals, no trailing zeros."""
    text = f"{t:.9f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


class CosimError(Exception):
    """Base class of the master's user-facing errors; ``str(e)`` is one line."""


class ConfigurationError(CosimError):
    """A system description, parameter or recording request is invalid."""


class SimulationError(CosimError):
    """An FMI call of one component failed during a run.

    Parameters
    ----------
    component : str
        Name of the component (FMU instance) in the system.
    call : str
        The FMI function, e.g. ``"fmi2DoStep"`` or ``"fmi3DoStep"``.
    time : float or None
        Simulation time of the call (the communication point for
        ``fmi2DoStep``); None before the experiment is set up.
    status : int or None
        The FMI status the call returned; None if it failed otherwise
        (e.g. ``fmi2Instantiate`` returning NULL).
    messages : sequence of str
        The FMU's last log message(s) about the failure, newest last.

    Examples
    --------
    >>> str(SimulationError("vehicle", "fmi2DoStep", 1.234, 3, ["input road_z_fl is NaN"]))
    "FMU 'vehicle': fmi2DoStep returned fmi2Error at t=1.234 s: input road_z_fl is NaN"
    """

    def __init__(
        self,
        component: str,
        call: str,
        time: float | None,
        status: int | None = None,
        messages: tuple[str, ...] | list[str] = (),
    ) -> None:
        self.component = component
        self.call = call
        self.time = time
        self.status = status
        self.messages = tuple(messages)
        super().__init__(self._line())

    @property
    def status_name(self) -> str | None:
        """The status as its FMI name (``"fmi2Error"``; ``"fmi3Error"`` for an FMI 3.0 call), or None."""
        if self.status is None:
            return None
        names = FMI3_STATUS_NAMES if self.call.startswith("fmi3") else FMI2_STATUS_NAMES
        if 0 <= self.status < len(names):
            return names[self.status]
        return f"illegal status {self.status}"

    def _line(self) -> str:
        what = f"returned {self.status_name}" if self.status is not None else "failed"
        line = f"FMU '{self.component}': {self.call} {what}"
        if self.time is not None:
            line += f" at t={format_time(self.time)} s"
        reason = one_line(" | ".join(self.messages)) if self.messages else ""
        return f"{line}: {reason}" if reason else f"{line} (the FMU logged no message)"

    def __reduce__(self):  # keep the exception picklable (multiprocessing batch runs)
        return (type(self), (self.component, self.call, self.time, self.status, self.messages))
