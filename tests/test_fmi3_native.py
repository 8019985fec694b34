"""FMI 3.0 twins of the native FMUs (fmus.native.fmi3 + templates/fmi3_glue.c): the same C model behind the FMI 3.0 API.

* The FMUs: fmpy validation with zero problems, the FMI 2.0 FMU's variables (plus the independent ``time``),
  capabilities and model structure under their FMI 3.0 names, only the FMI 3.0 API exported, cross-check files,
  deterministic build, rebuild from ``sources/``.
* Equivalence: on every built-in scenario (the first EQUIVALENCE_S seconds: every scenario's event has begun by
  then) and for every controller case, the car driven through the master by the FMI 3.0 controller, with the
  FMI 2.0 native FMU of the same controller fed the same measurements beside it, gives bit-identical commands;
  ``cosim run --native --fmi-version 3`` writes the same result.csv as ``--native``.
* FMI behaviour: NaN/inf input and a step other than the design sample time -> fmi3Error with a message through
  the FMI 3.0 logger, FMU state get/set/serialise, fmi3Reset, two instances, token check, no event mode.
* Not only our controllers: the same layer makes an FMI 3.0 twin of a hand-written plant-like FMI 2.0 FMU
  (tests/fixtures/c_fmu_plant: variable step, Integer, Boolean and String variables) that runs bit for bit like it.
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

from controllers.catalogue import CONTROLLERS as CATALOGUE
from cosim.master.errors import SimulationError
from cosim.master.execution import simulate_system
from cosim.master.simulator import Simulator
from cosim.master.system import Component, Connection, System, connect
from cosim.study.car import CarFmus, car_system
from fmus.native.fmi3 import Fmi3TranslationError, fmi3_model_description
from plant.scenarios import builtin_scenarios
from plant.signals import COMMANDS, MEASURED_ACCELERATIONS, MEASUREMENTS
from tests.support import drive_fmu, fmu_state_round_trip, require_compiler

REPO = Path(__file__).resolve().parent.parent
CONTROLLERS = {name: entry.model_identifier for name, entry in CATALOGUE.items()}
CASES = {name: (name, {}) for name in CONTROLLERS} | {"skyhook-on-off": ("skyhook", {"on_off": True})}
STEP = 1e-3
EQUIVALENCE_S = 2.5  # s of each scenario: ramp, turns and sine with dwell start at 1 s, the bumps and roads earlier


def _variables(path: Path) -> list[tuple]:
    md = fmpy.read_model_description(str(path))
    types = {"Float64": "Real", "Int32": "Integer"}
    return [(v.name, v.valueReference, types.get(v.type, v.type), v.causality, v.variability, v.initial, v.unit,
             None if v.start is None else str(v.start).lower()) for v in md.modelVariables]


# ---- the FMUs ---------------------------------------------------------------------------------------
def test_every_fmi3_twin_validates_with_zero_problems(native3_fmus):
    for ident in CONTROLLERS.values():
        fmu = native3_fmus / f"{ident}.fmu"
        assert validate_fmu(str(fmu)) == [], ident
        assert fmpy.read_model_description(str(fmu)).fmiVersion == "3.0"
    proc = subprocess.run([sys.executable, "-m", "cosim", "validate", "--native", "--fmi-version", "3",
                           "--fmu-dir", str(native3_fmus)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count(": ok (FMI 3.0)") == len(CONTROLLERS) + 2  # and the Vehicle and Road twins


def test_fmi3_twins_have_the_fmi2_variables_capabilities_and_structure(native_fmus, native3_fmus):
    for ident in CONTROLLERS.values():
        two, three = native_fmus / f"{ident}.fmu", native3_fmus / f"{ident}.fmu"
        md2, md3 = fmpy.read_model_description(str(two)), fmpy.read_model_description(str(three))
        twin = _variables(three)
        assert twin[0][:4] == ("time", len(md2.modelVariables), "Real", "independent")  # FMI 3.0 requires it
        assert twin[1:] == _variables(two), ident  # names, value references, types, units, start values
        cs2, cs3 = md2.coSimulation, md3.coSimulation
        assert cs3.modelIdentifier == cs2.modelIdentifier == ident and cs3.needsExecutionTool is False
        assert cs3.canGetAndSetFMUstate and cs3.canSerializeFMUstate
        assert cs3.canHandleVariableCommunicationStepSize == cs2.canHandleVariableCommunicationStepSize
        assert not (cs3.hasEventMode or cs3.mightReturnEarlyFromDoStep or cs3.providesIntermediateUpdate)
        assert md3.instantiationToken != md2.guid
        assert [u.variable.name for u in md3.outputs] == [u.variable.name for u in md2.outputs] == COMMANDS
        assert [u.variable.name for u in md3.initialUnknowns] == [u.variable.name for u in md2.initialUnknowns]
        with zipfile.ZipFile(three) as z:
            names = set(z.namelist())
            build = z.read("sources/buildDescription.xml").decode()
        assert {f"binaries/x86_64-linux/{ident}.so", "sources/fmi3_glue.c", "sources/fmi3_model.h",
                "sources/fmi2_glue.c", "sources/law.c", "sources/law.h", "sources/fmi3Functions.h"} <= names
        assert re.findall(r'SourceFile name="([^"]+)"', build) == ["fmi3_glue.c", "law.c"]


def test_fmi3_binaries_export_the_fmi3_api_only(native3_fmus, tmp_path):
    for ident in CONTROLLERS.values():
        with zipfile.ZipFile(native3_fmus / f"{ident}.fmu") as z:
            z.extractall(tmp_path / ident)
        so = tmp_path / ident / "binaries" / "x86_64-linux" / f"{ident}.so"
        exported = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                                  check=True).stdout
        names = {line.split()[-1] for line in exported.splitlines() if " T " in line}
        assert len(names) == 75 and all(n.startswith("fmi3") for n in names), sorted(names)  # every FMI 3.0 function
        ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
        assert "python" not in ldd.lower()


def test_the_fmi3_build_is_deterministic_and_rebuilds_from_sources(native3_fmus, tmp_path):
    from fmus.native import build_native_fmu

    again = build_native_fmu("lqr-ca", tmp_path / "again", fmi_version=3)
    assert again.read_bytes() == (native3_fmus / "LqrCa.fmu").read_bytes()
    work = tmp_path / "unzipped"
    with zipfile.ZipFile(again) as z:
        z.extractall(work)
    build = fmpy.model_description.read_build_description(str(again))
    sources = [str(work / "sources" / f) for f in build[0].sourceFileSets[0].sourceFiles]
    so = work / "binaries" / "x86_64-linux" / "LqrCa.so"
    subprocess.run([require_compiler(), "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra",
                    "-Werror", f"-I{work / 'sources'}", *sources, "-o", str(tmp_path / "rebuilt.so")], check=True)
    shutil.copy(tmp_path / "rebuilt.so", so)
    rebuilt = tmp_path / "Rebuilt.fmu"
    shutil.make_archive(str(tmp_path / "Rebuilt"), "zip", work)
    (tmp_path / "Rebuilt.zip").rename(rebuilt)
    inputs = np.random.default_rng(3).normal(0.0, 0.05, (300, len(MEASUREMENTS)))
    assert np.array_equal(drive(rebuilt, inputs), drive(native3_fmus / "LqrCa.fmu", inputs))


def test_fmi3_cross_check_files_reproduce_and_equal_the_fmi2_references(native_fmus, native3_fmus):
    from fmpy.util import read_csv

    from fmus.cross_check import REL_TOL, verify_in_subprocess

    deviations = verify_in_subprocess([native3_fmus / f"{i}.fmu" for i in CONTROLLERS.values()])
    assert all(d <= REL_TOL for d in deviations.values()), deviations
    for ident in CONTROLLERS.values():
        assert "FMI 3.0 co-simulation" in (native3_fmus / f"{ident}_ReadMe.md").read_text()
        three, two = read_csv(native3_fmus / f"{ident}_ref.csv"), read_csv(native_fmus / f"{ident}_ref.csv")
        assert three.dtype.names == two.dtype.names
        assert all(np.array_equal(three[n], two[n]) for n in two.dtype.names), ident  # same inputs, same C


# ---- equivalence through the master -----------------------------------------------------------------
@pytest.mark.parametrize("scenario", list(builtin_scenarios()))
@pytest.mark.parametrize("case", list(CASES))
def test_the_fmi3_twin_in_the_closed_loop_commands_bit_for_bit_what_the_fmi2_fmu_commands(
        case, scenario, built_fmus, native_fmus, native3_fmus):
    controller, parameters = CASES[case]
    ident = CONTROLLERS[controller]
    text = Path(builtin_scenarios()[scenario]).read_text()
    fmus = CarFmus.in_folder(built_fmus, controller, controller_dir=native3_fmus)
    system = car_system(fmus, controller, scenario_text=text, parameters={"controller": dict(parameters)})
    # the FMI 2.0 FMU of the same law beside it, fed the same measurements, its commands unconnected
    system.components.append(Component("shadow", native_fmus / f"{ident}.fmu", dict(parameters)))
    system.connections += [Connection("vehicle", MEASURED_ACCELERATIONS.get(n, n), "shadow", n) for n in MEASUREMENTS]
    record = [(c, n) for c in ("controller", "shadow") for n in COMMANDS] + [("vehicle", "roll")]
    run = simulate_system(system, stop_time=EQUIVALENCE_S, step_size=STEP, record=record)
    assert not run.partial, run.error
    r = run.samples
    for n in COMMANDS:
        assert np.array_equal(r[f"controller.{n}"], r[f"shadow.{n}"]), (case, scenario, n)
    assert np.ptp(r["vehicle.roll"]) > 0  # the car moves: the controllers see changing measurements
    if controller != "passive":
        assert np.ptp(r["controller.arb_cmd_front"]) > 0 or np.ptp(r["controller.c_cmd_fl"]) > 0


def test_cosim_run_native_fmi3_writes_the_result_of_the_fmi2_native_run(native_fmus, native3_fmus, tmp_path):
    """The whole car as FMI 3.0 twins (road, vehicle, controller) against the FMI 2.0 native car: the same
    result.csv, byte for byte; --fmi-version 3 without the native FMUs is refused."""
    import json

    common = [sys.executable, "-m", "cosim", "run", "--scenario", "ramp", "--controller", "lpv-hinf", "--native",
              "--stop-time", "1.5"]
    for out, extra in (("two", ["--fmu-dir", str(native_fmus)]),
                       ("three", ["--fmi-version", "3", "--fmu-dir", str(native3_fmus)])):
        proc = subprocess.run(common + ["--out", str(tmp_path / out)] + extra, capture_output=True, text=True,
                              cwd=REPO)
        assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "three" / "result.csv").read_bytes() == (tmp_path / "two" / "result.csv").read_bytes()
    assert json.loads((tmp_path / "three" / "metrics.json").read_text())["run"]["fmu_kind"] == "native"
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--scenario", "ramp", "--controller", "passive",
                           "--fmu-kind", "pythonfmu", "--fmi-version", "3", "--out", str(tmp_path / "x")],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "--fmi-version 3 needs the native FMUs" in proc.stderr


# ---- FMI behaviour ----------------------------------------------------------------------------------
def drive(fmu: Path, inputs: np.ndarray, parameters: dict | None = None) -> np.ndarray:
    """Commands of a controller FMU stepped through ``inputs`` (rows of MEASUREMENTS), the master's convention."""
    return drive_fmu(fmu, inputs, MEASUREMENTS, COMMANDS, parameters, name="controller", step=STEP)


def _initialized(sim: Simulator) -> Simulator:
    sim.instantiate()
    sim.setup_experiment(0.0)
    sim.enter_initialization_mode()
    sim.exit_initialization_mode()
    return sim


def test_nan_input_and_a_wrong_step_are_fmi3errors_logged_through_the_fmi3_logger(native3_fmus):
    for ident in ("HinfCa", "Skyhook"):
        with _initialized(Simulator("ctl", native3_fmus / f"{ident}.fmu")) as sim:
            sim.do_step(0.0, STEP)
            before = sim.get(COMMANDS)
            sim.set({"defl_rate_fr": float("nan")})
            with pytest.raises(SimulationError) as info:
                sim.do_step(STEP, STEP)
            assert info.value.status == 3 and info.value.status_name == "fmi3Error"
            assert str(info.value) == ("FMU 'ctl': fmi3DoStep returned fmi3Error at t=0.001 s: input defl_rate_fr "
                                       "is nan at t=0.001 s")
            assert sim.get(COMMANDS) == before  # the outputs keep the last valid step
            sim.set({"defl_rate_fr": 0.0})
            with pytest.raises(SimulationError):  # the instance stays in the error state
                sim.do_step(2 * STEP, STEP)
    with _initialized(Simulator("ctl", native3_fmus / "LqrCa.fmu")) as sim:
        with pytest.raises(SimulationError) as info:
            sim.do_step(0.0, 2 * STEP)
    assert str(info.value) == ("FMU 'ctl': fmi3DoStep returned fmi3Error at t=0 s: fmi3DoStep: communication step "
                               "0.002 s is not the design sample time 0.001 s of this controller")
    inputs = np.full((4, len(MEASUREMENTS)), np.inf)
    with pytest.raises(SimulationError, match="fmi3ExitInitializationMode returned fmi3Error at t=0 s: input heave "
                                              "is inf"):
        drive(native3_fmus / "Passive.fmu", inputs)


def test_fmi3_state_get_set_serialise_and_reset_restore_the_law(native3_fmus):
    inputs = np.random.default_rng(11).normal(0.0, 0.05, (1200, len(MEASUREMENTS)))
    with Simulator("ctl", native3_fmus / "LpvHinf.fmu") as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.enter_initialization_mode()
        u, y = sim.block("Real", MEASUREMENTS), sim.block("Real", COMMANDS)
        u.values[:] = inputs[0]
        u.write()
        sim.exit_initialization_mode()

        def run(first: int, count: int) -> np.ndarray:
            out = []
            for k in range(first, first + count):
                u.values[:] = inputs[k]
                u.write()
                sim.do_step((k - 1) * STEP, STEP)
                out.append(y.read().copy())
            return np.array(out)

        start = run(1, 400)
        fmu = sim._fmu  # fmpy's FMU3Slave on the master's instance
        first, again, third, blob = fmu_state_round_trip(fmu, run, 401, 400, fmi3=True)
        assert sim.get(["time"]) == [pytest.approx(0.8)]
        fmu.reset()  # fmi3Reset: back to the instantiated state, start values
        sim.enter_initialization_mode()
        u.values[:] = inputs[0]
        u.write()
        sim.exit_initialization_mode()
        after_reset = run(1, 400)
    assert len(blob) > 0
    assert np.array_equal(first, again) and np.array_equal(first, third) and np.array_equal(start, after_reset)
    assert np.ptp(first[:, 0]) > 0


def test_two_fmi3_instances_in_one_process_keep_separate_state(native3_fmus):
    inputs = np.random.default_rng(5).normal(0.0, 0.05, (500, len(MEASUREMENTS)))
    alone_a, alone_b = drive(native3_fmus / "HinfCa.fmu", inputs), drive(native3_fmus / "HinfCa.fmu", -0.5 * inputs)
    with Simulator("a", native3_fmus / "HinfCa.fmu") as a, Simulator("b", native3_fmus / "HinfCa.fmu") as b:
        outs = []
        for sim, x in ((a, inputs), (b, -0.5 * inputs)):
            sim.instantiate()
            sim.setup_experiment(0.0)
            sim.enter_initialization_mode()
            outs.append((sim, sim.block("Real", MEASUREMENTS), sim.block("Real", COMMANDS), x, []))
        for k in range(len(inputs)):
            for sim, u, y, x, out in outs:  # interleaved
                u.values[:] = x[k]
                u.write()
                if k == 0:
                    sim.exit_initialization_mode()
                else:
                    sim.do_step((k - 1) * STEP, STEP)
                out.append(y.read().copy())
    assert np.array_equal(np.array(outs[0][4]), alone_a) and np.array_equal(np.array(outs[1][4]), alone_b)
    assert not np.array_equal(alone_a, alone_b)


def test_a_wrong_token_and_event_mode_are_refused_at_instantiation(native3_fmus, tmp_path):
    from fmpy.fmi3 import FMU3Slave

    fmu = native3_fmus / "Groundhook.fmu"
    unzipped = tmp_path / "g"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzipped)
    messages = []
    slave = FMU3Slave(guid="{not-the-token}", unzipDirectory=str(unzipped), modelIdentifier="Groundhook")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
    md = fmpy.read_model_description(str(fmu))
    slave = FMU3Slave(guid=md.instantiationToken, unzipDirectory=str(unzipped), modelIdentifier="Groundhook")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(eventModeUsed=True,
                          logMessage=lambda env, status, category, message: messages.append(message.decode()))
    assert messages == [f"instantiation token {{not-the-token}} does not match {md.instantiationToken}",
                        'Groundhook has no event mode (hasEventMode="false")']


# ---- the modelDescription translation -----------------------------------------------------------------
_MD2 = ('<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{{g}}"><CoSimulation modelIdentifier="M"/>'
        '<ModelVariables>{}</ModelVariables></fmiModelDescription>')


def test_the_translation_keeps_strings_and_integers_and_refuses_what_it_cannot_translate():
    xml, time_vr = fmi3_model_description(_MD2.format(
        '<ScalarVariable name="s" valueReference="0" causality="parameter" variability="fixed"><String start="a b"/>'
        '</ScalarVariable><ScalarVariable name="i" valueReference="4" causality="input" variability="discrete">'
        '<Integer start="2" min="0"/></ScalarVariable>'), "{t}")
    assert time_vr == 5
    assert '<String name="s" valueReference="0" causality="parameter" variability="fixed">' in xml
    assert '<Start value="a b" />' in xml and '<Int32 name="i" valueReference="4" causality="input"' in xml
    for variables, problem in (
            ('<ScalarVariable name="a" valueReference="0"><Real/></ScalarVariable>'
             '<ScalarVariable name="b" valueReference="0"><Boolean/></ScalarVariable>', "not unique across types"),
            ('<ScalarVariable name="e" valueReference="0"><Enumeration declaredType="E"/></ScalarVariable>',
             "Enumeration is not translated"),
            ('<ScalarVariable name="time" valueReference="0"><Real/></ScalarVariable>', "called 'time'")):
        with pytest.raises(Fmi3TranslationError, match=problem):
            fmi3_model_description(_MD2.format(variables), "{t}")


# ---- the FMI 3.0 layer on an FMI 2.0 implementation fmus.native did not generate ---------------------------------
LAG = Path(__file__).parent / "fixtures" / "c_fmu_plant"


@pytest.fixture(scope="module")
def lag_fmus(tmp_path_factory) -> tuple[Path, Path]:
    """tests/fixtures/c_fmu_plant (a plant-like FMI 2.0 FMU: variable step, Integer, Boolean, String) as FMI 2.0 and
    as the FMI 3.0 twin fmus.native.fmi3 makes of it."""
    from fmus.native.fmi3 import fmi3_files, fmi3_source_files
    from fmus.native.package import FMI_HEADERS, fmi_headers_dir

    cc = require_compiler()
    work = tmp_path_factory.mktemp("lag")
    headers = fmi_headers_dir()
    files = {"modelDescription.xml": (LAG / "modelDescription.xml").read_bytes(),
             "sources/lag.c": (LAG / "lag.c").read_bytes()}
    files |= {f"sources/{h}": (headers / h).read_bytes() for h in FMI_HEADERS}
    twin = fmi3_files(files, "Lag", wrapped_sources=("lag.c",), wrapped_glue="lag.c", headers_dir=headers)
    out = []
    for version, fileset, platform, sources in ((2, files, "linux64", ("lag.c",)),
                                                (3, twin, "x86_64-linux", fmi3_source_files(("lag.c",), "lag.c"))):
        folder = work / f"fmi{version}"
        for name, data in fileset.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            (folder / name).write_bytes(data)
        binary = folder / "binaries" / platform / "Lag.so"
        binary.parent.mkdir(parents=True)
        subprocess.run([cc, "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=hidden",
                        "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter", f"-I{folder / 'sources'}",
                        *(str(folder / "sources" / s) for s in sources), "-o", str(binary), "-lm"], check=True)
        fmu = work / f"Lag{version}.fmu"
        with zipfile.ZipFile(fmu, "w") as z:
            for path in sorted(p for p in folder.rglob("*") if p.is_file()):
                z.write(path, path.relative_to(folder).as_posix())
        out.append(fmu)
    return out[0], out[1]


@pytest.mark.fmu
def test_the_fmi3_layer_wraps_an_fmi2_model_it_did_not_generate(lag_fmus, cosim_test_fmus):
    lag2, lag3 = lag_fmus
    assert validate_fmu(str(lag2)) == [] and validate_fmu(str(lag3)) == []
    assert [v[:4] for v in _variables(lag3)][1:] == [v[:4] for v in _variables(lag2)]
    params = {"k": 2.0, "tau": 0.05, "label": "front-left"}
    system = System([Component("src", cosim_test_fmus["source"]), Component("two", lag2, params),
                     Component("three", lag3, params)],
                    [connect(f"src.{a}", f"{lag}.{b}") for lag in ("two", "three")
                     for a, b in (("y_sin", "u"), ("count", "n"), ("flag", "b"))])
    run = simulate_system(system, stop_time=1.0, step_size=0.01)
    assert not run.partial, run.error
    r = run.samples
    for name in ("x", "steps", "high"):  # Real, Integer and Boolean through the FMI 3.0 glue: bit for bit
        assert np.array_equal(r[f"three.{name}"], r[f"two.{name}"]), name
    x = np.zeros(len(r))  # exact discretisation x_j = k u + (x_{j-1} - k u) exp(-h / tau), u = sin(2 pi t_j)
    for j in range(1, len(r)):
        u = np.sin(2 * np.pi * 0.01 * j)
        x[j] = 2.0 * u + (x[j - 1] - 2.0 * u) * np.exp(-0.01 / 0.05)
    np.testing.assert_allclose(r["three.x"], x, rtol=0, atol=2e-15)  # measured max difference: 6.7e-16 (sin of t_j)
    assert np.array_equal(r["three.steps"], 2 * np.arange(len(r)))  # steps taken + src.count
    assert 0 < r["three.high"].sum() < len(r)
    # variable communication steps (fmpy, 0.02 s) and the String parameter
    start = params | {"u": 1.0, "n": 3, "b": True}
    a, b = (fmpy.simulate_fmu(str(f), stop_time=1.0, step_size=0.02, output_interval=0.02, start_values=start)
            for f in (lag2, lag3))
    assert all(np.array_equal(a[n], b[n]) for n in a.dtype.names) and np.ptp(b["x"]) > 1.0
    with Simulator("lag", lag3) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.set_start_values({"label": "rear-right"})
        sim.enter_initialization_mode()
        sim.exit_initialization_mode()
        assert sim.get(["label", "time"]) == ["rear-right", 0.0]
        sim.set({"u": float("nan")})
        with pytest.raises(SimulationError, match=r"fmi3DoStep returned fmi3Error at t=0 s: fmi3DoStep: input u is "):
            sim.do_step(0.0, 0.01)


@pytest.mark.fmu
def test_build_both_versions_and_refuse_fmi3_for_the_pythonfmu_build(tmp_path):
    require_compiler()
    proc = subprocess.run([sys.executable, "-m", "fmus.native", "--controller", "passive", "--fmi-version", "both",
                           "--out", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [str(tmp_path / "Passive.fmu"), str(tmp_path / "fmi3" / "Passive.fmu")]
    versions = [fmpy.read_model_description(str(p)).fmiVersion for p in map(Path, proc.stdout.split())]
    assert versions == ["2.0", "3.0"]
    proc = subprocess.run([sys.executable, "-m", "cosim", "build", "--fmi-version", "3", "--out", str(tmp_path / "x")],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "--fmi-version applies to --native" in proc.stderr


def test_the_fmi3_folder_is_up_to_date_for_fmi3_only(native_fmus, native3_fmus):
    from fmus.native import is_up_to_date

    assert is_up_to_date(native3_fmus, 3) and not is_up_to_date(native3_fmus, 2)
    assert is_up_to_date(native_fmus, 2) and not is_up_to_date(native_fmus, 3)


@pytest.mark.parametrize("scenario", sorted(builtin_scenarios()))
def test_the_fmi3_car_equals_the_fmi2_car_on_every_built_in_scenario(scenario, native_fmus, native3_fmus):
    """Road, Vehicle and controller twins (FMI 3.0) against the FMI 2.0 native car through the master: every
    recorded signal bit for bit, 2.5 s of every built-in scenario (sh-add: active ARB, every corner switching)."""
    from cosim.master.execution import simulate_system
    from cosim.study.car import car_system
    from cosim.study.experiment import RESULT_COLUMNS

    text = builtin_scenarios()[scenario].read_text()
    runs = [simulate_system(car_system(folder, "sh-add", scenario_text=text), stop_time=2.5, step_size=1e-3,
                            record=RESULT_COLUMNS, names="flat") for folder in (native_fmus, native3_fmus)]
    assert not runs[0].partial and not runs[1].partial, (runs[0].error, runs[1].error)
    for name in runs[0].samples.dtype.names:
        assert np.array_equal(runs[0].samples[name], runs[1].samples[name]), name
