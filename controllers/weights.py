"""Frequency weights of the thesis's H-infinity designs (2.3), (2.4), (3.31), (5.10)-(5.13), as python-control objects.

The weight *shapes* are the thesis's; the numbers a design picks (bandwidths, bounds, gains) belong to the one
weight set of each controller (see ``controllers/hinf.py`` and ``controllers/lpv.py``), used for all scenarios.
"""
from __future__ import annotations

import dataclasses
import math

import control

from plant.iso2631 import ISO2631_PARAMETERS

# (5.12): upper bound of the road input, the same for the four wheels [m]
ROAD_DISTURBANCE_WEIGHT = 0.05
# (5.13): expected maximum measurement noise
NOISE_ANGLE = 0.01 * math.pi / 180.0  # roll, roll rate, pitch, pitch rate [rad, rad/s]
NOISE_HEAVE = 0.05  # heave and heave rate [m, m/s]
NOISE_WHEEL = 0.01  # wheel positions (and velocities) [m, m/s]


def wk_second_order() -> control.TransferFunction:
    """Second-order approximation of the ISO 2631-1 W_k weighting, thesis (2.3) = (5.11)."""
    return control.tf([86.51, 546.1], [1.0, 82.17, 1892.0])


def wk_third_order() -> control.TransferFunction:
    """Third-order approximation of the ISO 2631-1 W_k weighting, thesis (2.4)."""
    return control.tf([80.03, 980.0, 0.02108], [1.0, 78.92, 2412.0, 5614.0])


def first_order_weight(high_gain: float, low_gain: float, bandwidth_rad_s: float) -> control.TransferFunction:
    """The first-order guideline (3.31): W(s) = (s/M + w_B) / (s + w_B A).

    Parameters
    ----------
    high_gain
        M, the bound of 1/W at high frequency (the thesis suggests ~2).
    low_gain
        A, the bound of 1/W at low frequency (<< 1 to penalise there).
    bandwidth_rad_s
        w_B, the crossover [rad/s].

    Returns
    -------
    control.TransferFunction
        |W(0)| = 1/A, |W(inf)| = 1/M.
    """
    return control.tf([1.0 / high_gain, bandwidth_rad_s], [1.0, bandwidth_rad_s * low_gain])


def control_effort_weight(bandwidth_rad_s: float, scale: float = 1.0) -> control.TransferFunction:
    """The control-effort weight (5.10): W_u(s) = (s + 0.01 w_B) / (s/2 + w_B), divided by ``scale``.

    A high-pass: it lets the controller act below the actuator bandwidth w_B and penalises it above.
    ``scale`` is the signal's nominal size (e.g. the force limit), so the weighted signal is dimensionless.
    """
    return control.tf([1.0 / scale, 0.01 * bandwidth_rad_s / scale], [0.5, bandwidth_rad_s])


def control_effort_weight_low_frequency(bandwidth_rad_s: float, scale: float = 1.0,
                                        low_frequency_factor: float = 0.01) -> control.TransferFunction:
    """(5.10) with an adjustable low-frequency floor: W_u(s) = (s + a w_B) / (s/2 + w_B) / scale.

    ``low_frequency_factor`` = a sets |W_u(0)| = a / scale; (5.10) is a = 0.01.  A larger a penalises slow
    commands, which a semi-active damper cannot deliver (its force follows zdef', which is ~0 in a steady
    manoeuvre).  |W_u(inf)| = 2 / scale as in (5.10).
    """
    return control.tf([1.0 / scale, low_frequency_factor * bandwidth_rad_s / scale], [0.5, bandwidth_rad_s])


# ---------------------------------------------------------------------------------------------------------
# ISO 2631-1 Annex A weightings as design filters (issue 11: ISO comfort as a design objective)
# ---------------------------------------------------------------------------------------------------------
def iso2631_design_filter(name: str, band_limit: bool = False) -> control.StateSpace:
    """ISO 2631-1 weighting W_k or W_e (Annex A) as a state-space design filter.

    The factors are the evaluation's: high-pass H_h (0.4 Hz), a-v transition H_t, upward step H_s (W_k only)
    and, with ``band_limit``, the 100 Hz low-pass H_l.  Without it (the default for design) the filter is the
    exact weighting below ~30 Hz, the band the actuators reach, with two states fewer: W_k 6 states, W_e 4.

    Returns
    -------
    control.StateSpace
        SISO, input the acceleration, output the weighted acceleration (strictly proper without H_l).
    """
    p = dataclasses.asdict(ISO2631_PARAMETERS[name])  # the evaluation's Annex A table (plant.iso2631)
    w = {k: 2.0 * math.pi * v for k, v in p.items() if k.startswith("f") and math.isfinite(v)}
    s = control.tf("s")
    h = s ** 2 / (s ** 2 + w["f1"] / p["q1"] * s + w["f1"] ** 2)
    h = h * (1 + s / w["f3"]) / (1 + s / (p["q4"] * w["f4"]) + (s / w["f4"]) ** 2)
    if "f5" in w:
        h = h * (1 + s / (p["q5"] * w["f5"]) + (s / w["f5"]) ** 2) / (1 + s / (p["q6"] * w["f6"])
                                                                     + (s / w["f6"]) ** 2) * (w["f5"] / w["f6"]) ** 2
    if band_limit:
        h = h * w["f2"] ** 2 / (s ** 2 + w["f2"] / p["q2"] * s + w["f2"] ** 2)
    sys = control.ss(h)
    # balanced realisation: the polynomial form of 6th order is poorly scaled
    return control.balred(sys, sys.nstates, method="truncate") if sys.nstates else sys
