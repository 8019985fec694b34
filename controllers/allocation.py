"""Control allocation (thesis 5.3): requested forces -> semi-active damping coefficients and ARB forces.

CA1 (5.6) turns the force a linear controller requests from each damper into a damping coefficient,
min_c |F_des - c zdef'|^2 s.t. c_min <= c <= c_max.  At zdef' = 0 every c gives the same force and (5.6) has no
unique solution; we regularise towards the nominal coefficient c^0 (5.5),

    c = argmin |F_des - c v|^2 + eps (c - c^0)^2 = (F_des v + eps c^0) / (v^2 + eps),  clipped to [c_min, c_max],

which equals the saturated F_des / v as soon as v^2 >> eps (eps = (1 mm/s)^2 by default) and is continuous in v.
A one-dimensional convex quadratic over an interval is minimised by clipping its unconstrained minimiser, so the
clipped value is the exact constrained optimum of the regularised problem.

CA2 reallocates the force the dampers cannot deliver to the two ARBs (the box-constrained least squares after
(5.7)).  The problem separates by axle: with residuals r_l = F_des,l - c_l v_l and r_r = F_des,r - c_r v_r of the
left and right corner (F_des including the ARB request, (5.7)), min_F (r_l - F)^2 + (r_r + F)^2 over
|F| <= F_max is solved exactly by F = clip((r_l - r_r)/2, -F_max, F_max).
"""
from __future__ import annotations

from typing import Sequence

DEFAULT_EPS = 1e-6  # (m/s)^2: CA1 regularisation, (1 mm/s)^2


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class ArbRateLimit:
    """The ARB command moved at most ``rate_max`` T per sample from the previous command.

    The vehicle's ARB actuator slews at most ``arb.force_rate_max`` (plant/vehicle.toml, 20 kN/s at the wheel); a
    command that moves faster asks for a force trajectory the actuator cannot follow (a command-rate violation in
    :func:`cosim.study.metrics.command_violations`).  Every law that commands the ARBs passes its commands through
    this limit before its actuator models see them, so its commands are feasible and its models stay true.
    The C laws use ``limit_arb_rate`` of ``fmus.native.codegen.c_text`` with the same operations.

    Parameters
    ----------
    rate_max
        ARB force rate limit at the wheel [N/s].
    sample_time
        Controller sample time T [s].
    """

    def __init__(self, rate_max: float, sample_time: float) -> None:
        self.max_step = rate_max * sample_time
        self.previous = [0.0, 0.0]

    def reset(self) -> None:
        """The previous command back to zero (the ARB actuators start unloaded)."""
        self.previous = [0.0, 0.0]

    def __call__(self, front: float, rear: float) -> list[float]:
        """The limited (front, rear) commands; they become the previous commands."""
        s, p = self.max_step, self.previous
        out = [_clip(float(front), p[0] - s, p[0] + s), _clip(float(rear), p[1] - s, p[1] + s)]
        self.previous = out
        return out


def ca1_damping(force_desired: float, defl_rate: float, c_min: float, c_max: float, *,
                c_nominal: float | None = None, eps: float = DEFAULT_EPS) -> float:
    """CA1 (5.6): damping coefficient that best delivers ``force_desired`` at ``defl_rate``.

    Parameters
    ----------
    force_desired
        Requested damper force F_des [N] (positive pulls body and wheel together, like c zdef').
    defl_rate
        Suspension deflection velocity zdef' [m/s].
    c_min, c_max
        Coefficient limits [N s/m] (5.3).
    c_nominal
        Coefficient chosen where zdef' = 0; default (c_min + c_max)/2 (5.5).
    eps
        Regularisation [(m/s)^2].

    Returns
    -------
    float
        c in [c_min, c_max].
    """
    c0 = 0.5 * (c_min + c_max) if c_nominal is None else c_nominal
    c = (force_desired * defl_rate + eps * c0) / (defl_rate * defl_rate + eps)
    return _clip(c, c_min, c_max)


def ca2_arb_forces(force_desired: Sequence[float], damping: Sequence[float], defl_rate: Sequence[float],
                   force_max: float) -> tuple[float, float]:
    """CA2: ARB forces (front, rear) that best make up for what the dampers cannot deliver.

    Parameters
    ----------
    force_desired
        Requested total suspension force per corner (fl, fr, rl, rr) [N]: damper request plus the
        corner's share of the ARB request, +F_arb left and -F_arb right (5.7).
    damping
        Coefficients chosen by CA1 (fl, fr, rl, rr) [N s/m].
    defl_rate
        Deflection velocities (fl, fr, rl, rr) [m/s].
    force_max
        ARB force limit at the wheel [N].

    Returns
    -------
    (float, float)
        Front and rear ARB force within [-force_max, force_max].
    """
    out = []
    for left, right in ((0, 1), (2, 3)):
        r_l = force_desired[left] - damping[left] * defl_rate[left]
        r_r = force_desired[right] - damping[right] * defl_rate[right]
        out.append(_clip(0.5 * (r_l - r_r), -force_max, force_max))
    return out[0], out[1]


def allocation_residual(force_desired: Sequence[float], damping: Sequence[float], defl_rate: Sequence[float],
                        arb: Sequence[float]) -> float:
    """Squared force error sum_p (F_des,p - (c_p v_p + s_p F_arb,axle))^2 of an allocation (CA2's objective)."""
    side = (1.0, -1.0, 1.0, -1.0)
    return sum((force_desired[p] - (damping[p] * defl_rate[p] + side[p] * arb[p // 2])) ** 2 for p in range(4))


def allocate(damper_force: Sequence[float], arb_force: Sequence[float], defl_rate: Sequence[float],
             c_min: float, c_max: float, arb_force_max: float, *, reallocate: bool = True,
             c_nominal: float | None = None, eps: float = DEFAULT_EPS) -> list[float]:
    """CA1 then (optionally) CA2: controller forces -> commands [c x 4, F_arb,f, F_arb,r].

    Parameters
    ----------
    damper_force
        Damper forces the controller requests (fl, fr, rl, rr) [N].
    arb_force
        ARB forces the controller requests (front, rear) [N].
    defl_rate
        Measured deflection velocities [m/s].
    c_min, c_max, arb_force_max
        Actuator limits.
    reallocate
        Apply CA2 (LQR + CA of the thesis, Fig. 5.3); False keeps the saturated ARB request (H-inf + CA, Fig. 5.4).
    c_nominal, eps
        See :func:`ca1_damping`.

    Returns
    -------
    list[float]
        Commands in the order of :data:`plant.signals.COMMANDS`.
    """
    c = [ca1_damping(damper_force[p], defl_rate[p], c_min, c_max, c_nominal=c_nominal, eps=eps) for p in range(4)]
    if reallocate:
        side = (1.0, -1.0, 1.0, -1.0)
        total = [damper_force[p] + side[p] * arb_force[p // 2] for p in range(4)]  # (5.7)
        f, r = ca2_arb_forces(total, c, defl_rate, arb_force_max)
    else:
        f, r = (_clip(arb_force[0], -arb_force_max, arb_force_max), _clip(arb_force[1], -arb_force_max, arb_force_max))
    return c + [f, r]


# ---------------------------------------------------------------------------------------------------------
# Semi-active allocation in a design metric ("qp"): issue 11
# ---------------------------------------------------------------------------------------------------------
#: allocation variants a design may choose (weights / design input ``"allocation"``)
ALLOCATIONS = ("thesis", "qp", "qp-joint")


def damper_force_box(defl_rate: float, c_min: float, c_max: float) -> tuple[float, float]:
    """The forces a semi-active damper can deliver at ``defl_rate``: [c_min v, c_max v] sorted (5.1)."""
    a, b = c_min * defl_rate, c_max * defl_rate
    return (a, b) if a <= b else (b, a)


def _principal_inverses(M: Sequence[Sequence[float]]) -> list[list[list[float]] | None]:
    """Inverses of every principal submatrix M[F, F], indexed by the bit mask of F (None for the empty set)."""
    import numpy as np

    n = len(M)
    Ma = np.asarray(M, dtype=float)
    out: list = [None] * (1 << n)
    for mask in range(1, 1 << n):
        idx = [i for i in range(n) if mask >> i & 1]
        out[mask] = np.linalg.inv(Ma[np.ix_(idx, idx)]).tolist()
    return out


class BoxQp:
    """min_x (x - t)^T M (x - t)  s.t.  lo <= x <= hi, for a fixed small symmetric positive definite M.

    Primal active-set method (Nocedal & Wright 2006, Alg. 16.3) started from the clipped target: every iterate
    is feasible, so even the iteration cap returns a point inside the box.  The equality-constrained steps use
    the inverses of the principal submatrices of M, computed once (2^n - 1 of them; n = 4 dampers: 15).  With a
    diagonal M the clipped target is the optimum (no iteration).  A variable whose interval is a point (a
    damper at zdef' = 0) stays fixed.
    """

    def __init__(self, M: Sequence[Sequence[float]], max_iter: int = 32) -> None:
        self.n = len(M)
        self.M = [[float(v) for v in row] for row in M]
        self.inverses = _principal_inverses(self.M)
        self.max_iter = max_iter

    def solve(self, target: Sequence[float], lo: Sequence[float], hi: Sequence[float]) -> list[float]:
        """The minimiser (inside [lo, hi] exactly)."""
        n, M = self.n, self.M
        t = [float(v) for v in target]
        x = [_clip(t[i], lo[i], hi[i]) for i in range(n)]
        fixed_point = [hi[i] - lo[i] <= 0.0 for i in range(n)]
        work = [fixed_point[i] or x[i] != t[i] for i in range(n)]  # working set: held at a bound
        tol = 1e-12 * (1.0 + max(abs(v) for v in t))
        for _ in range(self.max_iter):
            free = [i for i in range(n) if not work[i]]
            d = []
            if free:
                # minimiser over the free variables with the working set held:
                # x_F = t_F - M_FF^-1 M_FW (x_W - t_W)
                mask = 0
                for i in free:
                    mask |= 1 << i
                inv = self.inverses[mask]
                r = [sum(M[i][j] * (x[j] - t[j]) for j in range(n) if work[j]) for i in free]
                d = [t[i] - sum(inv[k][q] * r[q] for q in range(len(free))) - x[i] for k, i in enumerate(free)]
            if not d or max(abs(v) for v in d) <= tol:
                worst, which = -tol, -1
                for i in range(n):
                    if work[i] and not fixed_point[i]:
                        g = sum(M[i][j] * (x[j] - t[j]) for j in range(n))
                        lam = g if x[i] <= lo[i] else -g  # KKT multiplier of the active bound
                        if lam < worst:
                            worst, which = lam, i
                if which < 0:
                    return x
                work[which] = False
                continue
            alpha, block, block_k = 1.0, -1, -1
            for k, i in enumerate(free):
                if d[k] < 0.0:
                    a = (lo[i] - x[i]) / d[k]
                elif d[k] > 0.0:
                    a = (hi[i] - x[i]) / d[k]
                else:
                    continue
                if a < alpha:
                    alpha, block, block_k = a, i, k
            for k, i in enumerate(free):
                x[i] = _clip(x[i] + alpha * d[k], lo[i], hi[i])
            if block >= 0:
                x[block] = lo[block] if d[block_k] < 0.0 else hi[block]
                work[block] = True
        return x


def box_qp(M: Sequence[Sequence[float]], target: Sequence[float], lo: Sequence[float], hi: Sequence[float],
           max_iter: int = 32) -> list[float]:
    """One-off :class:`BoxQp` solve (see there)."""
    return BoxQp(M, max_iter).solve(target, lo, hi)


def coefficient_for_force(force: float, defl_rate: float, c_min: float, c_max: float, c_nominal: float,
                          eps: float = DEFAULT_EPS) -> float:
    """The coefficient delivering ``force`` at ``defl_rate`` (CA1's regularised inverse, clipped)."""
    c = (force * defl_rate + eps * c_nominal) / (defl_rate * defl_rate + eps)
    return _clip(c, c_min, c_max)


def qp_damping(damper_force: Sequence[float], defl_rate: Sequence[float], metric: "BoxQp | Sequence[Sequence[float]]",
               c_min: float, c_max: float, *, c_nominal: float | None = None,
               eps: float = DEFAULT_EPS) -> list[float]:
    """Damping coefficients whose forces best deliver the requested ones in the design metric.

    min_F (F - F_des)^T M (F - F_des)  s.t.  F_p in [c_min v_p, c_max v_p] (5.1) per corner, then c_p = F_p / v_p
    (regularised as CA1 near zdef' = 0).  For the LQR, M = R~ = B^T Q1 B + R restricted to the dampers: the
    quadratic form of the Hamiltonian, so this is the pointwise minimiser of the LQR's Hamiltonian over what
    the semi-active dampers can deliver, the constrained counterpart of u = -K x (one-step MPC with the LQR
    value function as cost to go).  A diagonal M gives CA1 exactly.
    """
    c0 = 0.5 * (c_min + c_max) if c_nominal is None else c_nominal
    lo, hi = zip(*(damper_force_box(v, c_min, c_max) for v in defl_rate))
    qp = metric if isinstance(metric, BoxQp) else BoxQp(metric)
    f = qp.solve(damper_force, lo, hi)
    return [qp_coefficient(f[p], defl_rate[p], lo[p], hi[p], c_min, c_max, c0, eps) for p in range(4)]


def qp_coefficient(force: float, defl_rate: float, lo: float, hi: float, c_min: float, c_max: float,
                   c_nominal: float, eps: float = DEFAULT_EPS) -> float:
    """The coefficient of a force chosen inside the semi-active interval [lo, hi] at ``defl_rate``.

    At a bound of the interval, that bound's coefficient exactly (c_min or c_max: the on-off limit); inside,
    CA1's regularised inverse (continuous through zdef' = 0, where it tends to c^0).
    """
    if lo < hi:
        if force == lo:
            return c_min if defl_rate > 0.0 else c_max
        if force == hi:
            return c_max if defl_rate > 0.0 else c_min
    return coefficient_for_force(force, defl_rate, c_min, c_max, c_nominal, eps)


def arb_lag_share(share: float, gate: float, a_y: float, cornering: float = 1.0) -> float:
    """The "qp" allocations' share of the ARB force gap at the measured lateral acceleration ``a_y`` [m/s^2].

    Used by LQR + CA (the gap through R~_dd^-1 R~_da) and H-inf + CA (through M_dd^-1 M_da).

    ``share`` s away from cornering, fading linearly to ``cornering`` (default 1, the design's own share) at
    ``|a_y| = gate``: s(a_y) = s_c + (s - s_c) max(0, 1 - |a_y| / a_g).  ``gate <= 0`` means no fading (s
    everywhere).
    """
    if gate <= 0.0:
        return share
    return cornering + (share - cornering) * max(0.0, 1.0 - abs(a_y) / gate)


def end_stop_damping(c: Sequence[float], deflection: Sequence[float], defl_rate: Sequence[float], c_max: float,
                     gap_compression: float, gap_rebound: float, margin: float) -> list[float]:
    """Travel guard: a corner running towards its bump or rebound stop within ``margin`` of it gets c_max.

    Deflection zdef = z_p - z_t,p (extension positive), its rate zdef'.  A corner compressing (zdef' < 0) with
    zdef < -(gap_compression - margin), or extending (zdef' > 0) with zdef > gap_rebound - margin, is commanded
    c_max: the damper's largest dissipative force opposes the motion towards the stop (semi-active, (5.1)).
    ``margin`` <= 0 switches the guard off.
    """
    if margin <= 0.0:
        return list(c)
    out = list(c)
    for p in range(4):
        if (defl_rate[p] < 0.0 and deflection[p] < margin - gap_compression) or \
                (defl_rate[p] > 0.0 and deflection[p] > gap_rebound - margin):
            out[p] = c_max
    return out
