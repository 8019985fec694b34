"""Report sections on handling (FMVSS 126, grip) and on the MIMO controllers against the semi-active baselines.

Called by the run and comparison reports; reads only the runs' metrics (``"handling"`` block of
:func:`cosim.study.handling.handling_metrics`, ``"iso2631"``) and recorded columns.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

from controllers.catalogue import baselines, designed

from .common import (
    CORNER_LABELS,
    CORNERS,
    DEG,
    RunRecord,
    as_float,
    column,
    controller_colour,
    finish_axes,
    fmt,
    get,
    line,
    md_label,
    md_table,
    new_fig,
    plot_label,
    save,
    slug,
    time_column,
)

#: the MIMO controllers of the thesis and the semi-active baselines a user would pick instead (issue 4)
MIMO = tuple(designed())
BASELINES = tuple(baselines())
ISO_KEYS = (("vertical_acc_wk_m_s2", "W_k vertical"), ("roll_acc_we_rad_s2", "W_e roll"),
            ("pitch_acc_we_rad_s2", "W_e pitch"))
CRITERIA = (("pass_yaw_rate_1_00s", "yaw rate 1.00 s after COS"), ("pass_yaw_rate_1_75s", "yaw rate 1.75 s after COS"),
            ("pass_lateral_displacement", "lateral displacement 1.07 s after BOS"))


def _handling(run: RunRecord) -> dict | None:
    h = run.metrics.get("handling") if isinstance(run.metrics, Mapping) else None
    return h if isinstance(h, Mapping) else None


def _yes(v: object) -> str:
    return "pass" if v is True else ("**FAIL**" if v is False else "—")


def _explain(run: RunRecord, passive: RunRecord, failed: Sequence[str]) -> str:
    """Why a controller fails a criterion the passive car passes, from the grip summary."""
    g, gp = _handling(run)["grip"], _handling(passive)["grip"]
    share, share_p = g.get("front_load_transfer_share"), gp.get("front_load_transfer_share")
    parts = [f"{md_label(run.controller)} fails {', '.join(failed)} where the passive car passes"]
    parts.append(f"peak side slip {g['peak_side_slip_deg']:.1f} deg (passive {gp['peak_side_slip_deg']:.1f})")
    if share is not None and share_p is not None and math.isfinite(share) and math.isfinite(share_p):
        more = "rear" if share < share_p else "front"
        parts.append(f"its ARB forces put {100 * share:.0f} % of the lateral load transfer on the front axle "
                     f"(passive {100 * share_p:.0f} %), so the {more} tyres lose more grip to load sensitivity")
    if g.get("wheel_lift_s", 0.0) > 0.0:
        parts.append(f"a wheel is lifted for {g['wheel_lift_s']:.2f} s")
    return "; ".join(parts) + "."


def handling_section(groups: Mapping[str, Mapping[str, RunRecord]]) -> list[str]:
    """Per steering-driven scenario: FMVSS 126 criteria and grip per controller, and the target check
    "no controller fails a criterion that the passive car passes"."""
    lines: list[str] = []
    for scenario, by_ctrl in groups.items():
        runs = {c: r for c, r in by_ctrl.items() if _handling(r)}
        if not runs:
            continue
        fmvss = any("fmvss126_pass" in _handling(r) for r in runs.values())
        head = ["Controller"]
        if fmvss:
            head += ["FMVSS 126", "yaw ratio 1.00 s (≤ 0.35)", "yaw ratio 1.75 s (≤ 0.20)",
                     "lat. displacement 1.07 s [m] (≥ 1.83)"]
        head += ["peak a_y [m/s²]", "peak yaw rate [deg/s]", "peak side slip [deg]", "min tyre load [N]",
                 "front share of load transfer", "final heading [deg]"]
        rows = []
        for c, r in runs.items():
            h = _handling(r)
            g = h["grip"]
            row = [md_label(c, r.partial)]
            if fmvss:
                row += [_yes(h.get("fmvss126_pass")), fmt(h.get("yaw_rate_ratio_1_00s"), 3),
                        fmt(h.get("yaw_rate_ratio_1_75s"), 3), fmt(h.get("lateral_displacement_1_07s_m"), 3)]
            row += [fmt(g["peak_a_y_m_s2"], 3), fmt(g["peak_yaw_rate_deg_s"], 3),
                    fmt(g["peak_side_slip_deg"], 3), fmt(g["min_tire_normal_load_n"], 4),
                    fmt(g.get("front_load_transfer_share"), 3), fmt(g["final_heading_deg"], 4)]
            rows.append(row)
        lines += [f"## Handling: {scenario}", "",
                  "Two-track car with Magic Formula tyres whose normal loads are the vertical model's tyre forces; "
                  "the yaw-rate ratios are signed (negative: the car has turned back), the lateral displacement "
                  "is the double integral of a_y from the begin of steer (FMVSS 126 S7.11.3).", ""]
        lines += md_table(head, rows)
        if fmvss and "passive" in runs and len(runs) > 1:
            ph = _handling(runs["passive"])
            verdicts = []
            for c, r in runs.items():
                if c == "passive":
                    continue
                failed = [label for key, label in CRITERIA if ph.get(key) is True and _handling(r).get(key) is False]
                if failed:
                    verdicts.append("- MISSED: " + _explain(r, runs["passive"], failed))
            passive_state = "passes" if ph.get("fmvss126_pass") else "fails"
            lines += [f"Target — no controller fails a criterion that the passive car passes (the passive car "
                      f"{passive_state} FMVSS 126 here): "
                      + ("**met** for every controller." if not verdicts else "see below."), ""]
            lines += verdicts + ([""] if verdicts else [])
    return lines


def _figure_legend(fig, ax, title: str) -> None:
    """Title and one legend for all panels, above them (the curves fill the panels)."""
    fig.suptitle(title, fontsize="medium", y=0.99)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=4, fontsize="small",
                   frameon=False)
    fig.subplots_adjust(top=0.83)


def handling_figures(by_ctrl: Mapping[str, RunRecord], scenario: str, out_dir: Path,
                     stem: str | None = None) -> list[tuple[Path, str]]:
    """Yaw rate, a_y, side slip and steer (thesis Figs. 6.24, 6.25), and the lateral and normal tyre force per wheel
    (thesis Fig. A.14), controllers overlaid; only for runs with handling metrics.  Files
    ``<stem>_handling.png``, ``<stem>_tire_fy.png``, ``<stem>_tire_f.png`` (stem: the scenario by default)."""
    runs = {c: r for c, r in by_ctrl.items() if _handling(r)}
    if not runs:
        return []
    stem = slug(stem or scenario)
    made = []
    fig, axes = new_fig(2, 2)
    panels = (("yaw_rate", "Yaw rate", "deg/s", DEG), ("a_y_cg", "Lateral acceleration", "m/s²", 1.0),
              ("side_slip", "Side slip", "deg", DEG), ("steer", "Road-wheel steer", "deg", DEG))
    for ax, (col, label, unit, scale) in zip(axes.ravel(), panels):
        for c, r in runs.items():
            y = column(r, col)
            if y is not None:
                line(ax, time_column(r.result), y, scale, color=controller_colour(c),
                           label=plot_label(c, r.partial))
        ax.set_title(label, fontsize="medium")
        finish_axes(ax, f"[{unit}]", xlabel="Time [s]", legend=False)
    cap = f"Yaw rate, lateral acceleration, side slip and steer — {scenario} (cf. thesis Fig. 6.24, 6.25)"
    _figure_legend(fig, axes[0, 0], cap)
    made.append((save(fig, out_dir / f"{stem}_handling.png"), cap))
    for prefix, what in (("tire_fy", "Lateral tyre force"), ("tire_f", "Normal tyre load")):
        fig, axes = new_fig(2, 2)
        for ax, corner in zip(axes.ravel(), CORNERS):
            for c, r in runs.items():
                y = column(r, f"{prefix}_{corner}")
                if y is not None:
                    line(ax, time_column(r.result), y, 1e-3, color=controller_colour(c),
                               label=plot_label(c, r.partial))
            ax.set_title(CORNER_LABELS[corner], fontsize="medium")
            finish_axes(ax, "[kN]", xlabel="Time [s]", legend=False)
        cap = f"{what} per wheel — {scenario}" + (" (cf. thesis Fig. A.14)" if prefix == "tire_fy" else "")
        _figure_legend(fig, axes[0, 0], cap)
        made.append((save(fig, out_dir / f"{stem}_{prefix}.png"), cap))
    return made


def baselines_section(groups: Mapping[str, Mapping[str, RunRecord]]) -> list[str]:
    """Does each MIMO controller beat every semi-active baseline on the ISO 2631 weighted accelerations?

    One row per scenario and MIMO controller; a cell says "beats all" or names the baselines that do better, with
    the numbers.  Accelerations at numerical zero (below 1e-6) on both sides are "n/a".
    """
    rows = []
    for scenario, by_ctrl in groups.items():
        baselines = [b for b in BASELINES if b in by_ctrl]
        if not baselines:
            continue
        for m in MIMO:
            if m not in by_ctrl:
                continue
            row = [scenario, md_label(m)]
            for key, _ in ISO_KEYS:
                ours = as_float(get(by_ctrl[m].metrics, "iso2631", key))
                theirs = {b: as_float(get(by_ctrl[b].metrics, "iso2631", key)) for b in baselines}
                better = [f"{b} {v:.3g}" for b, v in theirs.items() if v < ours]
                if max(ours, *theirs.values()) < 1e-6:
                    row.append("n/a (≈ 0)")
                elif better:
                    row.append(f"**beaten** ({ours:.3g}; " + ", ".join(better) + ")")
                else:
                    row.append(f"beats all ({ours:.3g})")
            rows.append(row)
    if not rows:
        return []
    n = sum(cell.startswith("beats all") for r in rows for cell in r[2:])
    total = sum(not cell.startswith("n/a") for r in rows for cell in r[2:])
    return (["## MIMO controllers against the semi-active baselines", "",
             "Target: each MIMO controller beats every baseline (Skyhook, Groundhook, ADD, SH-ADD, each with the "
             "roll-feedback ARB) on the ISO 2631-1 weighted accelerations. A cell lists the baselines that do "
             f"better, with their values. Met in {n} of {total} comparisons.", ""]
            + md_table(["Scenario", "Controller"] + [label for _, label in ISO_KEYS], rows))
