"""ISO 2631-1:1997 frequency weightings W_k (vertical) and W_e (rotational), analog and digital (thesis 2.3).

The ride-comfort standard the car is judged by: :mod:`cosim.study.metrics` evaluates runs with these filters and
the controller designs may use them as performance weights.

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import signal

__all__ = ["AXIS_FACTORS", "ISO2631_PARAMETERS", "WeightingName", "WeightingParameters", "iso2631_factors",
           "iso2631_weighting", "rms", "weighted_rms", "weighted_signal", "weighting_magnitude", "weighting_sos"]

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
