"""The run-time interface every controller implements: a discrete-time law ``step(measurements) -> commands``."""
from __future__ import annotations

from typing import Protocol, Sequence

from plant.signals import COMMANDS, MEASUREMENTS

__all__ = ["Controller", "COMMANDS", "MEASUREMENTS", "SAMPLE_TIME_S"]

#: the sample time every controller is designed for and run at [s] (the thesis's 1 ms, 5.5); recorded in each
#: design artifact and checked by the controller FMUs against the communication step
SAMPLE_TIME_S = 1e-3


class Controller(Protocol):
    """A discrete-time controller sampled every ``sample_time`` seconds.

    ``step`` takes the measurements in the order of :data:`plant.signals.MEASUREMENTS` (the 14 states of
    (4.8), the four deflection velocities, a_x and a_y — the thesis assumes all states measured, 1.4) and
    returns the commands in the order of :data:`plant.signals.COMMANDS` (four damping coefficients
    [N s/m], front and rear ARB forces at the wheel [N]).
    """

    sample_time: float

    def reset(self) -> None:
        """Return to the initial controller state."""

    def step(self, measurements: Sequence[float]) -> list[float]:
        """Advance one sample and return the commands."""
