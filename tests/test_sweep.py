"""Sweeps without FMUs: the design (grid x Latin hypercube), scenario keys, run keys, the Parquet table and
its merge, and the --resume check."""
from __future__ import annotations

import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from cosim.master.errors import ConfigurationError
from cosim.study.spec import load_scenario_source
from cosim.study.sweep.design import make_design, parse_grid, parse_ranges
from cosim.study.sweep.keys import SweepKey, apply_scenario_values, rewrite_road_seed
from cosim.study.sweep.request import request_key
from cosim.study.sweep.state import SweepArguments, check_resume, write_state
from cosim.study.sweep.table import (
    CSV_NAME,
    PARQUET_NAME,
    PARTS_DIR,
    PartWriter,
    consolidate,
    finished_keys,
    flatten_metrics,
    make_row,
)

REAL = {"mass": SweepKey("mass", "parameter", False), "vehicle.ixx": SweepKey("vehicle.ixx", "parameter", False),
        "road.seed": SweepKey("road.seed", "scenario", True)}


# --- design ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("grid, ranges, samples, words", [
    (["mass"], [], None, "KEY=V1,V2"),
    (["mass="], [], None, "empty value"),
    (["mass=1,abc"], [], None, "expected a number, got 'abc'"),
    (["mass=1,1.0"], [], None, "given twice"),
    (["mass=1", "mass=2"], [], None, "given twice"),
    ([], ["mass=2:1"], 3, "LO > HI"),
    ([], ["mass=2:2"], 3, "empty range"),
    ([], ["mass=1:x"], 3, "expected a number, got 'x'"),
    ([], ["mass=1"], 3, "expected LO:HI"),
    ([], ["mass=1:inf"], 3, "finite"),
])
def test_bad_grid_and_range_options_name_the_problem(grid, ranges, samples, words):
    with pytest.raises(ConfigurationError, match=words.replace("(", r"\(")):
        make_design(parse_grid(grid), parse_ranges(ranges), REAL, samples, 0)


def test_samples_and_vary_need_each_other():
    with pytest.raises(ConfigurationError, match="--samples needs at least one --vary"):
        make_design(parse_grid(["mass=1800,1900"]), [], REAL, 5, 0)
    with pytest.raises(ConfigurationError, match="--vary needs --samples"):
        make_design([], parse_ranges(["mass=1800:1900"]), REAL, None, 0)
    with pytest.raises(ConfigurationError, match="both --param and --vary"):
        make_design(parse_grid(["mass=1"]), parse_ranges(["mass=1:2"]), REAL, 2, 0)


def test_latin_hypercube_puts_one_sample_in_each_stratum_of_each_range():
    n = 20
    design = make_design([], parse_ranges(["mass=1520:2280", "vehicle.ixx=880:1320"]), REAL, n, 7)
    assert len(design) == n and [k.name for k in design.keys] == ["mass", "vehicle.ixx"]
    for key, (lo, hi) in {"mass": (1520, 2280), "vehicle.ixx": (880, 1320)}.items():
        x = np.array([p[key] for p in design])
        assert np.all((x >= lo) & (x < hi))
        strata = np.floor((x - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n))  # exactly one sample per stratum
    again = make_design([], parse_ranges(["mass=1520:2280", "vehicle.ixx=880:1320"]), REAL, n, 7)
    other = make_design([], parse_ranges(["mass=1520:2280", "vehicle.ixx=880:1320"]), REAL, n, 8)
    assert again.points == design.points and other.points != design.points


def test_grid_crosses_the_samples_and_integer_keys_sample_integers():
    design = make_design(parse_grid(["vehicle.ixx=1000,1200"]), parse_ranges(["road.seed=0:9", "mass=1:2"]), REAL,
                         10, 0)
    assert len(design) == 20
    seeds = [p["road.seed"] for p in design.points[:10]]
    assert all(isinstance(s, int) for s in seeds) and sorted(seeds) == list(range(10))
    # the same samples under each grid value
    assert [dict(p, **{"vehicle.ixx": 0}) for p in design.points[:10]] == \
        [dict(p, **{"vehicle.ixx": 0}) for p in design.points[10:]]
    with pytest.raises(ConfigurationError, match="expected an integer"):
        make_design(parse_grid(["road.seed=1.5"]), [], REAL, None, 0)


def test_repeated_integer_points_are_kept_once():
    design = make_design([], parse_ranges(["road.seed=0:2"]), REAL, 9, 0)
    assert design.drawn == 9 and sorted(p["road.seed"] for p in design) == [0, 1, 2]


# --- scenario keys ------------------------------------------------------------------------------------

def test_road_seed_rewrites_only_the_seed_of_the_random_road():
    source = load_scenario_source("iso8608-c-60")
    assert source.scenario.road.random.seed == 3
    other = rewrite_road_seed(source, 41)
    assert other.scenario.road.random.seed == 41
    assert other.text.count("seed = 41") == 1 and "# fixed: every run" in other.text  # the comment survives
    assert other.text.replace("seed = 41", "seed = 3") == source.text
    assert apply_scenario_values(source, {"road.seed": 41, "mass": 2000.0}).text == other.text
    with pytest.raises(ConfigurationError, match="has no \\[road.random\\] table"):
        rewrite_road_seed(load_scenario_source("two-bumps"), 1)
    with pytest.raises(ConfigurationError, match="integer >= 0"):
        rewrite_road_seed(source, -1)


# --- run keys -----------------------------------------------------------------------------------------

def test_run_key_changes_with_every_part_of_the_specification(tmp_path):
    files = []
    for name in ("road", "vehicle", "controller"):
        files.append(tmp_path / f"{name}.fmu")
        files[-1].write_bytes(name.encode())
    fmus = tuple(str(f) for f in files)
    params = (("vehicle", "mass", 1900.0), ("road", "mass", 1900.0))
    base = request_key("text", "passive", fmus, params, 1e-3, 1.0, "gauss-seidel")
    assert base == request_key("text", "passive", fmus, tuple(reversed(params)), 1e-3, 1.0, "gauss-seidel")
    variants = [
        request_key("text2", "passive", fmus, params, 1e-3, 1.0, "gauss-seidel"),
        request_key("text", "skyhook", fmus, params, 1e-3, 1.0, "gauss-seidel"),
        request_key("text", "passive", fmus, (("vehicle", "mass", 1900.0000000000002),), 1e-3, 1.0, "gauss-seidel"),
        request_key("text", "passive", fmus, params, 2e-3, 1.0, "gauss-seidel"),
        request_key("text", "passive", fmus, params, 1e-3, 2.0, "gauss-seidel"),
        request_key("text", "passive", fmus, params, 1e-3, 1.0, "jacobi"),
    ]
    assert len({base, *variants}) == 1 + len(variants)
    files[1].write_bytes(b"rebuilt vehicle")  # same path, other contents: another run
    assert request_key("text", "passive", fmus, params, 1e-3, 1.0, "gauss-seidel") != base


# --- the table ----------------------------------------------------------------------------------------

def _row(i: int, key: str, **metrics):
    return make_row("two-bumps", "passive", i, {"mass": 1900.0 + i}, status="ok", error=None, wall_time_s=0.5,
                    run_key=key, metrics=metrics)


def test_metrics_are_flattened_with_dotted_names():
    flat = flatten_metrics({"scenario": "x", "controller": "y", "rms": {"roll_deg": 1.5},
                            "handling": {"fmvss126_pass": True, "grip": {"peak_a_y_m_s2": 7.0}}, "list": [1, 2]})
    assert flat == {"rms.roll_deg": 1.5, "handling.fmvss126_pass": True, "handling.grip.peak_a_y_m_s2": 7.0,
                    "list": "[1, 2]"}


def test_parts_merge_into_one_table_each_run_key_once(tmp_path):
    writer = PartWriter(tmp_path, flush_rows=2)
    writer.add(_row(0, "a", rms={"roll_deg": 0.1}, constraint={"violations": 0}))
    writer.add(_row(1, "b", rms={"roll_deg": float("nan")}, constraint={"violations": 3}))  # part 1
    writer.add(_row(1, "b", rms={"roll_deg": 9.9}, constraint={"violations": 9}))  # the same run again
    writer.add(make_row("two-bumps", "passive", 2, {"mass": 2000.0}, status="failed", error="mass: must be positive",
                        wall_time_s=0.0, run_key="c", metrics=None))  # part 2: no metric columns at all
    writer.add(_row(3, "d", rms={"roll_deg": 0.3}, constraint={"violations": 1},
                    handling={"fmvss126_pass": False}))
    writer.flush()
    assert len(list((tmp_path / PARTS_DIR).glob("part-*.parquet"))) == 3
    (tmp_path / PARTS_DIR / "part-000099.parquet.tmp").write_bytes(b"cut short")  # a write a crash interrupted
    assert finished_keys(tmp_path) == {"a", "b", "c", "d"}
    assert consolidate(tmp_path) == 4
    assert not (tmp_path / PARTS_DIR).exists()
    table = pq.read_table(tmp_path / PARQUET_NAME).to_pylist()
    by_key = {r["run_key"]: r for r in table}
    assert sorted(by_key) == ["a", "b", "c", "d"] and len(table) == 4
    assert math.isnan(by_key["b"]["rms.roll_deg"]) and by_key["b"]["constraint.violations"] == 3  # the first kept
    assert by_key["c"]["status"] == "failed" and by_key["c"]["rms.roll_deg"] is None
    assert by_key["d"]["handling.fmvss126_pass"] is False and by_key["a"]["handling.fmvss126_pass"] is None
    assert by_key["a"]["rms.roll_deg"] == 0.1 and by_key["a"]["mass"] == 1900.0
    assert list(table[0])[:4] == ["scenario", "controller", "sample", "mass"]
    csv_lines = (tmp_path / CSV_NAME).read_text().splitlines()
    assert len(csv_lines) == 5 and "rms.roll_deg" in csv_lines[0]
    # a second merge with a new part keeps the old rows and adds the new ones
    writer.add(_row(4, "e", rms={"roll_deg": 0.4}))
    writer.add(_row(0, "a", rms={"roll_deg": 5.0}))
    writer.flush()
    assert consolidate(tmp_path) == 5
    again = {r["run_key"]: r for r in pq.read_table(tmp_path / PARQUET_NAME).to_pylist()}
    assert again["a"]["rms.roll_deg"] == 0.1 and again["e"]["rms.roll_deg"] == 0.4


# --- resume -------------------------------------------------------------------------------------------

def _arguments(**changes):
    base = dict(scenarios=("two-bumps",), controllers=("passive", "skyhook"), param=(("vehicle.k_t", ("2.4e5",)),),
                vary=(("mass", "1520.0", "2280.0"),), samples=50, seed=0, step_size=1e-3, stop_time=None,
                algorithm="gauss-seidel", scenario_digests={"two-bumps": "aa"}, fmu_digests={"Vehicle.fmu": "bb"})
    base.update(changes)
    return SweepArguments(**base)


@pytest.mark.parametrize("changes, words", [
    ({"samples": 40}, "--samples 40 (the sweep was started with 50)"),
    ({"controllers": ("passive",)}, "--controller passive (the sweep was started with passive skyhook)"),
    ({"vary": (("mass", "1500.0", "2280.0"),)}, "--vary mass=1500.0:2280.0 (the sweep was started with "
                                                "mass=1520.0:2280.0)"),
    ({"param": ()}, "--param none (the sweep was started with vehicle.k_t=2.4e5)"),
    ({"stop_time": 2.0}, "--stop-time 2.0"),
    ({"fmu_digests": {"Vehicle.fmu": "cc"}}, "FMU Vehicle.fmu changed since the sweep was started"),
    ({"scenario_digests": {"two-bumps": "dd"}}, "scenario two-bumps changed"),
])
def test_resume_with_other_arguments_is_refused_naming_the_difference(tmp_path, changes, words):
    write_state(tmp_path, _arguments(), runs=100, completed=False)
    check_resume(tmp_path, _arguments())  # the same arguments: accepted
    with pytest.raises(ConfigurationError, match="--resume with different arguments") as info:
        check_resume(tmp_path, _arguments(**changes))
    assert words in str(info.value)


def test_resume_needs_a_sweep_folder(tmp_path):
    with pytest.raises(ConfigurationError, match="holds no sweep"):
        check_resume(tmp_path, _arguments())
