"""Tests of cosim.study.report and cosim.study.thesis_reference on synthetic runs (no FMUs)."""
from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from cosim.study import report
from cosim.study import thesis_reference as ref
from cosim.study.report import RunRecord
from cosim.study.report.common import decimate
from plant import signals as S

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# the thesis text sits beside the checkout (../shared/seed/), in CI as on a developer's machine
THESIS_TEXT = Path(__file__).resolve().parents[2] / "shared" / "seed" / "000_32c7c325081eb378.txt"


def make_result(columns: list[str], *, n: int = 2001, dt: float = 0.005, gain: float = 1.0) -> np.ndarray:
    """Structured result: 'time' then the given columns, each a sine scaled by ``gain``."""
    names = ["time"] + [c for c in dict.fromkeys(columns) if c != "time"]
    res = np.zeros(n, dtype=[(c, float) for c in names])
    t = np.arange(n) * dt
    res["time"] = t
    for i, c in enumerate(names[1:]):
        res[c] = gain * 0.01 * np.sin(2 * np.pi * (0.5 + 0.1 * i) * t)
    return res


ALL_COLUMNS = S.VEHICLE_OUTPUTS + S.COMMANDS + S.ROAD_OUTPUTS


def make_metrics(scenario: str, controller: str, rms: dict, iso: dict, *, partial: bool = False) -> dict:
    return {
        "scenario": scenario, "controller": controller, "step_size_s": 0.005, "stop_time_s": 10.0,
        "rms": rms, "iso2631": iso,
        "constraint": {"damper_c_min": 500.0, "damper_c_max": 4000.0, "violations": 0},
        "run": {"wall_time_s": 1.5, "real_time_factor": 6.7, "partial": partial},
    }


def rms(roll: float, roll_rate: float, pitch: float, pitch_rate: float, heave: float) -> dict:
    return {"roll_deg": roll, "roll_rate_deg_s": roll_rate, "pitch_deg": pitch, "pitch_rate_deg_s": pitch_rate,
            "heave_acc_m_s2": heave}


def iso(vert: float, roll: float, pitch: float) -> dict:
    return {"vertical_acc_wk_m_s2": vert, "roll_acc_we_rad_s2": roll, "pitch_acc_we_rad_s2": pitch}


@pytest.fixture
def two_bumps_runs() -> list[RunRecord]:
    sc = "two-bumps"
    return [
        RunRecord(sc, "passive", make_result(ALL_COLUMNS),
                  make_metrics(sc, "passive", rms(2.0, 4.0, 0.5, 1.0, 0.8), iso(0.04, 0.05, 0.02))),
        RunRecord(sc, "hinf-ca", make_result(ALL_COLUMNS, gain=0.6),
                  make_metrics(sc, "hinf-ca", rms(1.2, 3.0, 0.55, 1.1, 0.6), iso(0.03, 0.04, float("nan")))),
        RunRecord(sc, "lpv-hinf", make_result(ALL_COLUMNS, gain=0.3, n=700),
                  make_metrics(sc, "lpv-hinf", rms(0.5, 1.0, 0.4, 0.9, 0.4), iso(0.02, 0.03, 0.01), partial=True)),
    ]


def _is_png(p: Path) -> bool:
    return p.is_file() and p.read_bytes()[:8] == PNG_MAGIC


# --- amplitude spectrum ----------------------------------------------------------------------------
def test_amplitude_spectrum_sine_peak_and_amplitude() -> None:
    fs, f0, amp = 100.0, 2.5, 0.3
    t = np.arange(1000) / fs  # 10 s, bin spacing 0.1 Hz: f0 on a bin
    x = 1.7 + amp * np.sin(2 * np.pi * f0 * t)
    f, a = report.amplitude_spectrum(x, fs)
    assert f[0] == 0.0 and f[-1] == pytest.approx(fs / 2)
    k = int(np.argmax(a))
    assert f[k] == pytest.approx(f0)
    assert a[k] == pytest.approx(amp, rel=1e-9)
    assert a[0] == pytest.approx(0.0, abs=1e-12)  # mean removed

    f_h, a_h = report.amplitude_spectrum(x, fs, window="hann")
    k = int(np.argmax(a_h))
    assert f_h[k] == pytest.approx(f0)
    assert a_h[k] == pytest.approx(amp, rel=0.01)


def test_amplitude_spectrum_two_tones_and_edge_cases() -> None:
    fs = 200.0
    t = np.arange(4000) / fs
    x = 0.2 * np.sin(2 * np.pi * 1.0 * t) + 0.05 * np.cos(2 * np.pi * 8.0 * t)
    f, a = report.amplitude_spectrum(x, fs)
    assert a[np.argmin(abs(f - 1.0))] == pytest.approx(0.2, rel=1e-9)
    assert a[np.argmin(abs(f - 8.0))] == pytest.approx(0.05, rel=1e-9)

    x_nan = x.copy()
    x_nan[10] = np.nan
    _, a_nan = report.amplitude_spectrum(x_nan, fs)
    assert np.all(np.isfinite(a_nan))
    assert report.amplitude_spectrum(np.array([1.0]), fs)[0].size == 0
    assert report.amplitude_spectrum(x, float("nan"))[0].size == 0
    with pytest.raises(ValueError):
        report.amplitude_spectrum(x, fs, window="kaiser")


def test_improvement_pct() -> None:
    assert report.improvement_pct(2.0, 1.2) == pytest.approx(40.0)
    assert report.improvement_pct(2.0, 2.5) == pytest.approx(-25.0)
    assert math.isnan(report.improvement_pct(0.0, 1.0))
    assert math.isnan(report.improvement_pct(None, 1.0))
    assert math.isnan(report.improvement_pct(1.0, float("nan")))


def test_decimation_keeps_extremes_and_bounds_points() -> None:
    t = np.linspace(0.0, 100.0, 200_001)
    y = np.sin(t)
    y[123_457] = 5.0
    td, yd = decimate(t, y)
    assert td.size <= report.MAX_PLOT_POINTS + 1
    assert yd.max() == 5.0 and np.all(np.diff(td) > 0)
    assert td[0] == 0.0 and td[-1] == 100.0


# --- comparison report -----------------------------------------------------------------------------
def test_comparison_report_tables_and_figures(tmp_path: Path, two_bumps_runs: list[RunRecord]) -> None:
    path = report.write_comparison_report(two_bumps_runs, tmp_path, title="Test report", notes=["a note"])
    assert path == tmp_path / "report.md"
    md = path.read_text(encoding="utf-8")
    assert md.startswith("# Test report")
    assert "- a note" in md

    # (a) RMS values
    assert "### (a) RMS values" in md
    # (b) improvements, by hand: roll (2.0-1.2)/2.0 = 40 %, (2.0-0.5)/2.0 = 75 %; pitch (0.5-0.55)/0.5 = -10 %
    assert "Table 6.11" in md
    assert "40.00 / 51.06" in md       # hinf-ca roll vs thesis 6.11
    assert "75.00 / 71.75" in md       # lpv-hinf roll vs thesis 6.11
    assert "25.00 / 36.87" in md       # hinf-ca roll rate: (4-3)/4
    assert "-10.00 / -2.22" in md      # hinf-ca pitch
    assert "20.00 / -3.08" in md       # lpv-hinf pitch: (0.5-0.4)/0.5
    assert "25.00 / —" in md           # hinf-ca heave acc: (0.8-0.6)/0.8, no thesis number
    # (c) ISO 2631 with thesis Table 6.12 values
    assert "Table 6.12" in md
    assert "0.05 / 0.049" in md        # passive roll W_e
    assert "0.04 / 0.029" in md        # passive vertical W_k
    assert "NaN / —" in md             # hinf-ca pitch W_e NaN, thesis has none
    # (d) run info
    assert "### (d) Run info" in md

    # partial run flagged at the top and in the table
    top = md.split("\n## ")[0]
    assert "PARTIAL — stopped early" in top and "lpv-hinf" in top
    table_d = md.split("### (d)")[1].split("###")[0]
    assert "PARTIAL — stopped early" in table_d and "complete" in table_d

    # figures: relative links that exist and are PNGs
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) >= 9
    names = {Path(link).name for link in links}
    for expected in ("two-bumps_roll.png", "two-bumps_roll_rate.png", "two-bumps_pitch.png",
                     "two-bumps_pitch_rate.png", "two-bumps_forces_hinf-ca.png", "two-bumps_forces_lpv-hinf.png",
                     "two-bumps_spectrum_roll_acc.png", "two-bumps_spectrum_heave_acc.png"):
        assert expected in names
    for link in links:
        assert not Path(link).is_absolute()
        assert _is_png(tmp_path / link)


def test_comparison_json(two_bumps_runs: list[RunRecord]) -> None:
    d = report.comparison_json(two_bumps_runs)
    text = json.dumps(d, allow_nan=False)  # strict JSON: NaN became null
    assert json.loads(text) == d
    sc = d["scenarios"]["two-bumps"]
    assert sc["improvement_pct"]["hinf-ca"]["rms"]["roll_deg"] == pytest.approx(40.0)
    assert sc["improvement_pct"]["lpv-hinf"]["iso2631"]["roll_acc_we_rad_s2"] == pytest.approx(40.0)
    assert sc["improvement_pct"]["hinf-ca"]["iso2631"]["pitch_acc_we_rad_s2"] is None
    assert sc["runs"]["hinf-ca"]["metrics"]["iso2631"]["pitch_acc_we_rad_s2"] is None
    assert sc["thesis"]["rms_improvement_pct"]["table"] == "6.11"
    assert d["partial_runs"] == [{"scenario": "two-bumps", "controller": "lpv-hinf",
                                  "simulated_time_s": pytest.approx(699 * 0.005)}]


def test_report_without_passive_single_controller_and_nan(tmp_path: Path) -> None:
    only = RunRecord("ramp", "hinf-ca", make_result(["time", "roll"]),
                     {"rms": {"roll_deg": float("nan")}, "run": {"partial": False}})
    md = report.write_comparison_report([only], tmp_path).read_text(encoding="utf-8")
    assert "improvement table omitted" in md
    assert "Table 6.8" in md and "— / 0.19" in md   # our value missing, thesis roll W_e for hinf-ca
    assert "NaN" in md
    assert (tmp_path / "figures" / "ramp_roll.png").is_file()

    # a scenario the thesis does not have, passive only, empty metrics, no recorded signals
    bare = RunRecord("custom", "passive", make_result([], n=0), {})
    md = report.write_comparison_report([bare], tmp_path / "bare").read_text(encoding="utf-8")
    assert "Only the passive run" in md
    json.dumps(report.comparison_json([bare]), allow_nan=False)


def test_report_tables_only_is_fast_path(tmp_path: Path, two_bumps_runs: list[RunRecord]) -> None:
    md = report.write_comparison_report(two_bumps_runs, tmp_path, figures=False).read_text(encoding="utf-8")
    assert "40.00 / 51.06" in md and "![" not in md
    assert not (tmp_path / "figures").exists()


def test_plot_comparison_rejects_mixed_scenarios(tmp_path: Path, two_bumps_runs: list[RunRecord]) -> None:
    other = RunRecord("ramp", "passive", make_result(["roll"]), {})
    with pytest.raises(ValueError, match="one scenario"):
        report.plot_comparison(two_bumps_runs + [other], tmp_path)


# --- single run ------------------------------------------------------------------------------------
def test_plot_run_and_run_report(tmp_path: Path, two_bumps_runs: list[RunRecord]) -> None:
    run = two_bumps_runs[1]
    paths = report.plot_run(run, tmp_path / "figs")
    assert {p.name for p in paths} == {f"two-bumps_hinf-ca_{k}.png" for k in ("body", "forces", "dampers", "road")}
    assert all(_is_png(p) for p in paths)

    # only a few columns: only the figures that can be drawn
    few = RunRecord("turn-180", "passive", make_result(["roll", "roll_rate", "arb_f_front"]), {})
    names = {p.name for p in report.plot_run(few, tmp_path / "few")}
    assert names == {"turn-180_passive_body.png", "turn-180_passive_forces.png"}

    md_path = report.write_run_report(two_bumps_runs[2], tmp_path / "single")
    md = md_path.read_text(encoding="utf-8")
    assert "PARTIAL — stopped early" in md
    assert "0.027" in md  # thesis Table 6.12 LPV roll W_e next to ours
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert _is_png(md_path.parent / link)


# --- thesis reference data -------------------------------------------------------------------------
def test_thesis_reference_spot_checks() -> None:
    assert ref.thesis_improvement_pct("two-bumps", "lpv-hinf", "roll_deg") == 71.75
    assert ref.thesis_improvement_pct("two-bumps", "hinf-ca", "pitch_rate_deg_s") == -4.85
    assert ref.thesis_improvement_pct("turn-180", "lpv-hinf", "roll_rate_deg_s") == 81.00
    assert ref.thesis_improvement_pct("turn-180", "hinf-ca", "pitch_deg") is None
    assert ref.thesis_improvement_pct("ramp", "hinf-ca", "roll_rate_deg_s") == 37.83
    assert ref.thesis_improvement_pct("sine-dwell", "hinf-ca", "pitch_rate_deg_s") == 53.13
    assert ref.thesis_improvement_pct("sine-dwell", "lpv-hinf", "roll_deg") is None
    assert ref.thesis_iso2631("turn-180", "passive", "roll_acc_we_rad_s2") == 6.3e-3
    assert ref.thesis_iso2631("ramp", "passive", "vertical_acc_wk_m_s2") == 0.55
    assert ref.thesis_iso2631("sine-dwell", "hinf-ca", "vertical_acc_wk_m_s2") == 0.012
    assert ref.thesis_iso2631("two-bumps", "lpv-hinf", "roll_acc_we_rad_s2") == 0.027
    assert ref.table("ramp", ref.RMS_IMPROVEMENT).number == "6.7"
    assert [t.number for t in ref.TABLES] == ["6.3", "6.4", "6.7", "6.8", "6.11", "6.12", "6.14", "6.15"]
    assert set(ref.THESIS_CONTROLLERS) == {"passive", "hinf-ca", "lpv-hinf"}
    assert list(ref.SCENARIO_NAMES) == ["turn-180", "ramp", "two-bumps", "sine-dwell"]


def test_thesis_reference_numbers_appear_in_thesis_text() -> None:
    if not THESIS_TEXT.is_file():
        if os.environ.get("CI"):
            pytest.fail(f"the thesis text is missing in CI: {THESIS_TEXT}")
        pytest.skip(f"thesis text not available at {THESIS_TEXT}")
    text = THESIS_TEXT.read_text(encoding="utf-8")
    for t in ref.TABLES:
        caption_start = t.title.split(" for ")[0]
        assert f"Table {t.number}" in text and caption_start in text
        for values in t.values.values():
            for v in values.values():
                if t.kind == ref.RMS_IMPROVEMENT:
                    assert f"{v:.2f}" in text, (t.number, v)
                elif v < 0.01:  # printed as "6.3 \times 10^{-3}"
                    mant, exp = f"{v:.1e}".split("e")
                    assert mant in text and f"10^{{{int(exp)}}}" in text, (t.number, v)
                else:
                    assert f"{v:g}" in text, (t.number, v)


def test_targets_section_marks_met_and_missed(tmp_path):
    """Roll better than passive and than the thesis is 'met'; a worse vertical acceleration is 'MISSED'."""
    empty = np.zeros(0, dtype=[("time", float)])
    passive = make_metrics("two-bumps", "passive", rms(2.0, 3.0, 0.3, 0.9, 0.1), iso(0.046, 0.10, 0.04))
    hinf = make_metrics("two-bumps", "hinf-ca", rms(0.5, 2.5, 0.3, 0.9, 0.1), iso(0.050, 0.05, 0.04))
    runs = [RunRecord("two-bumps", "passive", empty, passive), RunRecord("two-bumps", "hinf-ca", empty, hinf)]
    text = report.write_comparison_report(runs, tmp_path, figures=False).read_text()
    row = next(line for line in text.splitlines() if line.startswith("| two-bumps") and "hinf-ca" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2].startswith("met (75.0 % vs 51.06")  # roll: 75 % beats the thesis's 51.06 %
    assert cells[3].startswith("MISSED (16.7 % vs 36.87")  # roll rate improved, but less than the thesis
    assert cells[4].startswith("met") and cells[5].startswith("MISSED")


def _handling_block(ratio_1: float, share: float, side_slip: float) -> dict:
    ok = ratio_1 <= 0.35
    return {"yaw_rate_ratio_1_00s": ratio_1, "yaw_rate_ratio_1_75s": ratio_1 / 2, "lateral_displacement_1_07s_m": 2.5,
            "fmvss126_pass": ok, "pass_yaw_rate_1_00s": ok, "pass_yaw_rate_1_75s": ratio_1 / 2 <= 0.2,
            "pass_lateral_displacement": True, "reversal_peak_yaw_rate_deg_s": -40.0,
            "grip": {"peak_a_y_m_s2": 8.0, "peak_yaw_rate_deg_s": 40.0, "peak_side_slip_deg": side_slip,
                     "peak_steer_deg": 10.0, "min_tire_normal_load_n": 900.0, "wheel_lift_s": 0.0,
                     "front_load_transfer_share": share, "final_heading_deg": -20.0}}


def test_handling_and_baseline_sections(tmp_path):
    """A controller that spins where the passive car passes is MISSED with the reason; MIMO vs baselines cells."""
    sc = "sine-dwell"
    runs = []
    for name, vert, h in (("passive", 0.08, _handling_block(-0.05, 0.51, 10.0)),
                          ("lpv-hinf", 0.05, _handling_block(0.9, 0.42, 60.0)),
                          ("lqr-ca", 0.03, _handling_block(-0.04, 0.50, 10.0)),
                          ("skyhook", 0.04, _handling_block(-0.03, 0.49, 10.0))):
        m = make_metrics(sc, name, rms(2.0, 4.0, 0.5, 1.0, 0.8), iso(vert, 0.05, 0.02))
        m["handling"] = h
        runs.append(RunRecord(sc, name, make_result(ALL_COLUMNS), m))
    text = report.write_comparison_report(runs, tmp_path, figures=True).read_text()
    assert "## Handling: sine-dwell" in text and "**FAIL**" in text
    missed = [line for line in text.splitlines() if line.startswith("- MISSED")]
    assert len(missed) == 1 and "lpv-hinf" in missed[0] and "yaw rate 1.00 s after COS" in missed[0]
    assert "42 % of the lateral load transfer on the front axle (passive 51 %)" in missed[0]
    assert "rear tyres lose more grip" in missed[0]
    baseline_rows = [line for line in text.splitlines() if line.startswith("| sine-dwell |") and "beat" in line]
    lqr = next(r for r in baseline_rows if "lqr-ca" in r)
    lpv = next(r for r in baseline_rows if "lpv-hinf" in r)
    assert "beats all (0.03)" in lqr and "**beaten** (0.05; skyhook 0.04)" in lpv
    for name in ("sine-dwell_handling.png", "sine-dwell_tire_fy.png", "sine-dwell_tire_f.png"):
        assert (tmp_path / "figures" / name).read_bytes()[:8] == PNG_MAGIC


def test_the_comfort_tradeoff_figure_has_a_point_per_controller_and_the_thesis_points(tmp_path: Path) -> None:
    from cosim.study.report.tradeoff import tradeoff_figure

    def run(scenario, controller, vertical, roll):
        return RunRecord(scenario, controller, make_result(["roll"], n=10),
                         {"iso2631": {"vertical_acc_wk_m_s2": vertical, "roll_acc_we_rad_s2": roll}})

    groups = {"two-bumps": {"passive": run("two-bumps", "passive", 0.046, 0.10),
                            "hinf-ca": run("two-bumps", "hinf-ca", 0.045, 0.06)},
              "turn-180": {"passive": run("turn-180", "passive", 1e-16, 0.02)}}  # not excited vertically
    import matplotlib.pyplot as plt

    captured = {}
    original = plt.Figure.savefig

    def spy(fig, *args, **kwargs):
        captured["axes"] = [ax for ax in fig.axes if ax.get_visible()]
        return original(fig, *args, **kwargs)

    plt.Figure.savefig = spy
    try:
        path = tradeoff_figure(groups, tmp_path)
    finally:
        plt.Figure.savefig = original
    assert path.read_bytes().startswith(PNG_MAGIC)
    (ax,) = captured["axes"]  # turn-180 has no panel: W_k vertical is rounding noise there
    assert ax.get_title() == "two-bumps"
    points = {tuple(line.get_xydata()[0]) for line in ax.get_lines()}
    thesis = {(ref.thesis_iso2631("two-bumps", c, "vertical_acc_wk_m_s2"),
               ref.thesis_iso2631("two-bumps", c, "roll_acc_we_rad_s2")) for c in ("passive", "hinf-ca")}
    assert {(0.046, 0.10), (0.045, 0.06)} | thesis == points
