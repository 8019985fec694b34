"""In-process closed loop (no FMUs): evaluation vehicle + road + manoeuvre + a controller.

For design work and tests of a control law on its own.  The exchange order is the master's Gauss-Seidel order
(road, vehicle, controller): the commands applied over [t_k, t_k+1] are the controller's answer to the
measurements at t_k, and the road values are those at t_k+1 (zero-order hold), so a run here and a run of the
FMUs through ``cosim`` agree to rounding.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from plant.manoeuvre import Manoeuvre
from plant.params import VehicleParams
from plant.road import RoadGenerator
from plant.scenario import Scenario
from plant.signals import COMMANDS, MEASURED_ACCELERATIONS, MEASUREMENTS, ROAD_OUTPUTS, VEHICLE_OUTPUTS
from plant.vehicle import EvaluationVehicle

from .base import Controller

# the measurements are vehicle outputs (a_x, a_y: the car's a_x_cg, a_y_cg)
_MEAS_FROM_OUTPUTS = [VEHICLE_OUTPUTS.index(MEASURED_ACCELERATIONS.get(n, n)) for n in MEASUREMENTS]
_YAW_RATE = VEHICLE_OUTPUTS.index("yaw_rate")


def simulate_closed_loop(controller: Controller, scenario: Scenario, params: VehicleParams, *,
                         active_arb: bool = True, stop_time: float | None = None,
                         step_size: float = 1e-3) -> np.ndarray:
    """Run a controller on the evaluation vehicle over a scenario.

    Parameters
    ----------
    controller
        Any object with ``reset()`` and ``step(measurements) -> commands``.
    scenario
        The scenario (plant.scenario).
    params
        Vehicle parameters (the car the controller drives may differ from its design model).
    active_arb
        Active ARB actuators (True) or passive torsion bars (False, the passive car).
    stop_time
        Default the scenario's duration.
    step_size
        Communication (and controller sample) step [s].

    Returns
    -------
    numpy.ndarray
        Structured array with ``time``, the vehicle outputs, the commands and the road signals — the same
        columns as ``result.csv``.
    """
    stop = scenario.duration_s if stop_time is None else stop_time
    n = int(round(stop / step_size))
    road = RoadGenerator(scenario, wheelbase_m=params.wheelbase, contact_length_m=params.contact_length,
                         stop_time_s=stop)
    manoeuvre = Manoeuvre.for_vehicle(scenario, params)
    car = EvaluationVehicle(params, active_arb=active_arb, two_track=scenario.two_track)
    controller.reset()
    names = ["time"] + VEHICLE_OUTPUTS + COMMANDS + ROAD_OUTPUTS
    data = np.empty((n + 1, len(names)))
    speed = [scenario.speed_m_s]

    def signals(t: float, yaw_rate: float) -> list[float]:  # road outputs: z (4), v (4), a_x, a_y, steer, speed
        return road.sample(t) + list(manoeuvre.sample(t, yaw_rate)) + speed

    sig = signals(0.0, 0.0)
    y = car.outputs([params.c_nominal] * 4 + [0.0, 0.0] + sig)
    u = controller.step(_measurements(y))
    data[0] = [0.0] + y + u + sig
    for k in range(1, n + 1):
        t = k * step_size
        sig = signals(t, y[_YAW_RATE])
        inputs = list(u) + sig
        car.step(inputs, step_size)
        y = car.outputs(inputs)
        u = controller.step(_measurements(y))
        data[k] = [t] + y + u + sig
    out = np.empty(n + 1, dtype=[(nm, float) for nm in names])
    for i, nm in enumerate(names):
        out[nm] = data[:, i]
    return out


def _measurements(vehicle_outputs: Sequence[float]) -> list[float]:
    """Measurements (plant.signals.MEASUREMENTS) from the vehicle outputs."""
    return [vehicle_outputs[i] for i in _MEAS_FROM_OUTPUTS]
