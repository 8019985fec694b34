"""H-infinity + control allocation (thesis 5.4.2, Fig. 5.4): the design and the run-time law.

Design (offline)
    The generalized plant of :mod:`controllers.generalized_plant` (Fig. 3.5: linear full car with nominal
    damping (5.4), first-order actuator lags, road / a_x / a_y / noise inputs, W_k, (3.31) and W_u weights) is
    solved with ``control.hinfsyn`` (SLICOT sb10ad, Riccati based).  The scaled controller is mapped back to SI
    units: it reads the 14 states and a_x, a_y [SI] and returns the four damper force *deviations* from the
    nominal force c^0 zdef' and the two ARB forces [N].  It is discretised at the sample time with the
    bilinear (Tustin) transform (``StateSpace.sample(method="bilinear")``): Tustin maps the stable left half
    plane into the unit disc and keeps the H-inf frequency response up to the warping
    w_d = 2/T tan(w T/2), negligible below ~50 Hz at T = 1 ms.

Run time (every sample)
    x_k+1 = A_d x_k + B_d y_k,  [F_u; F_arb] = C_d x_k + D_d y_k,
    damper force request F_des = c^0 zdef' + F_u -> CA1 (5.6) -> c in [c_min, c_max];
    ARB force request saturated at the actuator limit (Fig. 5.4: CA2 is not used by H-inf + CA).
    Synthesis time: ~1 s with single-threaded BLAS (OPENBLAS_NUM_THREADS=1), 3-10 s multi-threaded on an idle
    2-core machine, up to ~50 s when other processes load both cores (thread oversubscription in sb10ad's BLAS
    calls); callers that time it should set OPENBLAS_NUM_THREADS=1 before numpy is imported.
    ``reallocate=True`` (CA2 on top) is available for comparison; the tuning (benchmarks/tune_hinf.py) kept
    the variant that is better on the ISO metrics, see ``DEFAULT_REALLOCATE``.

ISO comfort (issue 11)
    ``HinfWeights.heave_weighting = "iso"``: the Annex A W_k (6 states) replaces (5.11) on the heave acceleration;
    ``roll_acc_weighting = "iso"`` puts W_e on the roll acceleration, ``pitch_acc_scale`` > 0 adds W_e on the pitch
    acceleration.  ``allocation = "qp"``: the four damper forces closest to the request in the body-acceleration
    metric G^T diag(alloc) G + reg I (``allocation_metric``), with the ARB force the limited actuator has not
    delivered yet (the anti-windup model's f_act) made up by the dampers; ``damper_boost`` scales the damper
    request, ``arb_lag_share`` s (with its a_y gate ``arb_lag_gate`` and ``arb_lag_cornering``, the share beyond
    the gate) the made-up share, as in LQR + CA (:func:`controllers.allocation.arb_lag_share`); a cornering share
    near 0 buys the turns' W_k and pitch with their roll, searched and not shipped
    (benchmarks/results/hinf-arb-lag-share.md).  The shipped weights are the CMA-ES choice of
    ``benchmarks/tune_comfort.py`` (controllers/tuned/hinf-ca.json; 11 log-scaled scalars, 100 evaluations of the
    ten built-ins, 49.5 min on the loaded 2-core machine): it raises the roll performance a lot (two-bumps W_e roll
    0.39 of the best baseline, ISO roads 0.82-1.12) but not the vertical one (W_k 1.36-1.50 of the best baseline on
    the ISO roads, i.e. about passive): the tuner *lowered* the W_k weight (heave_acc_scale 0.1 -> 1.9 m/s^2),
    because with a heavy W_k the worst-case gain gamma is the road -> heave channel near wheel hop, which no damper
    force of the design model reduces much, and every other channel goes slack.  An H-inf norm bounds the worst
    frequency; the ISO metric is an RMS over the road spectrum: the two objectives disagree in the damper channel.
    ``HinfWeights.heave_road_bound`` > 0 adds a common-mode heave road whose heave peak sits at the body resonance;
    tuned with it (``cosim tune --design-model heave-road``) the dampers do work for heave, but the heave channel
    then sets gamma and the manoeuvre roll goes slack, so it is not the shipped set
    (benchmarks/results/tune-hinf-ca-heave-road.md). ``HinfWeights.ay_feedforward`` adds the LQR's static a_y
    feed-forward U_y (the ARB forces that hold the car level in a steady turn) to the ARB commands, in the
    generalized plant and as the controller's a_y -> ARB gain, so the feedback is designed around a car that no
    longer leans in a steady turn.  With the heave road it keeps the heave-road gains and buys part of the roll
    back, not enough to ship; ``roll_road_bound`` > 0 (a common-mode roll road, left + / right -) makes the ARBs
    hold the body level over one-sided bumps, into the bump stops
    (benchmarks/results/tune-hinf-ca-heave-road-ff.md).  ``deflection_low_frequency_factor`` L > 1 shapes the
    deflection weight (s + L w_c) / (s + w_c): tuned with the heave road and the feed-forward it reached the lowest
    objective (5.80) and lost the most manoeuvre roll (same file). ``HinfWeights.gamma_relax`` > 1 returns the
    central controller at that multiple of the optimal gamma (towards the H2 design of the same plant); on the
    shipped set, 1.5-10 x moved the tuner's score 8.42 -> 8.46-8.47 and no end of a metric's range by more than 0.02
    (benchmarks/weight_trials.py), so the design is held by the plant it is given, not by how close to the optimal
    gamma it is solved.

Modal blend (issue 11)
    ``HinfWeights.modal_heave`` (a dict of weight overrides) makes the design two syntheses: the weight set
    itself for the roll / warp half and the set with the overrides for the heave / pitch half, composed by
    :func:`modal_blend` (each axle's left-right mean damper request from the heave half, the half-difference and
    the ARBs from the roll half).  One gamma over both halves makes one of them slack; the blend gives each its
    own.  The linear car does not couple the halves, the semi-active car does: the four corners' intervals
    [c_min zdef', c_max zdef'] are shared, and the "qp" allocation's metric (``alloc_roll``, ``alloc_pitch``)
    decides what a too-large sum keeps (benchmarks/results/hinf-modal-blend.md, hinf-modal-blend-tuned.md).
"""
from __future__ import annotations

import time
from dataclasses import replace
from typing import Sequence

import control
import numpy as np

from plant.linear_model import DISTURBANCE_NAMES, MEASURED_DISTURBANCE_NAMES, full_car_model
from plant.params import VehicleParams, ride_parameters
from plant.signals import MEASUREMENTS, per_corner

from .allocation import ArbRateLimit, BoxQp, allocate, arb_lag_share, qp_damping
from .anti_windup import ArbModelRecovery, anti_windup_model
from .artifact import DesignArtifact
from .generalized_plant import CONTROL_INPUTS, MEASURED, HinfWeights, ay_feedforward_gain, generalized_plant
from .tuning import artifact_record, load_tuned, record_digest

DESIGN_VERSION = "hinf-ca-3"
CONTROLLER_NAME = "hinf-ca"
DEFAULT_REALLOCATE = False

# The thesis-structure weight set (tuned by hand on the four thesis scenarios, reasons in WEIGHT_NOTES).
THESIS_WEIGHTS = HinfWeights()
#: the tuning record of the shipped weight set (benchmarks/tune_comfort.py --write), None before any tuning
TUNING: dict | None = load_tuned(CONTROLLER_NAME)
# The one weight set (all scenarios): the tuned one (issue 11) when controllers/tuned/hinf-ca.json exists.
WEIGHTS = HinfWeights.from_dict(TUNING["best"]["weights"]) if TUNING else THESIS_WEIGHTS
WEIGHT_NOTES = {
    "heave_acc": "W_k (5.11) / 0.1 m/s^2: the ISO 2631 vertical band; heavier than 0.2-0.5 kept two-bumps W_k "
                 "below passive",
    "roll": "(3.31) M=2, A=0.02, w_B=0.7 Hz, /0.5 deg: integral-like, removes steady roll in turns; A=1e-3 made "
            "gamma = roll-sensor noise at DC (gamma ~ noise/(A scale)) and left every other channel slack",
    "roll_rate, roll_acc": "(3.31) A=0.5, w_B=3 Hz, /5 deg/s, /1 rad/s^2: damp the roll mode (more roll_acc weight "
                           "raised gamma and spoilt everything)",
    "pitch, pitch_rate": "(3.31) light, /0.5 deg, /5 deg/s: pitch matters less for comfort (5.5.1)",
    "deflection": "static 1/0.015 m on the four deflections: stops the ARBs holding the body level over a 0.15 m "
                  "one-sided bump by driving the suspension into its 70 mm bump stop (halved two-bumps W_e roll)",
    "W_u damper": "(5.10) shape, 30 Hz, /150 N, low-frequency factor 1.0 (not 0.01): a semi-active damper cannot "
                  "hold a slow force; with 0.01 the design carried steady roll moment on the dampers",
    "W_u ARB": "(5.10) shape, 5 Hz, /3095 N, low-frequency factor 0.3: with 0.01 the free DC ARB force let the "
               "design use opposite front/rear (warp) forces that saturate",
}

_MEAS_INDEX = [MEASUREMENTS.index(m) for m in MEASURED]   # the 16 the controller reads out of the 20
_DEFL_INDEX = [MEASUREMENTS.index(m) for m in per_corner("defl_rate")]
_A_Y_INDEX = MEASUREMENTS.index("a_y")


def design_inputs(params: VehicleParams, sample_time: float = 1e-3, weights: HinfWeights = WEIGHTS) -> dict:
    """Everything the design depends on (hashed by :func:`controllers.artifact.cached_design`)."""
    out = {"design_version": DESIGN_VERSION, "params": ride_parameters(params), "sample_time": sample_time,
           "weights": weights.as_dict()}
    if TUNING is not None and weights == WEIGHTS:
        out["tuning_record"] = record_digest(TUNING)  # the artifact embeds the record: a new record, a new artifact
    return out


def _physical_controller(K: control.StateSpace, w: HinfWeights) -> control.StateSpace:
    """Undo the scaling: SI measurements (MEASURED order) -> SI forces [F_damp dev x4, F_arb x2]."""
    Sy = np.diag(1.0 / w.noise_levels())
    Su = w.force_scale * np.eye(len(CONTROL_INPUTS))
    return control.ss(K.A, K.B @ Sy, Su @ K.C, Su @ K.D @ Sy)


def design(params: VehicleParams, sample_time: float = 1e-3, weights: HinfWeights = WEIGHTS,
           reduce_order: int | None = None) -> DesignArtifact:
    """Synthesise the H-inf controller (``control.hinfsyn``) and discretise it.

    Parameters
    ----------
    params
        Design-model parameters.
    sample_time
        Controller sample time [s].
    weights
        Weight set (default :data:`WEIGHTS`); one with ``modal_heave`` is two syntheses composed by
        :func:`modal_blend`.
    reduce_order
        Optional balanced-truncation order of the controller (None keeps the full order; each half's, for a blend).

    Returns
    -------
    DesignArtifact
        Matrices ``Ak, Bk, Ck, Dk`` (discrete, reading the 20 MEASUREMENTS, writing the 6 force requests),
        ``Ac, Bc, Cc, Dc`` (continuous, MEASURED -> forces) and the info record.
    """
    if weights.modal_heave is not None:
        return _modal_design(params, sample_time, weights, reduce_order)
    started = time.perf_counter()
    P = generalized_plant(params, weights)
    nmeas, ncon = len(MEASURED), len(CONTROL_INPUTS)
    K, gamma, rcond = hinfsyn(P, nmeas, ncon, relax=weights.gamma_relax)
    full_order = K.nstates
    if reduce_order is not None and reduce_order < K.nstates:
        K = control.balred(K, reduce_order, method="truncate")
    syn_time = time.perf_counter() - started
    Kp = _physical_controller(K, weights)
    if weights.ay_feedforward:  # the static a_y feed-forward the plant was designed with: a_y -> ARB forces
        Dp = np.array(Kp.D)
        Dp[4:6, MEASURED.index("a_y")] += ay_feedforward_gain(params)
        Kp = control.ss(Kp.A, Kp.B, Kp.C, Dp)
    Kd = Kp.sample(sample_time, method="bilinear")
    # run-time matrices read the full 20-vector of MEASUREMENTS (deflection rates are not used by K)
    Bd = np.zeros((Kd.nstates, len(MEASUREMENTS)))
    Dd = np.zeros((ncon, len(MEASUREMENTS)))
    Bd[:, _MEAS_INDEX] = Kd.B
    Dd[:, _MEAS_INDEX] = Kd.D
    CLk = P.lft(K)  # closed loop of the generalized plant with K (possibly reduced), w -> z
    poles = CLk.poles()
    if weights.allocation not in ("thesis", "qp"):
        raise ValueError(f"hinf-ca: unknown allocation {weights.allocation!r} (use 'thesis' or 'qp')")
    info = {
        "weights": weights.as_dict(),
        "weight_notes": WEIGHT_NOTES,
        "gamma": float(gamma),
        **({"gamma_optimal": float(gamma / weights.gamma_relax)} if weights.gamma_relax > 1 else {}),
        "rcond": [float(r) for r in np.atleast_1d(rcond)],
        "solver": "slycot sb10ad (the routine of control.hinfsyn): job 1 bisection from 1e3, then job 4 at the "
                  "smallest gamma = 1.03^k gamma_est certified by control.norm"
                  + (f", the central controller at {weights.gamma_relax:g} x that gamma"
                     if weights.gamma_relax > 1 else ""),
        "status": "optimal" if np.isfinite(gamma) else "failed",
        "synthesis_time_s": syn_time,
        "generalized_plant_order": P.nstates,
        "controller_order_full": full_order,
        "controller_order": K.nstates,
        "discretisation": f"bilinear (Tustin), T = {sample_time} s",
        "closed_loop_max_real_pole": float(np.max(poles.real)),
        "channel_norms": channel_norms(CLk, weights.perf_outputs()),
        "reallocate": DEFAULT_REALLOCATE,
        "allocation": weights.allocation,
        "damper_boost": weights.damper_boost,
        "arb_lag_share": weights.arb_lag_share,
        "arb_lag_gate": weights.arb_lag_gate,
        "arb_lag_cornering": weights.arb_lag_cornering,
        "sample_time": sample_time,
    }
    if TUNING is not None and weights == WEIGHTS:
        info["tuning"] = artifact_record(TUNING)
    Aaw, Baw, Caw = anti_windup_model(params, sample_time)
    matrices = {"Ak": Kd.A, "Bk": Bd, "Ck": Kd.C, "Dk": Dd,
                "Ac": Kp.A, "Bc": Kp.B, "Cc": Kp.C, "Dc": Kp.D,
                "Aaw": Aaw, "Baw": Baw, "Caw": Caw, "M_alloc": allocation_metric(params, weights)}
    return DesignArtifact(CONTROLLER_NAME, matrices, info)


# per-axle projections of the four damper requests (fl, fr, rl, rr): left-right mean and half-difference
_MEAN = np.kron(np.eye(2), 0.5 * np.array([[1.0, 1.0], [1.0, 1.0]]))
_DIFF = np.kron(np.eye(2), 0.5 * np.array([[1.0, -1.0], [-1.0, 1.0]]))


def modal_blend(heave: DesignArtifact, roll: DesignArtifact) -> DesignArtifact:
    """One controller from two designs: ``heave``'s symmetric damper requests, ``roll``'s antisymmetric ones.

    The linear car (4.8) is left-right symmetric, so its heave / pitch half (each axle's left-right mean damper
    force, the road's mean, a_x) and its roll / warp half (each axle's half-difference of the damper forces, the
    ARBs, the road's difference, a_y) do not interact; one gamma over both makes one of them slack
    (benchmarks/results/design-delivery-gap.md).  The blend keeps each axle's left-right mean of ``heave``'s four
    damper requests, the half-difference of ``roll``'s and ``roll``'s two ARB requests.  Each design's damper
    boost is folded into its rows (the blend's boost is 1), in the discrete and the continuous matrices, so
    :func:`linear_closed_loop` and the robust-stability grid see the law that runs.  Both controllers read the
    same measurements; the blend is block-diagonal in its states (order = the sum of the two).  The run-time
    law is the unchanged :class:`HinfCaController` with ``roll``'s allocation metric, anti-windup model and
    ARB-lag parameters.

    Parameters
    ----------
    heave, roll
        Designs of :func:`design` at the same sample time.

    Returns
    -------
    DesignArtifact
        ``roll``'s artifact with the blended ``Ak, Bk, Ck, Dk`` and ``Ac, Bc, Cc, Dc``.
    """
    mh, mr = heave.matrices, roll.matrices
    Ps, Pa = np.zeros((6, 6)), np.zeros((6, 6))
    Ps[:4, :4] = float(heave.info.get("damper_boost", 1.0)) * _MEAN
    Pa[:4, :4] = float(roll.info.get("damper_boost", 1.0)) * _DIFF
    Pa[4:, 4:] = np.eye(2)
    matrices = dict(mr)
    for a, b, c, d in (("Ak", "Bk", "Ck", "Dk"), ("Ac", "Bc", "Cc", "Dc")):
        nh, nr = mh[a].shape[0], mr[a].shape[0]
        matrices[a] = np.block([[mh[a], np.zeros((nh, nr))], [np.zeros((nr, nh)), mr[a]]])
        matrices[b] = np.vstack([mh[b], mr[b]])
        matrices[c] = np.hstack([Ps @ mh[c], Pa @ mr[c]])
        matrices[d] = Ps @ mh[d] + Pa @ mr[d]
    info = dict(roll.info)
    info["damper_boost"] = 1.0  # folded into C and D
    return DesignArtifact(CONTROLLER_NAME, matrices, info)


def _modal_design(params: VehicleParams, sample_time: float, weights: HinfWeights,
                  reduce_order: int | None) -> DesignArtifact:
    """:func:`design` of a weight set with ``modal_heave``: the roll half is ``weights`` without it, the heave
    half ``weights`` with its overrides; the two are composed by :func:`modal_blend`."""
    if "modal_heave" in weights.modal_heave:
        raise ValueError("hinf-ca: modal_heave cannot hold a modal_heave of its own (one blend of two halves)")
    roll_w = replace(weights, modal_heave=None)
    heave_w = weights_with(weights.modal_heave, base=roll_w)
    roll = design(params, sample_time, roll_w, reduce_order)
    heave = design(params, sample_time, heave_w, reduce_order)
    blend = modal_blend(heave, roll)
    info = blend.info
    halves = {}
    for name, art in (("heave", heave), ("roll", roll)):
        halves[name] = {k: art.info[k] for k in ("gamma", "synthesis_time_s", "controller_order",
                                                 "closed_loop_max_real_pole", "channel_norms", "damper_boost")}
    cl = linear_closed_loop(blend, params)
    info.update({
        "weights": weights.as_dict(),
        "modal_blend": halves,
        "solver": "two syntheses (" + roll.info["solver"] + "): the roll half's gamma is 'gamma', the heave half's "
                  "'modal_blend.heave.gamma'; the blend has no single certified gamma",
        "synthesis_time_s": roll.info["synthesis_time_s"] + heave.info["synthesis_time_s"],
        "controller_order_full": heave.info["controller_order_full"] + roll.info["controller_order_full"],
        "controller_order": blend.matrices["Ak"].shape[0],
        "closed_loop_max_real_pole": float(np.max(np.linalg.eigvals(cl.A).real)),
        "closed_loop": "the linear car with actuator lags and the blend, allocation ideal (linear_closed_loop)",
    })
    if TUNING is not None and weights == WEIGHTS:
        info["tuning"] = artifact_record(TUNING)
    return DesignArtifact(CONTROLLER_NAME, blend.matrices, info)


def allocation_metric(params: VehicleParams, w: HinfWeights) -> np.ndarray:
    """The 6 x 6 metric of the ``"qp"`` allocation: G^T diag(alloc) G + reg mean(diag) I.

    G (3 x 6) is the heave, roll and pitch acceleration of the design model per actuator force (the rows of B of
    (4.8)); the allocation then keeps the body accelerations of the request where the dampers cannot deliver
    the forces themselves.  ``alloc_reg`` keeps the metric positive definite (the dampers have one more degree
    of freedom, warp, than the body accelerations) and ties each force to its own request.
    """
    car = full_car_model(params, nominal_damping=True)
    G = np.asarray(car.B)[[1, 3, 5], :6]
    M = G.T @ np.diag([w.alloc_heave, w.alloc_roll, w.alloc_pitch]) @ G
    return M + w.alloc_reg * float(np.mean(np.diag(M))) * np.eye(6)


def design_with(params: VehicleParams, weights: dict, sample_time: float = 1e-3) -> DesignArtifact:
    """:func:`design` with weight overrides in JSON form (the tuner's entry point); ``"roll.bandwidth_hz"``
    style keys are not used: nested specs are dicts, e.g. ``{"roll": {"low_gain": 0.01}}``."""
    return design(params, sample_time, weights=weights_with(weights))


def weights_with(overrides: dict, base: HinfWeights | None = None) -> HinfWeights:
    """``base`` (default :data:`WEIGHTS`) with overrides; a nested FirstOrderSpec may be given in part."""
    d = (base or WEIGHTS).as_dict()
    for k, v in overrides.items():
        d[k] = {**d[k], **v} if isinstance(v, dict) and isinstance(d.get(k), dict) else v
    return HinfWeights.from_dict(d)


def hinfsyn(P: control.StateSpace, nmeas: int, ncon: int, gamma0: float = 1e3,
            gtol: float = 1e-3, relax: float = 1.0) -> tuple[control.StateSpace, float, np.ndarray]:
    """H-inf synthesis with SLICOT sb10ad (the routine behind ``control.hinfsyn``), with a verified gamma.

    ``control.hinfsyn`` starts sb10ad at gamma = 1e100 with job 3 (bisection, then a scan): 30-60 s on this
    problem.  Here sb10ad bisects (job 1) from ``gamma0`` (~1.5 s); its bisection only tests the Riccati
    solutions and closed-loop stability, so its estimate can be below the achieved norm.  The returned
    controller is therefore the suboptimal one (job 4) at the smallest gamma = gamma_est * 1.03^k whose closed
    loop norm, computed independently (``control.norm``, Hamiltonian bisection), is <= gamma: the reported
    gamma is a certified bound, ||F_l(P, K)||_inf <= gamma (if no job-4 controller below the achieved norm of
    the bisection's own controller passes, that controller and its norm are returned).

    ``relax`` > 1 returns instead the central controller at gamma = relax * that bound (sb10ad job 4).  The
    central controller minimises the entropy of the closed loop at its gamma, an upper bound on its squared H2
    norm that tends to it as gamma grows (Mustafa & Glover 1990): relax trades the worst frequency for the RMS
    over all frequencies, from the thesis's near-optimal design (1) towards the LQG design of the same plant.

    Returns
    -------
    (K, gamma, rcond)
    """
    from slycot import sb10ad
    from slycot.exceptions import SlycotError

    n, m, np_ = P.nstates, P.ninputs, P.noutputs
    g0 = gamma0
    for _ in range(6):
        try:
            out1 = sb10ad(n, m, np_, ncon, nmeas, g0, P.A, P.B, P.C, P.D, job=1, gtol=gtol)
            g_est = float(out1[0])
            break
        except (SlycotError, ValueError, ArithmeticError):
            g0 *= 100.0
    else:  # pragma: no cover - the weights always admit a controller below 1e15
        K, _, gam, rcond = control.hinfsyn(P, nmeas, ncon)
        return K, float(gam), np.asarray(rcond)
    # the bisection's own controller: its achieved norm is an upper bound worth beating
    K1 = control.StateSpace(*out1[1:5])
    CL1 = P.lft(K1)
    n1 = float(control.norm(CL1, p="inf")) if np.max(CL1.poles().real) < 0 else np.inf
    gamma = g_est
    while gamma * 1.03 < n1:
        gamma *= 1.03
        try:
            out = sb10ad(n, m, np_, ncon, nmeas, gamma, P.A, P.B, P.C, P.D, job=4)
        except (SlycotError, ValueError, ArithmeticError):
            continue
        K = control.StateSpace(*out[1:5])
        if _meets(P, K, gamma):
            return _relaxed(P, nmeas, ncon, (K, float(gamma), np.asarray(out[9])), relax)
    if np.isfinite(n1):
        return _relaxed(P, nmeas, ncon, (K1, n1 * (1 + 1e-9), np.asarray(out1[9])), relax)
    raise RuntimeError(f"hinf-ca: no certified controller up to gamma = {gamma:.3g}")


def _meets(P: control.StateSpace, K: control.StateSpace, gamma: float) -> bool:
    """The certificate: F_l(P, K) is stable and its H-inf norm (``control.norm``) is at most gamma."""
    CL = P.lft(K)
    return bool(np.max(CL.poles().real) < 0 and control.norm(CL, p="inf") <= gamma)


def _relaxed(P: control.StateSpace, nmeas: int, ncon: int, best: tuple, relax: float) -> tuple:
    """The central controller at relax * the certified gamma of ``best`` (checked like it), or ``best``."""
    if relax <= 1.0:
        return best
    from slycot import sb10ad

    gamma = relax * best[1]
    out = sb10ad(P.nstates, P.ninputs, P.noutputs, ncon, nmeas, gamma, P.A, P.B, P.C, P.D, job=4)
    K = control.StateSpace(*out[1:5])
    if not _meets(P, K, gamma):
        raise RuntimeError(f"hinf-ca: the central controller at gamma = {gamma:.4g} ({relax:g} x the optimum) "
                           "fails its closed-loop check")
    return K, float(gamma), np.asarray(out[9])


def hinf_norm(sys: control.StateSpace, n_freq: int = 400) -> float:
    """||sys||_inf by a log frequency sweep 1e-3..1e4 rad/s refined around the peak (independent of hinfsyn)."""
    w = np.logspace(-3, 4, n_freq)
    def peak(ws):
        resp = sys(1j * ws)  # (ny, nu, nw)
        return np.array([np.linalg.norm(resp[:, :, k], 2) for k in range(len(ws))])
    s = peak(w)
    k = int(np.argmax(s))
    lo, hi = w[max(k - 1, 0)], w[min(k + 1, len(w) - 1)]
    wf = np.linspace(lo, hi, 200)
    return float(max(s.max(), peak(wf).max(), np.linalg.norm(sys.dcgain() if sys.nstates else sys.D, 2)))


def channel_norms(CLk: control.StateSpace, names: Sequence[str]) -> dict:
    """||T_{z_i w}||_inf of each performance output (row of the closed loop w -> z), ``control.norm``."""
    return {name: float(control.norm(CLk[i, :], p="inf")) for i, name in enumerate(names)}


class HinfCaController:
    """Discrete H-inf controller followed by CA1 for the dampers and saturation of the ARB forces (Fig. 5.4).

    Parameters
    ----------
    artifact
        Output of :func:`design` (or its loaded ``.npz``).
    params
        Vehicle parameters (actuator limits, c^0).
    sample_time
        Must equal the design's sample time.
    reallocate
        Apply CA2 after CA1 (default :data:`DEFAULT_REALLOCATE` or the artifact's choice).
    """

    def __init__(self, artifact: DesignArtifact, params: VehicleParams, sample_time: float = 1e-3,
                 reallocate: bool | None = None, anti_windup: bool = True) -> None:
        ts = artifact.info.get("sample_time", sample_time)
        if abs(ts - sample_time) > 1e-12:
            raise ValueError(f"hinf-ca artifact was discretised at {ts} s, not {sample_time} s")
        self.sample_time = sample_time
        m = artifact.matrices
        self._A, self._B, self._C, self._D = (np.ascontiguousarray(m[k]) for k in ("Ak", "Bk", "Ck", "Dk"))
        self._c0 = params.c_nominal
        self._c_min, self._c_max, self._f_max = params.damper_c_min, params.damper_c_max, params.arb_force_max
        self._reallocate = artifact.info.get("reallocate", DEFAULT_REALLOCATE) if reallocate is None else reallocate
        self._x = np.zeros(self._A.shape[0])
        self.last_forces = np.zeros(6)
        # anti-windup (model recovery, controllers.anti_windup): the controller reads y - y_aw, the linear car's
        # response to the ARB force the real actuator (limits) fails to deliver versus the design's linear lag
        self._anti_windup = anti_windup and "Aaw" in m
        model = (m["Aaw"], m["Baw"], m["Caw"]) if "Aaw" in m else anti_windup_model(params, sample_time)
        self._aw = ArbModelRecovery(model, params, sample_time)
        self._allocation = artifact.info.get("allocation", "thesis")
        self._boost = float(artifact.info.get("damper_boost", 1.0))
        if self._allocation == "qp":
            M = np.asarray(m["M_alloc"], dtype=float)
            self._qp = BoxQp(M[:4, :4])
            self._arb_correction = np.linalg.solve(M[:4, :4], M[:4, 4:6])
            self._lag_share = float(artifact.info.get("arb_lag_share", 1.0))
            self._lag_gate = float(artifact.info.get("arb_lag_gate", 0.0))
            self._lag_cornering = float(artifact.info.get("arb_lag_cornering", 1.0))
        self._arb_limit = ArbRateLimit(params.arb_force_rate_max, sample_time)

    def reset(self) -> None:
        self._x[:] = 0.0
        self.last_forces = np.zeros(6)
        self._aw.reset()
        self._arb_limit.reset()

    def step(self, measurements: Sequence[float]) -> list[float]:
        y = np.asarray(measurements, dtype=float)
        v = [float(y[i]) for i in _DEFL_INDEX]
        if self._anti_windup:
            y = y - self._aw.correction()
        f = self._C @ self._x + self._D @ y
        self._x = self._A @ self._x + self._B @ y
        self.last_forces = f
        c0 = self._c0
        g = self._boost
        if self._allocation == "qp":
            # dampers: closest forces in the body-acceleration metric, with the ARB force the actuator has not
            # delivered yet (its limited model, f_act) made up by them; ARBs: the saturated request
            gap = np.array(self._aw.f_act) - f[4:6]
            corr = self._arb_correction @ gap
            # the dampers' share s(a_y) of the gap (1 unless the weights set the ARB-lag share)
            corr *= arb_lag_share(self._lag_share, self._lag_gate, float(measurements[_A_Y_INDEX]), self._lag_cornering)
            damper = [c0 * v[p] + g * float(f[p]) - float(corr[p]) for p in range(4)]
            fm = self._f_max
            cmd = qp_damping(damper, v, self._qp, self._c_min, self._c_max, c_nominal=c0) + [
                min(max(float(f[4]), -fm), fm), min(max(float(f[5]), -fm), fm)]
        else:
            damper = [c0 * v[p] + g * float(f[p]) for p in range(4)]   # (5.4): total force = c^0 zdef' + deviation
            cmd = allocate(damper, [float(f[4]), float(f[5])], v, self._c_min, self._c_max, self._f_max,
                           reallocate=self._reallocate, c_nominal=c0)
        cmd[4:6] = self._arb_limit(cmd[4], cmd[5])
        if self._anti_windup or self._allocation == "qp":
            self._aw.advance([float(f[4]), float(f[5])], cmd[4:6])
        return cmd


def linear_closed_loop(artifact: DesignArtifact, params: VehicleParams) -> control.StateSpace:
    """Linear car (``params``) + actuator lags + the continuous H-inf controller, allocation ideal.

    Returns
    -------
    control.StateSpace
        Inputs road_z_*, road_v_*, a_x, a_y; outputs the car's outputs (states, accelerations, deflection
        rates) followed by the six actuator forces.
    """
    m = artifact.matrices
    K = control.ss(m["Ac"], m["Bc"], m["Cc"], m["Dc"], inputs=list(MEASURED),
                   outputs=[f"req_{n}" for n in range(6)], name="K")
    car = full_car_model(params, nominal_damping=True)
    taus = [params.damper_tau] * 4 + [params.arb_tau] * 2
    forces = list(car.input_labels[:6])
    acts = [control.ss(control.tf([1.0], [tau, 1.0]), inputs=[f"req_{i}"], outputs=[forces[i]], name=f"act{i}")
            for i, tau in enumerate(taus)]
    ext = DISTURBANCE_NAMES + MEASURED_DISTURBANCE_NAMES
    return control.interconnect([car, K] + acts, inplist=ext, inputs=ext,
                                outlist=list(car.output_labels) + forces,
                                outputs=list(car.output_labels) + [f"force_{f}" for f in forces],
                                check_unused=False)


def summary(artifact: DesignArtifact) -> dict:
    """What ``cosim synthesize`` prints: gamma, closed-loop poles, per-channel norms, solver, timing."""
    info = artifact.info
    return {
        "controller": artifact.controller,
        "gamma": info.get("gamma"),
        "solver": info.get("solver"),
        "status": info.get("status"),
        "synthesis_time_s": info.get("synthesis_time_s"),
        "closed_loop_max_real_pole": info.get("closed_loop_max_real_pole"),
        "controller_order": info.get("controller_order"),
        "discretisation": info.get("discretisation"),
        "channel_norms": info.get("channel_norms"),
        "reallocate": info.get("reallocate"),
        "allocation": info.get("allocation", "thesis"),
    }


__all__ = ["DESIGN_VERSION", "WEIGHTS", "design_inputs", "design", "HinfCaController", "linear_closed_loop",
           "summary", "hinf_norm", "channel_norms"]
