"""Shared pieces of the report: layout constants, the controllers' colours and labels, small lookup and
formatting helpers, figure helpers.  Every module of :mod:`cosim.study.report` uses them openly.

Plots use the non-interactive ``Agg`` backend, one colour per controller throughout (:func:`controller_colour`,
from the controller catalogue), figures of 8 x 6 inches at 100 dpi, and at most :data:`MAX_PLOT_POINTS` points
per line (min/max decimation, so peaks survive). Columns missing from a result are skipped, never an error.
"""
from __future__ import annotations

import math
import os
import re
import zlib
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend first)

from controllers.catalogue import CONTROLLERS  # noqa: E402
from cosim.study import thesis_reference as ref  # noqa: E402
from cosim.study.record import RunRecord  # noqa: E402

# --- layout constants --------------------------------------------------------------------------------
MAX_PLOT_POINTS = 5000
"""At most this many points per plotted line (min/max decimation above it)."""
FIGSIZE = (8.0, 6.0)
DPI = 100
SPECTRUM_BAND_HZ = (0.1, 20.0)
"""Frequency band of the spectrum plots (thesis figures 6.5, 6.12, ...)."""

CORNERS = ("fl", "fr", "rl", "rr")
CORNER_LABELS = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}
CORNER_COLOURS = {"fl": "tab:blue", "fr": "tab:orange", "rl": "tab:green", "rr": "tab:purple"}
AXLE_COLOURS = {"front": "tab:red", "rear": "tab:brown"}

#: colours of names the catalogue does not know (stable hash of the name)
_FALLBACK_COLOURS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")

SCENARIO_ORDER = tuple(ref.SCENARIO_NAMES)

DEG = 180.0 / math.pi

# (metric key, label, unit) -- the keys of metrics["rms"] / metrics["iso2631"]
RMS_METRICS: tuple[tuple[str, str, str], ...] = (
    ("roll_deg", "Roll angle", "deg"),
    ("roll_rate_deg_s", "Roll rate", "deg/s"),
    ("pitch_deg", "Pitch angle", "deg"),
    ("pitch_rate_deg_s", "Pitch rate", "deg/s"),
    ("heave_acc_m_s2", "Heave acceleration", "m/s²"),
)
ISO_METRICS: tuple[tuple[str, str, str], ...] = (
    ("vertical_acc_wk_m_s2", "Vertical acc. (W_k)", "m/s²"),
    ("roll_acc_we_rad_s2", "Roll acc. (W_e)", "rad/s²"),
    ("pitch_acc_we_rad_s2", "Pitch acc. (W_e)", "rad/s²"),
)

# (column, title, unit, scale from SI) for the body-motion time plots
BODY_PANELS: tuple[tuple[str, str, str, float], ...] = (
    ("roll", "Roll angle", "deg", DEG),
    ("roll_rate", "Roll rate", "deg/s", DEG),
    ("pitch", "Pitch angle", "deg", DEG),
    ("pitch_rate", "Pitch rate", "deg/s", DEG),
    ("heave_acc", "Heave acceleration", "m/s²", 1.0),
    ("roll_acc", "Roll acceleration", "rad/s²", 1.0),
)


def controller_colour(controller: str) -> str:
    """The colour used for ``controller`` in every figure (fixed for known names, stable hash otherwise)."""
    if controller in CONTROLLERS:
        return CONTROLLERS[controller].colour
    return _FALLBACK_COLOURS[zlib.crc32(controller.encode()) % len(_FALLBACK_COLOURS)]


def as_float(v: Any) -> float:
    if v is None or isinstance(v, bool):
        return float("nan")
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def get(d: Any, *keys: str, default: Any = None) -> Any:
    for k in keys:
        if not isinstance(d, Mapping) or k not in d:
            return default
        d = d[k]
    return d


def time_column(result: Any) -> np.ndarray:
    names = getattr(getattr(result, "dtype", None), "names", None)
    if not names or len(result) == 0:
        return np.zeros(0)
    return np.asarray(result["time" if "time" in names else names[0]], dtype=float).ravel()


def column(run: RunRecord, name: str) -> np.ndarray | None:
    if name not in run.columns or name == "time":
        return None
    y = np.asarray(run.result[name], dtype=float).ravel()
    return y if y.size else None


def nonzero(y: np.ndarray | None) -> bool:
    return y is not None and bool(np.any(np.nan_to_num(y) != 0.0))


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation to at most ~``max_points`` points, keeping each bucket's extremes in time order."""
    n = min(t.size, y.size)
    t, y = t[:n], y[:n]
    if n <= max_points:
        return t, y
    k = int(math.ceil(2.0 * n / max_points))
    m = n // k
    yb = y[: m * k].reshape(m, k)
    imin = np.argmin(np.where(np.isnan(yb), np.inf, yb), axis=1)
    imax = np.argmax(np.where(np.isnan(yb), -np.inf, yb), axis=1)
    base = np.arange(m) * k
    idx = np.concatenate([base + np.minimum(imin, imax), base + np.maximum(imin, imax), [n - 1]])
    idx = np.unique(idx)
    return t[idx], y[idx]


def slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", s).strip("_") or "run"


def plot_label(controller: str, partial: bool = False) -> str:
    """The controller's label in figures (the catalogue's label, else its name)."""
    entry = CONTROLLERS.get(controller)
    return (entry.label if entry else controller) + (" (partial)" if partial else "")


def md_label(controller: str, partial: bool = False) -> str:
    """The controller's label in Markdown tables: label and CLI name."""
    entry = CONTROLLERS.get(controller)
    s = f"{entry.label} (`{controller}`)" if entry else f"`{controller}`"
    return s + (" **PARTIAL**" if partial else "")


def scenario_title(scenario: str) -> str:
    name = ref.SCENARIO_NAMES.get(scenario)
    sec = ref.SCENARIO_SECTIONS.get(scenario)
    return f"{scenario} — {name} (thesis §{sec})" if name else scenario


def fig_ref(scenario: str, kind: str) -> str:
    nums = ref.FIGURES.get(scenario, {}).get(kind)
    if not nums:
        return ""
    return " (cf. thesis Fig. " + ", ".join(nums) + ")"


def save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def new_fig(nrows: int = 1, ncols: int = 1, *, sharex: bool = True) -> tuple[Any, np.ndarray]:
    # fixed margins instead of constrained layout: the layout pass doubled the drawing time
    fig, axes = plt.subplots(nrows, ncols, figsize=FIGSIZE, sharex=sharex, squeeze=False)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.09, top=0.89 if nrows > 1 else 0.9,
                        hspace=0.25 + 0.1 * nrows, wspace=0.38)
    return fig, axes


def finish_axes(ax: Any, ylabel: str, *, xlabel: str | None = None, legend: bool = True) -> None:
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.grid(True, alpha=0.3)
    handles = ax.get_legend_handles_labels()[0] if legend else []
    if handles:
        ax.legend(fontsize="small", loc="best", ncol=2 if len(handles) > 5 else 1)


def line(ax: Any, t: np.ndarray, y: np.ndarray, scale: float = 1.0, **kw: Any) -> None:
    td, yd = decimate(t, y)
    ax.plot(td, yd * scale, linewidth=1.2, **kw)


def fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "—"
    x = as_float(v)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def fmt_pct(v: Any) -> str:
    if v is None:
        return "—"
    x = as_float(v)
    return f"{x:.2f}" if math.isfinite(x) else fmt(x)


def md_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    def esc(s: str) -> str:
        return str(s).replace("|", "\\|").replace("\n", " ")
    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return lines + [""]


def rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(base).resolve())).as_posix()


def status(run: RunRecord) -> str:
    return "**PARTIAL — stopped early**" if run.partial else "complete"


def order_controllers(names: Iterable[str]) -> list[str]:
    """Catalogue order (the thesis's controllers first), then names the catalogue does not know."""
    names = list(dict.fromkeys(names))
    return [c for c in CONTROLLERS if c in names] + [c for c in names if c not in CONTROLLERS]


def group_runs(runs: Iterable[RunRecord]) -> dict[str, dict[str, RunRecord]]:
    """scenario -> controller -> run, thesis order first; a later duplicate replaces an earlier one."""
    by: dict[str, dict[str, RunRecord]] = {}
    for r in runs:
        by.setdefault(r.scenario, {})[r.controller] = r
    scen = [s for s in SCENARIO_ORDER if s in by] + [s for s in by if s not in SCENARIO_ORDER]
    return {s: {c: by[s][c] for c in order_controllers(by[s])} for s in scen}


def metric(run: RunRecord, group: str, key: str) -> float | None:
    v = get(run.metrics, group, key)
    return None if v is None else as_float(v)


def partial_banner(runs: Iterable[RunRecord]) -> list[str]:
    partial = [r for r in runs if r.partial]
    if not partial:
        return []
    items = ", ".join(
        f"{r.scenario} / `{r.controller}` (to {fmt(r.simulated_time_s)} s of {fmt(get(r.metrics, 'stop_time_s'))} s)"
        for r in partial)
    return [f"> **PARTIAL — stopped early:** {items}. Their metrics cover only the simulated part; "
            "improvements involving them compare records of different length.", ""]


def figure_lines(figs: Sequence[tuple[Path, str]], base: Path) -> list[str]:
    lines: list[str] = []
    for p, cap in figs:
        lines += [f"![{cap}]({rel(p, base)})", "", f"*{cap}*", ""]
    return lines
