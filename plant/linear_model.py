"""The linear 7-DOF full-car synthesis model, thesis eqs (4.2)-(4.8), and its semi-active form (4.9).

States (thesis order, 4.8): x = [z, z', theta, theta', phi, phi', z_t(fl fr rl rr), z_t'(fl fr rl rr)],
deviations from static equilibrium.  Inputs u_a = [F_damp fl fr rl rr, F_ARB,f, F_ARB,r] (4.8),
unmeasured disturbances w_um = [z_r fl..rr, z_r' fl..rr], measured disturbances w_m = [a_x, a_y].

Sign convention.  The thesis writes the suspension force as F_s = k (z_p - z_t) - F_act (4.5) with
F_act = c (z_p' - z_t') (4.7); together with M z'' = -sum F_s (4.3a) that would make a passive damper
*inject* energy.  We use F_s = k (z_p - z_t) + F_act, the sign for which F_damp = c * zdef' with c >= 0 is
dissipative, as (2.1) and the semi-active constraint (5.1) require.  F_s > 0 pulls body and wheel together.
The ARB force of an axle enters left with +, right with - (4.6).
"""
from __future__ import annotations

import control
import numpy as np

from .params import VehicleParams
from .signals import CORNERS, STATE_NAMES, per_corner

INPUT_NAMES: list[str] = per_corner("F_damp") + ["F_arb_front", "F_arb_rear"]
DISTURBANCE_NAMES: list[str] = per_corner("road_z") + per_corner("road_v")
MEASURED_DISTURBANCE_NAMES: list[str] = ["a_x", "a_y"]
OUTPUT_NAMES: list[str] = STATE_NAMES + ["heave_acc", "roll_acc", "pitch_acc"] + per_corner("defl_rate")


def corner_matrix(p: VehicleParams) -> np.ndarray:
    """T (4x3) with [z_p] = T [z, theta, phi], the linearised kinematics (4.2a-d)."""
    return np.array([[1.0, b, a] for a, b in zip(p.corner_x, p.corner_y)])


def _deflection_maps(p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Matrices D, V (4x14) with defl = D x and defl' = V x (zdef,p = z_p - z_t,p)."""
    T = corner_matrix(p)
    D = np.zeros((4, 14))
    V = np.zeros((4, 14))
    D[:, [0, 2, 4]] = T
    V[:, [1, 3, 5]] = T
    D[:, 6:10] = -np.eye(4)
    V[:, 10:14] = -np.eye(4)
    return D, V


def deflection_rate_matrix(p: VehicleParams) -> np.ndarray:
    """C_def (4x14): the deflection velocities zdef,p' = z_p' - z_t,p' (5.2.2) as a function of the state."""
    return _deflection_maps(p)[1]


def _force_to_accelerations(p: VehicleParams) -> np.ndarray:
    """G (14x4): state derivative caused by a suspension force F_s,p (pulling body and wheel together)."""
    T = corner_matrix(p)
    G = np.zeros((14, 4))
    # (4.3a-c): M z'' = -sum F_s, Ixx theta'' = -sum b_p F_s,p, Iyy phi'' = -sum a_p F_s,p
    G[1, :] = -T[:, 0] / p.mass
    G[3, :] = -T[:, 1] / p.ixx
    G[5, :] = -T[:, 2] / p.iyy
    # (4.3d-g): m_t z_t'' = F_s - F_t
    G[10:14, :] = np.diag([1.0 / m for m in p.m_t])
    return G


def _matrices(p: VehicleParams, nominal_damping: bool, passive_arb: bool):
    D, V = _deflection_maps(p)
    G = _force_to_accelerations(p)
    A = np.zeros((14, 14))
    A[[0, 2, 4], [1, 3, 5]] = 1.0
    A[6:10, 10:14] = np.eye(4)
    # springs (4.5): F_s += k_p zdef,p
    A += G @ np.diag(p.k_s) @ D
    if nominal_damping:  # (5.4): F_semi = (c^0 + c_u) zdef', the c^0 part belongs to A
        A += G @ (p.c_nominal * V)
    # arb side matrix S (4x2) from (4.6)
    S = np.zeros((4, 2))
    S[[0, 1], 0] = [1.0, -1.0]
    S[[2, 3], 1] = [1.0, -1.0]
    if passive_arb:  # torsion bar: F_arb,axle = k_arb (zdef,l - zdef,r)
        A += G @ S @ np.diag(p.k_arb) @ S.T @ D
    # tyres (4.4): F_t = k_t (z_t - z_r) + c_t (z_t' - z_r')
    Mt = np.diag([1.0 / m for m in p.m_t])
    A[10:14, 6:10] += -p.k_t * Mt
    A[10:14, 10:14] += -p.c_t * Mt
    B = G @ np.hstack([np.eye(4), S])
    B_um = np.zeros((14, 8))
    B_um[10:14, 0:4] = p.k_t * Mt
    B_um[10:14, 4:8] = p.c_t * Mt
    B_m = np.zeros((14, 2))
    B_m[5, 0] = -p.mass * p.h_roll / p.iyy  # (4.3c): - M h a_x
    B_m[3, 1] = p.mass * p.h_roll / p.ixx  # (4.3b): + M h a_y
    return A, B, B_um, B_m, V


def full_car_model(
    p: VehicleParams, *, nominal_damping: bool = True, passive_arb: bool = False
) -> control.StateSpace:
    """Linear 7-DOF full car (4.8) as a named ``control.StateSpace``.

    Parameters
    ----------
    p
        Vehicle parameters.
    nominal_damping
        Include the nominal damping c^0 zdef' of (5.4) in A, so that the damper inputs are the
        deviation c_u zdef' from nominal (the thesis's synthesis form).  With False, F_damp is the
        whole damper force (the pure active-damper model).
    passive_arb
        Add the passive torsion bars to A (the passive car); the ARB inputs then act in addition.

    Returns
    -------
    control.StateSpace
        Inputs ``F_damp_* , F_arb_front, F_arb_rear, road_z_*, road_v_*, a_x, a_y``; outputs the 14
        states, ``heave_acc, roll_acc, pitch_acc`` and ``defl_rate_*``.
    """
    A, B, B_um, B_m, V = _matrices(p, nominal_damping, passive_arb)
    Bfull = np.hstack([B, B_um, B_m])
    # outputs: states, body accelerations (rows 1, 3, 5 of the derivative), deflection velocities
    C = np.vstack([np.eye(14), A[[1, 3, 5], :], V])
    Dm = np.zeros((C.shape[0], Bfull.shape[1]))
    Dm[14:17, :] = Bfull[[1, 3, 5], :]
    return control.ss(
        A, Bfull, C, Dm,
        inputs=INPUT_NAMES + DISTURBANCE_NAMES + MEASURED_DISTURBANCE_NAMES,
        outputs=OUTPUT_NAMES, states=STATE_NAMES, name="full_car",
    )


def passive_car_model(p: VehicleParams) -> control.StateSpace:
    """The passive car: nominal dampers c^0 and passive ARBs, road and a_x, a_y inputs only."""
    sys = full_car_model(p, nominal_damping=True, passive_arb=True)
    return sys[:, DISTURBANCE_NAMES + MEASURED_DISTURBANCE_NAMES]


def semi_active_input_matrix(p: VehicleParams, x: np.ndarray, *, nominal_damping: bool = True) -> np.ndarray:
    """B(x) of the semi-active form (4.9): x' = A x + B(x) u_s + B_um w_um + B_m w_m.

    u_s = [c_fl, c_fr, c_rl, c_rr, F_ARB,f, F_ARB,r]: the damper columns of B are scaled by the
    deflection velocity, F_semi,p = c_p zdef,p' (2.1).  With ``nominal_damping`` the coefficients are
    the deviations c_u from c^0 (5.4), matching :func:`full_car_model`'s A.

    Parameters
    ----------
    p
        Vehicle parameters.
    x
        State (14,).
    nominal_damping
        Whether A contains the nominal damping (then u_s holds c_u = c - c^0).

    Returns
    -------
    numpy.ndarray
        B(x), shape (14, 6).
    """
    _, B, _, _, V = _matrices(p, nominal_damping, passive_arb=False)
    zdef_rate = V @ np.asarray(x, dtype=float)
    Bx = B.copy()
    Bx[:, :4] = B[:, :4] * zdef_rate[np.newaxis, :]
    return Bx


def semi_active_model(p: VehicleParams, *, nominal_damping: bool = True):
    """Return the pieces (A, B(x) callable, B_um, B_m) of the semi-active model (4.9)."""
    A, _, B_um, B_m, _ = _matrices(p, nominal_damping, passive_arb=False)
    return A, (lambda x: semi_active_input_matrix(p, x, nominal_damping=nominal_damping)), B_um, B_m


__all__ = [
    "CORNERS", "INPUT_NAMES", "DISTURBANCE_NAMES", "MEASURED_DISTURBANCE_NAMES", "OUTPUT_NAMES",
    "corner_matrix", "deflection_rate_matrix", "full_car_model", "passive_car_model",
    "semi_active_input_matrix", "semi_active_model",
]
