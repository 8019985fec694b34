"""The one list of signal names (and their units) shared by the vehicle, the road, the controllers, the FMUs,
the recorder and the metrics.

Corner suffixes follow the thesis order (4.8): front-left, front-right, rear-left, rear-right.
All values are SI (m, m/s, m/s^2, rad, rad/s, rad/s^2, N, N*s/m); names carry a unit only where it is
not an SI base unit.

Sign conventions (thesis 4.1): heave ``z`` up, roll ``theta`` positive when the left side rises,
pitch ``phi`` positive nose down; a_y positive to the left (ISO 8855), a_x positive forward.
Suspension deflection ``defl_p = z_p - z_t,p`` (positive in extension) relative to static equilibrium.
"""
from __future__ import annotations

CORNERS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
AXLES: tuple[str, ...] = ("front", "rear")


def per_corner(prefix: str) -> list[str]:
    """Return ``[prefix_fl, prefix_fr, prefix_rl, prefix_rr]``."""
    return [f"{prefix}_{c}" for c in CORNERS]


# --- the 14 states of the synthesis model, thesis order (4.8) -------------------------------------
STATE_NAMES: list[str] = (
    ["heave", "heave_rate", "roll", "roll_rate", "pitch", "pitch_rate"]
    + per_corner("wheel_z")
    + per_corner("wheel_v")
)

# --- road / manoeuvre signals (outputs of the road FMU, inputs of the vehicle) ---------------------
# a_x, a_y: the prescribed accelerations (thesis 7-DOF mode); steer: road-wheel angle [rad], positive left
# (drives the two-track mode); speed: the scenario's constant forward speed [m/s].
ROAD_Z: list[str] = per_corner("road_z")
ROAD_V: list[str] = per_corner("road_v")
MANOEUVRE: list[str] = ["a_x", "a_y", "steer"]
ROAD_OUTPUTS: list[str] = ROAD_Z + ROAD_V + MANOEUVRE + ["speed"]
# the driver's feedback (closed-loop steering of a turn): the car's yaw rate
ROAD_INPUTS: list[str] = ["yaw_rate"]

# --- actuator commands (outputs of every controller, inputs of the vehicle) -----------------------
DAMPER_COMMANDS: list[str] = per_corner("c_cmd")
ARB_COMMANDS: list[str] = ["arb_cmd_front", "arb_cmd_rear"]
COMMANDS: list[str] = DAMPER_COMMANDS + ARB_COMMANDS

# --- vehicle inputs --------------------------------------------------------------------------------
VEHICLE_INPUTS: list[str] = COMMANDS + ROAD_Z + ROAD_V + ["a_x", "a_y", "steer", "speed"]

# --- vehicle outputs (what is recorded and what metrics read) -------------------------------------
BODY_OUTPUTS: list[str] = [
    "heave", "heave_rate", "heave_acc",
    "roll", "roll_rate", "roll_acc",
    "pitch", "pitch_rate", "pitch_acc",
]
# handling (two-track mode; in the prescribed-a_y mode a_x_cg, a_y_cg equal the inputs and the rest is zero):
# acceleration of the centre of gravity in vehicle axes, yaw rate, side-slip angle beta = atan(v_y / v_x) [rad],
# heading yaw [rad], lateral position of the CG in the road frame [m], lateral tyre force and slip angle per wheel
HANDLING_OUTPUTS: list[str] = (
    ["a_x_cg", "a_y_cg", "yaw_rate", "side_slip", "yaw", "lateral_position"]
    + per_corner("tire_fy")
    + per_corner("slip_angle")
)
VEHICLE_OUTPUTS: list[str] = (
    BODY_OUTPUTS
    + per_corner("wheel_z")
    + per_corner("wheel_v")
    + per_corner("defl")
    + per_corner("defl_rate")
    + per_corner("damper_c")
    + per_corner("damper_f")
    + ["arb_f_front", "arb_f_rear"]
    + per_corner("tire_f")
    + HANDLING_OUTPUTS
)

# --- controller measurements: the 14 states, the deflection velocities, a_x and a_y (thesis 1.4) ---
# a_x, a_y are measured on the car: the vehicle's a_x_cg, a_y_cg (MEASURED_ACCELERATIONS)
MEASURED_ACCELERATIONS: dict[str, str] = {"a_x": "a_x_cg", "a_y": "a_y_cg"}
MEASUREMENTS: list[str] = STATE_NAMES + per_corner("defl_rate") + ["a_x", "a_y"]

# --- units of every signal (FMI notation; the FMUs declare them in their modelDescription) -----------
SIGNAL_UNITS: dict[str, str] = {
    **{n: "m" for n in ["heave", "lateral_position"] + ROAD_Z + per_corner("wheel_z") + per_corner("defl")},
    **{n: "m/s" for n in ["heave_rate", "speed"] + ROAD_V + per_corner("wheel_v") + per_corner("defl_rate")},
    **{n: "m/s2" for n in ["heave_acc", "a_x", "a_y", "a_x_cg", "a_y_cg"]},
    **{n: "rad" for n in ["roll", "pitch", "steer", "side_slip", "yaw"] + per_corner("slip_angle")},
    **{n: "rad/s" for n in ["roll_rate", "pitch_rate", "yaw_rate"]},
    **{n: "rad/s2" for n in ["roll_acc", "pitch_acc"]},
    **{n: "N.s/m" for n in DAMPER_COMMANDS + per_corner("damper_c")},
    **{n: "N" for n in ARB_COMMANDS + ["arb_f_front", "arb_f_rear"] + per_corner("damper_f") + per_corner("tire_f")
       + per_corner("tire_fy")},
}
