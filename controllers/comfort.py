"""The issue-11 comfort tuning problems: per designed controller, its base weight set and the scalars CMA-ES tunes.

A problem is data (:class:`controllers.tuning.TuningProblem`); ``cosim tune`` (:mod:`cosim.study.tune`, on Dask)
or ``benchmarks/tune_comfort.py`` (a process pool) runs it.  The chosen weight set, copied to
``controllers/tuned/<controller>.json``, is the design module's default weight set (one set for every scenario).
The training scenarios are the ten built-ins (the thesis cases and the ISO 8608 roads with their fixed seeds);
the validation cases are :func:`controllers.evaluation.validation_scenarios` and the heavier car.
"""
from __future__ import annotations

import copy
import math

from .tuning import TunedParameter

DEG = math.pi / 180.0
L3 = math.log10(3.0)


def lqr_problem_parts(model: str = "thesis") -> tuple[dict, list[TunedParameter]]:
    """LQR + CA: frequency-shaped LQR (ISO filters) with the ``"qp"`` allocation; 12 log-scaled scalars.

    ``model="arb-command"`` (the ARB commands as design states, their rate weighted; tried, not shipped:
    ``benchmarks/results/lqr-arb-command.md``) adds a 13th, the Q1 weight on the ARB command rate.
    ``model="arb-lag-share"`` keeps the thesis design model and adds the allocation's ARB-lag share and the
    lateral acceleration that fades it out (``weights["arb_lag_share"]``, ``["arb_lag_gate"]``,
    :mod:`controllers.lqr`) as a 13th and 14th, starting at the by-hand trial's 1.5 and 0.2 m/s^2
    (``benchmarks/results/tune-lqr-ca-arb-lag-share.md``).  ``"arb-lag-share+damper-roll"`` adds a 15th, the
    factor on R of each axle's left-right damper force difference (``weights["damper_roll_factor"]``), starting
    at the by-hand trials' 0.3 (``benchmarks/results/lqr-damper-roll.md``).  ``"...+high-pass"`` adds a 16th and
    17th, the size h and corner f_c [Hz] of the high-pass weight on that difference
    (``weights["damper_roll_highpass"]``): roll cheap below f_c, (f + h) times the heave force above it; the start
    (0.35, 5 Hz) is the by-hand trials' best on the training set (``benchmarks/results/lqr-damper-roll-high-pass.md``).
    """
    from . import lqr

    if model not in LQR_MODELS:
        raise ValueError(f"lqr-ca design model {model!r}: use one of {', '.join(LQR_MODELS)}")
    base = copy.deepcopy(lqr.THESIS_WEIGHTS)
    base["model"] = "thesis" if model.startswith("arb-lag-share") else model
    base["allocation"] = "qp"
    base["iso"] = {"heave_wk": (3.0, 1.0), "roll_we": (3.0, 1.0), "pitch_we": (10.0, 1.0)}
    base["q1"] = dict(base["q1"], pitch_acc=(3.0, 1.0))
    base["q2"] = dict(base["q2"], deflection=(3.0, 0.05))
    base["r"] = {"damper": (1.0, 1000.0), "arb": (1.0, 3095.0), "arb_warp": (3.0, 3095.0)}
    params = [
        TunedParameter("iso W_k heave", ("iso", "heave_wk", 0), -1.0, 1.7, L3),
        TunedParameter("iso W_e roll", ("iso", "roll_we", 0), -1.0, 1.7, L3),
        TunedParameter("iso W_e pitch", ("iso", "pitch_we", 0), -0.5, 2.0, 1.0),
        TunedParameter("Q2 roll", ("q2", "roll", 0), -1.0, 1.5, 0.0),
        TunedParameter("Q2 roll rate", ("q2", "roll_rate", 0), -0.5, 1.5, L3),
        TunedParameter("Q2 heave rate", ("q2", "heave_rate", 0), -1.0, 1.5, 0.0),
        TunedParameter("Q2 pitch rate", ("q2", "pitch_rate", 0), -1.5, 1.0, math.log10(0.3)),
        TunedParameter("Q2 deflection", ("q2", "deflection", 0), -0.5, 1.3, L3),
        TunedParameter("R damper", ("r", "damper", 0), -1.0, 1.0, 0.0),
        TunedParameter("R ARB", ("r", "arb", 0), -0.7, 1.3, 0.0),
        TunedParameter("R ARB warp", ("r", "arb_warp", 0), -1.0, 2.7, L3),
        TunedParameter("damper boost", ("damper_boost",), 0.0, 0.6, 0.0),
    ]
    if model == "arb-command":  # Q1 on the ARB command rate, normalised by the actuator's 20 kN/s
        params.append(TunedParameter("Q1 ARB command rate", ("q1", "arb_rate", 0), -2.5, 0.5, -1.5))
    if model.startswith("arb-lag-share"):  # the dampers' share of the ARB force gap, 0.5 to 3 times R~_dd^-1 R~_da
        base["arb_lag_share"], base["arb_lag_gate"] = 1.5, 0.2
        params.append(TunedParameter("ARB lag share", ("arb_lag_share",), math.log10(0.5), math.log10(3.0),
                                     math.log10(1.5)))
        params.append(TunedParameter("ARB lag gate", ("arb_lag_gate",), math.log10(0.05), math.log10(5.0),
                                     math.log10(0.2)))
    if model.startswith("arb-lag-share+damper-roll"):  # R on each axle's left-right damper force difference
        base["damper_roll_factor"] = 0.3
        params.append(TunedParameter("R damper roll factor", ("damper_roll_factor",), -2.0, L3, math.log10(0.3)))
    if model == "arb-lag-share+damper-roll+high-pass":  # the difference's extra cost above a corner frequency
        base["damper_roll_highpass"] = (0.35, 5.0)
        params.append(TunedParameter("damper roll high-pass size", ("damper_roll_highpass", 0), -2.0, L3,
                                     math.log10(0.35)))
        params.append(TunedParameter("damper roll high-pass corner", ("damper_roll_highpass", 1), math.log10(0.5),
                                     math.log10(30.0), math.log10(5.0)))
    return base, params


def hinf_problem_parts(model: str = "thesis") -> tuple[dict, list[TunedParameter]]:
    """H-inf + CA: ISO W_k / W_e weights in the generalized plant, the ``"qp"`` allocation; 11 log-scaled scalars.

    ``model="heave-road"`` (the common-mode heave road in the generalized plant; tuned, not shipped:
    ``benchmarks/results/tune-hinf-ca-heave-road.md``) adds a 12th, the heave road's size, and starts the
    damper effort size at 1000 N (the by-hand trials' choice there).  ``"feedforward"`` turns on the static a_y
    feed-forward on the ARB commands (``HinfWeights.ay_feedforward``) with the same scalars;
    ``"heave-road+feedforward"`` does both (``benchmarks/results/tune-hinf-ca-heave-road-ff.md``), and
    ``"heave-road+roll-road+feedforward"`` adds the common-mode roll road (left +, right -) and its size;
    ``"heave-road+feedforward+deflection-lf"`` adds the deflection weight's low-frequency factor (corner 1 Hz).
    ``"arb-lag-share"`` adds the "qp" allocation's ARB-lag share on the road, the |a_y| gate and the share beyond
    it (:func:`controllers.allocation.arb_lag_share`), starting at the by-hand trials' 1, 0.2 m/s^2 and 0.03
    (``benchmarks/results/hinf-arb-lag-share.md``: the dampers making up the ARB gap in a turn is what costs the
    sine with dwell its W_k).  ``"modal-blend"`` searches the heave half of :func:`controllers.hinf.modal_blend`
    with the roll half held at the shipped weights (:func:`modal_blend_parts`).
    """
    from . import hinf

    if model not in HINF_MODELS:
        raise ValueError(f"hinf-ca design model {model!r}: use one of {', '.join(HINF_MODELS)}")
    if model == "modal-blend":
        return modal_blend_parts()
    w = hinf.WEIGHTS.as_dict()
    w.pop("modal_heave", None)
    w.update(heave_weighting="iso", roll_acc_weighting="iso", pitch_acc_scale=1.0, allocation="qp")
    parts = model.split("+")
    if "feedforward" in parts:
        w["ay_feedforward"] = True
    heave_road = "heave-road" in parts
    roll_road = "roll-road" in parts
    if "deflection-lf" in parts:
        w["deflection_corner_hz"] = 1.0
    lg = math.log10
    params = [
        TunedParameter("W_k heave size", ("heave_acc_scale",), -2.0, 0.5, lg(w["heave_acc_scale"])),
        TunedParameter("W_e roll acc size", ("roll_acc", "scale"), -1.5, 1.0, 0.0),
        TunedParameter("W_e pitch acc size", ("pitch_acc_scale",), -1.5, 1.0, 0.0),
        TunedParameter("roll size", ("roll", "scale"), -3.0, -1.0, lg(w["roll"]["scale"])),
        TunedParameter("roll rate size", ("roll_rate", "scale"), -2.0, 0.0, lg(w["roll_rate"]["scale"])),
        TunedParameter("deflection size", ("deflection_scale",), -2.3, -0.5, lg(w["deflection_scale"])),
        TunedParameter("W_u damper size", ("damper_force_scale",), 1.5, 3.5,
                       3.0 if heave_road else lg(w["damper_force_scale"])),
        TunedParameter("W_u ARB size", ("arb_force_scale",), 2.8, 4.2, lg(w["arb_force_scale"])),
        TunedParameter("road bandwidth", ("road_bandwidth_hz",), -0.5, 1.3, lg(w["road_bandwidth_hz"])),
        TunedParameter("allocation regularisation", ("alloc_reg",), -3.0, 0.5, lg(w["alloc_reg"])),
        TunedParameter("damper boost", ("damper_boost",), 0.0, 0.6, 0.0),
    ]
    if heave_road:  # corner 0.5 Hz, below the body resonance: benchmarks/results/hinf-road-shaping.md
        params.insert(9, TunedParameter("heave road size", ("heave_road_bound",), -1.5, 1.0, lg(1.5)))
    if roll_road:  # the same corner; the one-sided bumps' roll at the roll resonance
        params.insert(10, TunedParameter("roll road size", ("roll_road_bound",), -1.5, 1.0, lg(0.5)))
    if "deflection-lf" in parts:  # (s + L w_c) / (s + w_c): a bump's slow travel weighed L times the ride band's
        params.insert(6, TunedParameter("deflection low-frequency factor", ("deflection_low_frequency_factor",),
                                        0.0, 1.3, lg(3.0)))
    if "arb-lag-share" in parts:  # the dampers' share of the ARB force gap, on the road and beyond the a_y gate
        w.update(arb_lag_share=1.0, arb_lag_gate=0.2, arb_lag_cornering=0.03)
        params += [TunedParameter("ARB lag share", ("arb_lag_share",), lg(0.25), lg(3.0), 0.0),
                   TunedParameter("ARB lag gate", ("arb_lag_gate",), lg(0.05), lg(5.0), lg(0.2)),
                   TunedParameter("ARB lag cornering share", ("arb_lag_cornering",), -2.0, lg(2.0), lg(0.03))]
    return w, params


#: the start of the modal blend's heave half: the weights of benchmarks/results/tune-hinf-ca-heave-road-ff.json
#: that differ from the shipped H-inf + CA set (its heave road, damper effort, deflection size, boost, feed-forward)
MODAL_HEAVE_START = {"roll_rate": {"scale": 0.26268312958361045}, "deflection_scale": 0.23329210745592877,
                     "damper_force_scale": 1584.893192461114, "damper_boost": 2.6309930678282485,
                     "ay_feedforward": True, "heave_road_bound": 1.5}


def modal_blend_parts() -> tuple[dict, list[TunedParameter]]:
    """H-inf + CA as a modal blend (:func:`controllers.hinf.modal_blend`): the roll half the shipped weights,
    the heave half searched; 10 log-scaled scalars.

    The heave half's W_k, W_e pitch, pitch rate, deflection and damper effort sizes, its heave road and its damper
    boost; the roll half's damper boost; the allocation metric's roll and pitch weights (heave 1), which choose
    what the four shared semi-active intervals keep when the halves' requests together do not fit: the by-hand
    trials on the training set (benchmarks/results/hinf-modal-blend-tuned.md) start the roll weight at 20, where
    the rough roads got back the roll the plain blend lost (class E 1.26 -> 0.98 of the best baseline).
    """
    from . import hinf

    w = hinf.WEIGHTS.as_dict()
    mh = {**MODAL_HEAVE_START, "heave_acc_scale": w["heave_acc_scale"], "pitch_acc_scale": w["pitch_acc_scale"],
          "pitch_rate": {"scale": w["pitch_rate"]["scale"]}}
    if w.get("modal_heave") is None:  # the shipped set is one design: the heave half above, roll weight 20
        w["alloc_roll"] = 20.0
    else:  # the shipped set is a blend already: its own heave half is the start
        mh.update(w["modal_heave"])
    w["modal_heave"] = mh
    lg = math.log10
    params = [
        TunedParameter("heave half: W_k heave size", ("modal_heave", "heave_acc_scale"), -2.0, 0.5,
                       lg(mh["heave_acc_scale"])),
        TunedParameter("heave half: W_e pitch acc size", ("modal_heave", "pitch_acc_scale"), -1.5, 1.0,
                       lg(mh["pitch_acc_scale"])),
        TunedParameter("heave half: pitch rate size", ("modal_heave", "pitch_rate", "scale"), -2.0, 0.0,
                       lg(mh["pitch_rate"]["scale"])),
        TunedParameter("heave half: deflection size", ("modal_heave", "deflection_scale"), -2.3, -0.3,
                       lg(mh["deflection_scale"])),
        TunedParameter("heave half: W_u damper size", ("modal_heave", "damper_force_scale"), 1.5, 3.7,
                       lg(mh["damper_force_scale"])),
        TunedParameter("heave half: heave road size", ("modal_heave", "heave_road_bound"), -1.5, 1.0,
                       lg(mh["heave_road_bound"])),
        TunedParameter("heave half: damper boost", ("modal_heave", "damper_boost"), 0.0, 0.7,
                       lg(mh["damper_boost"])),
        TunedParameter("roll half: damper boost", ("damper_boost",), 0.0, 0.7, lg(w["damper_boost"])),
        TunedParameter("allocation roll weight", ("alloc_roll",), -1.0, 2.0, lg(w["alloc_roll"])),
        TunedParameter("allocation pitch weight", ("alloc_pitch",), -1.0, 1.5, lg(w["alloc_pitch"])),
    ]
    return w, params


#: the design models each tunable controller can be searched on (the first is the default)
LQR_MODELS = ("thesis", "arb-command", "arb-lag-share", "arb-lag-share+damper-roll",
              "arb-lag-share+damper-roll+high-pass")
HINF_MODELS = ("thesis", "heave-road", "feedforward", "heave-road+feedforward", "heave-road+roll-road+feedforward",
               "heave-road+feedforward+deflection-lf", "arb-lag-share", "modal-blend")
DESIGN_MODELS = {"lqr-ca": LQR_MODELS, "hinf-ca": HINF_MODELS}

PROBLEMS = {"lqr-ca": lqr_problem_parts, "hinf-ca": hinf_problem_parts}


def problem(controller: str, reference: dict, scenarios, car: dict | None = None, *,
            loss_weight: float | None = None, pitch_cap: float | None = None,
            case_of: dict[str, str] | None = None, pitch_hold: float = 0.0, worst_cap: float | None = None,
            travel_margin: float = 1.0, travel_margin_on: str = "all", roll_hold: float = 0.0,
            hold_at: str = "start", **options):
    """The :class:`TuningProblem` of a controller with the given reference and training scenarios.

    ``loss_weight`` is the objective's score per vertical/roll pair above the best baseline (default
    :data:`controllers.tuning.LOSS_WEIGHT`) and ``pitch_cap`` the W_e pitch ratio above which its pitch hinge acts
    (default :data:`controllers.tuning.TARGET_PITCH`); ``case_of`` maps road samples to their case when the
    scenarios hold several per case (:func:`controllers.evaluation.road_samples`); ``pitch_hold`` prices each
    pitch ratio's rise above its ceiling (the ceilings, the start point's pitch ratios, are set once that point
    has run: :func:`controllers.tuning.pitch_ratios`); ``worst_cap`` is the W_k / W_e roll ratio above which the
    worst-ratio hinge acts (default :data:`controllers.tuning.TARGET_WORST`); ``travel_margin`` is the fraction
    of the bump-stop gap at which the bump-stop penalty starts, on every scenario or (``travel_margin_on=
    "roads"``) on the random roads only; ``roll_hold`` prices each W_e roll ratio's rise above its ceiling, and
    ``hold_at`` says whose ratios the ceilings are (``"start"`` or ``"shipped"``); ``options`` go to the
    controller's problem parts (``model=``, one of :data:`DESIGN_MODELS`).
    """
    from .tuning import LOSS_WEIGHT, TARGET_PITCH, TARGET_WORST, TuningProblem

    base, params = PROBLEMS[controller](**options)
    return TuningProblem(controller, base, params, list(scenarios), reference, dict(car or {}),
                         LOSS_WEIGHT if loss_weight is None else float(loss_weight),
                         TARGET_PITCH if pitch_cap is None else float(pitch_cap), case_of,
                         pitch_hold=float(pitch_hold),
                         worst_cap=TARGET_WORST if worst_cap is None else float(worst_cap),
                         travel_margin=float(travel_margin), travel_margin_on=travel_margin_on,
                         roll_hold=float(roll_hold), hold_at=hold_at)


__all__ = ["PROBLEMS", "DESIGN_MODELS", "problem", "lqr_problem_parts", "hinf_problem_parts", "modal_blend_parts"]
