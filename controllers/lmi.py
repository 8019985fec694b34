"""LMI synthesis of polytopic (quadratic) LPV H-infinity controllers, continuous time.

Plant vertices  (A_i, B1_i, C1_i, D11_i) with B2, C2, D12, D21 common and D22 = 0 (Apkarian, Gahinet &
Becker 1995).  Two steps:

1. Projection / elimination form (Gahinet & Apkarian 1994): find X = X^T, Y = Y^T (the only decision
   variables, with gamma) such that, with N_X a basis of ker [B2^T D12^T] and N_Y of ker [C2 D21],

       [N_X 0; 0 I]^T [[A_i X + X A_i^T, X C1_i^T, B1_i], [C1_i X, -g I, D11_i], [B1_i^T, D11_i^T, -g I]] [..] < 0
       [N_Y 0; 0 I]^T [[A_i^T Y + Y A_i, Y B1_i, C1_i^T], [B1_i^T Y, -g I, D11_i^T], [C1_i, D11_i, -g I]] [..] < 0
       [[X, I], [I, Y]] >= 0

   at every vertex i.  gamma is minimised; a second solve at a slightly larger gamma improves the conditioning
   of I - XY.
2. Vertex controllers in common coordinates: with X, Y fixed, the change-of-variables LMI of Scherer,
   Gahinet & Chilali (1997) (thesis 3.21) is affine in (Ahat_i, Bhat_i, Chat_i, Dhat_i); it is feasible at each
   vertex by the elimination lemma.  The controller (3.22) is built with the common factors M N^T = I - XY, so
   all vertex controllers share the state coordinates and the closed loop is affine in (plant, controller):
   K(rho) = sum_i alpha_i(rho) K_i gives ||.||_{L2-induced} < gamma for any (even fast) variation of rho.

Every solution is checked by its residuals (the eigenvalues of the LMIs at the returned point), not only by
the solver status.
"""
from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.linalg import null_space


@dataclass
class LmiSolution:
    X: np.ndarray
    Y: np.ndarray
    gamma: float
    gamma_min: float
    status: str
    solver: str
    residuals: dict  # max eigenvalue of each LMI (must be < 0), min eigenvalue of [X I; I Y]
    solve_time_s: float


def _sym(e):
    return 0.5 * (e + e.T)


def projection_lmis(A, B1, C1, D11, X, Y, g, Nx, Ny):
    """Return the two projected LMI matrices for one vertex (cvxpy expressions or arrays)."""
    n, nw = B1.shape
    nz = C1.shape[0]
    is_cp = isinstance(X, cp.Expression)
    bm = cp.bmat if is_cp else np.block
    Iz, Iw = np.eye(nz), np.eye(nw)
    LX = bm([[A @ X + X @ A.T, X @ C1.T, B1],
             [C1 @ X, -g * Iz, D11],
             [B1.T, D11.T, -g * Iw]])
    LY = bm([[A.T @ Y + Y @ A, Y @ B1, C1.T],
             [B1.T @ Y, -g * Iw, D11.T],
             [C1, D11, -g * Iz]])
    kx, ky = Nx.shape[1], Ny.shape[1]
    PX = np.block([[Nx, np.zeros((n + nz, nw))], [np.zeros((nw, kx)), Iw]])
    PY = np.block([[Ny, np.zeros((n + nw, nz))], [np.zeros((nz, ky)), Iz]])
    return PX.T @ LX @ PX, PY.T @ LY @ PY


def null_bases(B2, C2, D12, D21):
    """Orthonormal bases of ker [B2^T D12^T] and ker [C2 D21]."""
    return null_space(np.hstack([B2.T, D12.T])), null_space(np.hstack([C2, D21]))


def solve_projection(vertices, B2, C2, D12, D21, *, eps: float = 1e-6, relax: float = 1.10,
                     margin_rel: float = 1e-4, xy_bound: float = 1e3, coupling_gap: float = 0.2,
                     solver: str = "CLARABEL", verbose: bool = False,
                     solver_opts: dict | None = None) -> LmiSolution:
    """Step 1: minimise gamma over common (X, Y); then re-solve at relax*gamma_min for conditioning.

    Parameters
    ----------
    vertices
        List of (A, B1, C1, D11) at the parameter-box vertices.
    relax
        The design gamma is relax * gamma_min; the second solve maximises the margin of [X I; I Y] and keeps
        X, Y bounded, which keeps the controller (3.22) well conditioned.
    solver_opts
        Keyword options of the solver (e.g. Clarabel's tolerances); the certificate does not rest on them: the
        returned (X, Y, gamma) are checked by the LMIs' eigenvalues (``residuals``) and, after the
        reconstruction, by the bounded-real lemma of every vertex closed loop.
    """
    import time
    n = B2.shape[0]
    Nx, Ny = null_bases(B2, C2, D12, D21)
    t0 = time.perf_counter()
    def build(gamma_fixed=None, mrg=eps):
        X = cp.Variable((n, n), symmetric=True)
        Y = cp.Variable((n, n), symmetric=True)
        g = cp.Variable(nonneg=True) if gamma_fixed is None else gamma_fixed
        cons = []
        for (A, B1, C1, D11) in vertices:
            LX, LY = projection_lmis(A, B1, C1, D11, X, Y, g, Nx, Ny)
            cons += [_sym(LX) << -mrg * np.eye(LX.shape[0]), _sym(LY) << -mrg * np.eye(LY.shape[0])]
        return X, Y, g, cons

    X, Y, g, cons = build()
    cpl = cp.bmat([[X, np.eye(n)], [np.eye(n), Y]])
    cons.append(_sym(cpl) >> 0)
    # keep the Lyapunov matrices bounded (scaled coordinates: O(1) entries expected)
    cons += [X << xy_bound * np.eye(n), Y << xy_bound * np.eye(n)]
    prob = cp.Problem(cp.Minimize(g), cons)
    prob.solve(solver=solver, verbose=verbose, **(solver_opts or {}))
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"LPV projection LMIs: solver status {prob.status}")
    gamma_min = float(g.value)
    gamma = relax * gamma_min
    margin = margin_rel * gamma  # strictness margin of the design LMIs, well above the solver tolerance
    # second solve: fixed gamma, well-conditioned coupling
    X, Y, _, cons = build(gamma, margin)
    t = cp.Variable()
    a = np.sqrt(1.0 + coupling_gap)
    cpl = cp.bmat([[X, a * np.eye(n)], [a * np.eye(n), Y]])
    # [X aI; aI Y] >= 0  <=>  Y - X^-1 >= (a^2 - 1) X^-1: keeps I - XY away from singular
    cons += [_sym(cpl) >> 0, X << t * np.eye(n), Y << t * np.eye(n)]
    prob2 = cp.Problem(cp.Minimize(t), cons)
    prob2.solve(solver=solver, verbose=verbose, **(solver_opts or {}))
    status = prob2.status
    if status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"LPV projection LMIs (conditioning step): solver status {status}")
    Xv, Yv = _sym(X.value), _sym(Y.value)
    res = projection_residuals(vertices, B2, C2, D12, D21, Xv, Yv, gamma)
    return LmiSolution(Xv, Yv, gamma, gamma_min, f"{prob.status}/{status}", solver, res,
                       time.perf_counter() - t0)


def projection_residuals(vertices, B2, C2, D12, D21, X, Y, gamma) -> dict:
    """Max eigenvalues of the projected LMIs over the vertices (< 0 certifies), min eig of [X I; I Y] (> 0)."""
    Nx, Ny = null_bases(B2, C2, D12, D21)
    mx, my = -np.inf, -np.inf
    for (A, B1, C1, D11) in vertices:
        LX, LY = projection_lmis(A, B1, C1, D11, X, Y, gamma, Nx, Ny)
        mx = max(mx, np.linalg.eigvalsh(_sym(LX)).max())
        my = max(my, np.linalg.eigvalsh(_sym(LY)).max())
    n = X.shape[0]
    cpl = np.block([[X, np.eye(n)], [np.eye(n), Y]])
    return {"max_eig_lmi_X": float(mx), "max_eig_lmi_Y": float(my),
            "min_eig_coupling": float(np.linalg.eigvalsh(_sym(cpl)).min()),
            "min_eig_X": float(np.linalg.eigvalsh(X).min()), "min_eig_Y": float(np.linalg.eigvalsh(Y).min())}


def coupling_factors(X, Y):
    """M, N with M N^T = I - X Y (balanced SVD factors)."""
    U, s, Vt = np.linalg.svd(np.eye(X.shape[0]) - X @ Y)
    r = np.sqrt(s)
    return U * r[None, :], Vt.T * r[None, :]


def reconstruct_vertex(A, B1, C1, D11, B2, C2, D12, D21, X, Y, gamma, M, N, *, eps: float = 1e-6,
                       solver: str = "CLARABEL", gain_weight: float = 1e-4):
    """Step 2 at one vertex: solve (3.21) for (Ahat, Bhat, Chat, Dhat) with X, Y fixed, then (3.22).

    A small penalty on the size of the new variables keeps the controller gains moderate.

    Returns
    -------
    (Ak, Bk, Ck, Dk), status
    """
    n, nw = B1.shape
    nz, nu = D12.shape
    ny = C2.shape[0]
    Ah = cp.Variable((n, n))
    Bh = cp.Variable((n, ny))
    Ch = cp.Variable((nu, n))
    Dh = cp.Variable((nu, ny))
    g = gamma
    L = cp.bmat([
        [A @ X + X @ A.T + B2 @ Ch + Ch.T @ B2.T, (Ah + (A + B2 @ Dh @ C2).T).T, B1 + B2 @ Dh @ D21,
         (C1 @ X + D12 @ Ch).T],
        [Ah + (A + B2 @ Dh @ C2).T, A.T @ Y + Y @ A + Bh @ C2 + C2.T @ Bh.T, Y @ B1 + Bh @ D21,
         (C1 + D12 @ Dh @ C2).T],
        [(B1 + B2 @ Dh @ D21).T, (Y @ B1 + Bh @ D21).T, -g * np.eye(nw), (D11 + D12 @ Dh @ D21).T],
        [C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ C2, D11 + D12 @ Dh @ D21, -g * np.eye(nz)],
    ])
    obj = cp.sum_squares(Ah) + cp.sum_squares(Bh) + cp.sum_squares(Ch) + cp.sum_squares(Dh)
    prob = cp.Problem(cp.Minimize(gain_weight * obj), [_sym(L) << -eps * np.eye(L.shape[0])])
    prob.solve(solver=solver)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"LPV controller reconstruction: solver status {prob.status}")
    Ahv, Bhv, Chv, Dhv = Ah.value, Bh.value, Ch.value, Dh.value
    # (3.22)
    Dk = Dhv
    Ck = np.linalg.solve(M, (Chv - Dk @ C2 @ X).T).T          # (Chat - Dk C2 X) M^-T
    Bk = np.linalg.solve(N, Bhv - Y @ B2 @ Dk)                 # N^-1 (Bhat - Y B2 Dk)
    inner = Ahv - N @ Bk @ C2 @ X - Y @ B2 @ Ck @ M.T - Y @ (A + B2 @ Dk @ C2) @ X
    Ak = np.linalg.solve(M, np.linalg.solve(N, inner).T).T     # N^-1 inner M^-T
    return (Ak, Bk, Ck, Dk), prob.status


def closed_loop(A, B1, C1, D11, B2, C2, D12, D21, Ak, Bk, Ck, Dk):
    """Lower LFT F_l(P, K) with D22 = 0: (Acl, Bcl, Ccl, Dcl)."""
    Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
    Bcl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
    Ccl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
    Dcl = D11 + D12 @ Dk @ D21
    return Acl, Bcl, Ccl, Dcl


def closed_loop_lyapunov(X, Y, M, N):
    """The common closed-loop Lyapunov matrix P_cl = [[Y, N], [N^T, W]] with P_cl^-1 = [[X, M], [M^T, *]]."""
    # P_cl [X, I; M^T, 0] = [I, Y; 0, N^T]  =>  P_cl = Pi2 Pi1^-1
    n = X.shape[0]
    Pi1 = np.block([[X, np.eye(n)], [M.T, np.zeros((n, n))]])
    Pi2 = np.block([[np.eye(n), Y], [np.zeros((n, n)), N.T]])
    P = Pi2 @ np.linalg.inv(Pi1)
    return _sym(P)


def bounded_real_max_eig(Acl, Bcl, Ccl, Dcl, P, gamma) -> float:
    """Max eigenvalue of the bounded-real-lemma LMI [[A^T P + P A, P B, C^T], [., -g I, D^T], [., ., -g I]]."""
    nw, nz = Bcl.shape[1], Ccl.shape[0]
    L = np.block([[Acl.T @ P + P @ Acl, P @ Bcl, Ccl.T],
                  [Bcl.T @ P, -gamma * np.eye(nw), Dcl.T],
                  [Ccl, Dcl, -gamma * np.eye(nz)]])
    return float(np.linalg.eigvalsh(_sym(L)).max())


__all__ = ["LmiSolution", "solve_projection", "projection_residuals", "coupling_factors", "reconstruct_vertex",
           "closed_loop", "closed_loop_lyapunov", "bounded_real_max_eig", "null_bases", "explicit_vertex_controller"]


def explicit_vertex_controller(A, B1, C1, D11, B2, C2, D12, D21, X, Y, M, N, gamma, *, r: float | None = None):
    """Step 2 in closed form: the vertex controller for the common (X, Y), without another SDP.

    The change-of-variables LMI (3.21) at a vertex reads Theta0 + U Om V + (U Om V)^T < 0 with
    Om = [[Ahat, Bhat], [Chat, Dhat]],

        Theta0 = [[A X + X A^T, A, B1, X C1^T], [A^T, A^T Y + Y A, Y B1, C1^T],
                  [B1^T, B1^T Y, -g I, D11^T], [C1 X, C1, D11, -g I]],
        U = [[0, B2], [I, 0], [0, 0], [0, D12]],   V = [[I, 0, 0, 0], [0, C2, D21, 0]].

    The projections of Theta0 on ker U^T and ker V are the projection LMIs, so it is solvable; one solution
    (Skelton, Iwasaki & Grigoriadis 1998, Thm 2.3.12, with L = 0 and R = I/r) is

        Om = -r U^T Phi V^T (V Phi V^T)^-1,   Phi = (r U U^T - Theta0)^-1 > 0,

    ``r`` chosen on a log grid for the largest margin.  The controller follows from (3.22).

    Returns
    -------
    (Ak, Bk, Ck, Dk), max eigenvalue of the vertex LMI (3.21) (< 0), r
    """
    n = A.shape[0]
    nw, nz, nu, ny = B1.shape[1], C1.shape[0], B2.shape[1], C2.shape[0]
    I, Z = np.eye(n), np.zeros
    T0 = np.block([[A @ X + X @ A.T, A, B1, X @ C1.T],
                   [A.T, A.T @ Y + Y @ A, Y @ B1, C1.T],
                   [B1.T, B1.T @ Y, -gamma * np.eye(nw), D11.T],
                   [C1 @ X, C1, D11, -gamma * np.eye(nz)]])
    T0 = _sym(T0)
    U = np.block([[Z((n, n)), B2], [I, Z((n, nu))], [Z((nw, n)), Z((nw, nu))], [Z((nz, n)), D12]])
    V = np.block([[I, Z((n, n)), Z((n, nw)), Z((n, nz))], [Z((ny, n)), C2, D21, Z((ny, nz))]])
    # normalise: U = Uo Ru (orthonormal columns), V = Lv Vo (orthonormal rows), so that r U U^T = r * projector
    Uo, Ru = np.linalg.qr(U)
    Vo_t, Lv_t = np.linalg.qr(V.T)
    Vo, Lv = Vo_t.T, Lv_t.T
    def candidate(rr: float):
        """Closed-form Omega for scaling r (Skelton-Iwasaki-Grigoriadis) and the LMI's max eigenvalue, or None."""
        try:
            Q = rr * Uo @ Uo.T - T0
            if np.linalg.eigvalsh(_sym(Q)).min() <= 0:
                return None
            Phi = np.linalg.inv(Q)
            Omo = -rr * Uo.T @ Phi @ Vo.T @ np.linalg.inv(Vo @ Phi @ Vo.T)
        except np.linalg.LinAlgError:
            return None
        W = Uo @ Omo @ Vo
        return Omo, float(np.linalg.eigvalsh(_sym(T0 + W + W.T)).max()), rr

    best = None
    for rr in ([r] if r is not None else np.logspace(0, 13, 53)):
        cand = candidate(rr)
        if cand is not None and (best is None or cand[1] < best[1]):
            best = cand
    if best is None or best[1] >= 0:
        raise RuntimeError("LPV controller reconstruction failed: the vertex LMI (3.21) has no solution for this X, Y")
    if r is None:  # the smallest r (smallest gains) that keeps half the best margin
        for rr in np.logspace(0, 13, 53):
            if rr >= best[2]:
                break
            cand = candidate(rr)
            if cand is not None and cand[1] <= 0.5 * best[1]:
                best = cand
                break
    Omo, m, rr = best
    Om = np.linalg.solve(Ru, np.linalg.solve(Lv.T, Omo.T).T)  # Uo Omo Vo = U Om V  =>  Om = Ru^-1 Omo Lv^-1
    Ah, Bh, Ch, Dh = Om[:n, :n], Om[:n, n:], Om[n:, :n], Om[n:, n:]
    Dk = Dh                                                     # (3.22a)
    Ck = np.linalg.solve(M, (Ch - Dk @ C2 @ X).T).T             # (3.22b) (Chat - Dk C2 X) M^-T
    Bk = np.linalg.solve(N, Bh - Y @ B2 @ Dk)                   # (3.22c) N^-1 (Bhat - Y B2 Dk)
    inner = Ah - N @ Bk @ C2 @ X - Y @ B2 @ Ck @ M.T - Y @ (A + B2 @ Dk @ C2) @ X
    Ak = np.linalg.solve(M, np.linalg.solve(N, inner).T).T      # (3.22d) N^-1 (...) M^-T
    return (Ak, Bk, Ck, Dk), m, rr
