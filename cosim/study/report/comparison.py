"""The comparison report (``OUT/report.md`` and ``OUT/comparison.json`` of ``cosim compare``), laid out like
thesis chapter 6: per scenario the RMS values, the improvement vs passive next to the thesis's, the ISO 2631
values, run info and figures; summary, targets, handling and the MIMO-vs-baselines check on top."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

from cosim.master.results import to_json

from . import handling
from .common import (
    RunRecord,
    figure_lines,
    fmt_pct,
    group_runs,
    md_label,
    md_table,
    order_controllers,
    partial_banner,
    ref,
    scenario_title,
)
from .figures import comparison_figures
from .tables import (
    improvement_table,
    improvements_vs_passive,
    iso_table,
    rms_table,
    run_info_table,
    targets_section,
)
from .tradeoff import tradeoff_section


# --- reports -----------------------------------------------------------------------------------------
def write_comparison_report(
    runs: Sequence[RunRecord],
    out_dir: str | os.PathLike[str],
    *,
    title: str = "Semi-active dampers and active anti-roll bars: controller comparison",
    notes: Sequence[str] = (),
    figures: bool = True,
) -> Path:
    """Write ``out_dir/report.md`` comparing controllers per scenario, in the layout of thesis chapter 6.

    Sections: title, PARTIAL banner (if any run stopped early), notes, a summary of the roll RMS improvement
    per scenario, then per scenario (thesis order: turn-180, ramp, two-bumps, sine-dwell, then others)
    (a) RMS values per controller, (b) RMS improvement vs passive in percent, ours / thesis (omitted without a
    passive run), (c) ISO 2631-1 frequency-weighted RMS per controller, ours / thesis, (d) run info and
    constraint violations (partial runs flagged "PARTIAL — stopped early"), (e) the figures of
    :func:`plot_comparison`, stored in ``out_dir/figures/`` and linked relatively.

    Parameters
    ----------
    runs : sequence of RunRecord
        Any number of scenarios and controllers.
    out_dir : path-like
        Output directory (created).
    title : str
        The report's heading.
    notes : sequence of str
        Free-text notes, rendered as a bullet list below the title.
    figures : bool
        Plot the figures (default); False writes the tables only.

    Returns
    -------
    pathlib.Path
        ``out_dir/report.md``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups = group_runs(runs)
    lines = [f"# {title}", ""]
    lines += partial_banner(r for g in groups.values() for r in g.values())
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    lines += [
        "Improvement vs passive = (passive − controlled) / passive × 100 %, positive is better. "
        "Cells \"ours / thesis\" put the thesis's published number (CarMaker, chapter 6) next to ours; "
        "\"—\" means the thesis gives none. Angles in deg, rates in deg/s, SI otherwise.", "",
    ]
    if not groups:
        lines += ["No runs.", ""]

    # summary: roll RMS improvement, scenario x controller
    summary_ctrls = order_controllers(c for g in groups.values() for c in g if c != "passive")
    if summary_ctrls and any("passive" in g for g in groups.values()):
        rows = []
        for s, by_ctrl in groups.items():
            imp = improvements_vs_passive(by_ctrl)
            row = [s]
            for c in summary_ctrls:
                if imp is None or c not in imp:
                    row.append("—")
                else:
                    row.append(f"{fmt_pct(imp[c]['rms']['roll_deg'])} / "
                               f"{fmt_pct(ref.thesis_improvement_pct(s, c, 'roll_deg'))}")
            rows.append(row)
        lines += ["## Summary: roll-angle RMS improvement vs passive [%], ours / thesis", ""]
        lines += md_table(["Scenario"] + [md_label(c) for c in summary_ctrls], rows)
        lines += targets_section(groups, summary_ctrls)
    if figures:
        lines += tradeoff_section(groups, out_dir / "figures", out_dir)
    lines += handling.baselines_section(groups)
    lines += handling.handling_section(groups)

    for s, by_ctrl in groups.items():
        lines += [f"## {scenario_title(s)}", ""]
        params = ref.SCENARIO_PARAMETERS.get(s)
        if params:
            lines += [f"Thesis test case ({params[0]}): "
                      + ", ".join(f"{k} = {v:g}" for k, v in params[1].items()) + ".", ""]
        lines += ["### (a) RMS values", ""] + rms_table(by_ctrl)

        lines += ["### (b) RMS improvement vs passive", ""]
        imp = improvements_vs_passive(by_ctrl)
        t_imp = ref.table(s, ref.RMS_IMPROVEMENT)
        if imp is None:
            lines += ["No passive run for this scenario — improvement table omitted.", ""]
        elif not imp:
            lines += ["Only the passive run — nothing to compare.", ""]
        else:
            lines += [f"Thesis: Table {t_imp.number}, \"{t_imp.title}\"" if t_imp
                      else "The thesis has no improvement table for this scenario.", ""]
            lines += improvement_table(s, by_ctrl, imp)

        lines += ["### (c) ISO 2631-1 frequency-weighted RMS accelerations", ""]
        t_iso = ref.table(s, ref.ISO2631_WEIGHTED_RMS)
        lines += [f"Thesis: Table {t_iso.number}, \"{t_iso.title}\"" if t_iso
                  else "The thesis has no ISO 2631 table for this scenario.", ""]
        lines += iso_table(s, by_ctrl)

        lines += ["### (d) Run info and damper constraint", ""] + run_info_table(by_ctrl)

        if figures:
            figs = comparison_figures(list(by_ctrl.values()), out_dir / "figures")
            figs += handling.handling_figures(by_ctrl, s, out_dir / "figures")
            lines += ["### (e) Figures", ""]
            lines += figure_lines(figs, out_dir) if figs else ["No recorded signals to plot.", ""]

    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def comparison_json(runs: Sequence[RunRecord]) -> dict:
    """All metrics and improvements vs passive as a JSON-serialisable dict (for ``comparison.json``).

    Shape::

        {"improvement_definition": "...",
         "partial_runs": [{"scenario", "controller", "simulated_time_s"}, ...],
         "scenarios": {scenario: {
             "thesis_name", "thesis_section",
             "runs": {controller: {"metrics": {...}, "simulated_time_s", "partial"}},
             "improvement_pct": {controller: {"rms": {key: %}, "iso2631": {key: %}}} or None without passive,
             "thesis": {"rms_improvement_pct": {"table", "values"} or None,
                        "iso2631_weighted_rms": {"table", "values"} or None}}}}

    NaN and infinite values become ``null``.

    Parameters
    ----------
    runs : sequence of RunRecord

    Returns
    -------
    dict
    """
    groups = group_runs(runs)
    scenarios: dict[str, Any] = {}
    for s, by_ctrl in groups.items():
        thesis = {}
        for kind in (ref.RMS_IMPROVEMENT, ref.ISO2631_WEIGHTED_RMS):
            t = ref.table(s, kind)
            thesis[kind] = None if t is None else {"table": t.number, "values": t.values}
        scenarios[s] = {
            "thesis_name": ref.SCENARIO_NAMES.get(s),
            "thesis_section": ref.SCENARIO_SECTIONS.get(s),
            "runs": {c: {"metrics": r.metrics, "simulated_time_s": r.simulated_time_s, "partial": r.partial}
                     for c, r in by_ctrl.items()},
            "improvement_pct": improvements_vs_passive(by_ctrl),
            "thesis": thesis,
        }
    return to_json({
        "improvement_definition": "(passive - controlled) / passive * 100, percent; positive is better",
        "partial_runs": [{"scenario": r.scenario, "controller": r.controller, "simulated_time_s": r.simulated_time_s}
                         for g in groups.values() for r in g.values() if r.partial],
        "scenarios": scenarios,
    })
