"""Ride-comfort and constraint metrics of one recorded run (thesis section 2.3, chapter 6).

From a result table (a numpy structured array with a ``time`` column and the names of
:data:`plant.signals.VEHICLE_OUTPUTS`) this module computes

* plain RMS values of roll, roll rate, pitch and pitch rate (thesis Tables 6.2, 6.3, 5.1) and of
  the unweighted heave acceleration;
* frequency-weighted RMS accelerations per ISO 2631-1:1997 (thesis eq. 2.2): vertical
  acceleration weighted with W_k, roll and pitch angular accelerations weighted with W_e.  The
  weightings are the *exact* transfer functions of ISO 2631-1:1997 Annex A, not the low-order
  approximations of thesis eqs. 2.3/2.4 (those are design weights for the H-infinity synthesis,
  not evaluation filters);
* a check of the actuator constraints: damper coefficient range, the semi-active (dissipative)
  constraint of thesis eq. 5.1, and the anti-roll-bar force limit;
* percent improvements relative to the passive vehicle (thesis Tables 6.3, 6.4, ...).

Frequency weightings (ISO 2631-1:1997 Annex A; same definitions in ISO 8041)
----------------------------------------------------------------------------
W(s) = H_h(s) H_l(s) H_t(s) H_s(s) with

* band-limiting high-pass   H_h = s^2 / (s^2 + w1 s / Q1 + w1^2)
* band-limiting low-pass    H_l = w2^2 / (s^2 + w2 s / Q2 + w2^2)
* a-v transition            H_t = (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)
* upward step               H_s = (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) * (w5/w6)^2

(w_i = 2 pi f_i).  Parameters, from the ISO 2631-1 Annex A parameter table as reproduced from
ISO 8041 in the Larson Davis HVM200 reference manual, Table 3.1 "Parameters and transfer
functions of the frequency weightings (source: ISO 8041)":

======  =====  =======  =====  =======  =====  =====  ====  =====  ====  =====
        f1 Hz  Q1       f2 Hz  Q2       f3 Hz  f4 Hz  Q4    f5 Hz  Q5    f6 Hz  Q6
W_k     0.4    1/sqrt2  100    1/sqrt2  12.5   12.5   0.63  2.37   0.91  3.35   0.91
W_e     0.4    1/sqrt2  100    1/sqrt2  1.0    1.0    0.63  inf    --    inf    --
======  =====  =======  =====  =======  =====  =====  ====  =====  ====  =====

These reproduce the tabulated weighting factors of ISO 2631-1 Table 3 (W_k) and Table 4 (W_e)
at the nominal one-third-octave frequencies to within 0.4 % (see ``tests/test_metrics.py``),
e.g. W_k(1 Hz) = 0.482, W_k(6.3 Hz) = 1.054, W_e(1 Hz) = 0.880.

Digital realisation
-------------------
:func:`weighting_sos` turns each of the four factors into ONE second-order section by the
bilinear transform with *per-corner prewarping*: every corner frequency f_i of the factor is
replaced by ``2 fs tan(pi f_i / fs) / (2 pi)`` before the transform (the Q values are kept), so
every corner lands exactly where the standard puts it.  The sections are cascaded with
``scipy.signal.sosfilt``.  A single transfer-function polynomial of the whole 8th-order weighting
would be badly conditioned at fs = 1 kHz (the 0.4 Hz high-pass puts a pole pair at
|z| ~ 0.998), sections are not.  Measured at fs = 1 kHz (``scipy.signal.sosfreqz`` against
:func:`weighting_magnitude`, 0.1 Hz upwards), the largest magnitude error is 0.06 % (W_k) /
0.12 % (W_e) up to 20 Hz, 0.5 % up to 50 Hz and 1.4 % up to 80 Hz (the bilinear map compresses
frequency near Nyquist; at fs = 2 kHz it is 0.35 % at 80 Hz).  Every corner must lie below the
Nyquist frequency, i.e. the sample rate must exceed 2 f2 = 200 Hz.

The filters start from rest (zero initial state); the recorded accelerations are relative to
static equilibrium, so the record starts at (or near) zero and no start-up transient arises.

Conventions: SI inside, units in the key names where they are not SI base units; all returned
values are plain Python ``float``/``int``/``bool`` so that a metrics dict is json-serialisable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Mapping, Sequence

import numpy as np
from scipy import signal

from plant.signals import per_corner
from .handling import handling_metrics

__all__ = [
    "AXIS_FACTORS",
    "ISO2631_PARAMETERS",
    "WeightingParameters",
    "compute_metrics",
    "constraint_violations",
    "improvement_percent",
    "improvements",
    "iso2631_weighting",
    "iso2631_factors",
    "required_columns",
    "rms",
    "sample_rate",
    "weighted_rms",
    "weighted_signal",
    "weighting_magnitude",
    "weighting_sos",
]

WeightingName = Literal["Wk", "We"]

_Q_BUTTERWORTH = 1.0 / math.sqrt(2.0)


@dataclass(frozen=True)
class WeightingParameters:
    """Parameters of one ISO 2631-1 Annex A frequency weighting (frequencies in Hz).

    ``math.inf`` for f3/f4 or f5/f6 means the factor is absent (equal to 1).
    """

    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float = math.inf
    q5: float = 1.0
    f6: float = math.inf
    q6: float = 1.0
    q1: float = _Q_BUTTERWORTH
    q2: float = _Q_BUTTERWORTH


# ISO 2631-1:1997 Annex A parameter table (identical in ISO 8041), rows W_k and W_e.
ISO2631_PARAMETERS: dict[str, WeightingParameters] = {
    # W_k: vertical (z) acceleration, seated/standing/recumbent (ISO 2631-1 Table 3, principal).
    "Wk": WeightingParameters(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63,
                              f5=2.37, q5=0.91, f6=3.35, q6=0.91),
    # W_e: rotational (r_x, r_y, r_z) acceleration, seated (ISO 2631-1 Table 4, additional).
    "We": WeightingParameters(f1=0.4, f2=100.0, f3=1.0, f4=1.0, q4=0.63),
}

# Axis multiplying factors k of thesis Table 2.1 (taken there from ISO 2631-1, comfort clause).
# Used only to report factored values separately; the headline ISO values are unfactored.
AXIS_FACTORS: dict[str, float] = {"vertical": 1.0, "roll": 0.63, "pitch": 0.40}

# Tolerance on the sample spacing when deciding whether a record is uniformly sampled
# (relative to the mean step; CSV round-off is far below this, a changed step size far above).
_UNIFORM_DT_RTOL = 1e-3

_DAMPER_C = per_corner("damper_c")
_DAMPER_F = per_corner("damper_f")
_DEFL_RATE = per_corner("defl_rate")
_ARB_F = ["arb_f_front", "arb_f_rear"]
_RMS_COLUMNS = {  # metrics key -> (column, scale to the key's unit)
    "roll_deg": ("roll", 180.0 / math.pi),
    "roll_rate_deg_s": ("roll_rate", 180.0 / math.pi),
    "pitch_deg": ("pitch", 180.0 / math.pi),
    "pitch_rate_deg_s": ("pitch_rate", 180.0 / math.pi),
    "heave_acc_m_s2": ("heave_acc", 1.0),
}
_ISO_COLUMNS = {  # metrics key -> (column, weighting, axis for the Table 2.1 factor)
    "vertical_acc_wk_m_s2": ("heave_acc", "Wk", "vertical"),
    "roll_acc_we_rad_s2": ("roll_acc", "We", "roll"),
    "pitch_acc_we_rad_s2": ("pitch_acc", "We", "pitch"),
}


# --------------------------------------------------------------------------------------------
# RMS
# --------------------------------------------------------------------------------------------
def rms(x: np.ndarray) -> float:
    """Root mean square of the samples of ``x``.

    Parameters
    ----------
    x : array_like
        Samples (any shape; all elements are used).

    Returns
    -------
    float
        ``sqrt(mean(x**2))``; ``nan`` for an empty array.
    """
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.square(a))))


# --------------------------------------------------------------------------------------------
# ISO 2631-1 frequency weightings
# --------------------------------------------------------------------------------------------
def _parameters(name: str) -> WeightingParameters:
    try:
        return ISO2631_PARAMETERS[name]
    except KeyError:
        raise ValueError(
            f"unknown ISO 2631-1 weighting {name!r}; expected one of {sorted(ISO2631_PARAMETERS)}"
        ) from None


def _factor_polys(p: WeightingParameters, warp=lambda w: w) -> list[tuple[np.ndarray, np.ndarray]]:
    """The four Annex A factors as (num, den) polynomials in s (highest power first).

    ``warp`` maps each corner angular frequency (rad/s) before it is used (prewarping).
    """
    w1, w2 = warp(2 * math.pi * p.f1), warp(2 * math.pi * p.f2)
    factors = [
        # Annex A band-limiting high-pass H_h (2nd-order Butterworth at f1).
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / p.q1, w1 * w1])),
        # Annex A band-limiting low-pass H_l (2nd-order Butterworth at f2).
        (np.array([w2 * w2]), np.array([1.0, w2 / p.q2, w2 * w2])),
    ]
    # Annex A acceleration-velocity transition H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2).
    if math.isfinite(p.f4):
        w4 = warp(2 * math.pi * p.f4)
        num = np.array([1.0 / warp(2 * math.pi * p.f3), 1.0]) if math.isfinite(p.f3) else np.array([1.0])
        factors.append((num, np.array([1.0 / (w4 * w4), 1.0 / (p.q4 * w4), 1.0])))
    # Annex A upward step H_s = (1 + s/(Q5 w5) + s^2/w5^2)/(...) * (w5/w6)^2, written monic in s.
    if math.isfinite(p.f5) and math.isfinite(p.f6):
        w5, w6 = warp(2 * math.pi * p.f5), warp(2 * math.pi * p.f6)
        factors.append((np.array([1.0, w5 / p.q5, w5 * w5]), np.array([1.0, w6 / p.q6, w6 * w6])))
    return factors


def iso2631_factors(name: WeightingName) -> list[tuple[np.ndarray, np.ndarray]]:
    """The analog factors H_h, H_l, H_t[, H_s] of an ISO 2631-1 weighting.

    Parameters
    ----------
    name : {"Wk", "We"}
        Weighting.

    Returns
    -------
    list of (num, den)
        Polynomial coefficients in s, highest power first, one pair per factor of
        ISO 2631-1:1997 Annex A (W_e has no upward step, so three factors).
    """
    return _factor_polys(_parameters(name))


def iso2631_weighting(name: WeightingName) -> signal.ZerosPolesGain:
    """The analog ISO 2631-1:1997 Annex A frequency weighting W(s) = H_h H_l H_t H_s.

    Parameters
    ----------
    name : {"Wk", "We"}
        ``"Wk"`` vertical acceleration, ``"We"`` rotational acceleration.

    Returns
    -------
    scipy.signal.ZerosPolesGain
        Continuous-time system (an ``scipy.signal.lti``), in zeros/poles/gain form because the
        expanded 8th-order polynomial spans many decades; ``.to_tf()`` gives (num, den).
    """
    zeros: list[complex] = []
    poles: list[complex] = []
    gain = 1.0
    for num, den in iso2631_factors(name):
        zeros.extend(np.roots(num))
        poles.extend(np.roots(den))
        gain *= num[0] / den[0]
    return signal.ZerosPolesGain(np.array(zeros), np.array(poles), gain)


def weighting_magnitude(name: WeightingName, f_hz: np.ndarray) -> np.ndarray:
    """Analytic magnitude |W(j 2 pi f)| of an ISO 2631-1 weighting.

    Parameters
    ----------
    name : {"Wk", "We"}
        Weighting.
    f_hz : array_like
        Frequencies in Hz.

    Returns
    -------
    numpy.ndarray
        Magnitude (dimensionless weighting factor, not dB), same shape as ``f_hz``.
    """
    s = 2j * math.pi * np.asarray(f_hz, dtype=float)
    h = np.ones_like(s)
    for num, den in iso2631_factors(name):
        h = h * np.polyval(num, s) / np.polyval(den, s)
    return np.abs(h)


def weighting_sos(name: WeightingName, fs: float) -> np.ndarray:
    """Digital second-order sections of an ISO 2631-1 weighting at sample rate ``fs``.

    Each Annex A factor becomes one section by the bilinear transform after prewarping each of
    its corner frequencies, ``w -> 2 fs tan(w / (2 fs))``, so that every corner is exact.

    Parameters
    ----------
    name : {"Wk", "We"}
        Weighting.
    fs : float
        Sample rate in Hz; must exceed twice the largest corner (2 * 100 Hz).

    Returns
    -------
    numpy.ndarray
        ``(n_sections, 6)`` array for ``scipy.signal.sosfilt``.

    Raises
    ------
    ValueError
        If a corner frequency of the weighting is not below the Nyquist frequency.
    """
    p = _parameters(name)
    fs = float(fs)
    corners = [f for f in (p.f1, p.f2, p.f3, p.f4, p.f5, p.f6) if math.isfinite(f)]
    if not fs > 2.0 * max(corners):
        raise ValueError(
            f"sample rate {fs:g} Hz is too low for the ISO 2631-1 {name} weighting: "
            f"its corner at {max(corners):g} Hz must lie below the Nyquist frequency "
            f"(need fs > {2 * max(corners):g} Hz)"
        )

    def prewarp(w: float) -> float:
        return 2.0 * fs * math.tan(w / (2.0 * fs))

    rows = []
    for num, den in _factor_polys(p, prewarp):
        b, a = signal.bilinear(num, den, fs=fs)
        b = np.concatenate([np.zeros(3 - b.size), b]) if b.size < 3 else b
        a = np.concatenate([np.zeros(3 - a.size), a]) if a.size < 3 else a
        rows.append(np.concatenate([b / a[0], a / a[0]]))
    return np.array(rows)


def weighted_signal(x: np.ndarray, fs: float, name: WeightingName) -> np.ndarray:
    """Frequency-weighted time signal a_w(t) (ISO 2631-1 clause 6.4, Annex A).

    Parameters
    ----------
    x : array_like
        Uniformly sampled acceleration (m/s^2 or rad/s^2), 1-D.
    fs : float
        Sample rate in Hz (> 200 Hz, see :func:`weighting_sos`).
    name : {"Wk", "We"}
        Weighting.

    Returns
    -------
    numpy.ndarray
        Weighted signal, same length as ``x``; the filter starts from rest.
    """
    return signal.sosfilt(weighting_sos(name, fs), np.asarray(x, dtype=float))


def weighted_rms(x: np.ndarray, fs: float, name: WeightingName) -> float:
    """Frequency-weighted RMS acceleration over the whole record, thesis eq. (2.2).

    a_w = [ (1/T) * integral_0^T a_w(t)^2 dt ]^(1/2)  (ISO 2631-1 eq. 1; the square of a_w(t) is
    lost in the thesis's typesetting of eq. 2.2).  With uniform sampling the integral mean is the
    sample mean.

    Parameters
    ----------
    x : array_like
        Uniformly sampled acceleration, 1-D.
    fs : float
        Sample rate in Hz.
    name : {"Wk", "We"}
        Weighting.

    Returns
    -------
    float
        Weighted RMS in the unit of ``x`` (no axis multiplying factor applied).
    """
    return rms(weighted_signal(x, fs, name))


# --------------------------------------------------------------------------------------------
# Improvements
# --------------------------------------------------------------------------------------------
#: metric values below this (in the metrics' units: deg, deg/s, m/s^2, rad/s^2) are rounding noise, not motion
NUMERICAL_ZERO = 1e-9


def improvement_percent(passive: float, controlled: float) -> float:
    """Percent improvement of a controlled metric over the passive one (thesis Table 6.3).

    Parameters
    ----------
    passive : float
        Metric of the passive vehicle (smaller is better).
    controlled : float
        Same metric of the controlled vehicle.

    Returns
    -------
    float
        ``(passive - controlled) / passive * 100``: positive when the controller reduced the
        metric, negative when it made it worse; ``nan`` when there is no reference: ``passive`` missing,
        not finite, or below :data:`NUMERICAL_ZERO` (e.g. the pitch of a symmetric car in a flat turn, which is
        rounding noise, ~1e-16), where a percentage would be meaningless.
    """
    try:
        passive, controlled = float(passive), float(controlled)
    except (TypeError, ValueError):
        return float("nan")
    if not (math.isfinite(passive) and math.isfinite(controlled)) or abs(passive) < NUMERICAL_ZERO:
        return float("nan")
    return (passive - controlled) / passive * 100.0


def improvements(passive_metrics: Mapping, controlled_metrics: Mapping) -> dict:
    """Percent improvement of every ``rms`` and ``iso2631`` entry of two metrics dicts.

    Parameters
    ----------
    passive_metrics, controlled_metrics : dict
        Results of :func:`compute_metrics` for the passive and the controlled run.

    Returns
    -------
    dict
        ``{"rms": {key: percent, ...}, "iso2631": {key: percent, ...}}`` with the keys of the
        passive metrics.

    Raises
    ------
    ValueError
        If the controlled metrics lack an entry of the passive ones.
    """
    out: dict[str, dict[str, float]] = {}
    for section in ("rms", "iso2631"):
        out[section] = {}
        for key, value in passive_metrics[section].items():
            try:
                other = controlled_metrics[section][key]
            except KeyError:
                raise ValueError(f"controlled metrics have no entry {section}.{key}") from None
            out[section][key] = improvement_percent(value, other)
    return out


# --------------------------------------------------------------------------------------------
# Constraints
# --------------------------------------------------------------------------------------------
def _field(result: np.ndarray, name: str) -> np.ndarray:
    return np.asarray(result[name], dtype=float)


def constraint_violations(
    result: np.ndarray,
    c_min: float,
    c_max: float,
    arb_force_limit: float,
    *,
    rel_tol: float = 1e-9,
) -> dict:
    """Count recorded samples that violate an actuator constraint.

    A sample (row) counts once if any of the following holds at any corner/axle:

    * an actual damper coefficient ``damper_c_p`` lies outside ``[c_min, c_max]``
      (thesis eq. 5.3), with a tolerance of ``rel_tol * c_max``;
    * a damper force has the wrong sign for its deflection velocity, i.e. the damper would
      deliver power (thesis eq. 5.1, dissipativity): ``damper_f_p * defl_rate_p < 0`` beyond
      ``rel_tol * c_max * defl_rate_p**2`` (the round-off of ``F = c * v``);
    * ``|arb_f_a|`` exceeds ``arb_force_limit * (1 + rel_tol)``.

    Parameters
    ----------
    result : numpy structured array
        Recorded run with fields ``damper_c_*``, ``damper_f_*``, ``defl_rate_*`` (corners fl, fr,
        rl, rr) and ``arb_f_front``, ``arb_f_rear``.
    c_min, c_max : float
        Damping coefficient range in N*s/m.
    arb_force_limit : float
        Largest admissible anti-roll-bar actuator force magnitude in N.
    rel_tol : float, optional
        Relative tolerance, see above.

    Returns
    -------
    dict
        ``{"damper_c_min": float, "damper_c_max": float, "violations": int}`` — smallest and
        largest recorded damper coefficient over all corners and samples, and the number of
        violating samples — plus the per-kind sample counts ``"c_range_violations"``,
        ``"active_force_violations"`` and ``"arb_limit_violations"``.
    """
    c = np.column_stack([_field(result, n) for n in _DAMPER_C])
    f = np.column_stack([_field(result, n) for n in _DAMPER_F])
    v = np.column_stack([_field(result, n) for n in _DEFL_RATE])
    arb = np.column_stack([_field(result, n) for n in _ARB_F])

    c_tol = rel_tol * abs(c_max)
    bad_c = ((c < c_min - c_tol) | (c > c_max + c_tol)).any(axis=1)
    # thesis (5.1): c_min v <= F <= c_max v (v > 0), reversed for v <= 0  =>  F v >= 0.
    bad_sign = (f * v < -rel_tol * abs(c_max) * v * v).any(axis=1)
    bad_arb = (np.abs(arb) > arb_force_limit * (1.0 + rel_tol)).any(axis=1)

    return {
        "damper_c_min": float(np.min(c)) if c.size else float("nan"),
        "damper_c_max": float(np.max(c)) if c.size else float("nan"),
        "violations": int(np.count_nonzero(bad_c | bad_sign | bad_arb)),
        "c_range_violations": int(np.count_nonzero(bad_c)),
        "active_force_violations": int(np.count_nonzero(bad_sign)),
        "arb_limit_violations": int(np.count_nonzero(bad_arb)),
    }


# --------------------------------------------------------------------------------------------
# Whole-run metrics
# --------------------------------------------------------------------------------------------
def required_columns() -> list[str]:
    """Columns :func:`compute_metrics` reads from a result table.

    Returns
    -------
    list of str
        ``"time"`` followed by the signal names of :mod:`plant.signals` that are used.
    """
    cols = ["time"]
    cols += [col for col, _ in _RMS_COLUMNS.values()]
    cols += [col for col, _, _ in _ISO_COLUMNS.values()]
    cols += _DAMPER_C + _DAMPER_F + _DEFL_RATE + _ARB_F
    return list(dict.fromkeys(cols))


def _check_columns(names: Sequence[str] | None, where: str,
                   required: Sequence[str] | None = None) -> None:
    have = set(names or ())
    missing = [c for c in (required_columns() if required is None else required) if c not in have]
    if missing:
        raise ValueError(f"{where} lacks required column(s): {', '.join(missing)}")


def sample_rate(time: np.ndarray) -> float:
    """Sample rate of a uniformly sampled time column.

    Parameters
    ----------
    time : array_like
        Sample times in s, strictly increasing with a constant step.

    Returns
    -------
    float
        ``1 / dt`` in Hz.

    Raises
    ------
    ValueError
        If there are fewer than two samples or the step is not constant (relative spread of the
        steps above 1e-3) or not positive.
    """
    t = np.asarray(time, dtype=float)
    if t.size < 2:
        raise ValueError(f"need at least 2 samples to determine the sample rate, got {t.size}")
    dt = np.diff(t)
    mean_dt = (t[-1] - t[0]) / (t.size - 1)
    if not (mean_dt > 0 and np.all(np.abs(dt - mean_dt) <= _UNIFORM_DT_RTOL * mean_dt)):
        raise ValueError(
            "time column is not uniformly sampled "
            f"(steps between {dt.min():.6g} s and {dt.max():.6g} s); "
            "ISO 2631-1 weighting needs a constant sample interval"
        )
    return float(1.0 / mean_dt)


def compute_metrics(
    result: np.ndarray,
    *,
    scenario: str,
    controller: str,
    step_size_s: float,
    stop_time_s: float,
    c_min: float,
    c_max: float,
    arb_force_limit: float,
    wall_time_s: float,
    partial: bool,
    lateral=None,
) -> dict:
    """All metrics of one run, in the json-serialisable shape written to ``metrics.json``.

    Parameters
    ----------
    result : numpy structured array
        Recorded run: a uniformly sampled ``time`` column plus :func:`required_columns`.
    scenario, controller : str
        Names recorded in the output.
    step_size_s, stop_time_s : float
        Communication step and requested stop time of the run, s.
    c_min, c_max : float
        Damping coefficient range, N*s/m (for :func:`constraint_violations`).
    arb_force_limit : float
        Anti-roll-bar force limit, N.
    wall_time_s : float
        Wall-clock duration of the run, s.
    partial : bool
        True when the run stopped before ``stop_time_s`` (e.g. a simulator error).
    lateral : plant.scenario lateral manoeuvre, optional
        A steering-driven manoeuvre adds the ``"handling"`` block (:func:`cosim.study.handling.handling_metrics`:
        FMVSS 126 criteria of a sine with dwell, peak a_y / yaw rate / side slip, smallest tyre load).

    Returns
    -------
    dict
        ``{"scenario", "controller", "step_size_s", "stop_time_s",
        "rms": {"roll_deg", "roll_rate_deg_s", "pitch_deg", "pitch_rate_deg_s", "heave_acc_m_s2"},
        "iso2631": {"vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2"},
        "iso2631_factored": same keys with thesis Table 2.1 factors k = 1.0 / 0.63 / 0.40,
        "constraint": {"damper_c_min", "damper_c_max", "violations", ...},
        "run": {"wall_time_s", "real_time_factor", "partial", "simulated_time_s",
        "samples", "sample_rate_hz"}}``.
        RMS values are over the recorded samples (angles in degrees); ISO values are the
        weighted RMS of eq. (2.2) without axis factors.  ``real_time_factor`` is simulated time
        (recorded time span) divided by wall time, ``nan`` if ``wall_time_s <= 0``.

    Raises
    ------
    ValueError
        If a required column is missing or the time column is not uniformly sampled.
    """
    _check_columns(result.dtype.names, "result")
    time = _field(result, "time")
    fs = sample_rate(time)

    rms_values = {key: rms(_field(result, col)) * scale for key, (col, scale) in _RMS_COLUMNS.items()}
    iso = {key: weighted_rms(_field(result, col), fs, w) for key, (col, w, _) in _ISO_COLUMNS.items()}
    iso_factored = {key: AXIS_FACTORS[axis] * iso[key] for key, (_, _, axis) in _ISO_COLUMNS.items()}

    simulated = float(time[-1] - time[0])
    wall = float(wall_time_s)
    out = {
        "scenario": str(scenario),
        "controller": str(controller),
        "step_size_s": float(step_size_s),
        "stop_time_s": float(stop_time_s),
        "rms": {k: float(v) for k, v in rms_values.items()},
        "iso2631": {k: float(v) for k, v in iso.items()},
        "iso2631_factored": {k: float(v) for k, v in iso_factored.items()},
        "constraint": constraint_violations(result, c_min, c_max, arb_force_limit),
        "run": {
            "wall_time_s": wall,
            "real_time_factor": simulated / wall if wall > 0 else float("nan"),
            "partial": bool(partial),
            "simulated_time_s": simulated,
            "samples": int(time.size),
            "sample_rate_hz": fs,
        },
    }
    handling = handling_metrics(result, lateral)
    if handling is not None:
        out["handling"] = handling
    return out
