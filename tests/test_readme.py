"""README promises that no other test checks: its results table is the one the runs behind it give."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from controllers.catalogue import CONTROLLERS
from controllers.registry import make_law, synthesize
from cosim.study.report.readme import BEGIN, END, ROWS, results_table
from plant.params import load_params
from plant.scenarios import resolve_scenario
from tests.support import require_compiler

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_results_table_is_what_the_runs_give(tmp_path):
    """Every cell of the README's table (roll RMS improvement over passive, five scenarios, three MIMO designs)
    recomputed with the shipped designs on the native plant in process (bit for bit the Python plant, which the
    FMU runs match to rounding); the README's table must be the generated one, character for character."""
    require_compiler()
    from fmus.native.plant_lib import simulate_closed_loop_native

    p = load_params()
    roll: dict[str, dict[str, float]] = {}
    for scenario in ROWS:
        sc = resolve_scenario(scenario)
        roll[scenario] = {}
        for name in ["passive", *(n for n, e in CONTROLLERS.items() if e.kind == "designed")]:
            entry = CONTROLLERS[name]
            artifact = synthesize(name, p, tmp_path)[0] if entry.kind == "designed" else None
            result = simulate_closed_loop_native(make_law(name, p, artifact), sc, p, active_arb=entry.active_arb)
            roll[scenario][name] = math.degrees(float(np.sqrt(np.mean(result["roll"] ** 2))))
    text = README.read_text(encoding="utf-8")
    assert BEGIN in text and END in text, "the README lost its generated results table"
    in_readme = text[text.index(BEGIN):text.index(END) + len(END)] + "\n"
    assert in_readme == results_table(roll), (
        "README results table is stale: replace it by out/readme_table.md of 'make report'")


def test_every_controller_passes_fmvss126_in_the_sine_with_dwell():
    """README: "Handling survives every controller: all pass FMVSS 126 in the sine with dwell" — every catalogued
    controller on the two-track car (native plant in process, bit for bit the Python plant)."""
    require_compiler()
    from cosim.study.handling import handling_metrics
    from fmus.native.plant_lib import simulate_closed_loop_native

    p = load_params()
    sc = resolve_scenario("sine-dwell")
    failed = {}
    for name, entry in CONTROLLERS.items():
        artifact = synthesize(name, p, Path("build") / "synthesis")[0] if entry.kind == "designed" else None
        result = simulate_closed_loop_native(make_law(name, p, artifact), sc, p, active_arb=entry.active_arb)
        h = handling_metrics(result, sc.lateral)
        if not h["fmvss126_pass"]:
            failed[name] = (h["yaw_rate_ratio_1_00s"], h["yaw_rate_ratio_1_75s"], h["lateral_displacement_1_07s_m"])
    assert not failed, failed
