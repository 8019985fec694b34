"""``report.md`` of a sweep, from ``sweep.parquet``: distributions, improvement over passive, sensitivity, worst cases.

Per scenario:

* **distribution** of each comfort metric per controller (box plots: median, quartiles, whiskers at 1.5 IQR,
  outliers), with a table of median and 5th–95th percentiles;
* **improvement over the passive car on the same samples** (the same design point: same car, same road), as
  :func:`cosim.study.metrics.improvement_percent` per sample, box plots and a table of median and worst;
* **sensitivity** of the key metrics to each varied key: scatter plots and a table of Spearman rank
  correlations (ρ, computed over the controller's samples; blank below 3 samples or for a constant key);
* the **worst case** of each controller on each key metric, with the parameter values of that sample.

Only rows with status ``ok`` enter the statistics; the others are listed with their errors.  Reads only the
columns it plots.
"""
from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.stats import spearmanr

from ..metrics import improvement_percent
from ..report.common import controller_colour, fmt, md_label, plt, save, slug
from .plan import SweepPlan
from .table import read_columns

__all__ = ["write_report", "REPORT_METRICS", "KEY_METRICS"]

#: (column, label, unit) of the metrics the report plots
REPORT_METRICS: tuple[tuple[str, str, str], ...] = (
    ("rms.roll_deg", "Roll angle RMS", "deg"),
    ("rms.roll_rate_deg_s", "Roll rate RMS", "deg/s"),
    ("rms.pitch_deg", "Pitch angle RMS", "deg"),
    ("rms.pitch_rate_deg_s", "Pitch rate RMS", "deg/s"),
    ("rms.heave_acc_m_s2", "Heave acc. RMS", "m/s²"),
    ("iso2631.vertical_acc_wk_m_s2", "Vertical acc. (W_k)", "m/s²"),
    ("iso2631.roll_acc_we_rad_s2", "Roll acc. (W_e)", "rad/s²"),
    ("iso2631.pitch_acc_we_rad_s2", "Pitch acc. (W_e)", "rad/s²"),
)
#: the metrics of the sensitivity and worst-case sections
KEY_METRICS: tuple[str, ...] = ("rms.roll_deg", "iso2631.vertical_acc_wk_m_s2", "iso2631.roll_acc_we_rad_s2")
_LABEL = {c: (label, unit) for c, label, unit in REPORT_METRICS}
_MAX_FAILURES = 20


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines + [""]


def _finite(values: Sequence[Any]) -> np.ndarray:
    x = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    return x[np.isfinite(x)]


def _box_figure(groups: Mapping[str, Mapping[str, np.ndarray]], metrics: Sequence[str], title: str,
                ylabel: str | None, path: Path, *, zero_line: bool = False) -> Path | None:
    """Box plots of each metric per controller; the y label is the metric's unit unless ``ylabel`` is given."""
    shown = [m for m in metrics if any(len(groups[c].get(m, ())) for c in groups)]
    if not shown:
        return None
    ncols = 4 if len(shown) > 3 else len(shown)
    nrows = math.ceil(len(shown) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 3.3 * nrows + 0.6), squeeze=False)
    for ax, metric in zip(axes.ravel(), shown):
        names = [c for c in groups if len(groups[c].get(metric, ()))]
        data = [groups[c][metric] for c in names]
        parts = ax.boxplot(data, patch_artist=True, widths=0.6, medianprops={"color": "black"})
        for patch, c in zip(parts["boxes"], names):
            patch.set_facecolor(controller_colour(c))
            patch.set_alpha(0.55)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=60, fontsize="small")
        label, unit = _LABEL.get(metric, (metric, ""))
        ax.set_title(label, fontsize="medium")
        ax.set_ylabel(ylabel if ylabel is not None else unit)
        if zero_line:
            ax.axhline(0.0, color="grey", linewidth=0.8)
        ax.grid(True, axis="y", alpha=0.3)
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def _scatter_figure(points: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]], key: str, metrics: Sequence[str],
                    title: str, path: Path) -> Path:
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics), 3.6), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        for controller, by_metric in points.items():
            x, y = by_metric.get(metric, (np.zeros(0), np.zeros(0)))
            if len(x):
                ax.scatter(x, y, s=10, alpha=0.7, color=controller_colour(controller), label=controller)
        label, unit = _LABEL.get(metric, (metric, ""))
        ax.set_xlabel(key)
        ax.set_ylabel(f"{label} [{unit}]" if unit else label, fontsize="small")
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.suptitle(title, y=0.985, fontsize="medium")
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=min(8, len(labels)), fontsize="small",
                   bbox_to_anchor=(0.5, 0.93), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.84 if handles else 0.93))
    return save(fig, path)


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return float("nan")
    return float(spearmanr(x[ok], y[ok]).statistic)


def _value_text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_report(out_dir: Path, plan: SweepPlan) -> Path:
    """Write ``out_dir/report.md`` and ``out_dir/figures/*.png`` from ``out_dir/sweep.parquet``.

    Returns
    -------
    Path
        The report.
    """
    out_dir = Path(out_dir)
    keys = [k.name for k in plan.design.keys]
    metric_columns = [m for m, _, _ in REPORT_METRICS] + ["constraint.violations"]
    data = read_columns(out_dir, ["scenario", "controller", "sample", "status", "error", *keys, *metric_columns])
    n = len(data.get("scenario", []))
    statuses = defaultdict(int)
    for s in data.get("status", []):
        statuses[s] += 1
    lines = ["# Sweep report", ""]
    lines += [f"{n} runs: " + ", ".join(f"{c} {s}" for s, c in sorted(statuses.items())) + ". "
              f"{len(plan.design)} design points × {len(plan.sources)} scenario(s) × {len(plan.controllers)} "
              f"controller(s); stop time {plan.stop_time if plan.stop_time is not None else 'scenario duration'} s, "
              f"step {plan.step_size:g} s. Statistics use the `ok` runs only.", ""]
    if keys:
        lines += ["Varied keys: " + ", ".join(f"`{k}`" for k in keys) + ".", ""]
    failures = [i for i in range(n) if data["status"][i] != "ok"]
    if failures:
        lines += ["## Runs that did not complete", ""]
        rows = [[data["scenario"][i], data["controller"][i], str(data["sample"][i]), data["status"][i],
                 (data["error"][i] or "").replace("|", "/")] for i in failures[:_MAX_FAILURES]]
        lines += _table(["scenario", "controller", "sample", "status", "error"], rows)
        if len(failures) > _MAX_FAILURES:
            lines += [f"... and {len(failures) - _MAX_FAILURES} more (see `sweep.parquet`).", ""]
    figures = out_dir / "figures"
    for source in plan.sources:
        scenario = source.name
        idx = [i for i in range(n) if data["scenario"][i] == scenario and data["status"][i] == "ok"]
        if not idx:
            continue
        lines += [f"## {scenario}", ""]
        controllers = [c for c in plan.controllers if any(data["controller"][i] == c for i in idx)]
        rows_of = {c: [i for i in idx if data["controller"][i] == c] for c in controllers}
        values = {c: {m: _finite([data[m][i] for i in rows_of[c]]) for m in metric_columns if m in data}
                  for c in controllers}
        name = slug(scenario)
        dist = _box_figure(values, [m for m, _, _ in REPORT_METRICS], f"{scenario}: distribution per controller",
                           None, figures / f"{name}-distribution.png")
        lines += ["### Distribution per controller", ""]
        if dist:
            lines += [f"![distribution]({dist.relative_to(out_dir).as_posix()})", ""]
        header = ["controller"] + [f"{_LABEL[m][0]} [{_LABEL[m][1]}]" for m, _, _ in REPORT_METRICS if m in data]
        rows = []
        for c in controllers:
            cells = [md_label(c)]
            for m, _, _ in REPORT_METRICS:
                if m in data:
                    x = values[c][m]
                    cells.append(f"{fmt(np.median(x))} [{fmt(np.percentile(x, 5))}, {fmt(np.percentile(x, 95))}]"
                                 if len(x) else "—")
            rows.append(cells)
        lines += ["Median [5th, 95th percentile] over the samples.", ""] + _table(header, rows)
        lines += _improvement_section(data, rows_of, controllers, scenario, out_dir,
                                      figures / f"{name}-improvement.png")
        if keys:
            lines += _sensitivity_section(data, rows_of, controllers, keys, scenario, out_dir, figures, name)
        lines += _worst_section(data, rows_of, controllers, keys)
    path = out_dir / "report.md"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def _improvement_section(data: Mapping[str, list], rows_of: Mapping[str, list[int]], controllers: Sequence[str],
                         scenario: str, out_dir: Path, path: Path) -> list[str]:
    lines = ["### Improvement over passive on the same samples", ""]
    if "passive" not in rows_of:
        return lines + ["No passive runs in this sweep (add `--controller passive` to compare).", ""]
    metrics = [m for m, _, _ in REPORT_METRICS if m in data]
    passive = {data["sample"][i]: i for i in rows_of["passive"]}
    gains: dict[str, dict[str, np.ndarray]] = {}
    for c in controllers:
        if c == "passive":
            continue
        gains[c] = {}
        for m in metrics:
            g = [improvement_percent(data[m][passive[data["sample"][i]]], data[m][i])
                 for i in rows_of[c] if data["sample"][i] in passive]
            gains[c][m] = _finite(g)
    if not gains:
        return lines + ["Only the passive car in this sweep.", ""]
    fig = _box_figure(gains, metrics, f"{scenario}: improvement over passive, same samples (positive = better)",
                      "improvement (%)", path, zero_line=True)
    if fig:
        lines += [f"![improvement]({fig.relative_to(out_dir).as_posix()})", ""]
    header = ["controller"] + [_LABEL[m][0] for m in metrics]
    rows = [[md_label(c)] + [f"{fmt(np.median(g[m]), 3)} % (worst {fmt(np.min(g[m]), 3)} %)" if len(g[m]) else "—"
                             for m in metrics] for c, g in gains.items()]
    return lines + ["Median improvement (worst sample), percent of the passive value.", ""] + _table(header, rows)


def _sensitivity_section(data: Mapping[str, list], rows_of: Mapping[str, list[int]], controllers: Sequence[str],
                         keys: Sequence[str], scenario: str, out_dir: Path, figures: Path, name: str) -> list[str]:
    lines = ["### Sensitivity to the varied keys", ""]
    metrics = [m for m in KEY_METRICS if m in data]
    for key in keys:
        points = {}
        for c in controllers:
            x = np.array([float(data[key][i]) for i in rows_of[c]], dtype=float)
            points[c] = {m: (x, np.array([np.nan if data[m][i] is None else float(data[m][i]) for i in rows_of[c]]))
                         for m in metrics}
        fig = _scatter_figure(points, key, metrics, f"{scenario}: metrics against {key}",
                              figures / f"{name}-sensitivity-{slug(key)}.png")
        lines += [f"![sensitivity to {key}]({fig.relative_to(out_dir).as_posix()})", ""]
    header = ["metric", "controller"] + [f"ρ `{k}`" for k in keys]
    rows = []
    for m in metrics:
        for c in controllers:
            y = np.array([np.nan if data[m][i] is None else float(data[m][i]) for i in rows_of[c]], dtype=float)
            cells = []
            for k in keys:
                rho = _spearman(np.array([float(data[k][i]) for i in rows_of[c]], dtype=float), y)
                cells.append("" if math.isnan(rho) else f"{rho:+.2f}")
            rows.append([_LABEL[m][0], md_label(c)] + cells)
    return lines + ["Spearman rank correlation of each metric with each key, over the controller's samples.", ""] \
        + _table(header, rows)


def _worst_section(data: Mapping[str, list], rows_of: Mapping[str, list[int]], controllers: Sequence[str],
                   keys: Sequence[str]) -> list[str]:
    lines = ["### Worst case of each controller", ""]
    header = ["controller", "metric", "worst value", "sample"] + [f"`{k}`" for k in keys]
    rows = []
    for c in controllers:
        for m in KEY_METRICS:
            if m not in data:
                continue
            candidates = [(float(data[m][i]), i) for i in rows_of[c] if data[m][i] is not None
                          and math.isfinite(float(data[m][i]))]
            if not candidates:
                continue
            value, i = max(candidates)
            label, unit = _LABEL[m]
            rows.append([md_label(c), label, f"{fmt(value)} {unit}", str(data["sample"][i])]
                        + [_value_text(data[k][i]) for k in keys])
    note = "The sample with the largest value of each key metric (larger is worse)."
    return lines + [note, ""] + _table(header, rows)
