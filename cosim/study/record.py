"""The record of one car run: its time series and its metrics (the one run-result type of the car study)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["RunRecord"]


@dataclass
class RunRecord:
    """One finished (or partial) run of a scenario with a controller.

    Attributes
    ----------
    scenario : str
        Scenario name, e.g. ``"two-bumps"``.
    controller : str
        Controller name as on the CLI, e.g. ``"passive"``, ``"hinf-ca"``.
    result : numpy.ndarray
        Structured array; first field ``time`` [s], further fields named as in :mod:`plant.signals` (SI units).
        Any subset of the signals may be present.
    metrics : dict
        The metrics dict (``rms``, ``iso2631``, ``constraint``, ``run`` sub-dicts, ...) of
        :func:`cosim.study.metrics.compute_metrics`.
    error : str or None
        The error line of a run that stopped early; None when it completed.
    files : list of Path
        The files written for this run (empty when nothing was written).
    """

    scenario: str
    controller: str
    result: np.ndarray
    metrics: dict = field(default_factory=dict)
    error: str | None = None
    files: list[Path] = field(default_factory=list)

    @property
    def partial(self) -> bool:
        """True when the metrics say the run stopped before its stop time."""
        run = self.metrics.get("run") if isinstance(self.metrics, Mapping) else None
        return bool(run.get("partial", False)) if isinstance(run, Mapping) else False

    @property
    def columns(self) -> tuple[str, ...]:
        """Field names of :attr:`result` (empty if it is not a structured array)."""
        names = getattr(getattr(self.result, "dtype", None), "names", None)
        return tuple(names or ())

    @property
    def simulated_time_s(self) -> float:
        """Last recorded time [s], NaN for an empty result."""
        names = self.columns
        if not names or len(self.result) == 0:
            return float("nan")
        t: Any = self.result["time" if "time" in names else names[0]]
        return float(np.asarray(t, dtype=float).ravel()[-1])
