"""A run request: one run specification as plain, picklable data, and its key.

A :class:`~cosim.study.spec.RunSpec` holds parsed objects and read-only mappings; a Dask task should carry
nothing but text and numbers.  :class:`RunRequest` is that plain form — scenario text, controller name, the
absolute paths of the three FMU files, the routed parameter values, step, stop time and algorithm — and
:meth:`RunRequest.to_spec` turns it back into the very same ``RunSpec`` on a worker (through
:func:`~cosim.study.spec.make_run_spec`, so the worker runs what ``cosim run`` would).

The *run key* (:attr:`RunRequest.key`) is a hash of the full specification: the scenario text, the controller,
the *contents* of the three FMU files (SHA-256, so a rebuilt FMU is a different run), the parameter values
per component, step, stop time and algorithm.  Two requests with the same key are the same run.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from controllers.catalogue import SAMPLE_TIME_S
from plant.scenario import parse_scenario

from ..car import CarFmus
from ..spec import RunSpec, ScenarioSource, make_run_spec

__all__ = ["RunRequest", "fmu_digest", "request_key", "invalid_request_key", "value_text", "KEY_VERSION"]

#: bump when the meaning of a key's inputs changes (old sweeps then no longer resume)
KEY_VERSION = "cosim-run/1"

_DIGESTS: dict[tuple[str, int, int], str] = {}

Scalar = float | int | bool | str


def fmu_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's contents, hex; memoised per (path, mtime, size).

    Raises
    ------
    OSError
        The file cannot be read.
    """
    p = Path(path).resolve()
    st = p.stat()
    memo = (str(p), st.st_mtime_ns, st.st_size)
    if memo not in _DIGESTS:
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        _DIGESTS[memo] = h.hexdigest()
    return _DIGESTS[memo]


def value_text(value: Scalar) -> str:
    """A parameter value as ``--param`` text that parses back to the same value (floats by ``repr``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def request_key(scenario_text: str, controller: str, fmus: tuple[str, str, str],
                parameters: tuple[tuple[str, str, Scalar], ...] | Mapping[str, str], step_size: float,
                stop_time: float, algorithm: str) -> str:
    """The run key: a hash of everything that determines a run's results.

    Parameters
    ----------
    scenario_text
        The scenario's TOML text as the road FMU gets it.
    controller
        Controller CLI name.
    fmus
        Road, vehicle and controller FMU files (hashed by content).
    parameters
        The routed values ``(component, name, value)``, or the raw ``--param`` mapping of a request that
        could not be routed (an invalid one, kept as a failed row).
    step_size, stop_time
        [s].
    algorithm
        Co-simulation algorithm.

    Returns
    -------
    str
        32 hex digits.
    """
    if isinstance(parameters, Mapping):
        params = [["raw", k, str(v)] for k, v in sorted(parameters.items())]
    else:
        params = sorted([c, n, type(v).__name__, value_text(v)] for c, n, v in parameters)
    document = {"key": KEY_VERSION, "scenario": scenario_text, "controller": controller,
                "fmus": [fmu_digest(f) for f in fmus], "parameters": params,
                "step_size": repr(float(step_size)), "stop_time": repr(float(stop_time)), "algorithm": algorithm}
    text = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


@dataclass(frozen=True)
class RunRequest:
    """One car run as plain data (what a Dask task carries).

    Attributes
    ----------
    scenario_name
        The scenario's name (its ``name`` key).
    scenario_text
        Its TOML text (after any rewrite by a sweep key such as ``road.seed``).
    controller
        Controller CLI name.
    fmus
        Absolute paths of the road, vehicle and controller FMU files.
    parameters
        Start values ``(component, name, value)`` as routed by :func:`~cosim.study.spec.route_parameters`.
    step_size, stop_time
        Communication step and stop time [s].
    algorithm
        ``gauss-seidel`` or ``jacobi``.
    key
        :func:`request_key` of the above.
    """

    scenario_name: str
    scenario_text: str
    controller: str
    fmus: tuple[str, str, str]
    parameters: tuple[tuple[str, str, Scalar], ...]
    step_size: float
    stop_time: float
    algorithm: str
    key: str

    @classmethod
    def from_spec(cls, spec: RunSpec) -> RunRequest:
        """The plain form of a checked run specification (computes its key; reads the FMU files once)."""
        fmus = tuple(str(Path(p).resolve()) for p in (spec.fmus.road, spec.fmus.vehicle, spec.fmus.controller))
        params = tuple((c, n, v) for c, values in spec.parameters.items() for n, v in values.items())
        key = request_key(spec.source.text, spec.controller.name, fmus, params, spec.step_size, spec.stop_time,
                          spec.algorithm)
        return cls(spec.scenario_name, spec.source.text, spec.controller.name, fmus, params, spec.step_size,
                   spec.stop_time, spec.algorithm, key)

    def to_spec(self) -> RunSpec:
        """The run specification again, checked by :func:`~cosim.study.spec.make_run_spec`.

        Raises
        ------
        cosim.master.errors.ConfigurationError, plant.params.ParameterError, plant.scenario.ScenarioError
            The request is not a valid run (e.g. a parameter value the vehicle model rejects).
        """
        scenario = parse_scenario(self.scenario_text, source=self.scenario_name)
        source = ScenarioSource(self.scenario_name, scenario, self.scenario_text, None)
        road, vehicle, controller = (Path(p) for p in self.fmus)
        params = {f"{c}.{n}": value_text(v) for c, n, v in self.parameters}
        return make_run_spec(source, self.controller, CarFmus(road, vehicle, controller),
                             step_size=self.step_size, stop_time=self.stop_time, params=params,
                             algorithm=self.algorithm)

    @property
    def label(self) -> str:
        """``scenario/controller`` for messages."""
        return f"{self.scenario_name}/{self.controller}"


def invalid_request_key(source: ScenarioSource, controller: str, fmus: CarFmus, params: Mapping[str, str],
                        step_size: float | None, stop_time: float | None, algorithm: str) -> str:
    """The key of a run whose specification is invalid (so it has no routed parameters)."""
    stop = source.scenario.duration_s if stop_time is None else stop_time
    step = SAMPLE_TIME_S if step_size is None else step_size
    return request_key(source.text, controller, (str(fmus.road), str(fmus.vehicle), str(fmus.controller)),
                       dict(params), step, stop, algorithm)
