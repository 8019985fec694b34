"""Compass search (controllers.compass): the poll, convergence on a smooth stand-in, exact resume, wrong state."""
from __future__ import annotations

import json

import numpy as np
import pytest

from controllers import compass, tuning
from tests.test_tuning import _problem, fake_evaluate


def test_the_poll_moves_one_coordinate_each_way_and_skips_moves_a_bound_cancels():
    points = compass.poll_points([0.5, 1.0, 0.0], 0.1)
    assert [p.tolist() for p in points] == [[0.6, 1.0, 0.0], [0.4, 1.0, 0.0], [0.5, 0.9, 0.0], [0.5, 1.0, 0.1]]
    # a step past the bound is clipped to it, not dropped
    assert [p.tolist() for p in compass.poll_points([0.95], 0.1)] == [[1.0], [0.85]]


def test_compass_search_walks_to_the_optimum_one_coordinate_at_a_time():
    prob = _problem()  # the stand-in's optimum: log10 a = 0.3, log10 b = -0.2; start 1.0, 0.5
    record = compass.compass_search(prob, evaluate=fake_evaluate, budget=200, step=0.1, min_step=0.005, log=None)
    assert record["method"] == "compass" and record["evaluations"] <= 200
    a, b = record["best"]["x"]
    assert a == pytest.approx(0.3, abs=0.03) and b == pytest.approx(-0.2, abs=0.03)
    so_far = [h["best_so_far"] for h in record["history"]]
    assert so_far == sorted(so_far, reverse=True)  # never worse
    assert record["history"][-1]["sigma"] < 0.01  # ended on the step, not the budget
    # the search moves one coordinate at a time: consecutive points differ in one parameter at most
    path = [record["candidates"][0]["x"]] + [h["x"] for h in record["history"]]
    for before, after in zip(path, path[1:]):
        assert np.count_nonzero(np.abs(np.subtract(after, before)) > 1e-12) <= 1
    assert sum(h["moved"] for h in record["history"]) >= 3
    # the first poll scored the start point too: its score is the record's first candidate
    assert record["candidates"][0]["x"] == [1.0, 0.5]
    start_score = record["candidates"][0]["score"]
    assert record["best"]["score"] < start_score
    assert record["best"]["weights"] == prob.spec(record["best"]["x"])["weights"]


def test_an_interrupted_compass_search_resumes_to_the_same_record(tmp_path):
    prob = _problem()
    full = compass.compass_search(prob, evaluate=fake_evaluate, budget=40, step=0.1, log=None)
    part = tmp_path / "state.json"
    first = compass.compass_search(prob, evaluate=fake_evaluate, budget=10, step=0.1, state_file=part, log=None)
    assert first["generations"] < full["generations"]
    calls = []

    def counting(specs):
        calls.append(len(specs))
        return fake_evaluate(specs)

    resumed = compass.compass_search(prob, evaluate=counting, budget=40, step=0.1, state_file=part, log=None)
    assert sum(calls) == full["evaluations"] - first["evaluations"]  # only the missing polls were evaluated
    assert [h["scores"] for h in resumed["history"]] == [h["scores"] for h in full["history"]]
    assert resumed["best"] == full["best"]


def test_a_cma_state_is_not_resumed_by_the_compass_search(tmp_path):
    prob = _problem()
    state = tmp_path / "s.json"
    tuning.tune(prob, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=state, log=None)
    with pytest.raises(ValueError, match="another tuning problem or method"):
        compass.compass_search(prob, evaluate=fake_evaluate, budget=12, state_file=state, log=None)
    assert json.loads(state.read_text())["record"]["evaluations"] == 6  # untouched


def test_the_convergence_figure_reads_a_compass_record(tmp_path):
    record = compass.compass_search(_problem(), evaluate=fake_evaluate, budget=12, log=None)
    path = tuning.plot_convergence(record, tmp_path / "c.png")
    assert path.is_file() and path.stat().st_size > 1000
