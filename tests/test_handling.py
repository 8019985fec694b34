"""Handling: Magic Formula tyre, two-track model, slowly increasing steer, the turn driver, FMVSS 126 criteria."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controllers.closed_loop import simulate_closed_loop
from controllers.passive import PassiveController
from cosim.study.handling import fmvss126_criteria, handling_metrics
from plant.fmvss126 import STANDARD_GRAVITY, slowly_increasing_steer
from plant.manoeuvre import SingleTrack
from plant.params import load_params
from plant.scenarios import resolve_scenario
from plant.signals import VEHICLE_OUTPUTS
from plant.tire import MagicFormulaTire
from plant.vehicle import EvaluationVehicle

P = load_params()
FRONT, REAR = MagicFormulaTire.axle_tires(P)
V = 80 / 3.6
OUT = {n: i for i, n in enumerate(VEHICLE_OUTPUTS)}


def _inputs(steer=0.0, speed=V, a_y=0.0):
    return [P.c_nominal] * 4 + [0.0, 0.0] + [0.0] * 8 + [0.0, a_y, steer, speed]


def _steady(car, steer, seconds=5.0, speed=V):
    u = _inputs(steer, speed)
    for _ in range(int(seconds / 1e-3)):
        car.step(u, 1e-3)
    return dict(zip(VEHICLE_OUTPUTS, car.outputs(u)))


# --- tyre --------------------------------------------------------------------------------------------------
def test_magic_formula_is_odd_peaks_at_d_and_its_slope_is_the_cornering_stiffness():
    fz = P.static_tire_loads[2]
    alphas = np.radians(np.linspace(-25, 25, 5001))
    f = np.array([REAR.lateral_force(a, fz) for a in alphas])
    np.testing.assert_allclose(f, -f[::-1], atol=1e-9)
    assert np.max(f) == pytest.approx(REAR.peak_force(fz), rel=1e-6)
    assert 5.0 < math.degrees(alphas[np.argmax(f)]) < 12.0           # passenger-car peak slip
    h = 1e-6
    assert REAR.lateral_force(h, fz) / h == pytest.approx(REAR.cornering_stiffness(fz), rel=1e-6)
    assert FRONT.cornering_stiffness(fz) == pytest.approx(P.handling_front_cornering_stiffness_scale
                                                          * REAR.cornering_stiffness(fz))


def test_load_sensitivity_makes_load_transfer_cost_axle_grip():
    fz0 = P.static_tire_loads[2]
    for d in (500.0, 1500.0, 3000.0):
        assert REAR.peak_force(fz0 + d) + REAR.peak_force(fz0 - d) < 2 * REAR.peak_force(fz0)
    # friction coefficient falls with load, cornering stiffness grows less than in proportion
    assert REAR.peak_force(8000.0) / 8000.0 < REAR.peak_force(4000.0) / 4000.0
    assert REAR.cornering_stiffness(8000.0) / 8000.0 < REAR.cornering_stiffness(4000.0) / 4000.0


def test_a_lifted_tyre_has_no_lateral_force():
    assert REAR.lateral_force(0.1, 0.0) == 0.0 and REAR.lateral_force(0.1, -50.0) == 0.0
    car = EvaluationVehicle(P, two_track=True)
    x = list(car.state)
    x[6] = 0.05            # front-left wheel 5 cm up against a flat road: the tyre is off the ground
    x[21] = 0.3            # a yaw rate, so every wheel has a slip angle
    _, corners = car.evaluate(x, _inputs(steer=0.05))
    assert corners["tire_f"][0] == 0.0 and corners["tire_fy"][0] == 0.0
    assert all(corners["tire_fy"][i] != 0.0 for i in (1, 2, 3))


# --- two-track model ---------------------------------------------------------------------------------------
def test_prescribed_mode_passes_a_y_through_and_has_no_lateral_states():
    car = EvaluationVehicle(P)
    u = _inputs(steer=0.1, a_y=3.0)
    for _ in range(500):
        car.step(u, 1e-3)
    y = car.outputs(u)
    assert y[OUT["a_y_cg"]] == 3.0 and car.state[20:] == [0.0] * 4
    assert y[OUT["yaw_rate"]] == 0.0 and y[OUT["tire_fy_fl"]] == 0.0
    assert y[OUT["roll"]] > 0.0              # M h a_y rolls the body, left side up


def test_linear_range_agrees_with_the_single_track_model():
    """A 0.5 deg road-wheel step at 80 km/h: two-track yaw rate and a_y vs the single-track model built from the
    same tyres at their static loads (the two-track adds roll and load transfer, second order at 0.1 g)."""
    steer = math.radians(0.5)
    st = SingleTrack.from_vehicle(P)
    ref = st.simulate(lambda t: steer if t > 0.0 else 0.0, V, 3.0)
    car = EvaluationVehicle(P, two_track=True)
    u = _inputs(steer)
    yaw, ay = [], []
    for _ in range(3000):
        car.step(u, 1e-3)
        y = car.outputs(u)
        yaw.append(y[OUT["yaw_rate"]])
        ay.append(y[OUT["a_y_cg"]])
    r_ss = st.lateral_acceleration_gain(V) * steer / V
    assert yaw[-1] == pytest.approx(r_ss, rel=0.02) and ay[-1] == pytest.approx(V * r_ss, rel=0.02)
    assert np.max(np.abs(np.array(yaw) - ref.yaw_rate[1:])) < 0.03 * r_ss


def test_steady_cornering_understeers_and_jacks_the_body_up():
    car = EvaluationVehicle(P, two_track=True)
    low = _steady(car, math.radians(0.5))
    car = EvaluationVehicle(P, two_track=True)
    high = _steady(car, math.radians(2.0))
    # a_y = v r in steady state; steer above the kinematic L/R (understeer), and more so at higher a_y
    for s, y in ((0.5, low), (2.0, high)):
        assert y["a_y_cg"] == pytest.approx(V * y["yaw_rate"], rel=1e-4)
        radius = V / y["yaw_rate"]
        assert math.radians(s) > P.wheelbase / radius
    k_low = (math.radians(0.5) - P.wheelbase * low["yaw_rate"] / V) / low["a_y_cg"]
    k_high = (math.radians(2.0) - P.wheelbase * high["yaw_rate"] / V) / high["a_y_cg"]
    assert 0.0 < k_low < k_high
    # left turn: left side up (positive roll), the outer (right) wheels loaded, the roll centres lift the body
    assert high["roll"] > 0.0 and high["tire_f_fr"] > high["tire_f_fl"] and high["tire_f_rr"] > high["tire_f_rl"]
    assert high["heave"] > 1e-4
    flat = EvaluationVehicle(P.replace(handling_roll_centre_height_front=0.0, handling_roll_centre_height_rear=0.0),
                             two_track=True)
    assert abs(_steady(flat, math.radians(2.0))["heave"]) < 0.1 * high["heave"]


def test_slowly_increasing_steer_finds_a_and_a_positive_understeer_gradient():
    sis = slowly_increasing_steer(P, V)
    assert 22.0 < sis.handwheel_a_deg < 30.0  # measured 26.2 deg (FMVSS 126 S7.6: A at 0.3 g, to 0.1 deg)
    assert sis.road_wheel_a_rad == pytest.approx(math.radians(sis.handwheel_a_deg) / P.handling_steering_ratio)
    assert sis.understeer_gradient_deg_g > 0.0
    lin = SingleTrack.from_vehicle(P).steady_state_steer(0.3 * STANDARD_GRAVITY, V)
    # above the linear single-track model's steer at 0.3 g (the tyres' load sensitivity adds understeer under
    # lateral load transfer): measured 1.147 times it
    assert 1.05 < sis.road_wheel_a_rad / lin < 1.25
    assert sis.a_y_m_s2.max() >= 0.5 * STANDARD_GRAVITY


# --- manoeuvres through the closed loop --------------------------------------------------------------------
@pytest.fixture(scope="module")
def turn_run():
    return simulate_closed_loop(PassiveController(P), resolve_scenario("turn-180-steer"), P, active_arb=False)


def test_the_steered_turn_holds_the_radius_a_y_is_v2_over_r(turn_run):
    sc = resolve_scenario("turn-180-steer")
    t = turn_run["time"]
    plateau = (t > 5.0) & (t < 12.0)
    a_target = sc.speed_m_s ** 2 / sc.lateral.radius_m
    assert np.mean(turn_run["a_y_cg"][plateau]) == pytest.approx(a_target, rel=5e-3)
    assert np.mean(sc.speed_m_s / turn_run["yaw_rate"][plateau]) == pytest.approx(sc.lateral.radius_m, rel=5e-3)
    assert math.degrees(turn_run["yaw"][-1]) == pytest.approx(180.0, abs=0.5)
    assert np.all(turn_run["steer"][plateau] > P.wheelbase / sc.lateral.radius_m)     # understeer


def test_the_passive_car_passes_fmvss126_and_spins_without_the_front_grip_calibration():
    sc = resolve_scenario("sine-dwell")
    ok = handling_metrics(simulate_closed_loop(PassiveController(P), sc, P, active_arb=False), sc.lateral)
    assert ok["fmvss126_pass"] and ok["grip"]["wheel_lift_s"] == 0.0
    neutral = P.replace(handling_front_friction_scale=1.0)
    spin = handling_metrics(simulate_closed_loop(PassiveController(neutral), sc, neutral, active_arb=False),
                            sc.lateral)
    assert spin["yaw_rate_ratio_1_00s"] > 0.35 and not spin["fmvss126_pass"]


# --- FMVSS 126 criteria on synthetic signals -------------------------------------------------------------
def _synthetic(decay: bool):
    t = np.arange(0.0, 6.0, 1e-3)
    start, f, dwell = 1.0, 0.7, 0.5
    cos_s = start + 1 / f + dwell
    steer = np.where((t > start) & (t < start + 0.5 / f), 0.1,
                     np.where((t >= start + 0.5 / f) & (t < cos_s), -0.1, 0.0))
    r = np.where(t < start + 0.5 / f, 0.2 * (t > start), -0.5)             # reversal peak -0.5 rad/s
    if decay:
        r = np.where(t > cos_s, -0.5 * np.exp(-(t - cos_s) / 0.2), r)
    a_y = np.where(t >= start, 4.0, 0.0)                                   # constant 4 m/s^2 from BOS
    return t, r, a_y, steer, dict(start_s=start, frequency_hz=f, dwell_s=dwell)


def test_fmvss126_criteria_on_synthetic_runs():
    t, r, a_y, steer, kw = _synthetic(decay=True)
    c = fmvss126_criteria(t, r, a_y, steer, **kw)
    assert c["yaw_rate_ratio_1_00s"] == pytest.approx(math.exp(-5.0), rel=1e-3)
    assert c["reversal_peak_yaw_rate_deg_s"] == pytest.approx(math.degrees(-0.5))
    assert c["lateral_displacement_1_07s_m"] == pytest.approx(0.5 * 4.0 * 1.07 ** 2, rel=1e-3)
    assert c["fmvss126_pass"] is True
    t, r, a_y, steer, kw = _synthetic(decay=False)                         # still rotating: a spin
    spun = fmvss126_criteria(t, r, a_y, steer, **kw)
    assert spun["yaw_rate_ratio_1_00s"] == pytest.approx(1.0) and spun["fmvss126_pass"] is False
    early = t < 3.5                                                        # the run ends before COS + 1 s
    short = fmvss126_criteria(t[early], r[early], a_y[early], steer[early], **kw)
    assert math.isnan(short["yaw_rate_ratio_1_00s"]) and short["fmvss126_pass"] is False


def test_only_steering_driven_runs_have_handling_metrics():
    sc = resolve_scenario("turn-180")
    assert sc.lateral.drive == "a_y" and handling_metrics(np.zeros(3, dtype=[("time", float)]), sc.lateral) is None
    steered = resolve_scenario("sine-dwell").lateral
    with pytest.raises(ValueError, match="yaw_rate"):
        handling_metrics(np.zeros(3, dtype=[("time", float), ("steer", float)]), steered)
    full = simulate_closed_loop(PassiveController(P), resolve_scenario("sine-dwell"), P, active_arb=False,
                                stop_time=0.5)
    assert handling_metrics(full, steered) is not None
    assert handling_metrics(full, dataclasses.replace(steered, drive="a_y")) is None   # the 7-DOF comparison mode


def test_sample_many_does_not_advance_the_turn_driver():
    from plant.manoeuvre import Manoeuvre

    m = Manoeuvre.for_vehicle(resolve_scenario("turn-180-steer"), P)
    before = m.sample_many([0.0, 5.0, 10.0])
    assert m.driver.integral == 0.0 and np.array_equal(before, m.sample_many([0.0, 5.0, 10.0]))
    assert before[1, 2] == pytest.approx(m.lateral.steer(5.0)) and before[1, 1] == 0.0   # steered: no a_y input


# --- through the FMUs and the master ---------------------------------------------------------------------
def test_steered_turn_through_the_master_equals_the_in_process_loop(built_fmus):
    """Road (driver) <- vehicle yaw rate, vehicle two-track mode, H-inf controller measuring the car's a_y."""
    from controllers.registry import make_controller, synthesize
    from cosim.master.execution import simulate_system
    from cosim.study.car import car_system
    from cosim.study.experiment import RESULT_COLUMNS
    from cosim.study.spec import load_scenario_source

    source = load_scenario_source("turn-180-steer")
    run = simulate_system(car_system(built_fmus, "hinf-ca", scenario_text=source.text), stop_time=4.0,
                          step_size=1e-3, record=RESULT_COLUMNS, names="flat")
    assert not run.partial, run.error
    artifact, _, _ = synthesize("hinf-ca", P, built_fmus / "synthesis")
    ref = simulate_closed_loop(make_controller("hinf-ca", artifact, P), source.scenario, P, stop_time=4.0)
    for name in ("yaw_rate", "a_y_cg", "steer", "roll", "tire_fy_fr", "arb_cmd_front", "c_cmd_rl"):
        scale = max(1e-12, float(np.max(np.abs(ref[name]))))
        assert np.max(np.abs(run.samples[name] - ref[name])) <= 1e-9 * scale, name
    assert np.max(np.abs(run.samples["a_y_cg"])) > 3.0            # the car turns: a_y comes from the tyres


def test_cosim_run_of_the_sine_with_dwell_writes_the_handling_block(built_fmus, tmp_path):
    import json

    from cosim.cli import main

    assert main(["run", "--scenario", "sine-dwell", "--controller", "passive", "--fmu-dir", str(built_fmus),
                 "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    h = metrics["handling"]
    assert set(h) >= {"yaw_rate_ratio_1_00s", "yaw_rate_ratio_1_75s", "lateral_displacement_1_07s_m",
                      "fmvss126_pass"}
    assert h["fmvss126_pass"] is True and h["lateral_displacement_1_07s_m"] > 1.83
    assert metrics["iso2631"]["vertical_acc_wk_m_s2"] > 1e-3   # jacking forces heave the body in the manoeuvre
