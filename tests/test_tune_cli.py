"""``cosim tune`` on a real local Dask cluster: outputs, the artifact of the chosen weights, resume, bad input.

The search itself (CMA-ES, objective, resume of the optimiser state) is tested in tests/test_tuning.py; here the
command: two worker processes, a short budget on one training scenario.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.artifact import load_artifact
from controllers.evaluation import design_candidate
from cosim.study.tune import FIGURE_NAME, RECORD_NAME, STATE_NAME
from plant.params import load_params

ROOT = Path(__file__).resolve().parents[1]


def _tune(out: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "cosim", "tune", "--out", str(out), *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tune") / "lqr"
    done = _tune(out, "--controller", "lqr-ca", "--scenario", "two-bumps", "--budget", "2", "--popsize", "2",
                 "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "local Dask cluster of 2 worker processes" in done.stderr
    return out


def test_tune_writes_the_record_the_figure_and_the_artifact_of_the_chosen_weights(tuned):
    record = json.loads((tuned / RECORD_NAME).read_text())
    assert record["controller"] == "lqr-ca" and record["evaluations"] == 2 and record["generations"] == 1
    assert record["scenarios"] == ["two-bumps"]
    scores = record["history"][0]["scores"]
    assert len(scores) == 2 and record["best"]["score"] == min(scores)
    assert (tuned / FIGURE_NAME).stat().st_size > 1000
    assert sorted(p.name for p in tuned.iterdir()) == sorted(
        [RECORD_NAME, FIGURE_NAME, STATE_NAME, "lqr-ca-tuned.npz",
         *(p.name for p in tuned.glob("reference-*.json"))])  # nothing else, the Dask scratch removed
    art = load_artifact(tuned / "lqr-ca-tuned.npz")
    assert art.info["tuning"]["chosen"]["weights"] == record["best"]["weights"]
    assert art.info["tuning"]["evaluations"] == 2
    again, _ = design_candidate("lqr-ca", record["best"]["weights"], load_params())
    for name, matrix in again.matrices.items():  # the artifact is the design of the chosen weights
        np.testing.assert_array_equal(art.matrices[name], matrix, err_msg=name)


def test_tune_resumes_its_state_instead_of_starting_again(tuned, tmp_path):
    first = json.loads((tuned / RECORD_NAME).read_text())
    tuned = Path(shutil.copytree(tuned, tmp_path / "copy"))  # the fixture's folder stays as the other tests expect
    done = _tune(tuned, "--controller", "lqr-ca", "--scenario", "two-bumps", "--budget", "4", "--popsize", "2",
                 "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "resumed" in done.stderr and "2 evaluations" in done.stderr
    record = json.loads((tuned / RECORD_NAME).read_text())
    assert record["evaluations"] == 4 and record["generations"] == 2
    assert record["history"][0] == first["history"][0]  # generation 1 kept, not re-run
    assert record["best"]["score"] <= first["best"]["score"]


def test_tune_refuses_the_state_of_another_problem_before_running_anything(tuned):
    before = {p.name: p.stat().st_mtime_ns for p in tuned.iterdir()}
    done = _tune(tuned, "--controller", "hinf-ca", "--scenario", "two-bumps", "--budget", "2", "--workers", "1",
                 timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "another problem" in lines[0] and STATE_NAME in lines[0], done.stderr
    assert {p.name: p.stat().st_mtime_ns for p in tuned.iterdir()} == before


@pytest.mark.parametrize("args,words", [
    (["--controller", "lpv-hinf"], "has no tuning problem"),
    (["--controller", "lqr-ca", "--budget", "0"], "--budget"),
    (["--controller", "lqr-ca", "--popsize", "100000"], "--popsize"),
    (["--controller", "lqr-ca", "--sigma0", "2"], "--sigma0"),
    (["--controller", "lqr-ca", "--scenario", "no-such-road"], "unknown scenario"),
    (["--controller", "lqr-ca", "--scenario", "ramp", "--scenario", "ramp"], "given twice"),
    (["--controller", "lqr-ca", "--workers", "0"], "--workers"),
])
def test_bad_tune_options_give_one_line_and_write_nothing(tmp_path, args, words):
    out = tmp_path / "out"
    done = _tune(out, *args, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: error:") and words in lines[0], done.stderr
    assert not out.exists()
