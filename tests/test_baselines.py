"""Semi-active baselines (controllers.baselines): the switching rules, limits, a short nonlinear run, the FMUs."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.baselines import BASELINES, DEFAULT_GAINS, make_baseline
from controllers.closed_loop import simulate_closed_loop
from controllers.passive import PassiveController
from cosim.study.metrics import compute_metrics
from plant.params import load_params
from plant.scenario import load_scenario
from plant.scenarios import SCENARIO_DIR
from plant.signals import COMMANDS, MEASUREMENTS

P = load_params()
IDX = {n: MEASUREMENTS.index(n) for n in MEASUREMENTS}
VARIANTS = [("skyhook", {}), ("skyhook", {"on_off": True}), ("groundhook", {}), ("add", {}), ("sh-add", {})]


def _meas(heave_rate=0.0, roll=0.0, roll_rate=0.0, pitch_rate=0.0, wheel_v=0.0, defl_rate=0.0, a_y=0.0):
    m = [0.0] * len(MEASUREMENTS)
    m[IDX["heave_rate"]], m[IDX["roll"]] = heave_rate, roll
    m[IDX["roll_rate"]], m[IDX["pitch_rate"]] = roll_rate, pitch_rate
    m[IDX["a_y"]] = a_y
    for c in ("fl", "fr", "rl", "rr"):
        m[IDX[f"wheel_v_{c}"]] = wheel_v
        m[IDX[f"defl_rate_{c}"]] = defl_rate
    return m


finite = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=len(MEASUREMENTS), max_size=len(MEASUREMENTS)), st.sampled_from(range(5)))
def test_commands_within_the_limits(m, variant):
    name, opts = VARIANTS[variant]
    law = make_baseline(name, P, **opts)
    m = list(m)
    m[IDX["a_y"]] *= 5.0
    for _ in range(3):
        u = law.step(m)
        assert len(u) == len(COMMANDS)
        assert all(P.damper_c_min <= c <= P.damper_c_max for c in u[:4])
        assert all(abs(f) <= P.arb_force_max for f in u[4:])
        m = [x * 1.3 for x in m]


@pytest.mark.parametrize("vb", [-0.3, -0.01, 0.02, 0.4])
@pytest.mark.parametrize("vdef", [-0.2, -0.005, 0.003, 0.5])
def test_skyhook_on_off_is_hard_exactly_when_body_and_deflection_velocity_share_the_sign(vb, vdef):
    law = make_baseline("skyhook", P, on_off=True)
    u = law.step(_meas(heave_rate=vb, defl_rate=vdef))
    expected = P.damper_c_max if vb * vdef > 0 else P.damper_c_min
    assert u[:4] == [expected] * 4


def test_skyhook_uses_each_corner_velocity():
    """Roll rate alone: left corners (b > 0) move up, right corners down; pitch rate: rear up (a_rear > 0)."""
    law = make_baseline("skyhook", P, on_off=True)
    u = law.step(_meas(roll_rate=0.2, defl_rate=0.1))
    assert u[:4] == [P.damper_c_max, P.damper_c_min, P.damper_c_max, P.damper_c_min]
    u = law.step(_meas(pitch_rate=0.2, defl_rate=0.1))
    assert u[:4] == [P.damper_c_min, P.damper_c_min, P.damper_c_max, P.damper_c_max]
    assert law.corner_velocities(_meas(heave_rate=0.1, roll_rate=0.2, pitch_rate=0.3)) == pytest.approx(
        [0.1 + a * 0.3 + b * 0.2 for a, b in zip(P.corner_x, P.corner_y)])


def test_continuous_skyhook_delivers_the_sky_force_when_reachable():
    law = make_baseline("skyhook", P)
    vb, vdef = 0.05, 0.1
    c = law.step(_meas(heave_rate=vb, defl_rate=vdef))[0]
    assert c == pytest.approx(DEFAULT_GAINS.c_sky * vb / vdef) and P.damper_c_min < c < P.damper_c_max
    assert law.step(_meas(heave_rate=vb, defl_rate=1e-6))[0] == P.damper_c_max  # saturates
    assert law.step(_meas(heave_rate=vb, defl_rate=-vdef))[0] == P.damper_c_min  # sky force not dissipative


@pytest.mark.parametrize("vw", [-0.3, 0.2])
@pytest.mark.parametrize("vdef", [-0.2, 0.1])
def test_groundhook_is_hard_when_the_damper_can_push_the_wheel_against_its_velocity(vw, vdef):
    law = make_baseline("groundhook", P)
    u = law.step(_meas(wheel_v=vw, defl_rate=vdef, heave_rate=0.7))  # body velocity does not matter
    assert u[:4] == [P.damper_c_max if -vw * vdef > 0 else P.damper_c_min] * 4


@pytest.mark.parametrize("accelerate", [1.0, -1.0])
@pytest.mark.parametrize("vdef", [-0.2, 0.1])
def test_add_is_hard_when_body_acceleration_and_deflection_velocity_share_the_sign(accelerate, vdef):
    law = make_baseline("add", P)
    law.step(_meas(heave_rate=0.1, defl_rate=vdef))
    u = law.step(_meas(heave_rate=0.1 + accelerate * 1e-3, defl_rate=vdef))  # a = +-1 m/s^2 through the filter
    assert u[:4] == [P.damper_c_max if accelerate * vdef > 0 else P.damper_c_min] * 4


def test_acceleration_estimate_is_the_filtered_derivative():
    law = make_baseline("add", P)
    t = np.arange(0.0, 1.0, 1e-3)
    w = 2 * math.pi * 2.0
    for tk in t:
        law.step(_meas(heave_rate=math.sin(w * tk)))
    tau = 1.0 / (2 * math.pi * DEFAULT_GAINS.acc_filter_hz)
    h = 1.0 / complex(1.0, w * tau)  # 2 Hz well below the 30 Hz cut-off: nearly the true derivative
    expected = w * abs(h) * math.cos(w * t[-1] + np.angle(h))
    assert law._acc[0] == pytest.approx(expected, rel=0.03, abs=0.3)


def test_sh_add_switches_from_skyhook_to_add_above_the_crossover():
    law = make_baseline("sh-add", P)
    alpha = law.alpha[0]
    assert 6.0 < alpha < 12.0  # body invariant frequency ~1.4 Hz
    # slow motion (|a| < alpha |v|): Skyhook rule; v_b > 0, v_def > 0, a < 0 -> hard (ADD would say soft)
    law.reset()
    law.step(_meas(heave_rate=0.1, defl_rate=0.1))
    assert law.step(_meas(heave_rate=0.1 - 1e-4, defl_rate=0.1))[0] == P.damper_c_max
    # fast motion (|a| > alpha |v|): ADD rule; same signs, strong deceleration -> soft
    law.reset()
    law.step(_meas(heave_rate=0.1, defl_rate=0.1))
    assert law.step(_meas(heave_rate=0.1 - 2e-2, defl_rate=0.1))[0] == P.damper_c_min


def test_arb_law_opposes_roll_and_lateral_acceleration_and_saturates():
    law = make_baseline("skyhook", P)
    f, r = law.arb_forces(_meas(roll=0.01))
    assert f > 0 and r > 0 and f == pytest.approx(r)
    f, r = law.arb_forces(_meas(a_y=3.0))
    assert f + r == pytest.approx(DEFAULT_GAINS.arb_feedforward * P.mass * P.h_roll * 3.0 / (P.t_l + P.t_r))
    assert law.arb_forces(_meas(roll=1.0)) == (P.arb_force_max, P.arb_force_max)
    assert law.arb_forces(_meas(roll=-1.0)) == (-P.arb_force_max, -P.arb_force_max)


def test_arb_commands_reach_the_law_at_the_actuator_rate():
    """The commands follow the law's saturated request no faster than arb.force_rate_max (20 kN/s)."""
    law = make_baseline("skyhook", P)
    step = P.arb_force_rate_max * law.sample_time
    out = [law.step(_meas(roll=1.0))[4:] for _ in range(200)]
    assert out[0] == [step, step] and out[1] == [2 * step, 2 * step]
    assert out[-1] == [P.arb_force_max, P.arb_force_max]  # 3.1 kN reached after ~155 samples


def _metrics(res, scen, name, stop):
    return compute_metrics(res, scenario=scen.name, controller=name, step_size_s=1e-3, stop_time_s=stop,
                           c_min=P.damper_c_min, c_max=P.damper_c_max, arb_force_limit=P.arb_force_max,
                           arb_rate_limit=P.arb_force_rate_max, wall_time_s=1.0, partial=False)


@pytest.fixture(scope="module")
def two_bumps_passive():
    scen = load_scenario(SCENARIO_DIR / "two-bumps.toml")
    return scen, _metrics(simulate_closed_loop(PassiveController(P), scen, P, active_arb=False, stop_time=4.0),
                          scen, "passive", 4.0)


@pytest.mark.parametrize("name, opts", VARIANTS)
def test_short_nonlinear_run_keeps_the_constraint_and_reduces_roll(two_bumps_passive, name, opts):
    scen, passive = two_bumps_passive
    res = simulate_closed_loop(make_baseline(name, P, **opts), scen, P, active_arb=True, stop_time=4.0)
    m = _metrics(res, scen, name, 4.0)
    assert m["constraint"]["violations"] == 0  # commands inside the damper range and the ARB force and rate limits
    assert m["rms"]["roll_deg"] < passive["rms"]["roll_deg"]
    assert m["rms"]["roll_rate_deg_s"] < passive["rms"]["roll_rate_deg_s"]


def test_registry_names():
    assert set(BASELINES) == {"skyhook", "groundhook", "add", "sh-add"}


def test_baseline_fmus_validate_and_skyhook_on_off_parameter(built_fmus):
    import fmpy
    from fmpy.validation import validate_fmu

    for mid in ("Skyhook", "Groundhook", "Add", "ShAdd"):
        assert validate_fmu(str(built_fmus / f"{mid}.fmu")) == []
    path = str(built_fmus / "Skyhook.fmu")
    inputs = np.array([(0.0, 0.1, 0.2), (1.0, 0.1, 0.2)], dtype=[("time", float), ("heave_rate", float),
                                                                  ("defl_rate_fl", float)])
    for on_off, expected in ((True, P.damper_c_max), (False, DEFAULT_GAINS.c_sky * 0.1 / 0.2)):
        res = fmpy.simulate_fmu(path, stop_time=0.01, step_size=1e-3, input=inputs,
                                start_values={"on_off": on_off}, output=["c_cmd_fl", "c_cmd_fr"])
        assert res["c_cmd_fl"][-1] == pytest.approx(expected)
        # defl_rate_fr = 0: v_b v_def = 0 -> on-off hard (Savaresi's >= 0), continuous soft (no sky force reachable)
        assert res["c_cmd_fr"][-1] == (P.damper_c_max if on_off else P.damper_c_min)
