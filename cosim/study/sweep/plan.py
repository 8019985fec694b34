"""The runs of a sweep: every design point with every scenario and controller, as run requests.

:class:`SweepPlan` holds what the command line asked for, checked: the scenarios, the controllers and their
FMUs, the design (:mod:`~cosim.study.sweep.design`), step, stop time and algorithm.  :meth:`SweepPlan.runs`
yields one :class:`PlannedRun` per run — design point outermost, so the controllers of one car and road finish
close together — each with its :class:`~cosim.study.sweep.request.RunRequest`, or, for a point whose values
the run specification rejects (a mass of zero, say), the one-line reason, which becomes a ``failed`` row.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, Mapping, Sequence

from cosim.master.errors import CosimError, one_line
from plant.params import ParameterError
from plant.scenario import ScenarioError

from ..car import CarFmus
from ..spec import ScenarioSource, make_run_spec
from .design import SweepDesign
from .keys import apply_scenario_values
from .request import RunRequest, invalid_request_key, value_text

__all__ = ["SweepPlan", "PlannedRun"]


@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep.

    Attributes
    ----------
    scenario, controller
        Names.
    sample
        Index of the design point (the same for every scenario and controller).
    values
        The design point: value of each varied key.
    key
        The run key.
    request
        What to run; None when the specification is invalid.
    error
        Why the specification is invalid (None otherwise).
    """

    scenario: str
    controller: str
    sample: int
    values: Mapping[str, float | int]
    key: str
    request: RunRequest | None
    error: str | None = None


@dataclass(frozen=True)
class SweepPlan:
    """Everything a sweep runs, checked at the edge.

    Attributes
    ----------
    sources
        The scenarios.
    controllers
        Controller names.
    fmus
        The FMU files of the car of a scenario and controller (a native run of a scenario the native Road does not
        hold gets a Road of its own: :func:`cosim.study.fmu_sources.car_fmus`).
    design
        The design points.
    step_size
        Communication step [s].
    stop_time
        Stop time [s]; None = each scenario's duration.
    algorithm
        Co-simulation algorithm.
    """

    sources: Sequence[ScenarioSource]
    controllers: Sequence[str]
    fmus: Callable[[ScenarioSource, str], CarFmus]
    design: SweepDesign
    step_size: float
    stop_time: float | None
    algorithm: str

    def __len__(self) -> int:
        return len(self.design) * len(self.sources) * len(self.controllers)

    def planned(self, sample: int, point: Mapping[str, float | int], source: ScenarioSource,
                controller: str) -> PlannedRun:
        """The run of one design point, scenario and controller."""
        params = {k.name: value_text(point[k.name]) for k in self.design.keys if k.kind == "parameter"}
        try:
            rewritten = apply_scenario_values(source, point)
            fmus = self.fmus(rewritten, controller)
            spec = make_run_spec(rewritten, controller, fmus, step_size=self.step_size, stop_time=self.stop_time,
                                 params=params, algorithm=self.algorithm)
        except (CosimError, ParameterError, ScenarioError) as exc:
            raw = dict(params, **{k.name: value_text(point[k.name]) for k in self.design.keys
                                  if k.kind == "scenario"})
            key = invalid_request_key(source, controller, fmus, raw, self.step_size, self.stop_time,
                                      self.algorithm)
            return PlannedRun(source.name, controller, sample, point, key, None, one_line(str(exc)))
        request = RunRequest.from_spec(spec)
        return PlannedRun(source.name, controller, sample, point, request.key, request)

    def runs(self) -> Iterator[PlannedRun]:
        """Every run, design point outermost, then scenario, then controller."""
        for sample, point in enumerate(self.design):
            for source in self.sources:
                for controller in self.controllers:
                    yield self.planned(sample, point, source, controller)
