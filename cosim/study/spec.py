"""The run specification: everything one car run needs, checked once at the edge and immutable afterwards.

The CLI (and the sweep and tuning engines) build a :class:`RunSpec` with :func:`make_run_spec`; the run
(:func:`cosim.study.experiment.run`) trusts it.  Making a spec parses the scenario once, reads each FMU's model
description once (through the system's cache) and routes ``--param KEY=VALUE`` to the components.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from controllers.catalogue import CONTROLLERS, SAMPLE_TIME_S, ControllerEntry
from cosim.master.algorithm import METHODS
from cosim.master.errors import ConfigurationError
from cosim.master.system import System
from plant.params import ParameterError, VehicleParams, load_params, parameter_names
from plant.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from plant.scenarios import scenario_path

from .car import CarFmus, car_system

__all__ = ["ScenarioSource", "RunSpec", "load_scenario_source", "make_run_spec", "controller_names",
           "check_time_grid", "MAX_STEPS"]

#: the most communication steps a run may take unless the user lifts it (``--max-steps``): 10^7 steps are
#: 2.8 simulated hours at 1 ms, ~8.5 GB of recorded doubles for the car's 106 columns
MAX_STEPS = 10_000_000


@dataclass(frozen=True)
class ScenarioSource:
    """A scenario and the TOML text it came from (the road FMU gets the text)."""

    name: str
    scenario: Scenario
    text: str
    path: Path | None


def load_scenario_source(name_or_path: str) -> ScenarioSource:
    """Resolve a built-in scenario name or a user file path, and parse it (once).

    Raises
    ------
    plant.scenario.ScenarioError
        Unknown name, missing file or malformed scenario (one line).
    """
    path = scenario_path(name_or_path)
    scenario = load_scenario(path)  # the parser's own reader: unreadable or non-UTF-8 files are one line too
    return ScenarioSource(scenario.name, scenario, path.read_text(encoding="utf-8"), path)


def controller_names(selection: list[str] | tuple[str, ...] | None) -> list[str]:
    """The controllers of a comparison: the selection, or every catalogued controller.

    Raises
    ------
    ConfigurationError
        An unknown name (the message lists the known ones).
    """
    names = list(selection) if selection else list(CONTROLLERS)
    for n in names:
        if n not in CONTROLLERS:
            raise ConfigurationError(f"unknown controller '{n}' (known: {', '.join(CONTROLLERS)})")
    return names


@dataclass(frozen=True)
class RunSpec:
    """One run of the car system, validated.

    Attributes
    ----------
    source
        The scenario.
    controller
        The controller's catalogue entry.
    fmus
        The three FMU files.
    step_size, stop_time
        Communication step and stop time [s].
    algorithm
        ``gauss-seidel`` or ``jacobi``.
    parameters
        Typed start values per component (``road``, ``vehicle``, ``controller``) from ``--param``.
    vehicle_params
        The vehicle parameters the run uses (file values with the vehicle's overrides).
    max_steps
        The most communication steps the run may take (checked here; the master checks it again).
    """

    source: ScenarioSource
    controller: ControllerEntry
    fmus: CarFmus
    step_size: float
    stop_time: float
    algorithm: str
    parameters: Mapping[str, Mapping[str, object]] = field(default_factory=dict)
    vehicle_params: VehicleParams = field(default_factory=load_params)
    max_steps: int = MAX_STEPS

    @property
    def scenario_name(self) -> str:
        """The scenario's name."""
        return self.source.name

    def system(self) -> System:
        """The car system of this run: road, vehicle and controller FMUs, wired, with the parameters."""
        return car_system(self.fmus, self.controller.name, scenario_text=self.source.text,
                          two_track=self.source.scenario.two_track,
                          parameters={c: dict(v) for c, v in self.parameters.items()})


def check_time_grid(step_size: float, stop_time: float, *, max_steps: int = MAX_STEPS, where: str = "") -> int:
    """The number of communication steps of a run, after checking that step and stop time make sense.

    Raises
    ------
    ConfigurationError
        A step or stop time that is not a positive finite number, a step longer than the run (zero steps), a step
        too small to advance the time, or more than ``max_steps`` steps (``--max-steps`` lifts the limit).
    """
    for name, value in (("--step-size", step_size), ("--stop-time", stop_time)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigurationError(f"{where}{name} must be a positive finite number, got {value}")
    if step_size > stop_time:
        raise ConfigurationError(f"{where}--step-size {step_size:g} s is longer than the run ({stop_time:g} s): "
                                 f"zero steps")
    if stop_time + step_size == stop_time:
        raise ConfigurationError(f"{where}--step-size {step_size:g} s does not advance the time at {stop_time:g} s")
    steps = stop_time / step_size
    if steps > max_steps:
        raise ConfigurationError(f"{where}{steps:.3g} steps ({stop_time:g} s in steps of {step_size:g} s) are more "
                                 f"than the limit of {max_steps:,}; give --max-steps to allow them")
    return int(round(steps))


def make_run_spec(source: ScenarioSource, controller: str, fmus: CarFmus, *, step_size: float = SAMPLE_TIME_S,
                  stop_time: float | None = None, params: Mapping[str, str] | None = None,
                  algorithm: str = "gauss-seidel", max_steps: int = MAX_STEPS) -> RunSpec:
    """Check a run's inputs once and return its immutable specification.

    Parameters
    ----------
    source
        The scenario (:func:`load_scenario_source`).
    controller
        Controller CLI name.
    fmus
        The FMU files of road, vehicle and controller.
    step_size
        Communication step [s]; a controller with a sampled law must run at its design sample time.
    stop_time
        Simulated time [s]; default the scenario's duration.
    params
        ``--param KEY=VALUE`` overrides: ``component.name`` (one component) or ``name`` (every component
        having it, so ``mass=2400`` reaches the vehicle and the road alike).
    algorithm
        ``gauss-seidel`` or ``jacobi``.
    max_steps
        The most communication steps allowed (:data:`MAX_STEPS`).

    Raises
    ------
    ConfigurationError
        One line naming the bad input.
    """
    entry = CONTROLLERS.get(controller)
    if entry is None:
        raise ConfigurationError(f"unknown controller '{controller}' (known: {', '.join(CONTROLLERS)})")
    stop = source.scenario.duration_s if stop_time is None else stop_time
    check_time_grid(step_size, stop, max_steps=max_steps)
    if entry.sampled and abs(step_size - SAMPLE_TIME_S) > 1e-9 * SAMPLE_TIME_S:
        raise ConfigurationError(f"controller '{controller}' is designed for a {SAMPLE_TIME_S:g} s sample time; "
                                 f"--step-size {step_size:g} would run its law at the wrong rate")
    _check_features_are_sampled(source, step_size)
    if algorithm not in METHODS:
        raise ConfigurationError(f"unknown algorithm '{algorithm}' (known: {', '.join(METHODS)})")
    bare = car_system(fmus, controller, scenario_text=source.text, two_track=source.scenario.two_track)
    routed = route_parameters(params or {}, bare)
    names = set(parameter_names())
    try:
        vehicle = load_params(overrides={k: v for k, v in routed["vehicle"].items() if k in names})
    except ParameterError as exc:
        raise ConfigurationError(f"--param: {exc}") from None
    _check_other_parameters(routed)
    frozen = MappingProxyType({c: MappingProxyType(v) for c, v in routed.items()})
    return RunSpec(source, entry, fmus, float(step_size), float(stop), algorithm, frozen, vehicle, int(max_steps))


def _check_features_are_sampled(source: ScenarioSource, step_size: float) -> None:
    """Refuse road features shorter than the distance the car covers in one step: the road would be sampled on
    either side of them and they would not exist for the car (all-zero metrics, exit 0)."""
    distance = source.scenario.speed_m_s * step_size
    for side, features in (("left", source.scenario.road.left), ("right", source.scenario.road.right)):
        for i, feature in enumerate(features):
            if feature.type != "step" and feature.length_m < distance:
                raise ConfigurationError(
                    f"{source.name}: road.{side}[{i}] is {feature.length_m:g} m long, shorter than the "
                    f"{distance:g} m the car covers per step ({source.scenario.speed_kmh:g} km/h, "
                    f"{step_size:g} s): give a smaller --step-size or a longer feature")


def _check_other_parameters(routed: Mapping[str, Mapping[str, object]]) -> None:
    """Values the FMUs would refuse only at initialisation (exit 1): checked here (exit 2)."""
    max_step = routed.get("vehicle", {}).get("max_step")
    if max_step is not None and not (isinstance(max_step, float) and math.isfinite(max_step) and max_step > 0):
        raise ConfigurationError(f"--param max_step={max_step}: must be a positive number of seconds")
    text = routed.get("road", {}).get("scenario")
    if text is not None:
        try:
            parse_scenario(str(text), source="--param road.scenario")
        except ScenarioError as exc:
            raise ConfigurationError(str(exc)) from None


def route_parameters(params: Mapping[str, str], system: System) -> dict[str, dict[str, object]]:
    """Route ``--param KEY=VALUE`` to the components of ``system`` that have a parameter of that name.

    Raises
    ------
    ConfigurationError
        A key no component has as a parameter, or a value that is not of the parameter's type.
    """
    variables = {c: system.variables(c) for c in system.names}
    routed: dict[str, dict[str, object]] = {c: {} for c in variables}
    for key, raw in params.items():
        comp, _, name = key.rpartition(".")
        targets = [comp] if comp else [c for c, v in variables.items()
                                       if name in v and v[name].causality == "parameter"]
        if comp and (comp not in variables or name not in variables[comp]
                     or variables[comp][name].causality != "parameter"):
            raise ConfigurationError(f"--param {key}: '{comp}' has no parameter '{name}'")
        if not targets:
            raise ConfigurationError(f"--param {key}: no component has a parameter '{name}' "
                                     f"(vehicle parameters: {', '.join(parameter_names())})")
        for c in targets:
            routed[c][name] = _parse_value(key, raw, variables[c][name].type)
    return routed


def _parse_value(key: str, raw: str, vtype: str) -> object:
    text = str(raw).strip()
    if vtype == "Boolean":
        if text.lower() in ("1", "true", "yes"):
            return True
        if text.lower() in ("0", "false", "no"):
            return False
        raise ConfigurationError(f"--param {key}: expected true or false, got '{raw}'")
    if vtype == "String":
        return text
    try:
        value = float(text) if vtype == "Real" else int(text)
    except ValueError:
        raise ConfigurationError(f"--param {key}: expected a number, got '{raw}'") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigurationError(f"--param {key}: must be finite, got '{raw}'")
    return value
