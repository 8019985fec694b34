"""Native (C, Python-free) Vehicle and Road FMUs (fmus.native.plant_package): one model in Python and C, proven equal.

* Vehicle: on every built-in scenario the native Vehicle FMU, fed the vehicle inputs of the in-process Python closed
  loop (``controllers.closed_loop.simulate_closed_loop``: the commands and road signals of each exchange), gives
  every output of ``plant.vehicle.EvaluationVehicle`` bit for bit (the test's requirement: 1e-9 of each output's
  peak; measured: 0).  Covered: passive and lqr-ca on all ten built-ins; hinf-ca, lpv-hinf, skyhook, groundhook,
  add, sh-add on two-bumps and sine-dwell (7-DOF and two-track models, passive and active ARBs); changed parameters
  and max_step.
* Road: on every built-in scenario and on user scenario files the native Road gives the road and manoeuvre signals
  of ``plant.road.RoadGenerator`` + ``plant.manoeuvre.Manoeuvre`` at the same times bit for bit (measured: 0),
  with the turn driver fed the recorded yaw rates and the sine-with-dwell amplitude from the C slowly increasing
  steer test.
* C host: the closed loop of native road, vehicle and controller in a plain C master
  (tests/fixtures/c_host/closed_loop_host.c) against the Python master with the pythonfmu FMUs.
* FMI: same variables as the pythonfmu FMUs, validation, many fmpy.simulate_fmu runs in one process, cross-check
  files, NaN inputs, bad step sizes and bad parameters -> fmi2Error with a message, FMU state, two instances,
  deterministic build, rebuild from sources/.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from controllers.catalogue import CONTROLLERS
from cosim.master.errors import SimulationError
from cosim.master.simulator import Simulator
from plant.manoeuvre import Manoeuvre
from plant.params import load_params
from plant.road import RoadGenerator
from plant.scenario import load_scenario
from plant.scenarios import builtin_scenarios, resolve_scenario
from plant.signals import COMMANDS, ROAD_INPUTS, ROAD_OUTPUTS, VEHICLE_INPUTS, VEHICLE_OUTPUTS
from plant.vehicle import EvaluationVehicle
from tests.support import drive_fmu, fmu_state_round_trip, relative_error, require_compiler

pytestmark = pytest.mark.fmu

REPO = Path(__file__).resolve().parent.parent
STEP = 1e-3
P = load_params()
SCENARIOS = list(builtin_scenarios())
#: (scenario, controller) pairs of the vehicle equivalence: passive and lqr-ca everywhere, every controller on two
EQUIVALENCE = ([(s, c) for s in SCENARIOS for c in ("passive", "lqr-ca")]
               + [(s, c) for s in ("two-bumps", "sine-dwell") for c in CONTROLLERS
                  if c not in ("passive", "lqr-ca")])
#: the test's requirement for native vs Python (relative to each output's peak); measured: 0 (bit for bit)
TOLERANCE = 1e-9
POTHOLE = """name = "pothole"
description = "a 3 cm pothole under the right wheels, braking, a prescribed-a_y sine with dwell"
speed_kmh = 40.0
duration_s = 3.0
[[road.right]]
type = "bump"
start_m = 5.0
length_m = 1.0
height_m = -0.03
[[road.left]]
type = "step"
start_m = 12.0
height_m = 0.01
[lateral]
type = "sine-dwell"
start_s = 0.5
drive = "a_y"
amplitude_factor = 3.0
direction = "right"
[longitudinal]
type = "constant"
a_x_m_s2 = -2.0
start_s = 1.0
"""


# ---- fixtures ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def native_plant(native_fmus) -> Path:
    """The native Vehicle.fmu and Road.fmu (every built-in scenario) with their cross-check files: the session's
    ``cosim build --native`` folder (tests/conftest.py)."""
    return native_fmus


def vehicle_inputs(run: np.ndarray) -> np.ndarray:
    """The vehicle inputs of each exchange of a closed loop: row 0 at initialisation (nominal dampers), row k the
    commands of row k-1 and the road signals of row k (``simulate_closed_loop``'s exchange order)."""
    n = len(run)
    u = np.empty((n, len(VEHICLE_INPUTS)))
    u[0, :6] = [P.c_nominal] * 4 + [0.0, 0.0]
    u[1:, :6] = np.column_stack([run[c] for c in COMMANDS])[:-1]
    u[:, 6:] = np.column_stack([run[c] for c in ROAD_OUTPUTS])
    assert VEHICLE_INPUTS[6:] == ROAD_OUTPUTS
    return u


def drive_vehicle(fmu: Path, inputs: np.ndarray, start: dict) -> np.ndarray:
    """Every output of a Vehicle FMU stepped through ``inputs`` (the master's convention: row 0 set before
    fmi2ExitInitializationMode, row k before the step to t_k; outputs read after)."""
    return drive_fmu(fmu, inputs, VEHICLE_INPUTS, VEHICLE_OUTPUTS, start, name="vehicle", step=STEP)


def drive_road(fmu: Path, yaw_rates: np.ndarray, start: dict) -> tuple[np.ndarray, np.ndarray]:
    """The outputs of a Road FMU over len(yaw_rates) samples (yaw_rates[k-1] set before the step to t_k), and the
    times the FMU computed them at (0 at initialisation, then t_{k-1} + h, as fmi2DoStep does)."""
    with Simulator("road", fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.set_start_values(start)
        sim.enter_initialization_mode()
        u, y = sim.block("Real", ROAD_INPUTS), sim.block("Real", ROAD_OUTPUTS)
        sim.exit_initialization_mode()
        out = [y.read().copy()]
        for k in range(1, len(yaw_rates)):
            u.values[:] = [yaw_rates[k - 1]]
            u.write()
            sim.do_step((k - 1) * STEP, STEP)
            out.append(y.read().copy())
    times = np.array([0.0] + [(k - 1) * STEP + STEP for k in range(1, len(yaw_rates))])
    return np.array(out), times


def python_road(scenario, params, times: np.ndarray, yaw_rates: np.ndarray) -> np.ndarray:
    """The pythonfmu Road's outputs at ``times`` (fmus/road_fmu.py: RoadGenerator + Manoeuvre + speed)."""
    road = RoadGenerator(scenario, wheelbase_m=params.wheelbase, contact_length_m=params.contact_length)
    manoeuvre = Manoeuvre.for_vehicle(scenario, params)
    rows = [road.sample(times[0]) + list(manoeuvre.sample(times[0], 0.0)) + [scenario.speed_m_s]]
    for k in range(1, len(times)):
        rows.append(road.sample(times[k]) + list(manoeuvre.sample(times[k], yaw_rates[k - 1]))
                    + [scenario.speed_m_s])
    return np.array(rows)


# ---- equivalence: vehicle -----------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario,controller", EQUIVALENCE)
def test_native_vehicle_gives_the_python_vehicle_outputs(scenario, controller, native_plant, python_loops):
    run = python_loops(scenario, controller)
    expected = np.column_stack([run[n] for n in VEHICLE_OUTPUTS])
    sc = resolve_scenario(scenario)
    native = drive_vehicle(native_plant / "Vehicle.fmu", vehicle_inputs(run),
                           {"active_arb": controller != "passive", "two_track": sc.two_track})
    assert relative_error(native, expected) <= TOLERANCE
    assert np.array_equal(native, expected)  # measured: bit for bit (same operation order, -ffp-contract=off)
    body = [VEHICLE_OUTPUTS.index(n) for n in ("heave", "roll", "pitch")]
    # the car really moved (m, rad): 1e-4, as the tuned LQR + CA holds the 180-degree turn's roll to 0.6 mrad
    assert np.abs(expected[:, body]).max() > 1e-4


def test_native_vehicle_parameters_stay_settable_and_agree(native_plant, python_loops):
    """Changed vehicle parameters and an internal step of 0.25 ms (4 RK4 steps per exchange) on the recorded inputs
    of the sine with dwell (two-track, active ARBs)."""
    inputs = vehicle_inputs(python_loops("sine-dwell", "lqr-ca"))[:3000]
    changes = {"mass": 2300.0, "ixx": 1250.0, "k_t": 240000.0, "damper_c_max": 4500.0, "arb_torque_max": 1000.0,
               "handling_mu": 0.8, "handling_tire_cornering_stiffness_factor": 13.0, "bump_gap_compression": 0.05}
    params = P.replace(**changes)
    car = EvaluationVehicle(params, active_arb=True, max_step=2.5e-4, two_track=True)
    expected = [car.outputs(list(inputs[0]))]
    for row in inputs[1:]:
        car.step(list(row), STEP)
        expected.append(car.outputs(list(row)))
    native = drive_vehicle(native_plant / "Vehicle.fmu", inputs,
                           {**changes, "max_step": 2.5e-4, "active_arb": True, "two_track": True})
    assert np.array_equal(native, np.array(expected))
    default = drive_vehicle(native_plant / "Vehicle.fmu", inputs, {"active_arb": True, "two_track": True})
    assert relative_error(native, default) > 1e-3  # the parameters were really used


# ---- equivalence: road --------------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_native_road_gives_the_python_road_and_manoeuvre(scenario, native_plant, python_loops):
    yaw = np.asarray(python_loops(scenario, "passive")["yaw_rate"])
    text = Path(builtin_scenarios()[scenario]).read_text()
    native, times = drive_road(native_plant / "Road.fmu", yaw, {"scenario": text})
    expected = python_road(resolve_scenario(scenario), P, times, yaw)
    assert relative_error(native, expected) <= TOLERANCE
    assert np.array_equal(native, expected)  # measured: bit for bit
    by_name, _ = drive_road(native_plant / "Road.fmu", yaw[:500], {"scenario": scenario})
    assert np.array_equal(by_name, native[:500])  # the scenario parameter takes the name too


def test_native_road_recomputes_the_manoeuvre_for_changed_parameters(native_plant):
    """A heavier car with less grip: the C slowly increasing steer test gives the sine with dwell the Python A;
    the turn's feedforward and the rear delay follow mass, tyre data and wheelbase."""
    changes = {"mass": 2300.0, "handling_mu": 0.8, "l_f": 1.5, "handling_tire_cornering_stiffness_factor": 13.0}
    params = P.replace(**changes)
    for scenario in ("sine-dwell", "turn-180", "two-bumps"):
        yaw = np.zeros(4000) + 0.01
        native, times = drive_road(native_plant / "Road.fmu", yaw, {"scenario": scenario, **changes})
        expected = python_road(resolve_scenario(scenario), params, times, yaw)
        assert np.array_equal(native, expected), scenario
        default, _ = drive_road(native_plant / "Road.fmu", yaw, {"scenario": scenario})
        assert not np.array_equal(native, default), scenario


@pytest.fixture(scope="module")
def user_road(tmp_path_factory) -> tuple[Path, Path]:
    """A native Road built for a user's scenario file (and the built-in ramp), and that file."""
    require_compiler()
    folder = tmp_path_factory.mktemp("user_road")
    scenario = folder / "pothole.toml"
    scenario.write_text(POTHOLE)
    proc = subprocess.run([sys.executable, "-m", "fmus.native", "--road-scenario", str(scenario), "--road-scenario",
                           "ramp", "--out", str(folder / "fmus")], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [str(folder / "fmus" / "Vehicle.fmu"), str(folder / "fmus" / "Road.fmu")]
    return folder / "fmus" / "Road.fmu", scenario


def test_a_native_road_for_a_user_scenario_file(user_road):
    """Features on both tracks (a dip and a step), braking and a prescribed-a_y sine with dwell (the single-track
    stand-in's response, integrated in C)."""
    fmu, path = user_road
    md = fmpy.read_model_description(str(fmu))
    assert {v.name: v.start for v in md.modelVariables}["scenario"] == POTHOLE  # the default: the first scenario
    with zipfile.ZipFile(fmu) as z:
        assert z.read("resources/roads/index.txt").decode().split() == ["pothole", "ramp"]
    yaw = np.zeros(3001)
    native, times = drive_road(fmu, yaw, {})
    expected = python_road(load_scenario(path), P, times, yaw)
    assert np.array_equal(native, expected)
    assert np.ptp(native[:, ROAD_OUTPUTS.index("a_y")]) > 1.0 and native[:, ROAD_OUTPUTS.index("a_x")].min() == -2.0
    assert native[:, ROAD_OUTPUTS.index("road_z_fr")].min() < -0.01
    assert native[-1, ROAD_OUTPUTS.index("road_z_fl")] == 0.01  # the step's height, exactly
    ramp, times = drive_road(fmu, yaw[:2000], {"scenario": "ramp"})
    assert np.array_equal(ramp, python_road(resolve_scenario("ramp"), P, times, yaw[:2000]))
    crlf, _ = drive_road(fmu, yaw[:300], {"scenario": POTHOLE.replace("\n", "\r\n") + "\n\n"})
    assert np.array_equal(crlf, native[:300])  # line endings and trailing white space aside, the same text


def _exit_init_error(fmu: Path, start: dict) -> str:
    with Simulator("x", fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.set_start_values(start)
        sim.enter_initialization_mode()
        with pytest.raises(SimulationError) as info:
            sim.exit_initialization_mode()
    assert info.value.status == 3  # fmi2Error
    return str(info.value)


def test_the_native_road_refuses_what_it_was_not_built_for(user_road, native_plant):
    fmu, _ = user_road
    message = _exit_init_error(fmu, {"scenario": POTHOLE.replace("40.0", "45.0")})
    assert "not a scenario this native Road.fmu was built for (it holds: pothole, ramp)" in message
    assert "python -m fmus.native --road-scenario FILE.toml" in message
    assert "it holds: iso8608-a-100" in _exit_init_error(native_plant / "Road.fmu", {"scenario": "pothole"})
    message = _exit_init_error(native_plant / "Road.fmu", {"contact_length": 0.25})
    assert "contact_length = 0.25 differs from 0.2" in message and "--param contact_length=0.25" in message
    low_grip = _exit_init_error(native_plant / "Road.fmu", {"scenario": "sine-dwell", "handling_mu": 0.2})
    assert "slowly increasing steer: the car reaches only 0.18 g" in low_grip  # the Python message, same numbers
    assert "parameter 'mass' must be positive" in _exit_init_error(native_plant / "Road.fmu", {"mass": -1.0})


# ---- FMI behaviour -------------------------------------------------------------------------------------------
def _variables(path: Path) -> list[tuple]:
    md = fmpy.read_model_description(str(path))
    rows = []
    for v in md.modelVariables:
        start = v.start
        if start is not None and v.type == "Real":
            start = float(start)
        elif start is not None and v.type == "String":
            start = " ".join(str(start).split())  # pythonfmu writes line breaks raw: the parser reads spaces
        elif start is not None:
            start = str(start).lower()
        rows.append((v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit, start))
    return rows


@pytest.mark.parametrize("ident", ["Vehicle", "Road"])
def test_native_plant_fmus_have_the_pythonfmu_variables(ident, native_plant, built_fmus):
    assert _variables(native_plant / f"{ident}.fmu") == _variables(built_fmus / f"{ident}.fmu")
    md = fmpy.read_model_description(str(native_plant / f"{ident}.fmu"))
    assert md.coSimulation.modelIdentifier == ident and md.coSimulation.needsExecutionTool is False
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert validate_fmu(str(native_plant / f"{ident}.fmu")) == []
    with zipfile.ZipFile(native_plant / f"{ident}.fmu") as z:
        names = set(z.namelist())
    assert {f"binaries/linux64/{ident}.so", "sources/buildDescription.xml", "sources/plant_fmi2.c",
            "sources/vehicle_model.c", "sources/fmu_config.h", "sources/fmi2Functions.h"} <= names
    assert not any(n.endswith(".py") for n in names)
    if ident == "Road":
        assert {f"resources/roads/{s}.road" for s in SCENARIOS} <= names


@pytest.mark.parametrize("ident", ["Vehicle", "Road"])
def test_native_plant_binaries_do_not_link_python_and_export_only_fmi(ident, native_plant, tmp_path):
    with zipfile.ZipFile(native_plant / f"{ident}.fmu") as z:
        z.extractall(tmp_path)
    so = tmp_path / "binaries" / "linux64" / f"{ident}.so"
    assert "python" not in subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout.lower()
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True, text=True,
                               check=True).stdout
    assert not re.search(r"\bPy|_Py", undefined)
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                             check=True).stdout
    exported = [line.split()[-1] for line in symbols.splitlines() if " T " in line]
    assert "fmi2DoStep" in exported and all(name.startswith("fmi2") for name in exported)


def test_many_simulate_fmu_runs_in_one_process(native_plant):
    """fmpy loads and unloads the binaries every time (pythonfmu FMUs cannot be simulated twice in a process)."""
    runs = {}
    for k in range(12):
        for ident, start in (("Vehicle", {"two_track": k % 2 == 1, "road_z_fl": 0.01}),
                             ("Road", {"scenario": ["two-bumps", "turn-180-steer", "iso8608-e-20"][k % 3]})):
            result = fmpy.simulate_fmu(str(native_plant / f"{ident}.fmu"), stop_time=0.2, step_size=STEP,
                                       start_values=start)
            runs.setdefault((ident, str(start)), []).append(result)
    assert len(runs) == 5
    for results in runs.values():
        assert all(np.array_equal(r, results[0]) for r in results)
    assert np.ptp(runs[("Vehicle", str({"two_track": False, "road_z_fl": 0.01}))][0]["heave"]) > 1e-4


def test_cross_check_files_reproduce_and_match_the_pythonfmu_references(native_plant, built_fmus):
    from fmpy.util import read_csv

    from fmus.cross_check import REL_TOL, deviation, verify_in_subprocess

    for ident in ("Vehicle", "Road"):
        for suffix in ("_in.csv", "_ref.csv", "_ref.opt", "_ReadMe.md"):
            assert (native_plant / f"{ident}{suffix}").is_file()
    deviations = verify_in_subprocess([native_plant / "Vehicle.fmu", native_plant / "Road.fmu"])
    assert deviations == {"Vehicle": 0.0, "Road": 0.0}  # deterministic: REL_TOL (1e-9) is not even needed
    for ident in ("Vehicle", "Road"):  # the same fmpy simulation of the same inputs: native = pythonfmu
        native, python = read_csv(native_plant / f"{ident}_ref.csv"), read_csv(built_fmus / f"{ident}_ref.csv")
        assert deviation(native, python) == 0.0 <= REL_TOL, ident


def _stepped(fmu: Path, start: dict):
    sim = Simulator("x", fmu)
    sim.instantiate()
    sim.setup_experiment(0.0)
    sim.set_start_values(start)
    sim.enter_initialization_mode()
    sim.exit_initialization_mode()
    return sim


def test_bad_inputs_step_sizes_and_parameters_are_fmi2errors_with_messages(native_plant):
    names = ["heave", "roll", "wheel_z_rl", "tire_f_fl"]
    for bad, expected in ((float("nan"), "input road_z_rl is nan"), (float("inf"), "input road_z_rl is inf")):
        with _stepped(native_plant / "Vehicle.fmu", {"road_z_rl": 0.02}) as sim:
            sim.do_step(0.0, STEP)
            before = sim.get(names)
            sim.set({"road_z_rl": bad})
            with pytest.raises(SimulationError) as info:
                sim.do_step(STEP, STEP)
            assert info.value.status == 3 and expected in str(info.value)
            assert sim.get(names) == before  # the outputs keep the last valid values
            sim.set({"road_z_rl": 0.0})
            with pytest.raises(SimulationError, match="error state"):  # until fmi2Reset or fmi2SetFMUstate
                sim.do_step(2 * STEP, STEP)
    for h in (0.0, -1e-3, float("nan")):
        with _stepped(native_plant / "Vehicle.fmu", {}) as sim:
            with pytest.raises(SimulationError) as info:
                sim.do_step(0.0, h)
            assert info.value.status == 3 and "communication step size" in str(info.value)
    with _stepped(native_plant / "Road.fmu", {"scenario": "turn-180-steer"}) as sim:
        sim.set({"yaw_rate": float("nan")})
        with pytest.raises(SimulationError, match="input yaw_rate is nan"):
            sim.do_step(0.0, STEP)
    vehicle = native_plant / "Vehicle.fmu"
    assert "parameter 'mass' must be positive, got 0" in _exit_init_error(vehicle, {"mass": 0.0})
    assert "max_step must be a positive number" in _exit_init_error(vehicle, {"max_step": 0.0})
    assert "damper c_min must be below c_max" in _exit_init_error(vehicle, {"damper_c_min": 6000.0})
    assert "'handling_tire_curvature_factor' must be at most 1" in _exit_init_error(
        vehicle, {"handling_tire_curvature_factor": 1.5})
    assert "'ixx' must be a finite number" in _exit_init_error(vehicle, {"ixx": float("inf")})
    assert "'c_t' must be positive, got -1" in _exit_init_error(vehicle, {"c_t": -1.0})
    with _stepped(vehicle, {"c_t": 0.0, "h_roll": 0.0}) as sim:  # the parameters that may be zero
        sim.do_step(0.0, STEP)


@pytest.mark.parametrize("ident,start", [("Vehicle", {"two_track": True, "active_arb": True, "steer": 0.03,
                                                      "speed": 20.0, "arb_cmd_front": 800.0}),
                                         ("Road", {"scenario": "turn-180-steer"})])
def test_fmu_state_get_set_and_serialise(ident, start, native_plant):
    fmu = native_plant / f"{ident}.fmu"
    outputs = VEHICLE_OUTPUTS if ident == "Vehicle" else ROAD_OUTPUTS
    with _stepped(fmu, start) as sim:
        y = sim.block("Real", outputs)

        def run(first: int, count: int) -> np.ndarray:
            out = []
            for k in range(first, first + count):
                if ident == "Road":
                    sim.set({"yaw_rate": 0.01 * np.sin(k * 1e-3)})  # feeds the driver's integral
                sim.do_step(k * STEP, STEP)
                out.append(y.read().copy())
            return np.array(out)

        run(0, 1500)
        first, again, third, _ = fmu_state_round_trip(sim._fmu, run, 1500, 500)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert np.ptp(first[:, outputs.index("steer" if ident == "Road" else "yaw_rate")]) > 0


def test_two_vehicle_instances_in_one_process_keep_separate_state(native_plant, python_loops):
    inputs = vehicle_inputs(python_loops("two-bumps", "passive"))[:2000]
    fmu = native_plant / "Vehicle.fmu"
    alone = [drive_vehicle(fmu, inputs, {}), drive_vehicle(fmu, inputs, {"mass": 2500.0})]
    with Simulator("a", fmu) as a, Simulator("b", fmu) as b:
        blocks = []
        for sim, start in ((a, {}), (b, {"mass": 2500.0})):
            sim.instantiate()
            sim.setup_experiment(0.0)
            sim.set_start_values(start)
            sim.enter_initialization_mode()
            blocks.append((sim.block("Real", VEHICLE_INPUTS), sim.block("Real", VEHICLE_OUTPUTS)))
        outs: list[list[np.ndarray]] = [[], []]
        for k in range(len(inputs)):  # interleaved
            for j, (sim, (u, y)) in enumerate(zip((a, b), blocks)):
                u.values[:] = inputs[k]
                u.write()
                if k == 0:
                    sim.exit_initialization_mode()
                else:
                    sim.do_step((k - 1) * STEP, STEP)
                outs[j].append(y.read().copy())
    assert np.array_equal(np.array(outs[0]), alone[0]) and np.array_equal(np.array(outs[1]), alone[1])
    assert not np.array_equal(alone[0], alone[1])


def test_the_build_is_deterministic_and_rebuilds_from_sources(native_plant, tmp_path, python_loops):
    from fmus.native.plant_package import build_vehicle_fmu

    again = build_vehicle_fmu(tmp_path / "again")
    assert again.read_bytes() == (native_plant / "Vehicle.fmu").read_bytes()
    work = tmp_path / "unzipped"
    with zipfile.ZipFile(again) as z:
        z.extractall(work)
    build = fmpy.model_description.read_build_description(str(again))
    sources = [str(work / "sources" / f) for f in build[0].sourceFileSets[0].sourceFiles]
    so = work / "binaries" / "linux64" / "Vehicle.so"
    subprocess.run([require_compiler(), "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra",
                    "-Werror", f"-I{work / 'sources'}", *sources, "-lm", "-o", str(so)], check=True)
    shutil.make_archive(str(tmp_path / "Rebuilt"), "zip", work)
    rebuilt = tmp_path / "Rebuilt.fmu"
    (tmp_path / "Rebuilt.zip").rename(rebuilt)
    inputs = vehicle_inputs(python_loops("two-bumps", "passive"))[:1500]
    assert np.array_equal(drive_vehicle(rebuilt, inputs, {}), drive_vehicle(native_plant / "Vehicle.fmu", inputs, {}))
