"""LQR with a state-derivative cost and control allocation (thesis 3.1, 5.3, 5.4.1, 5.5.1, Fig. 5.3).

Design (offline)
----------------
The linear full car (4.8) with nominal damping in A (5.4), ``full_car_model(p, nominal_damping=True)``:
x' = A x + B u + B_m w_m, u = [F_damp fl..rr (deviation from c^0 zdef'), F_ARB,f, F_ARB,r], w_m = [a_x, a_y].
The active car has no torsion bars: the ARB actuators carry all of the anti-roll stiffness.

Cost (3.5), J = int x'^T Q1 x' + x^T Q2 x + u^T R u.  Substituting x' = A x + B u gives the standard LQR with a
cross term, Q~ = A^T Q1 A + Q2, R~ = B^T Q1 B + R, N~ = A^T Q1 B, solved by ``control.lqr(A, B, Q~, R~, N~)``
(the Riccati equation (3.3) with the cross term).  Q1, Q2 and R are diagonal and normalised as (3.4):
entry = (alpha / x_max)^2, (beta / u_max)^2.  Q1 penalises the body accelerations (the x' rows of heave_rate,
roll_rate, pitch_rate: z'', theta'', phi''); Q2 the roll rate high and pitch low (Table 5.1, 5.5.1).

Two design models (``weights["model"]``):

* ``"thesis"`` (the default): the 14-state car only, as in the thesis.
* ``"actuator"`` (tried, not used): the car augmented with the first-order actuator lags, 20 states
  [x, F_d (4), F_a (2)], F_d' = (u_d - F_d)/tau_d, F_a' = (u_a - F_a)/tau_a, with Q1 also on the ARB force rate
  F_a' (to respect the 20 kN/s limit) and the actuator states estimated at run time from the commands sent
  (copies of the damper and ARB lags with their limits; the actuator forces are not measured).  It made things
  worse: with no Q2 on F_a the ARB force becomes a nearly free (rate-penalised, integrator-like) state, the
  quasi-static road-roll gain of the loop grows to 1.65 rad per m of left-road lift (the body rolls *more* than
  the road), and on two-bumps roll RMS is +103 % against passive (linear and nonlinear alike).

Findings (``benchmarks/tune_lqr.py``; all four scenarios on the nonlinear vehicle with actuator dynamics).
With the thesis's balance (R on the ARB at beta = 1, i.e. u_max = 3095 N) the loop is excellent in the turn,
the ramp and the sine with dwell, but on two-bumps it asks for ~7 kN of ARB force (skyhook-like
roll: its DC gain from left-road lift to ARB force is ~49 kN/m, a 0.15 m bump), saturates both ARBs (front
+3095 N against rear -3095 N), overshoots the road roll and swings back: roll rate -18 % and W_e roll
acceleration -114 % against passive.  The same happens with near-ideal (200 Hz, rate-unlimited) actuators, and the
linear closed loop with the 30 Hz / 5 Hz lags stays stable (max Re -1.37, smallest damping ratio 0.15 at 10 Hz,
higher than without lags, 0.04 at 11 Hz); so on this vehicle the thesis's 'oscillation with actuator dynamics'
is a saturation effect (the linear LQR's robustness margins do not cover the ARB force limit and the CA
reallocation into it), not a linear instability caused by the lags.  Lowering the gains of the ARB path
(beta_arb = 10, one weight set for every scenario) keeps the ARBs inside their authority and improves every
scenario's roll and roll rate (two-bumps roll 45 %, roll rate 51 %, W_e roll 59 %); W_k vertical stays ~4 %
worse than passive on two-bumps whatever the heave weights tried (Q1 heave_acc 6, heave position 0.1, damper
beta 0.5-3, more wheel-velocity weight all made it no better).

Measured disturbance feedforward (the thesis feeds a_x, a_y to its controllers, 5.5.2).  The feedback regulates
the state to the equilibrium of the current measured accelerations rather than to zero:
u = U w_m - K (x - X w_m), where for a_y (X_y, U_y) is the equilibrium of the design model with zero roll
angle, zero damper forces (a damper cannot hold a static force) and the roll moment M h a_y shared equally by the
front and rear ARB (16 linear equations); for a_x it is the free pitched equilibrium (U_x = 0): the ARBs
produce no pitch moment and the dampers none in steady state, so fighting the static pitch would only spend the
dampers' authority (pitch is low priority, Table 5.1).

Run time (1 ms)
---------------
u = U w_m - K (x - X w_m); damper force request F_des,p = c^0 zdef,p' + u_d,p (nominal part plus the LQR
deviation), then CA1 + CA2 (``allocate(..., reallocate=True)``, Fig. 5.3).
"""
from __future__ import annotations

import math
import time
from typing import Sequence

import control
import numpy as np

from plant.linear_model import full_car_model
from plant.params import VehicleParams, ride_parameters
from plant.signals import MEASUREMENTS

from .allocation import allocate
from .artifact import DesignArtifact

DESIGN_VERSION = "lqr-2"

DEG = math.pi / 180.0

# (3.4) normalisation: largest desired response x_max / input u_max, and relative weights alpha / beta.
# One set for every scenario (7.2); the scenario is never read.
DEFAULT_WEIGHTS: dict = {
    "model": "thesis",
    # Q2 on the states: (alpha, x_max)
    "q2": {
        "heave": (1.0, 0.05), "heave_rate": (1.0, 0.5),
        "roll": (1.0, 1.0 * DEG), "roll_rate": (3.0, 5.0 * DEG),
        "pitch": (0.3, 1.0 * DEG), "pitch_rate": (0.3, 5.0 * DEG),
        "wheel_z": (0.1, 0.05), "wheel_v": (0.1, 1.0),
    },
    # Q1 on the state derivatives: body accelerations high, pitch acceleration low (5.5.1); ARB force rate
    "q1": {
        "heave_acc": (3.0, 1.0), "roll_acc": (3.0, 1.0), "pitch_acc": (0.3, 1.0),
        "damper_rate": (0.0, 1.0e5), "arb_rate": (1.0, 2.0e4),
    },
    # R on the inputs: (beta, u_max)
    "r": {"damper": (1.0, 1000.0), "arb": (10.0, 3095.0)},
    "feedforward": True,
    "roll_share_front": 0.5,
}


def _weights(overrides: dict | None) -> dict:
    w = {k: (dict(v) if isinstance(v, dict) else v) for k, v in DEFAULT_WEIGHTS.items()}
    for k, v in (overrides or {}).items():
        if isinstance(v, dict):
            w[k].update(v)
        else:
            w[k] = v
    return w


def design_inputs(params: VehicleParams, sample_time: float = 1e-3, weights: dict | None = None) -> dict:
    """Everything the design depends on: ride parameters, weights, sample time and the design-code version."""
    return {"version": DESIGN_VERSION, "params": ride_parameters(params), "sample_time": sample_time,
            "weights": _weights(weights)}


def _car(p: VehicleParams):
    sys = full_car_model(p, nominal_damping=True, passive_arb=False)
    A = np.asarray(sys.A)
    B = np.asarray(sys.B[:, :6])
    Bm = np.asarray(sys.B[:, 14:16])
    Bw = np.asarray(sys.B[:, 6:14])
    return A, B, Bm, Bw


def design_model(p: VehicleParams, model: str = "thesis"):
    """(A, B, B_m) of the design model: the car (14 states) or the car with actuator lags (20 states)."""
    A, B, Bm, _ = _car(p)
    if model == "thesis":
        return A, B, Bm
    if model != "actuator":
        raise ValueError(f"unknown LQR design model {model!r} (use 'thesis' or 'actuator')")
    tau = np.array([p.damper_tau] * 4 + [p.arb_tau] * 2)
    Aa = np.zeros((20, 20))
    Aa[:14, :14] = A
    Aa[:14, 14:] = B
    Aa[14:, 14:] = -np.diag(1.0 / tau)
    Ba = np.zeros((20, 6))
    Ba[14:, :] = np.diag(1.0 / tau)
    Bma = np.zeros((20, 2))
    Bma[:14] = Bm
    return Aa, Ba, Bma


def cost_matrices(p: VehicleParams, weights: dict | None = None):
    """Q1, Q2, R of (3.5), diagonal, normalised as (3.4)."""
    w = _weights(weights)
    n = 14 if w["model"] == "thesis" else 20

    def q(alpha_xmax):
        a, xm = alpha_xmax
        return (a / xm) ** 2

    q2 = w["q2"]
    d2 = [q(q2["heave"]), q(q2["heave_rate"]), q(q2["roll"]), q(q2["roll_rate"]), q(q2["pitch"]),
          q(q2["pitch_rate"])] + [q(q2["wheel_z"])] * 4 + [q(q2["wheel_v"])] * 4
    d1 = np.zeros(n)
    q1 = w["q1"]
    d1[1], d1[3], d1[5] = q(q1["heave_acc"]), q(q1["roll_acc"]), q(q1["pitch_acc"])
    if n == 20:
        d2 += [0.0] * 6
        d1[14:18] = q(q1["damper_rate"])
        d1[18:20] = q(q1["arb_rate"])
    r = w["r"]
    R = np.diag([q(r["damper"])] * 4 + [q(r["arb"])] * 2)
    return np.diag(d1), np.diag(d2), R


def lqr_state_derivative(A, B, Q1, Q2, R):
    """LQR of the state-derivative cost (3.5): returns K, P, the closed-loop poles and (Q~, R~, N~)."""
    Qt = A.T @ Q1 @ A + Q2
    Rt = B.T @ Q1 @ B + R
    Nt = A.T @ Q1 @ B
    Qt = 0.5 * (Qt + Qt.T)
    Rt = 0.5 * (Rt + Rt.T)
    K, P, E = control.lqr(A, B, Qt, Rt, Nt)
    return np.asarray(K), np.asarray(P), np.asarray(E), (Qt, Rt, Nt)


def feedforward_maps(p: VehicleParams, A, B, Bm, roll_share_front: float = 0.5):
    """Equilibria (X, U) with x_ss = X w_m, u_ss = U w_m, w_m = [a_x, a_y] (see module docstring)."""
    n = A.shape[0]
    X = np.zeros((n, 2))
    U = np.zeros((6, 2))
    # a_x: free equilibrium, u = 0
    X[:, 0] = -np.linalg.solve(A, Bm[:, 0])
    # a_y: unknowns [x (n), F_arb_f, F_arb_r]; 0 = A x + B_arb F + B_m,y; roll = 0; front/rear split;
    # in the augmented model the damper states are free unknowns driven to 0 by their own rows (u_d = 0).
    Barb = B[:, 4:6]
    M = np.zeros((n + 2, n + 2))
    rhs = np.zeros(n + 2)
    M[:n, :n] = A
    M[:n, n:] = Barb
    rhs[:n] = -Bm[:, 1]
    M[n, 2] = 1.0  # roll angle = 0
    s = roll_share_front
    M[n + 1, n:] = [(1.0 - s), -s]  # (1-s) F_f = s F_r
    sol = np.linalg.solve(M, rhs)
    X[:, 1] = sol[:n]
    U[4:6, 1] = sol[n:]
    return X, U


def design(params: VehicleParams, sample_time: float = 1e-3, weights: dict | None = None) -> DesignArtifact:
    """Synthesise the LQR (3.5) and the feedforward maps; return the artifact."""
    started = time.perf_counter()
    w = _weights(weights)
    A, B, Bm = design_model(params, w["model"])
    Q1, Q2, R = cost_matrices(params, w)
    K, P, E, (Qt, Rt, Nt) = lqr_state_derivative(A, B, Q1, Q2, R)
    if w["feedforward"]:
        X, U = feedforward_maps(params, A, B, Bm, w["roll_share_front"])
    else:
        X, U = np.zeros((A.shape[0], 2)), np.zeros((6, 2))
    elapsed = time.perf_counter() - started
    info = {
        "weights": w,
        "design_model": w["model"],
        "synthesis_time_s": elapsed,
        "closed_loop_poles_design": [complex(e) for e in E],
        "max_real_pole_design": float(np.max(E.real)),
        "gain_norm": float(np.linalg.norm(K, 2)),
        "sample_time": sample_time,
        "version": DESIGN_VERSION,
    }
    art = DesignArtifact("lqr-ca", {"K": K, "P": P, "X": X, "U": U, "A": A, "B": B, "Q1": Q1, "Q2": Q2, "R": R,
                                    "Qt": Qt, "Rt": Rt, "Nt": Nt}, info)
    try:
        cl = linear_closed_loop(art, params)
        art.info["max_real_pole_with_actuators"] = float(np.max(np.linalg.eigvals(cl.A).real))
    except Exception:  # pragma: no cover - reporting only
        pass
    return art


_IDX_STATES = [MEASUREMENTS.index(n) for n in MEASUREMENTS[:14]]
_IDX_DEFL_RATE = [MEASUREMENTS.index(f"defl_rate_{c}") for c in ("fl", "fr", "rl", "rr")]
_IDX_AX = MEASUREMENTS.index("a_x")
_IDX_AY = MEASUREMENTS.index("a_y")


class LqrCaController:
    """Run-time law of the LQR + CA1 + CA2 (Fig. 5.3), sampled at ``sample_time``.

    u = U w_m - K (x - X w_m); F_des = c^0 zdef' + u_d -> CA1 (damping coefficients), CA2 (ARB forces).
    With the actuator-augmented design the actuator states are estimated from the commands sent (a copy of the
    damper coefficient lag and the ARB lag with force and rate limits), the damper force deviation as
    (c_hat - c^0) zdef'.
    """

    def __init__(self, artifact: DesignArtifact, params: VehicleParams, sample_time: float = 1e-3) -> None:
        self.sample_time = sample_time
        m = artifact.matrices
        self._K = np.asarray(m["K"], dtype=float)
        self._X = np.asarray(m["X"], dtype=float)
        self._U = np.asarray(m["U"], dtype=float)
        self._n = self._K.shape[1]
        self._augmented = self._n == 20
        p = params
        self._c_min, self._c_max, self._c0 = p.damper_c_min, p.damper_c_max, p.c_nominal
        self._f_max = p.arb_force_max
        self._ad = 1.0 - math.exp(-sample_time / p.damper_tau)
        self._aa = 1.0 - math.exp(-sample_time / p.arb_tau)
        self._rate_step = p.arb_force_rate_max * sample_time
        self.reset()

    def reset(self) -> None:
        """Actuator estimates back to the nominal state (c^0, zero ARB force)."""
        self._c_hat = np.full(4, self._c0)
        self._f_hat = np.zeros(2)
        self._x = np.zeros(self._n)

    def step(self, measurements: Sequence[float]) -> list[float]:
        """Commands [c x 4, F_arb,f, F_arb,r] for the measurements (plant.signals.MEASUREMENTS order)."""
        meas = np.asarray(measurements, dtype=float)
        v = meas[14:18]
        wm = meas[18:20]
        x = self._x
        x[:14] = meas[:14]
        if self._augmented:
            x[14:18] = (self._c_hat - self._c0) * v
            x[18:20] = self._f_hat
        u = self._U @ wm - self._K @ (x - self._X @ wm)
        f_des = self._c0 * v + u[:4]
        cmd = allocate(f_des.tolist(), [u[4], u[5]], v.tolist(), self._c_min, self._c_max, self._f_max,
                       reallocate=True, c_nominal=self._c0)
        # actuator model copies (the vehicle's damper lag and ARB lag + limits)
        self._c_hat += self._ad * (np.asarray(cmd[:4]) - self._c_hat)
        for i in range(2):
            target = min(max(cmd[4 + i], -self._f_max), self._f_max)
            d = self._aa * (target - self._f_hat[i])
            self._f_hat[i] += min(max(d, -self._rate_step), self._rate_step)
        return cmd


def linear_closed_loop(artifact: DesignArtifact, params: VehicleParams) -> control.StateSpace:
    """Linear car (4.8) + first-order actuator lags + the continuous state feedback; CA ideal (dampers active).

    States [x (14), F_d (4), F_a (2)]; inputs road_z (4), road_v (4), a_x, a_y; outputs the 14 car states,
    the body accelerations (heave, roll, pitch) and the six commanded forces u.  ``params`` may differ from the
    design parameters (robust-stability grid).
    """
    K = np.asarray(artifact.matrices["K"])
    X = np.asarray(artifact.matrices["X"])
    U = np.asarray(artifact.matrices["U"])
    A, B, Bm, Bw = _car(params)
    tau = np.array([params.damper_tau] * 4 + [params.arb_tau] * 2)
    n = 20
    Acl = np.zeros((n, n))
    Acl[:14, :14] = A
    Acl[:14, 14:] = B
    Acl[14:, 14:] = -np.diag(1.0 / tau)
    Lam = np.diag(1.0 / tau)
    if K.shape[1] == 14:
        Kx = np.hstack([K, np.zeros((6, 6))])  # the thesis gain ignores the actuator states
        Xf = np.vstack([X, np.zeros((6, 2))])
    else:
        Kx, Xf = K, X
    # u = -Kx z + (U + Kx Xf) w_m ; F' = Lam (u - F)
    Acl[14:, :] += -Lam @ Kx
    Bcl = np.zeros((n, 10))
    Bcl[:14, :8] = Bw
    Bcl[:14, 8:] = Bm
    Bcl[14:, 8:] = Lam @ (U + Kx @ Xf)
    Ccl = np.vstack([np.eye(14, n), Acl[[1, 3, 5], :], -Kx])
    Dcl = np.zeros((Ccl.shape[0], 10))
    Dcl[14:17] = Bcl[[1, 3, 5]]
    Dcl[17:, 8:] = U + Kx @ Xf
    from plant.linear_model import DISTURBANCE_NAMES
    from plant.signals import STATE_NAMES
    return control.ss(Acl, Bcl, Ccl, Dcl,
                      inputs=DISTURBANCE_NAMES + ["a_x", "a_y"],
                      outputs=STATE_NAMES + ["heave_acc", "roll_acc", "pitch_acc"]
                      + ["u_damp_fl", "u_damp_fr", "u_damp_rl", "u_damp_rr", "u_arb_front", "u_arb_rear"],
                      states=STATE_NAMES + ["F_damp_fl", "F_damp_fr", "F_damp_rl", "F_damp_rr",
                                            "F_arb_front", "F_arb_rear"],
                      name="lqr_closed_loop")


def ideal_closed_loop(artifact: DesignArtifact, params: VehicleParams) -> np.ndarray:
    """A of the closed loop of the 14-state car with the feedback acting instantly (no actuator lags)."""
    K = np.asarray(artifact.matrices["K"])[:, :14]
    A, B, _, _ = _car(params)
    return A - B @ K


def summary(artifact: DesignArtifact) -> dict:
    """What ``cosim synthesize`` prints: poles (max real part), gain norm, synthesis time, weights."""
    info = artifact.info
    return {
        "controller": artifact.controller,
        "design_model": info.get("design_model"),
        "max_real_pole_design": info.get("max_real_pole_design"),
        "max_real_pole_with_actuators": info.get("max_real_pole_with_actuators"),
        "gain_norm": info.get("gain_norm", float(np.linalg.norm(artifact.matrices["K"], 2))),
        "synthesis_time_s": info.get("synthesis_time_s"),
        "status": "ok",
        "weights": info.get("weights"),
    }


__all__ = ["DESIGN_VERSION", "DEFAULT_WEIGHTS", "design_inputs", "design", "design_model", "cost_matrices",
           "lqr_state_derivative", "feedforward_maps", "LqrCaController", "linear_closed_loop",
           "ideal_closed_loop", "summary"]
