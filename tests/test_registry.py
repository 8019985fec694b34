"""Designed controllers: shipped artifacts match the current design inputs, the cache works, synthesize CLI."""
from __future__ import annotations

import numpy as np
import pytest

from controllers.artifact import DesignArtifact, cached_design, inputs_hash, load_artifact
from controllers.catalogue import designed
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
