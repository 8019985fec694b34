"""Designed controllers: shipped artifacts match the current design inputs, the cache works, synthesize CLI."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controllers.artifact import DesignArtifact, cached_design, inputs_hash, load_artifact
from controllers.catalogue import CONTROLLERS, designed
from controllers.registry import SHIPPED_DESIGNS, design_inputs, make_controller, synthesize
from cosim.cli import main
from plant.params import load_params
from plant.signals import MEASUREMENTS


@pytest.mark.parametrize("name", sorted(designed()))
def test_shipped_artifact_matches_the_current_design_inputs(name, tmp_path):
    """A stale shipped design (inputs or DESIGN_VERSION changed) would make every build re-synthesise."""
    shipped = SHIPPED_DESIGNS / f"{name}-{inputs_hash(design_inputs(name, load_params()))}.npz"
    assert shipped.is_file(), f"stale: run  cosim synthesize --controller {name} --cache-dir controllers/designs"
    artifact, path, cached = synthesize(name, load_params(), tmp_path)  # found, so no synthesis here
    assert cached and path == shipped
    law = make_controller(name, artifact, load_params())
    commands = law.step([0.0] * len(MEASUREMENTS))
    assert len(commands) == 6 and all(np.isfinite(commands))


def test_cached_design_runs_the_synthesis_once_per_input_hash(tmp_path):
    calls = []

    def design():
        calls.append(1)
        return DesignArtifact("demo", {"K": np.arange(4.0).reshape(2, 2)}, {"gamma": 1.5})

    a, p1, hit1 = cached_design("demo", {"mass": 1900.0}, design, tmp_path)
    b, p2, hit2 = cached_design("demo", {"mass": 1900.0}, design, tmp_path)
    c, p3, hit3 = cached_design("demo", {"mass": 2400.0}, design, tmp_path)
    assert (hit1, hit2, hit3) == (False, True, False) and len(calls) == 2
    assert p1 == p2 != p3
    np.testing.assert_array_equal(load_artifact(p1).matrices["K"], a.matrices["K"])
    assert b.info["gamma"] == 1.5 and "inputs_hash" in b.info and "synthesis_time_s" in b.info


def test_synthesize_command_prints_the_design_summary(capsys):
    assert main(["synthesize", "--controller", "lqr-ca"]) == 0
    out = capsys.readouterr().out
    assert "lqr-ca" in out and "robust_stability" in out and "synthesis_time_s" in out


def test_synthesize_unknown_controller_is_one_line(capsys):
    assert main(["synthesize", "--controller", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope" in err


@pytest.mark.parametrize("name", sorted(designed()))
def test_the_design_hash_ignores_the_handling_data_but_not_the_ride_parameters(name):
    """README: the artifact's name hashes the ride parameters, not the [handling] section the designs never read."""
    p = load_params()
    base = inputs_hash(design_inputs(name, p))
    assert inputs_hash(design_inputs(name, p.replace(handling_mu=0.7, handling_steering_ratio=14.0))) == base
    assert inputs_hash(design_inputs(name, p.replace(mass=p.mass * 1.01))) != base
    assert inputs_hash(design_inputs(name, p.replace(damper_c_max=p.damper_c_max + 1.0))) != base


@pytest.mark.fmu
def test_a_controller_fmu_never_synthesises_at_instantiate(built_fmus, tmp_path):
    """The FMU builds its law from the artifact it carries: with every design function replaced by one that fails,
    instantiating and stepping the designed controller FMUs still works (in a child process)."""
    import subprocess
    import sys

    code = f"""
import controllers.hinf, controllers.lpv, controllers.lqr
def refuse(*args, **kwargs):
    raise RuntimeError("synthesis at instantiate")
for module in (controllers.hinf, controllers.lpv, controllers.lqr):
    module.design = refuse
import controllers.registry
controllers.registry.cached_design = refuse
from cosim.master.execution import simulate_system
from cosim.master.system import Component, System
for ident in {[CONTROLLERS[n].model_identifier for n in designed()]!r}:
    run = simulate_system(System([Component("c", r"{built_fmus}/" + ident + ".fmu")]), stop_time=0.01)
    assert not run.partial, run.error
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.stdout.strip().endswith("ok"), proc.stderr[-2000:]
