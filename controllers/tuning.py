"""Tuning a controller's weight set by closed-loop simulation: CMA-ES over a handful of log-scaled scalars.

One weight set per controller for every scenario (thesis 7.2): a candidate is scored on all training scenarios
at once, never per scenario.  The pieces:

* :class:`TunedParameter` - one scalar of the weight set, searched as log10 of its value within bounds;
* :func:`objective` - the score of one evaluated candidate against the reference (passive car and the four
  semi-active baselines on the same scenarios): the mean over the excited (scenario, ISO metric) pairs of the
  ratio to the best baseline, hinge terms for the issue-11 targets, and hard penalties;
* :func:`tune` - the CMA-ES loop (``cma``, N. Hansen's reference implementation) with a pluggable batch
  evaluator ``evaluate(list_of_candidate_specs) -> list_of_results`` (default
  :func:`controllers.evaluation.evaluate_batch`, in process or with <= 2 worker processes; a Dask sweep engine
  can be plugged in instead), resumable from its state file (written after every generation);
* :func:`plot_convergence` - the convergence figure of a tuning record;
* :func:`controllers.compass.compass_search` (its own module) - the local polish of a point, one scalar at a
  time, with a record of the same shape.

Why CMA-ES: the score is a closed-loop simulation of a switching, saturating system (clipping, bump stops,
on-off damper commands), so it is non-smooth and slightly noisy in the weights and gives no gradients; the
log-weights are strongly correlated (scaling Q and R together leaves the LQR unchanged) and of very different
sensitivity.  CMA-ES is derivative-free, rank-based (only the ordering of scores matters, so hard penalties
need no tuning of their size), invariant to rotations and scalings of the search space (it learns the
correlations), has essentially one hyperparameter (the initial step), and its ask/tell interface evaluates a
whole population as one batch - exactly the unit a parallel sweep engine wants.  Nelder-Mead is sequential and
poor beyond ~5 dimensions; Bayesian optimisation suits tinier budgets but scales badly with the batch and the
dimension; ``cma`` is maintained, pure Python on numpy and pip-installable.

Hard penalties (each adds >= 100 to the score, so any feasible candidate ranks before any infeasible one):
synthesis failure, instability anywhere on the +-20 % mass/Ixx/Iyy grid
(:func:`controllers.registry.robust_stability_grid`), a failed or non-finite run, a *command* outside the
actuator limits, an FMVSS 126 failure in a sine with dwell, a suspension-deflection peak beyond the bump-stop
gap (compression or rebound).
"""
from __future__ import annotations

import base64
import copy
import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Collection, Sequence

import numpy as np

from . import catalogue

#: ISO 2631 keys of the metrics and which of them the targets count as "comfort" pairs
VERTICAL, ROLL, PITCH = "vertical_acc_wk_m_s2", "roll_acc_we_rad_s2", "pitch_acc_we_rad_s2"
ISO_KEYS = (VERTICAL, ROLL, PITCH)
BASELINES: tuple[str, ...] = tuple(catalogue.baselines())  # the reference of every ratio
EXCITED = 1e-3            # a pair counts where the passive car's value reaches this
TARGET_WORST = 1.15       # W_k vertical and W_e roll never above this ratio to the best baseline
TARGET_PITCH = 1.20       # W_e pitch never above this ratio
HARD = 100.0              # size of one hard penalty
#: score added per vertical/roll pair above the best baseline: the objective every shipped record was tuned with
LOSS_WEIGHT = 0.02
#: where the chosen weight set and tuning record of each controller live (``benchmarks/tune_comfort.py --write``)
TUNED_DIR = Path(__file__).resolve().parent / "tuned"


def load_tuned(controller: str) -> dict | None:
    """The tuning record of a controller (chosen weights in ``["best"]["weights"]``), None if there is none."""
    path = TUNED_DIR / f"{controller}.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text())


def record_digest(record: dict | None) -> str | None:
    """Short hash of a tuning record (part of the design inputs: a new record gives a new artifact)."""
    if record is None:
        return None
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=float).encode()).hexdigest()[:16]


def artifact_record(record: dict) -> dict:
    """What a design artifact's info carries of its tuning: budget, time, objective history, chosen weights."""
    keep = ("controller", "budget", "evaluations", "generations", "popsize", "seed", "sigma0", "optimiser",
            "wall_time_s", "parameters", "scenarios", "car")
    out = {k: record.get(k) for k in keep}
    if "loss_weight" in record:  # records before the option was added were all scored with LOSS_WEIGHT
        out["loss_weight"] = record["loss_weight"]
    if "pitch_cap" in record:  # records before the option was added were all scored with TARGET_PITCH
        out["pitch_cap"] = record["pitch_cap"]
    # only where a search set them
    for key in ("worst_cap", "travel_margin", "travel_margin_on", "pitch_hold", "pitch_ceilings", "roll_hold",
                "roll_ceilings", "hold_at"):
        if key in record:
            out[key] = record[key]
    if "design_model" in record:  # records written before the field do not name their design model
        out["design_model"] = record["design_model"]
    out["objective_history"] = [{"generation": h["generation"], "best": h["best_score"],
                                 "best_so_far": h["best_so_far"], "median": float(np.median(h["scores"])),
                                 "elapsed_s": h["elapsed_s"]} for h in record.get("history", [])]
    best = record.get("best") or {}
    out["chosen"] = {"x": best.get("x"), "score": best.get("score"), "generation": best.get("generation"),
                     "weights": best.get("weights"),
                     "wins": (best.get("breakdown") or {}).get("wins"),
                     "pairs": (best.get("breakdown") or {}).get("pairs"),
                     "worst_ratio": (best.get("breakdown") or {}).get("worst_ratio")}
    return out


@dataclass(frozen=True)
class TunedParameter:
    """One tuned scalar: ``10**x`` is written at ``path`` of the weight set, x in [lower, upper] (log10).

    ``path`` is a key path into the weights dict; an integer step indexes a tuple/list, e.g.
    ``("iso", "heave_wk", 0)`` is the alpha of the W_k objective, ``("damper_boost",)`` a top-level scalar.
    """

    name: str
    path: tuple
    lower: float
    upper: float
    start: float

    def __post_init__(self) -> None:
        if not self.lower <= self.start <= self.upper:
            raise ValueError(f"{self.name}: start {self.start} outside [{self.lower}, {self.upper}]")


def _jsonable(weights: Any) -> Any:
    if isinstance(weights, dict):
        return {k: _jsonable(v) for k, v in weights.items()}
    if isinstance(weights, (list, tuple)):
        return [_jsonable(v) for v in weights]
    if isinstance(weights, (np.floating, np.integer)):
        return weights.item()
    return weights


def apply(base: dict, parameters: Sequence[TunedParameter], x: Sequence[float]) -> dict:
    """The weight set of a candidate: ``base`` with ``10**x_i`` at each parameter's path (JSON form)."""
    w = _jsonable(copy.deepcopy(base))
    for par, xi in zip(parameters, x):
        node = w
        for key in par.path[:-1]:
            node = node[key]
        node[par.path[-1]] = float(10.0 ** float(xi))
    return w


# ---------------------------------------------------------------------------------------------------------
# the objective
# ---------------------------------------------------------------------------------------------------------
def pair_ratios(runs: dict, reference: dict, scenarios: Sequence[str]) -> list[dict]:
    """Every excited (scenario, ISO metric) pair: value, passive, best baseline (name, value), ratio."""
    out = []
    for s in scenarios:
        for k in ISO_KEYS:
            passive = reference["passive"][s]["iso2631"][k]
            if passive < EXCITED:
                continue
            base = {b: reference[b][s]["iso2631"][k] for b in BASELINES}
            best = min(base, key=base.get)
            m = runs.get(s, {})
            value = m["iso2631"][k] if "iso2631" in m else math.inf
            out.append({"scenario": s, "metric": k, "value": value, "passive": passive, "best": best,
                        "best_value": base[best], "ratio": value / base[best],
                        "to_passive": value / passive})
    return out


_SAMPLE_MEANS = ("value", "ratio", "to_passive", "to_skyhook", "passive", "best_value")


def mean_over_samples(pairs: Sequence[dict], case_of: dict[str, str]) -> list[dict]:
    """(scenario, metric) pairs of road samples merged into one pair per (case, metric).

    Each numeric field a pair has of ``value``, ``ratio``, ``to_passive``, ``to_skyhook``, ``passive`` and
    ``best_value`` becomes the mean over the case's samples, each ratio taken against its own sample's reference
    (the comparison stays paired, sample by sample); ``samples`` counts them and ``ratio_std`` is the samples'
    standard deviation of the ratio (0 for one sample).  Other fields are the first sample's.
    """
    groups: dict[tuple[str, str], list[dict]] = {}
    for p in pairs:
        groups.setdefault((case_of[p["scenario"]], p["metric"]), []).append(p)
    out = []
    for (case, metric), group in groups.items():
        merged = dict(group[0], scenario=case, samples=len(group))
        for key in _SAMPLE_MEANS:
            if key in merged:
                merged[key] = float(np.mean([q[key] for q in group]))
        merged["ratio_std"] = float(np.std([q["ratio"] for q in group], ddof=1)) if len(group) > 1 else 0.0
        out.append(merged)
    return out


def objective(result: dict, reference: dict, scenarios: Sequence[str], *,
              loss_weight: float = LOSS_WEIGHT, pitch_cap: float = TARGET_PITCH,
              case_of: dict[str, str] | None = None, pitch_hold: float = 0.0,
              pitch_ceilings: dict[str, float] | None = None,
              worst_cap: float = TARGET_WORST, travel_margin: float = 1.0,
              margin_scenarios: Collection[str] | None = None, roll_hold: float = 0.0,
              roll_ceilings: dict[str, float] | None = None) -> tuple[float, dict]:
    """Score of one evaluated candidate (smaller is better) and its breakdown.

    Soft part (the issue-11 targets as a smooth surrogate; r = value / best baseline over excited pairs):
    mean r over all pairs (vertical, roll, pitch) + 2 mean(max(0, r - 1)) over the vertical and roll pairs
    + 5 max(0, max r - ``worst_cap``) (vertical, roll) + 5 max(0, max r - ``pitch_cap``) (pitch)
    + 5 sum max(0, value/passive - 1) (vertical, roll: never worse than passive) + ``loss_weight`` per
    vertical/roll pair above 1 + 5 sum max(0, roll RMS / passive - 1) (the thesis's roll objective)
    [+ ``pitch_hold`` sum max(0, r - ceiling) over the pitch pairs with a ceiling] [+ ``roll_hold`` the same over
    the W_e roll pairs].  Hard part: see the module
    docstring.

    Parameters
    ----------
    result
        One evaluated candidate (:func:`controllers.evaluation.evaluate_batch`).
    reference
        ``{controller: {scenario: metrics}}`` of passive and the four baselines.
    scenarios
        The scenarios scored: names, or the entries a tuning problem holds (a scenario file's ``{"name",
        "toml"}``), which are scored by their name.
    loss_weight
        Score per vertical/roll pair above the best baseline (the T1 count).  The default, 0.02, makes the
        count a tie-breaker; 0.25 makes one more win worth a 0.05 rise of the worst ratio's hinge, so a search
        does not trade wins away for a lower mean (:func:`rescore` gives a record's score under another weight).
    pitch_cap
        The W_e pitch ratio above which the pitch hinge acts.  The default is the T3 target, 1.2; a search that
        must not raise the worst pitch of the design it starts from sets that design's worst pitch here.
    case_of
        Sample name -> case name when the scenarios are several road samples of each case
        (:func:`controllers.evaluation.road_samples`): each case's pairs are scored as their mean over its
        samples (:func:`mean_over_samples`); the hard penalties count every sample.
    pitch_hold
        Score per unit of W_e pitch ratio above its ceiling, summed over the pitch pairs (default 0: off).  It
        holds every case's pitch where the ceiling puts it, not only the worst one as ``pitch_cap`` does.
    pitch_ceilings
        ``"scenario|metric"`` -> ceiling ratio of the pitch pairs held (:func:`pitch_ratios` of the start point:
        the search may not raise any case's pitch above the design it starts from without paying for it).
    worst_cap
        The W_k vertical / W_e roll ratio above which the worst-ratio hinge acts.  The default is the T1 bound,
        1.15; a search that must not raise the worst ratio of the design it starts from sets that design's.
    travel_margin
        The fraction of each bump-stop gap at which the bump-stop penalty starts (default 1: at the gap).  Below
        1 the training car keeps that margin inside its stops, so a car with a few per cent more travel (the
        heavier validation car) stays off them (benchmarks/results/hinf-modal-blend-tuned.md).
    margin_scenarios
        The scenarios (by name) whose bump-stop penalty starts at ``travel_margin``; the others' starts at the
        gap.  Default None: every scenario (:attr:`TuningProblem.travel_margin_on` chooses the random roads).
    roll_hold
        Score per unit of W_e roll ratio above its ceiling, summed over the roll pairs (default 0: off): as
        ``pitch_hold``, for the roll a search must not give away.
    roll_ceilings
        ``"scenario|metric"`` -> ceiling ratio of the roll pairs held (:func:`held_ratios` of the design held).
    """
    scenarios = [s if isinstance(s, str) else s["name"] for s in scenarios]  # runs are keyed by name
    design = result.get("design", {})
    runs = result.get("runs", {})
    hard: dict[str, float] = {}
    if "failed" in design:
        hard["synthesis"] = 10 * HARD
    if design.get("grid_stable") is False:
        hard["grid_unstable"] = HARD * (1.0 + min(10.0, max(0.0, design.get("grid_worst_pole", 0.0))))
    for s in scenarios:
        m = runs.get(s)
        if m is None or "failed" in m or not m.get("extra", {}).get("finite", False):
            hard[f"failed:{s}"] = 10 * HARD
            continue
        ex = m["extra"]
        if ex["command_violations"]:
            hard[f"commands:{s}"] = HARD + ex["command_violations"] / 1000.0
        f = travel_margin if margin_scenarios is None or s in margin_scenarios else 1.0
        over = max(ex["max_compression_m"] - f * ex["bump_gap_compression_m"],
                   ex["max_rebound_m"] - f * ex["bump_gap_rebound_m"])
        if over > 0:
            hard[f"bump_stop:{s}"] = HARD + 1000.0 * over
        h = m.get("handling")
        if h is not None and "fmvss126_pass" in h and not h["fmvss126_pass"]:
            hard[f"fmvss126:{s}"] = HARD
    if any(k.startswith("failed") or k == "synthesis" for k in hard):
        return float(sum(hard.values())), {"hard": hard}
    pairs = pair_ratios(runs, reference, scenarios)
    if case_of:
        pairs = mean_over_samples(pairs, case_of)
    vr = [p for p in pairs if p["metric"] in (VERTICAL, ROLL)]
    pitch = [p for p in pairs if p["metric"] == PITCH]
    r_all = np.array([p["ratio"] for p in pairs])
    r_vr = np.array([p["ratio"] for p in vr])
    r_p = np.array([p["ratio"] for p in pitch]) if pitch else np.zeros(1)
    to_passive = np.array([p["to_passive"] for p in vr])
    roll_rms = np.array([runs[s]["rms"]["roll_deg"] / reference["passive"][s]["rms"]["roll_deg"]
                         for s in scenarios if reference["passive"][s]["rms"]["roll_deg"] > 1e-6])
    terms = {
        "mean_ratio": float(r_all.mean()),
        "above_1": 2.0 * float(np.maximum(0.0, r_vr - 1.0).mean()),
        "worst": 5.0 * max(0.0, float(r_vr.max()) - worst_cap),
        "pitch_worst": 5.0 * max(0.0, float(r_p.max()) - pitch_cap),
        "above_passive": 5.0 * float(np.maximum(0.0, to_passive - 1.0).sum()),
        "count_above_1": loss_weight * int(np.count_nonzero(r_vr > 1.0)),
        "roll_rms_above_passive": 5.0 * float(np.maximum(0.0, roll_rms - 1.0).sum()),
    }
    if pitch_hold > 0.0 and pitch_ceilings:  # absent when off: the breakdowns of earlier searches stay as they were
        terms["pitch_rise"] = pitch_hold * float(sum(
            max(0.0, p["ratio"] - pitch_ceilings[key]) for p in pitch
            if (key := f"{p['scenario']}|{p['metric']}") in pitch_ceilings))
    if roll_hold > 0.0 and roll_ceilings:
        terms["roll_rise"] = roll_hold * float(sum(
            max(0.0, p["ratio"] - roll_ceilings[key]) for p in vr
            if (key := f"{p['scenario']}|{p['metric']}") in roll_ceilings))
    score = float(sum(terms.values()) + sum(hard.values()))
    breakdown = {"terms": terms, "hard": hard,
                 "wins": int(np.count_nonzero(r_vr <= 1.0)), "pairs": int(r_vr.size),
                 "worst_ratio": float(r_vr.max()), "worst_pitch_ratio": float(r_p.max()),
                 "ratios": {f"{p['scenario']}|{p['metric']}": p["ratio"] for p in pairs}}
    return score, breakdown


def held_ratios(breakdown: dict, metric: str) -> dict[str, float]:
    """The ``metric`` ratios of a scored candidate's ``breakdown`` (``"scenario|metric"`` -> ratio): the ceilings
    of a search that holds that metric where the held design has it (:func:`objective`'s ``pitch_ceilings`` and
    ``roll_ceilings``)."""
    return {k: float(v) for k, v in breakdown.get("ratios", {}).items() if k.endswith(f"|{metric}")}


def pitch_ratios(breakdown: dict) -> dict[str, float]:
    """:func:`held_ratios` of the W_e pitch pairs."""
    return held_ratios(breakdown, PITCH)


def rescore(score: float, breakdown: dict, loss_weight: float) -> float:
    """``score`` of a scored candidate recomputed under another ``loss_weight`` (from its ``breakdown``).

    Only the count term depends on the weight, and the breakdown keeps the counted pairs and wins, so a stored
    record is re-scored without simulating it again.  A candidate with a hard failure keeps its score.
    """
    if "terms" not in breakdown:
        return float(score)
    losses = breakdown["pairs"] - breakdown["wins"]
    return float(score - breakdown["terms"]["count_above_1"] + loss_weight * losses)


# ---------------------------------------------------------------------------------------------------------
# the problem and the loop
# ---------------------------------------------------------------------------------------------------------
@dataclass
class TuningProblem:
    """What is tuned: the controller, its base weights, the tuned scalars and the training scenarios.

    ``reference`` is ``{controller: {scenario: metrics}}`` for ``passive`` and the four baselines on the same
    scenarios and car (:func:`controllers.evaluation.reference`).
    """

    controller: str
    base_weights: dict
    parameters: list[TunedParameter]
    scenarios: list[str]
    reference: dict = field(repr=False)
    car: dict = field(default_factory=dict)
    loss_weight: float = LOSS_WEIGHT  # the objective's score per vertical/roll pair above the best baseline
    pitch_cap: float = TARGET_PITCH   # the W_e pitch ratio above which the objective's pitch hinge acts
    #: sample name -> case name when ``scenarios`` holds several road samples per case (the objective scores each
    #: case by its samples' mean; :func:`controllers.evaluation.road_samples`); None: one sample per case
    case_of: dict[str, str] | None = None
    #: score per unit rise of a W_e pitch ratio above its ceiling (:func:`objective`); 0: off
    pitch_hold: float = 0.0
    #: ``"scenario|metric"`` -> the pitch ratio held (the start point's, :func:`pitch_ratios`)
    pitch_ceilings: dict[str, float] | None = None
    worst_cap: float = TARGET_WORST  # the W_k vertical / W_e roll ratio above which the worst-ratio hinge acts
    travel_margin: float = 1.0  # the fraction of each bump-stop gap at which the bump-stop penalty starts
    #: where ``travel_margin`` applies: ``"all"`` training scenarios, or ``"roads"``, the random (ISO 8608) roads
    #: only (a deterministic bump the design must ride at its gap keeps the penalty at the gap)
    travel_margin_on: str = "all"
    #: score per unit rise of a W_e roll ratio above its ceiling (:func:`objective`); 0: off
    roll_hold: float = 0.0
    #: ``"scenario|metric"`` -> the roll ratio held (:func:`held_ratios` of the design held)
    roll_ceilings: dict[str, float] | None = None
    #: whose ratios the holds keep: ``"start"``, the search's start point, or ``"shipped"``, the shipped design
    hold_at: str = "start"

    def spec(self, x: Sequence[float]) -> dict:
        """The candidate spec of the point x (what ``evaluate`` receives)."""
        return {"controller": self.controller, "weights": apply(self.base_weights, self.parameters, x),
                "scenarios": list(self.scenarios), "params": dict(self.car), "grid": True}

    def fingerprint(self) -> str:
        """Hash of everything that defines the problem (a state file of another problem is not resumed)."""
        payload = {"controller": self.controller, "base": _jsonable(self.base_weights),
                   "parameters": [asdict(p) for p in self.parameters], "scenarios": self.scenarios,
                   "car": self.car}
        if self.loss_weight != LOSS_WEIGHT:  # only when set: the fingerprints of the shipped searches hold
            payload["loss_weight"] = self.loss_weight
        if self.pitch_cap != TARGET_PITCH:
            payload["pitch_cap"] = self.pitch_cap
        if self.case_of:
            payload["case_of"] = self.case_of
        if self.worst_cap != TARGET_WORST:
            payload["worst_cap"] = self.worst_cap
        if self.travel_margin != 1.0:
            payload["travel_margin"] = self.travel_margin
        if self.travel_margin_on != "all":
            payload["travel_margin_on"] = self.travel_margin_on
        if self.pitch_hold > 0.0:  # the ceilings follow from the problem and its start point
            payload["pitch_hold"] = self.pitch_hold
        if self.roll_hold > 0.0:
            payload["roll_hold"] = self.roll_hold
        if self.hold_at != "start":
            payload["hold_at"] = self.hold_at
        return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def margin_scenarios(self) -> frozenset[str] | None:
        """The scenario names ``travel_margin`` applies to (:func:`objective`'s ``margin_scenarios``); None: all."""
        if self.travel_margin_on == "all":
            return None
        if self.travel_margin_on != "roads":
            raise ValueError(f"travel_margin_on: {self.travel_margin_on!r} is not 'all' or 'roads'")
        from .evaluation import scenario_name, scenario_of

        return frozenset(scenario_name(s) for s in self.scenarios if scenario_of(s).road.random is not None)


def _normalise(problem: TuningProblem):
    lo = np.array([p.lower for p in problem.parameters])
    hi = np.array([p.upper for p in problem.parameters])
    x0 = np.array([p.start for p in problem.parameters])
    return lo, hi, x0


def tune(problem: TuningProblem, *, evaluate: Callable[[list[dict]], list[dict]] | None = None,
         budget: int = 160, popsize: int | None = None, sigma0: float = 0.25, seed: int = 1,
         state_file: str | Path | None = None, log: Callable[[str], None] | None = print) -> dict:
    """CMA-ES over the problem's parameters; returns the tuning record.

    Parameters
    ----------
    problem
        What is tuned.
    evaluate
        ``evaluate(list_of_specs) -> list_of_results`` (results as :func:`controllers.evaluation.evaluate_spec`
        returns them); default :func:`controllers.evaluation.evaluate_batch` with 2 processes.
    budget
        Number of candidate evaluations (whole generations: the loop stops at the first generation boundary
        at or beyond it).
    popsize
        CMA-ES population (default ``4 + 3 ln n``).
    sigma0
        Initial step, as a fraction of each parameter's range (the search runs in [0, 1]^n).
    seed
        Seed of the CMA-ES sampling.
    state_file
        JSON file with the optimiser state and every evaluated candidate, written after each generation; an
        existing file of the same problem is resumed.

    Returns
    -------
    dict
        ``{"controller", "budget", "evaluations", "generations", "popsize", "seed", "sigma0", "parameters",
        "best": {"x", "weights", "score", "breakdown", "generation"}, "history": [{"generation", "scores",
        "best_score", "best_so_far", "elapsed_s"}], "wall_time_s", "optimiser"}``.
    """
    import cma

    if evaluate is None:
        from .evaluation import evaluate_batch

        def evaluate(specs):
            return evaluate_batch(specs, processes=2)
    lo, hi, x0 = _normalise(problem)
    span = hi - lo
    n = len(x0)
    state = _load_state(state_file, problem)
    if state is not None:
        es = _unpickle(state["es_pickle"])
        np.random.set_state(_rng_from_json(state["np_random_state"]))
        record = state["record"]
        if log:
            log(f"resumed {state_file}: {record['evaluations']} evaluations, {record['generations']} generations")
    else:
        opts = {"seed": seed, "bounds": [[0.0] * n, [1.0] * n], "verbose": -9}
        if popsize:
            opts["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(((x0 - lo) / span).tolist(), sigma0, opts)
        record = new_record(problem, budget, method="cma", popsize=es.popsize, seed=seed, sigma0=sigma0,
                            optimiser=f"CMA-ES (cma {cma.__version__}), bounds by cma's BoundTransform")
    record["budget"] = budget
    while record["evaluations"] < budget:
        t0 = time.perf_counter()
        U = es.ask()
        X = [lo + span * np.asarray(u) for u in U]
        scores = [s for s, _ in evaluate_generation(problem, X, evaluate, record)]
        es.tell(U, scores)
        elapsed = time.perf_counter() - t0
        close_generation(record, scores, elapsed, sigma=float(es.sigma))
        if state_file is not None:
            _save_state(state_file, es, record)
        if log:
            log(f"gen {record['generations']:3d}: {generation_summary(record, scores)}, {elapsed:.0f} s, "
                f"sigma {es.sigma:.3f}")
    return record


# ---------------------------------------------------------------------------------------------------------
# the record, shared by the two searches (this CMA-ES and controllers.compass)
# ---------------------------------------------------------------------------------------------------------
def new_record(problem: TuningProblem, budget: int, **fields: Any) -> dict:
    """An empty search record of ``problem`` (no evaluation yet) with the search's own ``fields``."""
    return {"controller": problem.controller, "fingerprint": problem.fingerprint(), "budget": budget,
            "evaluations": 0, "generations": 0, **fields,
            "parameters": [asdict(p) for p in problem.parameters], "scenarios": list(problem.scenarios),
            "car": problem.car, "loss_weight": problem.loss_weight, "pitch_cap": problem.pitch_cap,
            **({"case_of": dict(problem.case_of)} if problem.case_of else {}),
            **({"worst_cap": problem.worst_cap} if problem.worst_cap != TARGET_WORST else {}),
            **({"travel_margin": problem.travel_margin} if problem.travel_margin != 1.0 else {}),
            **({"travel_margin_on": problem.travel_margin_on} if problem.travel_margin_on != "all" else {}),
            **({"pitch_hold": problem.pitch_hold, "pitch_ceilings": dict(problem.pitch_ceilings or {})}
               if problem.pitch_hold > 0.0 else {}),
            **({"roll_hold": problem.roll_hold, "roll_ceilings": dict(problem.roll_ceilings or {})}
               if problem.roll_hold > 0.0 else {}),
            **({"hold_at": problem.hold_at} if problem.hold_at != "start" else {}),
            "base_weights": _jsonable(problem.base_weights), "best": None,
            "history": [], "candidates": [], "wall_time_s": 0.0}


def evaluate_generation(problem: TuningProblem, X: Sequence[np.ndarray], evaluate: Callable[[list[dict]], list[dict]],
                        record: dict) -> list[tuple[float, dict]]:
    """Evaluate the points ``X`` (parameter units) as one batch and score them.

    Each point joins ``record["candidates"]`` (generation ``record["generations"] + 1``), and ``record["best"]``
    becomes the lowest score so far.  Returns ``(score, breakdown)`` per point.
    """
    gen = record["generations"] + 1
    results = evaluate([problem.spec(x) for x in X])
    margin_scenarios = problem.margin_scenarios()
    scored = [objective(r, problem.reference, problem.scenarios, loss_weight=problem.loss_weight,
                        pitch_cap=problem.pitch_cap, case_of=problem.case_of, pitch_hold=problem.pitch_hold,
                        pitch_ceilings=problem.pitch_ceilings, worst_cap=problem.worst_cap,
                        travel_margin=problem.travel_margin, margin_scenarios=margin_scenarios,
                        roll_hold=problem.roll_hold, roll_ceilings=problem.roll_ceilings)
              for r in results]
    for x, (s, b), r in zip(X, scored, results):
        record["candidates"].append({"generation": gen, "x": [float(v) for v in x], "score": s,
                                     "breakdown": b, "design": r.get("design", {}),
                                     "iso": {sc: m.get("iso2631") for sc, m in r.get("runs", {}).items()}})
    k = int(np.argmin([s for s, _ in scored]))
    if record["best"] is None or scored[k][0] < record["best"]["score"]:
        record["best"] = {"x": [float(v) for v in X[k]], "weights": problem.spec(X[k])["weights"],
                          "score": scored[k][0], "breakdown": scored[k][1], "generation": gen}
    return scored


def close_generation(record: dict, scores: Sequence[float], elapsed: float, **extra: Any) -> None:
    """Count a scored generation in ``record``: evaluations, wall time, and its ``history`` entry (+ ``extra``)."""
    record["evaluations"] += len(scores)
    record["generations"] += 1
    record["wall_time_s"] += elapsed
    record["history"].append({"generation": record["generations"], "scores": list(scores),
                              "best_score": float(min(scores)), "best_so_far": record["best"]["score"],
                              "elapsed_s": elapsed, **extra})


def generation_summary(record: dict, scores: Sequence[float]) -> str:
    """``best B (so far S, wins W/P, worst R)``: the log line's common part."""
    b = record["best"]["breakdown"]
    return (f"best {min(scores):.4f} (so far {record['best']['score']:.4f}, wins {b.get('wins', '-')}/"
            f"{b.get('pairs', '-')}, worst {b.get('worst_ratio', float('nan')):.3f})")


def write_json_atomic(path: str | Path, payload: dict) -> None:
    """Write ``payload`` as JSON through a temporary file and a rename (a killed run leaves the old file whole)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(payload, default=float))
    tmp.replace(path)


def _pickle(es) -> str:
    return base64.b64encode(es.pickle_dumps()).decode("ascii")


def _unpickle(text: str):
    import pickle

    return pickle.loads(base64.b64decode(text))


def _rng_to_json(state) -> list:
    return [state[0], state[1].tolist(), int(state[2]), int(state[3]), float(state[4])]


def _rng_from_json(data: list):
    return (data[0], np.array(data[1], dtype=np.uint32), data[2], data[3], data[4])


def _save_state(path: str | Path, es, record: dict) -> None:
    write_json_atomic(path, {"record": record, "es_pickle": _pickle(es),
                             "np_random_state": _rng_to_json(np.random.get_state())})


def _load_state(path: str | Path | None, problem: TuningProblem) -> dict | None:
    if path is None or not Path(path).is_file():
        return None
    state = json.loads(Path(path).read_text())
    if state["record"].get("fingerprint") != problem.fingerprint():
        raise ValueError(f"{path}: state of another tuning problem (fingerprint differs); remove it or pick "
                         f"another file")
    return state


def summary(record: dict) -> dict:
    """The tuning record without the per-candidate list (what a design artifact's info carries)."""
    return {k: v for k, v in record.items() if k != "candidates"}


def plot_convergence(record: dict, path: str | Path, title: str | None = None) -> Path:
    """Convergence figure: every candidate's score per generation, the best so far, and sigma."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    for h in record["history"]:
        feasible = [s for s in h["scores"] if s < HARD]
        ax.plot([h["generation"]] * len(feasible), feasible, ".", color="0.6", ms=4)
        n_bad = len(h["scores"]) - len(feasible)
        if n_bad:
            ax.annotate(f"{n_bad}x", (h["generation"], 0.0), xycoords=("data", "axes fraction"), fontsize=6,
                        ha="center", va="bottom", color="tab:red")
    gens = [h["generation"] for h in record["history"]]
    ax.plot(gens, [h["best_so_far"] for h in record["history"]], "-", color="tab:blue", label="best so far")
    ax.set_ylabel("score (lower is better)")
    ax.set_yscale("log")
    method = "compass search" if record.get("method") == "compass" else "CMA-ES"
    ax.set_title(title or f"{record['controller']}: {method}, {record['evaluations']} evaluations, "
                          f"{record['wall_time_s'] / 60:.0f} min")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    ax2.plot(gens, [h["sigma"] for h in record["history"]], "-", color="tab:green")
    ax2.set_ylabel("sigma" if method == "CMA-ES" else "compass step")
    ax2.set_xlabel(("generation" if method == "CMA-ES" else "poll") + " (red: candidates with a hard penalty)")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["TunedParameter", "TuningProblem", "apply", "pair_ratios", "mean_over_samples", "objective",
           "pitch_ratios", "held_ratios", "rescore", "tune", "summary",
           "plot_convergence", "load_tuned", "record_digest", "artifact_record", "TUNED_DIR", "ISO_KEYS",
           "BASELINES"]
