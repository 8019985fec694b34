"""H-infinity + CA (controllers.hinf, controllers.generalized_plant): plant structure, synthesis, discretisation,
robust stability on a +-20 % mass / inertia grid and one short nonlinear run.  The design runs once per module."""
from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from controllers import hinf
from controllers.artifact import DesignArtifact
from controllers.closed_loop import simulate_closed_loop
from controllers.generalized_plant import (
    CONTROL_INPUTS,
    EXOGENOUS,
    MEAS_OUTPUTS,
    MEASURED,
    HinfWeights,
    dimensions,
    generalized_plant,
)
from controllers.passive import PassiveController
from plant.params import load_params
from plant.scenario import load_scenario
from plant.scenarios import SCENARIO_DIR
from plant.signals import COMMANDS, MEASUREMENTS

PERF_OUTPUTS = hinf.WEIGHTS.perf_outputs()  # the shipped (tuned) weight set's performance outputs
#: the shipped set with every opt-in structure off: the reference of the structure tests below
PLAIN_WEIGHTS = replace(hinf.WEIGHTS, heave_road_bound=0.0, roll_road_bound=0.0, ay_feedforward=False,
                        deflection_low_frequency_factor=1.0, gamma_relax=1.0, arb_lag_share=1.0, arb_lag_gate=0.0,
                        arb_lag_cornering=1.0, modal_heave=None)


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def plant(params):
    return generalized_plant(params, hinf.WEIGHTS)


@pytest.fixture(scope="module")
def plain_plant(params):
    return generalized_plant(params, PLAIN_WEIGHTS)


@pytest.fixture(scope="module")
def artifact(params):
    return hinf.design(params)


@pytest.fixture(scope="module")
def single(params, artifact):
    """The one synthesis whose gamma the artifact reports: the shipped design, or a modal blend's roll half."""
    if hinf.WEIGHTS.modal_heave is None:
        return artifact
    return hinf.design(params, weights=replace(hinf.WEIGHTS, modal_heave=None))


def test_generalized_plant_dimensions_and_names(plant):
    d = dimensions(hinf.WEIGHTS)
    assert plant.ninputs == d["nw"] + d["nu"] == len(EXOGENOUS) + len(CONTROL_INPUTS)
    assert plant.noutputs == d["nz"] + d["ny"] == len(PERF_OUTPUTS) + len(MEAS_OUTPUTS)
    assert d["nu"] == 6 and d["ny"] == 16
    assert list(plant.input_labels) == EXOGENOUS + CONTROL_INPUTS
    assert list(plant.output_labels) == PERF_OUTPUTS + MEAS_OUTPUTS
    assert "w_road_fl" in plant.input_labels and "n_roll" in plant.input_labels and "w_ay" in plant.input_labels
    assert "z_heave_acc" in plant.output_labels and "y_a_y" in plant.output_labels
    # (A2): D12 full column rank, D21 full row rank
    nz, ny, nu = d["nz"], d["ny"], d["nu"]
    D12 = plant.D[:nz, -nu:]
    D21 = plant.D[nz:, :-nu]
    assert np.linalg.matrix_rank(D12) == nu
    assert np.linalg.matrix_rank(D21) == ny
    # a_x, a_y reach the controller directly (measured disturbances)
    iy = list(plant.output_labels).index("y_a_y")
    assert plant.D[iy, list(plant.input_labels).index("w_ay")] > 0


def test_gamma_is_the_norm_of_the_sampled_loop_that_runs(plant, single, artifact):
    """gamma against an independent closed loop: the run-time (Tustin-discretised) controller matrices of the
    artifact, rescaled to the generalized plant's units, around the generalized plant discretised by ZOH at the
    controller's sample time.  The loop is stable and its H-infinity norm lies between gamma / 1.03 (gamma is
    certified on a 1.03^k grid above the optimum, which no controller beats) and gamma + 1 % (sampling at 1 kHz;
    measured 82.67 against gamma = 83.82 and the continuous loop's 82.55).  A modal blend reports its roll half's
    gamma, which is checked on that half's own synthesis."""
    import control

    assert artifact.info["gamma"] == pytest.approx(single.info["gamma"])
    gamma = single.info["gamma"]
    assert np.isfinite(gamma) and gamma > 0 and single.info["status"] == "optimal"
    m, w = single.matrices, hinf.WEIGHTS
    to_scaled_y = np.diag(w.noise_levels())              # the inverse of hinf._physical_controller's scalings
    to_scaled_u = np.eye(len(CONTROL_INPUTS)) / w.force_scale
    cols = [MEASUREMENTS.index(n) for n in MEASURED]
    ts = single.info["sample_time"]
    Kd = control.ss(m["Ak"], m["Bk"][:, cols] @ to_scaled_y, to_scaled_u @ m["Ck"],
                    to_scaled_u @ m["Dk"][:, cols] @ to_scaled_y, ts)
    loop = control.c2d(plant, ts, method="zoh").lft(Kd)
    assert np.abs(loop.poles()).max() < 1
    norm = float(control.norm(loop, p="inf"))
    assert gamma / 1.03 <= norm <= 1.01 * gamma, (norm, gamma)
    assert artifact.info["closed_loop_max_real_pole"] < 0
    assert set(hinf.summary(artifact)["channel_norms"]) == set(PERF_OUTPUTS)


def test_discrete_controller_matches_continuous_at_low_frequency(artifact):
    m = artifact.matrices
    ts = artifact.info["sample_time"]
    cols = [MEASUREMENTS.index(n) for n in MEASURED]
    for f_hz in (0.1, 1.0, 5.0):
        w = 2 * np.pi * f_hz
        Kc = m["Cc"] @ np.linalg.solve(1j * w * np.eye(m["Ac"].shape[0]) - m["Ac"], m["Bc"]) + m["Dc"]
        z = np.exp(1j * w * ts)
        Kd = m["Ck"] @ np.linalg.solve(z * np.eye(m["Ak"].shape[0]) - m["Ak"], m["Bk"]) + m["Dk"]
        Kd = Kd[:, cols]
        assert np.linalg.norm(Kd - Kc) <= 1e-2 * np.linalg.norm(Kc)


def test_robust_stability_mass_inertia_grid(artifact, params):
    worst = -np.inf
    for fm, fx, fy in itertools.product((0.8, 1.0, 1.2), repeat=3):
        p = params.replace(mass=params.mass * fm, ixx=params.ixx * fx, iyy=params.iyy * fy)
        cl = hinf.linear_closed_loop(artifact, p)
        worst = max(worst, float(np.max(cl.poles().real)))
    assert worst < 0


def test_linear_closed_loop_removes_steady_roll(artifact, params):
    cl = hinf.linear_closed_loop(artifact, params)
    dc = cl.dcgain()
    roll = dc[list(cl.output_labels).index("roll"), list(cl.input_labels).index("a_y")]
    passive_roll_gradient = 2.25 / 6.25 * np.pi / 180  # rad per m/s^2, the passive car in the turn
    assert abs(roll) < 0.05 * passive_roll_gradient


def test_step_interface(artifact, params):
    """Six commands inside the actuator limits, at rest and for large random measurements (the law's CA clips)."""
    ctrl = hinf.HinfCaController(artifact, params)
    ctrl.reset()
    u = ctrl.step([0.0] * len(MEASUREMENTS))
    assert len(u) == len(COMMANDS)
    rng = np.random.default_rng(9)
    scale = np.array([0.1 if n.startswith(("wheel_z", "heave")) or n in ("roll", "pitch") else 1.0
                      for n in MEASUREMENTS]) * 5.0  # far beyond any road: m, rad, m/s, rad/s, m/s^2
    commands = [u] + [ctrl.step(list(rng.normal(0.0, scale))) for _ in range(2000)]
    for u in commands:
        assert all(params.damper_c_min <= c <= params.damper_c_max for c in u[:4]), u
        assert all(abs(f) <= params.arb_force_max for f in u[4:]), u
    assert np.ptp([u[0] for u in commands]) > 0 and np.ptp([u[4] for u in commands]) > 0  # the law acted


def test_short_nonlinear_two_bumps_run(artifact, params):
    sc = load_scenario(f"{SCENARIO_DIR}/two-bumps.toml")
    from cosim.study.metrics import compute_metrics

    def metrics(result):
        return compute_metrics(result, scenario="two-bumps", controller="x", step_size_s=1e-3, stop_time_s=3.0,
                               c_min=params.damper_c_min, c_max=params.damper_c_max,
                               arb_force_limit=params.arb_force_max, arb_rate_limit=params.arb_force_rate_max,
                               wall_time_s=1.0, partial=False)

    ours = metrics(simulate_closed_loop(hinf.HinfCaController(artifact, params), sc, params, active_arb=True,
                                        stop_time=3.0))
    passive = metrics(simulate_closed_loop(PassiveController(params), sc, params, active_arb=False, stop_time=3.0))
    assert ours["constraint"]["violations"] == 0  # the commands, not what the vehicle clipped them to
    assert ours["rms"]["roll_deg"] < passive["rms"]["roll_deg"]


def test_shipped_weights_are_the_tuned_iso_ones(plant, artifact):
    """Issue 11: the shipped H-inf design weights the heave acceleration with the Annex A W_k and the roll and
    pitch accelerations with W_e (as outputs of the generalized plant), allocates with the "qp" allocation and
    carries its tuning record."""
    w = hinf.WEIGHTS
    assert (w.heave_weighting, w.roll_acc_weighting, w.allocation) == ("iso", "iso", "qp") and w.pitch_acc_scale > 0
    assert {"z_heave_acc", "z_roll_acc", "z_pitch_acc"} <= set(plant.output_labels)
    rec = artifact.info["tuning"]
    assert rec["evaluations"] >= rec["budget"] and rec["chosen"]["weights"]["allocation"] == "qp"


def test_qp_commands_are_semi_active_on_random_measurements(artifact, params):
    ctrl = hinf.HinfCaController(artifact, params)
    rng = np.random.default_rng(3)
    for _ in range(300):
        u = ctrl.step(list(rng.normal(size=len(MEASUREMENTS)) * 0.3))
        assert all(params.damper_c_min <= c <= params.damper_c_max for c in u[:4])
        assert all(abs(f) <= params.arb_force_max for f in u[4:])


def _law_commands(law, measurements):
    return np.array([law.step(m) for m in measurements])


def test_arb_lag_share_is_off_by_default_and_scales_only_the_qp_allocation_s_arb_correction(params, artifact):
    """``arb_lag_share`` s: the dampers make up s times the ARB force gap (through M_dd^-1 M_da), faded to the
    cornering share (default the designed 1) at |a_y| = ``arb_lag_gate``.  It is a run-time gain: the synthesised
    controller is the same, and a weight set without it keeps its record (and the shipped design its hash)."""
    plain = PLAIN_WEIGHTS.as_dict()
    assert not {"arb_lag_share", "arb_lag_gate", "arb_lag_cornering"} & set(plain)
    assert "arb_lag_cornering" in replace(PLAIN_WEIGHTS, arb_lag_cornering=0.5).as_dict()
    shared = hinf.design(params, weights=replace(hinf.WEIGHTS, arb_lag_share=1.5, arb_lag_gate=0.2))
    assert shared.info["arb_lag_share"] == 1.5 and shared.info["arb_lag_gate"] == 0.2
    assert shared.info["arb_lag_cornering"] == 1.0
    assert shared.info["weights"]["arb_lag_share"] == 1.5
    assert HinfWeights.from_dict(shared.info["weights"]).arb_lag_share == 1.5
    for key in ("Ak", "Bk", "Ck", "Dk", "M_alloc"):
        assert np.array_equal(shared.matrices[key], artifact.matrices[key])
    rng = np.random.default_rng(5)
    meas = rng.normal(size=(200, len(MEASUREMENTS))) * 0.3
    iy = MEASUREMENTS.index("a_y")
    unshared = hinf.HinfCaController(shared, params)
    unshared._lag_share = 1.0
    for a_y, same in ((0.0, False), (0.1, False), (-0.1, False), (0.2, True), (-0.5, True)):
        meas[:, iy] = a_y
        got = _law_commands(hinf.HinfCaController(shared, params), meas)
        base = _law_commands(unshared, meas)
        unshared.reset()
        assert np.array_equal(got[:, 4:], base[:, 4:])  # the ARB commands are the gain's
        assert np.array_equal(got, base) == same, a_y
    cornering = hinf.HinfCaController(shared, params)
    cornering._lag_cornering = 0.25  # beyond the gate the dampers make up a quarter of the gap
    got = _law_commands(cornering, meas)
    assert np.array_equal(got[:, 4:], base[:, 4:]) and not np.array_equal(got, base)


def _heave_road_weights(bound: float = 1.5):
    return replace(PLAIN_WEIGHTS, heave_road_bound=bound)


def test_heave_road_is_off_by_default_and_left_out_of_the_weight_record():
    # the shipped designs' hashes hold: the fields of an inactive heave road are not in as_dict()
    assert HinfWeights().heave_road_bound == 0.0
    assert "heave_road_bound" not in HinfWeights().as_dict()
    assert HinfWeights().exogenous() == EXOGENOUS
    w = _heave_road_weights()
    assert w.as_dict()["heave_road_bound"] == 1.5 and w.exogenous() == EXOGENOUS + ["w_road_heave"]
    assert type(w).from_dict(w.as_dict()) == w


def test_heave_road_is_the_same_road_at_all_four_wheels(params, plain_plant):
    """w_road_heave -> z equals the four per-corner roads together, through the heave road's own shaping filter:
    P_h(jw) = [b_h w_h / (jw + w_h)] / [W_d w_r / (jw + w_r)] * sum_c P_c(jw)."""
    w = _heave_road_weights()
    P = generalized_plant(params, w)
    assert list(P.input_labels) == w.exogenous() + CONTROL_INPUTS
    labels = list(P.input_labels)
    wr, wh = 2 * np.pi * w.road_bandwidth_hz, 2 * np.pi * w.heave_road_bandwidth_hz
    for f in (0.2, 1.3, 5.0, 11.0):
        s = 2j * np.pi * f
        G = P(s)
        per_corner = sum(G[:, labels.index(f"w_road_{c}")] for c in ("fl", "fr", "rl", "rr"))
        expected = (w.heave_road_bound * wh / (s + wh)) / (w.road_bound * wr / (s + wr)) * per_corner
        # entries that are zero in exact arithmetic come out at ~1e-8 of the column's size, depending on the BLAS
        np.testing.assert_allclose(G[:, labels.index("w_road_heave")], expected, rtol=1e-6,
                                   atol=1e-7 * np.abs(expected).max())
    # and the plant without it is the plant of the weights without it
    G0, G1 = plain_plant(2j * np.pi * 1.3), P(2j * np.pi * 1.3)
    keep = [labels.index(n) for n in EXOGENOUS + CONTROL_INPUTS]
    np.testing.assert_allclose(G1[:, keep], G0, rtol=1e-9, atol=1e-9 * np.abs(G0).max())


def test_heave_road_peaks_at_the_body_resonance_the_corner_road_at_tyre_hop(params):
    """The reason for the heave road: its passive heave-acceleration peak is where a damper acts (body resonance),
    the per-corner road's where none does (the tyre-hop invariant point, sqrt(k_t / m_t) ~ 11 Hz)."""
    w = _heave_road_weights()
    P = generalized_plant(params, w)
    iz = list(P.output_labels).index("z_heave_acc")
    freqs = np.logspace(np.log10(0.3), np.log10(25.0), 300)
    gains = {name: np.array([abs(P(2j * np.pi * f)[iz, list(P.input_labels).index(name)]) for f in freqs])
             for name in ("w_road_heave", "w_road_fl")}
    assert 0.8 < freqs[np.argmax(gains["w_road_heave"])] < 2.5
    assert 8.0 < freqs[np.argmax(gains["w_road_fl"])] < 14.0


def test_ay_feedforward_holds_the_design_model_level_in_a_steady_turn(params):
    """U_y (``ay_feedforward_gain``): with those ARB forces and no damper force, a steady a_y leaves the linear
    car without roll, and the two ARBs share the roll moment equally."""
    from controllers.generalized_plant import ACTUATOR_FORCES, ay_feedforward_gain
    from plant.linear_model import full_car_model

    u = ay_feedforward_gain(params)
    assert u[0] == pytest.approx(u[1]) and abs(u[0]) > 100.0  # N per m/s^2
    car = full_car_model(params, nominal_damping=True)
    labels = list(car.input_labels)
    B = np.asarray(car.B)
    b = B[:, labels.index("a_y")] + B[:, [labels.index(f) for f in ACTUATOR_FORCES[4:6]]] @ u
    x = -np.linalg.solve(np.asarray(car.A), b)  # steady state at a_y = 1 m/s^2
    assert abs(x[list(car.state_labels).index("roll")]) < 1e-12
    passive = -np.linalg.solve(np.asarray(car.A), B[:, labels.index("a_y")])
    assert abs(passive[list(car.state_labels).index("roll")]) > 1e-3  # the car does lean without it


def test_ay_feedforward_changes_only_the_arb_commands_path(params, plain_plant):
    """With ``ay_feedforward`` the plant's a_y input drives the ARBs by U_y (its steady roll output is gone); every
    other input-output pair and the weight record of the shipped set are unchanged."""
    assert "ay_feedforward" not in HinfWeights().as_dict()
    w = replace(PLAIN_WEIGHTS, ay_feedforward=True)
    assert w.as_dict()["ay_feedforward"] is True
    P = generalized_plant(params, w)
    assert P.nstates == plain_plant.nstates and list(P.input_labels) == list(plain_plant.input_labels)
    iw = list(plain_plant.input_labels).index("w_ay")
    iroll = list(plain_plant.output_labels).index("z_roll")
    assert abs(plain_plant.dcgain()[iroll, iw]) > 1e-2
    assert abs(P.dcgain()[iroll, iw]) < 1e-9
    for f in (0.3, 1.5, 8.0):
        G0, G1 = plain_plant(2j * np.pi * f), P(2j * np.pi * f)
        keep = [k for k in range(plain_plant.ninputs) if k != iw]
        np.testing.assert_allclose(G1[:, keep], G0[:, keep], rtol=1e-9, atol=1e-9 * np.abs(G0).max())


def test_ay_feedforward_design_adds_u_y_to_its_a_y_gain(params):
    """The designed controller carries the feed-forward as its static a_y -> ARB gain, and its linear closed loop
    still holds the car level in a steady turn."""
    from controllers.generalized_plant import ay_feedforward_gain

    w = replace(PLAIN_WEIGHTS, ay_feedforward=True)
    art = hinf.design(params, weights=w)
    ia = MEASURED.index("a_y")
    P = generalized_plant(params, w)
    K, _, _ = hinf.hinfsyn(P, len(MEASURED), len(CONTROL_INPUTS))
    feedback = np.asarray(K.D)[4:6, ia] * w.force_scale / w.noise_levels()[ia]
    np.testing.assert_allclose(art.matrices["Dc"][4:6, ia] - feedback, ay_feedforward_gain(params), rtol=1e-6)
    cl = hinf.linear_closed_loop(art, params)
    roll = cl.dcgain()[list(cl.output_labels).index("roll"), list(cl.input_labels).index("a_y")]
    assert abs(roll) < 0.05 * 2.25 / 6.25 * np.pi / 180


def test_gamma_relax_returns_the_central_controller_at_the_larger_gamma(plain_plant):
    """``hinfsyn(relax=r)``: the certified gamma is r times the near-optimal one and the closed loop meets it; the
    weight record leaves ``gamma_relax`` out at 1."""
    import control

    nm, nc = len(MEASURED), len(CONTROL_INPUTS)
    _, g1, _ = hinf.hinfsyn(plain_plant, nm, nc)
    K2, g2, _ = hinf.hinfsyn(plain_plant, nm, nc, relax=2.0)
    assert g2 == pytest.approx(2.0 * g1)
    CL = plain_plant.lft(K2)
    assert np.max(CL.poles().real) < 0 and control.norm(CL, p="inf") <= g2
    assert "gamma_relax" not in HinfWeights().as_dict()


def test_roll_road_is_the_heave_road_with_the_right_wheels_reversed(params):
    """w_road_roll -> z equals the left wheels' roads minus the right wheels', through the heave road's filter; it is
    off (and out of the weight record) by default."""
    assert "roll_road_bound" not in HinfWeights().as_dict()
    w = replace(PLAIN_WEIGHTS, heave_road_bound=1.5, roll_road_bound=0.3)
    assert w.exogenous()[-2:] == ["w_road_heave", "w_road_roll"] and w.as_dict()["roll_road_bound"] == 0.3
    P = generalized_plant(params, w)
    labels = list(P.input_labels)
    wr, wh = 2 * np.pi * w.road_bandwidth_hz, 2 * np.pi * w.heave_road_bandwidth_hz
    for f in (0.5, 1.3, 6.0):
        s = 2j * np.pi * f
        G = P(s)
        left = G[:, labels.index("w_road_fl")] + G[:, labels.index("w_road_rl")]
        right = G[:, labels.index("w_road_fr")] + G[:, labels.index("w_road_rr")]
        expected = (w.roll_road_bound * wh / (s + wh)) / (w.road_bound * wr / (s + wr)) * (left - right)
        np.testing.assert_allclose(G[:, labels.index("w_road_roll")], expected, rtol=1e-6,
                                   atol=1e-7 * np.abs(expected).max())


def test_deflection_low_frequency_factor_weighs_slow_travel_more(params, plain_plant):
    """``deflection_low_frequency_factor`` L: each deflection output is (s + L w_c) / (s + w_c) times the static
    weight, so L times heavier at DC and the same well above w_c; at 1 (the default) the plant is the static one."""
    assert "deflection_low_frequency_factor" not in HinfWeights().as_dict()
    w = replace(PLAIN_WEIGHTS, deflection_low_frequency_factor=4.0, deflection_corner_hz=1.0)
    P = generalized_plant(params, w)
    assert P.nstates == plain_plant.nstates + 4
    iz = [list(P.output_labels).index(f"z_defl_{c}") for c in ("fl", "fr", "rl", "rr")]
    iw = [k for k, n in enumerate(P.input_labels) if n.startswith(("w_road_", "u_"))]
    for f, factor in ((1e-3, 4.0), (200.0, 1.0)):
        G, G0 = P(2j * np.pi * f)[np.ix_(iz, iw)], plain_plant(2j * np.pi * f)[np.ix_(iz, iw)]
        np.testing.assert_allclose(np.abs(G), factor * np.abs(G0), rtol=2e-3, atol=1e-9 * np.abs(G0).max())
    s = 2j * np.pi * 1.0  # at the corner: |(j w_c + 4 w_c) / (j w_c + w_c)| = sqrt(17 / 2)
    G, G0 = P(s)[np.ix_(iz, iw)], plain_plant(s)[np.ix_(iz, iw)]
    np.testing.assert_allclose(np.abs(G), np.sqrt(17 / 2) * np.abs(G0), rtol=1e-6, atol=1e-9 * np.abs(G0).max())


def _random_design(rng, n: int, boost: float) -> DesignArtifact:
    """A stable random controller in the artifact layout (n states, 20 measurements in, 6 forces out)."""
    ny = len(MEASUREMENTS)
    m = {"Ak": 0.9 * np.diag(rng.uniform(-1, 1, n)), "Bk": rng.normal(size=(n, ny)),
         "Ck": rng.normal(size=(6, n)), "Dk": rng.normal(size=(6, ny)),
         "Ac": -np.diag(rng.uniform(1, 5, n)), "Bc": rng.normal(size=(n, len(MEASURED))),
         "Cc": rng.normal(size=(6, n)), "Dc": rng.normal(size=(6, len(MEASURED))),
         "M_alloc": np.eye(6) * boost}
    return DesignArtifact(hinf.CONTROLLER_NAME, m, {"damper_boost": boost, "sample_time": 1e-3})


def test_modal_blend_keeps_each_halfs_own_modal_part_of_the_requests():
    """The blend's damper requests are each axle's left-right mean of the heave design's (times its boost) plus
    the half-difference of the roll design's (times its boost); its ARB requests are the roll design's."""
    rng = np.random.default_rng(3)
    heave, roll = _random_design(rng, 3, 2.5), _random_design(rng, 2, 1.5)
    blend = hinf.modal_blend(heave, roll)
    assert blend.info["damper_boost"] == 1.0 and blend.matrices["M_alloc"] is roll.matrices["M_alloc"]

    def run(art, ys):
        m = art.matrices
        x, out = np.zeros(m["Ak"].shape[0]), []
        for y in ys:
            out.append(m["Ck"] @ x + m["Dk"] @ y)
            x = m["Ak"] @ x + m["Bk"] @ y
        return np.array(out)

    ys = rng.normal(size=(40, len(MEASUREMENTS)))
    fb, fh, fr = run(blend, ys), run(heave, ys), run(roll, ys)
    mean = lambda f: 0.5 * (f[:, [0, 2]] + f[:, [1, 3]])  # noqa: E731 - per axle (front, rear)
    half = lambda f: 0.5 * (f[:, [0, 2]] - f[:, [1, 3]])  # noqa: E731
    np.testing.assert_allclose(mean(fb[:, :4]), 2.5 * mean(fh[:, :4]), atol=1e-10)
    np.testing.assert_allclose(half(fb[:, :4]), 1.5 * half(fr[:, :4]), atol=1e-10)
    np.testing.assert_allclose(fb[:, 4:], fr[:, 4:], atol=1e-12)
    # the continuous matrices are blended the same way (linear_closed_loop and the stability grid use them)
    s = 2j * np.pi * 1.7
    tf = lambda m: m["Cc"] @ np.linalg.solve(s * np.eye(len(m["Ac"])) - m["Ac"], m["Bc"]) + m["Dc"]  # noqa: E731
    Gb, Gh, Gr = tf(blend.matrices), tf(heave.matrices), tf(roll.matrices)
    M = np.kron(np.eye(2), 0.5 * np.ones((2, 2)))
    np.testing.assert_allclose(M @ Gb[:4], 2.5 * M @ Gh[:4], atol=1e-10)
    np.testing.assert_allclose((np.eye(4) - M) @ Gb[:4], 1.5 * (np.eye(4) - M) @ Gr[:4], atol=1e-10)


def test_modal_heave_design_is_the_blend_of_its_two_syntheses(params):
    """``modal_heave``: a second synthesis for the heave half, blended with the weight set's own design; the
    composite closes a stable loop on the linear car over the +-20 % grid; off by default and out of the record."""
    from controllers.registry import robust_stability_grid

    assert HinfWeights().modal_heave is None and "modal_heave" not in HinfWeights().as_dict()
    mh = {"heave_road_bound": 1.5, "damper_force_scale": 1000.0, "deflection_scale": 0.2, "damper_boost": 2.0}
    w = replace(PLAIN_WEIGHTS, modal_heave=mh)
    assert HinfWeights.from_dict(w.as_dict()) == w and w.as_dict()["modal_heave"] == mh
    art = hinf.design(params, weights=w)
    roll = hinf.design(params, weights=PLAIN_WEIGHTS)
    heave = hinf.design(params, weights=hinf.weights_with(mh, base=PLAIN_WEIGHTS))
    expected = hinf.modal_blend(heave, roll)
    for k in ("Ak", "Bk", "Ck", "Dk", "Ac", "Bc", "Cc", "Dc", "M_alloc"):
        np.testing.assert_allclose(art.matrices[k], expected.matrices[k], rtol=1e-9, atol=1e-9)
    info = art.info
    assert info["modal_blend"]["heave"]["gamma"] == pytest.approx(heave.info["gamma"])
    assert info["gamma"] == pytest.approx(roll.info["gamma"])
    assert info["controller_order"] == heave.info["controller_order"] + roll.info["controller_order"]
    assert info["weights"]["modal_heave"] == mh and info["damper_boost"] == 1.0
    assert info["closed_loop_max_real_pole"] < 0
    assert all(r["stable"] for r in robust_stability_grid("hinf-ca", art, params))
    with pytest.raises(ValueError, match="modal_heave cannot hold a modal_heave"):
        hinf.design(params, weights=replace(PLAIN_WEIGHTS, modal_heave={"modal_heave": mh}))


def test_modal_blend_search_holds_the_roll_half_at_the_shipped_weights():
    """``cosim tune --design-model modal-blend``: the start candidate is the shipped weight set plus a heave half;
    outside the searched allocation weights and boost, the roll half is the shipped set itself."""
    from controllers import comfort, tuning

    base, pars = comfort.modal_blend_parts()
    cand = hinf.weights_with(tuning.apply(base, pars, [p.start for p in pars]))
    assert set(comfort.MODAL_HEAVE_START) <= set(cand.modal_heave)
    searched = {p.path[0] for p in pars if p.path[0] != "modal_heave"}
    assert searched == {"damper_boost", "alloc_roll", "alloc_pitch"}
    shipped = replace(hinf.WEIGHTS, modal_heave=None).as_dict()
    roll = replace(cand, modal_heave=None).as_dict()
    assert {k: v for k, v in roll.items() if k not in searched} == {
        k: v for k, v in shipped.items() if k not in searched}
    for p in pars:  # every path is a number of the base weight set
        node = base
        for key in p.path:
            node = node[key]
        assert isinstance(node, float)
