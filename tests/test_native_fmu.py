"""Native (C, Python-free) controller FMUs (fmus.native): equivalence with the pythonfmu FMUs, portability, FMI.

* Equivalence: every controller's native FMU and its pythonfmu FMU, driven by the same recorded closed-loop
  measurement sequence (the controller inputs of a two-bumps and a sine-with-dwell run of the car with the
  pythonfmu controller), give the same commands to 1e-12 relative (LPV-H-inf: 1e-11, see LPV_TOLERANCE); the
  closed loops of the car with either FMU agree to 1e-9.
* Portability: a C host (tests/fixtures/c_host/host.c, compiled here) dlopen()s the native binary with no Python
  in the process and reproduces the commands; the binaries do not link libpython.
* FMI: fmpy validation, cross-check files, two independent instances, NaN input -> fmi2Error + log message,
  FMU state get/set/serialise, parameters, deterministic build, rebuild from sources/.
"""
from __future__ import annotations

import dataclasses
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
from cosim.study.car import car_system
from plant.params import load_params
from plant.scenarios import builtin_scenarios
from plant.signals import COMMANDS, MEASUREMENTS
from tests.support import drive_fmu, fmu_state_round_trip, require_compiler

HOST_SOURCE = Path(__file__).parent / "fixtures" / "c_host" / "host.c"
REPO = Path(__file__).resolve().parent.parent

#: CLI name -> FMU model identifier of every catalogued controller
CONTROLLERS = {name: entry.model_identifier for name, entry in CATALOGUE.items()}
#: the cases: controller and its FMU parameters (the two-state Skyhook through the on_off parameter)
CASES = {name: (name, {}) for name in CONTROLLERS} | {"skyhook-on-off": ("skyhook", {"on_off": True})}
#: recorded closed-loop sequences: scenario and how much of it (s)
SEQUENCES = {"two-bumps": 4.0, "sine-dwell": 3.0}
STEP = 1e-3
TOLERANCE = 1e-12
#: LPV-H-inf: the law itself is conditioned at ~1e-12: the numpy (BLAS) evaluation of the interpolated vertex
#: controllers differs by 1.2e-12 (relative to the channel peak) from an 80-bit long-double evaluation on these
#: sequences (slow controller modes, |z| up to 0.9996, integrate the last-bit rounding of the 16-vertex sum).
#: Summing in a different order than OpenBLAS (the C sums in index order, without FMA) gives ~2e-12.
LPV_TOLERANCE = 1e-11
#: H-inf + CA: the anti-windup model (slow modes) integrates the same BLAS-versus-index-order rounding; with the ARB
#: commands rate limited it works on every ARB move: 1.01e-12 on sine-dwell, 1.88e-12 on the cross-check inputs
#: with a re-tuned weight set (tried, not shipped; 1e-12 before the limiter)
HINF_TOLERANCE = 2e-12
SWITCHING = {"groundhook", "add", "sh-add", "skyhook-on-off"}  # two-state laws (c_min / c_max)


def tolerance(case: str) -> float:
    return {"lpv-hinf": LPV_TOLERANCE, "hinf-ca": HINF_TOLERANCE}.get(CASES[case][0], TOLERANCE)


def relative_error(result: np.ndarray, reference: np.ndarray) -> float:
    """Largest |result - reference| relative to each column's peak |reference| (at least 1 N, 1 N s/m)."""
    scale = np.maximum(np.abs(reference).max(axis=0), 1.0)
    return float(np.max(np.abs(result - reference) / scale))


# ---- fixtures ---------------------------------------------------------------------------------------
def _car(fmu_dir: Path, controller: str, scenario: str, parameters: dict, native: Path | None):
    text = Path(builtin_scenarios()[scenario]).read_text()
    system = car_system(fmu_dir, controller, scenario_text=text, parameters={"controller": dict(parameters)})
    if native is not None:
        system = dataclasses.replace(system, components=[
            dataclasses.replace(c, fmu=native) if c.name == "controller" else c for c in system.components])
    return system


@pytest.fixture(scope="module")
def closed_loops(built_fmus, native_fmus):
    """Closed-loop runs of the car, by (case, scenario, native): every output and the controller's inputs."""
    cache: dict = {}

    def get(case: str, scenario: str, native: bool) -> np.ndarray:
        key = (case, scenario, native)
        if key not in cache:
            controller, parameters = CASES[case]
            fmu = native_fmus / f"{CONTROLLERS[controller]}.fmu" if native else None
            system = _car(built_fmus, controller, scenario, parameters, fmu)
            run = simulate_system(system, stop_time=SEQUENCES[scenario], step_size=STEP)  # every output
            assert not run.partial, run.error
            cache[key] = run.samples
        return cache[key]

    return get


@pytest.fixture(scope="module")
def recorded_inputs(built_fmus, native_fmus):
    """The controller's measurements and commands in the closed loop with the pythonfmu controller."""
    cache: dict = {}

    def get(case: str, scenario: str) -> tuple[np.ndarray, np.ndarray]:
        key = (case, scenario)
        if key not in cache:
            controller, parameters = CASES[case]
            system = _car(built_fmus, controller, scenario, parameters, None)
            record = [("controller", n) for n in MEASUREMENTS + COMMANDS]
            run = simulate_system(system, stop_time=SEQUENCES[scenario], step_size=STEP, record=record)
            assert not run.partial, run.error
            s = run.samples
            cache[key] = (np.column_stack([s[f"controller.{n}"] for n in MEASUREMENTS]),
                          np.column_stack([s[f"controller.{n}"] for n in COMMANDS]))
        return cache[key]

    return get


def drive(fmu: Path, inputs: np.ndarray, parameters: dict | None = None, name: str = "controller") -> np.ndarray:
    """Commands of a controller FMU stepped through ``inputs`` (rows of MEASUREMENTS).

    The master's convention: row 0 is set before fmi2ExitInitializationMode, row k before the step to t_k;
    the outputs are read after (replaying a closed loop's recorded inputs reproduces its commands).
    """
    return drive_fmu(fmu, inputs, MEASUREMENTS, COMMANDS, parameters, name=name, step=STEP)


# ---- the FMUs ---------------------------------------------------------------------------------------
def test_every_native_fmu_validates_with_zero_problems(native_fmus):
    for ident in CONTROLLERS.values():
        assert validate_fmu(str(native_fmus / f"{ident}.fmu")) == [], ident


def test_native_fmus_have_the_pythonfmu_variables_and_need_no_tool(native_fmus, built_fmus):
    def variables(path):
        md = fmpy.read_model_description(str(path))
        return md, [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit,
                     None if v.start is None else str(v.start).lower()) for v in md.modelVariables]

    for ident in CONTROLLERS.values():
        native_md, native = variables(native_fmus / f"{ident}.fmu")
        python_md, python = variables(built_fmus / f"{ident}.fmu")
        normalise = [(n, vr, t, c, var, i, u, None if s is None else str(float(s)) if t == "Real" else s)
                     for n, vr, t, c, var, i, u, s in python]
        assert [(n, vr, t, c, var, i, u, None if s is None else str(float(s)) if t == "Real" else s)
                for n, vr, t, c, var, i, u, s in native] == normalise, ident
        assert native_md.coSimulation.modelIdentifier == python_md.coSimulation.modelIdentifier == ident
        assert native_md.coSimulation.needsExecutionTool is False
        assert python_md.coSimulation.needsExecutionTool is True
        assert native_md.coSimulation.canGetAndSetFMUstate and native_md.coSimulation.canSerializeFMUstate
        with zipfile.ZipFile(native_fmus / f"{ident}.fmu") as z:
            names = set(z.namelist())
        assert {f"binaries/linux64/{ident}.so", "sources/buildDescription.xml", "sources/law.c", "sources/law.h",
                "sources/fmi2_glue.c", "sources/fmi2Functions.h"} <= names
        assert not any(n.startswith("resources/") for n in names)  # no Python sources, no artifact


def _extract_binary(fmu: Path, dest: Path) -> tuple[Path, str]:
    md = fmpy.read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    dest.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return dest / "binaries" / "linux64" / f"{ident}.so", md.guid


def test_native_binaries_do_not_link_or_call_python(native_fmus, tmp_path):
    for ident in CONTROLLERS.values():
        so, _ = _extract_binary(native_fmus / f"{ident}.fmu", tmp_path / ident)
        ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
        assert "python" not in ldd.lower(), ldd
        undefined = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True, text=True,
                                   check=True).stdout
        assert not re.search(r"\bPy|_Py", undefined), undefined
        exported = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                                  check=True).stdout
        # only the FMI 2.0 API is exported (the law's symbols are hidden)
        exported_names = {line.split()[-1] for line in exported.splitlines() if " T " in line}
        assert exported_names >= {"fmi2DoStep", "fmi2Instantiate"}
        assert all(line.split()[-1].startswith("fmi2") for line in exported.splitlines() if " T " in line)


# ---- equivalence ------------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario", list(SEQUENCES))
@pytest.mark.parametrize("case", list(CASES))
def test_native_and_pythonfmu_give_the_same_commands_on_a_recorded_closed_loop(case, scenario, recorded_inputs,
                                                                              built_fmus, native_fmus):
    controller, parameters = CASES[case]
    ident = CONTROLLERS[controller]
    inputs, recorded = recorded_inputs(case, scenario)
    python = drive(built_fmus / f"{ident}.fmu", inputs, parameters)
    native = drive(native_fmus / f"{ident}.fmu", inputs, parameters)
    assert np.array_equal(python, recorded)  # the replay reproduces the closed loop's commands exactly
    assert relative_error(native, python) <= tolerance(case)
    if controller in ("passive", "skyhook", "groundhook", "add", "sh-add"):
        assert np.array_equal(native, python)  # scalar code in the Python order: bit for bit
    if case in SWITCHING:  # the thresholds are really exercised: many switches on every corner
        p = load_params()
        for corner in range(4):
            assert set(np.unique(python[:, corner])) == {p.damper_c_min, p.damper_c_max}
            assert np.count_nonzero(np.diff(python[:, corner])) >= 4, (case, scenario, corner)
    if controller != "passive":  # the ARB commands move too
        assert np.ptp(python[:, 4]) > 100.0


@pytest.mark.parametrize("case", list(CASES))
def test_closed_loop_with_the_native_controller_agrees_with_pythonfmu(case, closed_loops):
    python = closed_loops(case, "two-bumps", False)
    native = closed_loops(case, "two-bumps", True)
    assert python.dtype.names == native.dtype.names
    for name in python.dtype.names[1:]:
        ref = np.asarray(python[name], float)
        peak = float(np.max(np.abs(ref)))
        # measured <= 3e-12 of the peak (LPV-H-inf; the others closer): allowed 1e-11
        assert float(np.max(np.abs(np.asarray(native[name], float) - ref))) <= 1e-11 * peak, (case, name)


def test_limit_parameters_stay_settable_and_agree(recorded_inputs, built_fmus, native_fmus):
    inputs, _ = recorded_inputs("lqr-ca", "two-bumps")
    limits = {"damper_c_min": 800.0, "damper_c_max": 4000.0, "arb_torque_max": 900.0, "arb_lever": 0.5}
    for controller in ("lqr-ca", "hinf-ca", "skyhook", "passive"):
        ident = CONTROLLERS[controller]
        python = drive(built_fmus / f"{ident}.fmu", inputs[:1500], limits)
        native = drive(native_fmus / f"{ident}.fmu", inputs[:1500], limits)
        assert relative_error(native, python) <= TOLERANCE, controller
        assert native[:, :4].min() >= 800.0 and native[:, :4].max() <= 4000.0
        assert np.abs(native[:, 4:]).max() <= 900.0 / 0.5 + 1e-9


# ---- the C host: no Python in the process -------------------------------------------------------------
@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    cc = require_compiler()
    exe = tmp_path_factory.mktemp("c_host") / "host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{headers}", str(HOST_SOURCE),
                    "-ldl", "-o", str(exe)], check=True)
    ldd = subprocess.run(["ldd", str(exe)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower()
    return exe


def _write_inputs(path: Path, inputs: np.ndarray) -> None:
    t = STEP * np.arange(len(inputs))
    lines = ["time," + ",".join(MEASUREMENTS)]
    lines += [",".join(map(repr, [float(ti), *map(float, row)])) for ti, row in zip(t, inputs)]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("case", list(CONTROLLERS))  # the host sets no parameters: not skyhook-on-off
def test_a_c_host_runs_the_native_fmu_without_python(case, c_host, recorded_inputs, native_fmus, tmp_path):
    ident = CONTROLLERS[case]
    inputs, recorded = recorded_inputs(case, "two-bumps")
    so, guid = _extract_binary(native_fmus / f"{ident}.fmu", tmp_path / "fmu")
    in_csv, out_csv = tmp_path / "in.csv", tmp_path / "out.csv"
    _write_inputs(in_csv, inputs)
    proc = subprocess.run([str(c_host), str(so), guid, str(in_csv), str(out_csv), str(len(MEASUREMENTS)),
                           str(len(COMMANDS))], capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr
    assert f"rows={len(inputs)} libpython-mapped: no" in proc.stdout
    out = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    assert relative_error(out[:, 1:], recorded) <= tolerance(case)  # recorded = the pythonfmu FMU's commands


def test_the_c_host_cannot_load_a_pythonfmu_binary(c_host, built_fmus, tmp_path):
    so, guid = _extract_binary(built_fmus / "LqrCa.fmu", tmp_path / "py")
    in_csv = tmp_path / "in.csv"
    _write_inputs(in_csv, np.zeros((3, len(MEASUREMENTS))))
    proc = subprocess.run([str(c_host), str(so), guid, str(in_csv), str(tmp_path / "out.csv"), "20", "6"],
                          capture_output=True, text=True)
    assert proc.returncode == 3 and "undefined symbol" in proc.stderr  # e.g. _Py_NoneStruct: needs libpython


# ---- FMI behaviour ----------------------------------------------------------------------------------
def test_two_instances_in_one_process_keep_separate_state(recorded_inputs, native_fmus):
    inputs, _ = recorded_inputs("hinf-ca", "two-bumps")
    inputs = inputs[:1000]
    alone_a = drive(native_fmus / "HinfCa.fmu", inputs)
    alone_b = drive(native_fmus / "HinfCa.fmu", -0.5 * inputs)
    with Simulator("a", native_fmus / "HinfCa.fmu") as a, Simulator("b", native_fmus / "HinfCa.fmu") as b:
        blocks = []
        for sim, x in ((a, inputs), (b, -0.5 * inputs)):
            sim.instantiate()
            sim.setup_experiment(0.0)
            sim.enter_initialization_mode()
            blocks.append((sim.block("Real", MEASUREMENTS), sim.block("Real", COMMANDS), x))
        outs: list[list[np.ndarray]] = [[], []]
        for k in range(len(inputs)):  # interleaved: a, b, a, b, ...
            for j, (sim, (u, y, x)) in enumerate(zip((a, b), blocks)):
                u.values[:] = x[k]
                u.write()
                if k == 0:
                    sim.exit_initialization_mode()
                else:
                    sim.do_step((k - 1) * STEP, STEP)
                outs[j].append(y.read().copy())
    assert np.array_equal(np.array(outs[0]), alone_a)
    assert np.array_equal(np.array(outs[1]), alone_b)
    assert not np.array_equal(alone_a, alone_b)


def test_nan_input_is_an_fmi2error_with_a_log_message(native_fmus):
    for ident in ("HinfCa", "Skyhook"):
        with Simulator("ctl", native_fmus / f"{ident}.fmu") as sim:
            sim.instantiate()
            sim.setup_experiment(0.0)
            sim.enter_initialization_mode()
            sim.exit_initialization_mode()
            sim.do_step(0.0, STEP)
            before = sim.get(COMMANDS)
            sim.set({"defl_rate_fr": float("nan")})
            with pytest.raises(SimulationError) as info:
                sim.do_step(STEP, STEP)
            assert info.value.status == 3  # fmi2Error (pythonfmu can only report fmi2Discard)
            assert "defl_rate_fr is nan" in str(info.value)
            assert sim.get(COMMANDS) == before  # the outputs keep the last valid step
            sim.set({"defl_rate_fr": float("inf"), "roll": 0.0})
            with pytest.raises(SimulationError):  # the instance stays in the error state
                sim.do_step(2 * STEP, STEP)


def test_fmu_state_get_set_and_serialise_restore_the_law_state(recorded_inputs, native_fmus):
    inputs, _ = recorded_inputs("lpv-hinf", "two-bumps")
    with Simulator("ctl", native_fmus / "LpvHinf.fmu") as sim:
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

        run(1, 800)
        first, again, third, blob = fmu_state_round_trip(sim._fmu, run, 801, 400)
        assert len(blob) > 0
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert np.ptp(first[:, 0]) > 0


def test_cross_check_files_are_written_and_reproduce(native_fmus, built_fmus):
    from fmpy.util import read_csv

    from fmus.cross_check import REL_TOL, verify_in_subprocess

    for ident in CONTROLLERS.values():
        for suffix in ("_in.csv", "_ref.csv", "_ref.opt", "_ReadMe.md"):
            assert (native_fmus / f"{ident}{suffix}").is_file()
    deviations = verify_in_subprocess([native_fmus / f"{i}.fmu" for i in CONTROLLERS.values()])
    assert all(d <= REL_TOL for d in deviations.values()), deviations
    # the same fmpy simulation of the same recorded inputs: native and pythonfmu references agree
    for controller, ident in CONTROLLERS.items():
        native = read_csv(native_fmus / f"{ident}_ref.csv")
        python = read_csv(built_fmus / f"{ident}_ref.csv")
        err = relative_error(np.column_stack([native[n] for n in COMMANDS]),
                             np.column_stack([python[n] for n in COMMANDS]))
        assert err <= tolerance(controller), ident


def test_the_build_is_deterministic_and_rebuilds_from_sources(native_fmus, tmp_path):
    from fmus.native import build_native_fmu

    again = build_native_fmu("hinf-ca", tmp_path / "again")
    assert again.read_bytes() == (native_fmus / "HinfCa.fmu").read_bytes()
    # rebuild the binary from sources/ as a user would on another platform, with the files of buildDescription
    work = tmp_path / "unzipped"
    so, _ = _extract_binary(again, work)
    build = fmpy.model_description.read_build_description(str(again))
    sources = [str(work / "sources" / f) for f in build[0].sourceFileSets[0].sourceFiles]
    rebuilt = tmp_path / "rebuilt.so"
    subprocess.run([require_compiler(), "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra",
                    "-Werror", f"-I{work / 'sources'}", *sources, "-o", str(rebuilt)], check=True)
    shutil.copy(rebuilt, so)
    shutil.make_archive(str(tmp_path / "Rebuilt"), "zip", work)
    rebuilt_fmu = tmp_path / "Rebuilt.fmu"
    (tmp_path / "Rebuilt.zip").rename(rebuilt_fmu)
    inputs = np.random.default_rng(6).normal(0.0, 0.05, (300, len(MEASUREMENTS)))
    assert np.array_equal(drive(rebuilt_fmu, inputs), drive(native_fmus / "HinfCa.fmu", inputs))


def test_cosim_run_native_matches_the_pythonfmu_run_and_says_which_ran(built_fmus, native_fmus, tmp_path):
    """``cosim run --native`` (road, vehicle and controller native) against ``--fmu-kind pythonfmu``; metrics.json
    names the kind of every FMU that ran."""
    import json

    from fmpy.util import read_csv

    common = [sys.executable, "-m", "cosim", "run", "--scenario", "two-bumps", "--controller", "sh-add",
              "--stop-time", "1.0"]
    for out, extra in (("py", ["--fmu-kind", "pythonfmu", "--fmu-dir", str(built_fmus)]),
                       ("native", ["--native", "--fmu-dir", str(native_fmus)])):
        proc = subprocess.run(common + ["--out", str(tmp_path / out)] + extra, capture_output=True, text=True,
                              cwd=REPO)
        assert proc.returncode == 0, proc.stderr
        run = json.loads((tmp_path / out / "metrics.json").read_text())["run"]
        kind = "pythonfmu" if out == "py" else "native"
        assert run["fmu_kind"] == kind and run["fmus"] == {"road": kind, "vehicle": kind, "controller": kind}
    python, native = read_csv(tmp_path / "py" / "result.csv"), read_csv(tmp_path / "native" / "result.csv")
    for name in python.dtype.names:
        assert np.max(np.abs(native[name] - python[name])) <= 1e-9 * max(float(np.max(np.abs(python[name]))), 1e-300)


def test_a_kind_that_contradicts_the_folder_is_refused(built_fmus, tmp_path, capsys):
    from cosim.cli import main

    code = main(["run", "--scenario", "ramp", "--controller", "passive", "--native", "--fmu-dir", str(built_fmus),
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "holds pythonfmu FMUs" in err and err.count("\n") == 1
