"""Compass search: a local, derivative-free polish of a tuned weight set, one coordinate at a time.

The CMA-ES of :func:`controllers.tuning.tune` explores all scalars at once; near a good point most of its samples
move every coordinate and come out worse (a warm CMA-ES run of 40 evaluations from the shipped LQR + CA point
never beat it), while a single scalar moved alone may still improve the score.  Compass search (the coordinate
pattern search of Kolda, Lewis & Torczon, "Optimization by direct search", SIAM Review 45(3), 2003, section 3)
polls exactly those moves:

1. from the current point u (each parameter scaled to [0, 1] over its bounds), evaluate the 2n points u ± s e_i
   (clipped to the bounds; a move that the bound cancels is skipped) as one batch;
2. move to the best of them if it scores lower than u, keeping s; otherwise halve s;
3. stop when the budget is spent (whole polls: the last may go past it) or s falls below ``min_step``.

It is deterministic (no seed), needs no gradient, and its poll is one batch of independent evaluations, the unit
the parallel evaluators want.  The record has the shape of a CMA-ES record (``history`` per poll, ``best``,
``candidates``), so :func:`controllers.tuning.plot_convergence` and :func:`controllers.tuning.artifact_record`
read it unchanged; ``sigma`` in the history is the compass step s.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .tuning import TuningProblem, _jsonable, objective

__all__ = ["METHOD", "compass_search", "poll_points"]

METHOD = "compass"


def poll_points(u: Sequence[float], step: float) -> list[np.ndarray]:
    """The compass poll of ``u`` in the unit box: u + s e_i and u - s e_i, clipped, without moves a bound cancels."""
    u = np.asarray(u, dtype=float)
    out = []
    for i in range(len(u)):
        for sign in (1.0, -1.0):
            v = u.copy()
            v[i] = min(max(v[i] + sign * step, 0.0), 1.0)
            if v[i] != u[i]:
                out.append(v)
    return out


def compass_search(problem: TuningProblem, *, evaluate: Callable[[list[dict]], list[dict]], budget: int = 100,
                   step: float = 0.1, min_step: float = 0.01, state_file: str | Path | None = None,
                   log: Callable[[str], None] | None = print) -> dict:
    """Compass search from the problem's start point; returns the tuning record.

    Parameters
    ----------
    problem
        What is tuned; the search starts at its parameters' ``start`` values (a warm start sets them).
    evaluate
        ``evaluate(list_of_specs) -> list_of_results`` (:func:`controllers.evaluation.evaluate_spec` results).
    budget
        Candidate evaluations (whole polls: the loop stops at the first poll boundary at or beyond it); the
        start point counts as one.
    step
        Initial compass step, as a fraction of each parameter's range.
    min_step
        The search ends when the step falls below this.
    state_file
        JSON file with the search state, written after every poll; an existing file of the same problem is
        resumed exactly (the search is deterministic).

    Returns
    -------
    dict
        ``{"controller", "method", "budget", "evaluations", "generations", "popsize", "seed", "sigma0",
        "min_step", "parameters", "best", "history", "candidates", "wall_time_s", "optimiser", "current"}``;
        one history entry per poll, with the point the search stands on after it (``x``).
    """
    lo = np.array([p.lower for p in problem.parameters])
    hi = np.array([p.upper for p in problem.parameters])
    span = hi - lo
    record = _load(state_file, problem)
    if record is None:
        u0 = (np.array([p.start for p in problem.parameters]) - lo) / span
        record = {"controller": problem.controller, "fingerprint": problem.fingerprint(), "method": METHOD,
                  "budget": budget, "evaluations": 0, "generations": 0, "popsize": 2 * len(u0), "seed": None,
                  "sigma0": step, "min_step": min_step, "parameters": [asdict(p) for p in problem.parameters],
                  "scenarios": list(problem.scenarios), "car": problem.car,
                  "base_weights": _jsonable(problem.base_weights), "best": None, "history": [], "candidates": [],
                  "wall_time_s": 0.0, "current": {"u": u0.tolist(), "score": None, "step": step},
                  "optimiser": "compass search (Kolda, Lewis & Torczon 2003), controllers/compass.py"}
    elif log:
        log(f"resumed {state_file}: {record['evaluations']} evaluations, {record['generations']} polls")
    record["budget"] = budget
    while record["evaluations"] < budget and record["current"]["step"] >= min_step:
        t0 = time.perf_counter()
        cur = record["current"]
        u = np.asarray(cur["u"])
        points = poll_points(u, cur["step"])
        if cur["score"] is None:  # the start point is scored in the first poll's batch
            points = [u] + points
        X = [lo + span * p for p in points]
        results = evaluate([problem.spec(x) for x in X])
        scored = [objective(r, problem.reference, problem.scenarios) for r in results]
        scores = [s for s, _ in scored]
        gen = record["generations"] + 1
        for x, (s, b), r in zip(X, scored, results):
            record["candidates"].append({"generation": gen, "x": [float(v) for v in x], "score": s,
                                         "breakdown": b, "design": r.get("design", {}),
                                         "iso": {sc: m.get("iso2631") for sc, m in r.get("runs", {}).items()}})
        if cur["score"] is None:
            cur["score"] = scores[0]
            _set_best(record, problem, X[0], scored[0], gen)
        k = int(np.argmin(scores))
        moved = scores[k] < cur["score"]
        if moved:
            cur["u"], cur["score"] = points[k].tolist(), scores[k]
            _set_best(record, problem, X[k], scored[k], gen)
        else:
            cur["step"] = cur["step"] / 2.0
        elapsed = time.perf_counter() - t0
        record["evaluations"] += len(X)
        record["generations"] = gen
        record["wall_time_s"] += elapsed
        record["history"].append({"generation": gen, "scores": scores, "best_score": float(min(scores)),
                                  "best_so_far": record["best"]["score"], "elapsed_s": elapsed,
                                  "sigma": float(cur["step"] if moved else 2.0 * cur["step"]), "moved": moved,
                                  "x": (lo + span * np.asarray(cur["u"])).tolist()})
        if state_file is not None:
            _save(state_file, record)
        if log:
            b = record["best"]["breakdown"]
            what = (f"moved along {_moved_parameter(problem, u, points[k])}" if moved
                    else f"no better point, step -> {cur['step']:.4f}")
            log(f"poll {gen:3d}: best {min(scores):.4f} (so far {record['best']['score']:.4f}, "
                f"wins {b.get('wins', '-')}/{b.get('pairs', '-')}, worst {b.get('worst_ratio', float('nan')):.3f}),"
                f" {what}, {elapsed:.0f} s")
    return record


def _set_best(record: dict, problem: TuningProblem, x: np.ndarray, scored: tuple, gen: int) -> None:
    score, breakdown = scored
    if record["best"] is None or score < record["best"]["score"]:
        record["best"] = {"x": [float(v) for v in x], "weights": problem.spec(x)["weights"], "score": score,
                          "breakdown": breakdown, "generation": gen}


def _moved_parameter(problem: TuningProblem, u: np.ndarray, v: np.ndarray) -> str:
    i = int(np.argmax(np.abs(np.asarray(v) - u)))
    return f"{problem.parameters[i].name} ({'+' if v[i] > u[i] else '-'})"


def _save(path: str | Path, record: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps({"record": record}, default=float))
    tmp.replace(path)


def _load(path: str | Path | None, problem: TuningProblem) -> dict | None:
    if path is None or not Path(path).is_file():
        return None
    record = json.loads(Path(path).read_text())["record"]
    if record.get("fingerprint") != problem.fingerprint() or record.get("method") != METHOD:
        raise ValueError(f"{path}: state of another tuning problem or method; remove it or pick another file")
    return record
