"""Design and run-time laws of the catalogued controllers (controllers.catalogue): synthesis with its cache,
the run-time law of any controller, the robust-stability grid of a design.

Each design module provides ``DESIGN_VERSION``, ``design_inputs(params, sample_time)``, ``design(params,
sample_time) -> DesignArtifact``, a run-time class, ``linear_closed_loop(artifact, params[, rho])`` and
``summary(artifact)``.
"""
from __future__ import annotations

import importlib
import itertools
from pathlib import Path
from types import ModuleType

import numpy as np

from plant.params import VehicleParams

from .artifact import DesignArtifact, cached_design, inputs_hash, load_artifact
from .base import SAMPLE_TIME_S, Controller
from .catalogue import controller, designed

#: design artifacts shipped with the sources (``cosim synthesize --cache-dir controllers/designs`` writes them);
#: looked up before the user's cache, so a fresh checkout needs no synthesis while the design inputs match
SHIPPED_DESIGNS = Path(__file__).resolve().parent / "designs"


def design_module(name: str) -> ModuleType:
    """Import the design module of a designed controller.

    Raises
    ------
    KeyError
        ``name`` is not a designed controller of the catalogue.
    ImportError
        The module cannot be imported (the message names the module and the cause, e.g. a missing slycot);
        never swallowed, so a broken design is reported, not silently dropped.
    """
    entry = controller(name)
    if entry.kind != "designed":
        raise KeyError(f"'{name}' is not a designed controller (designed: {', '.join(designed())})")
    try:
        return importlib.import_module(entry.module)
    except ImportError as exc:
        raise ImportError(f"design module {entry.module} of controller '{name}' cannot be imported: {exc}") from exc


def make_law(name: str, params: VehicleParams, artifact: DesignArtifact | None = None,
             sample_time: float = SAMPLE_TIME_S, **options) -> Controller:
    """The run-time law of any catalogued controller.

    Parameters
    ----------
    name
        CLI name.
    params
        Vehicle parameters (actuator limits, and the car a baseline is built for).
    artifact
        The design artifact; required for a designed controller, ignored otherwise.
    sample_time
        Sample time [s]; a designed controller runs at the sample time of its artifact.
    options
        Law options (the catalogue's ``fmu_options``, e.g. ``on_off=True``).
    """
    entry = controller(name)
    if entry.kind == "designed":
        if artifact is None:
            raise ValueError(f"controller '{name}' needs its design artifact")
        return make_controller(name, artifact, params)
    cls = getattr(importlib.import_module(entry.module), entry.runtime)
    return cls(params, sample_time, **options)


def synthesize(name: str, params: VehicleParams, cache_dir: str | Path, *,
               sample_time: float = SAMPLE_TIME_S) -> tuple[DesignArtifact, Path, bool]:
    """The controller's design artifact for ``params``, from the cache or freshly synthesised.

    Returns
    -------
    (DesignArtifact, Path, bool)
        Artifact, its file, and whether it came from the cache.
    """
    module = design_module(name)
    inputs = design_inputs(name, params, sample_time)
    shipped = SHIPPED_DESIGNS / f"{name}-{inputs_hash(inputs)}.npz"
    if shipped.is_file():
        return load_artifact(shipped), shipped, True
    return cached_design(name, inputs, lambda: module.design(params, sample_time), cache_dir)


def shipped_design(name: str, params: VehicleParams, *,
                   sample_time: float = SAMPLE_TIME_S) -> DesignArtifact | None:
    """The shipped artifact (``controllers/designs``) of the controller's default design for ``params``, or None
    when none matches its design inputs (then :func:`synthesize` would design it afresh)."""
    path = SHIPPED_DESIGNS / f"{name}-{inputs_hash(design_inputs(name, params, sample_time))}.npz"
    return load_artifact(path) if path.is_file() else None


def design_inputs(name: str, params: VehicleParams, sample_time: float = SAMPLE_TIME_S) -> dict:
    """Everything a controller's design depends on (its cache key)."""
    module = design_module(name)
    return {"controller": name, "design_version": module.DESIGN_VERSION, **module.design_inputs(params, sample_time)}


def make_controller(name: str, artifact: DesignArtifact, params: VehicleParams) -> Controller:
    """The run-time law of a designed controller, at the sample time its artifact was designed for."""
    module = design_module(name)
    return getattr(module, controller(name).runtime)(artifact, params, artifact_sample_time(artifact))


def artifact_sample_time(artifact: DesignArtifact) -> float:
    """The sample time [s] a design artifact was synthesised for (its recorded design inputs)."""
    return float(artifact.info["sample_time"])


def robust_stability_grid(name: str, artifact: DesignArtifact, params: VehicleParams,
                          variation: float = 0.2, points: int = 3) -> list[dict]:
    """Closed-loop stability of the linear car with sprung mass, Ixx and Iyy each varied by +-``variation``.

    Returns one record per grid point: the three factors, ``worst_pole`` — the largest real part of the
    closed-loop poles (continuous loop) or the largest |z| - 1 (discrete loop), so negative means stable — taken
    over the frozen-parameter points the module offers (``frozen_rho_points``, LPV designs) — and ``stable``.
    """
    module = design_module(name)
    factors = np.linspace(1.0 - variation, 1.0 + variation, points)
    rows = []
    for fm, fx, fy in itertools.product(factors, factors, factors):
        p = params.replace(mass=params.mass * fm, ixx=params.ixx * fx, iyy=params.iyy * fy)
        rhos = getattr(module, "frozen_rho_points", lambda a: [None])(artifact)
        worst = -np.inf
        for rho in rhos:
            cl = module.linear_closed_loop(artifact, p) if rho is None else module.linear_closed_loop(artifact, p, rho)
            poles = np.linalg.eigvals(cl.A)
            measure = np.max(np.abs(poles)) - 1.0 if cl.isdtime(strict=True) else np.max(poles.real)
            worst = max(worst, float(measure))
        rows.append({"mass_factor": float(fm), "ixx_factor": float(fx), "iyy_factor": float(fy),
                     "worst_pole": worst, "stable": bool(worst < 0)})
    return rows
