"""The cosim command line: every command, and the bad-input paths (one line, exit 2, no traceback)."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from cosim.cli import main
from plant.signals import COMMANDS, VEHICLE_OUTPUTS

METRICS_SHAPE = {
    "scenario": None, "controller": None, "step_size_s": None, "stop_time_s": None,
    "rms": {"roll_deg", "roll_rate_deg_s", "pitch_deg", "pitch_rate_deg_s", "heave_acc_m_s2"},
    "iso2631": {"vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2"},
    "constraint": {"damper_c_min", "damper_c_max", "violations"},
    "run": {"wall_time_s", "real_time_factor", "partial"},
}


def _cosim(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _assert_one_line_error(code, err, *words):
    assert code == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("cosim: error:"), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_list_names_scenarios_and_controllers(capsys):
    code, out, _ = _cosim(capsys, "list")
    assert code == 0
    for name in ("turn-180", "ramp", "two-bumps", "sine-dwell", "passive"):
        assert name in out


def test_cosim_build_wrote_every_fmu_and_its_manifest(built_fmus, native_fmus):
    """The session's FMUs were built by ``cosim build`` and ``cosim build --native`` (tests/conftest.py)."""
    from cosim.study.car import ALL_FMUS

    for folder, native in ((built_fmus, False), (native_fmus, True)):
        assert {p.name for p in folder.glob("*.fmu")} == {f"{n}.fmu" for n in ALL_FMUS}
        assert json.loads((folder / "manifest.json").read_text()).get("native", False) is native


@pytest.mark.fmu
def test_run_builds_the_fmus_a_folder_lacks(capsys, tmp_path):
    folder = tmp_path / "new"
    code, _, err = _cosim(capsys, "run", "--scenario", "ramp", "--controller", "skyhook", "--fmu-kind", "pythonfmu",
                          "--fmu-dir", folder, "--stop-time", "0.2", "--out", tmp_path / "run")
    assert code == 0, err
    assert (folder / "Skyhook.fmu").is_file() and (folder / "Vehicle.fmu").is_file()
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["run"]["fmu_kind"] == "pythonfmu"


def test_validate_native_from_the_command_line(capsys, native_fmus):
    code, out, _ = _cosim(capsys, "validate", "--native", "--fmu-dir", native_fmus)
    assert code == 0 and out.count(": ok") == len(list(native_fmus.glob("*.fmu"))) == 10


def test_run_writes_result_metrics_and_figures(capsys, tmp_path, built_fmus):
    out_dir = tmp_path / "run"
    code, out, err = _cosim(capsys, "run", "--scenario", "ramp", "--controller", "passive", "--stop-time", "2",
                            "--fmu-dir", built_fmus, "--out", out_dir)
    assert code == 0, err
    result = read_csv(str(out_dir / "result.csv"))
    assert result.dtype.names[0] == "time"
    assert set(VEHICLE_OUTPUTS + COMMANDS) <= set(result.dtype.names)
    assert len(result) == 2001 and result["time"][-1] == pytest.approx(2.0)
    metrics = json.loads((out_dir / "metrics.json").read_text())
    for key, sub in METRICS_SHAPE.items():
        assert key in metrics
        if sub:
            assert sub <= set(metrics[key]), key
    assert metrics["scenario"] == "ramp" and metrics["run"]["partial"] is False
    assert metrics["constraint"]["violations"] == 0
    assert metrics["rms"]["roll_deg"] > 0
    assert list((out_dir / "figures").glob("*.png"))
    assert (out_dir / "report.md").is_file()


def test_run_accepts_a_user_scenario_file_and_parameters(capsys, tmp_path, built_fmus):
    scenario = tmp_path / "pothole.toml"
    scenario.write_text('name = "pothole"\nspeed_kmh = 40.0\nduration_s = 1.5\n'
                        '[[road.right]]\ntype = "bump"\nstart_m = 2.0\nlength_m = 1.0\nheight_m = -0.03\n')
    code, _, err = _cosim(capsys, "run", "--scenario", scenario, "--controller", "passive", "--fmu-dir", built_fmus,
                          "--out", tmp_path / "pothole")
    assert code == 0, err
    m = json.loads((tmp_path / "pothole" / "metrics.json").read_text())
    assert m["scenario"] == "pothole" and m["stop_time_s"] == 1.5
    assert m["rms"]["roll_deg"] > 0  # the bump under the right wheels rolls the car


def test_param_reaches_the_components_that_have_it(capsys, tmp_path, built_fmus):
    """``mass=`` reaches the vehicle and the road (the sine with dwell's steer amplitude comes from a slowly
    increasing steer test of the car, FMVSS 126 S7.6); ``vehicle.ixx=`` and ``vehicle.mass=`` only the vehicle."""
    runs = {}
    for name, extra in (("default", []), ("mass", ["--param", "mass=2400"]), ("vehicle.mass", ["--param",
                        "vehicle.mass=2400"]), ("vehicle.ixx", ["--param", "vehicle.ixx=1400"])):
        code, _, err = _cosim(capsys, "run", "--scenario", "sine-dwell", "--controller", "passive", "--stop-time",
                              "2", *extra, "--fmu-dir", built_fmus, "--out", tmp_path / name)
        assert code == 0, err
        runs[name] = read_csv(str(tmp_path / name / "result.csv"))
    default = runs.pop("default")
    assert np.ptp(default["steer"]) > 0 and np.ptp(default["roll"]) > 0
    assert not np.array_equal(runs["mass"]["steer"], default["steer"])  # the road got the heavier car
    for name in ("vehicle.mass", "vehicle.ixx"):
        assert np.array_equal(runs[name]["steer"], default["steer"]), name  # the road did not
        assert not np.array_equal(runs[name]["roll"], default["roll"]), name  # the vehicle did


def test_an_unknown_parameter_lists_the_names(capsys, tmp_path, built_fmus):
    code, _, err = _cosim(capsys, "run", "--scenario", "ramp", "--controller", "passive", "--param", "nope=1",
                          "--fmu-dir", built_fmus, "--out", tmp_path / "o")
    _assert_one_line_error(code, err, "nope", "mass", "ixx", "k_t", "damper_c_max")


@pytest.mark.parametrize("args, words", [
    (["run", "--scenario", "nope", "--controller", "passive"], ["nope", "two-bumps"]),
    (["run", "--scenario", "ramp", "--controller", "skyhook-x"], ["skyhook-x"]),
    (["run", "--scenario", "ramp", "--controller", "passive", "--param", "mas=3"], ["mas"]),
    (["run", "--scenario", "ramp", "--controller", "passive", "--param", "mass=heavy"], ["mass", "heavy"]),
    (["run", "--scenario", "ramp", "--controller", "passive", "--param", "mass"], ["KEY=VALUE"]),
    (["run", "--scenario", "ramp", "--controller", "passive", "--step-size", "-1"], ["step-size"]),
    (["run", "--scenario", "ramp", "--controller", "passive", "--stop-time", "soon"], ["stop-time"]),
    (["run", "--scenario", "missing/file.toml", "--controller", "passive"], ["missing/file.toml"]),
    (["metrics", "missing.csv"], ["missing.csv"]),
    (["validate", "missing.fmu"], ["missing.fmu"]),
    (["frobnicate"], ["frobnicate"]),
])
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, built_fmus, args, words):
    if args[0] in ("run", "compare"):
        args = args + ["--fmu-dir", str(built_fmus), "--out", str(tmp_path / "o")]
    code, _, err = _cosim(capsys, *args)
    _assert_one_line_error(code, err, *words)


def test_malformed_scenario_file_names_the_key(capsys, tmp_path, built_fmus):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nspeed_kmh = -30\nduration_s = 2\n')
    code, _, err = _cosim(capsys, "run", "--scenario", bad, "--controller", "passive", "--fmu-dir", built_fmus,
                          "--out", tmp_path / "o")
    _assert_one_line_error(code, err, "speed_kmh")


NAN_CONTROLLER = """
import math
from pythonfmu import Fmi2Causality
from fmus.fmu_base import ProjectSlave
from plant.signals import COMMANDS, MEASUREMENTS


class Passive(ProjectSlave):
    description = "test double: nominal commands, then NaN damping commands from t = 0.5 s"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_reals(MEASUREMENTS, Fmi2Causality.input)
        self._out = self.add_reals(COMMANDS, Fmi2Causality.output, start=[2750.0] * 4 + [0.0, 0.0])

    def do_step(self, t, h):
        c = math.nan if t + h >= 0.5 else 2750.0
        self.values[self._out.start:self._out.stop] = [c] * 4 + [0.0, 0.0]
        return True
"""


@pytest.fixture(scope="module")
def faulty_fmu_dir(tmp_path_factory, built_fmus):
    """Road and Vehicle as built, and a 'Passive' controller that sends NaN from t = 0.5 s."""
    import shutil

    from fmus.build import FMUS, FmuSpec, build_fmu

    out = tmp_path_factory.mktemp("faulty")
    for name in ("Road", "Vehicle"):
        shutil.copy(built_fmus / f"{name}.fmu", out / f"{name}.fmu")
    script = out / "nan_controller.py"
    script.write_text(NAN_CONTROLLER)
    build_fmu(FmuSpec("Passive", "passive", "passive"), out, script=script)
    assert (out / "Passive.fmu").is_file() and len(FMUS) >= 3
    return out


def test_bad_vehicle_parameter_is_refused_at_the_edge(capsys, tmp_path, built_fmus):
    code, _, err = _cosim(capsys, "run", "--scenario", "ramp", "--controller", "passive", "--fmu-dir", built_fmus,
                          "--param", "vehicle.mass=-5", "--out", tmp_path / "o")
    _assert_one_line_error(code, err, "mass")


def test_fmu_failure_stops_the_run_with_one_line_and_partial_results(capsys, tmp_path, faulty_fmu_dir):
    out_dir = tmp_path / "fail"
    code, _, err = _cosim(capsys, "run", "--scenario", "ramp", "--controller", "passive", "--fmu-dir", faulty_fmu_dir,
                          "--out", out_dir)
    assert code == 1
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    # the vehicle refuses the NaN damper command: the line names the FMU, the call, the time and the input
    for word in ("vehicle", "fmi2DoStep", "0.5", "c_cmd_fl"):
        assert word in lines[0], (word, lines[0])
    result = read_csv(str(out_dir / "result.csv"))
    assert 0.49 <= result["time"][-1] <= 0.5  # what was computed before the failure is kept
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert metrics["run"]["partial"] is True and metrics["rms"]["roll_deg"] is not None
    # the error line is in metrics.json and in the sidecar that marks result.csv partial
    assert "c_cmd_fl" in metrics["run"]["error"] and metrics["run"]["error"] in lines[0]
    assert (out_dir / "result.csv.partial").read_text().strip() == metrics["run"]["error"]


def test_compare_stops_on_an_fmu_failure_with_exit_1_and_marks_the_pair_partial(capsys, tmp_path, faulty_fmu_dir):
    out_dir = tmp_path / "cmp"
    code, _, err = _cosim(capsys, "compare", "--scenario", "ramp", "--controller", "passive", "--fmu-dir",
                          faulty_fmu_dir, "--out", out_dir)
    assert code == 1 and "Traceback" not in err
    assert "c_cmd_fl" in err.strip().splitlines()[-1]
    assert (out_dir / "ramp" / "passive" / "result.csv.partial").is_file()
    assert json.loads((out_dir / "comparison.json").read_text())["partial_runs"]


def test_run_ssp_stops_on_an_fmu_failure_with_exit_1(capsys, tmp_path, faulty_fmu_dir):
    archive = tmp_path / "faulty.ssp"
    assert _cosim(capsys, "export-ssp", "--scenario", "ramp", "--controller", "passive", "--fmu-dir", faulty_fmu_dir,
                  archive)[0] == 0
    code, _, err = _cosim(capsys, "run", "--ssp", archive, "--out", tmp_path / "ssp")
    assert code == 1 and "Traceback" not in err and "c_cmd_fl" in err
    assert (tmp_path / "ssp" / "result.csv.partial").is_file()


@pytest.mark.parametrize("args, words", [
    (["compare", "--scenario", "nope"], ["nope"]),
    (["compare", "--controller", "skyhook-x"], ["skyhook-x"]),
    (["compare", "--controller", "lqr-ca", "--step-size", "0.002"], ["lqr-ca", "sample time"]),
    (["run", "--scenario", "ramp", "--controller", "hinf-ca", "--step-size", "0.0005"], ["hinf-ca", "sample time"]),
])
def test_bad_compare_input_and_a_step_other_than_the_design_step_are_exit_2(capsys, tmp_path, built_fmus, args,
                                                                            words):
    code, _, err = _cosim(capsys, *args, "--fmu-dir", built_fmus, "--out", tmp_path / "o")
    _assert_one_line_error(code, err, *words)
    assert not (tmp_path / "o").exists()  # refused before anything ran

def test_metrics_of_a_result_csv(capsys, tmp_path, built_fmus):
    out_dir = tmp_path / "m"
    assert _cosim(capsys, "run", "--scenario", "two-bumps", "--controller", "passive", "--stop-time", "3",
                  "--fmu-dir", built_fmus, "--out", out_dir)[0] == 0
    code, out, _ = _cosim(capsys, "metrics", out_dir / "result.csv")
    assert code == 0
    printed = json.loads(out)
    stored = json.loads((out_dir / "metrics.json").read_text())
    assert printed["iso2631"]["roll_acc_we_rad_s2"] == pytest.approx(stored["iso2631"]["roll_acc_we_rad_s2"])
    (tmp_path / "short.csv").write_text("time,roll\n0,0\n0.001,0\n")
    code, _, err = _cosim(capsys, "metrics", tmp_path / "short.csv")
    _assert_one_line_error(code, err, "short.csv")


def test_validate_passes_built_fmus_and_fails_a_broken_one(capsys, tmp_path, built_fmus):
    code, out, _ = _cosim(capsys, "validate", "--fmu-dir", built_fmus)
    assert code == 0 and out.count(": ok") == len(list(built_fmus.glob("*.fmu"))) >= 3
    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(broken, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
    code, out, _ = _cosim(capsys, "validate", broken)
    assert code == 1 and "problem" in out


def test_compare_writes_tables_json_and_figures(capsys, tmp_path, built_fmus):
    out_dir = tmp_path / "cmp"
    code, out, err = _cosim(capsys, "compare", "--scenario", "ramp", "--scenario", "two-bumps", "--stop-time", "2",
                            "--fmu-dir", built_fmus, "--out", out_dir)
    assert code == 0, err
    comparison = json.loads((out_dir / "comparison.json").read_text())
    assert set(comparison["scenarios"]) == {"ramp", "two-bumps"}
    report = (out_dir / "report.md").read_text()
    assert "Table 6.8" in report and "Table 6.12" in report
    assert list((out_dir / "figures").glob("ramp_*spectrum*.png"))
    assert (out_dir / "ramp" / "passive" / "result.csv").is_file()


def test_console_script_prints_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", "--scenario", "nope", "--controller", "passive",
                           "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_a_reader_that_closes_the_pipe_early_gets_no_error_line():
    """`cosim list | head -1`: the closed pipe is the reader's choice, not an error: no message, exit 141
    (128 + SIGPIPE, as a shell reports a writer the pipe stopped)."""
    repo = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=repo)
    proc.stdout.close()  # before cosim writes a byte
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 141
    assert err == ""
