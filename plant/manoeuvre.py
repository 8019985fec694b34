"""Driver inputs: longitudinal and lateral acceleration and road-wheel steering angle as functions of time.

Two ways a lateral manoeuvre reaches the car (the scenario's ``drive``, :mod:`plant.scenario`):

* ``drive = "a_y"`` (the thesis's 7-DOF comparison): a_y is prescribed and acts on the body as the inertial load
  M h a_y; ``steer`` is only recorded;
* ``drive = "steering"``: no a_y is prescribed (the output ``a_y`` is 0); the two-track car
  (:class:`plant.vehicle.EvaluationVehicle` with ``two_track``) is steered by ``steer`` and makes its own a_y.

Signs follow ISO 8855 (see :mod:`plant.signals`): a_y and steer positive to the left.

* ``turn`` (thesis Table 6.1): the reference a_y rises linearly from 0 to ``v²/R`` over ``transition_s`` (clothoid
  entry), is held, and falls linearly back to 0 (clothoid exit). The hold is chosen so that the heading change
  ``∫ a_y / v dt = (v/R)(transition_s + hold)`` equals ``angle_deg``. The feedforward steering is the steady-state
  road-wheel angle of the linear single-track model for the instantaneous curvature ``κ = a_y / v²``:
  ``δ = L κ + K_us a_y``; a steering-driven turn adds a :class:`YawRateDriver` that tracks the path's yaw rate.
* ``sine-dwell`` (thesis section 6.5, FMVSS 126 S7.9): the road-wheel angle is a 0.7 Hz sine; at its second peak
  (3/4 period) it is held for ``dwell_s`` (500 ms), then the last quarter cycle is completed back to zero
  (S7.9.1, Figure 1 of the standard). Its amplitude is ``amplitude_factor × A`` (S7.9.3, up to 6.5 A). Steering
  driven, A is the road-wheel angle for 0.3 g of a simulated slowly increasing steer test of the passive two-track
  car (S7.6, :mod:`plant.fmvss126`); with prescribed a_y, A is that of the linear single-track model, and a_y is
  the response of a single-track stand-in (:class:`SingleTrack`) integrated once at construction with RK4 at 1 ms.
* ``longitudinal`` ``constant``: a_x is a step to ``a_x_m_s2`` at ``start_s`` (the road is still travelled at
  the scenario's constant speed).

The single-track stand-in has linear cornering stiffness per axle (those of the Magic Formula tyres at the static
loads), with each axle force smoothly saturated at its static friction limit,
``F = μ_i F_z,i tanh(C_i α_i / (μ_i F_z,i))``, so that ``|a_y| < μ g`` always. With the same μ on both axles this
model is exactly *limit-neutral* and spins in the 6.5 A sine with dwell; ``front_grip_ratio`` (``μ_f =
front_grip_ratio · μ``, default 0.9, the same calibration as the two-track car's front friction scale) makes it
limit-understeer and leaves the linear range untouched. :func:`fmvss126_yaw_ratios` checks the S5.2.1/S5.2.2
lateral stability criteria on its response.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .params import VehicleParams

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plant.scenario import (
    ConstantLongitudinal,
    Lateral,
    Longitudinal,
    NoLateral,
    NoLongitudinal,
    Scenario,
    SineDwell,
    Turn,
)
from plant.signals import MANOEUVRE

__all__ = [
    "STANDARD_GRAVITY",
    "SingleTrack",
    "SingleTrackResponse",
    "sine_dwell_steer",
    "fmvss126_yaw_ratios",
    "LateralInput",
    "LongitudinalInput",
    "Manoeuvre",
]

#: standard gravity [m/s²] (the "g" of FMVSS 126's 0.3 g)
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class SingleTrackResponse:
    """Time series of a single-track simulation (arrays of equal length, SI units)."""

    t: NDArray[np.float64]
    steer: NDArray[np.float64]
    v_y: NDArray[np.float64]
    yaw_rate: NDArray[np.float64]
    a_y: NDArray[np.float64]


@dataclass(frozen=True)
class SingleTrack:
    """Single-track (bicycle) model with smoothly saturating axle forces; a stand-in for the two-track model.

    States ``(v_y, r)``: lateral velocity at the centre of gravity and yaw rate; constant forward speed ``v_x``::

        α_f = δ - (v_y + l_f r) / v_x,     α_r = -(v_y - l_r r) / v_x
        F_i = μ_i F_z,i tanh(C_i α_i / (μ_i F_z,i)),  F_z,f = m g l_r / L,  F_z,r = m g l_f / L
        μ_r = μ,  μ_f = front_grip_ratio · μ
        m (v̇_y + v_x r) = F_f + F_r,        I_z ṙ = l_f F_f - l_r F_r,        a_y = (F_f + F_r) / m

    (small steering angles: ``cos δ ≈ 1``). Linear for small slip, so its steady state is the textbook
    ``δ = (L / v² + K_us) a_y`` with understeer gradient ``K_us = (m / L)(l_r / C_f - l_f / C_r)``.

    Parameters
    ----------
    mass_kg, yaw_inertia_kg_m2 : float
        Vehicle mass and yaw moment of inertia.
    l_f_m, l_r_m : float
        Distances from the centre of gravity to the front and rear axle [m].
    cornering_stiffness_front_n_rad, cornering_stiffness_rear_n_rad : float
        Axle (two tyres) cornering stiffness [N/rad].
    mu : float
        Tyre-road friction coefficient [-] (of the rear axle; see ``front_grip_ratio``).
    front_grip_ratio : float, default 0.9
        Front-axle friction as a fraction of ``mu``: lumps the front grip loss to lateral load transfer that makes
        a production car limit-understeer (module docstring). 1.0 gives a limit-neutral model that spins in the
        6.5 A sine with dwell. No effect in the linear range.

    Notes
    -----
    The production values come from the vehicle parameter file; :meth:`example_suv` is for tests and examples.
    """

    mass_kg: float
    yaw_inertia_kg_m2: float
    l_f_m: float
    l_r_m: float
    cornering_stiffness_front_n_rad: float
    cornering_stiffness_rear_n_rad: float
    mu: float
    front_grip_ratio: float = 0.9

    def __post_init__(self) -> None:
        for name in ("mass_kg", "yaw_inertia_kg_m2", "l_f_m", "l_r_m", "cornering_stiffness_front_n_rad",
                     "cornering_stiffness_rear_n_rad", "mu", "front_grip_ratio"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
                    or not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SingleTrack.{name} must be a positive number, got {value!r}")

    @classmethod
    def from_vehicle(cls, p: "VehicleParams") -> SingleTrack:
        """The single-track data of a vehicle parameter set: total mass (sprung + four unsprung corners), and axle
        cornering stiffnesses of two Magic Formula tyres (:mod:`plant.tire`) at the static wheel loads — the linear
        range of the two-track model."""
        from .tire import MagicFormulaTire

        front, rear = MagicFormulaTire.axle_tires(p)
        loads = p.static_tire_loads
        return cls(mass_kg=p.total_mass, yaw_inertia_kg_m2=p.handling_yaw_inertia, l_f_m=p.l_f, l_r_m=p.l_r,
                   cornering_stiffness_front_n_rad=2.0 * front.cornering_stiffness(loads[0]),
                   cornering_stiffness_rear_n_rad=2.0 * rear.cornering_stiffness(loads[2]), mu=p.handling_mu)

    @classmethod
    def example_suv(cls) -> SingleTrack:
        """A 2100 kg SUV for tests and examples (not the project's vehicle parameters)."""
        return cls(mass_kg=2100.0, yaw_inertia_kg_m2=4000.0, l_f_m=1.40, l_r_m=1.58,
                   cornering_stiffness_front_n_rad=1.2e5, cornering_stiffness_rear_n_rad=1.4e5, mu=0.9)

    @property
    def wheelbase_m(self) -> float:
        """``L = l_f + l_r`` [m]."""
        return self.l_f_m + self.l_r_m

    @property
    def axle_loads_n(self) -> tuple[float, float]:
        """Static vertical axle loads ``(F_z,f, F_z,r)`` [N]."""
        w = self.mass_kg * STANDARD_GRAVITY / self.wheelbase_m
        return w * self.l_r_m, w * self.l_f_m

    @property
    def understeer_gradient_rad_s2_m(self) -> float:
        """``K_us = (m / L)(l_r / C_f - l_f / C_r)`` [rad per m/s²]; positive: understeer."""
        return self.mass_kg / self.wheelbase_m * (self.l_r_m / self.cornering_stiffness_front_n_rad
                                                  - self.l_f_m / self.cornering_stiffness_rear_n_rad)

    def steady_state_steer(self, a_y_m_s2: float, speed_m_s: float) -> float:
        """Road-wheel angle [rad] for steady-state ``a_y`` at ``speed_m_s`` in the linear model."""
        return (self.wheelbase_m / speed_m_s ** 2 + self.understeer_gradient_rad_s2_m) * a_y_m_s2

    def lateral_acceleration_gain(self, speed_m_s: float) -> float:
        """Linear steady-state gain ``a_y / δ`` [m/s² per rad] at ``speed_m_s``."""
        return 1.0 / (self.wheelbase_m / speed_m_s ** 2 + self.understeer_gradient_rad_s2_m)

    def derivatives(self, v_y: float, yaw_rate: float, steer: float, speed_m_s: float
                    ) -> tuple[float, float, float]:
        """``(dv_y/dt, dr/dt, a_y)`` for the state ``(v_y, r)`` and road-wheel angle ``steer``."""
        fzf, fzr = self.axle_loads_n
        cap_f = self.front_grip_ratio * self.mu * fzf        # axle force limits [N]
        cap_r = self.mu * fzr
        alpha_f = steer - (v_y + self.l_f_m * yaw_rate) / speed_m_s
        alpha_r = -(v_y - self.l_r_m * yaw_rate) / speed_m_s
        f_f = cap_f * math.tanh(self.cornering_stiffness_front_n_rad * alpha_f / cap_f)
        f_r = cap_r * math.tanh(self.cornering_stiffness_rear_n_rad * alpha_r / cap_r)
        a_y = (f_f + f_r) / self.mass_kg
        return a_y - speed_m_s * yaw_rate, (self.l_f_m * f_f - self.l_r_m * f_r) / self.yaw_inertia_kg_m2, a_y

    def simulate(self, steer: Callable[[float], float], speed_m_s: float, duration_s: float,
                 dt_s: float = 1e-3) -> SingleTrackResponse:
        """Integrate from rest (``v_y = r = 0``) with fixed-step classical RK4.

        Parameters
        ----------
        steer : callable
            Road-wheel angle [rad] as a function of time [s]; evaluated at the RK4 stages.
        speed_m_s : float
            Constant forward speed.
        duration_s, dt_s : float
            Simulated time and step (default 1 ms, the co-simulation step).

        Returns
        -------
        SingleTrackResponse
            Samples at ``t_k = k dt_s``, ``k = 0 .. ceil(duration_s / dt_s)``.
        """
        n = int(math.ceil(duration_s / dt_s - 1e-9))
        f = self.derivatives
        h = dt_s
        v_y = r = 0.0
        ts = [k * h for k in range(n + 1)]
        steers, vys, rs, ays = [], [], [], []
        for k in range(n + 1):
            t = ts[k]
            d0 = steer(t)
            k1v, k1r, a_y = f(v_y, r, d0, speed_m_s)
            steers.append(d0)
            vys.append(v_y)
            rs.append(r)
            ays.append(a_y)
            if k == n:
                break
            dm = steer(t + 0.5 * h)
            k2v, k2r, _ = f(v_y + 0.5 * h * k1v, r + 0.5 * h * k1r, dm, speed_m_s)
            k3v, k3r, _ = f(v_y + 0.5 * h * k2v, r + 0.5 * h * k2r, dm, speed_m_s)
            k4v, k4r, _ = f(v_y + h * k3v, r + h * k3r, steer(t + h), speed_m_s)
            v_y += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            r += h / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r)
        return SingleTrackResponse(t=np.array(ts), steer=np.array(steers), v_y=np.array(vys),
                                   yaw_rate=np.array(rs), a_y=np.array(ays))


def sine_dwell_steer(t: float, *, start_s: float, amplitude_rad: float, frequency_hz: float,
                     dwell_s: float) -> float:
    """The FMVSS 126 S7.9.1 sine-with-dwell road-wheel angle [rad] at time ``t``.

    ``A sin(2π f τ)`` for ``0 <= τ < 3/(4f)`` (to the second peak, ``-A``), held at ``-A`` for ``dwell_s``, then
    ``A sin(2π f (τ - dwell_s))`` until ``τ = 1/f + dwell_s``, then 0; ``τ = t - start_s``. ``amplitude_rad`` is
    signed: positive steers left first.
    """
    tau = t - start_s
    if tau <= 0.0:
        return 0.0
    quarter3 = 0.75 / frequency_hz
    if tau < quarter3:
        return amplitude_rad * math.sin(2.0 * math.pi * frequency_hz * tau)
    if tau < quarter3 + dwell_s:
        return -amplitude_rad
    if tau < 1.0 / frequency_hz + dwell_s:
        return amplitude_rad * math.sin(2.0 * math.pi * frequency_hz * (tau - dwell_s))
    return 0.0


def fmvss126_yaw_ratios(response: SingleTrackResponse, *, start_s: float, frequency_hz: float,
                        dwell_s: float) -> tuple[float, float]:
    """FMVSS 126 S5.2 lateral stability ratios of a sine-with-dwell response.

    Returns ``(r(COS + 1.0 s) / r_peak, r(COS + 1.75 s) / r_peak)``, where COS is the completion of steer and
    ``r_peak`` the yaw-rate peak after the steering changes sign (the standard requires at most 0.35 and 0.20).
    A spinning vehicle gives ratios near 1. Requires the response to extend to COS + 1.75 s.
    """
    t, r = response.t, response.yaw_rate
    cos_s = start_s + 1.0 / frequency_hz + dwell_s
    if t[-1] < cos_s + 1.75 - 1e-9:
        raise ValueError(f"the response ends at {t[-1]:g} s, before COS + 1.75 s = {cos_s + 1.75:g} s")
    after_sign_change = (t >= start_s + 0.5 / frequency_hz) & (t <= cos_s)
    peak = r[after_sign_change][np.argmax(np.abs(r[after_sign_change]))]
    return float(np.interp(cos_s + 1.0, t, r) / peak), float(np.interp(cos_s + 1.75, t, r) / peak)


class LateralInput:
    """Lateral acceleration and steering of a scenario's lateral manoeuvre as functions of time.

    Parameters
    ----------
    spec : NoLateral | Turn | SineDwell
        From ``Scenario.lateral``.
    speed_m_s : float
        Constant forward speed.
    single_track : SingleTrack
        Gives the understeer gradient (turn), ``δ_0.3g`` and the a_y response (sine-dwell).
    wheelbase_m : float
        Wheelbase [m] (the kinematic steering term of a turn).
    duration_s : float
        Time span over which the sine-dwell response is precomputed; later samples hold the last value.
    dt_s : float, default 1e-3
        RK4 step and table spacing for the sine-dwell response.

    Attributes
    ----------
    end_s : float
        End of the manoeuvre (turn: a_y back to 0; sine-dwell: end of steer, "COS" in FMVSS 126).
    steer_amplitude_rad : float
        Sine-dwell: the signed amplitude ``± amplitude_factor × δ_0.3g``; 0 otherwise.
    steer_03g_rad : float
        ``δ_0.3g`` at this speed (linear single-track model).
    response : SingleTrackResponse or None
        The precomputed sine-dwell response (yaw rate, side velocity) for plots.
    """

    def __init__(self, spec: Lateral, *, speed_m_s: float, single_track: SingleTrack, wheelbase_m: float,
                 duration_s: float, dt_s: float = 1e-3, steer_03g_rad: float | None = None) -> None:
        self.spec = spec
        self.speed_m_s = float(speed_m_s)
        self.single_track = single_track
        self.wheelbase_m = float(wheelbase_m)
        self.steering = getattr(spec, "drive", "a_y") == "steering"
        v = self.speed_m_s
        if steer_03g_rad is None and self.steering and isinstance(spec, SineDwell):
            raise ValueError("a steering-driven sine with dwell needs steer_03g_rad (slowly increasing steer)")
        self.steer_03g_rad = (single_track.steady_state_steer(0.3 * STANDARD_GRAVITY, v) if steer_03g_rad is None
                              else float(steer_03g_rad))
        self.steer_amplitude_rad = 0.0
        self.response: SingleTrackResponse | None = None
        self.end_s = 0.0
        if isinstance(spec, Turn):
            sign = 1.0 if spec.direction == "left" else -1.0
            self._a_max = sign * v * v / spec.radius_m                  # plateau a_y = v²/R (Table 6.1)
            self._t1 = spec.start_s + spec.transition_s                 # end of entry transition
            # heading: (v/R)(transition + hold) = angle  ->  hold = angle R / v - transition
            self.hold_s = math.radians(spec.angle_deg) * spec.radius_m / v - spec.transition_s
            self._t2 = self._t1 + self.hold_s                           # start of exit transition
            self.end_s = self._t2 + spec.transition_s
            # δ = L κ + K_us a_y with κ = a_y / v²
            self._steer_per_a_y = self.wheelbase_m / (v * v) + single_track.understeer_gradient_rad_s2_m
        elif isinstance(spec, SineDwell):
            sign = 1.0 if spec.direction == "left" else -1.0
            self.steer_amplitude_rad = sign * spec.amplitude_factor * self.steer_03g_rad   # S7.9.3
            self.end_s = spec.start_s + 1.0 / spec.frequency_hz + spec.dwell_s
            if not self.steering:  # the 7-DOF car gets the stand-in's a_y; the two-track car makes its own
                self.response = single_track.simulate(self.steer, v, duration_s, dt_s)
            self._a_y_table: list[float] = self.response.a_y.tolist() if self.response is not None else [0.0]
            self._inv_dt = 1.0 / dt_s
            self._last = float(len(self._a_y_table) - 1)
        elif not isinstance(spec, NoLateral):
            raise TypeError(f"unknown lateral manoeuvre {spec!r}")

    def steer(self, t: float) -> float:
        """Road-wheel steering angle [rad] at time ``t`` (positive left)."""
        spec = self.spec
        if isinstance(spec, SineDwell):
            return sine_dwell_steer(t, start_s=spec.start_s, amplitude_rad=self.steer_amplitude_rad,
                                    frequency_hz=spec.frequency_hz, dwell_s=spec.dwell_s)
        if isinstance(spec, Turn):
            return self._steer_per_a_y * self.a_y_reference(t)
        return 0.0

    def yaw_rate_reference(self, t: float) -> float:
        """Yaw rate of the turn's path, a_y / v [rad/s] (0 for other manoeuvres)."""
        return self.a_y_reference(t) / self.speed_m_s if isinstance(self.spec, Turn) else 0.0

    def a_y(self, t: float) -> float:
        """Prescribed lateral acceleration [m/s²] at time ``t`` (positive left); 0 when the car is steered."""
        return 0.0 if self.steering else self.a_y_reference(t)

    def a_y_reference(self, t: float) -> float:
        """The manoeuvre's lateral acceleration [m/s²]: the turn's profile or the stand-in's sine-dwell response."""
        spec = self.spec
        if isinstance(spec, Turn):
            if t <= spec.start_s or t >= self.end_s:
                return 0.0
            if t < self._t1:
                return self._a_max * (t - spec.start_s) / spec.transition_s
            if t <= self._t2:
                return self._a_max
            return self._a_max * (self.end_s - t) / spec.transition_s
        if isinstance(spec, SineDwell):
            u = t * self._inv_dt
            if u <= 0.0:
                return 0.0
            table = self._a_y_table
            if u >= self._last or len(table) == 1:
                return table[-1]
            i = int(u)
            a0 = table[i]
            return a0 + (u - i) * (table[i + 1] - a0)
        return 0.0


class LongitudinalInput:
    """Longitudinal acceleration of a scenario: 0, or a step to a constant at ``start_s``."""

    def __init__(self, spec: Longitudinal) -> None:
        self.spec = spec
        if isinstance(spec, ConstantLongitudinal):
            self._a_x, self._start = spec.a_x_m_s2, spec.start_s
        elif isinstance(spec, NoLongitudinal):
            self._a_x, self._start = 0.0, math.inf
        else:
            raise TypeError(f"unknown longitudinal manoeuvre {spec!r}")

    def a_x(self, t: float) -> float:
        """Longitudinal acceleration [m/s²] at time ``t`` (positive forward)."""
        return self._a_x if t >= self._start else 0.0


@dataclass
class YawRateDriver:
    """Closed-loop steering for a turn on the two-track car: track the path's yaw rate r_ref = a_y,ref / v.

    ``steer = delta_ff + k_p e + k_i * integral(e dt)``, ``e = r_ref - r``, with the feedforward delta_ff of the
    linear single-track model (kinematic plus understeer).  The integral removes the feedforward's error where the
    tyres are no longer linear, so the car holds the arc: heading change = angle, a_y = v r = v^2 / R.  The gains
    are one driver for every scenario (tuned on the 90 km/h, 100 m turn: ~1 Hz bandwidth, no overshoot in yaw).
    """

    k_p: float = 0.05     # [rad steer per rad/s yaw-rate error]
    k_i: float = 0.5      # [rad steer per rad heading error]
    integral: float = 0.0
    last_t: float = 0.0

    def steer(self, t: float, feedforward: float, error: float) -> float:
        """Road-wheel angle at ``t`` for the yaw-rate error ``error`` measured at the previous exchange."""
        if t > self.last_t:
            self.integral += error * (t - self.last_t)
            self.last_t = t
        return feedforward + self.k_p * error + self.k_i * self.integral


class Manoeuvre:
    """The three manoeuvre signals of a scenario, in the order of ``signals.MANOEUVRE``: ``(a_x, a_y, steer)``.

    Parameters
    ----------
    scenario : Scenario
    single_track : SingleTrack
        Lateral model parameters, from the vehicle parameter file (``SingleTrack.example_suv()`` in tests).
    wheelbase_m : float
        Must equal ``single_track.l_f_m + single_track.l_r_m`` (within 1 mm).
    dt_s : float, default 1e-3
        Step of the precomputed sine-dwell response.
    steer_03g_rad : float, optional
        Road-wheel angle A for 0.3 g of a steering-driven sine with dwell (from :mod:`plant.fmvss126`; required
        then, see :meth:`for_vehicle`).

    Notes
    -----
    Steering-driven scenarios (``drive = "steering"``) prescribe no a_y (the two-track car makes its own); a turn
    is then steered by a :class:`YawRateDriver`, which reads the car's yaw rate through :meth:`sample`.
    """

    #: the names of the values returned by :meth:`sample`
    OUTPUTS: tuple[str, ...] = tuple(MANOEUVRE)

    def __init__(self, scenario: Scenario, single_track: SingleTrack, wheelbase_m: float, *,
                 dt_s: float = 1e-3, steer_03g_rad: float | None = None) -> None:
        if abs(single_track.wheelbase_m - wheelbase_m) > 1e-3:
            raise ValueError(f"wheelbase_m = {wheelbase_m} differs from single_track l_f + l_r = "
                             f"{single_track.wheelbase_m}")
        self.scenario = scenario
        self.lateral = LateralInput(scenario.lateral, speed_m_s=scenario.speed_m_s, single_track=single_track,
                                    wheelbase_m=wheelbase_m, duration_s=scenario.duration_s, dt_s=dt_s,
                                    steer_03g_rad=steer_03g_rad)
        self.longitudinal = LongitudinalInput(scenario.longitudinal)
        self.driver = YawRateDriver() if self.lateral.steering and isinstance(scenario.lateral, Turn) else None

    @classmethod
    def for_vehicle(cls, scenario: Scenario, params: "VehicleParams", *, dt_s: float = 1e-3) -> "Manoeuvre":
        """The manoeuvre of ``scenario`` for a vehicle parameter set; a steering-driven sine with dwell gets its
        amplitude from a simulated slowly increasing steer test (:func:`plant.fmvss126.slowly_increasing_steer`)."""
        a = None
        if scenario.two_track and isinstance(scenario.lateral, SineDwell):
            from .fmvss126 import slowly_increasing_steer

            a = slowly_increasing_steer(params, scenario.speed_m_s).road_wheel_a_rad
        return cls(scenario, SingleTrack.from_vehicle(params), params.wheelbase, dt_s=dt_s, steer_03g_rad=a)

    def sample(self, t: float, yaw_rate: float = 0.0) -> tuple[float, float, float]:
        """``(a_x [m/s²], a_y [m/s²], steer [rad])`` at time ``t`` [s].

        ``yaw_rate`` is the car's latest yaw rate [rad/s], read by the turn's driver (ignored otherwise); call once
        per exchange, in time order, when a driver is active (it integrates the yaw-rate error).
        """
        lat = self.lateral
        steer = lat.steer(t)
        if self.driver is not None:
            steer = self.driver.steer(t, steer, lat.yaw_rate_reference(t) - yaw_rate)
        return self.longitudinal.a_x(t), lat.a_y(t), steer

    def sample_many(self, t: ArrayLike) -> NDArray[np.float64]:
        """The open-loop signals at each time of ``t`` (a turn's driver is neither used nor advanced: its
        feedforward steering only): an array of shape ``(len(t), 3)``."""
        lat, lon = self.lateral, self.longitudinal
        return np.array([(lon.a_x(tk), lat.a_y(tk), lat.steer(tk))
                         for tk in np.asarray(t, dtype=float).ravel()]).reshape(-1, 3)
