"""Control allocation CA1/CA2 (thesis 5.3): property-based tests with hypothesis."""
from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.allocation import (
    DEFAULT_EPS,
    allocate,
    allocation_residual,
    ca1_damping,
    ca2_arb_forces,
)

C_MIN, C_MAX, F_MAX = 500.0, 5000.0, 3095.0
force = st.floats(-2e4, 2e4, allow_nan=False)
velocity = st.floats(-3.0, 3.0, allow_nan=False)
coefficient = st.floats(C_MIN, C_MAX)
corners = st.lists
arb = st.floats(-1e4, 1e4, allow_nan=False)


@given(force, velocity)
def test_ca1_is_within_bounds(f, v):
    c = ca1_damping(f, v, C_MIN, C_MAX)
    assert C_MIN <= c <= C_MAX


@given(force, st.floats(0.01, 3.0), st.booleans())
def test_ca1_is_the_constrained_least_squares_optimum_away_from_zero_velocity(f, speed, negative):
    v = -speed if negative else speed
    c = ca1_damping(f, v, C_MIN, C_MAX)
    best = min(C_MAX, max(C_MIN, f / v))  # exact solution of (5.6) for v != 0
    # the regularisation moves the unclipped minimiser by eps/(v^2+eps) * (c0 - F/v); clipping is non-expansive
    c0 = 0.5 * (C_MIN + C_MAX)
    bound = DEFAULT_EPS / (v * v + DEFAULT_EPS) * abs(c0 - f / v)
    assert abs(c - best) <= bound + 1e-9 * C_MAX
    # no coefficient in the box delivers the force better (grid check), up to that regularisation error
    err = abs(f - c * v)
    for k in range(51):
        cand = C_MIN + (C_MAX - C_MIN) * k / 50
        assert err <= abs(f - cand * v) + bound * abs(v) + 1e-9 * (1 + abs(f))


@given(force)
def test_ca1_is_well_defined_at_zero_velocity(f):
    assert ca1_damping(f, 0.0, C_MIN, C_MAX) == 0.5 * (C_MIN + C_MAX)
    assert C_MIN <= ca1_damping(f, 1e-12, C_MIN, C_MAX) <= C_MAX


@given(st.lists(force, min_size=4, max_size=4), st.lists(coefficient, min_size=4, max_size=4),
       st.lists(velocity, min_size=4, max_size=4))
def test_ca2_within_limits(fd, c, v):
    f, r = ca2_arb_forces(fd, c, v, F_MAX)
    assert -F_MAX <= f <= F_MAX and -F_MAX <= r <= F_MAX


@settings(max_examples=300)
@given(st.lists(force, min_size=4, max_size=4), st.lists(arb, min_size=2, max_size=2),
       st.lists(velocity, min_size=4, max_size=4))
def test_ca2_never_increases_the_residual_of_ca1(damper_force, arb_request, v):
    """CA1 alone keeps the (saturated) ARB request; CA2's optimum over the box is never worse."""
    ca1_only = allocate(damper_force, arb_request, v, C_MIN, C_MAX, F_MAX, reallocate=False)
    both = allocate(damper_force, arb_request, v, C_MIN, C_MAX, F_MAX, reallocate=True)
    side = (1.0, -1.0, 1.0, -1.0)
    total = [damper_force[p] + side[p] * arb_request[p // 2] for p in range(4)]
    assert ca1_only[:4] == both[:4]
    r1 = allocation_residual(total, ca1_only[:4], v, ca1_only[4:])
    r2 = allocation_residual(total, both[:4], v, both[4:])
    assert r2 <= r1 * (1 + 1e-12) + 1e-9
    assert all(C_MIN <= c <= C_MAX for c in both[:4]) and all(abs(a) <= F_MAX for a in both[4:])


@given(st.lists(force, min_size=4, max_size=4), st.lists(coefficient, min_size=4, max_size=4),
       st.lists(velocity, min_size=4, max_size=4))
def test_ca2_is_optimal_over_the_box(fd, c, v):
    f, r = ca2_arb_forces(fd, c, v, F_MAX)
    best = allocation_residual(fd, c, v, (f, r))
    # the residual is convex in (f, r): probe near and far, and every corner of the box
    steps = (-2 * F_MAX, -500.0, -50.0, -1.0, 0.0, 1.0, 50.0, 500.0, 2 * F_MAX)
    for df in steps:
        for dr in steps:
            cand = (min(F_MAX, max(-F_MAX, f + df)), min(F_MAX, max(-F_MAX, r + dr)))
            assert best <= allocation_residual(fd, c, v, cand) + 1e-6


def test_semi_active_request_passes_through_unchanged():
    """A request the dampers can deliver (dissipative, in range) needs no ARB help."""
    v = [0.2, -0.1, 0.3, -0.4]
    c = [1000.0, 2000.0, 3000.0, 4000.0]
    fd = [ci * vi for ci, vi in zip(c, v)]
    out = allocate(fd, [0.0, 0.0], v, C_MIN, C_MAX, F_MAX)
    assert all(math.isclose(a, b, rel_tol=1e-4) for a, b in zip(out[:4], c))
    assert abs(out[4]) < 0.05 and abs(out[5]) < 0.05  # only the O(eps) regularisation error of CA1 is left


def test_active_request_is_moved_to_the_arb():
    """An active damper request (force against the velocity) on one side is taken over by the bar."""
    v = [0.2, 0.2, 0.0, 0.0]
    fd = [-600.0, 600.0, 0.0, 0.0]  # wants to push the left corner apart and pull the right one together
    out = allocate(fd, [0.0, 0.0], v, C_MIN, C_MAX, F_MAX)
    assert out[0] == C_MIN  # CA1 delivers as little of the wrong-signed force as it can
    assert out[4] < -100.0  # CA2: negative front ARB force pushes left up, pulls right down


# --- the semi-active allocation in a design metric ("qp", issue 11) ------------------------------------------
import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from controllers.allocation import BoxQp, damper_force_box, qp_damping  # noqa: E402


def _spd(seed: int, n: int, diagonal: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    m = a @ a.T + 10 ** rng.uniform(-4, 0) * np.eye(n)
    return np.diag(np.diag(m)) if diagonal else m


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 10 ** 6), st.sampled_from([4, 6]), st.booleans(),
       st.lists(st.floats(-3, 3), min_size=6, max_size=6), st.lists(st.floats(-1, 1), min_size=6, max_size=6),
       st.lists(st.floats(0, 2), min_size=6, max_size=6))
def test_box_qp_is_the_optimum_inside_the_box(seed, n, diagonal, t, lo, width):
    M = _spd(seed, n, diagonal)
    t, lo = np.array(t[:n]), np.array(lo[:n])
    hi = lo + np.array(width[:n])
    x = np.array(BoxQp(M).solve(t, lo, hi))
    assert np.all(x >= lo) and np.all(x <= hi)
    ref = minimize(lambda z: (z - t) @ M @ (z - t), np.clip(t, lo, hi), jac=lambda z: 2 * M @ (z - t),
                   bounds=list(zip(lo, hi)), method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12})
    f, fr = (x - t) @ M @ (x - t), (ref.x - t) @ M @ (ref.x - t)
    assert f <= fr + 1e-9 * (1 + fr)
    if diagonal:  # a diagonal metric: the clipped target is the optimum (CA1)
        np.testing.assert_allclose(x, np.clip(t, lo, hi), atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 10 ** 6), st.lists(force, min_size=4, max_size=4), st.lists(velocity, min_size=4, max_size=4))
def test_qp_commands_respect_the_semi_active_constraint(seed, f, v):
    """Every command is a coefficient in [c_min, c_max]; its force c v lies in the semi-active set (5.1)."""
    c = qp_damping(f, v, _spd(seed, 4) * 1e-6, C_MIN, C_MAX)
    for cp, vp in zip(c, v):
        assert C_MIN <= cp <= C_MAX
        lo, hi = damper_force_box(vp, C_MIN, C_MAX)
        assert lo - 1e-9 <= cp * vp <= hi + 1e-9
        assert cp * vp * vp >= 0.0  # dissipative: F v >= 0


@given(st.lists(force, min_size=4, max_size=4), st.lists(velocity, min_size=4, max_size=4))
def test_qp_with_a_diagonal_metric_is_ca1(f, v):
    """Up to CA1's regularisation error near zdef' = 0 (the bound of the CA1 test above)."""
    c = qp_damping(f, v, np.diag([1.0, 2.0, 3.0, 4.0]), C_MIN, C_MAX)
    c0 = 0.5 * (C_MIN + C_MAX)
    for cp, fp, vp in zip(c, f, v):
        ca1 = ca1_damping(fp, vp, C_MIN, C_MAX)
        bound = DEFAULT_EPS / (vp * vp + DEFAULT_EPS) * (abs(c0) + abs(fp / vp) if vp else C_MAX)
        assert abs(cp - ca1) <= bound + 1e-9 * C_MAX


def test_qp_uses_the_other_dampers_for_what_one_cannot_deliver():
    """With a metric that couples the corners (body accelerations), an undeliverable request at one corner is
    made up by the others; CA1 (identity metric) leaves them alone."""
    # heave-only metric: all four forces act on one body acceleration, plus a small diagonal
    M = np.ones((4, 4)) + 1e-3 * np.eye(4)
    v = [0.3, 0.3, 0.3, 0.3]
    f = [-500.0, 825.0, 825.0, 825.0]  # corner fl asks for an active force
    c = qp_damping(f, v, M, C_MIN, C_MAX)
    c1 = [ca1_damping(fp, vp, C_MIN, C_MAX) for fp, vp in zip(f, v)]
    assert c[0] == C_MIN == c1[0]
    assert sum(cp * vp for cp, vp in zip(c, v)) < sum(cp * vp for cp, vp in zip(c1, v))  # closer to sum f
    assert all(cp < c1p for cp, c1p in zip(c[1:], c1[1:]))


from controllers.allocation import ArbRateLimit  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=1, max_size=40))
def test_arb_rate_limit_keeps_every_step_within_the_rate(requests):
    """Each command moves at most rate_max T from the last; a request within reach passes unchanged."""
    limit = ArbRateLimit(20000.0, 1e-3)
    prev = [0.0, 0.0]
    for f, r in requests:
        out = limit(f, r)
        for req, got, last in zip((f, r), out, prev):
            assert abs(got - last) <= 20.0 * (1.0 + 1e-12)
            if last - 20.0 <= req <= last + 20.0:
                assert got == req
            else:
                assert got == last + math.copysign(20.0, req - last)  # as close to the request as the rate allows
        prev = out
    limit.reset()
    assert limit(100.0, -100.0) == [20.0, -20.0]
