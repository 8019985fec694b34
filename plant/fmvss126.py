"""FMVSS 126 slowly increasing steer test (S7.6) on the evaluation vehicle: the steering angle "A" for 0.3 g.

FMVSS 126 S7.6 drives the car at 80 km/h with the steering wheel turned at 13.5 deg/s until about 0.5 g and takes
``A``, the handwheel angle that gives 0.3 g, from a linear regression of steering angle on lateral acceleration
(NHTSA's procedure fits the data between 0.1 g and 0.375 g); S7.9 then steers the sine with dwell with amplitudes
up to 6.5 A.  Here the test is simulated on the two-track model (:class:`plant.vehicle.EvaluationVehicle`) with
the passive car (nominal dampers, passive anti-roll bars) on a flat road, so every controller gets the same
steering input, as a test lab would determine A once per vehicle.  A is rounded to 0.1 deg (S7.6.2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .params import VehicleParams
from .signals import VEHICLE_INPUTS, VEHICLE_OUTPUTS
from .vehicle import EvaluationVehicle

#: standard gravity [m/s²] (the "g" of FMVSS 126)
STANDARD_GRAVITY = 9.80665
HANDWHEEL_RATE_DEG_S = 13.5      # S7.6.1
REGRESSION_BAND_G = (0.1, 0.375)  # the data the regression line is fitted to
STOP_G = 0.5                      # S7.6.1: "until a lateral acceleration of approximately 0.5 g"


@dataclass(frozen=True)
class SlowlyIncreasingSteer:
    """Result of a simulated slowly increasing steer test.

    Attributes
    ----------
    speed_m_s : float
        Test speed.
    handwheel_a_deg : float
        A: handwheel angle for 0.3 g [deg], rounded to 0.1 deg (S7.6.2).
    road_wheel_a_rad : float
        A at the road wheels (A / steering ratio) [rad]: the ``steer`` signal's unit.
    understeer_gradient_deg_g : float
        Slope of road-wheel angle minus the kinematic L/R term over a_y in the regression band [deg/g].
    steer_rad, a_y_m_s2 : numpy.ndarray
        The recorded test (road-wheel angle and the car's lateral acceleration, 1 ms samples).
    """

    speed_m_s: float
    handwheel_a_deg: float
    road_wheel_a_rad: float
    understeer_gradient_deg_g: float
    steer_rad: np.ndarray
    a_y_m_s2: np.ndarray


def slowly_increasing_steer(params: VehicleParams, speed_m_s: float, *, step_s: float = 1e-3
                            ) -> SlowlyIncreasingSteer:
    """Simulate FMVSS 126 S7.6 on the passive two-track car and return A (cached per parameter set and speed).

    Parameters
    ----------
    params
        Vehicle parameters (steering ratio, tyres, ...).
    speed_m_s
        Constant test speed (S7.6.1: 80 km/h).
    step_s
        Integration and sample step [s].

    Raises
    ------
    ValueError
        The car never reaches 0.375 g within 20 s of steering (too little grip for the test).
    """
    return _sis(params, float(speed_m_s), float(step_s))


@lru_cache(maxsize=16)
def _sis(params: VehicleParams, speed: float, step: float) -> SlowlyIncreasingSteer:
    car = EvaluationVehicle(params, active_arb=False, two_track=True)
    rate = math.radians(HANDWHEEL_RATE_DEG_S) / params.handling_steering_ratio   # road-wheel rate [rad/s]
    u = [params.c_nominal] * 4 + [0.0, 0.0] + [0.0] * 8 + [0.0, 0.0, 0.0, speed]
    i_steer, i_ay = VEHICLE_INPUTS.index("steer"), VEHICLE_OUTPUTS.index("a_y_cg")
    steers, a_ys = [], []
    n_max = int(round(20.0 / step))
    for k in range(1, n_max + 1):
        u[i_steer] = rate * k * step
        car.step(u, step)
        steers.append(u[i_steer])
        a_ys.append(car.outputs(u)[i_ay])
        if a_ys[-1] >= STOP_G * STANDARD_GRAVITY:
            break
    steer, a_y = np.array(steers), np.array(a_ys)
    lo, hi = (g * STANDARD_GRAVITY for g in REGRESSION_BAND_G)
    band = (a_y >= lo) & (a_y <= hi)
    if a_y.max() < hi or band.sum() < 10:
        raise ValueError(f"slowly increasing steer: the car reaches only {a_y.max() / STANDARD_GRAVITY:.2f} g")
    slope, intercept = np.polyfit(a_y[band], steer[band], 1)
    a_road = intercept + slope * 0.3 * STANDARD_GRAVITY
    a_hand = round(math.degrees(a_road) * params.handling_steering_ratio, 1)      # S7.6.2: nearest 0.1 deg
    k_us = math.degrees(slope - params.wheelbase / speed ** 2) * STANDARD_GRAVITY
    return SlowlyIncreasingSteer(speed_m_s=speed, handwheel_a_deg=a_hand,
                                 road_wheel_a_rad=math.radians(a_hand) / params.handling_steering_ratio,
                                 understeer_gradient_deg_g=k_us, steer_rad=steer, a_y_m_s2=a_y)
