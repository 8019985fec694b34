"""The standard car system: which FMUs make it up and how they are wired (road -> vehicle <-> controller).

This is the one place that wires our FMUs; the master itself (system, algorithm, execution) runs any FMI 2.0
co-simulation FMU.  The controllers and their FMU names come from the catalogue (controllers.catalogue).
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

from controllers.catalogue import CONTROLLERS
from controllers.catalogue import controller as catalogue_entry
from cosim.master.system import Component, Connection, System
from plant.scenario import parse_scenario
from plant.signals import (
    COMMANDS,
    MANOEUVRE,
    MEASURED_ACCELERATIONS,
    MEASUREMENTS,
    ROAD_INPUTS,
    ROAD_V,
    ROAD_Z,
    STATE_NAMES,
)

VEHICLE_FMU = "Vehicle"
ROAD_FMU = "Road"
#: the model identifiers of every FMU of the car study: road, vehicle and each catalogued controller
ALL_FMUS: tuple[str, ...] = (ROAD_FMU, VEHICLE_FMU) + tuple(e.model_identifier for e in CONTROLLERS.values())


def fmu_file(fmu_dir: str | Path, model_identifier: str) -> Path:
    """Path of a built FMU in ``fmu_dir``."""
    return Path(fmu_dir) / f"{model_identifier}.fmu"


def fmu_kind(path: Path) -> str:
    """``pythonfmu`` for an FMU made with pythonfmu (it has ``resources/slavemodule.txt``), else ``native``."""
    try:
        with zipfile.ZipFile(path) as zf:
            return "pythonfmu" if "resources/slavemodule.txt" in zf.namelist() else "native"
    except (OSError, zipfile.BadZipFile):
        return "unknown"


@dataclass(frozen=True)
class CarFmus:
    """The FMU files of one car system: road, vehicle and controller, and which kind each is."""

    road: Path
    vehicle: Path
    controller: Path

    @classmethod
    def in_folder(cls, fmu_dir: str | Path, controller: str, *, controller_dir: str | Path | None = None) -> CarFmus:
        """The FMUs of ``controller``'s car in ``fmu_dir`` (the controller's from ``controller_dir`` if given)."""
        ident = catalogue_entry(controller).model_identifier
        return cls(fmu_file(fmu_dir, ROAD_FMU), fmu_file(fmu_dir, VEHICLE_FMU),
                   fmu_file(controller_dir if controller_dir is not None else fmu_dir, ident))

    def kinds(self) -> dict[str, str]:
        """The kind of each FMU (``native`` or ``pythonfmu``), by component name."""
        return {"road": fmu_kind(self.road), "vehicle": fmu_kind(self.vehicle), "controller": fmu_kind(self.controller)}

    def missing(self) -> list[Path]:
        """The files that do not exist."""
        return [p for p in (self.road, self.vehicle, self.controller) if not p.is_file()]


def car_system(fmus: CarFmus | str | Path, controller: str, *, scenario_text: str, two_track: bool | None = None,
               parameters: dict[str, dict[str, object]] | None = None) -> System:
    """Road, vehicle and controller FMUs connected as in the architecture's data path.

    Parameters
    ----------
    fmus
        The three FMU files, or a folder holding them under their catalogue names.
    controller
        Controller CLI name (a key of :data:`controllers.catalogue.CONTROLLERS`).
    scenario_text
        TOML text of the scenario, given to the road FMU's ``scenario`` parameter.
    two_track
        Run the vehicle's two-track model (a steering-driven scenario, ``drive = "steering"``); default: read
        from ``scenario_text``.
    parameters
        Extra start values per component name (``road``, ``vehicle``, ``controller``).

    Returns
    -------
    System
    """
    entry = catalogue_entry(controller)
    if not isinstance(fmus, CarFmus):
        fmus = CarFmus.in_folder(fmus, controller)
    parameters = parameters or {}
    if two_track is None:
        two_track = parse_scenario(scenario_text).two_track
    components = [
        Component("road", fmus.road, {"scenario": scenario_text, **parameters.get("road", {})}),
        Component("vehicle", fmus.vehicle,
                  {"active_arb": entry.active_arb, "two_track": two_track, **parameters.get("vehicle", {})}),
        Component("controller", fmus.controller, dict(parameters.get("controller", {}))),
    ]
    connections = [Connection("road", n, "vehicle", n) for n in ROAD_Z + ROAD_V + MANOEUVRE + ["speed"]]
    # the controller measures the car: its states, deflection velocities and a_x, a_y (vehicle a_x_cg, a_y_cg)
    connections += [Connection("vehicle", MEASURED_ACCELERATIONS.get(n, n), "controller", n) for n in MEASUREMENTS]
    connections += [Connection("controller", n, "vehicle", n) for n in COMMANDS]
    connections += [Connection("vehicle", n, "road", n) for n in ROAD_INPUTS]  # the driver reads the yaw rate
    assert all(n in MEASUREMENTS for n in STATE_NAMES)
    return System(components, connections)
