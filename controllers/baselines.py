"""Semi-active baseline controllers: Skyhook, Groundhook, ADD and mixed SH-ADD, plus a roll-feedback active ARB.

The damper laws are the classical per-corner rules of Savaresi, Poussot-Vassal, Spelta, Sename and Dugard,
*Semi-Active Suspension Control Design for Vehicles* (Butterworth-Heinemann, 2010) — the book the thesis cites
for semi-active control.  Each corner ``i`` (fl, fr, rl, rr) is treated as a quarter car with

* body (sprung) corner velocity ``v_b,i = heave_rate + a_i pitch_rate + b_i roll_rate``, ``a_i = corner_x``,
  ``b_i = corner_y`` of :class:`plant.params.VehicleParams` (the linearised (4.2));
* deflection velocity ``v_def,i = defl_rate_i`` (measured) and wheel velocity ``v_w,i = wheel_v_i`` (measured);
* body corner acceleration ``a_b,i``: not measured, estimated by the filtered derivative
  ``s / (tau s + 1)`` of ``v_b,i`` discretised with backward Euler at the sample time (1 ms),
  ``tau = 1 / (2 pi 30 Hz)`` (the damper bandwidth: faster content cannot be acted on anyway):
  ``a_k = tau/(tau+T) a_{k-1} + (v_k - v_{k-1})/(tau+T)``.

Sign convention of the vehicle: the damper force on the body is ``-c v_def`` and on the wheel ``+c v_def``
(c >= 0, so the semi-active constraint (5.1) holds for every command).  The rules (Savaresi 2010, ch. 5-6):

* **Skyhook, two-state (on-off)**: ``c = c_max`` if ``v_b v_def >= 0`` else ``c_min`` — the damper is hard when
  it can push the body against its absolute velocity (ideal sky damper ``-c_sky v_b``).
* **Skyhook, continuous** (clipped ideal Skyhook, the "linear" variant): ``c = sat(c_sky v_b / v_def)`` when
  ``v_b v_def > 0`` (the force ``c v_def`` then equals the sky force ``c_sky v_b`` when reachable), else
  ``c_min``.
* **Groundhook (on-off)**: ``c = c_max`` if ``-v_w v_def >= 0`` else ``c_min`` (damps the wheel to the ground;
  road holding oriented).
* **Acceleration-Driven Damper (ADD)**: ``c = c_max`` if ``a_b v_def >= 0`` else ``c_min`` (Savaresi et al.
  2005: the minimiser of body acceleration over a short horizon).
* **Mixed SH-ADD, 1-sensor** (Savaresi & Spelta 2007): ``c = c_max`` if
  ``(a_b^2 - alpha^2 v_b^2 <= 0 and v_b v_def >= 0)`` or ``(a_b^2 - alpha^2 v_b^2 > 0 and a_b v_def >= 0)``,
  else ``c_min`` — Skyhook below the cross-over frequency ``alpha``, ADD above it.  ``alpha`` is the corner's
  body invariant frequency ``sqrt(k_s,i / M_i)`` (``M_i = W_i / g``, the static sprung load of the corner),
  about 8.8 rad/s (1.4 Hz) front, where the Skyhook and ADD frequency responses cross; not tuned.

Active ARB (every baseline, the vehicle's active anti-roll bar actuators; there are no passive bars then):

``F_total = k_theta roll + k_theta_dot roll_rate + g_ff M h a_y / (t_l + t_r)``,
``F_front = s_f F_total``, ``F_rear = (1 - s_f) F_total``, each saturated at ``p.arb_force_max``.

Positive ARB force enters the left suspension with + and the right with - (4.6) and so pulls the left body
corner down: it opposes a positive roll (left side up), which is also what a positive a_y causes; hence the
signs are + (the "-(k roll + ...)" form of a force acting on the roll angle).  The feed-forward term with
``g_ff = 1`` balances the steady roll moment ``M h a_y`` of the lateral acceleration about the roll axis: an
axle force ``F`` (+F left, -F right) gives the roll moment ``-(t_l + t_r) F``.  ``s_f = 0.5``
(equal split) uses both actuators' capacity fully; the stiffness ``k_theta`` is chosen relative to the passive
bars' ``(k_arb_f + k_arb_r)(t_l + t_r)`` [N/rad].  The gains are tuned ONCE for all four thesis scenarios on the
nonlinear vehicle (benchmarks/tune_baselines.py), see :data:`DEFAULT_GAINS`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Sequence

from controllers.allocation import ArbRateLimit
from controllers.base import SAMPLE_TIME_S
from controllers.catalogue import CONTROLLERS, baselines
from plant.params import VehicleParams
from plant.signals import MEASUREMENTS

__all__ = ["BaselineGains", "DEFAULT_GAINS", "SkyhookController", "GroundhookController", "AddController",
           "ShAddController", "BASELINES", "make_baseline"]

_I = {n: MEASUREMENTS.index(n) for n in MEASUREMENTS}
_HEAVE_RATE, _ROLL, _ROLL_RATE, _PITCH_RATE = _I["heave_rate"], _I["roll"], _I["roll_rate"], _I["pitch_rate"]
_WHEEL_V = [_I[f"wheel_v_{c}"] for c in ("fl", "fr", "rl", "rr")]
_DEFL_RATE = [_I[f"defl_rate_{c}"] for c in ("fl", "fr", "rl", "rr")]
_A_Y = _I["a_y"]


@dataclass(frozen=True)
class BaselineGains:
    """The few gains of the baselines (one set for every scenario).

    Attributes
    ----------
    c_sky
        Sky-damper coefficient of the continuous Skyhook [N s/m].
    arb_stiffness_factor
        ``k_theta`` as a multiple of the passive bars' roll stiffness at the wheel,
        ``(k_arb_front + k_arb_rear)(t_l + t_r)`` [N/rad].
    arb_roll_rate_gain
        ``k_theta_dot`` [N s/rad] (total over both axles).
    arb_feedforward
        ``g_ff``: fraction of the steady roll moment ``M h a_y`` compensated.
    arb_front_share
        ``s_f``: front share of the total ARB force.
    acc_filter_hz
        Cut-off of the filtered derivative estimating the body corner acceleration [Hz].
    """

    c_sky: float = 8000.0
    arb_stiffness_factor: float = 4.5
    arb_roll_rate_gain: float = 16000.0
    arb_feedforward: float = 1.0
    arb_front_share: float = 0.5
    acc_filter_hz: float = 30.0


#: Tuned ONCE for all four scenarios on the nonlinear vehicle (benchmarks/tune_baselines.py --grid): the score is
#: the mean, over turn-180, ramp, two-bumps, sine-dwell and over continuous Skyhook and SH-ADD, of roll RMS, roll
#: rate RMS, W_k vertical and W_e roll each relative to the passive car (W_k left out where the passive value is
#: numerically zero, the flat-road manoeuvres).  Grid k_theta x{1,2,3,4.5,6} of the passive bars (30.1 kN/rad),
#: k_theta_dot {2,4,8,16,24} kN s/rad, g_ff {0.5, 1}, c_sky {2,4,8} kN s/m.  The score falls monotonically with
#: the ARB gains (the ARB is the high-authority actuator); we stop at k_theta = 4.5 x passive (135 kN/rad:
#: saturation of 3.1 kN per axle at 1.3 deg of roll) and k_theta_dot = 16 kN s/rad, mid-grid, where the worst
#: relative value over all entries is still below 1 (0.994, two-bumps W_k), the roll mode stays well damped
#: (no ringing, unsaturated in three of the four scenarios) with mass and Ixx +-20 %, and higher gains buy < 2 %
#: more mean.  g_ff = 1 (full steady M h a_y compensation) beats 0.5 everywhere.  c_sky = 8 kN s/m (above c_max,
#: so the continuous Skyhook saturates at c_max more often) gave the lower W_k on the bumps than 2-4 kN s/m.
DEFAULT_GAINS = BaselineGains()


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class _Baseline:
    """Shared part: corner kinematics, the acceleration estimate, the roll-feedback ARB; subclasses set the rule."""

    name = ""
    needs_acceleration = False

    def __init__(self, params: VehicleParams, sample_time: float = 1e-3, gains: BaselineGains | None = None) -> None:
        g = self.gains = gains or DEFAULT_GAINS
        p = self.params = params
        self.sample_time = sample_time
        self.c_min, self.c_max = p.damper_c_min, p.damper_c_max
        self.arb_max = p.arb_force_max
        self._a = tuple(p.corner_x)
        self._b = tuple(p.corner_y)
        track = p.t_l + p.t_r
        self.k_theta = g.arb_stiffness_factor * (p.k_arb_front + p.k_arb_rear) * track
        self.k_theta_dot = g.arb_roll_rate_gain
        self.k_ay = g.arb_feedforward * p.mass * p.h_roll / track
        self.share = g.arb_front_share
        tau = 1.0 / (2.0 * math.pi * g.acc_filter_hz)
        self._f_keep = tau / (tau + sample_time)
        self._f_gain = 1.0 / (tau + sample_time)
        self._arb_limit = ArbRateLimit(p.arb_force_rate_max, sample_time)
        self.reset()

    def reset(self) -> None:
        """Forget the acceleration filter state."""
        self._v_prev: list[float] | None = None
        self._acc = [0.0, 0.0, 0.0, 0.0]
        self._arb_limit.reset()

    def corner_velocities(self, m: Sequence[float]) -> list[float]:
        """Body corner velocities ``heave_rate + a_i pitch_rate + b_i roll_rate`` (linearised 4.2)."""
        zd, thd, phd = m[_HEAVE_RATE], m[_ROLL_RATE], m[_PITCH_RATE]
        return [zd + self._a[i] * phd + self._b[i] * thd for i in range(4)]

    def _update_acceleration(self, v: list[float]) -> list[float]:
        prev = self._v_prev if self._v_prev is not None else v
        keep, gain = self._f_keep, self._f_gain
        self._acc = [keep * a + gain * (vi - pi) for a, vi, pi in zip(self._acc, v, prev)]
        self._v_prev = v
        return self._acc

    def arb_forces(self, m: Sequence[float]) -> tuple[float, float]:
        """Front and rear ARB commands of the roll-feedback law (module docstring), saturated."""
        total = self.k_theta * m[_ROLL] + self.k_theta_dot * m[_ROLL_RATE] + self.k_ay * m[_A_Y]
        f = self.arb_max
        return _clip(self.share * total, -f, f), _clip((1.0 - self.share) * total, -f, f)

    def damping(self, i: int, v_body: float, a_body: float, v_def: float, v_wheel: float) -> float:
        """Damping coefficient of corner ``i``."""
        raise NotImplementedError

    def step(self, measurements: Sequence[float]) -> list[float]:
        """Commands [c_fl, c_fr, c_rl, c_rr, F_arb_front, F_arb_rear] for the measurements."""
        m = measurements
        v = self.corner_velocities(m)
        acc = self._update_acceleration(v)
        out = [self.damping(i, v[i], acc[i], m[_DEFL_RATE[i]], m[_WHEEL_V[i]]) for i in range(4)]
        out.extend(self._arb_limit(*self.arb_forces(m)))
        return out

    def describe(self) -> dict:
        """The law and its numbers (for reports)."""
        return {"controller": self.name, "gains": asdict(self.gains), "k_theta_N_per_rad": self.k_theta,
                "k_theta_dot_N_s_per_rad": self.k_theta_dot, "k_ay_N_s2_per_m": self.k_ay}


class SkyhookController(_Baseline):
    """Skyhook: continuous (clipped ideal sky damper, default) or two-state on-off (``on_off=True``)."""

    name = "skyhook"

    def __init__(self, params: VehicleParams, sample_time: float = 1e-3, gains: BaselineGains | None = None,
                 on_off: bool = False) -> None:
        self.on_off = on_off
        super().__init__(params, sample_time, gains)
        self.c_sky = self.gains.c_sky

    def damping(self, i, v_body, a_body, v_def, v_wheel):
        if self.on_off:
            return self.c_max if v_body * v_def >= 0.0 else self.c_min
        if v_body * v_def > 0.0:
            return _clip(self.c_sky * v_body / v_def, self.c_min, self.c_max)
        return self.c_min


class GroundhookController(_Baseline):
    """Groundhook, two-state: ``c_max`` when ``-v_wheel v_def >= 0``."""

    name = "groundhook"

    def damping(self, i, v_body, a_body, v_def, v_wheel):
        return self.c_max if -v_wheel * v_def >= 0.0 else self.c_min


class AddController(_Baseline):
    """Acceleration-Driven Damper, two-state: ``c_max`` when ``a_body v_def >= 0``."""

    name = "add"
    needs_acceleration = True

    def damping(self, i, v_body, a_body, v_def, v_wheel):
        return self.c_max if a_body * v_def >= 0.0 else self.c_min


class ShAddController(_Baseline):
    """Mixed Skyhook-ADD, 1-sensor rule (Savaresi & Spelta 2007), cross-over ``alpha_i = sqrt(k_s,i / M_i)``."""

    name = "sh-add"
    needs_acceleration = True

    def __init__(self, params: VehicleParams, sample_time: float = 1e-3, gains: BaselineGains | None = None) -> None:
        super().__init__(params, sample_time, gains)
        loads = params.static_spring_loads
        self.alpha = [math.sqrt(k / (w / params.g)) for k, w in zip(params.k_s, loads)]
        self._alpha2 = [a * a for a in self.alpha]

    def damping(self, i, v_body, a_body, v_def, v_wheel):
        if a_body * a_body - self._alpha2[i] * v_body * v_body <= 0.0:
            hard = v_body * v_def >= 0.0
        else:
            hard = a_body * v_def >= 0.0
        return self.c_max if hard else self.c_min


#: baseline run-time classes by CLI name (the catalogue's baselines); ``skyhook`` is the continuous Skyhook
#: (``on_off=True`` for two-state)
BASELINES: dict[str, type] = {name: globals()[CONTROLLERS[name].runtime] for name in baselines()}


def make_baseline(name: str, params: VehicleParams, sample_time: float = SAMPLE_TIME_S, **options) -> _Baseline:
    """A baseline law by CLI name (``options`` e.g. ``on_off=True`` for the two-state Skyhook, ``gains=``)."""
    return BASELINES[name](params, sample_time, **options)


def with_gains(**changes: float) -> BaselineGains:
    """:data:`DEFAULT_GAINS` with some gains changed (for tuning)."""
    return replace(DEFAULT_GAINS, **changes)
