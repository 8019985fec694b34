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
* a check of the actuator constraints on the controller's commands (damper coefficient range, anti-roll-bar
  force limit and rate), the force the vehicle did not deliver of what was commanded, and a physics check of
  the delivered values (the semi-active, dissipative constraint of thesis eq. 5.1);
* percent improvements relative to the passive vehicle (thesis Tables 6.3, 6.4, ...).

The ISO 2631-1 frequency weightings themselves are in :mod:`plant.iso2631` (shared with the controller designs).

Conventions: SI inside, units in the key names where they are not SI base units; all returned
values are plain Python ``float``/``int``/``bool`` so that a metrics dict is json-serialisable.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from plant.iso2631 import AXIS_FACTORS, rms, weighted_rms
from plant.signals import ARB_COMMANDS, DAMPER_COMMANDS, per_corner

from .handling import handling_metrics

__all__ = [
    "compute_metrics",
    "command_violations",
    "constraint_metrics",
    "delivered_violations",
    "force_shortfall",
    "improvement_percent",
    "improvements",
    "required_columns",
    "sample_rate",
]

# Tolerance on the sample spacing when deciding whether a record is uniformly sampled
# (relative to the mean step; CSV round-off is far below this, a changed step size far above).
_UNIFORM_DT_RTOL = 1e-3

_DAMPER_C = per_corner("damper_c")
_DAMPER_F = per_corner("damper_f")
_DEFL_RATE = per_corner("defl_rate")
_ARB_F = ["arb_f_front", "arb_f_rear"]
_C_CMD = DAMPER_COMMANDS
_ARB_CMD = ARB_COMMANDS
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


def delivered_violations(
    result: np.ndarray,
    c_min: float,
    c_max: float,
    arb_force_limit: float,
    *,
    rel_tol: float = 1e-9,
) -> dict:
    """Count recorded samples whose *delivered* actuator values violate a constraint (a physics check).

    The vehicle clips the coefficient and computes F = c zdef' itself, so no controller can make these
    non-zero; they prove the vehicle model enforces (5.1) and (5.3).  What a controller asks for is
    :func:`command_violations`.  A sample (row) counts once if any of the following holds at any corner/axle:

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
        ``{"damper_c_min": float, "damper_c_max": float, "delivered_violations": int}`` — smallest and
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
        "delivered_violations": int(np.count_nonzero(bad_c | bad_sign | bad_arb)),
        "c_range_violations": int(np.count_nonzero(bad_c)),
        "active_force_violations": int(np.count_nonzero(bad_sign)),
        "arb_limit_violations": int(np.count_nonzero(bad_arb)),
    }


def command_violations(
    result: np.ndarray,
    c_min: float,
    c_max: float,
    arb_force_limit: float,
    arb_rate_limit: float = math.inf,
    *,
    rel_tol: float = 1e-9,
) -> dict:
    """Count recorded samples where the controller's *commands* leave the actuator limits or rates.

    A sample counts once if any of the following holds:

    * a damping command ``c_cmd_p`` is outside ``[c_min, c_max]`` (thesis 5.3) or not finite;
    * an ARB force command ``|arb_cmd_a|`` exceeds ``arb_force_limit`` (thesis 2.1: 1.3 kN·m at the lever);
    * an ARB force command changes faster than ``arb_rate_limit`` between two samples
      (``|Δ arb_cmd_a / Δt|``; the first sample has no rate).

    Tolerances are ``rel_tol`` relative to each limit.

    Parameters
    ----------
    result : numpy structured array
        Recorded run with ``time``, ``c_cmd_*`` and ``arb_cmd_front``, ``arb_cmd_rear``.
    c_min, c_max : float
        Damping coefficient range [N s/m].
    arb_force_limit : float
        ARB force limit at the wheel [N]; ``inf`` for passive torsion bars (no ARB actuator).
    arb_rate_limit : float
        ARB force rate limit [N/s]; ``inf`` for none.
    rel_tol : float

    Returns
    -------
    dict
        ``"violations"`` (samples with any violation) and the per-kind counts ``"c_command_violations"``,
        ``"arb_command_violations"``, ``"arb_rate_violations"``.
    """
    c = np.column_stack([_field(result, n) for n in _C_CMD])
    arb = np.column_stack([_field(result, n) for n in _ARB_CMD])
    tol = rel_tol * abs(c_max)
    bad_c = (~np.isfinite(c) | (c < c_min - tol) | (c > c_max + tol)).any(axis=1)
    bad_arb = (~np.isfinite(arb) | (np.abs(arb) > arb_force_limit * (1.0 + rel_tol))).any(axis=1)
    bad_rate = np.zeros(len(result), dtype=bool)
    if len(result) > 1 and math.isfinite(arb_rate_limit):
        rate = np.abs(np.diff(arb, axis=0)) / np.diff(_field(result, "time"))[:, None]
        bad_rate[1:] = (rate > arb_rate_limit * (1.0 + rel_tol)).any(axis=1)
    return {
        "violations": int(np.count_nonzero(bad_c | bad_arb | bad_rate)),
        "c_command_violations": int(np.count_nonzero(bad_c)),
        "arb_command_violations": int(np.count_nonzero(bad_arb)),
        "arb_rate_violations": int(np.count_nonzero(bad_rate)),
    }


def force_shortfall(result: np.ndarray, active_arb: bool) -> dict:
    """How much of the commanded actuator force the vehicle did not deliver.

    Damper p: commanded force ``c_cmd_p zdef_p'`` (the force the command asks for at the present deflection
    velocity) minus the delivered ``damper_f_p`` — non-zero where the command is outside ``[c_min, c_max]``
    or the 30 Hz damper lag has not caught up.  ARB a: ``arb_cmd_a - arb_f_a`` (saturation, rate limit and
    5 Hz lag); not defined for passive torsion bars.  Force requests *inside* a controller, before its
    allocation, are not recorded: this is the shortfall at the vehicle's command inputs.

    Returns
    -------
    dict
        ``damper_rms_n``, ``damper_peak_n`` (over corners and samples), ``damper_relative`` (RMS shortfall over
        the RMS commanded force), and the same for ``arb_*`` (NaN without active ARBs).
    """
    c = np.column_stack([_field(result, n) for n in _C_CMD])
    v = np.column_stack([_field(result, n) for n in _DEFL_RATE])
    f = np.column_stack([_field(result, n) for n in _DAMPER_F])
    out = _shortfall("damper", c * v, f)
    if active_arb:
        out.update(_shortfall("arb", np.column_stack([_field(result, n) for n in _ARB_CMD]),
                              np.column_stack([_field(result, n) for n in _ARB_F])))
    else:
        out.update({"arb_rms_n": math.nan, "arb_peak_n": math.nan, "arb_relative": math.nan})
    return out


def _shortfall(kind: str, commanded: np.ndarray, delivered: np.ndarray) -> dict:
    gap = commanded - delivered
    scale = rms(commanded)
    return {f"{kind}_rms_n": rms(gap), f"{kind}_peak_n": float(np.max(np.abs(gap))) if gap.size else math.nan,
            f"{kind}_relative": rms(gap) / scale if scale > 0 else math.nan}


def constraint_metrics(result: np.ndarray, c_min: float, c_max: float, arb_force_limit: float,
                       arb_rate_limit: float = math.inf) -> dict:
    """The ``constraint`` block of metrics.json: command violations (the headline ``violations``), the
    delivered-value physics check, and the force shortfall (see the three functions above)."""
    out = delivered_violations(result, c_min, c_max, arb_force_limit)
    out.update(command_violations(result, c_min, c_max, arb_force_limit, arb_rate_limit))
    out["shortfall"] = force_shortfall(result, active_arb=math.isfinite(arb_force_limit))
    return out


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
    cols += _DAMPER_C + _DAMPER_F + _DEFL_RATE + _ARB_F + _C_CMD + _ARB_CMD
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
    arb_rate_limit: float = math.inf,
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
        Anti-roll-bar force limit, N; ``inf`` for passive torsion bars.
    wall_time_s : float
        Wall-clock duration of the run, s.
    partial : bool
        True when the run stopped before ``stop_time_s`` (e.g. a simulator error).
    lateral : plant.scenario lateral manoeuvre, optional
        A steering-driven manoeuvre adds the ``"handling"`` block (:func:`cosim.study.handling.handling_metrics`:
        FMVSS 126 criteria of a sine with dwell, peak a_y / yaw rate / side slip, smallest tyre load).
    arb_rate_limit : float
        Anti-roll-bar force rate limit, N/s, for the command check; ``inf`` for none.

    Returns
    -------
    dict
        ``{"scenario", "controller", "step_size_s", "stop_time_s",
        "rms": {"roll_deg", "roll_rate_deg_s", "pitch_deg", "pitch_rate_deg_s", "heave_acc_m_s2"},
        "iso2631": {"vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2"},
        "iso2631_factored": same keys with thesis Table 2.1 factors k = 1.0 / 0.63 / 0.40,
        "constraint": {"violations", "c_command_violations", "arb_command_violations", "arb_rate_violations",
        "delivered_violations", "damper_c_min", "damper_c_max", ..., "shortfall": {...}}`` (:func:`constraint_metrics`),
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
        "constraint": constraint_metrics(result, c_min, c_max, arb_force_limit, arb_rate_limit),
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
