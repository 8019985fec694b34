"""Metrics of a run: ISO 2631-1 weightings (analytic and digital), RMS, improvements, constraints,
the metrics dict and the result CSV reader."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

from cosim.master.results import read_csv
from cosim.study.metrics import (
    command_violations,
    compute_metrics,
    delivered_violations,
    force_shortfall,
    improvement_percent,
    improvements,
    required_columns,
)
from plant.iso2631 import (
    AXIS_FACTORS,
    iso2631_weighting,
    rms,
    weighted_rms,
    weighted_signal,
    weighting_magnitude,
    weighting_sos,
)
from plant.signals import COMMANDS, CORNERS, VEHICLE_OUTPUTS, per_corner

FS = 1000.0


# --------------------------------------------------------------------------------------------
# Independent derivation of the weightings, written out from ISO 2631-1:1997 Annex A
# --------------------------------------------------------------------------------------------
def _annex_a_magnitude(f: float, f1, f2, f3, f4, q4, f5=None, q5=None, f6=None, q6=None) -> float:
    """|H_h H_l H_t H_s| at f Hz, complex arithmetic on the Annex A formulas (Q1 = Q2 = 1/sqrt 2)."""
    s = complex(0.0, 2.0 * math.pi * f)
    q1 = q2 = 1.0 / math.sqrt(2.0)
    w1, w2, w3, w4 = (2.0 * math.pi * x for x in (f1, f2, f3, f4))
    h_h = 1.0 / (1.0 + w1 / (q1 * s) + (w1 / s) ** 2)          # high-pass, f1
    h_l = 1.0 / (1.0 + s / (q2 * w2) + (s / w2) ** 2)          # low-pass, f2
    h_t = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + (s / w4) ** 2)  # a-v transition
    h_s = 1.0
    if f5 is not None:                                            # upward step
        w5, w6 = 2.0 * math.pi * f5, 2.0 * math.pi * f6
        h_s = (1.0 + s / (q5 * w5) + (s / w5) ** 2) / (1.0 + s / (q6 * w6) + (s / w6) ** 2) * (w5 / w6) ** 2
    return abs(h_h * h_l * h_t * h_s)


_WK = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)
_WE = dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, q4=0.63)


@pytest.mark.parametrize("name, params", [("Wk", _WK), ("We", _WE)])
@pytest.mark.parametrize("f", [0.1, 0.4, 1.0, 2.37, 4.0, 8.0, 12.5, 31.5, 80.0, 250.0])
def test_weighting_magnitude_matches_independent_derivation(name, params, f):
    expected = _annex_a_magnitude(f, **params)
    assert weighting_magnitude(name, np.array([f]))[0] == pytest.approx(expected, rel=1e-10)


# ISO 2631-1:1997 Table 3 (W_k) and Table 4 (W_e), weighting factors x 1000 at the NOMINAL
# one-third-octave frequencies (at the exact 10^(n/10) Hz centres the formulas deviate up to 2 %,
# so the tables were evaluated at the nominal ones).  Not read from the standard itself: W_k as
# reproduced identically in several independent public repositories, W_e in one of them only
# (an "ISO2631Analyzer" script), the latter cross-checked by ZETLAB's published
# W_e(100 rad/s) = 0.06287 (test below).
_NOMINAL_F = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5,
              3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0]
_TABLE_WK = ["31.2", "48.6", "79.0", "121", "182", "263", "352", "418", "459", "477", "482", "484",
             "494", "531", "631", "804", "967", "1039", "1054", "1036", "988", "902", "768", "636",
             "513", "405", "314", "246", "186", "132"]
_TABLE_WE = ["62.5", "97.5", "159", "245", "368", "536", "723", "862", "939", "941", "880", "772",
             "632", "512", "409", "323", "253", "202", "160", "125", "100", "80.1", "62.5", "50.0",
             "39.9", "31.6", "24.7", "19.4", "14.8", "10.5"]


@pytest.mark.parametrize("name, table", [("Wk", _TABLE_WK), ("We", _TABLE_WE)])
def test_weighting_magnitude_matches_iso2631_tables(name, table):
    w = weighting_magnitude(name, np.array(_NOMINAL_F)) * 1000.0
    for f, printed, value in zip(_NOMINAL_F, table, w):
        decimals = len(printed.split(".")[1]) if "." in printed else 0
        half_unit = 0.5 * 10.0 ** (-decimals)
        # the printed value is the formula rounded to its precision (20 % slack), or within 0.1 %:
        # the W_k entry 768 at 16 Hz is 0.09 % below the formula's 768.7 in every copy found
        tol = max(1.2 * half_unit, 1e-3 * float(printed))
        assert abs(value - float(printed)) <= tol, (name, f, printed, value)


def test_weighting_spot_values():
    # ISO 2631-1 Table 3: W_k = 0.482 at 1 Hz, 1.054 at 6.3 Hz (peak region); ZETLAB: W_e(100 rad/s)
    assert weighting_magnitude("Wk", np.array([1.0]))[0] == pytest.approx(0.482, abs=6e-4)
    assert weighting_magnitude("Wk", np.array([6.3]))[0] == pytest.approx(1.054, abs=6e-4)
    assert weighting_magnitude("We", np.array([100.0 / (2 * math.pi)]))[0] == pytest.approx(0.06287, abs=6e-6)


@pytest.mark.parametrize("name", ["Wk", "We"])
def test_analog_lti_agrees_with_magnitude(name):
    f = np.array([0.2, 1.0, 5.0, 20.0, 80.0])
    _, h = signal.freqresp(iso2631_weighting(name), 2 * math.pi * f)
    np.testing.assert_allclose(np.abs(h), weighting_magnitude(name, f), rtol=1e-9)


# --------------------------------------------------------------------------------------------
# Digital realisation
# --------------------------------------------------------------------------------------------
def _steady_gain(name: str, f: float, fs: float = FS) -> float:
    """Amplitude ratio of the digital weighting for a unit sine after the start-up transient."""
    settle = 12.0                                   # >> 1/(zeta w) of the 0.4 Hz high-pass (0.56 s)
    periods = max(1, round(8.0 * f))                # measure over whole periods, >= ~8 s
    t = np.arange(int(round((settle + periods / f) * fs))) / fs
    y = weighted_signal(np.sin(2 * math.pi * f * t), fs, name)
    keep = t >= t[-1] + 1.0 / fs - periods / f
    tk, yk = t[keep], y[keep]
    basis = np.column_stack([np.sin(2 * math.pi * f * tk), np.cos(2 * math.pi * f * tk)])
    coef, *_ = np.linalg.lstsq(basis, yk, rcond=None)
    return float(np.hypot(*coef))


@pytest.mark.parametrize("name", ["Wk", "We"])
@pytest.mark.parametrize("f", [0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
def test_digital_gain_within_1_percent(name, f):
    analytic = weighting_magnitude(name, np.array([f]))[0]
    assert _steady_gain(name, f) == pytest.approx(analytic, rel=0.01)


@pytest.mark.parametrize("name", ["Wk", "We"])
@pytest.mark.parametrize("f", [50.0, 80.0])
def test_digital_gain_near_band_edge_within_2_percent(name, f):
    analytic = weighting_magnitude(name, np.array([f]))[0]
    assert _steady_gain(name, f) == pytest.approx(analytic, rel=0.02)


def test_digital_filter_is_second_order_sections():
    sos = weighting_sos("Wk", FS)
    assert sos.shape == (4, 6)
    assert np.allclose(sos[:, 3], 1.0)
    # all poles strictly inside the unit circle (stable despite the 0.4 Hz pole pair at 1 kHz)
    for row in sos:
        assert np.all(np.abs(np.roots(row[3:])) < 1.0)
    assert weighting_sos("We", FS).shape == (3, 6)


def test_sample_rate_below_twice_band_limit_rejected():
    with pytest.raises(ValueError, match="too low"):
        weighting_sos("Wk", 200.0)


def test_weighted_rms_of_sine():
    f, a = 5.0, 2.0
    t = np.arange(int(60 * FS)) / FS
    value = weighted_rms(a * np.sin(2 * math.pi * f * t), FS, "Wk")
    expected = a / math.sqrt(2) * weighting_magnitude("Wk", np.array([f]))[0]
    assert value == pytest.approx(expected, rel=0.01)


def test_unknown_weighting_rejected():
    with pytest.raises(ValueError, match="unknown"):
        weighting_magnitude("Wd", np.array([1.0]))


# --------------------------------------------------------------------------------------------
# RMS and improvements
# --------------------------------------------------------------------------------------------
def test_rms_of_sine_is_amplitude_over_sqrt2():
    t = np.arange(1000) / 1000.0
    assert rms(3.0 * np.sin(2 * math.pi * 4.0 * t)) == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)
    assert rms(np.full(7, -2.0)) == pytest.approx(2.0)


def test_improvement_percent():
    assert improvement_percent(2.0, 1.0) == pytest.approx(50.0)
    assert improvement_percent(2.0, 3.0) == pytest.approx(-50.0)
    assert improvement_percent(2.0, 2.0) == 0.0
    assert math.isnan(improvement_percent(0.0, 1.0))


def test_improvements_over_every_rms_and_iso_entry():
    passive = {"rms": {"roll_deg": 2.0, "pitch_deg": 1.0}, "iso2631": {"roll_acc_we_rad_s2": 4.0}}
    controlled = {"rms": {"roll_deg": 1.5, "pitch_deg": 1.1}, "iso2631": {"roll_acc_we_rad_s2": 1.0}}
    out = improvements(passive, controlled)
    assert out["rms"]["roll_deg"] == pytest.approx(25.0)
    assert out["rms"]["pitch_deg"] == pytest.approx(-10.0)
    assert out["iso2631"] == {"roll_acc_we_rad_s2": pytest.approx(75.0)}
    with pytest.raises(ValueError, match="pitch_deg"):
        improvements(passive, {"rms": {"roll_deg": 1.0}, "iso2631": {"roll_acc_we_rad_s2": 1.0}})


# --------------------------------------------------------------------------------------------
# Synthetic result tables
# --------------------------------------------------------------------------------------------
C_MIN, C_MAX, ARB_LIMIT = 500.0, 5000.0, 3000.0


def _result(n: int = 2001, fs: float = FS) -> np.ndarray:
    """A clean run: damper forces dissipative, coefficients in range, ARB forces in limit."""
    out = np.zeros(n, dtype=[("time", float)] + [(name, float) for name in VEHICLE_OUTPUTS + COMMANDS])
    t = np.arange(n) / fs
    out["time"] = t
    out["roll"] = 0.01 * np.sin(2 * math.pi * 1.0 * t)
    out["roll_rate"] = 0.02 * np.sin(2 * math.pi * 2.0 * t)
    out["pitch"] = 0.005 * np.sin(2 * math.pi * 1.0 * t)
    out["pitch_rate"] = 0.03 * np.sin(2 * math.pi * 1.0 * t)
    out["heave_acc"] = 1.5 * np.sin(2 * math.pi * 5.0 * t)
    out["roll_acc"] = 0.4 * np.sin(2 * math.pi * 1.0 * t)
    out["pitch_acc"] = 0.2 * np.sin(2 * math.pi * 2.0 * t)
    for i, (c, f, v) in enumerate(zip(per_corner("damper_c"), per_corner("damper_f"), per_corner("defl_rate"))):
        out[v] = 0.2 * np.sin(2 * math.pi * (1.0 + i) * t)
        out[c] = C_MIN + (C_MAX - C_MIN) * (0.5 + 0.5 * np.sin(2 * math.pi * 0.3 * t + i))
        out[f] = out[c] * out[v]
    out["arb_f_front"] = 0.9 * ARB_LIMIT * np.sin(2 * math.pi * 0.5 * t)
    out["arb_f_rear"] = -0.5 * ARB_LIMIT * np.sin(2 * math.pi * 0.5 * t)
    for c in CORNERS:  # commands that the actuators deliver exactly
        out[f"c_cmd_{c}"] = out[f"damper_c_{c}"]
    out["arb_cmd_front"], out["arb_cmd_rear"] = out["arb_f_front"], out["arb_f_rear"]
    return out


def test_clean_run_has_no_violations():
    r = _result()
    r["damper_c_fl"][3] = C_MIN          # exactly on the bounds is allowed
    r["damper_c_rr"][4] = C_MAX
    r["arb_f_rear"][5] = -ARB_LIMIT
    r["defl_rate_fr"][6] = 0.0           # no velocity, no force: not active
    r["damper_f_fr"][6] = 0.0
    r["defl_rate_rl"][7] = 1e-3          # tiny round-off of the wrong sign is tolerated
    r["damper_f_rl"][7] = -1e-15
    out = delivered_violations(r, C_MIN, C_MAX, ARB_LIMIT)
    assert out["delivered_violations"] == 0
    assert out["c_range_violations"] == out["active_force_violations"] == out["arb_limit_violations"] == 0
    assert out["damper_c_min"] == pytest.approx(C_MIN)
    assert out["damper_c_max"] == pytest.approx(C_MAX)


def test_each_kind_of_violation_is_counted_per_sample():
    r = _result(n=50)
    r["damper_c_fr"][2] = C_MIN - 1.0                    # coefficient below range
    r["damper_c_rl"][9] = C_MAX * 1.01                   # coefficient above range
    r["defl_rate_rr"][5] = 0.1                           # active force: F v < 0
    r["damper_f_rr"][5] = -50.0
    r["arb_f_front"][7] = 1.01 * ARB_LIMIT               # ARB force over the limit ...
    r["damper_c_fl"][7] = C_MAX + 100.0                  # ... and a coefficient too, same sample
    r["arb_f_rear"][11] = -1.5 * ARB_LIMIT
    out = delivered_violations(r, C_MIN, C_MAX, ARB_LIMIT)
    assert out["c_range_violations"] == 3                 # samples 2, 7, 9
    assert out["active_force_violations"] == 1            # sample 5
    assert out["arb_limit_violations"] == 2               # samples 7, 11
    assert out["delivered_violations"] == 5               # samples 2, 5, 7, 9, 11
    assert out["damper_c_min"] == pytest.approx(C_MIN - 1.0)
    assert out["damper_c_max"] == pytest.approx(C_MAX + 100.0)


ARB_RATE = 20e3  # N/s


def test_commands_inside_the_limits_and_rates_are_no_violation():
    r = _result()
    r["c_cmd_fl"][3], r["c_cmd_rr"][4] = C_MIN, C_MAX  # on the bounds
    r["arb_cmd_rear"] = -ARB_LIMIT  # held at the limit: no rate
    out = command_violations(r, C_MIN, C_MAX, ARB_LIMIT, ARB_RATE)
    assert out == {"violations": 0, "c_command_violations": 0, "arb_command_violations": 0, "arb_rate_violations": 0}


def test_each_kind_of_command_violation_is_counted_per_sample():
    r = _result(n=50)
    r["c_cmd_fr"][2] = -1e5                               # a negative coefficient (no damper delivers it)
    r["c_cmd_rl"][9] = math.nan                           # not a number
    r["arb_cmd_front"][20] = 1.01 * ARB_LIMIT             # force above the limit (and a rate step in and out)
    r["arb_cmd_rear"][30] = r["arb_cmd_rear"][29] + 25.0  # 25 N in 1 ms: 25 kN/s
    out = command_violations(r, C_MIN, C_MAX, ARB_LIMIT, ARB_RATE)
    assert out["c_command_violations"] == 2               # samples 2, 9
    assert out["arb_command_violations"] == 1             # sample 20
    # the 1.01 * limit jump makes samples 20 and 21 too fast; the 25 N step samples 30 and 31
    assert out["arb_rate_violations"] == 4
    assert out["violations"] == 2 + 1 + 4 - 1             # sample 20 counts once
    assert command_violations(r, C_MIN, C_MAX, ARB_LIMIT)["arb_rate_violations"] == 0  # no rate limit given


def test_force_shortfall_is_the_commanded_minus_the_delivered_force():
    r = _result()
    assert force_shortfall(r, active_arb=True)["arb_rms_n"] == 0.0
    assert force_shortfall(r, active_arb=True)["damper_peak_n"] < 1e-9  # commands delivered exactly
    r["c_cmd_fl"] = r["damper_c_fl"] + 100.0             # asks 100 N s/m more than delivered at every sample
    r["arb_cmd_front"] = 2.0 * r["arb_f_front"]           # asks twice the delivered ARB force
    out = force_shortfall(r, active_arb=True)
    gap = 100.0 * r["defl_rate_fl"]
    assert out["damper_rms_n"] == pytest.approx(np.sqrt(np.mean(gap ** 2)) / 2.0, rel=1e-12)  # 1 of 4 corners
    assert out["damper_peak_n"] == pytest.approx(np.max(np.abs(gap)), rel=1e-12)
    assert out["arb_peak_n"] == pytest.approx(np.max(np.abs(r["arb_f_front"])), rel=1e-12)
    assert 0 < out["arb_relative"] < 1
    assert math.isnan(force_shortfall(r, active_arb=False)["arb_rms_n"])  # passive torsion bars


_EXPECTED_SHAPE = {
    "scenario", "controller", "step_size_s", "stop_time_s", "rms", "iso2631", "constraint", "run",
}


def _plain(value) -> bool:
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return type(value) in (float, int, bool, str)


def test_compute_metrics_shape_and_values():
    r = _result()
    m = compute_metrics(r, scenario="two-bumps", controller="passive", step_size_s=0.001,
                        stop_time_s=2.0, c_min=C_MIN, c_max=C_MAX, arb_force_limit=ARB_LIMIT,
                        wall_time_s=0.5, partial=False)
    assert _EXPECTED_SHAPE <= set(m)
    assert set(m["rms"]) == {"roll_deg", "roll_rate_deg_s", "pitch_deg", "pitch_rate_deg_s", "heave_acc_m_s2"}
    assert set(m["iso2631"]) == {"vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2"}
    assert {"damper_c_min", "damper_c_max", "violations"} <= set(m["constraint"])
    assert {"wall_time_s", "real_time_factor", "partial"} <= set(m["run"])
    assert _plain(m)
    json.dumps(m, allow_nan=False)

    assert m["scenario"] == "two-bumps" and m["controller"] == "passive"
    assert m["rms"]["roll_deg"] == pytest.approx(math.degrees(0.01) / math.sqrt(2), rel=1e-3)
    assert m["rms"]["roll_rate_deg_s"] == pytest.approx(math.degrees(0.02) / math.sqrt(2), rel=1e-3)
    assert m["rms"]["heave_acc_m_s2"] == pytest.approx(1.5 / math.sqrt(2), rel=1e-3)
    assert m["iso2631"]["vertical_acc_wk_m_s2"] == pytest.approx(weighted_rms(r["heave_acc"], FS, "Wk"))
    assert m["iso2631"]["roll_acc_we_rad_s2"] == pytest.approx(weighted_rms(r["roll_acc"], FS, "We"))
    assert m["iso2631_factored"]["roll_acc_we_rad_s2"] == pytest.approx(
        AXIS_FACTORS["roll"] * m["iso2631"]["roll_acc_we_rad_s2"])
    assert m["iso2631_factored"]["pitch_acc_we_rad_s2"] == pytest.approx(
        0.40 * m["iso2631"]["pitch_acc_we_rad_s2"])
    assert m["constraint"]["violations"] == 0
    assert m["run"]["real_time_factor"] == pytest.approx(2.0 / 0.5)
    assert m["run"]["partial"] is False


def test_non_uniform_time_rejected():
    r = _result(n=100)
    r["time"][50:] += 0.0005
    with pytest.raises(ValueError, match="not uniformly sampled"):
        compute_metrics(r, scenario="s", controller="c", step_size_s=0.001, stop_time_s=0.1,
                        c_min=C_MIN, c_max=C_MAX, arb_force_limit=ARB_LIMIT, wall_time_s=1.0,
                        partial=False)


def test_missing_column_rejected_by_compute_metrics():
    r = _result(n=10)
    names = [n for n in r.dtype.names if n != "pitch_acc"]
    with pytest.raises(ValueError, match="pitch_acc"):
        compute_metrics(r[names], scenario="s", controller="c", step_size_s=0.001, stop_time_s=0.01,
                        c_min=C_MIN, c_max=C_MAX, arb_force_limit=ARB_LIMIT, wall_time_s=1.0,
                        partial=True)


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------
def _write_csv(path, result, quoted: bool, names=None):
    names = list(names or result.dtype.names)
    with open(path, "w") as fh:
        fh.write(",".join(f'"{n}"' if quoted else n for n in names) + "\n")
        for row in result:
            fh.write(",".join(repr(float(row[n])) for n in names) + "\n")


@pytest.mark.parametrize("quoted", [True, False])
def test_read_csv_round_trip(tmp_path, quoted):
    r = _result(n=20)
    path = tmp_path / "result.csv"
    _write_csv(path, r, quoted)
    back = read_csv(path, required=required_columns())
    assert back.dtype.names == r.dtype.names
    for n in r.dtype.names:
        np.testing.assert_array_equal(back[n], r[n])


def test_read_csv_names_missing_column(tmp_path):
    r = _result(n=5)
    path = tmp_path / "result.csv"
    _write_csv(path, r, quoted=True, names=[n for n in r.dtype.names if n != "damper_f_rl"])
    with pytest.raises(ValueError, match="damper_f_rl"):
        read_csv(path, required=required_columns())


def test_required_columns_are_recorded_signals():
    cols = required_columns()
    assert cols[0] == "time"
    assert set(cols[1:]) <= set(VEHICLE_OUTPUTS + COMMANDS)  # recorded vehicle outputs and controller commands
    assert {"heave_acc", "roll_acc", "pitch_acc", "damper_c_fl", "arb_f_rear", "c_cmd_fl", "arb_cmd_rear"} <= set(cols)


def test_improvement_is_undefined_against_a_numerically_zero_passive_value():
    """The pitch of a symmetric car in a flat turn is ~1e-16: no percentage against rounding noise."""
    from cosim.study.metrics import improvement_percent

    assert math.isnan(improvement_percent(1.25e-16, 1.6e-11))
    assert math.isnan(improvement_percent(float("nan"), 1.0))
    assert improvement_percent(2.0, 0.5) == 75.0


class _HostileController:
    """Commands no actuator can deliver: negative and huge coefficients, +-10 MN of ARB force, switched every 50 ms."""

    sample_time = 1e-3

    def reset(self) -> None:
        self.k = 0

    def step(self, measurements):
        self.k += 1
        s = 1.0 if (self.k // 50) % 2 else -1.0
        return [-1e5, 1e6, -1e5 * s, 1e5 * s, 1e7 * s, -1e7 * s]


def test_the_constraint_metric_counts_what_a_controller_commands_not_what_the_vehicle_delivers():
    """A controller commanding c = -1e5 N s/m and +-1e7 N of ARB force breaks every limit at every sample; the
    vehicle (which clips c and computes F = c zdef' itself) still delivers only admissible values (5.1)."""
    from controllers.closed_loop import simulate_closed_loop
    from plant.params import load_params
    from plant.scenarios import resolve_scenario

    p = load_params()
    res = simulate_closed_loop(_HostileController(), resolve_scenario("two-bumps"), p, active_arb=True,
                               stop_time=1.0)
    m = compute_metrics(res, scenario="two-bumps", controller="hostile", step_size_s=1e-3, stop_time_s=1.0,
                        c_min=p.damper_c_min, c_max=p.damper_c_max, arb_force_limit=p.arb_force_max,
                        arb_rate_limit=p.arb_force_rate_max, wall_time_s=1.0, partial=False)
    c = m["constraint"]
    assert c["violations"] == c["c_command_violations"] == c["arb_command_violations"] == len(res)
    assert c["arb_rate_violations"] == 20  # the +-1e7 N switches every 50 ms: 20 in 1 s
    assert c["delivered_violations"] == 0
    assert c["shortfall"]["arb_peak_n"] > 1e7 - p.arb_force_max
