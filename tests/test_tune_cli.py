"""``cosim tune`` on a real local Dask cluster: outputs, the artifact of the chosen weights, resume, bad input.

The search itself (CMA-ES, objective, resume of the optimiser state) is tested in tests/test_tuning.py; here the
command: two worker processes, a short budget on one training scenario.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.artifact import load_artifact
from controllers.evaluation import design_candidate
from cosim.study.tune import FIGURE_NAME, RECORD_NAME, STATE_NAME
from plant.params import load_params

ROOT = Path(__file__).resolve().parents[1]


def _tune(out: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "cosim", "tune", "--out", str(out), *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def _first_tuning(out: Path) -> Path:
    done = _tune(out, "--controller", "lqr-ca", "--scenario", "two-bumps", "--budget", "2", "--popsize", "2",
                 "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "local Dask cluster of 2 worker processes" in done.stderr
    return out


def test_tune_takes_a_scenario_file(tmp_path):
    """README: ``--scenario`` takes "built-in name or file"; a file's scenario is run and scored by its name."""
    from controllers.evaluation import variant

    short = variant("ramp", "ramp-from-a-file", duration_s=1.5)
    path = tmp_path / "ramp-from-a-file.toml"
    path.write_text(short["toml"])
    done = _tune(tmp_path / "out", "--controller", "lqr-ca", "--scenario", str(path), "--budget", "2",
                 "--popsize", "2", "--workers", "1")
    assert done.returncode == 0, done.stderr
    record = json.loads((tmp_path / "out" / RECORD_NAME).read_text())
    assert record["evaluations"] == 2 and not record["best"]["breakdown"]["hard"]
    assert {key.split("|")[0] for key in record["best"]["breakdown"]["ratios"]} == {"ramp-from-a-file"}


def test_tune_samples_scores_each_random_road_by_the_mean_of_its_samples(tmp_path):
    """--samples 2: the random road runs on its own seed and on seed + 1000, the deterministic case once; the
    record's pairs are one per case, each the mean of its samples' ratios."""
    from controllers.evaluation import variant

    road = variant("iso8608-c-60", "c-road-short", duration_s=1.5)
    path = tmp_path / "c-road-short.toml"
    path.write_text(road["toml"])
    out = tmp_path / "out"
    done = _tune(out, "--controller", "lqr-ca", "--scenario", str(path), "--scenario", "two-bumps",
                 "--samples", "2", "--budget", "2", "--popsize", "2", "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "3 training scenario(s)" in done.stderr
    record = json.loads((out / RECORD_NAME).read_text())
    assert record["case_of"] == {"c-road-short": "c-road-short", "c-road-short~1": "c-road-short",
                                 "two-bumps": "two-bumps"}
    best = json.loads((out / STATE_NAME).read_text())["record"]["candidates"]
    cand = next(c for c in best if c["x"] == record["best"]["x"])
    ref = json.loads(next(out.glob("reference-*.json")).read_text())
    roll = "roll_acc_we_rad_s2"

    def ratio(sample):
        base = min(ref[b][sample]["iso2631"][roll] for b in ("skyhook", "groundhook", "add", "sh-add"))
        return cand["iso"][sample][roll] / base

    assert record["best"]["breakdown"]["ratios"][f"c-road-short|{roll}"] == pytest.approx(
        0.5 * (ratio("c-road-short") + ratio("c-road-short~1")), rel=1e-12)
    assert {k.split("|")[0] for k in record["best"]["breakdown"]["ratios"]} == {"c-road-short", "two-bumps"}


def test_tune_writes_the_record_the_figure_and_the_artifact_of_the_chosen_weights_and_resumes(tmp_path):
    """One short tuning (2 candidates, then resumed to 4): one test, so that the cluster runs once."""
    tuned = _first_tuning(tmp_path / "lqr")
    record = json.loads((tuned / RECORD_NAME).read_text())
    assert record["controller"] == "lqr-ca" and record["evaluations"] == 2 and record["generations"] == 1
    assert record["scenarios"] == ["two-bumps"]
    scores = record["history"][0]["scores"]
    assert len(scores) == 2 and record["best"]["score"] == min(scores)
    assert (tuned / FIGURE_NAME).stat().st_size > 1000
    assert sorted(p.name for p in tuned.iterdir()) == sorted(
        [RECORD_NAME, FIGURE_NAME, STATE_NAME, "lqr-ca-tuned.npz",
         *(p.name for p in tuned.glob("reference-*.json"))])  # nothing else, the Dask scratch removed
    art = load_artifact(tuned / "lqr-ca-tuned.npz")
    assert art.info["tuning"]["chosen"]["weights"] == record["best"]["weights"]
    assert art.info["tuning"]["evaluations"] == 2
    again, _ = design_candidate("lqr-ca", record["best"]["weights"], load_params())
    for name, matrix in again.matrices.items():  # the artifact is the design of the chosen weights
        np.testing.assert_array_equal(art.matrices[name], matrix, err_msg=name)

    # resume: generation 1 is kept, generation 2 added
    first = record
    assert not (tuned / ".dask-scratch").exists()
    done = _tune(tuned, "--controller", "lqr-ca", "--scenario", "two-bumps", "--budget", "4", "--popsize", "2",
                 "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "resumed" in done.stderr and "2 evaluations" in done.stderr
    record = json.loads((tuned / RECORD_NAME).read_text())
    assert record["evaluations"] == 4 and record["generations"] == 2
    assert record["history"][0] == first["history"][0]  # generation 1 kept, not re-run
    assert record["best"]["score"] <= first["best"]["score"]


def test_tune_compass_polls_around_the_warm_start_and_writes_its_record(tmp_path):
    """--method compass: one poll (the start point and its neighbours) on the cluster, the record and the
    artifact of the best point written as for CMA-ES; --loss-weight prices each losing pair in every score and
    --pitch-cap and --worst-cap move the pitch and worst-ratio hinges; --pitch-hold holds each case's pitch at
    the start point's."""
    out = tmp_path / "compass"
    done = _tune(out, "--controller", "lqr-ca", "--scenario", "two-bumps", "--method", "compass", "--start",
                 "controllers/tuned/lqr-ca.json", "--design-model", "arb-lag-share", "--sigma0", "0.05", "--budget",
                 "1", "--workers", "2", "--loss-weight", "0.25", "--pitch-cap", "1.1",
                 "--pitch-hold", "3", "--worst-cap", "1.12", "--travel-margin", "0.95")
    assert done.returncode == 0, done.stderr
    assert "compass search, step 0.05" in done.stderr and "poll   1:" in done.stderr
    record = json.loads((out / RECORD_NAME).read_text())
    from controllers import comfort, compass, tuning
    from cosim.study.tune import warm_start

    warm = warm_start(comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share"),
                      ROOT / "controllers" / "tuned" / "lqr-ca.json")
    u0 = [(p.start - p.lower) / (p.upper - p.lower) for p in warm.parameters]
    poll = compass.poll_points(u0, 0.05)  # 28, less a move a bound cancels
    assert record["method"] == "compass" and record["generations"] == 1
    assert record["evaluations"] == 1 + len(poll) and len(poll) >= 20
    start = [p.start for p in warm.parameters]
    candidates = json.loads((out / STATE_NAME).read_text())["record"]["candidates"]
    assert candidates[0]["x"] == pytest.approx(start, abs=1e-12)  # the first candidate is the warm start itself
    assert record["best"]["score"] == min(c["score"] for c in candidates)
    assert (out / FIGURE_NAME).stat().st_size > 1000
    art = load_artifact(out / "lqr-ca-tuned.npz")
    assert art.info["tuning"]["chosen"]["weights"] == record["best"]["weights"]
    assert record["loss_weight"] == 0.25 and art.info["tuning"]["loss_weight"] == 0.25
    assert record["design_model"] == "arb-lag-share" and art.info["tuning"]["design_model"] == "arb-lag-share"
    scored = [c["breakdown"] for c in candidates if "ratios" in c["breakdown"]]
    assert scored
    for b in scored:  # two-bumps: W_k vertical and W_e roll are the counted pairs
        assert b["terms"]["count_above_1"] == pytest.approx(0.25 * (b["pairs"] - b["wins"]))
        assert b["terms"]["pitch_worst"] == pytest.approx(5 * max(0.0, b["worst_pitch_ratio"] - 1.1))
        assert b["terms"]["worst"] == pytest.approx(5 * max(0.0, b["worst_ratio"] - 1.12))
    assert record["pitch_cap"] == 1.1 and art.info["tuning"]["pitch_cap"] == 1.1
    # the ceilings are the start point's own pitch ratios (it ran once before the search, and again as its
    # first candidate), and each score pays 3 per unit of pitch ratio above them
    assert "pitch held at the start point's ratios: two-bumps" in done.stderr
    assert record["pitch_hold"] == 3.0 and art.info["tuning"]["pitch_hold"] == 3.0
    assert record["worst_cap"] == 1.12 and art.info["tuning"]["worst_cap"] == 1.12
    assert record["travel_margin"] == 0.95 and art.info["tuning"]["travel_margin"] == 0.95
    ceilings = record["pitch_ceilings"]
    assert ceilings == pytest.approx(tuning.pitch_ratios(candidates[0]["breakdown"]), rel=1e-12)
    assert list(ceilings) == ["two-bumps|" + tuning.PITCH]
    for b in scored:
        rise = sum(max(0.0, r - ceilings[k]) for k, r in tuning.pitch_ratios(b).items())
        assert b["terms"]["pitch_rise"] == pytest.approx(3.0 * rise, abs=1e-12)


def test_the_roll_hold_at_the_shipped_design_keeps_its_ratios_as_ceilings(tmp_path):
    """--roll-hold W --hold-at shipped: the shipped design runs once on the training cases; its W_e roll ratios
    are the ceilings (the same ratio an independent run of it gives), and every score pays W per unit above."""
    from controllers import evaluation as ev
    from controllers import tuning

    out = tmp_path / "held"
    done = _tune(out, "--controller", "lqr-ca", "--scenario", "two-bumps", "--budget", "2", "--popsize", "2",
                 "--workers", "1", "--roll-hold", "2", "--hold-at", "shipped")
    assert done.returncode == 0, done.stderr
    assert "roll held at the shipped design's ratios: two-bumps" in done.stderr
    record = json.loads((out / RECORD_NAME).read_text())
    assert record["roll_hold"] == 2.0 and record["hold_at"] == "shipped" and "pitch_ceilings" not in record
    [ref_file] = out.glob("reference-*.json")
    ref = json.loads(ref_file.read_text())
    shipped = ev.evaluate_spec({"controller": "lqr-ca", "weights": None, "scenarios": ["two-bumps"], "params": {},
                                "grid": False})
    ratio = shipped["runs"]["two-bumps"]["iso2631"][tuning.ROLL] / ev.best_baseline(ref, "two-bumps",
                                                                                      tuning.ROLL)[1]
    assert record["roll_ceilings"] == {"two-bumps|" + tuning.ROLL: pytest.approx(ratio, rel=1e-9)}
    for c in json.loads((out / STATE_NAME).read_text())["record"]["candidates"]:
        b = c["breakdown"]
        rise = sum(max(0.0, r - record["roll_ceilings"][k]) for k, r in tuning.held_ratios(b, tuning.ROLL).items())
        assert b["terms"]["roll_rise"] == pytest.approx(2.0 * rise, abs=1e-12)


def test_tune_refuses_the_state_of_another_problem_before_running_anything(tmp_path):
    tuned = tmp_path / "other"
    tuned.mkdir()
    (tuned / STATE_NAME).write_text(json.dumps({"record": {"fingerprint": "0123456789abcdef", "evaluations": 2}}))
    before = {p.name: p.stat().st_mtime_ns for p in tuned.iterdir()}
    done = _tune(tuned, "--controller", "hinf-ca", "--scenario", "two-bumps", "--budget", "2", "--workers", "1",
                 timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "another problem" in lines[0] and STATE_NAME in lines[0], done.stderr
    assert {p.name: p.stat().st_mtime_ns for p in tuned.iterdir()} == before


def test_tune_refuses_to_resume_a_search_of_the_other_method(tmp_path):
    """A CMA-ES state is not continued as a compass search (nor the reverse): one line, nothing written."""
    from controllers import comfort

    tuned = tmp_path / "cma"
    tuned.mkdir()
    fingerprint = comfort.problem("lqr-ca", {}, ["two-bumps"]).fingerprint()
    (tuned / STATE_NAME).write_text(json.dumps({"record": {"fingerprint": fingerprint, "evaluations": 2}}))
    before = {p.name: p.stat().st_mtime_ns for p in tuned.iterdir()}
    done = _tune(tuned, "--controller", "lqr-ca", "--scenario", "two-bumps", "--method", "compass", "--budget", "2",
                 "--workers", "1", timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "holds a cma search, not compass" in lines[0], done.stderr
    assert {p.name: p.stat().st_mtime_ns for p in tuned.iterdir()} == before


@pytest.mark.parametrize("args,words", [
    (["--controller", "lpv-hinf"], "has no tuning problem"),
    (["--controller", "lqr-ca", "--budget", "0"], "--budget"),
    (["--controller", "lqr-ca", "--popsize", "100000"], "--popsize"),
    (["--controller", "lqr-ca", "--sigma0", "2"], "--sigma0"),
    (["--controller", "lqr-ca", "--scenario", "no-such-road"], "unknown scenario"),
    (["--controller", "lqr-ca", "--scenario", "ramp", "--scenario", "ramp"], "given twice"),
    (["--controller", "lqr-ca", "--workers", "0"], "--workers"),
    (["--controller", "hinf-ca", "--start", "controllers/tuned/lqr-ca.json"], "tuned 'lqr-ca', not 'hinf-ca'"),
    (["--controller", "lqr-ca", "--start", "pyproject.toml"], "not a readable tuning record"),
    (["--controller", "hinf-ca", "--design-model", "arb-command"], "hinf-ca has the design models thesis, heave-road"),
    (["--controller", "lqr-ca", "--design-model", "heave-road"],
     "lqr-ca has the design models thesis, arb-command, arb-lag-share"),
    (["--controller", "lqr-ca", "--design-model", "actuator"], "--design-model"),
    (["--controller", "lqr-ca", "--method", "nelder-mead"], "--method"),
    (["--controller", "lqr-ca", "--loss-weight", "-1"], "--loss-weight: -1.0 is outside 0..10"),
    (["--controller", "lqr-ca", "--loss-weight", "nan"], "--loss-weight: nan is outside"),
    (["--controller", "lqr-ca", "--pitch-cap", "0.1"], "--pitch-cap: 0.1 is outside 0.5..3"),
    (["--controller", "lqr-ca", "--pitch-cap", "inf"], "--pitch-cap: inf is outside"),
    (["--controller", "lqr-ca", "--samples", "0"], "--samples: 0 is outside 1..32"),
    (["--controller", "lqr-ca", "--pitch-hold", "-1"], "--pitch-hold: -1.0 is outside 0..100"),
    (["--controller", "lqr-ca", "--worst-cap", "4"], "--worst-cap: 4.0 is outside 0.5..3"),
    (["--controller", "lqr-ca", "--travel-margin", "1.5"], "--travel-margin: 1.5 is outside 0.5..1"),
    (["--controller", "lqr-ca", "--travel-margin-on", "roads"], "--travel-margin-on: it needs --travel-margin F"),
    (["--controller", "lqr-ca", "--hold-at", "shipped"], "--hold-at: it needs --pitch-hold W or --roll-hold W"),
    (["--controller", "lqr-ca", "--roll-hold", "-2"], "--roll-hold: -2.0 is outside 0..100"),
    (["--controller", "lqr-ca", "--travel-margin", "0.9", "--travel-margin-on", "bumps"], "--travel-margin-on"),
    (["--controller", "lqr-ca", "--pitch-hold", "nan"], "--pitch-hold: nan is outside"),
])
def test_bad_tune_options_give_one_line_and_write_nothing(tmp_path, args, words):
    out = tmp_path / "out"
    done = _tune(out, *args, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: error:") and words in lines[0], done.stderr
    assert not out.exists()


def test_a_warm_start_begins_at_the_record_s_best_point(tmp_path):
    """--start: each parameter the record tuned starts at its best x (clipped into its bounds), one it did not
    tune keeps the problem's start, and the warm problem has its own fingerprint (its state is never mixed with
    a cold run's)."""
    from controllers import comfort
    from cosim.study.tune import warm_start

    record = ROOT / "controllers" / "tuned" / "lqr-ca.json"
    rec = json.loads(record.read_text())
    # the record with its last parameter left out: a problem grown by one scalar since
    partial = dict(rec, parameters=rec["parameters"][:-1], best=dict(rec["best"], x=rec["best"]["x"][:-1]))
    path = tmp_path / "partial.json"
    path.write_text(json.dumps(partial))
    cold = comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share")  # the shipped record's problem
    warm = warm_start(comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share"), path)
    best = dict(zip([p["name"] for p in partial["parameters"]], partial["best"]["x"]))
    expected = [min(max(best[p.name], p.lower), p.upper) if p.name in best else p.start for p in cold.parameters]
    assert [p.start for p in warm.parameters] == expected
    assert warm.parameters[-1].start == cold.parameters[-1].start  # not in the record: its own start
    assert [p.start for p in warm.parameters] != [p.start for p in cold.parameters]
    assert warm.fingerprint() != cold.fingerprint()


def test_a_warm_start_refuses_a_record_with_a_parameter_the_problem_lacks(tmp_path):
    from controllers import comfort
    from cosim.master.errors import ConfigurationError
    from cosim.study.tune import warm_start

    rec = json.loads((ROOT / "controllers" / "tuned" / "lqr-ca.json").read_text())
    extra = dict(rec["parameters"][0], name="a scalar nobody tunes")
    odd = dict(rec, parameters=rec["parameters"] + [extra], best=dict(rec["best"], x=rec["best"]["x"] + [0.0]))
    path = tmp_path / "odd.json"
    path.write_text(json.dumps(odd))
    with pytest.raises(ConfigurationError, match="a scalar nobody tunes"):
        warm_start(comfort.problem("lqr-ca", {}, ["two-bumps"]), path)


def test_the_arb_command_problem_adds_the_rate_weight_to_the_lqr_problem():
    """``--design-model arb-command``: the same twelve scalars on the arb-command model, plus its rate weight."""
    from controllers import comfort

    thesis = comfort.problem("lqr-ca", {}, ["two-bumps"])
    arb = comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-command")
    assert thesis.base_weights["model"] == "thesis" and arb.base_weights["model"] == "arb-command"
    assert [p.name for p in arb.parameters] == [p.name for p in thesis.parameters] + ["Q1 ARB command rate"]
    assert arb.parameters[-1].path == ("q1", "arb_rate", 0)
    assert arb.fingerprint() != thesis.fingerprint()


def test_the_arb_lag_share_problem_adds_the_share_and_its_gate_to_the_lqr_problem():
    """``--design-model arb-lag-share``: the thesis design model's twelve scalars plus the allocation's ARB-lag
    share and the |a_y| that fades it out, starting at the by-hand trial's 1.5 and 0.2 m/s^2."""
    from controllers import comfort

    thesis = comfort.problem("lqr-ca", {}, ["two-bumps"])
    share = comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share")
    assert share.base_weights["model"] == "thesis"
    assert [p.name for p in share.parameters] == [p.name for p in thesis.parameters] + ["ARB lag share",
                                                                                       "ARB lag gate"]
    assert [p.path for p in share.parameters[-2:]] == [("arb_lag_share",), ("arb_lag_gate",)]
    weights = share.spec([p.start for p in share.parameters])["weights"]
    assert weights["arb_lag_share"] == pytest.approx(1.5) and weights["arb_lag_gate"] == pytest.approx(0.2)
    assert share.fingerprint() != thesis.fingerprint()


def test_the_damper_roll_problem_adds_the_factor_to_the_arb_lag_share_problem():
    """``--design-model arb-lag-share+damper-roll``: the ARB-lag-share problem plus the R factor on each axle's
    left-right damper force difference, starting at the by-hand trials' 0.3, on the thesis design model."""
    from controllers import comfort

    share = comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share")
    roll = comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share+damper-roll")
    assert roll.base_weights["model"] == "thesis"
    assert [p.name for p in roll.parameters] == [p.name for p in share.parameters] + ["R damper roll factor"]
    assert roll.parameters[-1].path == ("damper_roll_factor",)
    weights = roll.spec([p.start for p in roll.parameters])["weights"]
    assert weights["damper_roll_factor"] == pytest.approx(0.3) and weights["arb_lag_share"] == pytest.approx(1.5)
    assert roll.fingerprint() != share.fingerprint()
    # ...+high-pass: the high-pass weight's size and corner as a 16th and 17th scalar
    hp = comfort.problem("lqr-ca", {}, ["two-bumps"], model="arb-lag-share+damper-roll+high-pass")
    assert [p.name for p in hp.parameters] == [p.name for p in roll.parameters] + [
        "damper roll high-pass size", "damper roll high-pass corner"]
    assert [p.path for p in hp.parameters[-2:]] == [("damper_roll_highpass", 0), ("damper_roll_highpass", 1)]
    weights = hp.spec([p.start for p in hp.parameters])["weights"]
    assert list(weights["damper_roll_highpass"]) == pytest.approx([0.35, 5.0])
    assert weights["damper_roll_factor"] == pytest.approx(0.3)


def test_a_warm_start_takes_the_design_model_its_record_names(tmp_path):
    """A record names the design model it was tuned on; ``--start`` without ``--design-model`` searches that
    model, and a record from before the field, or naming a model the controller does not have, names none."""
    from cosim.study.tune import recorded_design_model

    record = json.loads((ROOT / "controllers" / "tuned" / "lqr-ca.json").read_text())
    assert recorded_design_model(ROOT / "controllers" / "tuned" / "lqr-ca.json", "lqr-ca") == "arb-lag-share"
    before = tmp_path / "before.json"  # a record written before the field
    before.write_text(json.dumps({k: v for k, v in record.items() if k != "design_model"}))
    assert recorded_design_model(before, "lqr-ca") is None
    named = tmp_path / "named.json"
    named.write_text(json.dumps({**record, "design_model": "arb-lag-share"}))
    assert recorded_design_model(named, "lqr-ca") == "arb-lag-share"
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**record, "design_model": "arb-command"}))
    assert recorded_design_model(other, "lqr-ca") == "arb-command"
    assert recorded_design_model(other, "hinf-ca") is None  # not one of H-inf + CA's models
    assert recorded_design_model(tmp_path / "missing.json", "lqr-ca") is None
    out = tmp_path / "warm"
    done = _tune(out, "--controller", "lqr-ca", "--scenario", "two-bumps", "--start", str(named), "--budget", "2",
                 "--popsize", "2", "--workers", "1")
    assert done.returncode == 0, done.stderr
    tuned = json.loads((out / RECORD_NAME).read_text())
    assert tuned["design_model"] == "arb-lag-share"
    assert [p["name"] for p in tuned["parameters"]][-2:] == ["ARB lag share", "ARB lag gate"]


def test_the_heave_road_problem_adds_its_size_to_the_hinf_problem():
    """``--design-model heave-road``: the eleven H-inf scalars plus the heave road's size; the default problem's
    candidates have no heave road (the shipped design's plant)."""
    from controllers import comfort, hinf

    thesis = comfort.problem("hinf-ca", {}, ["two-bumps"])
    road = comfort.problem("hinf-ca", {}, ["two-bumps"], model="heave-road")
    names = [p.name for p in thesis.parameters]
    assert len(names) == 11 and [p.name for p in road.parameters] == names[:9] + ["heave road size"] + names[9:]
    x = [p.start for p in road.parameters]
    w = hinf.weights_with(road.spec(x)["weights"])
    assert w.heave_road_bound == pytest.approx(1.5) and "w_road_heave" in w.exogenous()
    assert hinf.weights_with(thesis.spec([p.start for p in thesis.parameters])["weights"]).heave_road_bound == 0.0
    assert road.fingerprint() != thesis.fingerprint()
    with pytest.raises(ValueError, match="design model"):
        comfort.problem("hinf-ca", {}, ["two-bumps"], model="arb-command")
    with pytest.raises(ValueError, match="design model"):
        comfort.problem("lqr-ca", {}, ["two-bumps"], model="heave-road")


def test_the_hinf_arb_lag_share_problem_adds_the_road_share_its_gate_and_the_cornering_share():
    """``--design-model arb-lag-share`` for H-inf + CA: the eleven scalars plus the allocation's share of the ARB
    gap on the road (start 1), the |a_y| gate (0.2 m/s^2) and the share beyond it (0.03); the plant is the same."""
    from controllers import comfort, hinf

    thesis = comfort.problem("hinf-ca", {}, ["two-bumps"])
    share = comfort.problem("hinf-ca", {}, ["two-bumps"], model="arb-lag-share")
    assert [p.name for p in share.parameters] == [p.name for p in thesis.parameters] + [
        "ARB lag share", "ARB lag gate", "ARB lag cornering share"]
    w = hinf.weights_with(share.spec([p.start for p in share.parameters])["weights"])
    assert (w.arb_lag_share, w.arb_lag_gate, w.arb_lag_cornering) == pytest.approx((1.0, 0.2, 0.03))
    w_thesis = hinf.weights_with(thesis.spec([p.start for p in thesis.parameters])["weights"])
    assert w_thesis.arb_lag_cornering == 1.0 and w.exogenous() == w_thesis.exogenous()
    assert share.fingerprint() != thesis.fingerprint()


def test_the_feedforward_models_turn_on_the_a_y_feed_forward():
    """``--design-model feedforward`` keeps the eleven scalars with the a_y feed-forward on; with
    ``heave-road+feedforward`` the heave road's size joins them and the damper effort size starts at 1000 N."""
    from controllers import comfort, hinf

    ff = comfort.problem("hinf-ca", {}, ["two-bumps"], model="feedforward")
    both = comfort.problem("hinf-ca", {}, ["two-bumps"], model="heave-road+feedforward")
    assert len(ff.parameters) == 11 and len(both.parameters) == 12
    w_ff = hinf.weights_with(ff.spec([p.start for p in ff.parameters])["weights"])
    w_both = hinf.weights_with(both.spec([p.start for p in both.parameters])["weights"])
    assert w_ff.ay_feedforward and w_ff.heave_road_bound == 0.0
    assert w_both.ay_feedforward and w_both.heave_road_bound == pytest.approx(1.5)
    assert w_both.damper_force_scale == pytest.approx(1000.0)
    thesis = comfort.problem("hinf-ca", {}, ["two-bumps"])
    assert not hinf.weights_with(thesis.spec([p.start for p in thesis.parameters])["weights"]).ay_feedforward
    assert len({ff.fingerprint(), both.fingerprint(), thesis.fingerprint()}) == 3
    roll = comfort.problem("hinf-ca", {}, ["two-bumps"], model="heave-road+roll-road+feedforward")
    assert [p.name for p in roll.parameters][9:11] == ["heave road size", "roll road size"]
    w_roll = hinf.weights_with(roll.spec([p.start for p in roll.parameters])["weights"])
    assert w_roll.roll_road_bound == pytest.approx(0.5) and w_roll.exogenous()[-1] == "w_road_roll"
    lf = comfort.problem("hinf-ca", {}, ["two-bumps"], model="heave-road+feedforward+deflection-lf")
    assert [p.name for p in lf.parameters][5:7] == ["deflection size", "deflection low-frequency factor"]
    w_lf = hinf.weights_with(lf.spec([p.start for p in lf.parameters])["weights"])
    assert w_lf.deflection_low_frequency_factor == pytest.approx(3.0) and w_lf.deflection_corner_hz == 1.0
    assert w_lf.ay_feedforward and w_lf.heave_road_bound == pytest.approx(1.5)
