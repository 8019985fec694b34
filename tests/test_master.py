"""Behaviour of the generic co-simulation master (cosim) on small generic test FMUs.

The FMUs come from tests/fixtures/cosimfx_*.py (built once per session by the
``cosim_test_fmus`` fixture): a source (sine/ramp/constant, Integer counter,
Boolean flag), a first-order lag/integrator with exact zero-order-hold steps,
a direct-feedthrough gain with Real/Integer/Boolean ports, and an FMU that
fails at a given time.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from cosim.master.algorithm import FixedStepAlgorithm, gauss_seidel_order
from cosim.master.errors import ConfigurationError, SimulationError
from cosim.master.execution import Execution, simulate_system
from cosim.master.observers import LastValueObserver, TimeSeriesObserver
from cosim.master.results import write_csv
from cosim.master.simulator import Simulator
from cosim.master.system import Component, Connection, System, connect

H = 0.01


@pytest.fixture(scope="module")
def fmus(cosim_test_fmus):
    return cosim_test_fmus


def chain(fmus, level=2.0, order=("src", "i1", "i2")):
    comps = {
        "src": Component("src", fmus["source"], {"level": level}),
        "i1": Component("i1", fmus["lag"]),
        "i2": Component("i2", fmus["lag"]),
    }
    return System([comps[n] for n in order], [connect("src.y_const", "i1.u"), connect("i1.x", "i2.u")])


# --- numerics and ordering ------------------------------------------------------------------------

def test_integrator_chain_matches_analytic_solution(fmus):
    c = 2.0
    gs = simulate_system(chain(fmus, c), stop_time=1.0, step_size=H).samples
    ja = simulate_system(chain(fmus, c), stop_time=1.0, step_size=H, algorithm="jacobi").samples
    t = gs["time"]
    assert len(t) == 101 and t[-1] == 1.0
    np.testing.assert_allclose(gs["i1.x"], c * t, rtol=0, atol=1e-12)
    # second integrator: Gauss-Seidel sees x1 at the end of the step, Jacobi at its start
    np.testing.assert_allclose(gs["i2.x"], c * (t**2 / 2 + H * t / 2), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ja["i2.x"], c * (t**2 / 2 - H * t / 2), rtol=0, atol=1e-12)
    assert abs(gs["i2.x"][-1] - c / 2) < c * H  # both within O(h) of c t^2/2


def test_first_order_lag_is_exact_at_the_samples(fmus):
    a, u, x0 = 3.0, 2.0, 0.5
    system = System(
        [Component("src", fmus["source"], {"level": u}), Component("lag", fmus["lag"], {"a": a, "x0": x0})],
        [connect("src.y_const", "lag.u")],
    )
    s = simulate_system(system, stop_time=1.0, step_size=H, record=["lag.x"]).samples
    t = s["time"]
    expected = u / a * (1 - np.exp(-a * t)) + x0 * np.exp(-a * t)
    np.testing.assert_allclose(s["lag.x"], expected, rtol=0, atol=1e-12)
    assert s.dtype.names == ("time", "lag.x")


def test_gauss_seidel_order_from_connection_graph():
    system = System(
        [Component(n, Path(f"{n}.fmu")) for n in ("road", "vehicle", "controller")],
        [connect("road.z", "vehicle.z"), connect("vehicle.a", "controller.a"), connect("controller.c", "vehicle.c")],
    )
    assert gauss_seidel_order(system) == ["road", "vehicle", "controller"]
    listed_backwards = System(list(reversed(system.components)), system.connections)
    # road has no feeders so it still goes first; the vehicle<->controller cycle is cut by listing order
    assert gauss_seidel_order(listed_backwards) == ["road", "controller", "vehicle"]


def test_jacobi_delays_a_direct_feedthrough_by_one_step(fmus):
    def system(listing):
        comps = {"src": Component("src", fmus["source"], {"slope": 1.5}),
                 "gain": Component("gain", fmus["gain"], {"k": 2.0})}
        return System([comps[n] for n in listing], [connect("src.y_ramp", "gain.u")])

    gs = simulate_system(system(["src", "gain"]), stop_time=0.5, step_size=H).samples
    gs_rev = simulate_system(system(["gain", "src"]), stop_time=0.5, step_size=H).samples
    ja = simulate_system(system(["src", "gain"]), stop_time=0.5, step_size=H, algorithm="jacobi").samples
    t = gs["time"]
    np.testing.assert_allclose(gs["gain.y"], 2.0 * 1.5 * t, rtol=0, atol=1e-12)  # no delay
    assert np.array_equal(gs["gain.y"], gs_rev["gain.y"])  # order comes from the graph, not the listing
    assert np.array_equal(ja["gain.y"][1:], gs["gain.y"][:-1])  # one step of delay


# --- values, types, parameters --------------------------------------------------------------------

def test_real_integer_boolean_connections_move_values(fmus):
    system = System(
        [Component("src", fmus["source"]), Component("gain", fmus["gain"], {"k": -3.0, "offset": 7})],
        [connect("src.y_ramp", "gain.u"), connect("src.count", "gain.n"), connect("src.flag", "gain.enable")],
    )
    s = simulate_system(system, stop_time=0.2, step_size=H).samples
    assert s["src.count"].dtype == np.int32 and s["gain.m"].dtype == np.int32
    assert s["src.flag"].dtype == np.bool_ and s["gain.disabled"].dtype == np.bool_
    assert list(s["src.count"]) == list(range(21))
    assert list(s["gain.m"]) == [2 * n + 7 for n in range(21)]
    assert list(s["gain.disabled"]) == [not f for f in s["src.flag"]]
    expected_y = np.where(s["src.flag"], -3.0 * s["src.y_ramp"], 0.0)
    np.testing.assert_array_equal(s["gain.y"], expected_y)


def test_parameters_and_start_values_are_applied(fmus):
    system = System([
        Component("src", fmus["source"], {"amplitude": 0.5, "omega": 3.0, "count_start": 5}),
        Component("gain", fmus["gain"], {"enable": False, "u": 4.0}),
    ])
    s = simulate_system(system, stop_time=0.3, step_size=H).samples
    np.testing.assert_allclose(s["src.y_sin"], 0.5 * np.sin(3.0 * s["time"]), rtol=0, atol=1e-14)
    assert s["src.count"][0] == 5 and s["src.count"][-1] == 35
    assert not s["gain.y"].any() and s["gain.disabled"].all()


def test_two_instances_of_one_fmu_keep_separate_state(fmus):
    system = System(
        [Component("src", fmus["source"], {"level": 2.0}),
         Component("ramp", fmus["lag"]),
         Component("decay", fmus["lag"], {"a": 1.0, "x0": 3.0})],
        [connect("src.y_const", "ramp.u")],
    )
    s = simulate_system(system, stop_time=1.0, step_size=H).samples
    np.testing.assert_allclose(s["ramp.x"], 2.0 * s["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["decay.x"], 3.0 * np.exp(-s["time"]), rtol=0, atol=1e-12)


def test_decimated_component_steps_every_nth_macro_step(fmus):
    system = System([Component("src", fmus["source"], {"slope": 1.0})])
    alg = FixedStepAlgorithm(0.1, decimation={"src": 3})
    obs = TimeSeriesObserver(["src.y_ramp", "src.count"])
    Execution(system, alg, stop_time=1.0, observers=[obs]).run()
    s = obs.result()
    # steps of 0.3 s starting at 0, 0.3, 0.6, and a last one shortened to end at 1.0
    assert list(s["src.count"]) == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 4]
    np.testing.assert_allclose(s["src.y_ramp"], [0, 0, 0, .3, .3, .3, .6, .6, .6, .9, 1.0], atol=1e-12)


def test_last_value_observer_matches_last_sample(fmus):
    last = LastValueObserver()
    series = TimeSeriesObserver()
    result = Execution(chain(fmus), FixedStepAlgorithm(H), stop_time=0.5, observers=[series, last]).run()
    row = result.samples[-1]
    assert last.time == row["time"] == 0.5
    assert last.values() == {n: row[n].item() for n in row.dtype.names[1:]}
    assert last.value("src", "count") == 50 and isinstance(last.value("src", "flag"), bool)


def test_simulator_typed_get_set_and_cleanup(fmus):
    with Simulator("g", fmus["gain"]) as sim:
        unzip = sim.unzip_dir
        assert sim.variable("n").type == "Integer" and sim.variable("y").causality == "output"
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.enter_initialization_mode()
        sim.set({"u": 1.5, "n": 4, "enable": True, "k": 2.0})
        sim.exit_initialization_mode()
        assert sim.get(["y", "m", "disabled"]) == [3.0, 8, False]
        with pytest.raises(ConfigurationError, match="'nosuch'"):
            sim.get_value("nosuch")
        with pytest.raises(ConfigurationError, match="g.n is Integer"):
            sim.set_value("n", 1.5)
        sim.do_step(0.0, 0.1)
        sim.terminate()
    assert not unzip.exists()


# --- errors ---------------------------------------------------------------------------------------

def failing_system(fmus, mode):
    return System(
        [Component("src", fmus["source"], {"level": 0.25}),
         Component("bad", fmus["faulty"], {"fail_time": 0.05, "mode": mode}),
         Component("lag", fmus["lag"])],
        [connect("src.y_const", "bad.u"), connect("src.y_const", "lag.u")],
    )


def check_failed_run(times, bad_y, error, status, reason):
    assert list(times) == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    np.testing.assert_allclose(bad_y, [0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    assert error.startswith(f"FMU 'bad': fmi2DoStep returned {status} at t=0.05 s: ")
    assert reason in error and "\n" not in error


def test_fmu_reporting_an_error_gives_partial_result_with_one_error_line(fmus):
    result = simulate_system(failing_system(fmus, mode=0), stop_time=1.0, step_size=H)
    assert result.partial
    check_failed_run(result.samples["time"], result.samples["bad.y"], result.error,
                     "fmi2Discard", "input u is out of range (0.25)")
    assert result.simulated_time_s == pytest.approx(0.05) and result.timing.steps == 5


def test_fmu_messages_still_reach_the_master_after_another_fmpy_user(fmus):
    # fmpy.simulate_fmu points FMPy's process-wide logger proxy at its own (soon freed) logger;
    # the master must point it back, or the next FMU message jumps into freed memory.
    import gc

    from fmpy import simulate_fmu

    simulate_fmu(str(fmus["lag"]), stop_time=0.05, output_interval=0.01, logger=lambda *a: None, validate=False)
    gc.collect()
    result = simulate_system(failing_system(fmus, mode=0), stop_time=1.0, step_size=H)
    assert result.error.endswith("input u is out of range (0.25)")


def test_python_exception_in_fmu_is_fatal_and_the_run_stops(fmus):
    # A Python exception inside a pythonfmu 0.7 FMU leaves its native wrapper with freed Python
    # objects; the master then calls nothing on that FMU (as FMI 2.0 demands after fmi2Fatal),
    # but the wrapper has been seen to corrupt the heap at interpreter exit now and then. So this
    # runs in a child process and only its printed result is checked, not its exit status.
    script = (
        "import json, sys\n"
        "from cosim.master.execution import simulate_system\n"
        "from tests.test_master import failing_system\n"
        "fmus = json.loads(sys.argv[1])\n"
        "r = simulate_system(failing_system(fmus, 1), stop_time=1.0, step_size=0.01)\n"
        "print('RESULT ' + json.dumps({'partial': r.partial, 'error': r.error,\n"
        "      'time': r.samples['time'].tolist(), 'bad_y': r.samples['bad.y'].tolist()}), flush=True)\n"
    )
    repo = Path(__file__).resolve().parents[1]
    arg = json.dumps({k: str(v) for k, v in fmus.items()})
    proc = subprocess.run([sys.executable, "-c", script, arg], cwd=repo, capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(repo)})
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, proc.stdout + proc.stderr
    out = json.loads(lines[-1][len("RESULT "):])
    assert out["partial"]
    check_failed_run(out["time"], out["bad_y"], out["error"], "fmi2Fatal", "RuntimeError('input u went bad (0.25)')")


def test_simulation_error_line_format():
    e = SimulationError("vehicle", "fmi2DoStep", 1.234, 3, ["input road_z_fl is NaN"])
    assert str(e) == "FMU 'vehicle': fmi2DoStep returned fmi2Error at t=1.234 s: input road_z_fl is NaN"


def test_keyboard_interrupt_stops_the_run_with_a_partial_result(fmus):
    def progress(t, stop):
        if t >= 0.3:
            raise KeyboardInterrupt

    result = simulate_system(chain(fmus), stop_time=1.0, step_size=H, progress=progress)
    assert result.partial and result.error.startswith("interrupted by the user at t=")
    assert 0.3 <= result.samples["time"][-1] < 1.0


@pytest.mark.parametrize("connection, parameters, needle", [
    (connect("src.nosuch", "i1.u"), {}, "has no variable 'nosuch'"),
    (connect("src.y_const", "i1.nosuch"), {}, "has no variable 'nosuch'"),
    (connect("nobody.y", "i1.u"), {}, "unknown component 'nobody'"),
    (connect("i1.u", "i2.u"), {}, "source i1.u is an input"),
    (connect("src.y_const", "i1.x"), {}, "target i1.x is an output"),
    (connect("src.count", "i1.u"), {}, "type mismatch, src.count is Integer and i1.u is Real"),
    (connect("src.y_const", "i1.u"), {"src": {"level": "high"}}, "src.level is Real, got str"),
    (connect("src.y_const", "i1.u"), {"i1": {"gain": 1.0}}, "has no variable 'gain'"),
    (connect("src.y_const", "i1.u"), {"i1": {"x": 1.0}}, "i1.x (output"),
])
def test_configuration_errors_name_the_culprit(fmus, connection, parameters, needle):
    system = System(
        [Component(n, fmus[f], parameters.get(n, {})) for n, f in (("src", "source"), ("i1", "lag"), ("i2", "lag"))],
        [connection],
    )
    with pytest.raises(ConfigurationError) as info:
        system.validate()
    assert needle in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ConfigurationError):
        simulate_system(system, stop_time=0.1, step_size=H)


def test_more_configuration_errors(fmus):
    system = chain(fmus)
    twice = System(system.components, system.connections + [connect("src.y_ramp", "i2.u")])
    with pytest.raises(ConfigurationError, match="input i2.u is connected twice"):
        twice.validate()
    with pytest.raises(ConfigurationError, match="recorded name 'x' is used by i1.x and i2.x"):
        simulate_system(system, stop_time=0.1, step_size=H, names="flat")
    with pytest.raises(ConfigurationError, match="i1.nosuch|'nosuch'"):
        simulate_system(system, stop_time=0.1, step_size=H, record=["i1.nosuch"])
    with pytest.raises(ConfigurationError, match="not a whole number of steps"):
        simulate_system(system, stop_time=0.105, step_size=H)
    with pytest.raises(ConfigurationError, match="unknown component 'ghost'"):
        simulate_system(system, stop_time=0.1, step_size=H, decimation={"ghost": 2})
    with pytest.raises(ConfigurationError, match="duplicate component name 'i1'"):
        System(system.components + [Component("i1", fmus["lag"])]).validate()
    with pytest.raises(ConfigurationError, match="FMU file not found"):
        System([Component("x", Path("/nonexistent/x.fmu"))]).validate()


def test_same_python_module_in_two_different_fmus_is_rejected(fmus, tmp_path):
    import sys

    from pythonfmu import FmuBuilder

    saved = list(sys.path)
    try:
        other = FmuBuilder.build_FMU(Path(__file__).parent / "fixtures" / "cosimfx_lag.py", dest=tmp_path)
    finally:
        sys.path[:] = saved
        sys.modules.pop("cosimfx_lag", None)
    system = System([Component("a", fmus["lag"]), Component("b", other)])
    with pytest.raises(ConfigurationError, match="same Python module 'cosimfx_lag'"):
        system.validate()


# --- results --------------------------------------------------------------------------------------

def test_csv_round_trip_with_fmpy(fmus, tmp_path):
    system = System(
        [Component("src", fmus["source"], {"omega": 7.0})], [])
    result = simulate_system(system, stop_time=0.37, step_size=H)
    path = write_csv(tmp_path / "result.csv", result.samples, partial=False)
    assert path.read_text().splitlines()[0] == "time,src.y_sin,src.y_ramp,src.y_const,src.count,src.flag"
    back = read_csv(path)
    assert back.dtype.names == result.samples.dtype.names
    for name in back.dtype.names:
        assert np.array_equal(back[name], result.samples[name].astype(np.float64)), name
    np.testing.assert_array_equal(np.genfromtxt(path, delimiter=",", names=True)["time"], back["time"])

    write_csv(path, result.samples[:5], partial=True, error="FMU 'x': boom")
    assert (tmp_path / "result.csv.partial").read_text().strip() == "FMU 'x': boom"
    assert len(read_csv(path)) == 5
    write_csv(path, result.samples, partial=False)
    assert not (tmp_path / "result.csv.partial").exists()


def test_runs_are_bit_identical(fmus):
    system = System(
        [Component("src", fmus["source"], {"omega": math.e}),
         Component("lag", fmus["lag"], {"a": 0.7}),
         Component("gain", fmus["gain"], {"k": 1.3})],
        [connect("src.y_sin", "gain.u"), connect("gain.y", "lag.u"), connect("src.flag", "gain.enable")],
    )
    first = simulate_system(system, stop_time=0.5, step_size=H)
    second = simulate_system(system, stop_time=0.5, step_size=H)
    assert not first.partial and first.samples.tobytes() == second.samples.tobytes()


def test_timing_breakdown_is_reported(fmus):
    result = simulate_system(chain(fmus), stop_time=0.2, step_size=H)
    t = result.timing
    assert t.steps == 20 and set(t.per_component_fmu_s) == {"src", "i1", "i2"}
    assert 0 < t.fmu_s <= t.loop_s <= t.total_s and t.master_s >= 0
    assert result.wall_time_s == t.total_s and result.simulated_time_s == pytest.approx(0.2)


def test_connection_helper_splits_at_the_first_dot():
    assert connect("a.bus.x", "b.u") == Connection("a", "bus.x", "b", "u")
    with pytest.raises(ConfigurationError, match="component.variable"):
        connect("nodot", "b.u")
