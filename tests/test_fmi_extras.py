"""FMI extras of the project's FMUs: cross-check files written by the build, and FMU state (get/set, serialise).

The FMUs run in child processes (fmus.cross_check.verify_in_subprocess, :func:`_in_child`): a process that has
run several pythonfmu FMUs may crash in the cyclic garbage collector (pythonfmu 0.7 / fmpy), which must not
take the test worker with it; the children run with the collector disabled.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from fmus.build import FMUS
from fmus.cross_check import REL_TOL, STEP_SIZE, STOP_TIME, read_opt, verify_in_subprocess

FMU_NAMES = [spec.model_identifier for spec in FMUS]
DESIGNED = [spec.model_identifier for spec in FMUS if spec.kind == "designed"]


REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def deviations(built_fmus) -> dict[str, float]:
    """Every FMU re-simulated from its ``_in.csv``: the deviation from its ``_ref.csv`` (one child process)."""
    return verify_in_subprocess([built_fmus / f"{name}.fmu" for name in FMU_NAMES])


@pytest.mark.parametrize("name", FMU_NAMES)
def test_cross_check_files_are_complete_and_re_simulation_is_deterministic(built_fmus, deviations, name):
    """``_ref.csv`` comes from fmpy on the same FMU: re-simulating it proves determinism and complete files, not
    correctness (for that, see the next test and the master tests)."""
    files = {suffix: built_fmus / f"{name}{suffix}" for suffix in ("_in.csv", "_ref.csv", "_ref.opt", "_ReadMe.md")}
    assert all(path.is_file() for path in files.values()), [p.name for p in files.values() if not p.is_file()]
    opt = read_opt(files["_ref.opt"])
    assert opt == {"StartTime": 0.0, "StopTime": STOP_TIME, "StepSize": STEP_SIZE, "RelTol": REL_TOL}
    md = fmpy.read_model_description(str(built_fmus / f"{name}.fmu"))
    inputs = read_csv(files["_in.csv"])
    assert list(inputs.dtype.names) == ["time"] + [v.name for v in md.modelVariables if v.causality == "input"]
    assert files["_in.csv"].read_text().split("\n", 1)[0].startswith("time")
    reference = read_csv(files["_ref.csv"])
    assert list(reference.dtype.names[1:]) == [v.name for v in md.modelVariables if v.causality == "output"]
    assert len(reference) == len(inputs) == round(STOP_TIME / STEP_SIZE) + 1
    if len(inputs.dtype.names) > 1 and name != "Passive":  # the excitation exercises the FMU (Passive: constant law)
        assert any(np.ptp(reference[n]) > 0 for n in reference.dtype.names[1:])
    assert deviations[name] <= opt["RelTol"]
    assert f"RelTol = {REL_TOL:g}" in files["_ReadMe.md"].read_text()


def test_vehicle_reference_equals_the_evaluation_vehicle_in_process(built_fmus):
    """The Vehicle FMU's cross-check reference (FMU + fmpy) against plant.vehicle.EvaluationVehicle driven by the
    same inputs in process, without FMI: fmpy records the outputs at t_k before it sets the inputs of t_k, so they
    hold the inputs of t_k-1.  Measured: 2.5e-15 of each output's peak; allowed 1e-12."""
    from plant.params import load_params
    from plant.signals import VEHICLE_INPUTS, VEHICLE_OUTPUTS
    from plant.vehicle import EvaluationVehicle

    inputs, reference = read_csv(built_fmus / "Vehicle_in.csv"), read_csv(built_fmus / "Vehicle_ref.csv")
    rows = np.column_stack([inputs[n] for n in VEHICLE_INPUTS]).tolist()
    car = EvaluationVehicle(load_params())
    outputs = []
    for k, u in enumerate(rows):
        outputs.append(car.outputs(rows[max(k - 1, 0)]))
        car.step(u, STEP_SIZE)
    outputs = np.array(outputs)
    for i, name in enumerate(VEHICLE_OUTPUTS):
        peak = np.max(np.abs(reference[name]))
        assert np.max(np.abs(outputs[:, i] - reference[name])) <= 1e-12 * max(peak, 1e-300), name


def test_vehicle_excitation_has_the_bump_and_varying_commands(built_fmus):
    inputs = read_csv(built_fmus / "Vehicle_in.csv")
    assert inputs["road_z_fl"].max() == pytest.approx(0.04) and inputs["road_z_fr"].max() == pytest.approx(0.02)
    assert np.argmax(inputs["road_z_rl"]) > np.argmax(inputs["road_z_fl"])  # rear delayed
    assert np.ptp(inputs["c_cmd_fl"]) > 0 and np.ptp(inputs["a_y"]) > 0
    road = read_csv(built_fmus / "Road_in.csv")
    assert road.dtype.names == ("time", "yaw_rate") and np.all(road["yaw_rate"] == 0.0)  # no driver on two-bumps


# ---- FMU state -------------------------------------------------------------------------------------
class _Run:
    """One FMU2Slave instance fed with the rows of its cross-check input file."""

    def __init__(self, path, name, start: dict[str, float] | None = None):
        md = fmpy.read_model_description(str(path))
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
        self.unzip = fmpy.extract(str(path))
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self.unzip,
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"state-{name}")
        self.in_vr = [v.valueReference for v in md.modelVariables if v.causality == "input"]
        self.out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        inputs = read_csv(path.parent / f"{name}_in.csv")
        self.rows = [list(row)[1:] for row in inputs.tolist()]
        self.slave.instantiate()
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        for key, value in (start or {}).items():
            self.slave.setReal([vrs[key]], [value])
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def run(self, first, last):
        """Steps ``first .. last-1``: set the row's inputs, step; the outputs after each step."""
        outputs = []
        for k in range(first, last):
            if self.in_vr:
                self.slave.setReal(self.in_vr, self.rows[k])
            self.slave.doStep(currentCommunicationPoint=k * STEP_SIZE, communicationStepSize=STEP_SIZE)
            outputs.append(self.slave.getReal(self.out_vr))
        return outputs

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def _in_child(function: str, *args: str) -> dict:
    """Call ``function(*args)`` of this module in a child process; its JSON result."""
    code = (f"import gc, json, os, sys; gc.disable(); from tests.test_fmi_extras import {function}; "
            f"print(json.dumps({function}(*sys.argv[1:]))); sys.stdout.flush(); os._exit(0)")
    proc = subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _window(name: str) -> tuple[int, int]:
    """Steps where the FMU's outputs move: the Road's default two-bumps reaches its bump at 0.58 s."""
    return (650, 900) if name == "Road" else (150, 400)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_get_run_set_run_reproduces_the_trajectory_bit_for_bit(built_fmus, name):
    result = _in_child("state_round_trip", str(built_fmus), name)
    assert result["moves"] or name == "Passive", result  # outputs move after the saved state (Passive: constant)
    assert result["set_once"] and result["set_twice"] and result["serialized"], result  # bit for bit


@pytest.mark.parametrize("name", FMU_NAMES)
def test_serialized_state_restores_another_instance(built_fmus, name):
    assert _in_child("state_to_another_instance", str(built_fmus), name)["same"]


def state_round_trip(folder: str, name: str) -> dict:
    """Get the state at the start of the window, run through it; set it back and run again (twice; then via
    serialisation)."""
    start, stop = _window(name)
    run = _Run(Path(folder) / f"{name}.fmu", name)
    try:
        run.run(0, start)
        state = run.slave.getFMUstate()
        first = run.run(start, stop)
        run.slave.setFMUstate(state)
        second = run.run(start, stop)
        run.slave.setFMUstate(state)  # a state can be set more than once
        third = run.run(start, stop)
        serialized = run.slave.serializeFMUstate(state)
        run.slave.freeFMUstate(state)
        restored = run.slave.deSerializeFMUstate(serialized)
        run.slave.setFMUstate(restored)
        fourth = run.run(start, stop)
        run.slave.freeFMUstate(restored)
    finally:
        run.close()
    return {"moves": bool(np.ptp(np.array(first), axis=0).max() > 0), "set_once": second == first,
            "set_twice": third == first, "serialized": fourth == first}


def state_to_another_instance(folder: str, name: str) -> dict:
    """A state serialised by one instance, deserialised and set in a second: the same continuation."""
    start, stop = _window(name)
    path = Path(folder) / f"{name}.fmu"
    one, two = _Run(path, name), _Run(path, name)
    try:
        one.run(0, start)
        serialized = one.slave.serializeFMUstate(one.slave.getFMUstate())
        expected = one.run(start, stop)
        two.run(0, 10)  # the second instance is elsewhere in its own run
        two.slave.setFMUstate(two.slave.deSerializeFMUstate(serialized))
        return {"same": two.run(start, stop) == expected}
    finally:
        one.close()
        two.close()


@pytest.mark.parametrize("name", ["Vehicle", "Road", DESIGNED[0]])
def test_fmus_with_state_still_validate_with_zero_problems(built_fmus, name):
    assert validate_fmu(str(built_fmus / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", FMU_NAMES)
def test_can_handle_variable_communication_step_size_is_honoured(built_fmus, name):
    """An FMU that declares it steps with any step does (the Vehicle: two 0.5 ms steps land where one 1 ms step
    with max_step 0.5 ms does, bit for bit); a sampled controller, which declares it cannot, refuses a step other
    than its design sample time with a logged error and keeps its outputs."""
    md = fmpy.read_model_description(str(built_fmus / f"{name}.fmu"))
    result = _in_child("variable_steps", str(built_fmus), name)
    if md.coSimulation.canHandleVariableCommunicationStepSize:
        assert result["accepted"], result
        if name == "Vehicle":
            assert result["halves_equal_whole"], result
    else:
        assert not result["accepted"] and result["outputs_kept"], result


def variable_steps(folder: str, name: str) -> dict:
    """Steps of 1 ms, then 0.5 ms twice (and, for the Vehicle, the same in a second instance with one 1 ms step)."""
    from fmpy.fmi1 import FMICallException

    path = Path(folder) / f"{name}.fmu"
    start = {"max_step": STEP_SIZE / 2} if name == "Vehicle" else None
    run = _Run(path, name, start)
    try:
        run.run(0, 200)
        before = run.slave.getReal(run.out_vr)
        try:
            t = 200 * STEP_SIZE
            run.slave.doStep(currentCommunicationPoint=t, communicationStepSize=STEP_SIZE / 2)
            run.slave.doStep(currentCommunicationPoint=t + STEP_SIZE / 2, communicationStepSize=STEP_SIZE / 2)
            accepted = True
        except FMICallException:
            accepted = False
        out = {"accepted": accepted, "outputs_kept": run.slave.getReal(run.out_vr) == before}
        if name == "Vehicle" and accepted:
            halves = run.slave.getReal(run.out_vr)
            whole = _Run(path, name, start)
            try:
                whole.run(0, 200)
                whole.slave.doStep(currentCommunicationPoint=t, communicationStepSize=STEP_SIZE)
                out["halves_equal_whole"] = whole.slave.getReal(whole.out_vr) == halves
            finally:
                whole.close()
        return out
    finally:
        run.close()
