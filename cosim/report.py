"""Figures and Markdown reports of co-simulation runs, laid out like the thesis's chapter 6.

Input is one :class:`RunRecord` per (scenario, controller): the recorded result (numpy structured array, first
field ``time`` then the names of :mod:`plant.signals`) and the metrics dict of the metrics stage. Nothing here
re-computes metrics except the improvement vs passive, ``(passive - controlled) / passive * 100``
(:func:`improvement_pct`), and the amplitude spectra that are only plotted.

Public API
----------
* :class:`RunRecord`
* :func:`improvement_pct`, :func:`amplitude_spectrum`
* :func:`plot_run`, :func:`plot_comparison`
* :func:`write_run_report`, :func:`write_comparison_report`, :func:`comparison_json`

Plots use the non-interactive ``Agg`` backend, one colour per controller throughout (:func:`controller_colour`),
figures of 8 x 6 inches at 100 dpi, and at most :data:`MAX_PLOT_POINTS` points per line (min/max decimation,
so peaks survive). Columns missing from a result are skipped, never an error.
"""
from __future__ import annotations

import math
import os
import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend first)

from cosim import thesis_reference as ref  # noqa: E402
from cosim.metrics import improvement_percent  # noqa: E402

__all__ = [
    "RunRecord",
    "improvement_pct",
    "amplitude_spectrum",
    "controller_colour",
    "plot_run",
    "plot_comparison",
    "write_run_report",
    "write_comparison_report",
    "comparison_json",
    "MAX_PLOT_POINTS",
]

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

CONTROLLER_COLOURS: dict[str, str] = {
    "passive": "black",
    "hinf-ca": "tab:blue",
    "lpv-hinf": "tab:red",
    "lqr-ca": "tab:green",
    "lqr": "tab:green",
    "skyhook": "tab:orange",
}
_FALLBACK_COLOURS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")

CONTROLLER_ORDER = ("passive", "hinf-ca", "lpv-hinf")
SCENARIO_ORDER = tuple(ref.SCENARIO_NAMES)

_DEG = 180.0 / math.pi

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
_BODY_PANELS: tuple[tuple[str, str, str, float], ...] = (
    ("roll", "Roll angle", "deg", _DEG),
    ("roll_rate", "Roll rate", "deg/s", _DEG),
    ("pitch", "Pitch angle", "deg", _DEG),
    ("pitch_rate", "Pitch rate", "deg/s", _DEG),
    ("heave_acc", "Heave acceleration", "m/s²", 1.0),
    ("roll_acc", "Roll acceleration", "rad/s²", 1.0),
)


# --- the input record --------------------------------------------------------------------------------
@dataclass
class RunRecord:
    """One finished (or partial) co-simulation run.

    Attributes
    ----------
    scenario : str
        Scenario name, e.g. ``"two-bumps"``.
    controller : str
        Controller name as on the CLI, e.g. ``"passive"``, ``"hinf-ca"``, ``"lpv-hinf"``.
    result : numpy.ndarray
        Structured array; first field ``time`` [s], further fields named as in :mod:`plant.signals` (SI units).
        Any subset of the signals may be present.
    metrics : dict
        The metrics dict (``rms``, ``iso2631``, ``constraint``, ``run`` sub-dicts, ...). Missing keys are shown
        as "—".
    """

    scenario: str
    controller: str
    result: np.ndarray
    metrics: dict = field(default_factory=dict)

    @property
    def partial(self) -> bool:
        """True when the metrics say the run stopped before its stop time."""
        return bool(_get(self.metrics, "run", "partial", default=False))

    @property
    def columns(self) -> tuple[str, ...]:
        """Field names of :attr:`result` (empty if it is not a structured array)."""
        names = getattr(getattr(self.result, "dtype", None), "names", None)
        return tuple(names or ())

    @property
    def simulated_time_s(self) -> float:
        """Last recorded time [s], NaN for an empty result."""
        t = _time(self.result)
        return float(t[-1]) if t.size else float("nan")


# --- small numeric helpers ---------------------------------------------------------------------------
def improvement_pct(passive: float | None, controlled: float | None) -> float:
    """Improvement of a controlled run over the passive one, in percent.

    ``(passive - controlled) / passive * 100``, as in thesis tables 6.3, 6.7, 6.11, 6.14: positive is better
    (smaller RMS) than passive.

    Parameters
    ----------
    passive, controlled : float or None
        The same metric for the passive and the controlled run.

    Returns
    -------
    float
        The improvement, or NaN when either value is missing or non-finite or ``passive`` is (numerically)
        zero — see :func:`cosim.metrics.improvement_percent`, which this delegates to.
    """
    return improvement_percent(_as_float(passive), _as_float(controlled))


def amplitude_spectrum(x: np.ndarray, fs: float, *, window: str = "boxcar") -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of a sampled signal.

    The mean is removed, the signal optionally multiplied by a window, and the FFT scaled so that a sinusoid
    ``A sin(2 pi f0 t)`` lying on a frequency bin reads ``A`` at ``f0``: ``|X_k| * 2 / sum(w)`` for
    ``0 < f_k < fs/2`` (the DC and Nyquist bins are not doubled). The default is the plain FFT (rectangular
    window), which suits the thesis's transient test cases (signals at rest at both ends) and leaves events near
    the start of the record unattenuated; ``window="hann"`` reduces leakage for steady oscillations.
    Non-finite samples are replaced by the mean of the finite ones (i.e. by zero after mean removal).

    Parameters
    ----------
    x : array_like
        Uniformly sampled signal.
    fs : float
        Sampling frequency [Hz].
    window : {"boxcar", "hann"}
        Window applied before the FFT.

    Returns
    -------
    f : numpy.ndarray
        Frequencies [Hz], ``0 .. fs/2`` in steps of ``fs / len(x)``.
    amplitude : numpy.ndarray
        Amplitude in the unit of ``x``.
    """
    x = np.asarray(x, dtype=float).ravel()
    n = x.size
    if n < 2 or not (math.isfinite(fs) and fs > 0):
        return np.zeros(0), np.zeros(0)
    finite = np.isfinite(x)
    mean = float(x[finite].mean()) if finite.any() else 0.0
    x = np.where(finite, x, mean) - mean
    if window == "hann":
        w = np.hanning(n)
    elif window in ("boxcar", "rect", "none", None):
        w = np.ones(n)
    else:
        raise ValueError(f"amplitude_spectrum: unknown window {window!r} (use 'boxcar' or 'hann')")
    amp = np.abs(np.fft.rfft(x * w)) * (2.0 / w.sum())
    amp[0] /= 2.0
    if n % 2 == 0:
        amp[-1] /= 2.0
    return np.fft.rfftfreq(n, d=1.0 / fs), amp


def controller_colour(controller: str) -> str:
    """The colour used for ``controller`` in every figure (fixed for known names, stable hash otherwise)."""
    if controller in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[controller]
    return _FALLBACK_COLOURS[zlib.crc32(controller.encode()) % len(_FALLBACK_COLOURS)]


def _as_float(v: Any) -> float:
    if v is None or isinstance(v, bool):
        return float("nan")
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _get(d: Any, *keys: str, default: Any = None) -> Any:
    for k in keys:
        if not isinstance(d, Mapping) or k not in d:
            return default
        d = d[k]
    return d


def _time(result: Any) -> np.ndarray:
    names = getattr(getattr(result, "dtype", None), "names", None)
    if not names or len(result) == 0:
        return np.zeros(0)
    return np.asarray(result["time" if "time" in names else names[0]], dtype=float).ravel()


def _col(run: RunRecord, name: str) -> np.ndarray | None:
    if name not in run.columns or name == "time":
        return None
    y = np.asarray(run.result[name], dtype=float).ravel()
    return y if y.size else None


def _nonzero(y: np.ndarray | None) -> bool:
    return y is not None and bool(np.any(np.nan_to_num(y) != 0.0))


def _decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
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


def _sample_rate(t: np.ndarray) -> float:
    if t.size < 2:
        return float("nan")
    dt = float(np.median(np.diff(t)))
    return 1.0 / dt if dt > 0 else float("nan")


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", s).strip("_") or "run"


def _plot_label(controller: str, partial: bool = False) -> str:
    name = ref.CONTROLLER_NAMES.get(controller, controller)
    return name + (" (partial)" if partial else "")


def _md_label(controller: str, partial: bool = False) -> str:
    name = ref.CONTROLLER_NAMES.get(controller)
    s = f"{name} (`{controller}`)" if name else f"`{controller}`"
    return s + (" **PARTIAL**" if partial else "")


def _scenario_title(scenario: str) -> str:
    name = ref.SCENARIO_NAMES.get(scenario)
    sec = ref.SCENARIO_SECTIONS.get(scenario)
    return f"{scenario} — {name} (thesis §{sec})" if name else scenario


def _fig_ref(scenario: str, kind: str) -> str:
    nums = ref.FIGURES.get(scenario, {}).get(kind)
    if not nums:
        return ""
    return " (cf. thesis Fig. " + ", ".join(nums) + ")"


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _new_fig(nrows: int = 1, ncols: int = 1, *, sharex: bool = True) -> tuple[Any, np.ndarray]:
    # fixed margins instead of constrained layout: the layout pass doubled the drawing time
    fig, axes = plt.subplots(nrows, ncols, figsize=FIGSIZE, sharex=sharex, squeeze=False)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.09, top=0.89 if nrows > 1 else 0.9,
                        hspace=0.25 + 0.1 * nrows, wspace=0.38)
    return fig, axes


def _finish_axes(ax: Any, ylabel: str, *, xlabel: str | None = None, legend: bool = True) -> None:
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.grid(True, alpha=0.3)
    handles = ax.get_legend_handles_labels()[0] if legend else []
    if handles:
        ax.legend(fontsize="small", loc="best", ncol=2 if len(handles) > 5 else 1)


def _line(ax: Any, t: np.ndarray, y: np.ndarray, scale: float = 1.0, **kw: Any) -> None:
    td, yd = _decimate(t, y)
    ax.plot(td, yd * scale, linewidth=1.2, **kw)


# --- single-run figures ------------------------------------------------------------------------------
def _plot_body(run: RunRecord, path: Path, title: str) -> Path | None:
    t = _time(run.result)
    panels = [(p, _col(run, p[0])) for p in _BODY_PANELS]
    panels = [(p, y) for p, y in panels if y is not None]
    if not panels or t.size == 0:
        return None
    ncols = 1 if len(panels) <= 2 else 2
    nrows = int(math.ceil(len(panels) / ncols))
    fig, axes = _new_fig(nrows, ncols)
    colour = controller_colour(run.controller)
    for ax, ((_, label, unit, scale), y) in zip(axes.flat, panels):
        _line(ax, t, y, scale, color=colour)
        ax.set_title(label, fontsize="medium")
        _finish_axes(ax, f"[{unit}]", legend=False)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel("Time [s]")
    if ncols == 2 and len(panels) % 2:
        axes[-2, 1].set_xlabel("Time [s]")
        axes[-2, 1].xaxis.set_tick_params(labelbottom=True)
    fig.suptitle(title)
    return _save(fig, path)


def _plot_forces(run: RunRecord, path: Path, title: str) -> Path | None:
    """Damper forces per corner and ARB forces (actual solid, commanded dashed)."""
    t = _time(run.result)
    damper = {c: _col(run, f"damper_f_{c}") for c in CORNERS}
    damper = {c: y for c, y in damper.items() if y is not None}
    arb = {a: (_col(run, f"arb_f_{a}"), _col(run, f"arb_cmd_{a}")) for a in ("front", "rear")}
    arb = {a: v for a, v in arb.items() if v[0] is not None or v[1] is not None}
    panels = [p for p in ("damper", "arb") if (damper if p == "damper" else arb)]
    if not panels or t.size == 0:
        return None
    fig, axes = _new_fig(len(panels), 1)
    for ax, p in zip(axes[:, 0], panels):
        if p == "damper":
            for c, y in damper.items():
                _line(ax, t, y, 1e-3, color=CORNER_COLOURS[c], label=CORNER_LABELS[c])
            ax.set_title("Damper forces", fontsize="medium")
        else:
            for a, (actual, cmd) in arb.items():
                if actual is not None:
                    _line(ax, t, actual, 1e-3, color=AXLE_COLOURS[a], label=f"{a} ARB")
                if cmd is not None:
                    _line(ax, t, cmd, 1e-3, color=AXLE_COLOURS[a], linestyle="--", alpha=0.8,
                          label=f"{a} ARB commanded")
            ax.set_title("Anti-roll bar forces", fontsize="medium")
        _finish_axes(ax, "Force [kN]")
    axes[-1, 0].set_xlabel("Time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def _plot_dampers(run: RunRecord, path: Path, title: str) -> Path | None:
    """Damper coefficients per corner (actual solid, commanded dashed) with the c_min / c_max limits."""
    t = _time(run.result)
    actual = {c: _col(run, f"damper_c_{c}") for c in CORNERS}
    cmd = {c: _col(run, f"c_cmd_{c}") for c in CORNERS}
    if t.size == 0 or all(v is None for v in list(actual.values()) + list(cmd.values())):
        return None
    fig, axes = _new_fig(1, 1)
    ax = axes[0, 0]
    for c in CORNERS:
        if actual[c] is not None:
            _line(ax, t, actual[c], 1e-3, color=CORNER_COLOURS[c], label=CORNER_LABELS[c])
        if cmd[c] is not None:
            _line(ax, t, cmd[c], 1e-3, color=CORNER_COLOURS[c], linestyle="--", alpha=0.7,
                  label=f"{CORNER_LABELS[c]} commanded")
    for key, name, style in (("damper_c_min", "c_min", ":"), ("damper_c_max", "c_max", "-.")):
        v = _as_float(_get(run.metrics, "constraint", key))
        if math.isfinite(v):
            ax.axhline(v * 1e-3, color="grey", linestyle=style, linewidth=1.5, label=name)
    _finish_axes(ax, "Damping coefficient [kN·s/m]", xlabel="Time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def _plot_road(run: RunRecord, path: Path, title: str) -> Path | None:
    """Road heights per corner [mm], a_x / a_y [m/s²], steer [deg]; all-zero signals are left out."""
    t = _time(run.result)
    road = {c: _col(run, f"road_z_{c}") for c in CORNERS}
    road = {c: y for c, y in road.items() if _nonzero(y)}
    acc = {n: _col(run, n) for n in ("a_x", "a_y")}
    acc = {n: y for n, y in acc.items() if _nonzero(y)}
    steer = _col(run, "steer")
    panels = [p for p, ok in (("road", road), ("acc", acc), ("steer", _nonzero(steer))) if ok]
    if not panels or t.size == 0:
        return None
    fig, axes = _new_fig(len(panels), 1)
    for ax, p in zip(axes[:, 0], panels):
        if p == "road":
            for c, y in road.items():
                _line(ax, t, y, 1e3, color=CORNER_COLOURS[c], label=CORNER_LABELS[c])
            ax.set_title("Road height under each wheel", fontsize="medium")
            _finish_axes(ax, "Height [mm]")
        elif p == "acc":
            for n, y in acc.items():
                _line(ax, t, y, color="tab:blue" if n == "a_y" else "tab:green",
                      label="lateral a_y" if n == "a_y" else "longitudinal a_x")
            ax.set_title("Manoeuvre accelerations", fontsize="medium")
            _finish_axes(ax, "Acceleration [m/s²]")
        else:
            _line(ax, t, steer, _DEG, color="tab:gray", label="steer")
            ax.set_title("Steering angle", fontsize="medium")
            _finish_axes(ax, "Angle [deg]", legend=False)
    axes[-1, 0].set_xlabel("Time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def _run_figures(run: RunRecord, out_dir: Path) -> list[tuple[Path, str]]:
    out_dir = Path(out_dir)
    stem = f"{_slug(run.scenario)}_{_slug(run.controller)}"
    head = f"{run.scenario} — {_plot_label(run.controller, run.partial)}"
    made: list[tuple[Path, str]] = []
    for suffix, fn, caption in (
        ("body", _plot_body, "Body motion"),
        ("forces", _plot_forces, "Actuator forces"),
        ("dampers", _plot_dampers, "Damping coefficients"),
        ("road", _plot_road, "Road and manoeuvre inputs"),
    ):
        p = fn(run, out_dir / f"{stem}_{suffix}.png", f"{caption}: {head}")
        if p is not None:
            made.append((p, caption))
    from cosim import report_handling  # imports this module: loaded on first use

    made += report_handling.handling_figures({run.controller: run}, run.scenario, out_dir, stem=stem)
    return made


def plot_run(run: RunRecord, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the PNG figures of one run.

    Figures (each only if its columns exist): body motion (roll [deg], roll rate [deg/s], pitch [deg],
    pitch rate [deg/s], heave and roll acceleration), actuator forces (damper forces per corner, ARB forces with
    the commanded ARB forces dashed), damping coefficients (actual and commanded, with the ``c_min`` / ``c_max``
    lines from ``metrics["constraint"]``) and road / manoeuvre inputs.

    Parameters
    ----------
    run : RunRecord
        The run to plot.
    out_dir : path-like
        Directory for the PNGs (created); files are named ``<scenario>_<controller>_<kind>.png``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    return [p for p, _ in _run_figures(run, Path(out_dir))]


# --- comparison figures ------------------------------------------------------------------------------
def _order_controllers(names: Iterable[str]) -> list[str]:
    names = list(dict.fromkeys(names))
    known = [c for c in CONTROLLER_ORDER if c in names]
    return known + [c for c in names if c not in CONTROLLER_ORDER]


def _group(runs: Iterable[RunRecord]) -> dict[str, dict[str, RunRecord]]:
    """scenario -> controller -> run, thesis order first; a later duplicate replaces an earlier one."""
    by: dict[str, dict[str, RunRecord]] = {}
    for r in runs:
        by.setdefault(r.scenario, {})[r.controller] = r
    scen = [s for s in SCENARIO_ORDER if s in by] + [s for s in by if s not in SCENARIO_ORDER]
    return {s: {c: by[s][c] for c in _order_controllers(by[s])} for s in scen}


def _signal(run: RunRecord, name: str) -> tuple[np.ndarray | None, str]:
    """A column, or for an acceleration the time derivative of its rate when only that is recorded."""
    y = _col(run, name)
    if y is not None:
        return y, ""
    rate = {"roll_acc": "roll_rate", "heave_acc": "heave_rate", "pitch_acc": "pitch_rate"}.get(name)
    r = _col(run, rate) if rate else None
    t = _time(run.result)
    if r is None or t.size < 3:
        return None, ""
    return np.gradient(r, t), f" (d/dt {rate})"


def _comparison_figures(runs: Sequence[RunRecord], out_dir: Path) -> list[tuple[Path, str]]:
    groups = _group(runs)
    if len(groups) > 1:
        raise ValueError(f"plot_comparison: runs of one scenario expected, got {', '.join(groups)}")
    if not groups:
        return []
    scenario, by_ctrl = next(iter(groups.items()))
    out_dir = Path(out_dir)
    stem = _slug(scenario)
    made: list[tuple[Path, str]] = []

    # thesis figs 6.1/6.2, 6.6-6.9, 6.15-6.18, 6.26-6.29: one quantity per figure, controllers overlaid
    for col, label, unit, scale in _BODY_PANELS[:4]:
        have = [(c, r, _col(r, col)) for c, r in by_ctrl.items()]
        have = [(c, r, y) for c, r, y in have if y is not None]
        if not have:
            continue
        fig, axes = _new_fig()
        ax = axes[0, 0]
        for c, r, y in have:
            _line(ax, _time(r.result), y, scale, color=controller_colour(c), label=_plot_label(c, r.partial))
        cap = f"{label} — {scenario}{_fig_ref(scenario, col)}"
        ax.set_title(cap)
        _finish_axes(ax, f"{label} [{unit}]", xlabel="Time [s]")
        made.append((_save(fig, out_dir / f"{stem}_{col}.png"), cap))

    # thesis figs 6.3/6.4, 6.10/6.11, 6.19/6.20, 6.30: forces by each controller
    for c, r in by_ctrl.items():
        cap = f"Forces by {_plot_label(c, r.partial)} — {scenario}{_fig_ref(scenario, 'forces_' + c)}"
        p = _plot_forces(r, out_dir / f"{stem}_forces_{_slug(c)}.png", cap)
        if p is not None:
            made.append((p, cap))

    # thesis figs 6.5, 6.12/6.13, 6.21/6.22, 6.31/6.32: amplitude spectra, log axes, 0.1-20 Hz
    f_lo, f_hi = SPECTRUM_BAND_HZ
    for col, label, unit, kind in (
        ("roll_acc", "Roll acceleration", "rad/s²", "spectrum_roll_acc"),
        ("heave_acc", "Vertical acceleration", "m/s²", "spectrum_heave_acc"),
    ):
        fig, axes = _new_fig()
        ax = axes[0, 0]
        plotted = False
        for c, r in by_ctrl.items():
            y, how = _signal(r, col)
            if y is None:
                continue
            f, a = amplitude_spectrum(y, _sample_rate(_time(r.result)))
            keep = (f >= f_lo) & (f <= f_hi) & (a > 0)
            if not keep.any():
                continue
            fd, ad = _decimate(f[keep], a[keep])
            ax.loglog(fd, ad, linewidth=1.2, color=controller_colour(c), label=_plot_label(c, r.partial) + how)
            plotted = True
        if not plotted:
            plt.close(fig)
            continue
        ax.set_xlim(f_lo, f_hi)
        cap = f"Frequency spectrum for {label.lower()} — {scenario}{_fig_ref(scenario, kind)}"
        ax.set_title(cap)
        _finish_axes(ax, f"|{label}| [{unit}]", xlabel="Frequency [Hz]")
        ax.grid(True, which="minor", alpha=0.15)
        made.append((_save(fig, out_dir / f"{stem}_{kind}.png"), cap))

    # thesis figs 6.14, 6.23: the road / manoeuvre (same for every controller: take the first that has it)
    for c, r in by_ctrl.items():
        cap = f"Road and manoeuvre inputs — {scenario}{_fig_ref(scenario, 'road')}"
        p = _plot_road(r, out_dir / f"{stem}_road.png", cap)
        if p is not None:
            made.append((p, cap))
            break
    return made


def plot_comparison(runs_for_one_scenario: Sequence[RunRecord], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the thesis chapter-6 figures of one scenario, all controllers overlaid.

    Figures: roll, roll rate, pitch, pitch rate vs time (``<scenario>_roll.png`` ...); actuator forces per
    controller (``<scenario>_forces_<controller>.png``); amplitude spectra (:func:`amplitude_spectrum`, log
    axes, 0.1-20 Hz) of roll acceleration and vertical (heave) acceleration
    (``<scenario>_spectrum_roll_acc.png``, ``<scenario>_spectrum_heave_acc.png``); the road / manoeuvre inputs
    (``<scenario>_road.png``). Each figure only if some run has its columns.

    Parameters
    ----------
    runs_for_one_scenario : sequence of RunRecord
        Runs of the same scenario, one per controller (a later duplicate controller replaces an earlier one).
    out_dir : path-like
        Directory for the PNGs (created).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        If the runs belong to more than one scenario.
    """
    return [p for p, _ in _comparison_figures(list(runs_for_one_scenario), Path(out_dir))]


# --- numbers for the tables --------------------------------------------------------------------------
def _metric(run: RunRecord, group: str, key: str) -> float | None:
    v = _get(run.metrics, group, key)
    return None if v is None else _as_float(v)


def _improvements(by_ctrl: Mapping[str, RunRecord]) -> dict[str, dict[str, dict[str, float]]] | None:
    """controller -> {"rms": {key: %}, "iso2631": {key: %}} vs the passive run, or None without one."""
    passive = by_ctrl.get("passive")
    if passive is None:
        return None
    out: dict[str, dict[str, dict[str, float]]] = {}
    for c, r in by_ctrl.items():
        if c == "passive":
            continue
        out[c] = {
            group: {k: improvement_pct(_metric(passive, group, k), _metric(r, group, k)) for k, _, _ in keys}
            for group, keys in (("rms", RMS_METRICS), ("iso2631", ISO_METRICS))
        }
    return out


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "—"
    x = _as_float(v)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def _fmt_pct(v: Any) -> str:
    if v is None:
        return "—"
    x = _as_float(v)
    return f"{x:.2f}" if math.isfinite(x) else _fmt(x)


def _md_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    def esc(s: str) -> str:
        return str(s).replace("|", "\\|").replace("\n", " ")
    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(base).resolve())).as_posix()


def _status(run: RunRecord) -> str:
    return "**PARTIAL — stopped early**" if run.partial else "complete"


def _rms_table(by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    header = ["Controller"] + [f"{lab} [{u}]" for _, lab, u in RMS_METRICS]
    rows = [[_md_label(c, r.partial)] + [_fmt(_metric(r, "rms", k)) for k, _, _ in RMS_METRICS]
            for c, r in by_ctrl.items()]
    return _md_table(header, rows)


def _improvement_table(scenario: str, by_ctrl: Mapping[str, RunRecord],
                       imp: Mapping[str, Mapping[str, Mapping[str, float]]]) -> list[str]:
    ctrls = list(imp)
    header = ["Parameter"] + [f"{_md_label(c, by_ctrl[c].partial)} [%] ours / thesis" for c in ctrls]
    rows = []
    for k, lab, _ in RMS_METRICS:
        row = [lab]
        for c in ctrls:
            row.append(f"{_fmt_pct(imp[c]['rms'][k])} / {_fmt_pct(ref.thesis_improvement_pct(scenario, c, k))}")
        rows.append(row)
    return _md_table(header, rows)


def _iso_table(scenario: str, by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    header = ["Controller"] + [f"{lab} [{u}] ours / thesis" for _, lab, u in ISO_METRICS]
    rows = []
    for c, r in by_ctrl.items():
        row = [_md_label(c, r.partial)]
        for k, _, _ in ISO_METRICS:
            row.append(f"{_fmt(_metric(r, 'iso2631', k), 3)} / {_fmt(ref.thesis_iso2631(scenario, c, k), 3)}")
        rows.append(row)
    return _md_table(header, rows)


def _run_info_table(by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    header = ["Controller", "Status", "Simulated / stop time [s]", "Step [s]", "c_min [N·s/m]",
              "c_max [N·s/m]", "Constraint violations", "Wall time [s]", "Real-time factor"]
    rows = []
    for c, r in by_ctrl.items():
        m = r.metrics
        rows.append([
            _md_label(c), _status(r),
            f"{_fmt(r.simulated_time_s)} / {_fmt(_get(m, 'stop_time_s'))}",
            _fmt(_get(m, "step_size_s")),
            _fmt(_get(m, "constraint", "damper_c_min")),
            _fmt(_get(m, "constraint", "damper_c_max")),
            _fmt(_get(m, "constraint", "violations"), 6),
            _fmt(_get(m, "run", "wall_time_s")),
            _fmt(_get(m, "run", "real_time_factor")),
        ])
    return _md_table(header, rows)


def _partial_banner(runs: Iterable[RunRecord]) -> list[str]:
    partial = [r for r in runs if r.partial]
    if not partial:
        return []
    items = ", ".join(
        f"{r.scenario} / `{r.controller}` (to {_fmt(r.simulated_time_s)} s of {_fmt(_get(r.metrics, 'stop_time_s'))} s)"
        for r in partial)
    return [f"> **PARTIAL — stopped early:** {items}. Their metrics cover only the simulated part; "
            "improvements involving them compare records of different length.", ""]


def _figure_lines(figs: Sequence[tuple[Path, str]], base: Path) -> list[str]:
    lines: list[str] = []
    for p, cap in figs:
        lines += [f"![{cap}]({_rel(p, base)})", "", f"*{cap}*", ""]
    return lines


# --- reports -----------------------------------------------------------------------------------------
def write_run_report(run: RunRecord, out_dir: str | os.PathLike[str]) -> Path:
    """Write ``out_dir/report.md`` for one run with its figures in ``out_dir/figures/``.

    Sections: run info (status, times, step, real-time factor), RMS values, ISO 2631 weighted RMS values (with
    the thesis's value where it has one), damper constraint, figures (:func:`plot_run`).

    Parameters
    ----------
    run : RunRecord
        The run.
    out_dir : path-like
        Output directory (created).

    Returns
    -------
    pathlib.Path
        The report file.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figs = _run_figures(run, out_dir / "figures")
    m = run.metrics
    lines = [f"# {run.scenario} — {_md_label(run.controller)}", ""]
    lines += _partial_banner([run])
    lines += ["## Run", ""]
    lines += _md_table(["Item", "Value"], [
        ["Scenario", _scenario_title(run.scenario)],
        ["Controller", _md_label(run.controller)],
        ["Status", _status(run)],
        ["Simulated time [s]", _fmt(run.simulated_time_s)],
        ["Stop time [s]", _fmt(_get(m, "stop_time_s"))],
        ["Step size [s]", _fmt(_get(m, "step_size_s"))],
        ["Wall time [s]", _fmt(_get(m, "run", "wall_time_s"))],
        ["Real-time factor", _fmt(_get(m, "run", "real_time_factor"))],
    ])
    lines += ["## RMS values", ""]
    lines += _md_table(["Metric", "Value"], [[f"{lab} [{u}]", _fmt(_metric(run, "rms", k))]
                                             for k, lab, u in RMS_METRICS])
    lines += ["## ISO 2631-1 frequency-weighted RMS", ""]
    lines += _md_table(["Metric", "Value", "Thesis"], [
        [f"{lab} [{u}]", _fmt(_metric(run, "iso2631", k), 3),
         _fmt(ref.thesis_iso2631(run.scenario, run.controller, k), 3)]
        for k, lab, u in ISO_METRICS])
    lines += ["## Damper constraint", ""]
    lines += _md_table(["Item", "Value"], [
        ["c_min [N·s/m]", _fmt(_get(m, "constraint", "damper_c_min"))],
        ["c_max [N·s/m]", _fmt(_get(m, "constraint", "damper_c_max"))],
        ["Violations", _fmt(_get(m, "constraint", "violations"), 6)],
    ])
    from cosim import report_handling

    lines += report_handling.handling_section({run.scenario: {run.controller: run}})
    lines += ["## Figures", ""]
    lines += _figure_lines(figs, out_dir) if figs else ["No recorded signals to plot.", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _target_cells(scenario: str, controller: str, by_ctrl: Mapping[str, RunRecord]) -> list[str]:
    """One row of the targets table: each check as 'met', 'MISSED' or 'n/a', with the numbers behind it."""
    passive, run = by_ctrl["passive"].metrics, by_ctrl[controller].metrics
    cells = []
    for key in ("roll_deg", "roll_rate_deg_s"):
        ours = improvement_pct(_get(passive, "rms", key), _get(run, "rms", key))
        thesis = ref.thesis_improvement_pct(scenario, controller, key)
        if not math.isfinite(ours):
            cells.append("n/a")
            continue
        verdict = "met" if ours > 0 and (thesis is None or ours >= thesis) else "MISSED"
        cells.append(f"{verdict} ({ours:.1f} %" + (f" vs {thesis:.2f} %)" if thesis is not None else ")"))
    for key in ("roll_acc_we_rad_s2", "vertical_acc_wk_m_s2"):
        p, c = _as_float(_get(passive, "iso2631", key)), _as_float(_get(run, "iso2631", key))
        if not math.isfinite(improvement_pct(p, c)):
            cells.append("n/a (passive ≈ 0)")
        else:
            cells.append(f"{'met' if c < p else 'MISSED'} ({c:.3g} vs {p:.3g})")
    violations = _get(run, "constraint", "violations")
    cells.append("met" if violations == 0 else f"MISSED ({violations})")
    return cells


def _targets_section(groups: Mapping[str, Mapping[str, RunRecord]], controllers: Sequence[str]) -> list[str]:
    """Issue targets per scenario and controller, measured: improvement over passive and over the thesis's
    figure (roll, roll rate), ISO-weighted roll and vertical acceleration below passive, no violations."""
    rows = []
    for s, by_ctrl in groups.items():
        if "passive" not in by_ctrl:
            continue
        for c in controllers:
            if c in by_ctrl:
                rows.append([s, _md_label(c)] + _target_cells(s, c, by_ctrl))
    if not rows:
        return []
    head = ["Scenario", "Controller", "Roll RMS: better than passive and the thesis",
            "Roll rate RMS: better than passive and the thesis", "W_e roll acc. below passive",
            "W_k vertical acc. below passive", "No constraint violation"]
    return (["## Targets", "",
             "Measured on the nonlinear evaluation vehicle; 'MISSED' marks a target not reached "
             "(the thesis's figure, where it has one, is the bar for roll and roll rate).", ""]
            + _md_table(head, rows))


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
    groups = _group(runs)
    lines = [f"# {title}", ""]
    lines += _partial_banner(r for g in groups.values() for r in g.values())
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
    summary_ctrls = _order_controllers(c for g in groups.values() for c in g if c != "passive")
    if summary_ctrls and any("passive" in g for g in groups.values()):
        rows = []
        for s, by_ctrl in groups.items():
            imp = _improvements(by_ctrl)
            row = [s]
            for c in summary_ctrls:
                if imp is None or c not in imp:
                    row.append("—")
                else:
                    row.append(f"{_fmt_pct(imp[c]['rms']['roll_deg'])} / "
                               f"{_fmt_pct(ref.thesis_improvement_pct(s, c, 'roll_deg'))}")
            rows.append(row)
        lines += ["## Summary: roll-angle RMS improvement vs passive [%], ours / thesis", ""]
        lines += _md_table(["Scenario"] + [_md_label(c) for c in summary_ctrls], rows)
        lines += _targets_section(groups, summary_ctrls)
    from cosim import report_handling  # imports this module: loaded on first use

    lines += report_handling.baselines_section(groups)
    lines += report_handling.handling_section(groups)

    for s, by_ctrl in groups.items():
        lines += [f"## {_scenario_title(s)}", ""]
        params = ref.SCENARIO_PARAMETERS.get(s)
        if params:
            lines += [f"Thesis test case ({params[0]}): "
                      + ", ".join(f"{k} = {v:g}" for k, v in params[1].items()) + ".", ""]
        lines += ["### (a) RMS values", ""] + _rms_table(by_ctrl)

        lines += ["### (b) RMS improvement vs passive", ""]
        imp = _improvements(by_ctrl)
        t_imp = ref.table(s, ref.RMS_IMPROVEMENT)
        if imp is None:
            lines += ["No passive run for this scenario — improvement table omitted.", ""]
        elif not imp:
            lines += ["Only the passive run — nothing to compare.", ""]
        else:
            lines += [f"Thesis: Table {t_imp.number}, \"{t_imp.title}\"" if t_imp
                      else "The thesis has no improvement table for this scenario.", ""]
            lines += _improvement_table(s, by_ctrl, imp)

        lines += ["### (c) ISO 2631-1 frequency-weighted RMS accelerations", ""]
        t_iso = ref.table(s, ref.ISO2631_WEIGHTED_RMS)
        lines += [f"Thesis: Table {t_iso.number}, \"{t_iso.title}\"" if t_iso
                  else "The thesis has no ISO 2631 table for this scenario.", ""]
        lines += _iso_table(s, by_ctrl)

        lines += ["### (d) Run info and damper constraint", ""] + _run_info_table(by_ctrl)

        if figures:
            figs = _comparison_figures(list(by_ctrl.values()), out_dir / "figures")
            figs += report_handling.handling_figures(by_ctrl, s, out_dir / "figures")
            lines += ["### (e) Figures", ""]
            lines += _figure_lines(figs, out_dir) if figs else ["No recorded signals to plot.", ""]

    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _jsonable(v: Any) -> Any:
    """Recursively convert to plain JSON types; NaN / inf become None (strict JSON)."""
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, set)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return x if math.isfinite(x) else None
    if v is None or isinstance(v, str):
        return v
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    return str(v)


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
    groups = _group(runs)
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
            "improvement_pct": _improvements(by_ctrl),
            "thesis": thesis,
        }
    return _jsonable({
        "improvement_definition": "(passive - controlled) / passive * 100, percent; positive is better",
        "partial_runs": [{"scenario": r.scenario, "controller": r.controller, "simulated_time_s": r.simulated_time_s}
                         for g in groups.values() for r in g.values() if r.partial],
        "scenarios": scenarios,
    })
