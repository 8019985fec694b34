"""LQR with state-derivative cost (3.5) + control allocation (5.3, Fig. 5.3)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from controllers import allocation, lqr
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


#: a fixed arb-command variant of the shipped weights (the ARB commands as states, their rate weighted)
ARB_COMMAND = {"model": "arb-command", "q1": {"arb_rate": (0.1, 2.0e4)}}


@pytest.fixture(scope="module", params=["tuned", "thesis", "arb-command"])
def artifact(request, params):
    """The shipped default design (tuned, frequency-shaped, "qp" allocation), the thesis-structure one and an
    arb-command variant of the default."""
    weights = {"tuned": None, "thesis": lqr.THESIS_WEIGHTS, "arb-command": ARB_COMMAND}[request.param]
    return lqr.design(params, weights=weights)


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
    G = (P @ B + Nt) @ np.linalg.solve(Rt, B.T @ P + Nt.T)
    res = A.T @ P + P @ A - G + Qt
    # relative to the size of its terms (the backward error): the arb-command P has cond ~1e13, and its residual
    # is ~1e-8 of the terms with numpy 2.4 / scipy 1.17 (1e-9 for the shipped design); a wrong P gives O(1)
    terms = sum(np.linalg.norm(t) for t in (A.T @ P, P @ A, G, Qt))
    assert np.linalg.norm(res) <= 1e-7 * terms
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
    n = A.shape[0]
    X, U = artifact.matrices["X"][:n], artifact.matrices["U"]
    assert np.all(artifact.matrices["X"][n:] == 0.0)  # the DC-blocking ISO filters rest in a steady a_y
    _, _, Bm = lqr.design_model(params, artifact.info["design_model"])
    for j in range(2):
        np.testing.assert_allclose(A @ X[:, j] + B @ U[:, j] + Bm[:, j], 0.0, atol=1e-9)
    assert abs(X[2, 1]) < 1e-12  # a_y: roll-free equilibrium
    # a_y > 0 rolls left up; F_arb > 0 pulls the left corners down (an input, or the arb-command model's state)
    arb = X[14:16, 1] if artifact.info["design_model"] == "arb-command" else U[4:6, 1]
    assert arb[0] > 0 and arb[1] > 0
    if artifact.info["design_model"] == "arb-command":
        assert np.all(U[4:6] == 0.0)  # in an equilibrium the ARB command does not move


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


def test_arb_command_model_weights_the_command_rate(params):
    """The arb-command model: u_a' = v_a, Q1 (3.5) on v_a, R's ARB block moved to Q2 on the state u_a."""
    art = lqr.design(params, weights=ARB_COMMAND)
    m = art.matrices
    A, B = m["A"], m["B"]
    assert A.shape == (16, 16) and np.all(A[14:] == 0.0) and np.all(B[14:, 4:] == np.eye(2))
    assert np.all(B[14:, :4] == 0.0) and np.all(B[:14, 4:] == 0.0)
    car = lqr.design_model(params, "thesis")
    np.testing.assert_array_equal(A[:14, 14:], car[1][:, 4:6])  # the ARB force acts on the car as before
    thesis_r = lqr.cost_matrices(params, dict(ARB_COMMAND, model="thesis"))[2]
    np.testing.assert_allclose(m["Q2"][14:, 14:], thesis_r[4:, 4:], rtol=1e-12)
    assert np.all(m["R"][4:, 4:] == 0.0)
    np.testing.assert_allclose(m["Q1"][14:, 14:], np.eye(2) * (0.1 / 2.0e4) ** 2, rtol=1e-12)
    np.testing.assert_allclose(m["Rt"][4:, 4:], np.eye(2) * (0.1 / 2.0e4) ** 2, rtol=1e-12)


def test_arb_command_law_sends_the_integrated_rate(params):
    """Run time: the ARB command is the previous command plus T times the designed rate v_a = -K (xi - X w_m)."""
    art = lqr.design(params, weights=ARB_COMMAND)
    law = lqr.LqrCaController(art, params)
    K, X = art.matrices["K"], art.matrices["X"]
    rng = np.random.default_rng(3)
    previous = np.zeros(2)
    xf = np.zeros(K.shape[1] - 16)
    for _ in range(5):
        meas = rng.normal(size=len(MEASUREMENTS)) * 1e-5  # small: the command moves less than the rate limit
        xi = np.concatenate([meas[:14], previous, xf])
        rate = -(K @ (xi - X @ meas[18:20]))[4:6]
        cmd = law.step(meas)
        np.testing.assert_allclose(cmd[4:6], previous + law.sample_time * rate, rtol=1e-12, atol=1e-12)
        assert np.all(np.abs(np.subtract(cmd[4:6], previous)) < params.arb_force_rate_max * law.sample_time)
        previous = np.array(cmd[4:6])
        xf = law._x[16:].copy()


def test_arb_command_design_asks_for_fewer_moves_beyond_the_actuator_rate(params):
    """2 s of the class D road: the share of samples whose ARB request (before the command rate limit) moves
    faster than 20 kN/s.  The thesis model's LQR asks for such moves often; with the rate weighted at the
    actuator's limit (alpha 1 on 20 kN/s) the arb-command design seldom does: at most a twentieth as often (1.4 %
    of samples against 43 % on the shipped weights)."""
    scen = load_scenario(SCENARIO_DIR / "iso8608-d-40.toml")
    share = {}
    for model in ("thesis", "arb-command"):
        weights = {"model": model, "q1": {"arb_rate": (1.0, 2.0e4)}}
        law = lqr.LqrCaController(lqr.design(params, weights=weights), params)
        limit, requests = law._arb_limit, []

        def spy(front, rear, limit=limit, requests=requests):
            requests.append((front, rear))
            return limit(front, rear)

        law._arb_limit = spy
        law._arb_limit.reset = limit.reset
        simulate_closed_loop(law, scen, params, stop_time=2.0)
        rate = np.abs(np.diff(np.array(requests), axis=0)) / law.sample_time
        share[model] = float((rate > params.arb_force_rate_max).mean())
    assert share["thesis"] > 0.2 and share["arb-command"] < 0.05 * share["thesis"], share


def test_the_arb_lag_share_scales_the_qp_allocation_s_arb_correction(params):
    """``weights["arb_lag_share"]`` s: the dampers make up s times the ARB force gap (through R~_dd^-1 R~_da) and
    the gain is the one of s = 1; the thesis-structure weights state s = 1 and no gate, so that designing with them
    as overrides of the tuned set does not keep its share."""
    thesis = lqr.design(params, weights=lqr.THESIS_WEIGHTS)
    assert thesis.info["arb_lag_share"] == 1.0 and thesis.info["arb_lag_gate"] == 0.0
    shipped = lqr.design(params, weights={"arb_lag_share": 1.0, "arb_lag_gate": 0.0})
    shared = lqr.design(params, weights={"arb_lag_share": 1.5, "arb_lag_gate": 0.0})
    assert shared.info["arb_lag_share"] == 1.5
    np.testing.assert_array_equal(shared.matrices["K"], shipped.matrices["K"])
    a, b = lqr.LqrCaController(shipped, params), lqr.LqrCaController(shared, params)
    np.testing.assert_array_equal(b._arb_correction, a._arb_correction)  # R~_dd^-1 R~_da, scaled at each step
    assert b._lag_share == 1.5 and b._lag_gate == 0.0 and np.abs(a._arb_correction).max() > 0.0
    # a roll rate asks for ARB force the actuator has not delivered yet: the damper commands differ, the ARBs not
    meas = np.zeros(len(MEASUREMENTS))
    meas[3] = 0.005  # roll rate [rad/s], small enough to keep the damper commands off c_max
    meas[14:18] = [0.2, -0.2, 0.2, -0.2]  # deflection velocities, so that the dampers can make up the gap
    ca, cb = a.step(meas), b.step(meas)
    assert ca[4:] == cb[4:] and max(abs(x - y) for x, y in zip(ca[:4], cb[:4])) > 1.0


def test_the_arb_lag_gate_fades_the_extra_share_out_with_the_lateral_acceleration(params):
    """s(a_y) = 1 + (s - 1) max(0, 1 - |a_y| / a_g): s at a_y = 0, 1 from |a_y| = a_g on, either sign; no gate,
    s everywhere.  A law with the gate at |a_y| beyond it commands what the law of s = 1 does."""
    assert allocation.arb_lag_share(1.5, 0.2, 0.0) == 1.5
    assert allocation.arb_lag_share(1.5, 0.2, 0.1) == pytest.approx(1.25)
    assert allocation.arb_lag_share(1.5, 0.2, -0.1) == pytest.approx(1.25)
    assert allocation.arb_lag_share(1.5, 0.2, 0.3) == 1.0 and allocation.arb_lag_share(1.5, 0.0, 3.0) == 1.5
    # a cornering share other than 1 (H-inf + CA's option): the fade ends there
    assert allocation.arb_lag_share(1.0, 0.2, 0.1, cornering=0.25) == pytest.approx(0.625)
    assert allocation.arb_lag_share(1.0, 0.2, -0.4, cornering=0.25) == 0.25
    shipped = lqr.LqrCaController(lqr.design(params, weights={"arb_lag_share": 1.0}), params)
    gated = lqr.LqrCaController(lqr.design(params, weights={"arb_lag_share": 1.5, "arb_lag_gate": 0.2}), params)
    assert gated._lag_gate == 0.2
    meas = np.zeros(len(MEASUREMENTS))
    meas[3], meas[14:18] = 0.005, [0.2, -0.2, 0.2, -0.2]
    meas[19] = 0.5  # a_y beyond the gate: the Hamiltonian's own share
    assert gated.step(meas) == shipped.step(meas)
    shipped.reset()
    gated.reset()
    meas[19] = 0.1  # inside it: more of the gap made up
    assert gated.step(meas)[:4] != shipped.step(meas)[:4]


def test_a_full_weight_set_without_the_arb_lag_share_keeps_it_neutral(params):
    """A tuning record written before the ARB-lag share existed names every other key: designed from it, the share
    is the thesis set's 1 (no gate), not the shipped one; a partial override still starts from the shipped set."""
    shipped = lqr.DEFAULT_WEIGHTS
    full = {k: v for k, v in shipped.items() if k not in ("arb_lag_share", "arb_lag_gate")}
    old = lqr.design(params, weights=full)
    assert old.info["arb_lag_share"] == 1.0 and old.info["arb_lag_gate"] == 0.0
    partial = lqr.design(params, weights={"damper_boost": 1.2})
    assert partial.info["arb_lag_share"] == float(shipped["arb_lag_share"])
    assert partial.info["arb_lag_gate"] == float(shipped["arb_lag_gate"])


#: each axle's left-right difference of the four damper forces (fl, fr, rl, rr): their roll and warp part
_LEFT_RIGHT = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]])


def test_the_damper_roll_factor_prices_only_the_left_right_difference_of_each_axle(params):
    """R_dd = r (I - (1 - f) P_lr): the left-right difference of an axle costs f times as much, heave and pitch
    (equal forces left and right) cost the same, the ARB block is untouched; absent, the damper block is the
    diagonal of (3.5)."""
    base = lqr.cost_matrices(params)[2]
    cheap = lqr.cost_matrices(params, {"damper_roll_factor": 0.1})[2]
    r = base[0, 0]
    assert np.allclose(base[:4, :4], r * np.eye(4))  # without the factor: the damper block is diagonal
    same_sign = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0])   # heave
    pitch = np.array([1.0, 1.0, -1.0, -1.0, 0.0, 0.0])
    roll = np.array([1.0, -1.0, 1.0, -1.0, 0.0, 0.0])
    warp = np.array([1.0, -1.0, -1.0, 1.0, 0.0, 0.0])
    for v in (same_sign, pitch):
        assert v @ cheap @ v == pytest.approx(v @ base @ v)
    for v in (roll, warp):
        assert v @ cheap @ v == pytest.approx(0.1 * (v @ base @ v))
    assert np.allclose(cheap[4:, :], base[4:, :]) and np.allclose(cheap[:, 4:], base[:, 4:])
    assert np.all(np.linalg.eigvalsh(cheap) > 0) and cheap[0, 0] == pytest.approx(r * (1 - 0.9 / 2))
    with pytest.raises(ValueError, match="damper_roll_factor: 0.0 is not > 0"):
        lqr.cost_matrices(params, {"damper_roll_factor": 0.0})


def test_a_cheaper_damper_roll_makes_the_gain_ask_the_dampers_for_roll(params):
    """The shipped gain asks its dampers for almost no roll (benchmarks/results/actuator-path-swap.md); with the
    left-right difference ten times cheaper, the damper rows' roll and roll-rate gains grow several times, their
    common-mode heave gain stays, and the design stays stable on the +-20 % grid."""
    from controllers.registry import robust_stability_grid

    shipped = lqr.design(params)
    cheap = lqr.design(params, weights={"damper_roll_factor": 0.1})

    def damper_gain(art, rows, cols):  # the damper rows' gain on states cols (plant.signals.STATE_NAMES order)
        return np.linalg.norm(rows @ np.asarray(art.matrices["K"])[:4, cols])

    roll, heave = [2, 3], [0, 1]  # roll and roll rate; heave and heave rate
    assert damper_gain(cheap, _LEFT_RIGHT, roll) > 4.0 * damper_gain(shipped, _LEFT_RIGHT, roll)  # 6.8 x
    mean = np.full((1, 4), 0.25)  # the four dampers' common force: heave's gain stays
    assert damper_gain(cheap, mean, heave) == pytest.approx(damper_gain(shipped, mean, heave), rel=1e-4)
    assert all(r["stable"] for r in robust_stability_grid("lqr-ca", cheap, params))


def _closed_loop_poles(art, params) -> np.ndarray:
    return np.linalg.eigvals(lqr.linear_closed_loop(art, params).A)


def _pole_distance(poles: np.ndarray, reference: np.ndarray) -> float:
    """The largest distance of a reference pole to its nearest pole, relative to its size (at least 1)."""
    return max(float(np.min(np.abs(poles - z))) / max(1.0, abs(z)) for z in reference)


def test_the_damper_roll_high_pass_prices_the_roll_force_by_frequency(params):
    """The high-pass weight h on each axle's left-right damper force difference, s / (s + 2 pi f_c): far below
    its corner the roll force costs f + h (the closed loop of the design with damper_roll_factor f + h), far above
    it f (the design without the high-pass); h = 0 is no high-pass at all.  The filter is a controller state
    driven by the gain's own request (``Du_s``), so the loop through it is the designed one."""
    f, h = 0.3, 0.7
    cheap = lqr.design(params, weights={"damper_roll_factor": f})
    full = lqr.design(params, weights={"damper_roll_factor": f + h})
    slow = lqr.design(params, weights={"damper_roll_factor": f, "damper_roll_highpass": (h, 1e-4)})
    fast = lqr.design(params, weights={"damper_roll_factor": f, "damper_roll_highpass": (h, 1e5)})
    assert slow.info["iso_filters"][-2:] == ["damper_roll_front", "damper_roll_rear"]
    assert slow.info["n_filter_states"] == cheap.info["n_filter_states"] + 2
    assert _pole_distance(_closed_loop_poles(slow, params), _closed_loop_poles(full, params)) < 1e-6  # 8e-8
    assert _pole_distance(_closed_loop_poles(fast, params), _closed_loop_poles(cheap, params)) < 1e-3  # 2e-5
    # between the two: neither (the distance of the two ends is 0.08)
    mid = lqr.design(params, weights={"damper_roll_factor": f, "damper_roll_highpass": (h, 10.0)})
    assert min(_pole_distance(_closed_loop_poles(mid, params), _closed_loop_poles(a, params))
               for a in (cheap, full)) > 1e-2
    off = lqr.design(params, weights={"damper_roll_factor": f, "damper_roll_highpass": (0.0, 5.0)})
    assert np.array_equal(off.matrices["K"], cheap.matrices["K"]) and "Du_s" not in off.matrices
    # the high-pass reads the request, not the delivered force: its rows are in Du_s only
    Du_s, Da = mid.matrices["Du_s"], mid.matrices["Da"]
    assert np.array_equal(Du_s[3:, :4], _LEFT_RIGHT) and not Du_s[:3].any() and not Da[3:].any()
    for bad in ((-0.1, 5.0), (0.7, 0.0)):
        with pytest.raises(ValueError, match="damper_roll_highpass"):
            lqr.design(params, weights={"damper_roll_highpass": bad})


def test_the_run_time_high_pass_is_the_design_filter_of_the_gain_request(params):
    """At run time the high-pass state follows the ZOH filter of the left-right difference of the damper request
    u_d the gain computed (before the boost and the allocation), one sample late, as the ZOH implies."""
    art = lqr.design(params, weights={"allocation": "qp", "damper_roll_factor": 0.3,
                                      "damper_roll_highpass": (0.7, 5.0)})
    law = lqr.LqrCaController(art, params)
    rng = np.random.default_rng(3)
    T, w_c = law.sample_time, 2 * np.pi * 5.0
    a, b = np.exp(-w_c * T), (1 - np.exp(-w_c * T)) / w_c  # ZOH of x' = -w_c x + s
    x_hp = np.zeros(2)
    for _ in range(50):
        meas = 0.01 * rng.standard_normal(20)
        xi = law._x.copy()  # the law's states before the step: the car part is the measurement
        assert np.allclose(xi[-2:], x_hp, rtol=1e-12, atol=1e-15)
        xi[:14] = meas[:14]
        law.step(meas)
        u = law._U @ meas[18:20] - law._K @ (xi - law._X @ meas[18:20])
        x_hp = a * x_hp + b * (_LEFT_RIGHT @ u[:4])
