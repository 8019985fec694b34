"""The report's tables: RMS values, improvement vs passive, ISO 2631 values, run info, the targets check.

Every number comes from the runs' metrics (:mod:`cosim.study.metrics`); the improvement is
:func:`cosim.study.metrics.improvements`."""
from __future__ import annotations

import math
from typing import Mapping, Sequence

from cosim.study.metrics import improvement_percent, improvements

from .common import (
    ISO_METRICS,
    RMS_METRICS,
    RunRecord,
    as_float,
    fmt,
    fmt_pct,
    get,
    md_label,
    md_table,
    metric,
    ref,
    status,
)


def improvement_pct(passive: float | None, controlled: float | None) -> float:
    """Improvement of a controlled run over the passive one, in percent (thesis tables 6.3, 6.7, 6.11, 6.14).

    :func:`cosim.study.metrics.improvement_percent` of two metric values that may be missing (None): positive
    is better (smaller) than passive; NaN when either value is missing or non-finite or ``passive`` is
    (numerically) zero.
    """
    return improvement_percent(as_float(passive), as_float(controlled))


def improvements_vs_passive(by_ctrl: Mapping[str, RunRecord]) -> dict[str, dict[str, dict[str, float]]] | None:
    """controller -> {"rms": {key: %}, "iso2631": {key: %}} vs the passive run, or None without one."""
    passive = by_ctrl.get("passive")
    if passive is None:
        return None
    return {c: improvements(passive.metrics, r.metrics) for c, r in by_ctrl.items() if c != "passive"}


def rms_table(by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    header = ["Controller"] + [f"{lab} [{u}]" for _, lab, u in RMS_METRICS]
    rows = [[md_label(c, r.partial)] + [fmt(metric(r, "rms", k)) for k, _, _ in RMS_METRICS]
            for c, r in by_ctrl.items()]
    return md_table(header, rows)


def improvement_table(scenario: str, by_ctrl: Mapping[str, RunRecord],
                       imp: Mapping[str, Mapping[str, Mapping[str, float]]]) -> list[str]:
    ctrls = list(imp)
    header = ["Parameter"] + [f"{md_label(c, by_ctrl[c].partial)} [%] ours / thesis" for c in ctrls]
    rows = []
    for k, lab, _ in RMS_METRICS:
        row = [lab]
        for c in ctrls:
            row.append(f"{fmt_pct(imp[c]['rms'][k])} / {fmt_pct(ref.thesis_improvement_pct(scenario, c, k))}")
        rows.append(row)
    return md_table(header, rows)


def iso_table(scenario: str, by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    header = ["Controller"] + [f"{lab} [{u}] ours / thesis" for _, lab, u in ISO_METRICS]
    rows = []
    for c, r in by_ctrl.items():
        row = [md_label(c, r.partial)]
        for k, _, _ in ISO_METRICS:
            row.append(f"{fmt(metric(r, 'iso2631', k), 3)} / {fmt(ref.thesis_iso2631(scenario, c, k), 3)}")
        rows.append(row)
    return md_table(header, rows)


def run_info_table(by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    header = ["Controller", "Status", "Simulated / stop time [s]", "Step [s]", "c_min [N·s/m]",
              "c_max [N·s/m]", "Command violations (c / ARB force / ARB rate)", "Damper / ARB shortfall [%]",
              "Wall time [s]", "Real-time factor"]
    rows = []
    for c, r in by_ctrl.items():
        m = r.metrics
        rows.append([
            md_label(c), status(r),
            f"{fmt(r.simulated_time_s)} / {fmt(get(m, 'stop_time_s'))}",
            fmt(get(m, "step_size_s")),
            fmt(get(m, "constraint", "damper_c_min")),
            fmt(get(m, "constraint", "damper_c_max")),
            fmt(get(m, "constraint", "violations"), 6) + " (" + " / ".join(
                fmt(get(m, "constraint", k), 6) for k in
                ("c_command_violations", "arb_command_violations", "arb_rate_violations")) + ")",
            " / ".join(fmt_pct(100 * as_float(get(m, "constraint", "shortfall", k)))
                       for k in ("damper_relative", "arb_relative")),
            fmt(get(m, "run", "wall_time_s")),
            fmt(get(m, "run", "real_time_factor")),
        ])
    return md_table(header, rows)


def target_cells(scenario: str, controller: str, by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    """One row of the targets table: each check as 'met', 'MISSED' or 'n/a', with the numbers behind it."""
    passive, run = by_ctrl["passive"].metrics, by_ctrl[controller].metrics
    cells = []
    for key in ("roll_deg", "roll_rate_deg_s"):
        ours = improvement_pct(get(passive, "rms", key), get(run, "rms", key))
        thesis = ref.thesis_improvement_pct(scenario, controller, key)
        if not math.isfinite(ours):
            cells.append("n/a")
            continue
        verdict = "met" if ours > 0 and (thesis is None or ours >= thesis) else "MISSED"
        cells.append(f"{verdict} ({ours:.1f} %" + (f" vs {thesis:.2f} %)" if thesis is not None else ")"))
    for key in ("roll_acc_we_rad_s2", "vertical_acc_wk_m_s2"):
        p, c = as_float(get(passive, "iso2631", key)), as_float(get(run, "iso2631", key))
        if not math.isfinite(improvement_pct(p, c)):
            cells.append("n/a (passive ≈ 0)")
        else:
            cells.append(f"{'met' if c < p else 'MISSED'} ({c:.3g} vs {p:.3g})")
    violations = get(run, "constraint", "violations")
    cells.append("met" if violations == 0 else f"MISSED ({violations})")
    return cells


def targets_section(groups: Mapping[str, Mapping[str, RunRecord]], controllers: Sequence[str]) -> list[str]:
    """Issue targets per scenario and controller, measured: improvement over passive and over the thesis's
    figure (roll, roll rate), ISO-weighted roll and vertical acceleration below passive, no violations."""
    rows = []
    for s, by_ctrl in groups.items():
        if "passive" not in by_ctrl:
            continue
        for c in controllers:
            if c in by_ctrl:
                rows.append([s, md_label(c)] + target_cells(s, c, by_ctrl))
    if not rows:
        return []
    head = ["Scenario", "Controller", "Roll RMS: better than passive and the thesis",
            "Roll rate RMS: better than passive and the thesis", "W_e roll acc. below passive",
            "W_k vertical acc. below passive", "No constraint violation"]
    return (["## Targets", "",
             "Measured on the nonlinear evaluation vehicle; 'MISSED' marks a target not reached "
             "(the thesis's figure, where it has one, is the bar for roll and roll rate).", ""]
            + md_table(head, rows))
