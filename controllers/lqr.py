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
* ``"arb-command"``: the car with the two ARB commands as integrator states (16 states [x, u_a]); the inputs
  are the damper forces and the ARB command *rates* v_a = u_a', and Q1 (3.5) weights that rate
  (``q1["arb_rate"]``, normalised by the actuator's 20 kN/s) while R's ARB entries move to Q2 on u_a.  The
  design then knows that the ARB command cannot jump: the tuned thesis-model LQR asks for ARB moves faster than
  the actuator's rate in 23 % (class C road) to 39 % (class D) of samples (``benchmarks/arb_rate_requests.py``;
  Skyhook, ADD, SH-ADD under 1 %).  At run time u_a is integrated from the designed rate and is the command sent
  after the rate limit.  Tried, not shipped (``benchmarks/results/lqr-arb-command.md``): the rate weight brings
  the random-road W_e roll towards the baselines but moves the one-sided bump's roll from the ARBs to damper
  forces the semi-active dampers cannot deliver, and a CMA-ES run on this model (100 evaluations) stayed above
  the shipped thesis-model score.
* ``"actuator"`` (tried, not used): the car augmented with the first-order actuator lags (20 states [x, F_d, F_a]),
  Q1 also on the ARB force rate F_a', the actuator states estimated at run time from the commands sent.  It made
  things worse: with no Q2 on F_a the ARB force becomes a nearly free, integrator-like state, the quasi-static
  road-roll gain grows to 1.65 rad per m of left-road lift, and two-bumps roll RMS is +103 % against passive.

Findings (``benchmarks/tune_lqr.py``; all four scenarios on the nonlinear vehicle with actuator dynamics).
With the thesis's balance (R on the ARB at beta = 1, i.e. u_max = 3095 N) the loop is excellent in the turn,
the ramp and the sine with dwell, but on two-bumps it asks for ~7 kN of ARB force (skyhook-like
roll: its DC gain from left-road lift to ARB force is ~49 kN/m, a 0.15 m bump), saturates both ARBs (front
+3095 N against rear -3095 N), overshoots the road roll and swings back: roll rate -18 % and W_e roll
acceleration -114 % against passive.  The same happens with near-ideal (200 Hz, rate-unlimited) actuators, and
the linear closed loop with the 30 Hz / 5 Hz lags stays stable (max Re -1.37): the thesis's 'oscillation with
actuator dynamics' is a saturation effect (the ARB force limit and the CA reallocation into it), not the lags.
Lowering the gains of the ARB path (beta_arb = 10, one weight set for every scenario) keeps the ARBs inside their
authority and improves every scenario's roll and roll rate (two-bumps roll 45 %, roll rate 51 %, W_e roll 59 %);
W_k vertical stays ~4 % worse than passive on two-bumps whatever the heave weights tried (Q1 heave_acc 6, heave
position 0.1, damper beta 0.5-3, more wheel-velocity weight all made it no better).

Measured disturbance feedforward (the thesis feeds a_x, a_y to its controllers, 5.5.2).  The feedback regulates
the state to the equilibrium of the current measured accelerations rather than to zero:
u = U w_m - K (x - X w_m), where for a_y (X_y, U_y) is the equilibrium of the design model with zero roll
angle, zero damper forces (a damper cannot hold a static force) and the roll moment M h a_y shared equally by the
front and rear ARB (16 linear equations); for a_x it is the free pitched equilibrium (U_x = 0): the ARBs
produce no pitch moment and the dampers none in steady state, so fighting the static pitch would only spend the
dampers' authority (pitch is low priority, Table 5.1).

ISO comfort objective (issue 11, ``weights["iso"]``).  Frequency-shaped LQR: the ISO 2631-1 weightings
(Annex A, :func:`controllers.weights.iso2631_design_filter`: W_k on the heave acceleration, W_e on the roll
and pitch accelerations) become controller states x_f, driven by the body accelerations of the design model
a = C_a x + D_a u + D_m w_m (the rows heave_rate', roll_rate', pitch_rate' of the model);
the cost adds int sum_i (alpha_i / a_max,i)^2 (W_i a_i)^2 dt to (3.5).  The augmented state xi = [x, x_f],
xi' = A_xi xi + B_xi u; the gain K = [K_x, K_f] is the LQR of the augmented problem (cross terms included).
At run time x_f is integrated (ZOH of the filters) from the model's accelerations evaluated with the measured
states and the actuator forces the car delivers (copies of the damper and ARB lags, as for the actuator model).
A steady a_y, a_x gives zero filter states (the weightings block DC), so the feedforward keeps X_f = 0.

Allocation (``weights["allocation"]``):

* ``"thesis"``: CA1 + CA2 (Fig. 5.3), unchanged.
* ``"qp"``: the ARB commands are the LQR's (saturated); the four damper forces minimise the Hamiltonian of the
  LQR over what the semi-active dampers can deliver, (F - F*)^T R~_dd (F - F*) with F_p in [c_min v_p, c_max v_p]
  (:func:`controllers.allocation.qp_damping`); the target F* is the LQR request plus the correction for the
  ARB force the 5 Hz actuator has not yet delivered, F* = c^0 v + g u_d - R~_dd^-1 R~_da (F^_arb - u_arb)
  (the Hamiltonian minimised over the dampers with the ARBs at their delivered force).  ``damper_boost`` g
  scales the damper request (g > 1 pushes the clipped law towards the on-off Skyhook-like limit).
  ``arb_lag_share`` s (optional, absent = 1) scales the ARB-lag correction, F* = c^0 v + g u_d - s R~_dd^-1 R~_da
  (F^_arb - u_arb).  The LQR gain gives the dampers almost no roll (R prices an ARB newton at 1/50 of a damper
  newton), so on a rough road their roll force is this correction alone; s > 1 has them make up more of what the
  5 Hz, 20 kN/s actuator has not delivered (``benchmarks/results/actuator-path-swap.md``).  In a manoeuvre the gap
  is the a_y feed-forward's large, slow roll moment, which clipped damper forces cannot hold and chase at the cost
  of heave and pitch (sine with dwell W_k 1.20 -> 1.35 at s = 1.5).  So ``arb_lag_gate`` a_g (optional) fades the
  extra share out with the measured lateral acceleration, s(a_y) = 1 + (s - 1) max(0, 1 - |a_y| / a_g)
  (:func:`controllers.allocation.arb_lag_share`): gain scheduling on a measured signal, one law for every scenario.
  ``arb_lag_cornering`` s_c (optional, absent = 1) is the share the fade ends at.

Tuned weight set (issue 11, ``controllers/tuned/lqr-ca.json``, ``benchmarks/tune_comfort.py``): CMA-ES over 12
log-scaled scalars (ISO W_k / W_e roll / W_e pitch weights, Q2 roll, roll rate, heave rate, pitch rate, suspension
deflection, R damper, R ARB, R ARB warp, damper boost), 140 closed-loop evaluations of all ten built-in
scenarios.  What it found (benchmarks/results/targets.md, targets-lqr-ca.md, pareto-lqr-ca.png): the "qp" allocation is
worth 5/18 vertical+roll pairs at or below the best baseline against 0/18 for CA1+CA2 with the same gains (3/18
for the thesis-structure LQR); the W_e pitch target holds (<= 1.17); the worst vertical/roll ratio is 1.20
(sine with dwell and ramp W_k, E road W_k), and no candidate the tuner evaluated has both >= 15/18 wins and a
worst ratio <= 1.15: the wins come at the price of the worst case (13/18 wins with a worst ratio of 1.63).
A heavy ARB warp penalty keeps the ARB path off its limits on one-sided bumps.  With the ARB commands rate limited
that run was continued (``cosim tune --start``, 80 evaluations, 16 min; 4/18 wins, worst 1.22), and the set shipped
next was its compass-search polish (``cosim tune --method compass``, 287 evaluations, 49 min; 6/18 wins, worst 1.20,
objective 1.92 -> 1.73; ``benchmarks/results/tune-lqr-ca-compass.md``).  The shipped set adds the allocation's
ARB-lag share and its a_y gate to that point (``cosim tune --design-model arb-lag-share --method compass``, 169
evaluations, 22 min; 10/18 wins, worst 1.15, objective 1.73 -> 1.22;
``benchmarks/results/tune-lqr-ca-arb-lag-share.md``).

Run time (1 ms)
---------------
u = U w_m - K (x - X w_m); damper force request F_des,p = c^0 zdef,p' + g u_d,p (nominal part plus the LQR
deviation), then CA1 + CA2 (``allocate(..., reallocate=True)``, Fig. 5.3) or the ``"qp"`` allocation; the ARB
commands then pass the actuator's rate limit (:class:`controllers.allocation.ArbRateLimit`).
"""
from __future__ import annotations

import json
import math
import time
from typing import Sequence

import control
import numpy as np

from plant.linear_model import _deflection_maps, corner_matrix, full_car_model
from plant.params import VehicleParams, ride_parameters
from plant.signals import MEASUREMENTS

from .allocation import (
    ALLOCATIONS,
    ArbRateLimit,
    BoxQp,
    allocate,
    arb_lag_share,
    damper_force_box,
    end_stop_damping,
    qp_coefficient,
    qp_damping,
)
from .artifact import DesignArtifact, _jsonable
from .tuning import artifact_record, load_tuned, record_digest
from .weights import iso2631_design_filter

DESIGN_VERSION = "lqr-3"

DEG = math.pi / 180.0

# (3.4) normalisation: largest desired response x_max / input u_max, and relative weights alpha / beta.
# The thesis-structure weight set (CA1 + CA2, no ISO filters): reproduces the thesis-structure figures.
THESIS_WEIGHTS: dict = {
    "model": "thesis",
    # Q2 on the states: (alpha, x_max)
    "q2": {
        "heave": (1.0, 0.05), "heave_rate": (1.0, 0.5),
        "roll": (1.0, 1.0 * DEG), "roll_rate": (3.0, 5.0 * DEG),
        "pitch": (0.3, 1.0 * DEG), "pitch_rate": (0.3, 5.0 * DEG),
        "wheel_z": (0.1, 0.05), "wheel_v": (0.1, 1.0),
        # suspension travel (issue 11): the four deflections z_p - z_t,p; alpha 0 = not weighted
        "deflection": (0.0, 0.05),
    },
    # Q1 on the state derivatives: body accelerations high, pitch acceleration low (5.5.1); ARB force rate
    "q1": {
        "heave_acc": (3.0, 1.0), "roll_acc": (3.0, 1.0), "pitch_acc": (0.3, 1.0),
        "damper_rate": (0.0, 1.0e5), "arb_rate": (1.0, 2.0e4),
    },
    # R on the inputs: (beta, u_max)
    "r": {"damper": (1.0, 1000.0), "arb": (10.0, 3095.0), "arb_warp": (0.0, 3095.0)},
    "feedforward": True,
    "roll_share_front": 0.5,
    # ISO 2631 objectives (frequency-shaped LQR): (alpha, a_max); alpha = 0 leaves the filter out
    "iso": {"heave_wk": (0.0, 1.0), "roll_we": (0.0, 1.0), "pitch_we": (0.0, 1.0)},
    "allocation": "thesis",
    "damper_boost": 1.0,
    # the "qp" allocation's share of the ARB force gap and the |a_y| that fades it out: the Hamiltonian's own
    # share, no fading (stated here so that a full weight set given as overrides, like this one, sets them)
    "arb_lag_share": 1.0, "arb_lag_gate": 0.0,
    # optional "arb_lag_cornering": the share beyond the a_y gate (absent = 1, the Hamiltonian's own)
    # optional "damper_roll_factor": R of each axle's left-right damper force difference over R of its sum
    # (absent = 1; cost_matrices)
    # optional "damper_roll_highpass": (h, f_c) a high-pass weight on each axle's left-right damper force
    # difference above f_c [Hz] (absent or h = 0 = off; shaping_filters)
    # optional "end_stop_margin_m": travel guard (controllers.allocation.end_stop_damping), c_max on a corner
    # within this distance of its bump / rebound stop and moving towards it; absent or 0 = off
}

#: weight keys a weight set may add (absent = off; not in THESIS_WEIGHTS)
OPTIONAL_WEIGHTS: tuple[str, ...] = ("end_stop_margin_m", "arb_lag_cornering", "damper_roll_factor",
                                     "damper_roll_highpass")

#: the tuning record of the shipped weight set (benchmarks/tune_comfort.py --write), None before any tuning
TUNING: dict | None = load_tuned("lqr-ca")


def _merge(base: dict, overrides: dict | None) -> dict:
    w = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for k, v in (overrides or {}).items():
        if isinstance(v, dict):
            w[k].update(v)
        else:
            w[k] = v
    return w


#: the default weight set, one for every scenario (7.2; the scenario is never read): the tuned one (issue 11)
#: when controllers/tuned/lqr-ca.json exists, else the thesis-structure set
DEFAULT_WEIGHTS: dict = _merge(THESIS_WEIGHTS, TUNING["best"]["weights"]) if TUNING else _merge(THESIS_WEIGHTS, {})


#: the keys of every full weight set, since the first tuning records (a record's weights name them all)
_FULL_SET_KEYS = frozenset({"model", "q2", "q1", "r", "feedforward", "roll_share_front", "iso", "allocation",
                            "damper_boost"})


def _weights(overrides: dict | None) -> dict:
    """``overrides`` on the default (tuned) set; a full weight set (a tuning record's) on the thesis-structure set
    instead, so that a key added since the record was written (the ARB-lag share) keeps its neutral value there
    rather than taking the shipped one."""
    if overrides and _FULL_SET_KEYS <= set(overrides):
        return _merge(THESIS_WEIGHTS, overrides)
    return _merge(DEFAULT_WEIGHTS, overrides)


def _is_default(w: dict) -> bool:
    return json.dumps(_jsonable(w), sort_keys=True) == json.dumps(_jsonable(DEFAULT_WEIGHTS), sort_keys=True)


_ISO_SIGNALS = (("heave_wk", "Wk", 0), ("roll_we", "We", 1), ("pitch_we", "We", 2))  # (key, weighting, acc row)

#: the shaping filters' inputs: the three body accelerations (rows 0-2), then, with a damper-roll high-pass,
#: each axle's left-right damper force difference F_l - F_r (rows 3, 4)
_DAMPER_ROLL_ROWS = (("damper_roll_front", 3, (0, 1)), ("damper_roll_rear", 4, (2, 3)))


def shaping_filters(weights: dict):
    """The shaping filters of a weight set: list of (key, input row, StateSpace, weight).

    The ISO 2631-1 weightings on the body accelerations (rows 0-2) and, with the optional weight
    ``"damper_roll_highpass"`` (h, f_c), a first-order high-pass s / (s + 2 pi f_c) on each axle's left-right
    damper force difference (rows 3, 4) with weight h q(r_damper) / 2: the roll and warp a damper-roll factor
    f < 1 makes cheap stay cheap below f_c and cost (f + h) times the heave force above it.
    """
    out = []
    for key, name, row in _ISO_SIGNALS:
        alpha, a_max = weights["iso"][key]
        if alpha > 0:
            out.append((key, row, iso2631_design_filter(name), (alpha / a_max) ** 2))
    h, f_c = weights.get("damper_roll_highpass", (0.0, 1.0))
    if not (h >= 0 and f_c > 0):
        raise ValueError(f"lqr-ca weight damper_roll_highpass: ({h}, {f_c}) needs a size >= 0 and a corner > 0 Hz")
    if h > 0:
        w_c = 2 * np.pi * f_c
        alpha, u_max = weights["r"]["damper"]
        for key, row, _ in _DAMPER_ROLL_ROWS:
            out.append((key, row, control.ss([[-w_c]], [[1.0]], [[-w_c]], [[1.0]]), h * (alpha / u_max) ** 2 / 2))
    return out


def _n_shaping_inputs(filters) -> int:
    """3 (the body accelerations), or 5 when a damper-roll high-pass reads the damper force differences."""
    return 5 if any(row > 2 for _, row, _, _ in filters) else 3


def _shaping_inputs(A, B, Bm, filters):
    """(C_s, D_s, D_ms): the shaping filters' inputs s = C_s x + D_s u + D_ms w_m of a model (A, B, B_m)."""
    rows = _n_shaping_inputs(filters)
    acc_rows = [1, 3, 5]
    Cs, Ds, Dms = np.zeros((rows, A.shape[1])), np.zeros((rows, B.shape[1])), np.zeros((rows, Bm.shape[1]))
    Cs[:3], Ds[:3], Dms[:3] = A[acc_rows], B[acc_rows], Bm[acc_rows]
    if rows == 5:
        for _, row, (left, right) in _DAMPER_ROLL_ROWS:
            Ds[row, left], Ds[row, right] = 1.0, -1.0
    return Cs, Ds, Dms


def shaped_problem(A, B, Bm, Q1, Q2, R, filters):
    """The frequency-shaped LQR problem: augmented (A, B, B_m) and the cost (Q~, R~, N~) with the filters.

    Filter i, driven by the shaping input s_i = C_s,i x + D_s,i u + D_ms,i w_m, has the output
    z_i = C_f x_f + D_f s_i (the ISO filters are strictly proper, D_f = 0) and adds its weight times z_i^2 to the
    cost (the w_m part of z_i, a measured disturbance, is left out of the cost as in (3.5)).
    """
    n, m = B.shape
    Ca, Da, Dm = _shaping_inputs(A, B, Bm, filters)
    nf = sum(f.nstates for _, _, f, _ in filters)
    N = n + nf
    Aa = np.zeros((N, N))
    Ba = np.zeros((N, m))
    Bma = np.zeros((N, Bm.shape[1]))
    Aa[:n, :n], Ba[:n], Bma[:n] = A, B, Bm
    Cz, Dz, wz = [], [], []
    off = n
    for _, row, f, q in filters:
        k = f.nstates
        Af, Bf, Cf = np.asarray(f.A), np.asarray(f.B)[:, 0], np.asarray(f.C)[0]
        Df = float(np.asarray(f.D)[0, 0])
        sl = slice(off, off + k)
        Aa[sl, sl] = Af
        Aa[sl, :n] = np.outer(Bf, Ca[row])
        Ba[sl] = np.outer(Bf, Da[row])
        Bma[sl] = np.outer(Bf, Dm[row])
        cz = np.zeros(N)
        cz[sl] = Cf
        cz[:n] += Df * Ca[row]
        Cz.append(cz)
        Dz.append(Df * Da[row])
        wz.append(q)
        off += k
    # (3.5) on the car part, extended with zeros for the filter states
    Qt = np.zeros((N, N))
    Qt[:n, :n] = A.T @ Q1 @ A + Q2
    Nt = np.zeros((N, m))
    Nt[:n] = A.T @ Q1 @ B
    Rt = B.T @ Q1 @ B + R
    if Cz:
        Cz, Dz, W = np.array(Cz), np.array(Dz), np.diag(wz)
        Qt += Cz.T @ W @ Cz
        Nt += Cz.T @ W @ Dz
        Rt += Dz.T @ W @ Dz
    return Aa, Ba, Bma, 0.5 * (Qt + Qt.T), 0.5 * (Rt + Rt.T), Nt


def design_inputs(params: VehicleParams, sample_time: float = 1e-3, weights: dict | None = None) -> dict:
    """Everything the design depends on: ride parameters, weights, sample time and the design-code version."""
    w = _weights(weights)
    out = {"version": DESIGN_VERSION, "params": ride_parameters(params), "sample_time": sample_time, "weights": w}
    if TUNING is not None and _is_default(w):
        out["tuning_record"] = record_digest(TUNING)  # the artifact embeds the record: a new record, a new artifact
    return out


def _car(p: VehicleParams):
    sys = full_car_model(p, nominal_damping=True, passive_arb=False)
    A = np.asarray(sys.A)
    B = np.asarray(sys.B[:, :6])
    Bm = np.asarray(sys.B[:, 14:16])
    Bw = np.asarray(sys.B[:, 6:14])
    return A, B, Bm, Bw


def design_model(p: VehicleParams, model: str = "thesis"):
    """(A, B, B_m) of the design model: the car (14 states), with the ARB commands (16) or the actuator lags (20)."""
    A, B, Bm, _ = _car(p)
    if model == "thesis":
        return A, B, Bm
    if model == "arb-command":  # [x, u_a]' = [A x + B_d u_d + B_a u_a + B_m w_m, v_a]
        Az = np.zeros((16, 16))
        Az[:14, :14], Az[:14, 14:] = A, B[:, 4:6]
        Bz = np.zeros((16, 6))
        Bz[:14, :4], Bz[14:, 4:] = B[:, :4], np.eye(2)
        return Az, Bz, np.vstack([Bm, np.zeros((2, 2))])
    if model != "actuator":
        raise ValueError(f"unknown LQR design model {model!r} (use 'thesis', 'arb-command' or 'actuator')")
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


#: the quadratic form of the difference of two forces, [a, b] _DIFFERENCE [a, b]^T = (a - b)^2
_DIFFERENCE = np.array([[1.0, -1.0], [-1.0, 1.0]])


def cost_matrices(p: VehicleParams, weights: dict | None = None):
    """Q1, Q2, R of (3.5), diagonal, normalised as (3.4)."""
    w = _weights(weights)
    n = {"thesis": 14, "arb-command": 16}.get(w["model"], 20)

    def q(alpha_xmax):
        a, xm = alpha_xmax
        return (a / xm) ** 2

    q2 = w["q2"]
    d2 = [q(q2["heave"]), q(q2["heave_rate"]), q(q2["roll"]), q(q2["roll_rate"]), q(q2["pitch"]),
          q(q2["pitch_rate"])] + [q(q2["wheel_z"])] * 4 + [q(q2["wheel_v"])] * 4
    Q2 = np.diag(d2)
    defl = q2.get("deflection", (0.0, 1.0))
    if defl[0] > 0:  # suspension travel to the bump stops: q sum_p (z_p - z_t,p)^2 (4.2)
        Dm = _deflection_maps(p)[0]
        Q2[:14, :14] += q(defl) * Dm.T @ Dm
    d1 = np.zeros(n)
    q1 = w["q1"]
    d1[1], d1[3], d1[5] = q(q1["heave_acc"]), q(q1["roll_acc"]), q(q1["pitch_acc"])
    if n == 20:
        Q2 = np.pad(Q2, ((0, 6), (0, 6)))
        d1[14:18] = q(q1["damper_rate"])
        d1[18:20] = q(q1["arb_rate"])
    r = w["r"]
    R = np.diag([q(r["damper"])] * 4 + [q(r["arb"])] * 2)
    # optional "damper_roll_factor" f: the left-right antisymmetric part of each axle's damper forces (roll and
    # warp) costs f times the symmetric part (heave and pitch); f < 1 lets the gain ask the dampers for roll
    f = w.get("damper_roll_factor", 1.0)
    if not f > 0:
        raise ValueError(f"lqr-ca weight damper_roll_factor: {f} is not > 0 (R must stay positive definite)")
    if f != 1.0:
        for axle in (slice(0, 2), slice(2, 4)):  # 0.5 _DIFFERENCE: the projector on F_left - F_right
            R[axle, axle] -= (1.0 - f) * q(r["damper"]) * 0.5 * _DIFFERENCE
    # opposite front/rear ARB forces (warp) roll the body no more and load the actuators: (F_f - F_r)^2 penalty
    R[4:6, 4:6] += q(r.get("arb_warp", (0.0, 1.0))) * _DIFFERENCE
    if n == 16:  # the ARB force is the state u_a: its R block moves to Q2; Q1 weights its rate v_a = u_a'
        Q2 = np.pad(Q2, ((0, 2), (0, 2)))
        Q2[14:, 14:] = R[4:6, 4:6]
        R[4:6, 4:6] = 0.0
        d1[14:16] = q(q1["arb_rate"])
    return np.diag(d1), Q2, R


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
    """Synthesise the LQR (3.5) (frequency-shaped when ISO filters are on) and the feedforward maps."""
    started = time.perf_counter()
    w = _weights(weights)
    if w["allocation"] not in ALLOCATIONS:
        raise ValueError(f"unknown allocation {w['allocation']!r} (use one of {ALLOCATIONS})")
    A, B, Bm = design_model(params, w["model"])
    Q1, Q2, R = cost_matrices(params, w)
    filters = shaping_filters(w) if w["model"] in ("thesis", "arb-command") else []
    if filters:
        Aa, Ba, Bma, Qt, Rt, Nt = shaped_problem(A, B, Bm, Q1, Q2, R, filters)
        K, P, E = (np.asarray(v) for v in control.lqr(Aa, Ba, Qt, Rt, Nt))
    else:
        Aa = A
        K, P, E, (Qt, Rt, Nt) = lqr_state_derivative(A, B, Q1, Q2, R)
    Ac, Bc, Bmc, _ = _car(params)
    # the equilibria of the model whose inputs are forces: the car itself for arb-command (below: its ARB force
    # becomes a state equilibrium)
    ff_model = (Ac, Bc, Bmc) if w["model"] == "arb-command" else (A, B, Bm)
    if w["feedforward"]:
        X, U = feedforward_maps(params, *ff_model, w["roll_share_front"])
    else:
        X, U = np.zeros((ff_model[0].shape[0], 2)), np.zeros((6, 2))
    if w["model"] == "arb-command":  # the equilibrium ARB force is a state; its rate is 0 there
        X, U = np.vstack([X, U[4:6]]), np.vstack([U[:4], np.zeros((2, 2))])
    nf = Aa.shape[0] - A.shape[0]
    X = np.vstack([X, np.zeros((nf, 2))])  # a steady a_x, a_y leaves the (DC-blocking) ISO filters at rest
    elapsed = time.perf_counter() - started
    info = {
        "weights": w,
        "design_model": w["model"],
        "iso_filters": [k for k, _, _, _ in filters],
        "n_filter_states": nf,
        "allocation": w["allocation"],
        "damper_boost": float(w["damper_boost"]),
        **({k: float(w[k]) for k in ("arb_lag_share", "arb_lag_gate", "arb_lag_cornering") if k in w}),
        "synthesis_time_s": elapsed,
        "closed_loop_poles_design": [complex(e) for e in E],
        "max_real_pole_design": float(np.max(E.real)),
        "gain_norm": float(np.linalg.norm(K, 2)),
        "sample_time": sample_time,
        "version": DESIGN_VERSION,
    }
    if TUNING is not None and _is_default(w):
        info["tuning"] = artifact_record(TUNING)
    mats = {"K": K, "P": P, "X": X, "U": U, "A": A, "B": B, "Q1": Q1, "Q2": Q2, "R": R,
            "Qt": Qt, "Rt": Rt, "Nt": Nt}
    if filters:
        Af = Aa[A.shape[0]:, A.shape[0]:]
        Bf = _filter_input_matrix(filters)
        d = control.ss(Af, Bf, np.eye(nf), np.zeros((nf, Bf.shape[1]))).sample(sample_time, method="zoh")
        # the filters' inputs (body accelerations, damper force differences) from the car's states and
        # delivered forces (the car rows of any model)
        Cs, Ds, Dms = _shaping_inputs(Ac, Bc, Bmc, filters)
        mats.update({"Af_d": np.asarray(d.A), "Bf_d": np.asarray(d.B), "Ca": Cs, "Da": Ds, "Dma": Dms,
                     "Aa": Aa, "Ba": Ba})
        if Cs.shape[0] > 3:
            # the damper-roll high-pass is a controller state: it filters what the gain asks (the design's u),
            # not the delivered force, so that the loop through it is the designed one (s_hp = Du_s u)
            Dus = np.zeros_like(Ds)
            Dus[3:], Ds[3:] = Ds[3:], 0.0
            mats["Du_s"] = Dus
    art = DesignArtifact("lqr-ca", mats, info)
    try:
        cl = linear_closed_loop(art, params)
        art.info["max_real_pole_with_actuators"] = float(np.max(np.linalg.eigvals(cl.A).real))
    except Exception:  # pragma: no cover - reporting only
        pass
    return art


def design_with(params: VehicleParams, weights: dict, sample_time: float = 1e-3) -> DesignArtifact:
    """:func:`design` with weight overrides (JSON form, as the tuner writes them): the tuning entry point."""
    return design(params, sample_time, weights=weights)


_IDX_STATES = [MEASUREMENTS.index(n) for n in MEASUREMENTS[:14]]
_IDX_DEFL_RATE = [MEASUREMENTS.index(f"defl_rate_{c}") for c in ("fl", "fr", "rl", "rr")]
_IDX_AX = MEASUREMENTS.index("a_x")
_IDX_AY = MEASUREMENTS.index("a_y")


class LqrCaController:
    """Run-time law of the LQR + control allocation (Fig. 5.3), sampled at ``sample_time``.

    u = U w_m - K (xi - X w_m), xi = [x, x_f] (x_f: the ISO filter states of a frequency-shaped design);
    F_des = c^0 zdef' + g u_d -> CA1 + CA2 (``"thesis"``) or the Hamiltonian allocation (``"qp"``).
    The actuators are not measured: copies of the damper coefficient lag and of the ARB lag with its force and
    rate limits, driven by the commands sent, estimate the delivered forces (for the actuator-augmented design's
    states, the ISO filters' accelerations and the ``"qp"`` ARB correction).
    """

    def __init__(self, artifact: DesignArtifact, params: VehicleParams, sample_time: float = 1e-3) -> None:
        self.sample_time = sample_time
        m = artifact.matrices
        info = artifact.info
        self._K = np.asarray(m["K"], dtype=float)
        self._X = np.asarray(m["X"], dtype=float)
        self._U = np.asarray(m["U"], dtype=float)
        self._n = self._K.shape[1]
        self._nf = int(info.get("n_filter_states", 0))
        self._augmented = info.get("design_model", "thesis") == "actuator"
        self._arb_command = info.get("design_model", "thesis") == "arb-command"
        self._nc = 16 if self._arb_command else 14  # car (and ARB command) states before the filter states
        self._allocation = info.get("allocation", "thesis")
        self._boost = float(info.get("damper_boost", 1.0))
        if self._nf:
            ts = float(info.get("sample_time", sample_time))
            if abs(ts - sample_time) > 1e-12:
                raise ValueError(f"lqr-ca: ISO filters discretised at {ts} s, not {sample_time} s")
            self._Afd, self._Bfd = np.asarray(m["Af_d"]), np.asarray(m["Bf_d"])
            self._Ca, self._Da, self._Dma = np.asarray(m["Ca"]), np.asarray(m["Da"]), np.asarray(m["Dma"])
            self._Dus = np.asarray(m["Du_s"]) if "Du_s" in m else None  # the damper-roll high-pass inputs
        if self._allocation == "qp":
            Rt = np.asarray(m["Rt"], dtype=float)
            self._metric = BoxQp(Rt[:4, :4])
            # the damper request for the delivered ARB force instead of the one the design assumed: with the
            # ARB force an input, the Hamiltonian's R~_dd^-1 R~_da; with it a state (arb-command), its gain K_da
            self._arb_correction = (self._K[:4, 14:16] if self._arb_command
                                    else np.linalg.solve(Rt[:4, :4], Rt[:4, 4:6]))
            self._lag_share = float(info.get("arb_lag_share", 1.0))
            self._lag_gate = float(info.get("arb_lag_gate", 0.0))
            self._lag_cornering = float(info.get("arb_lag_cornering", 1.0))
        if self._allocation == "qp-joint":
            self._metric6 = BoxQp(np.asarray(m["Rt"], dtype=float))
        p = params
        self._end_margin = float(info.get("weights", {}).get("end_stop_margin_m", 0.0))
        self._gaps = (p.bump_gap_compression, p.bump_gap_rebound)
        self._corner = np.asarray(corner_matrix(p))  # zdef = T [z, theta, phi] - z_t (4.2)
        self._c_min, self._c_max, self._c0 = p.damper_c_min, p.damper_c_max, p.c_nominal
        self._f_max = p.arb_force_max
        self._ad = 1.0 - math.exp(-sample_time / p.damper_tau)
        self._aa = 1.0 - math.exp(-sample_time / p.arb_tau)
        self._rate_step = p.arb_force_rate_max * sample_time
        self._arb_limit = ArbRateLimit(p.arb_force_rate_max, sample_time)
        self.reset()

    def reset(self) -> None:
        """Actuator estimates back to the nominal state (c^0, zero ARB force), ISO filters at rest."""
        self._c_hat = np.full(4, self._c0)
        self._f_hat = np.zeros(2)
        self._x = np.zeros(self._n)
        self._u_arb = np.zeros(2)  # the ARB commands last sent (the arb-command design's states u_a)
        self._arb_limit.reset()
        # the last step's damper force deviations before the allocation: the gain's g u_d, and with the "qp"
        # allocation's ARB-lag share the request the allocation was handed (for tracing; the law never reads them)
        self.gain_request = np.zeros(4)
        self.damper_request = np.zeros(4)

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
        if self._arb_command:
            x[14:16] = self._u_arb
        u = self._U @ wm - self._K @ (x - self._X @ wm)
        nc = self._nc
        if self._nf:
            # body accelerations of the model with the forces the car delivers now -> ISO filter states
            delivered = np.concatenate([(self._c_hat - self._c0) * v, self._f_hat])
            acc = self._Ca @ x[:14] + self._Da @ delivered + self._Dma @ wm
            if self._Dus is not None:  # the high-pass on the gain's own left-right damper force difference
                acc = acc + self._Dus @ u
            x[nc:] = self._Afd @ x[nc:] + self._Bfd @ acc
        if self._arb_command:  # u[4:6] is the ARB command rate: the request is the integrated command
            arb_assumed = self._u_arb
            u[4:6] = self._u_arb + self.sample_time * u[4:6]
        else:
            arb_assumed = u[4:6]
        ud = self._boost * u[:4] if self._boost != 1.0 else u[:4]
        # g u_d, and the deviation from c^0 zdef' handed to the allocation (read by benchmarks' tracers)
        self.gain_request = self.damper_request = ud
        if self._allocation == "qp":
            share = arb_lag_share(self._lag_share, self._lag_gate, float(wm[1]), self._lag_cornering)
            ud = ud - share * (self._arb_correction @ (self._f_hat - arb_assumed))
            self.damper_request = ud
            f_des = self._c0 * v + ud
            c = qp_damping(f_des.tolist(), v.tolist(), self._metric, self._c_min, self._c_max, c_nominal=self._c0)
            fm = self._f_max
            cmd = c + [min(max(float(u[4]), -fm), fm), min(max(float(u[5]), -fm), fm)]
        elif self._allocation == "qp-joint":
            f_des = (self._c0 * v + ud).tolist()
            fm = self._f_max
            lo, hi = zip(*(damper_force_box(vp, self._c_min, self._c_max) for vp in v.tolist()))
            f = self._metric6.solve(f_des + [float(u[4]), float(u[5])], list(lo) + [-fm, -fm], list(hi) + [fm, fm])
            cmd = [qp_coefficient(f[p], float(v[p]), lo[p], hi[p], self._c_min, self._c_max, self._c0)
                   for p in range(4)] + [f[4], f[5]]
        else:
            f_des = self._c0 * v + ud
            cmd = allocate(f_des.tolist(), [u[4], u[5]], v.tolist(), self._c_min, self._c_max, self._f_max,
                           reallocate=True, c_nominal=self._c0)
        if self._end_margin > 0.0:
            defl = (self._corner @ meas[[0, 2, 4]] - meas[6:10]).tolist()
            cmd[:4] = end_stop_damping(cmd[:4], defl, v.tolist(), self._c_max, *self._gaps, self._end_margin)
        cmd[4:6] = self._arb_limit(cmd[4], cmd[5])
        if self._arb_command:
            self._u_arb = np.array(cmd[4:6])
        # actuator model copies (the vehicle's damper lag and ARB lag + limits)
        self._c_hat += self._ad * (np.asarray(cmd[:4]) - self._c_hat)
        for i in range(2):
            target = min(max(cmd[4 + i], -self._f_max), self._f_max)
            d = self._aa * (target - self._f_hat[i])
            self._f_hat[i] += min(max(d, -self._rate_step), self._rate_step)
        return cmd


def linear_closed_loop(artifact: DesignArtifact, params: VehicleParams) -> control.StateSpace:
    """Linear car (4.8) + first-order actuator lags + the continuous state feedback; CA ideal (dampers active).

    States [x (14), F_d (4), F_a (2), (u_a (2): arb-command design), x_f (ISO filters, if any)]; inputs road_z (4),
    road_v (4), a_x, a_y; outputs the 14 car states, the body accelerations (heave, roll, pitch) and the six
    commanded forces u.  ``params`` may differ from the design parameters (robust-stability grid); the ISO filters
    are driven by the car's accelerations with the actuator forces (as the run-time law does).  In an arb-command
    design the ARB commands are the integrator states u_a, u_a' = v_a; with the ``"qp"`` allocation the damper
    rows read the delivered ARB force F_a where the design has u_a (the run-time ARB correction).
    """
    K = np.asarray(artifact.matrices["K"])
    X = np.asarray(artifact.matrices["X"])
    U = np.asarray(artifact.matrices["U"])
    nf = int(artifact.info.get("n_filter_states", 0))
    arb_command = artifact.info.get("design_model") == "arb-command"
    na = 2 if arb_command else 0
    A, B, Bm, Bw = _car(params)
    tau = np.array([params.damper_tau] * 4 + [params.arb_tau] * 2)
    n = 20 + na + nf
    Acl = np.zeros((n, n))
    Acl[:14, :14] = A
    Acl[:14, 14:20] = B
    Acl[14:20, 14:20] = -np.diag(1.0 / tau)
    Lam = np.diag(1.0 / tau)
    if K.shape[1] == 20 and not nf:  # actuator-augmented design
        Kx, Xf = K, X
    else:  # the gain reads the car states (, the ARB commands) and the filter states, not the actuator states
        Kx = np.hstack([K[:, :14], np.zeros((6, 6)), K[:, 14:]])
        Xf = np.vstack([X[:14], np.zeros((6, 2)), X[14:]])
    offset = U + Kx @ Xf  # u = -Kx z + offset w_m
    if arb_command and artifact.info.get("allocation") == "qp":
        Kx = Kx.copy()
        Kx[:4, 18:20], Kx[:4, 20:22] = Kx[:4, 20:22].copy(), 0.0
    Bcl = np.zeros((n, 10))
    Bcl[:14, :8] = Bw
    Bcl[:14, 8:] = Bm
    f0 = 20 + na
    if nf:
        m = artifact.matrices
        Af, Bf = _continuous_filters(artifact)
        Acl[f0:, f0:] = Af
        Acl[f0:, :14] = Bf @ np.asarray(m["Ca"])
        Acl[f0:, 14:20] = Bf @ np.asarray(m["Da"])
        Bcl[f0:, 8:] = Bf @ np.asarray(m["Dma"])
    # F' = Lam (u - F) (dampers; the ARBs too unless arb-command: F_a' = Lam (u_a - F_a), u_a' = v_a)
    law = -Kx, offset
    if arb_command:
        Acl[14:18, :] += Lam[:4, :4] @ law[0][:4]
        Bcl[14:18, 8:] += Lam[:4, :4] @ law[1][:4]
        Acl[18:20, 20:22] += Lam[4:, 4:]
        Acl[20:22, :] += law[0][4:]
        Bcl[20:22, 8:] += law[1][4:]
        Cu = np.vstack([law[0][:4], np.eye(n)[20:22]])
        Du = np.vstack([law[1][:4], np.zeros((2, 2))])
    else:
        Acl[14:20, :] += Lam @ law[0]
        Bcl[14:20, 8:] += Lam @ law[1]
        Cu, Du = law
    if nf and "Du_s" in artifact.matrices:  # the damper-roll high-pass, driven by the commanded damper forces
        Bu = Bf @ np.asarray(artifact.matrices["Du_s"])[:, :4]
        Acl[f0:, :] += Bu @ law[0][:4]
        Bcl[f0:, 8:] += Bu @ law[1][:4]
    Ccl = np.vstack([np.eye(14, n), Acl[[1, 3, 5], :], Cu])
    Dcl = np.zeros((Ccl.shape[0], 10))
    Dcl[14:17] = Bcl[[1, 3, 5]]
    Dcl[17:, 8:] = Du
    from plant.linear_model import DISTURBANCE_NAMES
    from plant.signals import STATE_NAMES
    return control.ss(Acl, Bcl, Ccl, Dcl,
                      inputs=DISTURBANCE_NAMES + ["a_x", "a_y"],
                      outputs=STATE_NAMES + ["heave_acc", "roll_acc", "pitch_acc"]
                      + ["u_damp_fl", "u_damp_fr", "u_damp_rl", "u_damp_rr", "u_arb_front", "u_arb_rear"],
                      states=STATE_NAMES + ["F_damp_fl", "F_damp_fr", "F_damp_rl", "F_damp_rr",
                                            "F_arb_front", "F_arb_rear"] + ["u_arb_front", "u_arb_rear"][:na]
                      + [f"iso_{i}" for i in range(nf)],
                      name="lqr_closed_loop")


def _filter_input_matrix(filters) -> np.ndarray:
    """B_f of the stacked shaping filters, one column per shaping input (:func:`_shaping_inputs`)."""
    nf = sum(f.nstates for _, _, f, _ in filters)
    Bf = np.zeros((nf, _n_shaping_inputs(filters)))
    off = 0
    for _, row, f, _ in filters:
        Bf[off:off + f.nstates, row] = np.asarray(f.B)[:, 0]
        off += f.nstates
    return Bf


def _continuous_filters(artifact: DesignArtifact):
    """Continuous (A_f, B_f) of the shaping filters, rebuilt from the weights."""
    filters = shaping_filters(_weights(artifact.info["weights"]))
    nf = sum(f.nstates for _, _, f, _ in filters)
    Af = np.zeros((nf, nf))
    off = 0
    for _, _, f, _ in filters:
        k = f.nstates
        Af[off:off + k, off:off + k] = np.asarray(f.A)
        off += k
    return Af, _filter_input_matrix(filters)


def ideal_closed_loop(artifact: DesignArtifact, params: VehicleParams) -> np.ndarray:
    """A of the closed loop of the car (and ARB commands) with the feedback acting instantly (no actuator lags)."""
    A, B, _ = design_model(params, "arb-command" if artifact.info.get("design_model") == "arb-command" else "thesis")
    K = np.asarray(artifact.matrices["K"])[:, :A.shape[0]]  # (a frequency-shaped design: the car part of the gain)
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


__all__ = ["DESIGN_VERSION", "DEFAULT_WEIGHTS", "THESIS_WEIGHTS", "shaping_filters", "shaped_problem", "design_inputs",
           "design", "design_model", "cost_matrices", "lqr_state_derivative", "feedforward_maps", "LqrCaController",
           "linear_closed_loop", "ideal_closed_loop", "summary"]
