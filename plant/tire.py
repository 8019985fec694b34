"""Lateral tyre force: the Magic Formula (Pacejka) with load sensitivity, for the two-track handling model.

Pure side slip, no camber, no combined slip (the car runs at constant speed), steady state (no relaxation
length: at 80-90 km/h the tyre's lag, ~0.5 m / 22 m/s = 23 ms, is well below the manoeuvres' time scales)::

    dfz = (F_z - F_z0) / F_z0
    D   = lambda_mu mu (1 + p_Dy2 dfz) F_z                    peak force, friction falls with load
    K   = lambda_Ky p_Ky1 F_z0 sin(2 atan(F_z / (p_Ky2 F_z0)))   cornering stiffness, degressive in load
    B   = K / (C D)
    F_y = D sin(C atan(B alpha - E (B alpha - atan(B alpha))))

(Pacejka 2012, *Tire and Vehicle Dynamics*, 3rd ed., eqs. (4.E19)-(4.E30), with the camber, shift and most
scaling terms dropped.)  The load sensitivity is what makes lateral load transfer cost axle grip: two tyres with
loads F_z0 +- dF give less total force than two at F_z0, and more so the larger dF — so ARB forces, which move load
between the left and right wheel of an axle, shift the grip balance between the axles.  ``F_z <= 0`` (a lifted
wheel) gives no force.

The normal loads come from the vertical model (:class:`plant.vehicle.EvaluationVehicle`): suspension and tyre
deflection, so damper and ARB forces change the grip.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .params import VehicleParams


@dataclass(frozen=True)
class MagicFormulaTire:
    """Magic Formula lateral tyre (module docstring); all attributes are the formula's coefficients.

    Attributes
    ----------
    fz0 : float
        Nominal load F_z0 [N].
    mu : float
        Peak friction at the nominal load (p_Dy1 x road scaling) [-].
    mu_load_sensitivity : float
        p_Dy2 [-] (negative: friction falls with load).
    cornering_stiffness_factor : float
        p_Ky1 [1/rad]: peak K_y / F_z0.
    cornering_stiffness_load : float
        p_Ky2 [-]: load of the K_y peak / F_z0.
    shape_factor, curvature_factor : float
        C_y and E_y (E_y <= 1).
    stiffness_scale : float
        lambda_Ky, a scaling factor on K_y (default 1).
    friction_scale : float
        lambda_mu_y, a scaling factor on the friction (default 1).
    """

    fz0: float
    mu: float
    mu_load_sensitivity: float
    cornering_stiffness_factor: float
    cornering_stiffness_load: float
    shape_factor: float
    curvature_factor: float
    stiffness_scale: float = 1.0
    friction_scale: float = 1.0

    @classmethod
    def axle_tires(cls, p: VehicleParams) -> tuple["MagicFormulaTire", "MagicFormulaTire"]:
        """The front and rear tyres of a vehicle parameter set (the front with its lambda_Ky)."""
        rear = cls(fz0=p.handling_tire_fz0, mu=p.handling_mu, mu_load_sensitivity=p.handling_tire_mu_load_sensitivity,
                   cornering_stiffness_factor=p.handling_tire_cornering_stiffness_factor,
                   cornering_stiffness_load=p.handling_tire_cornering_stiffness_load,
                   shape_factor=p.handling_tire_shape_factor, curvature_factor=p.handling_tire_curvature_factor)
        front = cls(**{**rear.__dict__, "stiffness_scale": p.handling_front_cornering_stiffness_scale,
                       "friction_scale": p.handling_front_friction_scale})
        return front, rear

    def cornering_stiffness(self, fz: float) -> float:
        """K_y = dF_y/d alpha at alpha = 0 [N/rad] for normal load ``fz`` (0 for fz <= 0)."""
        if fz <= 0.0:
            return 0.0
        return self.stiffness_scale * self.cornering_stiffness_factor * self.fz0 * math.sin(
            2.0 * math.atan(fz / (self.cornering_stiffness_load * self.fz0)))

    def peak_force(self, fz: float) -> float:
        """D = mu (1 + p_Dy2 dfz) F_z [N]: the largest lateral force at load ``fz``."""
        if fz <= 0.0:
            return 0.0
        return self.friction_scale * self.mu * (1.0 + self.mu_load_sensitivity * (fz - self.fz0) / self.fz0) * fz

    def lateral_force(self, slip_angle: float, fz: float) -> float:
        """F_y [N] at slip angle ``slip_angle`` [rad] (positive slip, positive force) and normal load ``fz`` [N]."""
        if fz <= 0.0:
            return 0.0
        c, e = self.shape_factor, self.curvature_factor
        d = self.friction_scale * self.mu * (1.0 + self.mu_load_sensitivity * (fz - self.fz0) / self.fz0) * fz
        k = self.stiffness_scale * self.cornering_stiffness_factor * self.fz0 * math.sin(
            2.0 * math.atan(fz / (self.cornering_stiffness_load * self.fz0)))
        bx = k / (c * d) * slip_angle
        return d * math.sin(c * math.atan(bx - e * (bx - math.atan(bx))))
