"""benchmarks/judge_rule.py: the issue-11 shipping rule, clause by clause, on a comfort_targets.py JSON."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "judge_rule.py"
spec = importlib.util.spec_from_file_location("judge_rule", SCRIPT)
judge_rule = importlib.util.module_from_spec(spec)
spec.loader.exec_module(judge_rule)


def _check(wins=4, worst=1.5, pitch=1.8, hard=(), fmvss=None):
    return {"T1_wins": wins, "T1_pairs": 18, "T1_worst": worst, "T3_worst_pitch": pitch, "hard": list(hard),
            "T5_fmvss126_pass": fmvss}


def test_each_clause_fails_on_its_own():
    shipped = _check(hard=["iso8608-e-20~1: bump stop (compression 0.071 m, rebound 0.030 m)"], fmvss=True)
    assert judge_rule.judge_set(shipped, _check(fmvss=True))["pass"]
    # the shipped design's own contact is not new; a pitch within the slack passes
    assert judge_rule.judge_set(shipped, _check(pitch=1.804, hard=shipped["hard"]))["pass"]
    cases = {"wins": _check(wins=3), "worst": _check(worst=1.501), "pitch": _check(pitch=1.806),
             "contacts": _check(hard=["two-bumps: bump stop (compression 0.071 m, rebound 0.030 m)",
                                      "iso8608-e-20~1: 2 commands outside the limits"]),
             "fmvss": _check(fmvss=False)}
    for clause, cand in cases.items():
        v = judge_rule.judge_set(shipped, cand)
        assert not v["pass"] and [k for k in cases if not v[k]] == [clause], clause
    assert judge_rule.judge_set(shipped, cases["contacts"])["new_contacts"] == ["two-bumps"]


def test_the_script_prints_a_row_per_set_and_exits_by_the_rule(tmp_path):
    targets = {"sets": {"training": {"hinf-ca": _check(), "cand": _check(worst=1.4)},
                        "holdout5": {"hinf-ca": _check(), "cand": _check(wins=3)}}}
    path = tmp_path / "t.json"
    path.write_text(json.dumps(targets))
    done = subprocess.run([sys.executable, str(SCRIPT), str(path), "--shipped", "hinf-ca", "--candidate", "cand"],
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert "| training | 4/18 → 4/18 | 1.500 → 1.400 | 1.800 → 1.800 | none | pass |" in done.stdout
    assert "| holdout5 | 4/18 → 3/18 |" in done.stdout and "fail: wins |" in done.stdout
    assert "(1/2 sets pass)" in done.stdout
    bad = subprocess.run([sys.executable, str(SCRIPT), str(path), "--shipped", "hinf-ca", "--candidate", "other"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "'other'" in bad.stderr
    with pytest.raises(KeyError, match="no column"):
        judge_rule.judge(targets, "hinf-ca", "missing")
