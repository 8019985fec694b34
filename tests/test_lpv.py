"""LPV-H-infinity: LMI certificate, vertex interpolation, frozen-rho verification grid, robust stability, a
short nonlinear run.  A reduced problem (one scheduled corner, 2 vertices, ~30 s) keeps the file fast; the full
16-vertex design is exercised by benchmarks/lpv_synthesis.py."""
from __future__ import annotations

import numpy as np
import pytest

from controllers import lpv
from controllers.artifact import cached_design
from controllers.lpv_model import box_coordinates, box_vertices
from plant.params import load_params
from plant.scenarios import SCENARIO_DIR

SCHED = (0,)


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def artifact(params, tmp_path_factory):
    inputs = lpv.design_inputs(params, scheduled=SCHED)
    art, _, _ = cached_design("lpv-hinf-reduced", inputs, lambda: lpv.design(params, scheduled=SCHED),
                              tmp_path_factory.mktemp("lpv"))
    return art


def test_lmi_residuals_certify(artifact):
    res = artifact.info["lmi_residuals"]
    assert res["max_eig_lmi_X"] < 0 and res["max_eig_lmi_Y"] < 0
    assert res["min_eig_coupling"] > 0 and res["min_eig_X"] > 0 and res["min_eig_Y"] > 0
    assert artifact.info["reconstruction_max_eig"] < 0
    assert artifact.info["closed_loop_brl_max_eig"] < 0
    assert artifact.info["gamma"] >= artifact.info["gamma_min"] > 0


@pytest.mark.parametrize("n", [1, 2, 4])
def test_box_coordinates_convex_and_exact(n):
    rng = np.random.default_rng(n)
    V = box_vertices(n)
    for _ in range(50):
        rho = rng.uniform(-1.5, 1.5, n)
        a = box_coordinates(rho, 1.0)
        assert a.min() >= 0 and abs(a.sum() - 1) < 1e-12
        assert np.allclose(a @ V, np.clip(rho, -1, 1))
    assert np.allclose(box_coordinates(V[3 % len(V)], 1.0), np.eye(len(V))[3 % len(V)])


def test_frozen_rho_grid(artifact, params):
    v = lpv.verify(artifact, params, points=5)
    assert v["passed"], v
    assert v["max_hinf_norm"] < artifact.info["gamma"]


@pytest.mark.parametrize("scale", [(0.8, 1, 1), (1.2, 1, 1), (1, 0.8, 0.8), (1, 1.2, 1.2), (0.8, 1.2, 0.8),
                                   (1.2, 0.8, 1.2)])
def test_robust_stability_grid(artifact, params, scale):
    p = params.replace(mass=params.mass * scale[0], ixx=params.ixx * scale[1], iyy=params.iyy * scale[2])
    for rho in ([0, 0, 0, 0], [0.5, 0, 0, 0], [-0.5, 0, 0, 0]):
        cl = lpv.linear_closed_loop(artifact, p, rho)
        assert np.linalg.eigvals(cl.A).real.max() < 0


def test_short_nonlinear_run(artifact, params):
    from controllers.closed_loop import simulate_closed_loop
    from plant.scenario import load_scenario
    sc = load_scenario(SCENARIO_DIR / "two-bumps.toml")
    r = simulate_closed_loop(lpv.LpvHinfController(artifact, params), sc, params, stop_time=3.0)
    c = np.array([r[f"c_cmd_{k}"] for k in ("fl", "fr", "rl", "rr")])
    assert np.all(np.isfinite(c))
    assert c.min() >= params.damper_c_min and c.max() <= params.damper_c_max
    f = np.array([r["arb_cmd_front"], r["arb_cmd_rear"]])
    assert np.abs(f).max() <= params.arb_force_max + 1e-9
    assert np.abs(r["roll"]).max() < 0.2
