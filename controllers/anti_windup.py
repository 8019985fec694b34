"""Model-recovery anti-windup for the ARB path (Teel & Kapoor 1997; Zaccarian & Teel 2011, ch. 5).

A linear design (H-inf, LPV-H-inf) assumes that the ARB force follows its request through the first-order lag
of the design model (thesis 5.2.1).  The vehicle's actuator also saturates at the force limit and slews at most
``arb.force_rate_max`` (plant/vehicle.toml), and the command is rate limited on top
(:class:`controllers.allocation.ArbRateLimit`).  The controller reads the measurements minus ``y_aw``, the
linear car's response to the force the real actuator fails to deliver (limited actuator model minus the design's
linear lag), so its internal model never winds up on a limit.

The C laws (``fmus.native.codegen.mimo``) use the same operations in the same order.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from plant.linear_model import full_car_model
from plant.params import VehicleParams
from plant.signals import MEASUREMENTS


def anti_windup_model(params: VehicleParams, sample_time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model-recovery anti-windup plant (ZOH, exact for the held commands): the linear car driven by the ARB
    force the actuator fails to deliver, read as the 20 MEASUREMENTS.

    Returns
    -------
    (A, B, C)
        x_aw+ = A x_aw + B dF_arb, y_aw = C x_aw (C: 20 x 14, zero rows for defl_rate... a_x, a_y).
    """
    car = full_car_model(params, nominal_damping=True)
    arb = car[list(range(14)), ["F_arb_front", "F_arb_rear"]]
    d = arb.sample(sample_time, method="zoh")
    C = np.zeros((len(MEASUREMENTS), 14))
    C[:14, :] = np.eye(14)
    return d.A, d.B, C


class ArbModelRecovery:
    """The two ARB actuator models and the anti-windup plant they drive.

    Parameters
    ----------
    model
        ``(A, B, C)`` of :func:`anti_windup_model`.
    params
        Vehicle parameters (ARB lag, force and rate limits).
    sample_time
        Controller sample time [s].

    Attributes
    ----------
    f_act
        The ARB forces of the limited actuator model (what the vehicle delivers) [N].
    """

    def __init__(self, model: tuple[np.ndarray, np.ndarray, np.ndarray], params: VehicleParams,
                 sample_time: float) -> None:
        self.A, self.B, self.C = model
        self.sample_time = sample_time
        self.a_lin = math.exp(-sample_time / params.arb_tau)
        self.tau = params.arb_tau
        self.rate_max = params.arb_force_rate_max
        self.f_max = params.arb_force_max
        self.reset()

    def reset(self) -> None:
        """Both actuator models unloaded, the anti-windup plant at rest."""
        self.x = np.zeros(self.A.shape[0])
        self.f_lin = [0.0, 0.0]   # linear actuator model (the design's lag)
        self.f_act = [0.0, 0.0]   # actuator with force and rate limits (the vehicle's)

    def correction(self) -> np.ndarray:
        """``y_aw = C x_aw``: what to subtract from the 20 measurements."""
        return self.C @ self.x

    def advance(self, requested: Sequence[float], commanded: Sequence[float]) -> None:
        """Step the linear model (driven by ``requested``) and the limited one (by ``commanded``) over one
        sample; feed their gap to the anti-windup plant.  The force over the sample is the one at its start (ZOH).
        """
        ts, tau, rmax, fmax = self.sample_time, self.tau, self.rate_max, self.f_max
        gap = [0.0, 0.0]
        for i in range(2):
            gap[i] = self.f_act[i] - self.f_lin[i]
            self.f_lin[i] = requested[i] + (self.f_lin[i] - requested[i]) * self.a_lin
            target = min(max(commanded[i], -fmax), fmax)
            rate = min(max((target - self.f_act[i]) / tau, -rmax), rmax)
            self.f_act[i] += rate * ts
        self.x = self.A @ self.x + self.B @ np.array(gap)
