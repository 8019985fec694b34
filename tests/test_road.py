"""Road inputs (plant.road): tyre-enveloped profiles per track and the eight wheel signals."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant.road import RoadGenerator, RoadProfile, raw_profile
from plant.scenario import Road, RoadFeature, Scenario
from plant.scenarios import resolve_scenario
from plant.signals import ROAD_V, ROAD_Z

WHEELBASE = 2.98
L = 0.2  # default contact length


@pytest.fixture(scope="module")
def ramp() -> RoadGenerator:
    return RoadGenerator(resolve_scenario("ramp"), wheelbase_m=WHEELBASE)


@pytest.fixture(scope="module")
def bumps() -> RoadGenerator:
    return RoadGenerator(resolve_scenario("two-bumps"), wheelbase_m=WHEELBASE)


def _scenario(left=(), right=(), speed_kmh=30.0) -> Scenario:
    return Scenario("test", speed_kmh, 10.0, road=Road(tuple(left), tuple(right)))


# --- single sided ramp (Table 6.5) -------------------------------------------------------------------------------

def test_ramp_profile_rises_linearly_and_nearly_reaches_its_height(ramp):
    (feature,) = ramp.left.features
    x = np.linspace(feature.start_m - 1.0, feature.end_m + 1.0, 20001)
    z = ramp.left.height(x)
    # the symmetric kernel leaves straight stretches unchanged: on the ramp, away from its ends, z = raw
    straight = (x > feature.start_m + L) & (x < feature.end_m - L)
    np.testing.assert_allclose(z[straight], raw_profile(ramp.left.features, x[straight]), atol=1e-9)
    # ≈ 0.05 m just before the drop: the tyre bridges the edge, so the effective peak is slightly lower
    assert 0.95 * 0.05 * (1 - L / 3.0) < z.max() <= 0.05
    assert feature.end_m - L < x[np.argmax(z)] < feature.end_m


def test_ramp_drop_is_enveloped_within_one_contact_length(ramp):
    (feature,) = ramp.left.features
    x_drop, h = feature.end_m, feature.height_m
    before, half_before, half_after = ramp.left.height([x_drop - L, x_drop - L / 2, x_drop + L / 2])
    assert before == pytest.approx(h * (1 - L / feature.length_m), rel=1e-9)        # untouched at x_drop - L
    assert half_before - half_after > 0.7 * h                                       # most of it within L
    assert ramp.left.at(x_drop + L + 3e-3) == (0.0, 0.0)                            # all of it within ±L


def test_ramp_road_velocity_is_finite_continuous_and_about_h_v_over_l(ramp):
    v, h = ramp.speed_m_s, 0.05
    t = np.arange(0.0, 5.0, 1e-3)
    road = ramp.sample_many(t)
    v_fl = road[:, RoadGenerator.OUTPUTS.index("road_v_fl")]
    assert np.all(np.isfinite(road))
    peak = np.max(np.abs(v_fl))
    assert peak == pytest.approx(h * v / L, rel=0.10)                                # ≈ 2.1 m/s at 30 km/h
    assert t[np.argmax(np.abs(v_fl))] == pytest.approx(1.0, abs=L / v)               # the drop at t = 1.0 s
    # C¹ profile: d²z/dx² is bounded by the step (h / L²) plus the ramp's own kink (h / (l L)), so road_v
    # changes by at most that times v² dt per 1 ms step
    assert np.max(np.abs(np.diff(v_fl))) <= 1.01 * (h / L ** 2 + h / (3.0 * L)) * v * v * 1e-3
    # road_v is v dz/dx of the same profile that gives road_z
    z_fl = road[:, RoadGenerator.OUTPUTS.index("road_z_fl")]
    integrated = np.concatenate(([0.0], np.cumsum(0.5 * (v_fl[1:] + v_fl[:-1]) * 1e-3)))
    np.testing.assert_allclose(integrated, z_fl, atol=1e-5)
    # right track untouched (left side only)
    assert np.all(road[:, [1, 3, 5, 7]] == 0.0)


def test_rear_wheels_see_the_front_input_delayed_by_wheelbase_over_speed(ramp, bumps):
    for gen in (ramp, bumps):
        delay = WHEELBASE / gen.speed_m_s
        assert gen.delay_s == delay
        t = np.arange(0.0, 4.0, 1e-3)
        front = gen.sample_many(t)[:, [0, 1, 4, 5]]          # fl, fr: z, v
        rear = gen.sample_many(t + delay)[:, [2, 3, 6, 7]]   # rl, rr
        np.testing.assert_allclose(rear, front, rtol=0, atol=1e-12)
        for tk in (0.5, 1.0, 2.345):
            f, r = gen.sample(tk), gen.sample(tk + delay)
            assert r[2] == pytest.approx(f[0], abs=1e-12) and r[6] == pytest.approx(f[4], abs=1e-12)


def test_sample_matches_sample_many_and_signal_order(bumps):
    assert RoadGenerator.OUTPUTS == tuple(ROAD_Z + ROAD_V)
    t = np.linspace(0.0, 10.0, 997)
    many = bumps.sample_many(t)
    one = np.array([bumps.sample(float(tk)) for tk in t])
    assert one.shape == (t.size, 8)
    np.testing.assert_allclose(one, many, rtol=0, atol=1e-12)
    assert all(type(value) is float for value in bumps.sample(3.0))


# --- two bumps (Table 6.9) ---------------------------------------------------------------------------------------

def test_bump_peak_height_and_position(bumps):
    x = np.arange(0.0, 60.0, 1e-3)
    for profile, centre in ((bumps.left, 15.0), (bumps.right, 35.0)):
        z = profile.height(x)
        assert z.max() == pytest.approx(0.15, abs=1e-3)
        assert x[np.argmax(z)] == pytest.approx(centre, abs=0.01)
    # left bump first, then the right, then flat
    assert bumps.right.height(15.0) == 0.0 and bumps.left.height(35.0) == 0.0
    assert bumps.sample(45.0 / bumps.speed_m_s + (WHEELBASE + L + 0.01) / bumps.speed_m_s) == [0.0] * 8


def test_symmetric_features_give_identical_left_and_right():
    features = (RoadFeature("bump", 3.0, 0.1, 5.0), RoadFeature("ramp", 12.0, 0.05, 3.0))
    gen = RoadGenerator(_scenario(features, features), wheelbase_m=WHEELBASE)
    assert gen.right is gen.left
    t = np.arange(0.0, 3.0, 1e-3)
    road = gen.sample_many(t)
    np.testing.assert_array_equal(road[:, 0], road[:, 1])
    np.testing.assert_array_equal(road[:, 2], road[:, 3])
    np.testing.assert_array_equal(road[:, 4], road[:, 5])
    np.testing.assert_array_equal(road[:, 6], road[:, 7])
    # the same features listed in another order make the same road
    swapped = RoadGenerator(_scenario(features, features[::-1]), wheelbase_m=WHEELBASE)
    np.testing.assert_allclose(swapped.sample_many(t)[:, 1], road[:, 0], atol=1e-12)


# --- profile properties ----------------------------------------------------------------------------------------

def test_zero_exactly_outside_the_features_reach():
    profile = RoadProfile([RoadFeature("bump", 4.0, 0.1, 2.0), RoadFeature("ramp", 10.0, 0.05, 3.0)])
    # exactly zero more than L + 2 dx before the first feature and L + 3 dx after the last (dx = 1 mm)
    for x in (-100.0, 0.0, 4.0 - L - 2e-3, 13.0 + L + 3e-3, 50.0, 1e6):
        assert profile.at(x) == (0.0, 0.0)
    assert np.all(profile.height(np.linspace(-5.0, 4.0 - L - 2e-3, 1000)) == 0.0)
    assert np.all(profile.height(np.linspace(13.0 + L + 3e-3, 30.0, 1000)) == 0.0)


def test_step_stays_up_with_finite_road_velocity():
    h, v = 0.03, 20.0
    gen = RoadGenerator(_scenario([RoadFeature("step", 10.0, h)], speed_kmh=v * 3.6), wheelbase_m=WHEELBASE)
    assert gen.left.at(10.0 + L + 3e-3) == (h, 0.0) and gen.left.at(1e4) == (h, 0.0)
    assert gen.left.height(10.0) == pytest.approx(h / 2, abs=1e-9)                 # symmetric about the step
    t = np.arange(0.0, 1.0, 1e-4)
    road_v = gen.sample_many(t)[:, 4]
    assert np.max(road_v) == pytest.approx(h * v / L, rel=0.01)                      # peak slope h / L
    assert np.all(road_v >= 0.0)


def test_overlapping_features_add_and_contact_length_scales_the_road_velocity():
    step, bump = RoadFeature("step", 5.0, 0.02), RoadFeature("bump", 4.0, 0.1, 4.0)
    both = RoadProfile([step, bump])
    x = np.linspace(0.0, 12.0, 5001)
    np.testing.assert_allclose(both.height(x), RoadProfile([step]).height(x) + RoadProfile([bump]).height(x),
                               atol=1e-12)
    short, long_ = RoadProfile([step], contact_length_m=0.1), RoadProfile([step], contact_length_m=0.4)
    assert short.slope(x).max() == pytest.approx(4.0 * long_.slope(x).max(), rel=0.02)


def test_flat_road_and_argument_checks():
    gen = RoadGenerator(_scenario(), wheelbase_m=WHEELBASE)
    assert gen.sample(1.0) == [0.0] * 8
    assert np.all(gen.sample_many([0.0, 1.0]) == 0.0)
    with pytest.raises(ValueError, match="wheelbase_m"):
        RoadGenerator(_scenario(), wheelbase_m=0.0)
    with pytest.raises(ValueError, match="contact_length_m"):
        RoadProfile([], contact_length_m=-0.2)


@settings(max_examples=25, deadline=None)
@given(start=st.floats(0.0, 20.0), length=st.floats(0.05, 10.0), height=st.floats(-0.2, 0.2),
       kind=st.sampled_from(["ramp", "bump"]))
def test_enveloped_profile_stays_within_the_raw_range_and_is_flat_outside(start, length, height, kind):
    profile = RoadProfile([RoadFeature(kind, start, height, length)])
    x = np.linspace(start - 1.0, start + length + 1.0, 4001)
    z = profile.height(x)
    lo, hi = min(0.0, height), max(0.0, height)
    assert np.all(z >= lo - 1e-12) and np.all(z <= hi + 1e-12)
    assert np.all(z[x <= start - L - 2e-3] == 0.0) and np.all(z[x >= start + length + L + 3e-3] == 0.0)
    assert np.all(np.abs(profile.slope(x)) <= abs(height) / L + abs(height) / length * 4 + 1e-9)


# --- ISO 8608 random roads ---------------------------------------------------------------------------------------

from scipy.signal import csd, welch  # noqa: E402

from plant.road import _iso8608_tracks, grid_step, iso8608_tracks  # noqa: E402
from plant.scenario import ISO8608_CLASSES, ISO8608_GD_N0, RandomRoad  # noqa: E402

ISO_SCENARIOS = ("iso8608-a-100", "iso8608-b-80", "iso8608-c-60", "iso8608-d-40", "iso8608-e-20")
COARSE = 0.01          # 1 cm grid for the long statistical profiles (the band ends at 10 cycles/m: no aliasing)
OCTAVES = 0.02 * 2.0 ** np.arange(9)   # 0.02 .. 5.12 .. 10.24 cycles/m: 8 octaves inside the default band


def _octave_ratios(n, measured, expected):
    """Log-average (geometric mean) of measured / expected PSD in each octave of OCTAVES."""
    ratios = []
    for lo, hi in zip(OCTAVES[:-1], OCTAVES[1:]):
        band = (n >= lo) & (n < min(hi, 10.0))
        ratios.append(float(np.exp(np.mean(np.log(measured[band] / expected[band])))))
    return np.array(ratios)


@pytest.mark.parametrize("road_class", ISO8608_CLASSES)
def test_iso8608_psd_matches_the_class_in_every_octave_of_the_band(road_class):
    # Welch over a 4 km profile, averaged over three seeds: within ±10 % of G_d(n) on the log-average per octave
    # (measured: within ±5.8 % for every class, the same seeds giving the same relative spectrum), on both tracks.
    for track in (0, 1):
        estimates = []
        for seed in (11, 12, 13):
            spec = RandomRoad(road_class=road_class, seed=seed, length_m=4000.0)
            z = iso8608_tracks(spec, COARSE)[track]
            n, psd = welch(z, fs=1.0 / COARSE, nperseg=2 ** 15)      # 0.003 cycles/m resolution
            estimates.append(psd)
        n, measured = n[1:], np.mean(estimates, axis=0)[1:]                 # n > 0
        ratios = _octave_ratios(n, measured, spec.psd(n))
        assert np.all((ratios > 0.9) & (ratios < 1.1)), (road_class, track, ratios)
    # and the variance is ∫ G_d dn over the band: G_d(n0) n0² (1/n_min - 1/n_max)
    expected_var = spec.gd_n0 * 0.1 ** 2 * (1 / 0.01 - 1 / 10.0)
    assert np.var(z) == pytest.approx(expected_var, rel=0.05)  # measured 1.026 times it


def test_iso8608_classes_double_the_rms_and_quadruple_the_psd():
    assert ISO8608_GD_N0 == {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6}
    profiles = [iso8608_tracks(RandomRoad(road_class=c, seed=7, length_m=1000.0), COARSE)[0]
                for c in ISO8608_CLASSES]
    for lower, upper in zip(profiles[:-1], profiles[1:]):
        # same seed: the same phases, amplitudes ×2 (PSD ×4), so the profile itself doubles
        np.testing.assert_allclose(upper, 2.0 * lower, rtol=1e-12, atol=1e-15)
        assert np.std(upper) == pytest.approx(2.0 * np.std(lower), rel=1e-12)
        n, p_low = welch(lower, fs=1 / COARSE, nperseg=2 ** 14)
        _, p_up = welch(upper, fs=1 / COARSE, nperseg=2 ** 14)
        band = (n > 0.01) & (n < 10.0)
        np.testing.assert_allclose(p_up[band] / p_low[band], 4.0, rtol=1e-9)
    # class C, the classic "average road": ~16 mm RMS over the default band
    assert 0.012 < np.std(profiles[2]) < 0.020


def test_iso8608_same_seed_identical_different_seed_different():
    spec = RandomRoad(road_class="C", seed=42, length_m=200.0)
    first = [a.copy() for a in iso8608_tracks(spec)]
    _iso8608_tracks.cache_clear()                          # generate afresh, not from the cache
    again = iso8608_tracks(spec)
    for a, b in zip(first, again):
        assert a.tobytes() == b.tobytes()                   # bit-identical
    other = iso8608_tracks(RandomRoad(road_class="C", seed=43, length_m=200.0))
    assert not np.allclose(other[0], first[0]) and not np.allclose(other[1], first[1])
    # the whole chain: the same file twice gives the same eight signals bit for bit
    t = np.arange(0.0, 10.0, 1e-3)
    runs = []
    for _ in range(2):
        _iso8608_tracks.cache_clear()
        runs.append(RoadGenerator(resolve_scenario("iso8608-c-60"), wheelbase_m=WHEELBASE).sample_many(t))
    assert runs[0].tobytes() == runs[1].tobytes()
    # a shorter road with the same seed is a prefix of the same realisation (same FFT period below 1 km)
    short = iso8608_tracks(RandomRoad(road_class="C", seed=42, length_m=200.0, fade_m=0.0))
    longer = iso8608_tracks(RandomRoad(road_class="C", seed=42, length_m=500.0, fade_m=0.0))
    np.testing.assert_array_equal(short[0], longer[0][:short[0].size])


def test_iso8608_left_and_right_differ_with_the_same_rms_and_the_documented_coherence():
    spec = RandomRoad(road_class="D", seed=5, length_m=4000.0)
    left, right = iso8608_tracks(spec, COARSE)
    assert not np.allclose(left, right)
    assert np.std(right) == pytest.approx(np.std(left), rel=0.05)
    fs = 1.0 / COARSE
    n, p_ll = welch(left, fs=fs, nperseg=2 ** 14)
    _, p_rr = welch(right, fs=fs, nperseg=2 ** 14)
    _, p_lr = csd(left, right, fs=fs, nperseg=2 ** 14)
    coherence = p_lr.real / np.sqrt(p_ll * p_rr)
    model = np.sinc(np.minimum(1.0, n / spec.coherence_cutoff_cycles_per_m))   # E[cos delta] = sinc(s)
    for lo, hi in ((0.02, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 2.0), (2.0, 8.0)):
        band = (n >= lo) & (n < hi)
        assert np.mean(coherence[band]) == pytest.approx(np.mean(model[band]), abs=0.1), (lo, hi)
    assert np.mean(coherence[(n >= 0.02) & (n < 0.1)]) > 0.9      # long waves: nearly the same on both tracks
    # coherence_cutoff 0: independent tracks at every wavelength
    left0, right0 = iso8608_tracks(RandomRoad(road_class="D", seed=5, length_m=4000.0,
                                              coherence_cutoff_cycles_per_m=0.0), COARSE)
    _, p_lr0 = csd(left0, right0, fs=fs, nperseg=2 ** 14)
    band = (n >= 0.02) & (n < 8.0)
    assert abs(np.mean(p_lr0.real[band] / p_ll[band])) < 0.1
    np.testing.assert_array_equal(left0, left)                  # the left track does not depend on the coherence


def test_iso8608_enveloped_profile_has_the_class_psd_times_the_filter_gain():
    # the double contact-patch mean has the gain sinc²(n L): the filtered PSD is G_d(n) sinc⁴(n L)
    spec = RandomRoad(road_class="B", seed=3, length_m=1000.0)
    profile = RoadProfile((), random=spec)
    x = np.arange(spec.start_m + 10.0, spec.end_m - 10.0, 0.005)
    n, psd = welch(profile.height(x), fs=200.0, nperseg=2 ** 14)
    n, psd = n[1:], psd[1:]
    band = (n >= 0.02) & (n < 2.0)
    expected = spec.psd(n) * np.sinc(n * L) ** 4
    ratios = psd[band] / expected[band]
    assert 0.7 < np.exp(np.mean(np.log(ratios))) < 1.3
    # the raw profile is the generated one; the filter leaves long waves alone
    z_raw = iso8608_tracks(spec, grid_step())[0]
    grid = spec.start_m + grid_step() * np.arange(z_raw.size)
    np.testing.assert_array_equal(profile.raw(grid[::1000]), z_raw[::1000])
    assert np.std(profile.height(x)) == pytest.approx(np.std(z_raw), rel=0.05)


@pytest.mark.parametrize("name", ISO_SCENARIOS)
def test_iso8608_scenarios_start_at_zero_and_road_velocity_is_v_dz_dx(name):
    gen = RoadGenerator(resolve_scenario(name), wheelbase_m=WHEELBASE)
    spec = gen.left.random
    assert gen.right is not gen.left and gen.right.random == spec
    # flat, exactly, until one contact length before the random road starts: the run starts at equilibrium
    assert gen.sample(0.0) == [0.0] * 8
    assert np.all(gen.left.height(np.linspace(-WHEELBASE, spec.start_m - L - 2e-3, 500)) == 0.0)
    t = np.arange(0.0, 10.0, 1e-3)
    road = gen.sample_many(t)
    assert np.all(np.isfinite(road))
    z, v = road[:, :4], road[:, 4:]
    assert not np.allclose(z[:, 0], z[:, 1])                       # left and right tracks differ
    # road_v is v dz/dx of the same profile: integrating it gives back road_z
    integrated = np.concatenate((np.zeros((1, 4)), np.cumsum(0.5 * (v[1:] + v[:-1]) * 1e-3, axis=0)))
    np.testing.assert_allclose(integrated, z, atol=2e-4 * max(1.0, np.max(np.abs(z)) / 0.01))
    # and equals v times the slope of the profile
    np.testing.assert_allclose(v[:, 0], gen.speed_m_s * gen.left.slope(gen.speed_m_s * t), atol=1e-12)
    # the rear wheels see the front input wheelbase / v later
    delay = WHEELBASE / gen.speed_m_s
    ahead = gen.sample_many(t[t < 5.0] + delay)
    np.testing.assert_allclose(ahead[:, [2, 3, 6, 7]], road[t < 5.0][:, [0, 1, 4, 5]], rtol=0, atol=1e-12)
    # sample() agrees with sample_many()
    for k in (1234, 5678, 9999):
        assert gen.sample(float(t[k])) == pytest.approx(list(road[k]), abs=1e-12)


def test_iso8608_default_start_is_nearly_zero_and_fade_ends_at_zero():
    spec = RandomRoad(road_class="E", seed=1, length_m=50.0)            # start_m = 0, fade_m = 5
    left, right = iso8608_tracks(spec)
    assert left[0] == right[0] == 0.0 and left[-1] == right[-1] == 0.0
    profile = RoadProfile((), random=spec)
    z0, s0 = profile.at(0.0)
    # the raised cosine is ~(pi u / 2 fade)² near the start: at x = 0 the filtered road is a tiny fraction of it
    assert abs(z0) < 1e-3 * np.max(np.abs(left)) and abs(s0) < 1e-3
    assert profile.at(-L - 2e-3) == (0.0, 0.0)
    assert profile.at(50.0 + L + 3e-3) == (0.0, 0.0)
    # a random road combines with features (heights add)
    bump = RoadFeature("bump", 10.0, 0.1, 4.0)
    both = RoadProfile([bump], random=spec)
    x = np.linspace(0.0, 30.0, 3001)
    np.testing.assert_allclose(both.height(x), profile.height(x) + RoadProfile([bump]).height(x), atol=1e-12)
    with pytest.raises(ValueError, match="track"):
        RoadProfile((), random=spec, track="middle")
    with pytest.raises(ValueError, match="Nyquist"):
        iso8608_tracks(spec, dx_m=0.1)
