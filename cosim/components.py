"""The standard car system: which FMUs make it up and how they are wired (road -> vehicle <-> controller).

This is the one place that knows our FMUs by name; the master itself (system, algorithm, execution) runs
any FMI 2.0 co-simulation FMU.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from plant.scenario import parse_scenario
from plant.signals import (COMMANDS, MANOEUVRE, MEASURED_ACCELERATIONS, MEASUREMENTS, ROAD_INPUTS, ROAD_V, ROAD_Z,
                           STATE_NAMES)

from .system import Component, Connection, System


@dataclass(frozen=True)
class ControllerEntry:
    """A controller FMU of the catalogue.

    Attributes
    ----------
    name
        CLI name (``passive``, later ``lqr-ca``, ``hinf-ca``, ``lpv-hinf``, baselines).
    model_identifier
        FMU file stem.
    active_arb
        Whether the vehicle runs with active ARB actuators (True) or passive torsion bars (False).
    description
        One line for ``cosim list``.
    """

    name: str
    model_identifier: str
    active_arb: bool
    description: str


def _catalogue() -> dict[str, ControllerEntry]:
    from controllers.registry import available  # catalogue data only: names, FMU identifiers, descriptions

    entries = [ControllerEntry("passive", "Passive", False,
                               "passive car: nominal damping c0 = (c_min + c_max)/2, passive anti-roll bars")]
    entries += [ControllerEntry(d.name, d.model_identifier, True, d.description) for d in available().values()]
    entries += [  # semi-active baselines (controllers.baselines), each with the roll-feedback active ARB
        ControllerEntry("skyhook", "Skyhook", True,
                        "Skyhook per corner (continuous; two-state with on_off) + roll-feedback active ARB"),
        ControllerEntry("groundhook", "Groundhook", True, "two-state Groundhook per corner + roll-feedback active ARB"),
        ControllerEntry("add", "Add", True, "Acceleration-Driven Damper per corner + roll-feedback active ARB"),
        ControllerEntry("sh-add", "ShAdd", True, "mixed Skyhook-ADD (1-sensor) per corner + roll-feedback active ARB"),
    ]
    return {e.name: e for e in entries}


CONTROLLERS: dict[str, ControllerEntry] = _catalogue()

VEHICLE_FMU = "Vehicle"
ROAD_FMU = "Road"
ALL_FMUS: tuple[str, ...] = (ROAD_FMU, VEHICLE_FMU) + tuple(e.model_identifier for e in CONTROLLERS.values())


def fmu_file(fmu_dir: str | Path, model_identifier: str) -> Path:
    """Path of a built FMU in ``fmu_dir``."""
    return Path(fmu_dir) / f"{model_identifier}.fmu"


def car_system(fmu_dir: str | Path, controller: str, *, scenario_text: str,
               parameters: dict[str, dict[str, object]] | None = None) -> System:
    """Road, vehicle and controller FMUs connected as in the architecture's data path.

    Parameters
    ----------
    fmu_dir
        Folder with the built FMUs.
    controller
        Controller CLI name (a key of :data:`CONTROLLERS`).
    scenario_text
        TOML text of the scenario, given to the road FMU's ``scenario`` parameter.  A steering-driven scenario
        (``drive = "steering"``) switches the vehicle to its two-track model (``two_track = true``).
    parameters
        Extra start values per component name (``road``, ``vehicle``, ``controller``).

    Returns
    -------
    System
    """
    entry = CONTROLLERS[controller]
    parameters = parameters or {}
    two_track = parse_scenario(scenario_text).two_track
    components = [
        Component("road", fmu_file(fmu_dir, ROAD_FMU), {"scenario": scenario_text, **parameters.get("road", {})}),
        Component("vehicle", fmu_file(fmu_dir, VEHICLE_FMU),
                  {"active_arb": entry.active_arb, "two_track": two_track, **parameters.get("vehicle", {})}),
        Component("controller", fmu_file(fmu_dir, entry.model_identifier), dict(parameters.get("controller", {}))),
    ]
    connections = [Connection("road", n, "vehicle", n) for n in ROAD_Z + ROAD_V + MANOEUVRE + ["speed"]]
    # the controller measures the car: its states, deflection velocities and a_x, a_y (vehicle a_x_cg, a_y_cg)
    connections += [Connection("vehicle", MEASURED_ACCELERATIONS.get(n, n), "controller", n) for n in MEASUREMENTS]
    connections += [Connection("controller", n, "vehicle", n) for n in COMMANDS]
    connections += [Connection("vehicle", n, "road", n) for n in ROAD_INPUTS]  # the driver reads the yaw rate
    assert all(n in MEASUREMENTS for n in STATE_NAMES)
    return System(components, connections)
