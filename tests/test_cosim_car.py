"""The car through the master: co-simulation converges to a monolithic solve_ivp run; equilibrium; constraints."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.master.execution import simulate_system
from cosim.study.car import car_system
from cosim.study.experiment import RESULT_COLUMNS
from cosim.study.spec import load_scenario_source
from plant.manoeuvre import Manoeuvre, SingleTrack
from plant.params import load_params
from plant.road import RoadGenerator
from plant.vehicle import EvaluationVehicle

STOP = 4.0


def _cosim(fmu_dir, step, scenario="two-bumps", stop=STOP, algorithm="gauss-seidel"):
    source = load_scenario_source(scenario)
    system = car_system(fmu_dir, "passive", scenario_text=source.text)
    run = simulate_system(system, stop_time=stop, step_size=step, algorithm=algorithm,
                          record=RESULT_COLUMNS, names="flat")
    assert not run.partial, run.error
    return run.samples


@pytest.fixture(scope="module")
def reference():
    """The same equations in one process, integrated by solve_ivp (DOP853, tight tolerances)."""
    p = load_params()
    source = load_scenario_source("two-bumps")
    road = RoadGenerator(source.scenario, wheelbase_m=p.wheelbase, contact_length_m=p.contact_length)
    manoeuvre = Manoeuvre(source.scenario, SingleTrack.from_vehicle(p), p.wheelbase)
    car = EvaluationVehicle(p)
    commands = [p.c_nominal] * 4 + [0.0, 0.0]  # the passive controller's constant law

    def rhs(t, x):
        a_x, a_y, steer = manoeuvre.sample(t)
        return car.derivatives(x, commands + road.sample(t) + [a_x, a_y, steer, source.scenario.speed_m_s])

    t_eval = np.arange(0.0, STOP + 1e-9, 0.004)
    sol = solve_ivp(rhs, (0.0, STOP), car.state, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval,
                    max_step=2e-3)
    assert sol.success
    return sol.t, sol.y


def _error(result, reference, index, name):
    t_ref, y_ref = reference
    t = result["time"]
    y = np.interp(t_ref, t, result[name])
    return float(np.max(np.abs(y - y_ref[index])))


def test_cosimulation_converges_to_the_monolithic_solution(built_fmus, reference):
    steps = [4e-3, 2e-3, 1e-3]
    errors = {name: [] for name in ("heave", "roll", "pitch")}
    for h in steps:
        res = _cosim(built_fmus, h)
        for idx, name in ((0, "heave"), (2, "roll"), (4, "pitch")):
            errors[name].append(_error(res, reference, idx, name))
    for name, e in errors.items():
        orders = [math.log2(e[i] / e[i + 1]) for i in range(len(e) - 1)]
        # zero-order hold of the exchanged road values: first-order convergence in the communication step
        assert all(0.7 < q < 1.5 for q in orders), (name, e, orders)
        scale = np.max(np.abs(reference[1][{"heave": 0, "roll": 2, "pitch": 4}[name]]))
        assert e[-1] < 0.02 * scale, (name, e[-1], scale)


def test_flat_road_run_stays_at_static_equilibrium(built_fmus, tmp_path):
    scenario = tmp_path / "flat.toml"
    scenario.write_text('name = "flat"\nspeed_kmh = 50.0\nduration_s = 1.0\n')
    res = _cosim(built_fmus, 1e-3, scenario=str(scenario), stop=1.0)
    for name in ("heave", "roll", "pitch", "heave_acc", "roll_acc", "pitch_acc"):
        assert np.max(np.abs(res[name])) < 1e-12, name


def test_jacobi_and_gauss_seidel_agree_to_first_order(built_fmus):
    """The two algorithms differ by one step of delay on some connections, so their difference shrinks like h:
    halving the step halves it (error ratio 2 for a first-order method)."""
    diffs = []
    for h in (4e-3, 2e-3, 1e-3):
        gs = _cosim(built_fmus, h, stop=2.0)
        ja = _cosim(built_fmus, h, stop=2.0, algorithm="jacobi")
        every = round(4e-3 / h)  # compare at the common points t = 0, 4 ms, 8 ms, ...
        diffs.append(float(np.max(np.abs(gs["heave"][::every] - ja["heave"][::every]))))
    scale = float(np.max(np.abs(gs["heave"])))
    assert 0 < diffs[-1] < 0.02 * scale
    ratios = [diffs[0] / diffs[1], diffs[1] / diffs[2]]
    assert all(1.9 < r < 2.1 for r in ratios), ratios  # measured 1.99998 and 1.99999


def _controllers():
    from controllers.catalogue import CONTROLLERS

    return [n for n in CONTROLLERS if n != "passive"]


@pytest.mark.parametrize("controller", _controllers())
def test_every_controller_fmu_keeps_the_limits_and_reduces_roll_through_the_master(built_fmus, controller):
    """Each controller FMU on the vehicle FMU through the master: its commands inside the actuator limits and
    rates, what the vehicle delivers inside (5.1), and less roll than the passive car."""
    from cosim.study.metrics import compute_metrics

    p = load_params()
    source = load_scenario_source("two-bumps")
    runs = {}
    for name in ("passive", controller):
        system = car_system(built_fmus, name, scenario_text=source.text)
        run = simulate_system(system, stop_time=4.0, step_size=1e-3, record=RESULT_COLUMNS, names="flat")
        assert not run.partial, run.error
        runs[name] = compute_metrics(run.samples, scenario="two-bumps", controller=name, step_size_s=1e-3,
                                     stop_time_s=4.0, c_min=p.damper_c_min, c_max=p.damper_c_max,
                                     arb_force_limit=p.arb_force_max, arb_rate_limit=p.arb_force_rate_max,
                                     wall_time_s=1.0, partial=False)
    assert runs[controller]["constraint"]["violations"] == 0  # the controller's commands
    assert runs[controller]["constraint"]["delivered_violations"] == 0
    assert runs[controller]["rms"]["roll_deg"] < runs["passive"]["rms"]["roll_deg"]
    assert runs[controller]["rms"]["roll_rate_deg_s"] < runs["passive"]["rms"]["roll_rate_deg_s"]


def test_the_same_run_twice_is_bit_identical(built_fmus):
    a = _cosim(built_fmus, 1e-3, scenario="ramp", stop=1.5)
    b = _cosim(built_fmus, 1e-3, scenario="ramp", stop=1.5)
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name
