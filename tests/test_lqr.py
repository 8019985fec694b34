"""LQR with state-derivative cost (3.5) + control allocation (5.3, Fig. 5.3)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from controllers import lqr
from controllers.artifact import load_artifact
from controllers.closed_loop import simulate_closed_loop
from controllers.passive import PassiveController
from cosim.study.metrics import command_violations
from plant.params import load_params
from plant.scenario import load_scenario
from plant.scenarios import SCENARIO_DIR
from plant.signals import COMMANDS, MEASUREMENTS


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def artifact(params):
    return lqr.design(params)


def test_gain_solves_riccati_with_cross_term(params, artifact):
    m = artifact.matrices
    A, B, P, K = m["A"], m["B"], m["P"], m["K"]
    Qt, Rt, Nt = m["Qt"], m["Rt"], m["Nt"]
    # (3.3) with the cross term of (3.5): A'P + PA - (PB + N) R^-1 (B'P + N') + Q = 0, K = R^-1 (B'P + N')
    res = A.T @ P + P @ A - (P @ B + Nt) @ np.linalg.solve(Rt, B.T @ P + Nt.T) + Qt
    assert np.linalg.norm(res) <= 1e-8 * max(1.0, np.linalg.norm(Qt))
    np.testing.assert_allclose(K, np.linalg.solve(Rt, B.T @ P + Nt.T), rtol=1e-8, atol=1e-8 * np.abs(K).max())
    # the substitution of x' = Ax + Bu into (3.5)
    Q1, Q2, R = m["Q1"], m["Q2"], m["R"]
    np.testing.assert_allclose(Qt, A.T @ Q1 @ A + Q2, rtol=1e-12)
    np.testing.assert_allclose(Rt, B.T @ Q1 @ B + R, rtol=1e-12)
    np.testing.assert_allclose(Nt, A.T @ Q1 @ B, rtol=1e-12)


def test_design_closed_loop_stable(artifact):
    A, B, K = (artifact.matrices[k] for k in ("A", "B", "K"))
    assert np.max(np.linalg.eigvals(A - B @ K).real) < 0
    assert artifact.info["max_real_pole_design"] < 0
    assert artifact.info["max_real_pole_with_actuators"] < 0


def test_feedforward_equilibrium_has_zero_roll(params, artifact):
    A, B, X, U = (artifact.matrices[k] for k in ("A", "B", "X", "U"))
    _, _, Bm = lqr.design_model(params, artifact.info["design_model"])
    for j in range(2):
        np.testing.assert_allclose(A @ X[:, j] + B @ U[:, j] + Bm[:, j], 0.0, atol=1e-9)
    assert abs(X[2, 1]) < 1e-12  # a_y: roll-free equilibrium
    assert U[4, 1] > 0 and U[5, 1] > 0  # a_y > 0 rolls left up; F_arb > 0 pulls the left corners down


def test_step_returns_six_commands_within_limits(params, artifact):
    ctrl = lqr.LqrCaController(artifact, params)
    rng = np.random.default_rng(1)
    for _ in range(200):
        meas = rng.normal(size=len(MEASUREMENTS)) * 0.2
        cmd = ctrl.step(meas)
        assert len(cmd) == len(COMMANDS)
        assert all(params.damper_c_min <= c <= params.damper_c_max for c in cmd[:4])
        assert all(abs(f) <= params.arb_force_max for f in cmd[4:])
    ctrl.reset()
    assert ctrl.step([0.0] * len(MEASUREMENTS)) == [params.c_nominal] * 4 + [0.0, 0.0]


def test_artifact_roundtrip(tmp_path, params, artifact):
    loaded = load_artifact(artifact.save(tmp_path / "lqr.npz"))
    meas = [0.01] * len(MEASUREMENTS)
    assert lqr.LqrCaController(loaded, params).step(meas) == lqr.LqrCaController(artifact, params).step(meas)
    s = lqr.summary(loaded)
    assert s["max_real_pole_with_actuators"] < 0 and s["synthesis_time_s"] >= 0 and s["gain_norm"] > 0


def test_robust_stability_grid(artifact):
    """Mass, Ixx, Iyy each 0.8 / 1.0 / 1.2 of nominal (27 cars): the linear loop with actuator lags is stable."""
    worst = -np.inf
    for fm, fx, fy in itertools.product((0.8, 1.0, 1.2), repeat=3):
        base = load_params()
        p = load_params(overrides={"mass": base.mass * fm, "ixx": base.ixx * fx, "iyy": base.iyy * fy})
        cl = lqr.linear_closed_loop(artifact, p)
        worst = max(worst, float(np.max(np.linalg.eigvals(cl.A).real)))
    assert worst < 0


def test_nonlinear_two_bumps_improves_roll(params, artifact):
    """2.5 s of two-bumps (the left bump) on the nonlinear vehicle with actuator dynamics.

    Commands inside the actuator limits and rates, and lower roll and roll-rate RMS than the passive car.
    """
    scen = load_scenario(SCENARIO_DIR / "two-bumps.toml")
    res = simulate_closed_loop(lqr.LqrCaController(artifact, params), scen, params, stop_time=2.5)
    ref = simulate_closed_loop(PassiveController(params), scen, params, active_arb=False, stop_time=2.5)
    constraint = command_violations(res, params.damper_c_min, params.damper_c_max, params.arb_force_max,
                                    params.arb_force_rate_max)
    assert constraint["violations"] == 0, constraint  # the LQR's commands, not what the vehicle clipped them to

    def rms(x):
        return float(np.sqrt(np.mean(x ** 2)))

    assert rms(res["roll"]) < rms(ref["roll"])
    assert rms(res["roll_rate"]) < rms(ref["roll_rate"])
