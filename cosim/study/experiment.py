"""Run the car system of a run specification and write result.csv, metrics.json and figures.

One run: scenario file -> road FMU -> vehicle FMU <-> controller FMU, recorded by a time-series observer,
then metrics (:mod:`cosim.study.metrics`) and figures (:mod:`cosim.study.report`).  The inputs were checked
when the :class:`~cosim.study.spec.RunSpec` was made; nothing here validates them again.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from cosim.master.execution import MAX_RECORD_BYTES, simulate_system
from cosim.master.results import write_csv, write_json
from plant.signals import COMMANDS, ROAD_OUTPUTS, VEHICLE_OUTPUTS

from . import metrics as metrics_mod
from .outputs import clear_run_files
from .record import RunRecord
from .report import write_run_report
from .spec import MAX_STEPS, RunSpec

__all__ = ["RESULT_COLUMNS", "run", "write_run_files"]

#: the columns of result.csv after 'time': vehicle outputs, controller commands, road/manoeuvre signals
RESULT_COLUMNS: list[tuple[str, str]] = (
    [("vehicle", n) for n in VEHICLE_OUTPUTS] + [("controller", n) for n in COMMANDS]
    + [("road", n) for n in ROAD_OUTPUTS]
)


def run(spec: RunSpec, *, out_dir: str | Path | None = None, progress: Callable[[float, float], None] | None = None,
        figures: bool = True, unpacked: Mapping[str | Path, str | Path] | None = None) -> RunRecord:
    """Run the car system of ``spec``.

    Parameters
    ----------
    spec
        The run (:func:`cosim.study.spec.make_run_spec`).
    out_dir
        Where to write ``result.csv``, ``metrics.json``, ``report.md`` and figures; None writes nothing.
    progress
        Called as ``progress(time, stop_time)`` after each step (for a progress bar).
    figures
        Also write the single-run figures and report.
    unpacked
        Already extracted FMU folders by FMU file (a sweep worker's cache; see
        :class:`cosim.master.execution.Execution`); the results are the same.

    Returns
    -------
    RunRecord
        Result array, metrics, and the error line (None when the run completed).
    """
    if out_dir is not None:  # no report or figure of an earlier run may outlive this one
        clear_run_files(Path(out_dir))
    started = time.perf_counter()
    outcome = simulate_system(spec.system(), stop_time=spec.stop_time, step_size=spec.step_size,
                              algorithm=spec.algorithm, record=RESULT_COLUMNS, names="flat", progress=progress,
                              unpacked=unpacked, max_steps=spec.max_steps,
                              # a --max-steps above the default also lifts the master's recording limit
                              max_record_bytes=MAX_RECORD_BYTES if spec.max_steps <= MAX_STEPS else 2 ** 62)
    wall = time.perf_counter() - started
    result = outcome.samples if outcome.samples is not None else np.zeros(0, dtype=[("time", float)])
    p = spec.vehicle_params
    if len(result) >= 2:
        metrics = metrics_mod.compute_metrics(
            result, scenario=spec.scenario_name, controller=spec.controller.name, step_size_s=spec.step_size,
            stop_time_s=spec.stop_time, c_min=p.damper_c_min, c_max=p.damper_c_max,
            # a passive torsion bar is not an actuator: its force has no actuator limit to violate
            arb_force_limit=p.arb_force_max if spec.controller.active_arb else math.inf,
            arb_rate_limit=p.arb_force_rate_max if spec.controller.active_arb else math.inf,
            wall_time_s=wall, partial=outcome.partial, lateral=spec.source.scenario.lateral)
    else:
        metrics = _empty_metrics(spec, wall)
    kinds = spec.fmus.kinds()
    metrics["run"]["fmus"] = kinds
    metrics["run"]["fmu_kind"] = kinds["vehicle"] if len(set(kinds.values())) == 1 else "mixed"
    if outcome.error:
        metrics["run"]["error"] = outcome.error
    record = RunRecord(spec.scenario_name, spec.controller.name, result, metrics, outcome.error)
    if out_dir is not None:
        record.files = write_run_files(record, Path(out_dir), figures=figures and len(result) >= 2)
    return record


def _empty_metrics(spec: RunSpec, wall: float) -> dict:
    nan = float("nan")
    return {"scenario": spec.scenario_name, "controller": spec.controller.name, "step_size_s": spec.step_size,
            "stop_time_s": spec.stop_time,
            "rms": {k: nan for k in ("roll_deg", "roll_rate_deg_s", "pitch_deg", "pitch_rate_deg_s", "heave_acc_m_s2")},
            "iso2631": {k: nan for k in ("vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2")},
            "constraint": {"damper_c_min": nan, "damper_c_max": nan, "violations": 0, "delivered_violations": 0},
            "run": {"wall_time_s": wall, "real_time_factor": 0.0, "partial": True}}


def write_run_files(record: RunRecord, out_dir: Path, *, figures: bool = True) -> list[Path]:
    """Write result.csv (marked partial if so), metrics.json and, optionally, figures and report.md."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [write_csv(out_dir / "result.csv", record.result, partial=record.partial, error=record.error),
             write_json(out_dir / "metrics.json", record.metrics)]
    if figures:
        files.append(write_run_report(record, out_dir))  # writes its figures into out_dir/figures
    return files
