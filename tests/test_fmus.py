"""The project's FMUs on their own: fmpy validation, standalone runs, NaN inputs, sources carried inside."""
from __future__ import annotations

import math
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu

from fmus.build import FMUS
from plant.params import load_params
from plant.signals import COMMANDS, MEASUREMENTS, ROAD_OUTPUTS, VEHICLE_INPUTS, VEHICLE_OUTPUTS

FMU_NAMES = [spec.model_identifier for spec in FMUS]  # vehicle, road, passive and every designed controller
CONTROLLER_FMUS = [spec.model_identifier for spec in FMUS if spec.is_controller]


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmu_validates_with_zero_problems(built_fmus, name):
    assert validate_fmu(str(built_fmus / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmu_carries_its_sources_and_declares_complete_structure(built_fmus, name):
    path = built_fmus / f"{name}.fmu"
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    assert "resources/plant/vehicle.py" in names and "resources/plant/vehicle.toml" in names
    assert "resources/controllers/passive.py" in names and "resources/fmus/fmu_base.py" in names
    md = fmpy.read_model_description(str(path))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert len(md.outputs) == len(outputs) and len(md.initialUnknowns) == len(outputs)


def test_variable_names_are_the_shared_lists(built_fmus):
    def names(fmu, causality):
        md = fmpy.read_model_description(str(built_fmus / f"{fmu}.fmu"))
        return [v.name for v in md.modelVariables if v.causality == causality]

    assert names("Vehicle", "input") == VEHICLE_INPUTS
    assert names("Vehicle", "output") == VEHICLE_OUTPUTS
    assert names("Road", "output") == ROAD_OUTPUTS
    for controller in CONTROLLER_FMUS:
        assert names(controller, "input") == MEASUREMENTS
        assert names(controller, "output") == COMMANDS
    units = {v.name: v.unit for v in fmpy.read_model_description(str(built_fmus / "Vehicle.fmu")).modelVariables}
    assert units["roll_rate"] == "rad/s" and units["damper_c_fl"] == "N.s/m" and units["mass"] == "kg"


def test_vehicle_fmu_runs_alone_at_equilibrium(built_fmus):
    res = fmpy.simulate_fmu(str(built_fmus / "Vehicle.fmu"), stop_time=0.5, step_size=1e-3,
                            output=["heave", "roll", "tire_f_fl"])
    p = load_params()
    assert np.max(np.abs(res["heave"])) < 1e-12 and np.max(np.abs(res["roll"])) < 1e-12
    assert res["tire_f_fl"][-1] == pytest.approx(p.static_tire_loads[0])


def test_vehicle_fmu_parameters_are_applied(built_fmus):
    heavy = fmpy.simulate_fmu(str(built_fmus / "Vehicle.fmu"), stop_time=0.01, step_size=1e-3,
                              start_values={"mass": 2400.0}, output=["tire_f_fl"])
    p = load_params(overrides={"mass": 2400.0})
    assert heavy["tire_f_fl"][-1] == pytest.approx(p.static_tire_loads[0])


def test_road_fmu_runs_alone_and_delays_the_rear(built_fmus):
    res = fmpy.simulate_fmu(str(built_fmus / "Road.fmu"), stop_time=10.0, step_size=1e-3, output_interval=1e-3)
    assert res["road_z_fl"].max() == pytest.approx(0.15, abs=1e-3)
    p = load_params()
    t = res["time"]
    delay = t[np.argmax(res["road_z_rl"])] - t[np.argmax(res["road_z_fl"])]
    assert delay == pytest.approx(p.wheelbase / (30 / 3.6), abs=1.5e-3)


def test_passive_fmu_commands_nominal_damping(built_fmus):
    res = fmpy.simulate_fmu(str(built_fmus / "Passive.fmu"), stop_time=0.01, step_size=1e-3)
    p = load_params()
    assert np.all(res["c_cmd_fl"] == p.c_nominal) and np.all(res["arb_cmd_front"] == 0.0)


@pytest.mark.parametrize("fmu, variable", [("Vehicle", "road_z_fl"), ("Vehicle", "a_y"), ("Passive", "roll_rate")])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_nan_or_inf_input_is_refused_naming_the_variable(built_fmus, fmu, variable, bad):
    """doStep returns a non-OK status (fmi2Discard, pythonfmu's only non-fatal one), logs an error, keeps outputs."""
    path = str(built_fmus / f"{fmu}.fmu")
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = fmpy.extract(path)
    messages = []

    def logger(component, instance, status, category, message):
        messages.append((status, message.decode()))

    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="nan-check")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    before = slave.getReal(out_vr)
    slave.setReal([vr[variable]], [bad])
    with pytest.raises(Exception, match="discard"):  # fmpy raises on any non-OK doStep status
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert any(s == 3 and variable in m for s, m in messages), messages  # error-level log names the input
    after = slave.getReal(out_vr)
    assert after == before and all(math.isfinite(x) for x in after)  # no garbage
    slave.terminate()
    slave.freeInstance()


def test_invalid_vehicle_parameter_fails_initialisation_with_a_message(built_fmus):
    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    # pythonfmu turns the slave's exception into fmi2Fatal (it cannot return fmi2Error), which fmpy raises
    with pytest.raises(fmpy.fmi1.FMICallException, match="fmi2ExitInitializationMode failed"):
        fmpy.simulate_fmu(str(built_fmus / "Vehicle.fmu"), stop_time=0.01, step_size=1e-3,
                          start_values={"mass": -5.0}, logger=logger, debug_logging=True)
    assert any("mass" in m for m in messages), messages


def test_build_manifest_tells_an_out_of_date_folder(built_fmus, tmp_path):
    import json
    import shutil

    from fmus.build import MANIFEST, is_up_to_date

    assert is_up_to_date(built_fmus)
    stale = tmp_path / "stale"
    shutil.copytree(built_fmus, stale)
    manifest = json.loads((stale / MANIFEST).read_text())
    manifest["sources_digest"] = "0" * 16  # as if built from older sources
    (stale / MANIFEST).write_text(json.dumps(manifest))
    assert not is_up_to_date(stale)
    (stale / MANIFEST).unlink()
    assert not is_up_to_date(stale)
