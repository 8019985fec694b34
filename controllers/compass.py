"""Compass search: a local, derivative-free polish of a tuned weight set, one coordinate at a time.

The CMA-ES of :func:`controllers.tuning.tune` explores all scalars at once; near a good point most of its samples
move every coordinate and come out worse (a warm CMA-ES run of 40 evaluations from a good LQR + CA point never
came within 0.1 of it), while a single scalar moved alone may still improve the score.  Compass search (the coordinate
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
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .tuning import (
    TuningProblem,
    close_generation,
    evaluate_generation,
    generation_summary,
    new_record,
    write_json_atomic,
)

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
        record = new_record(problem, budget, method=METHOD, popsize=2 * len(u0), seed=None, sigma0=step,
                            min_step=min_step, current={"u": u0.tolist(), "score": None, "step": step},
                            optimiser="compass search (Kolda, Lewis & Torczon 2003), controllers/compass.py")
    elif log:
        log(f"resumed {state_file}: {record['evaluations']} evaluations, {record['generations']} polls")
    record["budget"] = budget
    while record["evaluations"] < budget and record["current"]["step"] >= min_step:
        t0 = time.perf_counter()
        cur = record["current"]
        u = np.asarray(cur["u"])
        points = poll_points(u, cur["step"])
        first = cur["score"] is None
        if first:  # the start point is scored in the first poll's batch
            points = [u] + points
        scores = [s for s, _ in evaluate_generation(problem, [lo + span * p for p in points], evaluate, record)]
        if first:
            cur["score"] = scores[0]
        k = int(np.argmin(scores))
        moved = scores[k] < cur["score"]  # then points[k] is also record["best"], the lowest score so far
        step_used = cur["step"]
        if moved:
            cur["u"], cur["score"] = points[k].tolist(), scores[k]
        else:
            cur["step"] = step_used / 2.0
        elapsed = time.perf_counter() - t0
        close_generation(record, scores, elapsed, sigma=float(step_used), moved=moved,
                         x=(lo + span * np.asarray(cur["u"])).tolist())
        if state_file is not None:
            write_json_atomic(state_file, {"record": record})
        if log:
            what = (f"moved along {_moved_parameter(problem, u, points[k])}" if moved
                    else f"no better point, step -> {cur['step']:.4f}")
            log(f"poll {record['generations']:3d}: {generation_summary(record, scores)}, {what}, {elapsed:.0f} s")
    return record


def _moved_parameter(problem: TuningProblem, u: np.ndarray, v: np.ndarray) -> str:
    i = int(np.argmax(np.abs(np.asarray(v) - u)))
    return f"{problem.parameters[i].name} ({'+' if v[i] > u[i] else '-'})"


def _load(path: str | Path | None, problem: TuningProblem) -> dict | None:
    if path is None or not Path(path).is_file():
        return None
    record = json.loads(Path(path).read_text())["record"]
    if record.get("fingerprint") != problem.fingerprint() or record.get("method") != METHOD:
        raise ValueError(f"{path}: state of another tuning problem or method; remove it or pick another file")
    return record
