"""The native plant in hosts without our master: the plain-C closed-loop host (the whole car with no Python in
the process) and the in-process ctypes plant (fmus.native.plant_lib) for design and tuning code."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from controllers.catalogue import CONTROLLERS
from cosim.master.execution import simulate_system
from cosim.study.car import car_system
from plant.params import load_params
from plant.scenarios import builtin_scenarios, resolve_scenario
from plant.signals import COMMANDS, ROAD_OUTPUTS, VEHICLE_OUTPUTS
from tests.support import python_controller, relative_error, require_compiler

STEP = 1e-3
P = load_params()


# ---- the C host: the whole closed loop with no Python -------------------------------------------------------
@pytest.fixture(scope="module")
def native_car(native_fmus) -> Path:
    """The native road, vehicle and controllers (the session's ``cosim build --native`` folder)."""
    return native_fmus


@pytest.fixture(scope="module")
def closed_loop_host(tmp_path_factory) -> Path:
    require_compiler()
    from fmus.native.c_host import CLOSED_LOOP_HOST, compile_host

    exe = compile_host(CLOSED_LOOP_HOST, tmp_path_factory.mktemp("host") / "closed_loop_host")
    assert "python" not in subprocess.run(["ldd", str(exe)], capture_output=True, text=True).stdout.lower()
    return exe


RECORD = ([("vehicle", n) for n in VEHICLE_OUTPUTS] + [("controller", n) for n in COMMANDS]
          + [("road", n) for n in ROAD_OUTPUTS])
#: host vs the Python master with the pythonfmu FMUs, relative to each recorded signal's peak
HOST_CASES = {
    ("two-bumps", "passive"): 0.0,         # everything bit for bit (vehicle, road, passive law)
    ("turn-180-steer", "passive"): 0.0,    # with the turn driver in the loop
    ("sine-dwell", "sh-add"): 0.0,         # the baselines' C is bit-identical too
    # lqr-ca: the native law differs from numpy's BLAS by <= 8e-15 (tests/test_native_fmu.py); the states of the
    # loop stay within 4e-14, but CA1's division by the deflection velocity near zero amplifies it in the damper
    # commands: measured 2.1e-11 (c_cmd_rr), 3.6e-12 in damper_c_rr
    ("sine-dwell", "lqr-ca"): 1e-10,
}


def _host_run(exe: Path, fmu_dir: Path, scenario: str, controller: str, work: Path, stop: float):
    from fmus.native.c_host import host_config, run_host, unzip_fmu

    system = car_system(fmu_dir, controller, scenario_text=Path(builtin_scenarios()[scenario]).read_text())
    dirs = {c.name: unzip_fmu(c.fmu, work / c.name) for c in system.components}
    config = host_config(system, dirs, RECORD, step=STEP, stop=stop, workdir=work)
    return run_host(exe, config, work / "out.csv")


@pytest.mark.parametrize("scenario,controller", list(HOST_CASES))
def test_the_c_host_runs_the_native_closed_loop_like_the_python_master(scenario, controller, closed_loop_host,
                                                                       native_car, built_fmus, tmp_path):
    stop = min(resolve_scenario(scenario).duration_s, 10.0)
    host = _host_run(closed_loop_host, native_car, scenario, controller, tmp_path, stop)
    assert f"steps={round(stop / STEP)} libpython-mapped: no" in host.stdout
    text = Path(builtin_scenarios()[scenario]).read_text()
    python = simulate_system(car_system(built_fmus, controller, scenario_text=text), stop_time=stop, step_size=STEP,
                             record=RECORD).samples
    assert np.array_equal(host.samples[:, 0], python["time"])
    reference = np.column_stack([np.asarray(python[f"{c}.{n}"], float) for c, n in RECORD])
    error = relative_error(host.samples[:, 1:], reference)
    assert error <= HOST_CASES[(scenario, controller)], error
    if controller == "lqr-ca":  # with the native controller in the Python master as well: the plant is exact
        fmus = tmp_path / "mixed"
        fmus.mkdir()
        for name in ("Vehicle.fmu", "Road.fmu"):
            (fmus / name).symlink_to(built_fmus / name)
        (fmus / "LqrCa.fmu").symlink_to(native_car / "LqrCa.fmu")
        mixed = simulate_system(car_system(fmus, controller, scenario_text=text), stop_time=stop, step_size=STEP,
                                record=RECORD).samples
        assert np.array_equal(host.samples[:, 1:], np.column_stack([np.asarray(mixed[f"{c}.{n}"], float)
                                                                    for c, n in RECORD]))


# ---- in process: fmus.native.plant_lib ----------------------------------------------------------------------
@pytest.mark.parametrize("scenario,controller", [("two-bumps", "passive"), ("sine-dwell", "lqr-ca"),
                                                 ("turn-180-steer", "sh-add"), ("iso8608-c-60", "hinf-ca")])
def test_the_in_process_native_plant_gives_the_python_closed_loop(scenario, controller, python_loops):
    from fmus.native.plant_lib import ROW_NAMES, simulate_closed_loop_native

    require_compiler()
    expected = python_loops(scenario, controller) if controller in ("passive", "lqr-ca") else None
    if expected is None:
        from controllers.closed_loop import simulate_closed_loop

        expected = simulate_closed_loop(python_controller(controller), resolve_scenario(scenario), P)
    native = simulate_closed_loop_native(python_controller(controller), resolve_scenario(scenario), P,
                                         active_arb=controller != "passive")
    assert native.dtype.names == expected.dtype.names == tuple(ROW_NAMES)
    for name in ROW_NAMES:  # the same controller object, the C plant: bit for bit
        assert np.array_equal(native[name], expected[name]), name


def test_the_in_process_native_plant_with_a_native_controller_fmu(native_car, python_loops, built_fmus):
    from fmus.native.plant_lib import ROW_NAMES, simulate_closed_loop_native

    for scenario, controller, tolerance in (("two-bumps", "passive", 0.0), ("sine-dwell", "lqr-ca", 1e-10)):
        expected = python_loops(scenario, controller)
        fmu = native_car / f"{CONTROLLERS[controller].model_identifier}.fmu"
        native = simulate_closed_loop_native(fmu, resolve_scenario(scenario), P, active_arb=controller != "passive")
        reference = np.column_stack([expected[n] for n in ROW_NAMES])
        # lqr-ca: the native law's last-bit differences, amplified by CA1 in the commands (see HOST_CASES);
        # measured 1.1e-11 (passive: 0)
        assert relative_error(np.column_stack([native[n] for n in ROW_NAMES]), reference) <= tolerance
    with pytest.raises(ValueError, match="not a native"):  # a pythonfmu controller needs the Python loop
        simulate_closed_loop_native(built_fmus / "LqrCa.fmu", resolve_scenario("ramp"), P)
