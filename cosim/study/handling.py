"""Handling metrics of a steering-driven run: FMVSS 126 sine-with-dwell criteria and a grip summary.

FMVSS 126 (49 CFR 571.126) for a sine with dwell of amplitude >= 5 A:

* lateral stability, S5.2.1 / S5.2.2: the yaw rate 1.0 s and 1.75 s after the completion of steer (COS) is at
  most 35 % and 20 % of the first peak yaw rate recorded after the steering wheel angle changes sign;
* responsiveness, S5.3: the lateral displacement of the centre of gravity 1.07 s after the beginning of steer
  (BOS) is at least 1.83 m for a vehicle of GVWR <= 3500 kg, computed (S7.11.3) by double integration of the
  lateral acceleration at the centre of gravity from BOS.

The yaw-rate ratios here are signed: the yaw rate at COS + t divided by the reversal peak, so a car still turning
in the reversal direction has a positive ratio and a car that has turned back a negative one (both below the
limit pass).  A car that spins keeps a ratio near 1.
"""
from __future__ import annotations

import math

import numpy as np

from plant.scenario import Lateral, SineDwell
from plant.signals import CORNERS

YAW_RATIO_LIMIT_1_00S = 0.35       # S5.2.1
YAW_RATIO_LIMIT_1_75S = 0.20       # S5.2.2
LATERAL_DISPLACEMENT_LIMIT_M = 1.83  # S5.3.1, GVWR <= 3500 kg
LATERAL_DISPLACEMENT_TIME_S = 1.07   # S5.3, after BOS

#: the result columns the handling metrics read
HANDLING_COLUMNS: tuple[str, ...] = ("time", "yaw_rate", "a_y_cg", "side_slip", "steer", "yaw") + tuple(
    f"tire_f_{c}" for c in CORNERS)

__all__ = ["fmvss126_criteria", "grip_summary", "handling_metrics"]


def fmvss126_criteria(time: np.ndarray, yaw_rate: np.ndarray, a_y: np.ndarray, steer: np.ndarray, *,
                      start_s: float, frequency_hz: float, dwell_s: float) -> dict:
    """The FMVSS 126 lateral-stability and responsiveness criteria of one sine-with-dwell run.

    Parameters
    ----------
    time, yaw_rate, a_y, steer
        Uniformly sampled run: time [s], yaw rate [rad/s], lateral acceleration of the CG [m/s²], road-wheel
        angle [rad].
    start_s, frequency_hz, dwell_s
        Begin of steer, sine frequency and dwell of the manoeuvre (plant.scenario.SineDwell).

    Returns
    -------
    dict
        ``yaw_rate_ratio_1_00s``, ``yaw_rate_ratio_1_75s``, ``lateral_displacement_1_07s_m``, ``fmvss126_pass``,
        the individual pass flags, the reversal peak yaw rate [deg/s] and the limits used.  Criteria whose time
        lies beyond the recorded run are NaN and do not pass.
    """
    t = np.asarray(time, dtype=float)
    r = np.asarray(yaw_rate, dtype=float)
    cos_s = start_s + 1.0 / frequency_hz + dwell_s
    # the first lobe's direction, and the reversal peak: the extreme yaw rate of the opposite sign after the
    # steering changes sign (BOS + half a period) and before COS
    first = (t > start_s) & (t < start_s + 0.5 / frequency_hz)
    lobe_sign = math.copysign(1.0, float(np.sum(steer[first]))) if np.any(first) else 1.0
    window = (t >= start_s + 0.5 / frequency_hz) & (t <= cos_s)
    peak = float(-lobe_sign * np.max(-lobe_sign * r[window])) if np.any(window) else math.nan

    def at(t_query: float, y: np.ndarray) -> float:
        return float(np.interp(t_query, t, y)) if t[0] <= t_query <= t[-1] else math.nan

    ratio_1 = at(cos_s + 1.0, r) / peak if peak else math.nan
    ratio_175 = at(cos_s + 1.75, r) / peak if peak else math.nan
    # S7.11.3: lateral displacement by double integration of a_y from BOS (trapezoidal rule), in the direction of
    # the first lobe
    from_bos = t >= start_s
    tb, ab = t[from_bos], np.asarray(a_y, dtype=float)[from_bos]
    if tb.size >= 2:
        v = np.concatenate([[0.0], np.cumsum(0.5 * (ab[1:] + ab[:-1]) * np.diff(tb))])
        y = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tb))])
        displacement = lobe_sign * at(start_s + LATERAL_DISPLACEMENT_TIME_S, np.interp(t, tb, y))
    else:
        displacement = math.nan
    pass_1 = bool(ratio_1 <= YAW_RATIO_LIMIT_1_00S)          # NaN compares False: not passed
    pass_175 = bool(ratio_175 <= YAW_RATIO_LIMIT_1_75S)
    pass_disp = bool(displacement >= LATERAL_DISPLACEMENT_LIMIT_M)
    return {
        "yaw_rate_ratio_1_00s": ratio_1,
        "yaw_rate_ratio_1_75s": ratio_175,
        "lateral_displacement_1_07s_m": displacement,
        "fmvss126_pass": pass_1 and pass_175 and pass_disp,
        "pass_yaw_rate_1_00s": pass_1,
        "pass_yaw_rate_1_75s": pass_175,
        "pass_lateral_displacement": pass_disp,
        "reversal_peak_yaw_rate_deg_s": math.degrees(peak),
        "limits": {"yaw_rate_ratio_1_00s": YAW_RATIO_LIMIT_1_00S, "yaw_rate_ratio_1_75s": YAW_RATIO_LIMIT_1_75S,
                   "lateral_displacement_1_07s_m": LATERAL_DISPLACEMENT_LIMIT_M},
    }


def grip_summary(result: np.ndarray) -> dict:
    """Peak lateral acceleration, yaw rate, side slip and steer, and the smallest tyre normal load of a run.

    ``wheel_lift_s`` is the total time any wheel had no normal load (no grip).  ``front_load_transfer_share`` is
    the front axle's part of the lateral load transfer |F_z,left - F_z,right| summed over the samples above 0.3 g
    (NaN if none): the larger it is, the more the front axle saturates first (understeer) — the ARB force split of
    a controller moves it.
    """
    t = result["time"]
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    loads = np.column_stack([result[f"tire_f_{c}"] for c in CORNERS])
    high = np.abs(result["a_y_cg"]) > 0.3 * 9.80665
    front = float(np.sum(np.abs(loads[high, 0] - loads[high, 1])))
    rear = float(np.sum(np.abs(loads[high, 2] - loads[high, 3])))
    return {
        "peak_a_y_m_s2": float(np.max(np.abs(result["a_y_cg"]))),
        "peak_yaw_rate_deg_s": math.degrees(float(np.max(np.abs(result["yaw_rate"])))),
        "peak_side_slip_deg": math.degrees(float(np.max(np.abs(result["side_slip"])))),
        "peak_steer_deg": math.degrees(float(np.max(np.abs(result["steer"])))),
        "min_tire_normal_load_n": float(np.min(loads)),
        "wheel_lift_s": float(np.sum(np.any(loads <= 0.0, axis=1)) * dt),
        "front_load_transfer_share": front / (front + rear) if front + rear > 0 else math.nan,
        "final_heading_deg": math.degrees(float(result["yaw"][-1])),
    }


def handling_metrics(result: np.ndarray, lateral: Lateral | None) -> dict | None:
    """The ``"handling"`` block of ``metrics.json`` for a steering-driven run, None otherwise.

    Parameters
    ----------
    result
        Recorded run with the vehicle's handling outputs (``yaw_rate``, ``a_y_cg``, ``side_slip``, ...) and the
        road's ``steer``.
    lateral
        The scenario's lateral manoeuvre; only ``drive = "steering"`` manoeuvres have handling metrics, and a
        sine with dwell adds the FMVSS 126 criteria (:func:`fmvss126_criteria`) at the top level of the block.
    """
    if lateral is None or getattr(lateral, "drive", "a_y") != "steering" or len(result) < 2:
        return None
    missing = [c for c in HANDLING_COLUMNS if c not in (result.dtype.names or ())]
    if missing:
        raise ValueError(f"no column '{missing[0]}' (needed for the handling metrics of a steering-driven run)")
    block: dict = {}
    if isinstance(lateral, SineDwell):
        block.update(fmvss126_criteria(result["time"], result["yaw_rate"], result["a_y_cg"], result["steer"],
                                       start_s=lateral.start_s, frequency_hz=lateral.frequency_hz,
                                       dwell_s=lateral.dwell_s))
    block["grip"] = grip_summary(result)
    return block
