"""Run the car system on a scenario with a controller and write result.csv, metrics.json and figures.

One run: scenario file -> road FMU -> vehicle FMU <-> controller FMU, recorded by a time-series observer,
then metrics (cosim.metrics) and figures (cosim.report).  A comparison runs every pair.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from plant.params import VehicleParams, load_params, parameter_names
from plant.scenario import Scenario, parse_scenario
from plant.signals import COMMANDS, ROAD_OUTPUTS, VEHICLE_OUTPUTS

from . import metrics as metrics_mod
from .catalogue import builtin_scenarios, scenario_path
from .components import CONTROLLERS, car_system
from .errors import ConfigurationError
from .execution import simulate_system
from .observers import write_csv
from .report import RunRecord, write_run_report
from .simulator import load_model_description, read_variables

#: the columns of result.csv after 'time': vehicle outputs, controller commands, road/manoeuvre signals
RESULT_COLUMNS: list[tuple[str, str]] = (
    [("vehicle", n) for n in VEHICLE_OUTPUTS] + [("controller", n) for n in COMMANDS]
    + [("road", n) for n in ROAD_OUTPUTS]
)


@dataclass(frozen=True)
class ScenarioSource:
    """A scenario and the TOML text it came from (the road FMU gets the text)."""

    name: str
    scenario: Scenario
    text: str
    path: Path | None


def load_scenario_source(name_or_path: str) -> ScenarioSource:
    """Resolve a built-in scenario name or a user file path.

    Raises
    ------
    plant.scenario.ScenarioError
        Unknown name, missing file or malformed scenario (one line).
    """
    path = scenario_path(name_or_path)
    text = path.read_text()
    scenario = parse_scenario(text, source=str(path))
    return ScenarioSource(scenario.name, scenario, text, path)


@dataclass
class RunOutput:
    """What one run produced."""

    scenario: str
    controller: str
    result: np.ndarray
    metrics: dict
    partial: bool
    error: str | None
    out_dir: Path | None
    files: list[Path] = field(default_factory=list)


def split_parameters(params: Mapping[str, str], fmu_dir: Path, controller: str) -> dict[str, dict[str, object]]:
    """Route ``--param KEY=VALUE`` to the components that have a parameter of that name.

    ``KEY`` may be ``component.name`` (one component) or ``name`` (every component having it, so
    ``mass=2400`` reaches the vehicle and the road alike).

    Raises
    ------
    ConfigurationError
        A key no component has as a parameter, or a value that is not a number/boolean.
    """
    entry = CONTROLLERS[controller]
    fmus = {"road": fmu_dir / "Road.fmu", "vehicle": fmu_dir / "Vehicle.fmu",
            "controller": fmu_dir / f"{entry.model_identifier}.fmu"}
    variables = {c: read_variables(load_model_description(f)) for c, f in fmus.items()}
    routed: dict[str, dict[str, object]] = {c: {} for c in fmus}
    for key, raw in params.items():
        comp, _, name = key.rpartition(".")
        targets = [comp] if comp else [c for c, v in variables.items() if name in v and v[name].causality == "parameter"]
        if comp and (comp not in variables or name not in variables[comp] or variables[comp][name].causality != "parameter"):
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


def effective_vehicle_params(routed: Mapping[str, Mapping[str, object]]) -> VehicleParams:
    """The vehicle parameters the run uses (file values with the vehicle's overrides)."""
    names = set(parameter_names())
    return load_params(overrides={k: v for k, v in routed.get("vehicle", {}).items() if k in names})


def run_scenario(source: ScenarioSource, controller: str, *, fmu_dir: str | Path, out_dir: str | Path | None,
                 step_size: float = 1e-3, stop_time: float | None = None, params: Mapping[str, str] | None = None,
                 algorithm: str = "gauss-seidel", progress: Callable[[float, float], None] | None = None,
                 figures: bool = True) -> RunOutput:
    """Run the car system on one scenario with one controller.

    Parameters
    ----------
    source
        The scenario (see :func:`load_scenario_source`).
    controller
        Controller CLI name.
    fmu_dir
        Folder with the built FMUs.
    out_dir
        Where to write ``result.csv``, ``metrics.json``, ``report.md`` and figures; None writes nothing.
    step_size
        Communication step [s].
    stop_time
        Simulated time [s]; default the scenario's duration.
    params
        ``--param`` overrides, see :func:`split_parameters`.
    algorithm
        ``gauss-seidel`` or ``jacobi``.
    progress
        Called as ``progress(time, stop_time)`` after each step (for a progress bar).
    figures
        Also write the single-run figures and report.

    Returns
    -------
    RunOutput
        Result array, metrics, partial flag and error line (None when the run completed).
    """
    if controller not in CONTROLLERS:
        raise ConfigurationError(f"unknown controller '{controller}' (known: {', '.join(CONTROLLERS)})")
    if not (step_size > 0 and math.isfinite(step_size)):
        raise ConfigurationError(f"--step-size must be a positive number, got {step_size}")
    stop = source.scenario.duration_s if stop_time is None else stop_time
    if not (stop > 0 and math.isfinite(stop)):
        raise ConfigurationError(f"--stop-time must be a positive number, got {stop}")
    fmu_dir = Path(fmu_dir)
    routed = split_parameters(params or {}, fmu_dir, controller)
    vehicle_params = effective_vehicle_params(routed)
    system = car_system(fmu_dir, controller, scenario_text=source.text, parameters=routed)
    started = time.perf_counter()
    run = simulate_system(system, stop_time=stop, step_size=step_size, algorithm=algorithm,
                          record=RESULT_COLUMNS, names="flat", progress=progress)
    wall = time.perf_counter() - started
    entry = CONTROLLERS[controller]
    result = run.samples if run.samples is not None else np.zeros(0, dtype=[("time", float)])
    metrics = metrics_mod.compute_metrics(
        result, scenario=source.name, controller=controller, step_size_s=step_size, stop_time_s=stop,
        c_min=vehicle_params.damper_c_min, c_max=vehicle_params.damper_c_max,
        # a passive torsion bar is not an actuator: its force has no actuator limit to violate
        arb_force_limit=vehicle_params.arb_force_max if entry.active_arb else math.inf,
        wall_time_s=wall, partial=run.partial, lateral=source.scenario.lateral) if len(result) >= 2 else _empty_metrics(source.name, controller, step_size, stop, wall)
    if run.error:
        metrics["run"]["error"] = run.error
    out = RunOutput(source.name, controller, result, metrics, run.partial, run.error,
                    Path(out_dir) if out_dir is not None else None)
    if out_dir is not None:
        out.files = write_run_files(out, figures=figures and len(result) >= 2)
    return out


def _empty_metrics(scenario: str, controller: str, step: float, stop: float, wall: float) -> dict:
    nan = float("nan")
    return {"scenario": scenario, "controller": controller, "step_size_s": step, "stop_time_s": stop,
            "rms": {k: nan for k in ("roll_deg", "roll_rate_deg_s", "pitch_deg", "pitch_rate_deg_s", "heave_acc_m_s2")},
            "iso2631": {k: nan for k in ("vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2")},
            "constraint": {"damper_c_min": nan, "damper_c_max": nan, "violations": 0},
            "run": {"wall_time_s": wall, "real_time_factor": 0.0, "partial": True}}


def strict_json(value):
    """``value`` with NaN/inf replaced by None, so that ``json.dumps`` writes strict JSON."""
    if isinstance(value, dict):
        return {k: strict_json(x) for k, x in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(x) for x in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data: dict) -> Path:
    """Write ``data`` as strict JSON (NaN/inf as null)."""
    path.write_text(json.dumps(strict_json(data), indent=2) + "\n")
    return path


def write_run_files(run: RunOutput, *, figures: bool = True) -> list[Path]:
    """Write result.csv (marked partial if so), metrics.json and, optionally, figures and report.md."""
    out_dir = run.out_dir
    assert out_dir is not None
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [write_csv(out_dir / "result.csv", run.result, partial=run.partial, error=run.error),
             write_json(out_dir / "metrics.json", run.metrics)]
    if figures:
        record = RunRecord(run.scenario, run.controller, run.result, run.metrics)
        files.append(write_run_report(record, out_dir))  # writes its figures into out_dir/figures
    return files


def scenario_names(selection: Sequence[str] | None) -> list[str]:
    """The scenarios of a comparison: the selection, or every built-in."""
    return list(selection) if selection else list(builtin_scenarios())


def controller_names(selection: Sequence[str] | None) -> list[str]:
    """The controllers of a comparison: the selection, or every catalogued controller."""
    names = list(selection) if selection else list(CONTROLLERS)
    for n in names:
        if n not in CONTROLLERS:
            raise ConfigurationError(f"unknown controller '{n}' (known: {', '.join(CONTROLLERS)})")
    return names
