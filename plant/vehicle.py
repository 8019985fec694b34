"""The nonlinear evaluation vehicle: what every result is measured on (our stand-in for CarMaker).

It is the full car of thesis ch. 4 without the small-angle simplification, plus what a real car has and the
synthesis model lacks:

* full kinematics (4.1) with sin/cos of roll and pitch;
* gravity and static preloads: springs carry the static corner loads, tyres the corner plus unsprung
  weight, so the state x = 0 (all deviations from static equilibrium zero) is an exact equilibrium and
  every run starts there, with no settling transient;
* tyre lift-off: the tyre normal load is max(0, N_static - k_t (z_t - z_r) - c_t (z_t' - z_r')) — a tyre
  pushes, never pulls;
* progressive bump and rebound stops (:func:`plant.actuators.bump_stop_force`);
* semi-active dampers: first-order command lag with hard [c_min, c_max] saturation, F = c zdef', so the
  semi-active constraint (5.1) holds by construction;
* anti-roll bars: passive torsion bars (passive car) or active actuators with first-order dynamics,
  force and rate limits (controlled car).

Integration: classical RK4 at a fixed internal step h <= ``max_step`` (default 1 ms; a communication step
dt is split into ceil(dt / max_step) equal internal steps), inputs held constant over the communication
step (zero-order hold).  The damper and ARB states are clipped to their limits after every internal step.

Lateral modes:

* prescribed (``two_track=False``, the thesis's 7-DOF model): a_x and a_y are inputs and act only as the inertial
  roll and pitch moments M h a_y and -M h a_x (4.3b, 4.3c);
* two-track (``two_track=True``): lateral and yaw dynamics at constant forward speed ``speed`` driven by the
  road-wheel steering angle ``steer`` (front wheels), with a Magic Formula tyre (:mod:`plant.tire`) at each wheel
  whose normal load is that wheel's tyre force of the vertical model — so damper and ARB forces change the grip,
  and a lifted wheel has none.  a_y is then an output: a_y,cg = sum F_y / m_total drives the roll moment M h a_y,cg,
  and the lateral tyre forces also act through the roll centres as jacking forces F_y h_rc / y_p between body and
  wheel (geometric load transfer; their roll moment is already the part of the lateral force's moment that M h
  a_y leaves out, so they enter heave, pitch and the wheels only).  a_x stays prescribed (constant speed).

State layout (24): the 14 states of (4.8) in thesis order, then the four actual damper coefficients, the two
active-ARB forces (unused, zero, in passive mode), then v_y (lateral velocity of the CG in vehicle axes), yaw rate
r, heading psi and the CG's lateral position Y in the road frame (zero in the prescribed mode).
"""
from __future__ import annotations

import math
from typing import Sequence

from .actuators import (
    arb_force_rate,
    bump_stop_force,
    clip,
    damper_coefficient_rate,
    damper_force,
    passive_arb_force,
)
from .params import VehicleParams
from .signals import HANDLING_OUTPUTS, VEHICLE_INPUTS, VEHICLE_OUTPUTS
from .tire import MagicFormulaTire

N_BODY_STATES = 14
N_STATES = 24
_X_VY, _X_R, _X_PSI, _X_Y = 20, 21, 22, 23
# indices into the input vector (plant.signals.VEHICLE_INPUTS)
_I_CCMD = 0
_I_ARBCMD = 4
_I_ROADZ = 6
_I_ROADV = 10
_I_AX = 14
_I_AY = 15
_I_STEER = 16
_I_SPEED = 17
assert VEHICLE_INPUTS[_I_AX:_I_SPEED + 1] == ["a_x", "a_y", "steer", "speed"]
#: below this forward speed [m/s] the two-track model holds its lateral states (slip angles are undefined at rest)
MIN_TWO_TRACK_SPEED = 1.0
_SIDE = (1.0, -1.0, 1.0, -1.0)  # (4.6): an axle's ARB force enters left with +, right with -


class EvaluationVehicle:
    """Nonlinear 7-DOF vehicle with actuators, integrated with fixed-step RK4.

    Parameters
    ----------
    params
        Vehicle parameters.
    active_arb
        False: passive torsion bars (the passive car).  True: the bars are replaced by the active
        actuators, commanded by ``arb_cmd_front``/``arb_cmd_rear``.
    max_step
        Largest internal integration step [s].
    two_track
        False: prescribed a_x, a_y (thesis 7-DOF).  True: steering-driven two-track lateral/yaw model with Magic
        Formula tyres (module docstring).
    """

    def __init__(self, params: VehicleParams, *, active_arb: bool = False, max_step: float = 1e-3,
                 two_track: bool = False) -> None:
        if max_step <= 0:
            raise ValueError("max_step must be positive")
        self.params = params
        self.active_arb = active_arb
        self.two_track = two_track
        front, rear = MagicFormulaTire.axle_tires(params)
        self.tires = (front, front, rear, rear)
        self._x_pos = tuple(-a for a in params.corner_x)  # longitudinal wheel positions, forward positive
        h_rc = (params.handling_roll_centre_height_front, params.handling_roll_centre_height_front,
                params.handling_roll_centre_height_rear, params.handling_roll_centre_height_rear)
        self._jack = tuple(h / y for h, y in zip(h_rc, params.corner_y))  # jacking lever h_rc / y_p
        self.max_step = max_step
        p = params
        self._a = p.corner_x
        self._b = p.corner_y
        self._k = p.k_s
        self._mt = p.m_t
        self._w_spring = p.static_spring_loads
        self._n_static = p.static_tire_loads
        self._arb_f_max = p.arb_force_max
        self._m_total = p.total_mass
        self._i_z = p.handling_yaw_inertia
        # parameters read on every right-hand-side call, unpacked once (derived ones computed once)
        self._constants = (p.damper_c_min, p.damper_c_max, p.damper_tau, p.bump_gap_compression,
                           p.bump_gap_rebound, p.bump_k_linear, p.bump_k_cubic, p.k_t, p.c_t, p.g, p.mass,
                           p.ixx, p.iyy, p.arb_force_max, p.arb_tau, p.arb_force_rate_max, p.k_arb_front,
                           p.k_arb_rear)
        self.state: list[float] = []
        self.reset()

    # ------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Put the car at static equilibrium: all deviations zero, dampers at nominal c^0, ARB force 0."""
        self.state = [0.0] * N_BODY_STATES + [self.params.c_nominal] * 4 + [0.0] * 6

    def body_loads(self, a_x: float, a_y: float) -> tuple[float, float]:
        """Roll and pitch moments of the inertial loads, + M h a_y (4.3b) and - M h a_x (4.3c)."""
        mh = self.params.mass * self.params.h_roll
        return mh * a_y, -mh * a_x

    def lateral_forces(self, x: Sequence[float], u: Sequence[float], normal_loads: Sequence[float]
                       ) -> tuple[list[float], list[float], list[float], float, float]:
        """Two-track tyre forces at state ``x``: per wheel slip angle, F_y (wheel axes) and F_y in vehicle axes,
        and the resulting lateral force and yaw moment about the CG.

        Slip angle alpha_p = delta_p - atan2(v_y + x_p r, v_x - y_p r) (front wheels steered by ``steer``, ISO 8855
        signs: positive slip, force to the left); F_y from the Magic Formula at the wheel's normal load.
        """
        v_x, steer = u[_I_SPEED], u[_I_STEER]
        v_y, r = x[_X_VY], x[_X_R]
        alpha = [0.0] * 4
        f_wheel = [0.0] * 4
        f_lat = [0.0] * 4
        if v_x < MIN_TWO_TRACK_SPEED:
            return alpha, f_wheel, f_lat, 0.0, 0.0
        c_d, s_d = math.cos(steer), math.sin(steer)
        f_y_total = 0.0
        m_z = 0.0
        xs, ys = self._x_pos, self._b
        for i in range(4):
            delta = steer if i < 2 else 0.0
            a = delta - math.atan2(v_y + xs[i] * r, v_x - ys[i] * r)
            f = self.tires[i].lateral_force(a, normal_loads[i])
            if i < 2:   # wheel axes -> vehicle axes
                fy, fx = f * c_d, -f * s_d
            else:
                fy, fx = f, 0.0
            alpha[i], f_wheel[i], f_lat[i] = a, f, fy
            f_y_total += fy
            m_z += xs[i] * fy - ys[i] * fx
        return alpha, f_wheel, f_lat, f_y_total, m_z

    def evaluate(self, x: Sequence[float], u: Sequence[float], *,
                 detail: bool = True) -> tuple[list[float], dict | None]:
        """Right-hand side and the corner quantities at state ``x`` and inputs ``u``.

        Parameters
        ----------
        x
            State (20,), layout in the module docstring.
        u
            Inputs in the order of :data:`plant.signals.VEHICLE_INPUTS`.
        detail
            Also return the corner quantities (False on the integrator's hot path).

        Returns
        -------
        (list[float], dict or None)
            dx/dt (20,) and, with ``detail``, a dict with per-corner lists ``defl, defl_rate, damper_c,
            damper_f, tire_f`` and ``arb_f`` (front, rear).
        """
        (c_min, c_max, tau_d, gap_c, gap_r, k1, k3, k_t, c_t, g, mass, ixx, iyy, f_max, tau_a,
         rate_max, k_arb_f, k_arb_r) = self._constants
        a, b, k, mt, w_spring, n_static = self._a, self._b, self._k, self._mt, self._w_spring, self._n_static
        zd, th, thd, ph, phd = x[1], x[2], x[3], x[4], x[5]
        s_th, c_th = math.sin(th), math.cos(th)
        s_ph, c_ph = math.sin(ph), math.cos(ph)
        # (4.1): corner positions and velocities with the full kinematics
        z_body = x[0]
        defl = [z_body + a[i] * s_ph + b[i] * s_th - x[6 + i] for i in range(4)]
        defl_rate = [zd + a[i] * phd * c_ph + b[i] * thd * c_th - x[10 + i] for i in range(4)]
        if self.active_arb:
            arb = [clip(x[18], -f_max, f_max), clip(x[19], -f_max, f_max)]
        else:
            arb = [passive_arb_force(k_arb_f, defl[0], defl[1]), passive_arb_force(k_arb_r, defl[2], defl[3])]

        dx = [0.0] * N_STATES
        damper_c = [0.0] * 4
        damper_f = [0.0] * 4
        # tyre normal loads (4.4) with lift-off: a tyre pushes, never pulls
        tire_f = [max(0.0, n_static[i] - k_t * (x[6 + i] - u[_I_ROADZ + i]) - c_t * (x[10 + i] - u[_I_ROADV + i]))
                  for i in range(4)]
        if self.two_track:
            lateral = self.lateral_forces(x, u, tire_f)
            f_lat = lateral[2]
            a_y = lateral[3] / self._m_total
            jack = [f_lat[i] * self._jack[i] for i in range(4)]  # jacking through the roll centres
        else:
            lateral, a_y, jack = None, u[_I_AY], None
        f_heave = 0.0
        m_roll, m_pitch = self.body_loads(u[_I_AX], a_y)
        for i in range(4):
            c = clip(x[14 + i], c_min, c_max)
            fd = damper_force(c, defl_rate[i])
            # suspension force (positive pulls body and wheel together), static preload -W_p included
            fs = -w_spring[i] + k[i] * defl[i] + fd + _SIDE[i] * arb[i >> 1]
            if defl[i] < -gap_c or defl[i] > gap_r:
                fs += bump_stop_force(defl[i], gap_c, gap_r, k1, k3)
            n = tire_f[i]
            m_roll -= b[i] * c_th * fs
            if jack is not None:
                fs += jack[i]  # heave, pitch and wheel; its roll moment is in M h a_y (module docstring)
            f_heave -= fs
            m_pitch -= a[i] * c_ph * fs
            # (4.3d-g) with gravity: m_t z_t'' = F_s + N - m_t g
            dx[6 + i] = x[10 + i]
            dx[10 + i] = (fs + n) / mt[i] - g
            dx[14 + i] = damper_coefficient_rate(x[14 + i], u[_I_CCMD + i], c_min, c_max, tau_d)
            damper_c[i] = c
            damper_f[i] = fd
        # (4.3a-c) with gravity on the body: the static preloads balance M g at x = 0
        dx[0] = zd
        dx[1] = f_heave / mass - g
        dx[2] = thd
        dx[3] = m_roll / ixx
        dx[4] = phd
        dx[5] = m_pitch / iyy
        if self.active_arb:
            dx[18] = arb_force_rate(x[18], u[_I_ARBCMD], f_max, tau_a, rate_max)
            dx[19] = arb_force_rate(x[19], u[_I_ARBCMD + 1], f_max, tau_a, rate_max)
        if lateral is not None:
            v_x, v_y, r, psi = u[_I_SPEED], x[_X_VY], x[_X_R], x[_X_PSI]
            if v_x >= MIN_TWO_TRACK_SPEED:
                # m_total (v_y' + v_x r) = sum F_y;  I_z r' = sum (x_p F_y,p - y_p F_x,p)
                dx[_X_VY] = a_y - v_x * r
                dx[_X_R] = lateral[4] / self._i_z
                dx[_X_PSI] = r
                dx[_X_Y] = v_x * math.sin(psi) + v_y * math.cos(psi)
        if not detail:
            return dx, None
        corners = {"defl": defl, "defl_rate": defl_rate, "damper_c": damper_c, "damper_f": damper_f,
                   "tire_f": tire_f, "arb_f": arb, "a_y": a_y,
                   "slip_angle": lateral[0] if lateral else [0.0] * 4, "tire_fy": lateral[1] if lateral else [0.0] * 4}
        return dx, corners

    def derivatives(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """dx/dt at state ``x`` and inputs ``u`` (see :meth:`evaluate`)."""
        return self.evaluate(x, u, detail=False)[0]

    # ------------------------------------------------------------------------------------------
    def step(self, u: Sequence[float], dt: float) -> None:
        """Advance the state by ``dt`` with inputs ``u`` held constant (RK4, internal step <= max_step)."""
        n = max(1, math.ceil(dt / self.max_step - 1e-9))
        h = dt / n
        x = self.state
        f = self.derivatives
        c_min, c_max, f_max = self.params.damper_c_min, self.params.damper_c_max, self._arb_f_max
        h2, h6 = 0.5 * h, h / 6.0
        for _ in range(n):
            k1 = f(x, u)
            k2 = f([xi + h2 * ki for xi, ki in zip(x, k1)], u)
            k3 = f([xi + h2 * ki for xi, ki in zip(x, k2)], u)
            k4 = f([xi + h * ki for xi, ki in zip(x, k3)], u)
            x = [xi + h6 * (a + 2.0 * (b + c) + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
            for i in range(14, 18):  # hard saturation of the damper coefficient
                x[i] = clip(x[i], c_min, c_max)
            x[18] = clip(x[18], -f_max, f_max)
            x[19] = clip(x[19], -f_max, f_max)
        self.state = x

    def outputs(self, u: Sequence[float]) -> list[float]:
        """Outputs in the order of :data:`plant.signals.VEHICLE_OUTPUTS` at the current state."""
        x = self.state
        dx, c = self.evaluate(x, u)
        v_x = u[_I_SPEED]
        side_slip = math.atan2(x[_X_VY], v_x) if self.two_track and v_x >= MIN_TWO_TRACK_SPEED else 0.0
        return ([x[0], x[1], dx[1], x[2], x[3], dx[3], x[4], x[5], dx[5]]
                + x[6:10] + x[10:14] + c["defl"] + c["defl_rate"] + c["damper_c"] + c["damper_f"]
                + c["arb_f"] + c["tire_f"]
                + [u[_I_AX], c["a_y"], x[_X_R], side_slip, x[_X_PSI], x[_X_Y]] + c["tire_fy"] + c["slip_angle"])


assert len(VEHICLE_OUTPUTS) == 9 + 4 * 7 + 2 + len(HANDLING_OUTPUTS)
