"""``cosim tune``: one weight set of a MIMO controller tuned for ISO 2631-1 comfort by closed-loop simulation.

CMA-ES (:func:`controllers.tuning.tune`, the ``cma`` library) searches the log-scaled weight scalars of
:mod:`controllers.comfort` (about ten per controller).  Each candidate is designed once (synthesis plus the
±20 % sprung-mass / Ixx / Iyy stability grid), then run on every training scenario on the in-process
nonlinear car; the objective is the mean ratio of its W_k vertical, W_e roll and W_e pitch accelerations to
the best of the four semi-active baselines on the same scenario, with hard penalties for an unstable grid
point, a failed synthesis, a command outside the actuator limits, a bump-stop contact and FMVSS 126
(:func:`controllers.tuning.objective`).  One weight set for all scenarios, as in the thesis.

The designs and runs are tasks on a Dask cluster (a local one of ``workers`` processes, or an existing
scheduler), two phases per generation: all designs, then all (candidate, scenario) runs.

Everything is written to the output folder::

    OUT/tune-state.json        optimiser state and every candidate, after each generation (resumed on rerun)
    OUT/reference-<key>.json   passive car and baselines on the training scenarios (cache)
    OUT/tuning.json            the tuning record without the candidate list; copy it to
                               controllers/tuned/<controller>.json to make it the shipped weight set
    OUT/convergence.png        score per generation, best so far, CMA-ES step size
    OUT/<controller>-tuned.npz design artifact of the chosen weights, the tuning record in its JSON
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Callable, Sequence

from controllers.comfort import DESIGN_MODELS
from cosim.master.errors import ConfigurationError
from cosim.master.results import write_text_atomic

__all__ = ["tune_controller", "add_arguments", "run_tune", "training_scenarios", "dask_mapper", "STATE_NAME",
           "RECORD_NAME", "FIGURE_NAME", "MAX_BUDGET", "MAX_POPSIZE", "MAX_LOSS_WEIGHT", "PITCH_CAP_RANGE",
           "WORST_CAP_RANGE", "TRAVEL_MARGIN_RANGE", "MAX_PITCH_HOLD", "METHODS", "hold_ceilings"]

STATE_NAME = "tune-state.json"
RECORD_NAME = "tuning.json"
FIGURE_NAME = "convergence.png"
#: limits of the search size (a typo must not start a week-long run)
MAX_BUDGET = 20_000
MAX_POPSIZE = 500
MAX_LOSS_WEIGHT = 10.0  # per pair (a typo must not make the win count the whole objective)
PITCH_CAP_RANGE = (0.5, 3.0)  # --pitch-cap: a W_e pitch ratio to the best baseline
WORST_CAP_RANGE = (0.5, 3.0)  # --worst-cap: a W_k vertical / W_e roll ratio to the best baseline
TRAVEL_MARGIN_RANGE = (0.5, 1.0)  # --travel-margin: a fraction of the bump-stop gap
HOLD_AT = ("start", "shipped")  # --hold-at: whose ratios --pitch-hold and --roll-hold keep
TRAVEL_MARGIN_ON = ("all", "roads")  # --travel-margin-on: the training scenarios the margin applies to
MAX_PITCH_HOLD = 100.0  # --pitch-hold: score per unit of pitch ratio above its ceiling
MAX_SAMPLES = 32  # --samples: road samples per random-road case (each one more run per candidate)
#: the search methods: CMA-ES (controllers.tuning.tune) and compass search (controllers.compass.compass_search)
METHODS = ("cma", "compass")


def training_scenarios(entries: Sequence[str] | None) -> list:
    """The training scenarios: built-in names or scenario files (default: the ten built-ins).

    Parameters
    ----------
    entries
        Built-in scenario names or paths of scenario TOML files; None for
        :data:`controllers.evaluation.TRAINING_SCENARIOS`.

    Returns
    -------
    list
        Names (built-ins) and ``{"name", "toml"}`` dicts (files), as the evaluation functions take them.

    Raises
    ------
    ConfigurationError
        Two scenarios share a name.
    plant.scenario.ScenarioError
        An unknown name or an invalid file (its message names the file and the key).
    """
    from controllers.evaluation import TRAINING_SCENARIOS
    from plant.scenario import parse_scenario
    from plant.scenarios import builtin_scenarios, scenario_path

    if not entries:
        return list(TRAINING_SCENARIOS)
    out: list = []
    for entry in entries:
        path = scenario_path(entry)  # raises the standard "unknown scenario" / "no such file" error
        text = path.read_text(encoding="utf-8")
        sc = parse_scenario(text, source=str(path))  # an invalid file fails here, naming the key
        out.append(entry if entry in builtin_scenarios() else {"name": sc.name, "toml": text})
    names = [e if isinstance(e, str) else e["name"] for e in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigurationError(f"--scenario: the scenario name {dup[0]!r} is given twice")
    return out


def dask_mapper(client) -> Callable[[Callable, list], list]:
    """``mapper(function, items) -> results`` on a Dask client (for :func:`controllers.evaluation.evaluate_with`).

    Each item is one task (``pure=False``: a candidate evaluated twice is run twice, never served from the
    results of another generation).
    """
    def mapper(function: Callable, items: list) -> list:
        if not items:
            return []
        return client.gather(client.map(function, items, pure=False))
    return mapper


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``cosim tune`` (the CLI parser's subcommand)."""
    p.add_argument("--controller", required=True,
                   help="designed controller with a tuning problem (controllers/comfort.py: lqr-ca, hinf-ca)")
    p.add_argument("--scenario", action="append",
                   help="training scenario, built-in name or file (repeatable; default: the ten built-ins)")
    p.add_argument("--budget", type=int, default=140,
                   help="candidate evaluations (default 140); compass: the start point counts one and polls run "
                        "whole (2 per scalar each), so the last poll may go past the budget")
    p.add_argument("--popsize", type=int, default=10, help="CMA-ES population (default 10)")
    p.add_argument("--method", default="cma", choices=METHODS,
                   help="cma: CMA-ES over all scalars (default); compass: compass search from the start point, "
                        "one scalar at a time (a local polish, e.g. with --start)")
    p.add_argument("--sigma0", type=float, default=0.25,
                   help="initial step, fraction of each parameter's range: CMA-ES sigma or compass step "
                        "(default 0.25)")
    p.add_argument("--seed", type=int, default=1, help="CMA-ES seed (default 1)")
    p.add_argument("--design-model", default=None, choices=sorted({m for ms in DESIGN_MODELS.values() for m in ms}),
                   help="the design model searched (default: the one the --start record names, else thesis); "
                        "lqr-ca: arb-command adds the ARB command-rate weight, arb-lag-share the allocation's share "
                        "of the ARB lag, arb-lag-share+damper-roll also the R factor on the dampers' left-right "
                        "force difference, ...+high-pass also a high-pass weight on that difference (size, corner); "
                        "hinf-ca: parts joined by '+' (controllers.comfort.HINF_MODELS): heave-road "
                        "adds a common-mode heave road and its size, roll-road a roll road and its size, feedforward "
                        "the static a_y feed-forward on the ARB commands, deflection-lf the deflection weight's "
                        "low-frequency factor, arb-lag-share the allocation's share of the ARB lag; modal-blend "
                        "searches the heave half of a two-design blend (controllers.hinf.modal_blend) with the "
                        "shipped roll half")
    p.add_argument("--loss-weight", type=float, default=None, metavar="W",
                   help="objective score per W_k vertical / W_e roll pair above the best baseline (default 0.02, "
                        "the weight of the shipped searches; 0.25 keeps a search from trading wins for a lower "
                        "mean, controllers.tuning.objective)")
    p.add_argument("--pitch-cap", type=float, default=None, metavar="R",
                   help="W_e pitch ratio to the best baseline above which the objective's pitch hinge acts "
                        "(default 1.2, the T3 target); the worst pitch of the --start design keeps a search from "
                        "raising it")
    p.add_argument("--worst-cap", type=float, default=None, metavar="R",
                   help="W_k vertical / W_e roll ratio to the best baseline above which the objective's worst-ratio "
                        "hinge acts (default 1.15, the T1 bound); the worst ratio of the --start design keeps a "
                        "search from raising it")
    p.add_argument("--travel-margin", type=float, default=None, metavar="F",
                   help="fraction of each bump-stop gap at which the objective's bump-stop penalty starts "
                        "(default 1: at the gap; 0.9 keeps the training car 10 %% inside its stops)")
    p.add_argument("--travel-margin-on", choices=TRAVEL_MARGIN_ON, default="all",
                   help="where --travel-margin applies: every training scenario (all, the default) or the random "
                        "ISO 8608 roads only (roads: a deterministic bump keeps its penalty at the gap)")
    p.add_argument("--pitch-hold", type=float, default=None, metavar="W",
                   help="objective score per unit rise of a W_e pitch ratio above the start point's (or, with "
                        "--hold-at shipped, the shipped design's) on the same training case, summed over the cases "
                        "(default 0: off); that design runs once more before the search to give the ceilings")
    p.add_argument("--roll-hold", type=float, default=None, metavar="W",
                   help="objective score per unit rise of a W_e roll ratio above the held design's on the same "
                        "training case, summed over the cases (default 0: off)")
    p.add_argument("--hold-at", choices=HOLD_AT, default="start",
                   help="whose ratios --pitch-hold and --roll-hold keep: the search's start point (start, the "
                        "default) or the shipped design (shipped); that design runs once before the search")
    p.add_argument("--samples", type=int, default=1, metavar="K",
                   help="road samples per random-road training scenario (its seed, then seed + 1000 i; default 1): "
                        "the objective scores each case by the mean of its samples' ratios, so the search does not "
                        "fit one 10 s sample (benchmarks/results/ratio-seed-spread.md)")
    p.add_argument("--start", default=None, metavar="RECORD",
                   help="warm start: begin at the best point of a tuning record of the same controller "
                        "(OUT/tuning.json of an earlier run, or controllers/tuned/<controller>.json); a parameter "
                        "the record did not tune keeps its own start")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None,
                       help="worker processes of a local Dask cluster (default: the machine's cores)")
    where.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.add_argument("--out", required=True, help="output folder (an existing tuning state there is resumed)")


def run_tune(args: argparse.Namespace) -> int:
    """Run ``cosim tune`` with parsed ``args`` (:func:`add_arguments`); returns the exit code."""
    tune_controller(args.controller, out=args.out, scenarios=args.scenario, budget=args.budget,
                    popsize=args.popsize, sigma0=args.sigma0, seed=args.seed, workers=args.workers,
                    scheduler=args.scheduler, start=args.start, design_model=args.design_model,
                    method=args.method, loss_weight=args.loss_weight, pitch_cap=args.pitch_cap,
                    pitch_hold=args.pitch_hold, worst_cap=args.worst_cap, samples=args.samples,
                    travel_margin=args.travel_margin, travel_margin_on=args.travel_margin_on,
                    roll_hold=args.roll_hold, hold_at=args.hold_at)
    return 0


def warm_start(problem, record: str | Path):
    """``problem`` started at the best point of an earlier tuning ``record`` (a JSON file) of the same controller.

    Each parameter the record tuned starts at the record's best ``x`` (clipped into the parameter's bounds); a
    parameter the record did not have (a problem grown by one scalar) keeps its own start.  The starts are part
    of the problem's fingerprint, so a warm-started run keeps its own resumable state.

    Raises
    ------
    ConfigurationError
        The file is not a tuning record, or it tuned another controller or a parameter the problem does not have.
    """
    import dataclasses

    path = Path(record)
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
        names = [p["name"] for p in rec["parameters"]]
        x = [float(v) for v in rec["best"]["x"]]
        controller = rec["controller"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigurationError(f"--start: {path} is not a readable tuning record ({type(exc).__name__}: {exc})") \
            from None
    if controller != problem.controller:
        raise ConfigurationError(f"--start: {path} tuned {controller!r}, not {problem.controller!r}")
    unknown = sorted(set(names) - {p.name for p in problem.parameters})
    if unknown or len(x) != len(names):
        raise ConfigurationError(f"--start: {path} tuned parameters {problem.controller!r}'s problem does not have: "
                                 f"{', '.join(unknown) or 'x and parameters differ in length'} (a record of another "
                                 f"design model? give its --design-model)")
    best = dict(zip(names, x))
    problem.parameters = [dataclasses.replace(p, start=min(max(best[p.name], p.lower), p.upper))
                          if p.name in best else p for p in problem.parameters]
    return problem


def recorded_design_model(record: str | Path, controller: str) -> str | None:
    """The design model a tuning ``record`` names (records from before the field: None).

    An unreadable record, or a model ``controller`` does not have, gives None here; :func:`warm_start` and the
    option checks then report it.
    """
    from controllers.comfort import DESIGN_MODELS

    try:
        model = json.loads(Path(record).read_text(encoding="utf-8")).get("design_model")
    except (OSError, ValueError, AttributeError):
        return None
    return model if model in DESIGN_MODELS.get(controller, ()) else None


def hold_ceilings(problem, evaluate: Callable[[list[dict]], list[dict]]) -> tuple[dict, dict]:
    """The W_e pitch and W_e roll ratios of the design ``problem.hold_at`` names (its start point, or the shipped
    design) on its training cases: the ceilings ``--pitch-hold`` and ``--roll-hold`` price a rise above
    (:func:`controllers.tuning.held_ratios`).  One evaluation of that design.

    Raises
    ------
    ConfigurationError
        The design fails a hard constraint that leaves it without ratios (a failed synthesis or run).
    """
    from controllers import tuning

    if problem.hold_at == "shipped":  # no weight overrides: the shipped record's design
        spec = {**problem.spec([p.start for p in problem.parameters]), "weights": None, "grid": False}
    else:
        spec = problem.spec([p.start for p in problem.parameters])
    [result] = evaluate([spec])
    _, breakdown = tuning.objective(result, problem.reference, problem.scenarios, loss_weight=problem.loss_weight,
                                    pitch_cap=problem.pitch_cap, case_of=problem.case_of,
                                    worst_cap=problem.worst_cap, travel_margin=problem.travel_margin)
    pitch, roll = tuning.held_ratios(breakdown, tuning.PITCH), tuning.held_ratios(breakdown, tuning.ROLL)
    if not (pitch or roll):
        raise ConfigurationError(f"--hold-at {problem.hold_at}: that design has no ratios to hold (hard failure: "
                                 f"{', '.join(sorted(breakdown.get('hard', {}))) or 'none'})")
    return pitch, roll


def _progress(total: int, initial: int):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="candidate", desc="tune", file=sys.stderr, mininterval=0.5,
                dynamic_ncols=True)


def tune_controller(controller: str, *, out: str | Path, scenarios: Sequence[str] | None = None,
                    budget: int = 140, popsize: int = 10, sigma0: float = 0.25, seed: int = 1,
                    workers: int | None = None, scheduler: str | None = None, start: str | Path | None = None,
                    design_model: str | None = None, method: str = "cma", loss_weight: float | None = None,
                    pitch_cap: float | None = None, pitch_hold: float | None = None,
                    worst_cap: float | None = None, samples: int = 1, travel_margin: float | None = None,
                    travel_margin_on: str = "all", roll_hold: float | None = None, hold_at: str = "start",
                    log: Callable[[str], None] | None = None) -> dict:
    """Tune ``controller``'s weight set on the training scenarios and write the results to ``out``.

    Parameters
    ----------
    controller
        A tunable designed controller (a key of :data:`controllers.comfort.PROBLEMS`).
    out
        Output folder (created); an existing ``tune-state.json`` of the same problem is resumed.
    scenarios
        Training scenarios (built-in names or files); default the ten built-ins.
    budget
        Candidate evaluations in total (whole generations: the last may go past it).
    popsize, sigma0, seed
        CMA-ES population, initial step (fraction of each parameter's range) and seed; with
        ``method="compass"`` only ``sigma0`` is used, as the initial compass step.
    workers
        Worker processes of a local Dask cluster (default: the machine's cores).
    scheduler
        Address of an existing Dask scheduler instead of a local cluster (``tcp://host:8786``).
    start
        A tuning record to warm-start from (:func:`warm_start`); default the problem's own start point.
    design_model
        The design model of the problem, one of ``controllers.comfort.DESIGN_MODELS[controller]``: ``"thesis"``
        (default), ``"arb-command"`` for ``lqr-ca`` (:func:`controllers.comfort.lqr_problem_parts`) or
        ``"heave-road"`` for ``hinf-ca`` (:func:`controllers.comfort.hinf_problem_parts`).  Default with
        ``start``: the model the record names (:func:`recorded_design_model`), else ``"thesis"``.  The record
        written names it.
    method
        ``"cma"`` (:func:`controllers.tuning.tune`) or ``"compass"`` (:func:`controllers.compass.compass_search`,
        from the start point).
    loss_weight
        The objective's score per vertical/roll pair above the best baseline (default
        :data:`controllers.tuning.LOSS_WEIGHT`, 0.02); part of the problem's fingerprint when set.
    pitch_cap
        The W_e pitch ratio above which the objective's pitch hinge acts (default
        :data:`controllers.tuning.TARGET_PITCH`, 1.2); part of the problem's fingerprint when set.
    pitch_hold
        The objective's score per unit rise of a W_e pitch ratio above the held design's (``hold_at``) on the
        same case (:func:`hold_ceilings`); default 0, off.  Part of the problem's fingerprint when set.
    worst_cap
        The W_k vertical / W_e roll ratio above which the worst-ratio hinge acts (default
        :data:`controllers.tuning.TARGET_WORST`, 1.15); part of the problem's fingerprint when set.
    samples
        Road samples per random-road training scenario (:func:`controllers.evaluation.road_samples`: its own
        seed, then seed + 1000 i); the objective scores each case by its samples' mean ratios.  Default 1.
    travel_margin
        The fraction of each bump-stop gap at which the objective's bump-stop penalty starts (default 1, at the
        gap); part of the problem's fingerprint when set.
    travel_margin_on
        Where ``travel_margin`` applies: ``"all"`` training scenarios (default) or ``"roads"``, the random roads
        only; part of the problem's fingerprint when not ``"all"``.
    roll_hold
        As ``pitch_hold``, for each W_e roll ratio; default 0, off.  Part of the problem's fingerprint when set.
    hold_at
        Whose ratios the holds keep: ``"start"`` (default), the start point, or ``"shipped"``, the shipped design
        (:func:`hold_ceilings`); part of the problem's fingerprint when not ``"start"``.
    log
        Receives one line per generation (default: stderr).

    Returns
    -------
    dict
        The tuning record (:func:`controllers.tuning.summary`), also written to ``OUT/tuning.json``.

    Raises
    ------
    ConfigurationError
        Bad options, or ``OUT`` holds the state of another tuning problem.
    """
    import os

    from controllers import comfort, compass, tuning
    from controllers.evaluation import design_candidate, evaluate_with, reference, road_samples
    from plant.params import load_params

    from .sweep.engine import local_client, remote_client

    if controller not in comfort.PROBLEMS:
        raise ConfigurationError(f"--controller: {controller!r} has no tuning problem; tunable: "
                                 f"{', '.join(sorted(comfort.PROBLEMS))}")
    if design_model is not None and design_model not in comfort.DESIGN_MODELS[controller]:
        raise ConfigurationError(f"--design-model: {controller} has the design models "
                                 f"{', '.join(comfort.DESIGN_MODELS[controller])}, not {design_model!r}")
    if method not in METHODS:
        raise ConfigurationError(f"--method: {method!r} is not one of {', '.join(METHODS)}")
    if not 1 <= budget <= MAX_BUDGET:
        raise ConfigurationError(f"--budget: {budget} is outside 1..{MAX_BUDGET}")
    if not 2 <= popsize <= MAX_POPSIZE:
        raise ConfigurationError(f"--popsize: {popsize} is outside 2..{MAX_POPSIZE}")
    if not 0.0 < sigma0 <= 1.0:
        raise ConfigurationError(f"--sigma0: {sigma0} is outside (0, 1] (a fraction of each parameter's range)")
    if workers is not None and workers < 1:
        raise ConfigurationError(f"--workers: {workers} is below 1")
    for option, value, (lo, hi) in (("--loss-weight", loss_weight, (0.0, MAX_LOSS_WEIGHT)),
                                    ("--pitch-cap", pitch_cap, PITCH_CAP_RANGE),
                                    ("--worst-cap", worst_cap, WORST_CAP_RANGE),
                                    ("--travel-margin", travel_margin, TRAVEL_MARGIN_RANGE),
                                    ("--pitch-hold", pitch_hold, (0.0, MAX_PITCH_HOLD)),
                                    ("--roll-hold", roll_hold, (0.0, MAX_PITCH_HOLD))):
        if value is not None and not (math.isfinite(value) and lo <= value <= hi):
            raise ConfigurationError(f"{option}: {value} is outside {lo:g}..{hi:g}")
    if travel_margin_on not in TRAVEL_MARGIN_ON:
        raise ConfigurationError(f"--travel-margin-on: {travel_margin_on!r} is not one of "
                                 f"{', '.join(TRAVEL_MARGIN_ON)}")
    if hold_at not in HOLD_AT:
        raise ConfigurationError(f"--hold-at: {hold_at!r} is not one of {', '.join(HOLD_AT)}")
    if hold_at != "start" and not (pitch_hold or roll_hold):
        raise ConfigurationError("--hold-at: it needs --pitch-hold W or --roll-hold W")
    if travel_margin_on != "all" and travel_margin is None:
        raise ConfigurationError("--travel-margin-on: it needs --travel-margin F")
    if not 1 <= samples <= MAX_SAMPLES:
        raise ConfigurationError(f"--samples: {samples} is outside 1..{MAX_SAMPLES}")
    entries = training_scenarios(scenarios)
    case_of = None
    if samples > 1:
        entries, case_of = road_samples(entries, samples)
    names = [e if isinstance(e, str) else e["name"] for e in entries]
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigurationError(f"--out: {out} exists and is not a folder")
    state_file = out / STATE_NAME
    previous = None
    if state_file.is_file():
        try:
            previous = json.loads(state_file.read_text(encoding="utf-8"))["record"]
        except (ValueError, KeyError) as exc:
            raise ConfigurationError(f"{state_file}: not a tuning state ({exc}); remove it or use another --out") \
                from None
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    if design_model is None and start is not None:  # a record names the design model it was tuned on
        design_model = recorded_design_model(start, controller)
    design_model = design_model or comfort.DESIGN_MODELS[controller][0]
    options = {"model": design_model}
    # the reference joins below (not fingerprinted)
    problem = comfort.problem(controller, {}, entries, loss_weight=loss_weight, pitch_cap=pitch_cap,
                              case_of=case_of, pitch_hold=pitch_hold or 0.0, worst_cap=worst_cap,
                              travel_margin=1.0 if travel_margin is None else travel_margin,
                              travel_margin_on=travel_margin_on, roll_hold=roll_hold or 0.0, hold_at=hold_at,
                              **options)
    origin = None
    if start is not None:
        problem = warm_start(problem, start)
        # where the search began and what that run cost, read now (not after the run: the file may change)
        earlier = json.loads(Path(start).read_text(encoding="utf-8"))
        origin = {"record": str(start), "evaluations": earlier.get("evaluations"),
                  "wall_time_s": earlier.get("wall_time_s"), "x": earlier["best"]["x"]}
    if previous is not None and previous.get("fingerprint") != problem.fingerprint():
        raise ConfigurationError(f"{state_file} holds the tuning of another problem (controller, scenarios "
                                 f"or parameters differ); use another --out")
    if previous is not None and previous.get("method", "cma") != method:
        raise ConfigurationError(f"{state_file} holds a {previous.get('method', 'cma')} search, not {method}; "
                                 f"use another --out")

    with ExitStack() as stack:
        out.mkdir(parents=True, exist_ok=True)
        if scheduler is not None:
            client = stack.enter_context(remote_client(scheduler))
            where = f"the Dask cluster at {scheduler}"
        else:
            n = workers or os.cpu_count() or 1
            scratch = out / ".dask-scratch"
            stack.callback(shutil.rmtree, scratch, True)
            client = stack.enter_context(local_client(n, scratch=scratch))
            where = f"a local Dask cluster of {n} worker process{'es' if n > 1 else ''}"
        mapper = dask_mapper(client)

        def evaluate(specs: list[dict]) -> list[dict]:
            return evaluate_with(specs, mapper)

        search = f"population {popsize}" if method == "cma" else f"compass search, step {sigma0:g}"
        log(f"tune {controller}: {len(names)} training scenario(s), budget {budget}, {search}, "
            f"on {where} -> {out}")
        problem.reference = reference(entries, cache_dir=out, evaluate=evaluate)
        if problem.pitch_hold > 0.0 or problem.roll_hold > 0.0:  # a resumed search keeps its ceilings
            needed = [k for k, w in (("pitch_ceilings", problem.pitch_hold), ("roll_ceilings", problem.roll_hold))
                      if w > 0.0]
            held = previous or {}
            if not all(k in held for k in needed):
                held = dict(zip(("pitch_ceilings", "roll_ceilings"), hold_ceilings(problem, evaluate)))
            whose = "the start point's" if problem.hold_at == "start" else "the shipped design's"
            for name, hold, key in (("pitch", problem.pitch_hold, "pitch_ceilings"),
                                    ("roll", problem.roll_hold, "roll_ceilings")):
                if hold > 0.0:
                    setattr(problem, key, held[key])
                    log(f"{name} held at {whose} ratios: " + ", ".join(
                        f"{k.split('|')[0]} {v:.4f}" for k, v in held[key].items()))
        done = int(previous["evaluations"]) if previous else 0
        bar = stack.enter_context(_progress(max(budget, done), min(done, budget)))

        def counted(specs: list[dict]) -> list[dict]:
            results = evaluate(specs)
            bar.update(len(specs))
            return results

        def to_bar(line: str) -> None:
            bar.write(line, file=sys.stderr)

        if method == "compass":
            record = compass.compass_search(problem, evaluate=counted, budget=budget, step=sigma0,
                                            state_file=state_file, log=to_bar)
        else:
            record = tuning.tune(problem, evaluate=counted, budget=budget, popsize=popsize, sigma0=sigma0,
                                 seed=seed, state_file=state_file, log=to_bar)
    summary = tuning.summary(record)
    summary["design_model"] = design_model
    if origin is not None:  # the total cost of a warm-started tuning is the sum of both runs'
        summary["warm_start"] = origin
    write_text_atomic(out / RECORD_NAME, json.dumps(summary, indent=1, default=float) + "\n")
    tuning.plot_convergence(record, out / FIGURE_NAME)
    artifact, _ = design_candidate(controller, record["best"]["weights"], load_params())
    artifact.info["tuning"] = tuning.artifact_record(summary)
    artifact.save(out / f"{controller}-tuned.npz")
    best = record["best"]["breakdown"]
    log(f"tune {controller}: best score {record['best']['score']:.4f} after {record['evaluations']} evaluations "
        f"({record['wall_time_s'] / 60:.1f} min): {best.get('wins')}/{best.get('pairs')} W_k / W_e roll pairs at "
        f"or below the best baseline, worst ratio {best.get('worst_ratio', float('nan')):.3f} -> {out}")
    return summary
