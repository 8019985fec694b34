"""The comfort tuning loop (controllers.tuning): objective, penalties, CMA-ES on a tiny budget, resuming."""
from __future__ import annotations

import json

import numpy as np
import pytest

from controllers import tuning
from controllers.tuning import HARD, TunedParameter, TuningProblem

SCEN = ["road", "turn"]
KEYS = tuning.ISO_KEYS


def _metrics(v, roll=1.0, finite=True, compression=0.01):
    return {"iso2631": dict(zip(KEYS, v)), "rms": {"roll_deg": roll},
            "extra": {"finite": finite, "command_violations": 0, "max_compression_m": compression,
                      "max_rebound_m": 0.01, "bump_gap_compression_m": 0.07, "bump_gap_rebound_m": 0.09}}


REFERENCE = {
    "passive": {"road": _metrics([1.0, 1.0, 1.0]), "turn": _metrics([0.0, 1.0, 0.0])},
    "skyhook": {"road": _metrics([0.6, 0.5, 0.6]), "turn": _metrics([0.0, 0.2, 0.0])},
    "groundhook": {"road": _metrics([0.9, 0.9, 0.9]), "turn": _metrics([0.0, 0.3, 0.0])},
    "add": {"road": _metrics([0.7, 0.6, 0.8]), "turn": _metrics([0.0, 0.25, 0.0])},
    "sh-add": {"road": _metrics([0.65, 0.55, 0.5]), "turn": _metrics([0.0, 0.22, 0.0])},
}


def fake_evaluate(specs):
    """A cheap stand-in for the closed loop: ISO values are smooth functions of two weights."""
    out = []
    for s in specs:
        a = s["weights"]["a"]
        b = s["weights"]["b"][0]
        road = [0.6 * (1 + (np.log10(a) - 0.3) ** 2), 0.5 * (1 + (np.log10(b) + 0.2) ** 2), 0.5]
        turn = [0.0, 0.2 * (1 + 0.5 * (np.log10(b) + 0.2) ** 2), 0.0]
        out.append({"design": {"grid_stable": bool(a < 30.0), "grid_worst_pole": -1.0 if a < 30 else 0.5},
                    "runs": {"road": _metrics(road, 0.5), "turn": _metrics(turn, 0.5)}})
    return out


def _problem():
    params = [TunedParameter("a", ("a",), -1.0, 2.0, 1.0), TunedParameter("b", ("b", 0), -1.0, 1.0, 0.5)]
    return TuningProblem("demo", {"a": 1.0, "b": (1.0, 5.0)}, params, SCEN, REFERENCE)


def test_apply_writes_ten_to_the_x_at_the_paths():
    w = tuning.apply({"a": 1.0, "b": (1.0, 5.0), "c": {"d": (2.0, 3.0)}},
                     [TunedParameter("a", ("a",), -1, 1, 0), TunedParameter("d", ("c", "d", 0), -1, 1, 0)],
                     [0.5, -1.0])
    assert w["a"] == pytest.approx(10 ** 0.5) and w["c"]["d"] == [0.1, 3.0] and w["b"] == [1.0, 5.0]


def test_objective_counts_excited_pairs_against_the_best_baseline():
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.6, 0.5], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    score, b = tuning.objective(result, REFERENCE, SCEN)
    # excited: road vertical, roll, pitch; turn roll (its vertical and pitch are below 1e-3)
    assert b["pairs"] == 3 and set(b["ratios"]) == {"road|" + KEYS[0], "road|" + KEYS[1], "road|" + KEYS[2],
                                                    "turn|" + KEYS[1]}
    assert b["ratios"]["road|" + KEYS[1]] == pytest.approx(0.6 / 0.5)  # best baseline: skyhook
    assert b["wins"] == 2 and not b["hard"]
    assert score < HARD


def test_a_scenario_file_s_entry_is_scored_by_its_name():
    """A tuning problem holds a scenario file as ``{"name", "toml"}`` (``cosim tune --scenario FILE``); the runs are
    keyed by name, and the entry scores as its name does."""
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.6, 0.5], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    by_name = tuning.objective(result, REFERENCE, SCEN)
    by_entry = tuning.objective(result, REFERENCE, [{"name": "road", "toml": "..."}, "turn"])
    assert by_entry == by_name


def test_the_loss_weight_prices_each_vertical_or_roll_pair_above_the_best_baseline():
    """Two of the three vertical/roll pairs lose (road roll 1.2, turn roll 1.5); the pitch pair's loss is not
    counted.  ``rescore`` recomputes a stored score under another weight without simulating again."""
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.6, 0.6], 0.5),
                                                         "turn": _metrics([0.0, 0.3, 0.0], 0.5)}}
    low, b_low = tuning.objective(result, REFERENCE, SCEN)
    high, b_high = tuning.objective(result, REFERENCE, SCEN, loss_weight=0.25)
    assert b_low["wins"] == 1 and b_low["ratios"]["road|" + KEYS[2]] > 1.0
    assert b_low["terms"]["count_above_1"] == pytest.approx(2 * tuning.LOSS_WEIGHT)
    assert high - low == pytest.approx(2 * (0.25 - tuning.LOSS_WEIGHT))
    assert tuning.rescore(low, b_low, 0.25) == pytest.approx(high)
    assert tuning.rescore(high, b_high, tuning.LOSS_WEIGHT) == pytest.approx(low)


@pytest.mark.parametrize("name, default, value", [("loss_weight", tuning.LOSS_WEIGHT, 0.25),
                                                   ("pitch_cap", tuning.TARGET_PITCH, 1.13),
                                                   ("worst_cap", tuning.TARGET_WORST, 1.14),
                                                   ("travel_margin", 1.0, 0.9)])
def test_an_objective_option_joins_the_fingerprint_only_when_it_is_not_the_default(name, default, value):
    prob = _problem()
    assert getattr(prob, name) == default
    other = _problem()
    setattr(other, name, value)
    assert other.fingerprint() != prob.fingerprint()
    setattr(other, name, default)
    assert other.fingerprint() == prob.fingerprint()


def test_the_pitch_cap_moves_the_pitch_hinge_and_nothing_else():
    """Road pitch 0.6 / SH-ADD's 0.5 = 1.2: no hinge at the T3 target, 5 x (1.2 - 1.1) at a cap of 1.1."""
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.5, 0.6], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    at_target, b_target = tuning.objective(result, REFERENCE, SCEN)
    capped, b_capped = tuning.objective(result, REFERENCE, SCEN, pitch_cap=1.1)
    assert b_target["worst_pitch_ratio"] == pytest.approx(1.2)
    assert b_target["terms"]["pitch_worst"] == pytest.approx(0.0, abs=1e-12)
    assert b_capped["terms"]["pitch_worst"] == pytest.approx(5 * 0.1)
    assert capped - at_target == pytest.approx(5 * 0.1)
    others = {k: v for k, v in b_capped["terms"].items() if k != "pitch_worst"}
    assert others == {k: v for k, v in b_target["terms"].items() if k != "pitch_worst"}


def test_the_travel_margin_moves_the_bump_stop_penalty_inside_the_gap_and_nothing_else():
    """Compression 0.065 m of a 0.070 m gap: no penalty at the gap, HARD + 1000 (0.065 - 0.9 x 0.070) with a
    margin of 0.9; the soft terms are the same; the record of a search with the margin keeps it."""
    runs = {"road": _metrics([0.6, 0.6, 0.5], 0.5, compression=0.065), "turn": _metrics([0.0, 0.2, 0.0], 0.5)}
    result = {"design": {"grid_stable": True}, "runs": runs}
    at_gap, b_gap = tuning.objective(result, REFERENCE, SCEN)
    inside, b_inside = tuning.objective(result, REFERENCE, SCEN, travel_margin=0.9)
    assert b_gap["hard"] == {}
    assert b_inside["hard"] == {"bump_stop:road": pytest.approx(HARD + 1000.0 * (0.065 - 0.9 * 0.07))}
    assert inside - at_gap == pytest.approx(b_inside["hard"]["bump_stop:road"])
    assert b_inside["terms"] == b_gap["terms"]
    prob = _problem()
    prob.travel_margin = 0.9
    record = tuning.tune(prob, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=None, log=None)
    assert record["travel_margin"] == 0.9 and tuning.artifact_record(record)["travel_margin"] == 0.9
    assert "travel_margin" not in tuning.tune(_problem(), evaluate=fake_evaluate, budget=6, popsize=6, seed=3,
                                              state_file=None, log=None)


def test_a_margin_on_the_roads_leaves_the_other_scenarios_at_their_gap():
    """margin_scenarios: the margin moves only the named scenarios' penalty; a problem with travel_margin_on
    "roads" names its random-road scenarios (road samples included), and the choice joins the fingerprint and
    the record only when set."""
    runs = {"road": _metrics([0.6, 0.6, 0.5], 0.5, compression=0.065),
            "turn": _metrics([0.0, 0.2, 0.0], 0.5, compression=0.065)}
    result = {"design": {"grid_stable": True}, "runs": runs}
    _, b_all = tuning.objective(result, REFERENCE, SCEN, travel_margin=0.9)
    _, b_road = tuning.objective(result, REFERENCE, SCEN, travel_margin=0.9, margin_scenarios={"road"})
    assert set(b_all["hard"]) == {"bump_stop:road", "bump_stop:turn"}
    assert b_road["hard"] == {"bump_stop:road": b_all["hard"]["bump_stop:road"]}
    from controllers.evaluation import road_samples

    entries, case_of = road_samples(["iso8608-c-60", "two-bumps", "turn-180"], 2)
    prob = TuningProblem("demo", {"a": 1.0}, [TunedParameter("a", ("a",), -1.0, 1.0, 0.0)], entries, REFERENCE,
                         case_of=case_of, travel_margin=0.9)
    assert prob.margin_scenarios() is None
    everywhere = prob.fingerprint()
    prob.travel_margin_on = "roads"
    assert prob.margin_scenarios() == {"iso8608-c-60", "iso8608-c-60~1"}
    assert prob.fingerprint() != everywhere
    prob.travel_margin_on = "bumps"
    with pytest.raises(ValueError, match="'bumps' is not 'all' or 'roads'"):
        prob.margin_scenarios()
    prob.travel_margin_on = "roads"
    record = tuning.new_record(prob, 6)
    assert record["travel_margin_on"] == "roads" and tuning.artifact_record(record)["travel_margin_on"] == "roads"
    assert "travel_margin_on" not in tuning.new_record(_problem(), 6)


def test_the_worst_cap_moves_the_worst_ratio_hinge_and_nothing_else():
    """Road roll 0.6 / Skyhook's 0.5 = 1.2: 5 x (1.2 - 1.15) at the T1 bound, 5 x (1.2 - 1.1) at a cap of 1.1."""
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.6, 0.5], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    at_bound, b_bound = tuning.objective(result, REFERENCE, SCEN)
    capped, b_capped = tuning.objective(result, REFERENCE, SCEN, worst_cap=1.1)
    assert b_bound["worst_ratio"] == pytest.approx(1.2)
    assert b_bound["terms"]["worst"] == pytest.approx(5 * 0.05)
    assert b_capped["terms"]["worst"] == pytest.approx(5 * 0.1)
    assert capped - at_bound == pytest.approx(5 * 0.05)
    assert {k: v for k, v in b_capped["terms"].items() if k != "worst"} == \
        {k: v for k, v in b_bound["terms"].items() if k != "worst"}
    prob = _problem()
    prob.worst_cap = 1.1
    record = tuning.tune(prob, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=None, log=None)
    assert record["worst_cap"] == 1.1 and tuning.artifact_record(record)["worst_cap"] == 1.1
    for c in record["candidates"]:
        b = c["breakdown"]
        if "terms" in b:
            assert b["terms"]["worst"] == pytest.approx(5 * max(0.0, b["worst_ratio"] - 1.1))


def test_the_search_records_and_scores_with_the_problem_s_pitch_cap():
    other = _problem()
    other.pitch_cap = 1.13
    record = tuning.tune(other, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=None, log=None)
    assert record["pitch_cap"] == 1.13 and tuning.artifact_record(record)["pitch_cap"] == 1.13
    for c in record["candidates"]:
        b = c["breakdown"]
        if "terms" in b:  # every score's pitch hinge is measured from the problem's cap
            assert b["terms"]["pitch_worst"] == pytest.approx(5 * max(0.0, b["worst_pitch_ratio"] - 1.13))


def test_the_roll_hold_prices_each_roll_rise_above_its_ceiling_and_nothing_else():
    """Road roll 0.6 / Skyhook's 0.5 = 1.2 against a ceiling of 1.1: 2 x 0.1; the W_k pair (no ceiling) and a
    roll pair below its ceiling add nothing; the hold joins the fingerprint and the record only when set."""
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.6, 0.5], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    plain, b_plain = tuning.objective(result, REFERENCE, SCEN)
    roll = tuning.held_ratios(b_plain, tuning.ROLL)
    assert roll == {"road|" + tuning.ROLL: pytest.approx(1.2), "turn|" + tuning.ROLL: pytest.approx(1.0)}
    held, b_held = tuning.objective(result, REFERENCE, SCEN, roll_hold=2.0,
                                    roll_ceilings={"road|" + tuning.ROLL: 1.1, "turn|" + tuning.ROLL: 1.05})
    assert b_held["terms"]["roll_rise"] == pytest.approx(2.0 * 0.1)
    assert held - plain == pytest.approx(0.2)
    assert {k: v for k, v in b_held["terms"].items() if k != "roll_rise"} == b_plain["terms"]
    assert "roll_rise" not in tuning.objective(result, REFERENCE, SCEN, roll_ceilings=roll)[1]["terms"]
    prob = _problem()
    plain_print = prob.fingerprint()
    prob.hold_at = "shipped"
    assert prob.fingerprint() != plain_print and tuning.new_record(prob, 6)["hold_at"] == "shipped"
    prob.roll_hold, prob.roll_ceilings = 2.0, {"road|" + tuning.ROLL: 1.1}
    record = tuning.new_record(prob, 6)
    assert record["roll_hold"] == 2.0 and record["roll_ceilings"] == {"road|" + tuning.ROLL: 1.1}
    assert tuning.artifact_record(record)["roll_ceilings"] == record["roll_ceilings"]
    assert not {"roll_hold", "hold_at"} & set(tuning.new_record(_problem(), 6))


def test_the_pitch_hold_prices_each_pitch_rise_above_its_ceiling_and_nothing_else():
    """Road pitch 0.6 / SH-ADD's 0.5 = 1.2 against a ceiling of 1.15: 3 x 0.05; a pair below its ceiling, or
    without one, adds nothing; off (0) the term is absent and the score is the plain objective's."""
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.5, 0.6], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    plain, b_plain = tuning.objective(result, REFERENCE, SCEN)
    pitch_key = "road|" + tuning.PITCH
    assert tuning.pitch_ratios(b_plain) == {pitch_key: pytest.approx(1.2)}
    held, b_held = tuning.objective(result, REFERENCE, SCEN, pitch_hold=3.0, pitch_ceilings={pitch_key: 1.15})
    assert b_held["terms"]["pitch_rise"] == pytest.approx(3.0 * 0.05)
    assert held - plain == pytest.approx(3.0 * 0.05)
    assert {k: v for k, v in b_held["terms"].items() if k != "pitch_rise"} == b_plain["terms"]
    below, b_below = tuning.objective(result, REFERENCE, SCEN, pitch_hold=3.0, pitch_ceilings={pitch_key: 1.25})
    assert b_below["terms"]["pitch_rise"] == 0.0 and below == pytest.approx(plain)
    off = tuning.objective(result, REFERENCE, SCEN, pitch_hold=0.0, pitch_ceilings={pitch_key: 1.15})
    assert off == (plain, b_plain)


def test_the_pitch_hold_joins_the_fingerprint_and_the_record():
    """The hold's weight is part of the problem (a state of another weight is not resumed); its ceilings, set
    from the start point, are in the record and the artifact's tuning record, and every score uses them."""
    prob = _problem()
    held = _problem()
    held.pitch_hold = 3.0
    assert held.fingerprint() != prob.fingerprint()
    held.pitch_ceilings = {"road|" + tuning.PITCH: 0.9}
    record = tuning.tune(held, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=None, log=None)
    assert record["pitch_hold"] == 3.0 and record["pitch_ceilings"] == {"road|" + tuning.PITCH: 0.9}
    art = tuning.artifact_record(record)
    assert art["pitch_hold"] == 3.0 and art["pitch_ceilings"] == record["pitch_ceilings"]
    scored = [c["breakdown"] for c in record["candidates"] if "terms" in c["breakdown"]]
    assert scored
    for b in scored:  # the fake road's pitch ratio is 0.5 / 0.5 = 1: 3 x (1 - 0.9) in every score
        assert b["terms"]["pitch_rise"] == pytest.approx(3.0 * 0.1)
    assert "pitch_hold" not in tuning.tune(prob, evaluate=fake_evaluate, budget=6, popsize=6, seed=3,
                                           state_file=None, log=None)


def test_the_search_scores_with_the_problem_s_loss_weight(tmp_path):
    prob = _problem()
    prob.loss_weight = 0.25
    record = tuning.tune(prob, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=None, log=None)
    assert record["loss_weight"] == 0.25
    scored = [c["breakdown"] for c in record["candidates"] if "ratios" in c["breakdown"]]
    assert scored  # the fake closed loop is stable at the start: at least one candidate has soft terms
    for b in scored:
        losses = sum(1 for k, r in b["ratios"].items() if not k.endswith(KEYS[2]) and r > 1.0)
        assert b["terms"]["count_above_1"] == pytest.approx(0.25 * losses)


@pytest.mark.parametrize("change, key", [
    (lambda r: r["design"].update(grid_stable=False, grid_worst_pole=0.3), "grid_unstable"),
    (lambda r: r["runs"]["road"]["extra"].update(command_violations=3), "commands:road"),
    (lambda r: r["runs"]["road"]["extra"].update(max_compression_m=0.08), "bump_stop:road"),
    (lambda r: r["runs"]["turn"].update(handling={"fmvss126_pass": False}), "fmvss126:turn"),
    (lambda r: r["runs"]["turn"]["extra"].update(finite=False), "failed:turn"),
])
def test_every_hard_constraint_costs_at_least_one_hard_penalty(change, key):
    result = {"design": {"grid_stable": True}, "runs": {"road": _metrics([0.6, 0.6, 0.5], 0.5),
                                                         "turn": _metrics([0.0, 0.2, 0.0], 0.5)}}
    change(result)
    score, b = tuning.objective(result, REFERENCE, SCEN)
    assert key in b["hard"] and score >= HARD


def test_tiny_tuning_run_improves_and_resumes_to_the_same_record(tmp_path):
    prob = _problem()
    full = tuning.tune(prob, evaluate=fake_evaluate, budget=24, popsize=6, seed=3,
                       state_file=tmp_path / "full.json", log=None)
    assert full["evaluations"] == 24 and full["generations"] == 4
    assert full["best"]["score"] <= full["history"][0]["best_score"]
    # interrupted after two generations, then resumed from its state file
    part = tmp_path / "part.json"
    first = tuning.tune(prob, evaluate=fake_evaluate, budget=12, popsize=6, seed=3, state_file=part, log=None)
    assert first["generations"] == 2
    calls = []

    def counting(specs):
        calls.append(len(specs))
        return fake_evaluate(specs)

    resumed = tuning.tune(prob, evaluate=counting, budget=24, popsize=6, seed=3, state_file=part, log=None)
    assert calls == [6, 6]  # only the two missing generations were evaluated
    assert resumed["generations"] == 4
    assert [h["scores"] for h in resumed["history"]] == [h["scores"] for h in full["history"]]
    assert resumed["best"] == full["best"]
    saved = json.loads(part.read_text())
    assert len(saved["record"]["candidates"]) == 24


def test_state_of_another_problem_is_not_resumed(tmp_path):
    prob = _problem()
    tuning.tune(prob, evaluate=fake_evaluate, budget=6, popsize=6, seed=3, state_file=tmp_path / "s.json", log=None)
    other = TuningProblem("demo", {"a": 2.0, "b": (1.0, 5.0)}, prob.parameters, SCEN, REFERENCE)
    with pytest.raises(ValueError, match="another tuning problem"):
        tuning.tune(other, evaluate=fake_evaluate, budget=12, popsize=6, state_file=tmp_path / "s.json", log=None)


def test_convergence_figure_is_written(tmp_path):
    record = tuning.tune(_problem(), evaluate=fake_evaluate, budget=12, popsize=6, seed=1, log=None)
    path = tuning.plot_convergence(record, tmp_path / "c.png")
    assert path.is_file() and path.stat().st_size > 1000
