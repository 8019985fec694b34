"""The master on FMI 3.0 co-simulation FMUs: a hand-written FMI 3.0 FMU in C (tests/fixtures/c_fmu3, compiled here),
alone and next to FMI 2.0 FMUs, and FMI 3.0 features the master does not support.

* Alone: Float64, Int32 and Boolean inputs and parameters, against the analytic solution and ``fmpy.simulate_fmu``.
* Mixed: a pythonfmu source -> the FMI 2.0 accumulator -> the FMI 3.0 accumulator -> the FMI 2.0 accumulator, with
  Real/Float64, Integer/Int32 and Boolean connections both ways between the versions; Gauss-Seidel and Jacobi
  against their analytic solutions, and as an SSP archive through ``cosim run --ssp``.
* Bad input: model exchange or scheduled execution only, clocks, arrays, Binary, Float32, Int8, Enumeration
  variables, a structural parameter given a value: one ConfigurationError line naming the FMU and the feature.
"""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from cosim.master.errors import ConfigurationError
from cosim.master.execution import simulate_system
from cosim.master.simulator import Simulator
from cosim.master.ssp import export_ssp, load_ssp
from cosim.master.system import Component, System, connect

REPO = Path(__file__).resolve().parent.parent
H = 0.01


def test_the_hand_written_fmi3_fmu_validates_and_the_master_reads_its_types(accumulator3_fmu):
    assert validate_fmu(str(accumulator3_fmu)) == []
    with Simulator("acc", accumulator3_fmu) as sim:
        assert type(sim).__name__ == "Fmi3Simulator" and sim.FMI_VERSION == 3
        types = {n: (v.type, v.causality) for n, v in sim.variables.items()}
    assert types == {"time": ("Real", "independent"), "u": ("Real", "input"), "x": ("Real", "output"),
                     "k": ("Real", "parameter"), "n": ("Integer", "input"), "m": ("Integer", "output"),
                     "offset": ("Integer", "parameter"), "b": ("Boolean", "input"), "c": ("Boolean", "output")}


def test_master_and_fmpy_agree_on_the_fmi3_fmu_alone(accumulator3_fmu):
    start = {"u": 2.0, "k": 0.5, "n": 3, "offset": 4, "b": True}
    ours = simulate_system(System([Component("acc", accumulator3_fmu, start)]), stop_time=1.0, step_size=H)
    theirs = fmpy.simulate_fmu(str(accumulator3_fmu), stop_time=1.0, step_size=H, output_interval=H,
                               start_values=start, output=["x", "m", "c"])
    assert not ours.partial, ours.error
    assert ours.samples.dtype.names == ("time", "acc.x", "acc.m", "acc.c")  # outputs only, not the independent time
    n = np.arange(len(ours.samples))
    # analytic x_n = k u h n; measured max |master - analytic| = 6.7e-16 (rounding of the running sum)
    np.testing.assert_allclose(ours.samples["acc.x"], 0.5 * 2.0 * H * n, rtol=0, atol=1e-15)
    # fmpy computes its communication points differently (rounding of h): agreement to rounding error
    np.testing.assert_allclose(ours.samples["acc.x"], theirs["x"], rtol=1e-12, atol=1e-14)
    assert set(ours.samples["acc.m"]) == {7} and not ours.samples["acc.c"].any()  # Int32 in + parameter; not b
    assert np.array_equal(theirs["m"], np.full(len(theirs), 7)) and not theirs["c"].any()


def test_typed_get_and_set_by_name_and_the_independent_time(accumulator3_fmu):
    with Simulator("acc", accumulator3_fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        sim.set_start_values({"k": 3.0, "offset": -2, "b": True})
        sim.enter_initialization_mode()
        sim.set({"u": 1.5, "n": 10})
        sim.exit_initialization_mode()
        sim.do_step(0.0, 0.25)
        assert sim.get(["time", "x", "m", "c", "offset"]) == [0.25, 3.0 * 1.5 * 0.25, 8, False, -2]
        sim.terminate()


def _mixed_system(source: Path, acc2: Path, acc3: Path) -> System:
    """src -> a2 (FMI 2.0) -> a3 (FMI 3.0) -> b2 (FMI 2.0), Real/Integer/Boolean on every link."""
    return System(
        [Component("src", source), Component("a2", acc2, {"k": 1.0, "offset": 5}),
         Component("a3", acc3, {"k": 2.0, "offset": -1}), Component("b2", acc2, {"k": 0.5})],
        [connect("src.y_ramp", "a2.u"), connect("src.count", "a2.n"), connect("src.flag", "a2.b"),
         connect("a2.x", "a3.u"), connect("a2.m", "a3.n"), connect("a2.c", "a3.b"),
         connect("a3.x", "b2.u"), connect("a3.m", "b2.n"), connect("a3.c", "b2.b")])


def _expected(n_samples: int, delay: int) -> dict[str, np.ndarray]:
    """The analytic samples of :func:`_mixed_system`; ``delay`` = 0 for Gauss-Seidel, 1 for Jacobi (one step per link).

    What an FMU's input holds for sample j (t_j = j h) is the upstream output at t_j (Gauss-Seidel: the upstream
    stepped first) or at t_{j-1} (Jacobi); for sample 0 it is what the upstream output was in initialization mode:
    both accumulators compute m and c only in ExitInitializationMode, so their downstream neighbours start from
    the accumulators' own start values (FMI 2.0: m = 0, c = false; FMI 3.0: m = n + offset = 0, c = not b = true).
    """
    j = np.arange(n_samples)

    def seen(y: np.ndarray, in_initialization) -> np.ndarray:
        out = np.empty_like(y)
        out[0] = in_initialization
        out[1:] = y[1 - delay:len(y) - delay]
        return out

    def integrate(k: float, u: np.ndarray) -> np.ndarray:  # x_j = x_{j-1} + k u h over the step ending at t_j
        return np.cumsum(k * seen(u, 0.0) * H)

    ramp, count = H * j, j  # src.y_ramp(t_j) = t_j, src.count(t_j) = j, src.flag = count odd
    flag = count % 2 == 1
    a2x, a2m, a2c = integrate(1.0, ramp), seen(count, 0) + 5, ~seen(flag, False)
    a3x, a3m, a3c = integrate(2.0, a2x), seen(a2m, 0) - 1, ~seen(a2c, False)
    b2x, b2m, b2c = integrate(0.5, a3x), seen(a3m, 0) + 0, ~seen(a3c, True)
    return {"a2.x": a2x, "a2.m": a2m, "a2.c": a2c, "a3.x": a3x, "a3.m": a3m, "a3.c": a3c,
            "b2.x": b2x, "b2.m": b2m, "b2.c": b2c}


@pytest.mark.parametrize("algorithm, delay", [("gauss-seidel", 0), ("jacobi", 1)])
def test_a_mixed_fmi2_fmi3_system_moves_real_integer_boolean_values_both_ways(
        algorithm, delay, cosim_test_fmus, accumulator_fmu, accumulator3_fmu):
    system = _mixed_system(cosim_test_fmus["source"], accumulator_fmu, accumulator3_fmu)
    run = simulate_system(system, stop_time=1.0, step_size=H, algorithm=algorithm)
    assert not run.partial, run.error
    r = run.samples
    for name, expected in _expected(len(r), delay).items():
        if name.endswith(".x"):  # measured max |master - analytic| = 8.7e-19 (the same sums in another order)
            np.testing.assert_allclose(r[name], expected, rtol=1e-12, atol=1e-15, err_msg=name)
        else:
            assert np.array_equal(r[name].astype(int), np.asarray(expected).astype(int)), name
    assert np.ptp(r["b2.x"]) > 0.01 and len(set(r["b2.m"])) > 50 and 0 < r["b2.c"].sum() < len(r)


def test_a_mixed_system_runs_from_an_ssp_archive_like_the_system_itself(cosim_test_fmus, accumulator_fmu,
                                                                       accumulator3_fmu, tmp_path):
    from fmpy.util import read_csv

    system = _mixed_system(cosim_test_fmus["source"], accumulator_fmu, accumulator3_fmu)
    direct = simulate_system(system, stop_time=1.0, step_size=H)
    ssp = export_ssp(system, tmp_path / "mixed.ssp", step_size=H, stop_time=1.0)
    loaded, step, stop = load_ssp(ssp, unpack_dir=tmp_path / "unpacked")
    assert (step, stop) == (H, 1.0) and loaded.variable("a3", "u").type == "Real"
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert 'name="u" kind="input"' in ssd and "Float64" not in ssd  # SSP connector types: ssc:Real
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--ssp", str(ssp), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    result = read_csv(tmp_path / "out" / "result.csv")
    for name in direct.samples.dtype.names[1:]:
        assert np.array_equal(np.asarray(result[name], float), np.asarray(direct.samples[name], float)), name


def test_an_fmi3_error_names_the_fmu_the_call_the_fmi3_status_and_the_fmus_message(accumulator3_fmu):
    with Simulator("acc", accumulator3_fmu) as sim:
        sim.instantiate()
        sim.setup_experiment(0.0)
        vr, buf = (fmpy.fmi3.fmi3ValueReference * 1)(99), (fmpy.fmi3.fmi3Float64 * 1)()
        status = sim.raw_function("fmi3GetFloat64")(sim.handle, vr, 1, buf, 1)  # no Float64 with vr 99
        error = sim.error("fmi3GetFloat64", status)
    assert status == 3 and error.status_name == "fmi3Error"
    assert str(error) == ("FMU 'acc': fmi3GetFloat64 returned fmi3Error at t=0 s: no variable of this type with this "
                          "value reference")  # the message came through the FMI 3.0 logger, routed to this instance


# ---- FMI 3.0 features the master does not support -------------------------------------------------------------
_CS = '<CoSimulation modelIdentifier="m"/>'
_TIME = '<Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>'
_OUT = '<Float64 name="y" valueReference="1" causality="output"/>'
UNSUPPORTED = {
    "model-exchange": ('<ModelExchange modelIdentifier="m"/>', _TIME + _OUT, "model exchange only"),
    "scheduled-execution": ('<ScheduledExecution modelIdentifier="m"/>', _TIME + _OUT, "scheduled execution only"),
    "clock": (_CS, _TIME + '<Clock name="tick" valueReference="2" causality="input" intervalVariability="constant" '
              'intervalDecimal="0.1"/>', "clocks (variable 'tick' (input)) need event mode"),
    "clocked-variable": (_CS, _TIME + '<Float64 name="z" valueReference="3" causality="output" variability="discrete" '
                         'clocks="2"/><Clock name="tick" valueReference="2" causality="local" '
                         'intervalVariability="constant" intervalDecimal="0.1"/>', "clocks (variable 'z' (output))"),
    "array": (_CS, _TIME + '<Float64 name="v" valueReference="1" causality="output"><Dimension start="3"/></Float64>',
              "array variable 'v' (output)"),
    "binary": (_CS, _TIME + '<Binary name="blob" valueReference="1" causality="parameter" variability="fixed">'
               '<Start value="00"/></Binary>', "Binary variable 'blob' (parameter)"),
    "float32": (_CS, _TIME + '<Float32 name="y32" valueReference="1" causality="output"/>',
                "Float32 variable 'y32' (output)"),
    "int8": (_CS, _TIME + '<Int8 name="small" valueReference="1" causality="input" start="0"/>',
             "Int8 variable 'small' (input)"),
}


def _fake_fmi3(tmp_path: Path, name: str, interfaces: str, variables: str, types: str = "") -> Path:
    """An FMI 3.0 FMU with only a modelDescription.xml: the master must refuse it before loading any binary."""
    md = (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" modelName="{name}" '
          f'instantiationToken="{{00000000-0000-0000-0000-000000000000}}">{interfaces}{types}'
          f'<ModelVariables>{variables}</ModelVariables><ModelStructure/></fmiModelDescription>')
    fmu = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", md)
    return fmu


@pytest.mark.parametrize("case", list(UNSUPPORTED))
def test_an_unsupported_fmi3_feature_fails_in_one_line_naming_the_fmu_and_the_feature(case, tmp_path):
    interfaces, variables, feature = UNSUPPORTED[case]
    fmu = _fake_fmi3(tmp_path, f"Bad_{case.replace('-', '_')}", interfaces, variables)
    with pytest.raises(ConfigurationError) as info:
        System([Component("bad", fmu)]).validate()
    line = str(info.value)
    assert "\n" not in line and line.startswith(f"{fmu.name}: FMI 3.0 ") and feature in line, line
    assert "not support" in line or "only" in line


def test_an_enumeration_input_and_a_structural_parameter_are_refused(tmp_path):
    enum_type = ('<TypeDefinitions><EnumerationType name="Gear"><Item name="low" value="1"/>'
                 '<Item name="high" value="2"/></EnumerationType></TypeDefinitions>')
    fmu = _fake_fmi3(tmp_path, "Enum", _CS, _TIME + '<Enumeration name="gear" valueReference="1" declaredType="Gear" '
                     'causality="input" start="1"/>', enum_type)
    with pytest.raises(ConfigurationError, match=r"Enum\.fmu: FMI 3\.0 Enumeration variable 'gear' \(input\) is not "
                                                 r"supported by the cosim master"):
        System([Component("e", fmu)]).validate()
    fmu = _fake_fmi3(tmp_path, "Structural", _CS, _TIME + _OUT + '<UInt64 name="n" valueReference="2" '
                     'causality="structuralParameter" variability="fixed" start="3"/>')
    with pytest.raises(ConfigurationError, match="UInt64 variable 'n' .structuralParameter."):
        System([Component("s", fmu)]).validate()
    fmu = _fake_fmi3(tmp_path, "Structural64", _CS, _TIME + _OUT + '<Int32 name="n" valueReference="2" '
                     'causality="structuralParameter" variability="fixed" start="3"/>')
    System([Component("s", fmu)]).validate()  # an Int32 structural parameter at its start value is fine
    with pytest.raises(ConfigurationError, match=r"s\.n \(structuralParameter, variability fixed\) cannot be given a "
                                                 r"start value"):
        System([Component("s", fmu, {"n": 4})]).validate()


def test_cosim_run_ssp_of_an_unsupported_fmi3_fmu_prints_one_line_and_exits_2(tmp_path, cosim_test_fmus):
    from lxml import etree

    from cosim.master.ssp import NS

    ssp = export_ssp(System([Component("src", cosim_test_fmus["source"])]), tmp_path / "good.ssp", step_size=H,
                     stop_time=0.1)
    bad_fmu = _fake_fmi3(tmp_path, "Clocked", *UNSUPPORTED["clock"][:2])
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        root = etree.fromstring(src.read("SystemStructure.ssd"))
        component = root.find("ssd:System/ssd:Elements/ssd:Component", NS)
        component.set("source", "resources/Clocked.fmu")
        for child in list(component):
            component.remove(child)  # no connectors, no parameter bindings
        dst.writestr("SystemStructure.ssd", etree.tostring(root))
        dst.write(bad_fmu, "resources/Clocked.fmu")
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--ssp", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: error: ") and "Clocked.fmu: FMI 3.0 clocks" in lines[0]
