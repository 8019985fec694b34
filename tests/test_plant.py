"""Physics of the plant on its own: parameters, modes, equilibrium, symmetry, energy, model agreement."""
from __future__ import annotations

import math

import numpy as np
import pytest

from plant.linear_model import (
    deflection_rate_matrix,
    full_car_model,
    passive_car_model,
    semi_active_input_matrix,
)
from plant.params import ParameterError, load_params, parameter_names
from plant.signals import VEHICLE_INPUTS, VEHICLE_OUTPUTS
from plant.vehicle import EvaluationVehicle


@pytest.fixture(scope="module")
def params():
    return load_params()


def _inputs(p, *, c=None, arb=(0.0, 0.0), road_z=(0.0,) * 4, road_v=(0.0,) * 4, a_x=0.0, a_y=0.0, steer=0.0,
            speed=20.0):
    c = [p.c_nominal] * 4 if c is None else list(c)
    return c + list(arb) + list(road_z) + list(road_v) + [a_x, a_y, steer, speed]


def _out(name):
    return VEHICLE_OUTPUTS.index(name)


# --- parameters -------------------------------------------------------------------------------
def test_every_parameter_has_unit_and_source_and_overrides_apply():
    p = load_params(overrides={"mass": 2400})
    assert p.mass == 2400.0
    assert set(parameter_names()) >= {"mass", "ixx", "iyy", "l_f", "l_r", "t_l", "t_r", "h_roll", "k_t"}
    assert 500.0 <= p.damper_c_min < p.damper_c_max <= 6000.0
    assert p.damper_bandwidth_hz <= 40.0 and p.arb_bandwidth_hz <= 5.0
    assert 1200.0 <= p.arb_torque_max <= 1500.0


@pytest.mark.parametrize("overrides, word", [({"mas": 1}, "mas"), ({"mass": "heavy"}, "mass"), ({"mass": -1}, "mass")])
def test_bad_override_names_the_key(overrides, word):
    with pytest.raises(ParameterError, match=word) as info:
        load_params(overrides=overrides)
    assert "\n" not in str(info.value)


def test_static_loads_balance_the_weight(params):
    assert sum(params.static_spring_loads) == pytest.approx(params.mass * params.g)
    moment_pitch = sum(a * w for a, w in zip(params.corner_x, params.static_spring_loads))
    moment_roll = sum(b * w for b, w in zip(params.corner_y, params.static_spring_loads))
    assert abs(moment_pitch) < 1e-9 and abs(moment_roll) < 1e-9


# --- linear synthesis model ---------------------------------------------------------------------
def _modes(p):
    A = passive_car_model(p).A
    w, v = np.linalg.eig(A)
    modes = []
    for lam, vec in zip(w, v.T):
        if lam.imag <= 0:
            continue
        body = np.abs(vec[[0, 2, 4]]) * np.array([1.0, p.t_l, p.l_f])
        wheel = np.abs(vec[6:10])
        kind = "body" if body.max() > wheel.max() else "wheel"
        modes.append((kind, abs(lam) / (2 * math.pi), -lam.real / abs(lam)))
    return modes


def test_modal_frequencies_are_those_of_a_car(params):
    modes = _modes(params)
    body = sorted(f for k, f, _ in modes if k == "body")
    wheel = sorted(f for k, f, _ in modes if k == "wheel")
    assert len(body) == 3 and len(wheel) == 4
    # heave/pitch/roll: ~1-1.8 Hz for a passenger car; wheel hop: 8-13 Hz
    assert all(1.0 <= f <= 1.8 for f in body), body
    assert all(8.0 <= f <= 13.0 for f in wheel), wheel
    assert all(z > 0.15 for _, _, z in modes)  # nominal damping gives a damped car


def test_linear_model_has_named_signals_and_thesis_structure(params):
    sys = full_car_model(params)
    assert sys.nstates == 14 and sys.ninputs == 6 + 8 + 2
    assert sys.input_labels[:6] == ["F_damp_fl", "F_damp_fr", "F_damp_rl", "F_damp_rr", "F_arb_front", "F_arb_rear"]
    assert "heave_acc" in sys.output_labels and "defl_rate_rr" in sys.output_labels
    # the ARB pair produces no net heave force (4.6) but a roll moment
    B = sys.B
    assert abs(B[1, 4]) < 1e-12 and B[3, 4] < 0
    # positive lateral acceleration rolls the body with the left side up (4.3b)
    assert sys.B[3, sys.input_labels.index("a_y")] > 0


def test_semi_active_form_equals_active_with_force_c_times_velocity(params):
    rng = np.random.default_rng(1)
    x = rng.normal(scale=0.05, size=14)
    c_u = rng.uniform(-1000, 1000, size=4)
    f_arb = rng.uniform(-2000, 2000, size=2)
    sys = full_car_model(params, nominal_damping=True)
    zdef_rate = deflection_rate_matrix(params) @ x
    active = sys.B[:, :6] @ np.concatenate([c_u * zdef_rate, f_arb])
    semi = semi_active_input_matrix(params, x) @ np.concatenate([c_u, f_arb])
    np.testing.assert_allclose(semi, active, rtol=1e-12, atol=1e-12)


# --- nonlinear evaluation vehicle ---------------------------------------------------------------
def test_starts_at_static_equilibrium_even_with_a_heavier_car():
    for p in (load_params(), load_params(overrides={"mass": 2400, "ixx": 1300})):
        car = EvaluationVehicle(p)
        dx = car.derivatives(car.state, _inputs(p))
        assert max(abs(d) for d in dx) < 1e-9
        for _ in range(200):
            car.step(_inputs(p), 1e-3)
        assert max(abs(s) for s in car.state[:14]) < 1e-12


def test_symmetric_road_gives_no_roll(params):
    car = EvaluationVehicle(params)
    for k in range(1500):
        t = k * 1e-3
        zr = 0.03 * math.sin(2 * math.pi * 1.5 * t)
        vr = 0.03 * 2 * math.pi * 1.5 * math.cos(2 * math.pi * 1.5 * t)
        car.step(_inputs(params, road_z=(zr,) * 4, road_v=(vr,) * 4), 1e-3)
        assert abs(car.state[2]) < 1e-14 and abs(car.state[3]) < 1e-12
    assert abs(car.state[0]) > 1e-3  # it did move


def _mechanical_energy(p, x):
    """Kinetic + elastic energy about equilibrium (linear springs, passive bars, tyres)."""
    ke = 0.5 * (p.mass * x[1] ** 2 + p.ixx * x[3] ** 2 + p.iyy * x[5] ** 2) + 0.5 * sum(
        m * v ** 2 for m, v in zip(p.m_t, x[10:14]))
    corner = [x[0] + a * math.sin(x[4]) + b * math.sin(x[2]) for a, b in zip(p.corner_x, p.corner_y)]
    defl = [zc - zt for zc, zt in zip(corner, x[6:10])]
    pe = 0.5 * sum(k * d ** 2 for k, d in zip(p.k_s, defl)) + 0.5 * p.k_t * sum(zt ** 2 for zt in x[6:10])
    pe += 0.5 * p.k_arb_front * (defl[0] - defl[1]) ** 2 + 0.5 * p.k_arb_rear * (defl[2] - defl[3]) ** 2
    # gravity work of the preloaded springs is conservative and cancels at first order; include the exact term
    pe += sum(w * -d for w, d in zip(p.static_spring_loads, defl)) + p.mass * p.g * x[0]
    pe += sum(-(w + m * p.g) * zt + m * p.g * zt for w, m, zt in zip(p.static_spring_loads, p.m_t, x[6:10]))
    return ke + pe


def test_passive_car_energy_decays(params):
    car = EvaluationVehicle(params)
    car.state[1] = 0.3   # heave velocity
    car.state[3] = 0.2   # roll rate
    car.state[5] = 0.1   # pitch rate
    energies = [_mechanical_energy(params, car.state)]
    for k in range(4000):
        car.step(_inputs(params), 1e-3)
        if k % 10 == 9:
            energies.append(_mechanical_energy(params, car.state))
    e = np.array(energies)
    assert np.all(np.diff(e) <= 1e-9 * e[0])  # never gains energy
    assert e[-1] < 1e-3 * e[0]


def test_linear_and_nonlinear_models_agree_for_small_inputs(params):
    car = EvaluationVehicle(params)
    lin = passive_car_model(params)
    Ad = lin.sample(1e-3, method="zoh")
    dt = 1e-3
    n = 3000
    x_lin = np.zeros(14)
    traj_nl, traj_lin = [], []
    for k in range(n):
        t = k * dt
        zr = np.array([1e-3 * math.sin(2 * math.pi * 2 * t), 0.0, 0.0, 0.0])  # 1 mm one-corner excitation
        vr = np.array([1e-3 * 2 * math.pi * 2 * math.cos(2 * math.pi * 2 * t), 0.0, 0.0, 0.0])
        w = np.concatenate([zr, vr, [0.0, 0.0]])
        car.step(_inputs(params, road_z=zr, road_v=vr), dt)
        x_lin = Ad.A @ x_lin + Ad.B @ w
        traj_nl.append(car.state[:14])
        traj_lin.append(x_lin.copy())
    a, b = np.array(traj_nl), np.array(traj_lin)
    for idx in (0, 2, 4):  # heave, roll, pitch
        err = np.max(np.abs(a[:, idx] - b[:, idx])) / np.max(np.abs(b[:, idx]))
        assert err < 0.02, (idx, err)


def test_tyre_lifts_off_and_never_pulls(params):
    car = EvaluationVehicle(params)
    tire = _out("tire_f_fl")
    seen_zero = False
    for k in range(600):
        down = -0.12 if k >= 100 else 0.0  # a 12 cm pothole step under the front-left wheel
        u = _inputs(params, road_z=(down, 0, 0, 0))
        car.step(u, 1e-3)
        n = car.outputs(u)[tire]
        assert n >= 0.0
        seen_zero |= n == 0.0
    assert seen_zero


def test_semi_active_dampers_stay_passive_and_in_range(params):
    rng = np.random.default_rng(3)
    car = EvaluationVehicle(params, active_arb=True)
    c_idx = [_out(f"damper_c_{c}") for c in ("fl", "fr", "rl", "rr")]
    f_idx = [_out(f"damper_f_{c}") for c in ("fl", "fr", "rl", "rr")]
    v_idx = [_out(f"defl_rate_{c}") for c in ("fl", "fr", "rl", "rr")]
    for k in range(2000):
        t = k * 1e-3
        u = _inputs(params, c=rng.uniform(-5000, 20000, size=4), arb=rng.uniform(-9000, 9000, size=2),
                    road_z=(0.02 * math.sin(9 * t), 0, 0, 0.01 * math.sin(13 * t)),
                    road_v=(0.18 * math.cos(9 * t), 0, 0, 0.13 * math.cos(13 * t)))
        car.step(u, 1e-3)
        y = car.outputs(u)
        for ci, fi, vi in zip(c_idx, f_idx, v_idx):
            assert params.damper_c_min <= y[ci] <= params.damper_c_max
            assert y[fi] * y[vi] >= 0.0  # constraint (5.1): dissipative force only
        assert abs(y[_out("arb_f_front")]) <= params.arb_force_max
        assert abs(y[_out("arb_f_rear")]) <= params.arb_force_max


def test_active_arb_is_force_and_rate_limited(params):
    car = EvaluationVehicle(params, active_arb=True)
    u = _inputs(params, arb=(1e6, -1e6))
    forces = []
    for _ in range(1500):
        car.step(u, 1e-3)
        forces.append(car.outputs(u)[_out("arb_f_front")])
    f = np.array(forces)
    assert f.max() == pytest.approx(params.arb_force_max, rel=1e-6)
    assert np.max(np.diff(f)) <= params.arb_force_rate_max * 1e-3 * (1 + 1e-9)


def _peak_compression(p):
    """Peak front-left compression when all wheels hit a 15 cm rise taken in 20 ms."""
    car = EvaluationVehicle(p)
    peak = 0.0
    for k in range(800):
        t = k * 1e-3
        zr = 0.15 * min(t / 0.02, 1.0)
        vr = 0.15 / 0.02 if t < 0.02 else 0.0
        u = _inputs(p, road_z=(zr,) * 4, road_v=(vr,) * 4)
        car.step(u, 1e-3)
        peak = min(peak, car.outputs(u)[_out("defl_fl")])
    return -peak


def test_bump_stop_engages_in_deep_compression(params):
    with_stops = _peak_compression(params)
    without = _peak_compression(params.replace(bump_k_linear=0.0, bump_k_cubic=0.0))
    assert without > params.bump_gap_compression + 0.01  # the hit is hard enough to reach the stop
    assert with_stops > params.bump_gap_compression  # it engages
    assert with_stops < without - 0.005  # and limits the travel progressively


def test_input_and_output_lists_match_the_model():
    assert len(VEHICLE_INPUTS) == 18
    p = load_params()
    car = EvaluationVehicle(p)
    assert len(car.outputs(_inputs(p))) == len(VEHICLE_OUTPUTS)
