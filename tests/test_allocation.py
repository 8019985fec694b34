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
