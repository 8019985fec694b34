"""Scenario files (plant.scenario, plant.scenarios) and the manoeuvre signals they drive (plant.manoeuvre)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from plant.manoeuvre import STANDARD_GRAVITY, Manoeuvre, SingleTrack, fmvss126_yaw_ratios, sine_dwell_steer
from plant.scenario import (
    ISO8608_GD_N0,
    ConstantLongitudinal,
    NoLateral,
    NoLongitudinal,
    RandomRoad,
    RoadFeature,
    Scenario,
    ScenarioError,
    SineDwell,
    Turn,
    load_scenario,
    parse_scenario,
)
from plant.scenarios import builtin_scenarios, resolve_scenario
from plant.signals import MANOEUVRE

SUV = SingleTrack.example_suv()

VALID = """
name = "demo"
description = "a demo"
speed_kmh = 30.0
duration_s = 5.0

[[road.left]]
type = "ramp"
start_m = 5.0
length_m = 3.0
height_m = 0.05

[[road.right]]
type = "step"
start_m = 2.0
height_m = -0.01

[lateral]
type = "turn"
radius_m = 100.0
start_s = 1.0
transition_s = 1.0

[longitudinal]
type = "constant"
a_x_m_s2 = -1.5
"""


def _replace(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


# --- built-in scenarios ---------------------------------------------------------------------------------------

ISO_BUILTINS = ["iso8608-a-100", "iso8608-b-80", "iso8608-c-60", "iso8608-d-40", "iso8608-e-20"]


def test_builtins_are_the_four_thesis_cases_and_one_iso8608_road_per_class():
    assert sorted(builtin_scenarios()) == ISO_BUILTINS + ["ramp", "sine-dwell", "turn-180", "turn-180-steer",
                                                          "two-bumps"]


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_every_builtin_parses_and_is_named_after_its_file(name):
    scenario = resolve_scenario(name)
    assert scenario.name == name
    assert ("Table 6." in scenario.description or "section 6.5" in scenario.description
            or "ISO 8608" in scenario.description)
    assert scenario.source == str(builtin_scenarios()[name])


@pytest.mark.parametrize("name", ISO_BUILTINS)
def test_iso8608_builtins_are_named_class_and_speed_and_cover_the_run(name):
    _, cls, speed = name.split("-")
    s = resolve_scenario(name)
    road = s.road.random
    assert isinstance(road, RandomRoad) and road.type == "iso8608"
    assert road.road_class == cls.upper() and s.speed_kmh == float(speed) and s.duration_s == 10.0
    assert isinstance(s.lateral, NoLateral) and isinstance(s.longitudinal, NoLongitudinal)
    assert s.road.left == () and s.road.right == ()
    assert (road.min_cycles_per_m, road.max_cycles_per_m) == (0.01, 10.0)
    assert road.start_m >= 0.2                                    # flat under every tyre at t = 0
    assert road.end_m - road.fade_m > s.speed_m_s * s.duration_s  # the run never reaches the fade out
    assert f"class {cls.upper()}" in s.description
    assert len({resolve_scenario(n).road.random.seed for n in ISO_BUILTINS}) == len(ISO_BUILTINS)


RANDOM = """
name = "rough"
speed_kmh = 60.0
duration_s = 10.0

[road.random]
type = "iso8608"
class = "C"
seed = 3
length_m = 180.0
"""


def test_parse_random_road_defaults_and_all_keys():
    s = parse_scenario(RANDOM)
    assert s.road.random == RandomRoad(road_class="C", seed=3, length_m=180.0, start_m=0.0, fade_m=5.0,
                                       min_cycles_per_m=0.01, max_cycles_per_m=10.0,
                                       coherence_cutoff_cycles_per_m=0.5)
    assert s.road.random.gd_n0 == ISO8608_GD_N0["C"] == 256e-6
    assert s.road.random.psd(0.1) == 256e-6 and s.road.random.psd(0.2) == pytest.approx(64e-6)
    full = parse_scenario(RANDOM + 'start_m = 2\nfade_m = 0\nmin_cycles_per_m = 0.05\nmax_cycles_per_m = 5\n'
                                   'coherence_cutoff_cycles_per_m = 0\n')
    assert full.road.random == RandomRoad("C", 3, 180.0, 2.0, 0.0, 0.05, 5.0, 0.0)
    # features and a random road together
    both = parse_scenario(RANDOM + '[[road.left]]\ntype = "step"\nstart_m = 1.0\nheight_m = 0.01\n')
    assert both.road.left == (RoadFeature("step", 1.0, 0.01),) and both.road.random is not None
    assert parse_scenario(VALID).road.random is None


@pytest.mark.parametrize("old, new, key, problem", [
    ('class = "C"', 'class = "F"', "road.random.class",
     "unknown ISO 8608 road class 'F' (expected one of 'A', 'B', 'C', 'D', 'E')"),
    ('class = "C"', 'class = "c"', "road.random.class", "unknown ISO 8608 road class 'c'"),
    ('class = "C"\n', '', "road.random.class", "missing"),
    ('seed = 3\n', '', "road.random.seed", "missing"),
    ('seed = 3', 'seed = 3.5', "road.random.seed", "must be an integer >= 0, got 3.5"),
    ('seed = 3', 'seed = -1', "road.random.seed", "must be an integer >= 0, got -1"),
    ('seed = 3', 'seed = true', "road.random.seed", "must be an integer >= 0, got true"),
    ('length_m = 180.0', 'length_m = -10.0', "road.random.length_m", "must be a positive number, got -10.0"),
    ('length_m = 180.0\n', '', "road.random.length_m", "missing"),
    ('length_m = 180.0', 'length_m = 180.0\nstart_m = -1', "road.random.start_m",
     "must be a non-negative number, got -1"),
    ('length_m = 180.0', 'length_m = 8.0', "road.random.fade_m", "do not fit in length_m = 8"),
    ('length_m = 180.0', 'length_m = 180.0\nmax_cycles_per_m = 0.005', "road.random.max_cycles_per_m",
     "must be more than min_cycles_per_m = 0.01"),
    ('length_m = 180.0', 'length_m = 180.0\nmax_cycles_per_m = 500', "road.random.max_cycles_per_m",
     "must be at most 100"),
    ('length_m = 180.0', 'length_m = 180.0\nmin_cycles_per_m = 0', "road.random.min_cycles_per_m",
     "must be a positive number, got 0"),
    ('length_m = 180.0', 'length_m = 180.0\ncoherence_cutoff_cycles_per_m = -0.5',
     "road.random.coherence_cutoff_cycles_per_m", "must be a non-negative number"),
    ('type = "iso8608"', 'type = "white-noise"', "road.random.type",
     "unknown random road type 'white-noise' (expected one of 'iso8608')"),
    ('type = "iso8608"\n', '', "road.random.type", "missing"),
    ('seed = 3', 'seed = 3\nroughness = 2', "road.random.roughness", "unknown key (expected one of: class, "),
    ('[road.random]', '[[road.random]]', "road.random", "must be a table"),
])
def test_malformed_random_roads_name_the_key_in_one_line(old, new, key, problem):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_replace(RANDOM, old, new), "rough.toml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"rough.toml: {key}: "), message
    assert problem in message, message
    assert info.value.key == key


def test_builtin_parameters_follow_the_thesis():
    turn = resolve_scenario("turn-180")                       # Table 6.1
    assert turn.speed_kmh == 90.0 and isinstance(turn.lateral, Turn)
    assert turn.lateral.radius_m == 100.0 and turn.lateral.angle_deg == 180.0
    assert turn.lateral.direction == "left"
    assert turn.road.left == () and turn.road.right == ()

    ramp = resolve_scenario("ramp")                           # Table 6.5, left side only
    assert ramp.speed_kmh == 30.0 and ramp.road.right == ()
    (feature,) = ramp.road.left
    assert (feature.type, feature.length_m, feature.height_m) == ("ramp", 3.0, 0.05)
    assert feature.end_m / ramp.speed_m_s == pytest.approx(1.0, abs=1e-12)   # front drop at t = 1.0 s

    bumps = resolve_scenario("two-bumps")                     # Table 6.9
    assert bumps.speed_kmh == 30.0
    (left,), (right,) = bumps.road.left, bumps.road.right
    assert left.type == right.type == "bump"
    assert left.height_m == right.height_m == 0.15 and left.length_m == right.length_m == 20.0
    assert left.end_m <= right.start_m                        # left bump first, then the right one

    dwell = resolve_scenario("sine-dwell")                    # section 6.5, FMVSS 126 S7.9
    assert dwell.speed_kmh == 80.0 and isinstance(dwell.lateral, SineDwell)
    assert (dwell.lateral.frequency_hz, dwell.lateral.dwell_s, dwell.lateral.amplitude_factor) == (0.7, 0.5, 6.5)
    assert dwell.lateral.start_s == 1.0


def test_resolve_by_path_and_unknown_name(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(VALID, encoding="utf-8")
    assert resolve_scenario(path).name == "demo"
    assert resolve_scenario(str(path)).name == "demo"
    with pytest.raises(ScenarioError) as info:
        resolve_scenario("nonesuch")
    message = str(info.value)
    assert "\n" not in message and "nonesuch" in message
    for name in builtin_scenarios():
        assert name in message
    with pytest.raises(ScenarioError, match="no such scenario file"):
        resolve_scenario(tmp_path / "missing.toml")


# --- parsing ------------------------------------------------------------------------------------------------

def test_parse_valid_document():
    s = parse_scenario(VALID, "demo.toml")
    assert s.speed_m_s == pytest.approx(30 / 3.6)
    assert s.road.left == (RoadFeature("ramp", 5.0, 0.05, 3.0),)
    assert s.road.right == (RoadFeature("step", 2.0, -0.01, 0.0),)
    assert s.lateral == Turn(radius_m=100.0, start_s=1.0, transition_s=1.0, angle_deg=180.0, direction="left")
    assert s.longitudinal == ConstantLongitudinal(a_x_m_s2=-1.5, start_s=0.0)
    assert s.source == "demo.toml"


def test_minimal_document_defaults():
    s = parse_scenario('name = "flat"\nspeed_kmh = 50\nduration_s = 2')
    assert s == Scenario(name="flat", speed_kmh=50.0, duration_s=2.0)
    assert isinstance(s.lateral, NoLateral) and isinstance(s.longitudinal, NoLongitudinal)
    dwell = parse_scenario('name = "d"\nspeed_kmh = 80\nduration_s = 6\n[lateral]\ntype = "sine-dwell"\nstart_s = 1')
    assert dwell.lateral == SineDwell(start_s=1.0, frequency_hz=0.7, dwell_s=0.5, amplitude_factor=6.5)


@pytest.mark.parametrize("old, new, key, problem", [
    # missing keys
    ('height_m = 0.05\n', '', "road.left[0].height_m", "missing"),
    ('speed_kmh = 30.0\n', '', "speed_kmh", "missing"),
    ('radius_m = 100.0\n', '', "lateral.radius_m", "missing"),
    # wrong types
    ('speed_kmh = 30.0', 'speed_kmh = "fast"', "speed_kmh", "must be a positive number, got the string 'fast'"),
    ('height_m = 0.05', 'height_m = true', "road.left[0].height_m", "must be a finite number, got true"),
    ('name = "demo"', 'name = 3', "name", "must be a string, got 3"),
    ('[[road.right]]', '[road.right]', "road.right", "must be an array of tables"),
    # out of range
    ('duration_s = 5.0', 'duration_s = -3', "duration_s", "must be a positive number, got -3"),
    ('length_m = 3.0', 'length_m = 0.0', "road.left[0].length_m", "must be a positive number, got 0.0"),
    ('start_m = 5.0', 'start_m = -1.0', "road.left[0].start_m", "must be a non-negative number, got -1.0"),
    ('speed_kmh = 30.0', 'speed_kmh = nan', "speed_kmh", "must be a positive number, got nan"),
    # unknown keys and types
    ('height_m = 0.05', 'heigth_m = 0.05', "road.left[0].heigth_m", "unknown key (expected one of: height_m, "),
    ('start_m = 2.0', 'start_m = 2.0\nlength_m = 1.0', "road.right[0].length_m", "unknown key"),
    ('duration_s = 5.0', 'duration_s = 5.0\nspeed = 3', "speed", "unknown key"),
    ('type = "ramp"', 'type = "bmp"', "road.left[0].type",
     "unknown feature type 'bmp' (expected one of 'bump', 'ramp', 'step')"),
    ('type = "turn"', 'type = "slalom"', "lateral.type", "unknown lateral type 'slalom'"),
    ('type = "turn"', 'tpye = "turn"', "lateral.tpye", "unknown key"),
    ('start_s = 1.0\ntransition_s', 'start_s = 1.0\ndirection = "up"\ntransition_s', "lateral.direction",
     "unknown direction 'up' (expected one of 'left', 'right')"),
    # cross-check: the transitions of a turn must fit in its angle
    ('transition_s = 1.0', 'transition_s = 40.0', "lateral.transition_s", "the two transitions alone turn"),
])
def test_malformed_documents_name_the_file_and_key_in_one_line(old, new, key, problem):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_replace(VALID, old, new), "bad.toml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"bad.toml: {key}: "), message
    assert problem in message, message
    assert info.value.key == key and info.value.source == "bad.toml"
    assert isinstance(info.value, ValueError)


def test_invalid_toml_and_unreadable_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        parse_scenario('name = "x"\nspeed_kmh = = 3\n', "broken.toml")
    assert str(info.value).startswith("broken.toml: invalid TOML: ") and "\n" not in str(info.value)
    bad = tmp_path / "bad.toml"
    bad.write_text(_replace(VALID, 'height_m = 0.05\n', ''), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"bad\.toml: road\.left\[0\]\.height_m: missing$"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "absent.toml")


# --- manoeuvre: 180 degree turn (Table 6.1) ------------------------------------------------------------------

def _turn(direction: str = "left") -> Manoeuvre:
    scenario = resolve_scenario("turn-180")
    if direction != "left":
        scenario = parse_scenario(Path(scenario.source).read_text().replace('"left"', '"right"'))
    return Manoeuvre(scenario, SUV, SUV.wheelbase_m)


def test_turn_plateau_is_v2_over_r_and_heading_totals_180_degrees():
    m = _turn()
    s = m.scenario
    v, spec = s.speed_m_s, s.lateral
    dt = 1e-3
    t = np.arange(0.0, s.duration_s + dt / 2, dt)
    a_x, a_y, steer = m.sample_many(t).T
    assert np.all(a_x == 0.0)
    plateau = (t > spec.start_s + spec.transition_s + 0.01) & (t < m.lateral.end_s - spec.transition_s - 0.01)
    assert np.all(a_y[plateau] == pytest.approx(v * v / spec.radius_m, rel=1e-12))   # 6.25 m/s^2
    assert np.all(a_y >= 0.0) and a_y[t <= spec.start_s].max() == 0.0 and a_y[t >= m.lateral.end_s].max() == 0.0
    heading = np.sum(0.5 * (a_y[1:] + a_y[:-1]) * dt) / v        # ∫ a_y / v dt (a_y is piecewise linear)
    assert math.degrees(heading) == pytest.approx(180.0, abs=1e-6)
    # linear ramps in and out over transition_s
    mid_entry = spec.start_s + 0.5 * spec.transition_s
    assert m.lateral.a_y(mid_entry) == pytest.approx(0.5 * v * v / spec.radius_m)
    assert m.lateral.end_s == pytest.approx(spec.start_s + math.pi * spec.radius_m / v + spec.transition_s)
    # steer: kinematic + understeer road-wheel angle for the instantaneous curvature
    gain = SUV.wheelbase_m / v ** 2 + SUV.understeer_gradient_rad_s2_m
    np.testing.assert_allclose(steer, gain * a_y, rtol=1e-12, atol=0)


def test_right_turn_mirrors_left_turn():
    t = np.linspace(0, 20, 2001)
    np.testing.assert_array_equal(_turn("right").sample_many(t), -_turn("left").sample_many(t))


# --- manoeuvre: sine with dwell (section 6.5, FMVSS 126 S7.9) ----------------------------------------------------

def _prescribed(scenario):
    """The scenario with its lateral manoeuvre as prescribed a_y (the 7-DOF mode with the single-track stand-in)."""
    return dataclasses.replace(scenario, lateral=dataclasses.replace(scenario.lateral, drive="a_y"))


@pytest.fixture(scope="module")
def sine_dwell() -> Manoeuvre:
    return Manoeuvre(_prescribed(resolve_scenario("sine-dwell")), SUV, SUV.wheelbase_m)


def test_sine_dwell_steering_timing_follows_fmvss126(sine_dwell):
    lat = sine_dwell.lateral
    spec = sine_dwell.scenario.lateral
    t0, f, dwell, amp = spec.start_s, spec.frequency_hz, spec.dwell_s, lat.steer_amplitude_rad
    assert amp > 0.0                                             # "left": first lobe to the left
    t = np.arange(0.0, 6.0, 1e-4)
    steer = np.array([lat.steer(tk) for tk in t])
    assert np.all(steer[t <= t0] == 0.0) and np.all(steer[t >= t0 + 1 / f + dwell] == 0.0)
    # zero crossings: one sign change, half a period after the begin of steer
    sign = np.sign(steer)
    changes = t[1:][(sign[1:] * sign[:-1]) < 0]
    assert changes.size == 1 and changes[0] == pytest.approx(t0 + 0.5 / f, abs=2e-4)
    # peaks: +A at a quarter period, -A from the second peak (3/4 period) held for the dwell
    assert lat.steer(t0 + 0.25 / f) == pytest.approx(amp, rel=1e-12)
    held = (t >= t0 + 0.75 / f + 1e-9) & (t <= t0 + 0.75 / f + dwell - 1e-9)
    assert np.all(steer[held] == -amp)
    assert held.sum() * 1e-4 == pytest.approx(dwell, abs=2e-4)
    # then the last quarter cycle; end of steer at t0 + 1/f + dwell (= 2.93 s)
    assert lat.end_s == pytest.approx(t0 + 1 / f + dwell)
    assert lat.steer(t0 + 0.875 / f + dwell) == pytest.approx(-amp * math.sin(math.pi / 4), rel=1e-12)
    assert abs(lat.steer(lat.end_s - 1e-6)) < 1e-4 * amp
    assert np.max(np.abs(np.diff(steer))) < 2 * math.pi * f * amp * 1e-4 * 1.001   # continuous


def test_sine_dwell_amplitude_is_factor_times_the_03g_angle(sine_dwell):
    lat = sine_dwell.lateral
    v = sine_dwell.scenario.speed_m_s
    assert SUV.lateral_acceleration_gain(v) * lat.steer_03g_rad == pytest.approx(0.3 * STANDARD_GRAVITY)
    assert lat.steer_amplitude_rad == pytest.approx(6.5 * lat.steer_03g_rad, rel=1e-12)
    mirrored = SineDwell(start_s=1.0, direction="right", drive="a_y")
    m = Manoeuvre(Scenario("r", 80.0, 3.0, lateral=mirrored), SUV, SUV.wheelbase_m)
    assert m.lateral.steer_amplitude_rad == pytest.approx(-lat.steer_amplitude_rad)


def test_single_track_small_steps_match_the_linear_steady_state_gain():
    for v in (40 / 3.6, 80 / 3.6, 120 / 3.6):
        for delta in (1e-3, -2e-3):
            r = SUV.simulate(lambda t: delta, v, 6.0)
            a_ss = SUV.lateral_acceleration_gain(v) * delta
            assert r.a_y[-1] == pytest.approx(a_ss, rel=2e-3)
            assert r.yaw_rate[-1] == pytest.approx(a_ss / v, rel=2e-3)   # steady state: a_y = v r


def test_sine_dwell_a_y_is_bounded_by_mu_g_and_the_car_does_not_spin(sine_dwell):
    lat = sine_dwell.lateral
    response = lat.response
    assert np.max(np.abs(response.a_y)) < SUV.mu * STANDARD_GRAVITY
    assert np.max(np.abs(response.a_y)) > 0.6 * STANDARD_GRAVITY         # 6.5 A is near the limit
    spec = sine_dwell.scenario.lateral
    r1, r175 = fmvss126_yaw_ratios(response, start_s=spec.start_s, frequency_hz=spec.frequency_hz,
                                   dwell_s=spec.dwell_s)
    assert r1 <= 0.35 and r175 <= 0.20                                   # FMVSS 126 S5.2.1, S5.2.2
    assert abs(response.a_y[-1]) < 0.05
    # sampling interpolates the precomputed 1 ms table
    for k in (0, 1234, 2500, len(response.t) - 1):
        assert lat.a_y(float(response.t[k])) == pytest.approx(response.a_y[k], abs=1e-12)
    assert lat.a_y(100.0) == response.a_y[-1]


def test_limit_neutral_single_track_spins_and_stays_bounded():
    # With equal friction on both axles the stand-in is limit-neutral and spins at 6.5 A (see plant.manoeuvre).
    neutral = SingleTrack(**{**SUV.__dict__, "front_grip_ratio": 1.0})
    m = Manoeuvre(_prescribed(resolve_scenario("sine-dwell")), neutral, neutral.wheelbase_m)
    spec = m.scenario.lateral
    r1, _ = fmvss126_yaw_ratios(m.lateral.response, start_s=spec.start_s, frequency_hz=spec.frequency_hz,
                                dwell_s=spec.dwell_s)
    assert r1 > 0.35
    assert np.max(np.abs(m.lateral.response.a_y)) < neutral.mu * STANDARD_GRAVITY


def test_sine_dwell_steer_function_edges():
    kw = dict(start_s=0.0, amplitude_rad=1.0, frequency_hz=0.5, dwell_s=0.0)
    assert sine_dwell_steer(-1.0, **kw) == 0.0
    assert sine_dwell_steer(1.5, **kw) == pytest.approx(-1.0)
    assert sine_dwell_steer(2.0, **kw) == 0.0


# --- manoeuvre: plumbing --------------------------------------------------------------------------------------

def test_manoeuvre_outputs_and_longitudinal_step():
    s = parse_scenario(_replace(VALID, 'a_x_m_s2 = -1.5', 'a_x_m_s2 = -1.5\nstart_s = 0.5'))
    m = Manoeuvre(s, SUV, SUV.wheelbase_m)
    assert Manoeuvre.OUTPUTS == tuple(MANOEUVRE) == ("a_x", "a_y", "steer")
    assert m.sample(0.4) == (0.0, 0.0, 0.0)
    assert m.sample(0.5)[0] == -1.5
    assert m.sample_many([0.0, 2.0]).shape == (2, 3)
    flat = Manoeuvre(Scenario("f", 50.0, 1.0), SUV, SUV.wheelbase_m)
    assert all(flat.sample(t) == (0.0, 0.0, 0.0) for t in (0.0, 0.5, 2.0))


def test_manoeuvre_rejects_inconsistent_wheelbase_and_bad_parameters():
    with pytest.raises(ValueError, match="wheelbase"):
        Manoeuvre(Scenario("f", 50.0, 1.0), SUV, 2.5)
    with pytest.raises(ValueError, match="SingleTrack.mu"):
        SingleTrack(**{**SUV.__dict__, "mu": -0.1})
