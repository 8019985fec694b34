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


@pytest.fixture(scope="module", params=["tuned", "thesis"])
def artifact(request, params):
    """The shipped default design (tuned, frequency-shaped, "qp" allocation) and the thesis-structure one."""
    return lqr.design(params) if request.param == "tuned" else lqr.design(params, weights=lqr.THESIS_WEIGHTS)


def _design_model(artifact):
    """(A, B) of the design problem: the car, or the car augmented with the ISO filters."""
    m = artifact.matrices
    return (m["Aa"], m["Ba"]) if "Aa" in m else (m["A"], m["B"])


def test_gain_solves_riccati_with_cross_term(params, artifact):
    m = artifact.matrices
    A, B = _design_model(artifact)
    P, K = m["P"], m["K"]
    Qt, Rt, Nt = m["Qt"], m["Rt"], m["Nt"]
    # (3.3) with the cross term of (3.5): A'P + PA - (PB + N) R^-1 (B'P + N') + Q = 0, K = R^-1 (B'P + N')
    res = A.T @ P + P @ A - (P @ B + Nt) @ np.linalg.solve(Rt, B.T @ P + Nt.T) + Qt
    assert np.linalg.norm(res) <= 1e-8 * max(1.0, np.linalg.norm(Qt))
    np.testing.assert_allclose(K, np.linalg.solve(Rt, B.T @ P + Nt.T), rtol=1e-8, atol=1e-8 * np.abs(K).max())
    # the substitution of x' = Ax + Bu into (3.5), on the car part (the ISO filters add their own terms)
    A, B = m["A"], m["B"]
    Q1, Q2, R = m["Q1"], m["Q2"], m["R"]
    n = A.shape[0]
    if "Aa" not in m:
        np.testing.assert_allclose(Qt, A.T @ Q1 @ A + Q2, rtol=1e-12)
        np.testing.assert_allclose(Nt, A.T @ Q1 @ B, rtol=1e-12)
    else:  # the filter terms only touch the filter rows/columns (strictly proper filters: no u feedthrough)
        np.testing.assert_allclose(Qt[:n, :n], A.T @ Q1 @ A + Q2, rtol=1e-12, atol=1e-12 * np.abs(Qt).max())
        np.testing.assert_allclose(Nt[:n], A.T @ Q1 @ B, rtol=1e-12, atol=1e-12 * np.abs(Nt).max())
    np.testing.assert_allclose(Rt, B.T @ Q1 @ B + R, rtol=1e-12)


def test_design_closed_loop_stable(artifact):
    A, B = _design_model(artifact)
    K = artifact.matrices["K"]
    assert np.max(np.linalg.eigvals(A - B @ K).real) < 0
    assert artifact.info["max_real_pole_design"] < 0
    assert artifact.info["max_real_pole_with_actuators"] < 0


def test_tuned_design_is_frequency_shaped_with_the_qp_allocation(params):
    """The shipped default is the tuned one (controllers/tuned/lqr-ca.json): ISO filters as states, the "qp"
    allocation, and the tuning record (budget, objective history, chosen weights, time) in its info."""
    art = lqr.design(params)
    assert art.info["allocation"] == "qp" and art.info["n_filter_states"] == 14  # W_k 6 + W_e 4 + W_e 4
    rec = art.info["tuning"]
    assert rec["evaluations"] >= rec["budget"] and rec["chosen"]["weights"]["allocation"] == "qp"
    assert len(rec["objective_history"]) == rec["generations"] and rec["wall_time_s"] > 0


def test_feedforward_equilibrium_has_zero_roll(params, artifact):
    A, B = artifact.matrices["A"], artifact.matrices["B"]
    X, U = artifact.matrices["X"][:14], artifact.matrices["U"]
    assert np.all(artifact.matrices["X"][14:] == 0.0)  # the DC-blocking ISO filters rest in a steady a_y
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
